"""Issue 14.5: Ctrl-C and SIGTERM at any point of a conversion end cleanly.

Real signals to a real conversion: `presure: interrupted`, exit 130 (SIGINT) or
143 (SIGTERM), and OUT_DIR exactly as it was, including at the two points
where Blender used to crash or swallow the signal: while the bpy module loads
and while the glTF exporter writes.
"""
import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import REPO

pytest.importorskip("bpy")  # every conversion here writes a glb, which needs the bpy module


def _mapped(pid, library):
    """Whether the process has begun loading `library` (a shared object in its memory map)."""
    try:
        with open(f"/proc/{pid}/maps") as maps:
            return library in maps.read()
    except OSError:
        return False


# When to send the signal: a test of the running conversion, polled every millisecond.
MOMENTS = {
    "while numpy and scipy load": lambda pid, out: _mapped(pid, "_multiarray_umath"),
    "between two writers": lambda pid, out: ".R.labels.partial.txt" in os.listdir(out),
    "while bpy loads": lambda pid, out: _mapped(pid, "/bpy/"),
    # The exporter writes under its own temporary name inside the converter's (..R.partial.partial.glb);
    # the converter's own (.R.partial.glb) appears only once the exporter is done.
    "while the glb is written": lambda pid, out: "..R.partial.partial.glb" in os.listdir(out),
}
TRIES = 20  # a moment lasts milliseconds: on a loaded machine the poll may miss it, so the run is repeated
#            (a run that reaches the moment ends the loop: usually the first or second)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("moment", list(MOMENTS))
def test_an_interrupted_conversion_leaves_out_dir_as_it_was(tmp_path, moment, signum):
    out = tmp_path / "out"
    out.mkdir()
    (out / "R.report.json").write_text("the earlier run's report")
    (out / "notes.txt").write_text("the user's")
    reached = MOMENTS[moment]
    for _ in range(TRIES):
        proc = subprocess.Popen([sys.executable, "-m", "presure_addon", "convert",
                                 REPO / "sample_scans" / "room1_a.txt", "-o", out, "--name", "R",
                                 "--formats", "labels,glb,json", "-q"], cwd=REPO, stderr=subprocess.PIPE, text=True)
        while proc.poll() is None and not reached(proc.pid, out):
            time.sleep(0.001)
        if proc.poll() is None:
            break
        proc.communicate()
        for name in set(os.listdir(out)) - {"notes.txt"}:  # the run completed: put the earlier state back
            os.remove(out / name)
        (out / "R.report.json").write_text("the earlier run's report")
    assert proc.poll() is None, f"the conversion ended before {moment} in {TRIES} tries"
    proc.send_signal(signum)
    stderr = proc.communicate(timeout=120)[1]
    assert (proc.returncode, stderr) == ({signal.SIGINT: 130, signal.SIGTERM: 143}[signum], "presure: interrupted\n")
    assert sorted(os.listdir(out)) == ["R.report.json", "notes.txt"]
    assert (out / "R.report.json").read_text() == "the earlier run's report"


def test_an_interrupt_while_out_dir_is_made_removes_it_again(tmp_path):
    out = tmp_path / "new" / "out"
    proc = subprocess.Popen([sys.executable, "-m", "presure_addon", "convert", REPO / "sample_scans" / "room1_a.txt",
                             "-o", out, "--formats", "json,glb", "-q"], cwd=REPO, stderr=subprocess.PIPE, text=True)
    while proc.poll() is None and not out.exists():
        time.sleep(0.001)
    proc.send_signal(signal.SIGINT)
    assert (proc.wait(timeout=120), proc.stderr.read()) == (130, "presure: interrupted\n")
    assert not out.exists()
