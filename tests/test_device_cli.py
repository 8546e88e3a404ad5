"""The capture and simulate-device commands as a user runs them: real processes, real ptys."""
import gzip
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from test_device_rig import fans_in_polar_log, header, read_points

ROOT = Path(__file__).resolve().parents[1]
FAST_SERVO = ["--settle", "0", "--slew", "100000"]


def _device_cli(*args, **options):
    return subprocess.run([sys.executable, "-m", "presure_addon.device.cli", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=30, **options)


@pytest.fixture
def simulator(tmp_path):
    """`simulate-device` replaying a small FLASER log; yields (scanner path, servo path)."""
    def start(*extra):
        log = tmp_path / "tiny.log.gz"
        ranges = np.round(np.random.default_rng(1).uniform(0.5, 9.0, (3, 180)), 2)
        with gzip.open(log, "wt") as out:
            out.writelines("FLASER 180 " + " ".join(map(str, r)) + " 0 0 0 0 0 0 1 h 1\n" for r in ranges)
        process = subprocess.Popen([sys.executable, "-m", "presure_addon.device.cli", "simulate-device",
                                    "--carmen", str(log), "--no-pace", *extra], cwd=ROOT, text=True,
                                   stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        started.append(process)
        lines = [process.stdout.readline() for _ in range(2)]
        assert lines[0].startswith("scanner: /dev/") and lines[1].startswith("servo: /dev/"), lines
        return [line.split(": ", 1)[1].strip() for line in lines]

    started = []
    yield start
    for process in started:
        process.send_signal(signal.SIGTERM)
        assert process.wait(5) == 0
        process.stdout.close()
        process.stderr.close()


def test_capture_against_the_simulated_device(simulator, tmp_path):
    scanner, servo = simulator()
    out = tmp_path / "scan.txt"
    done = _device_cli("capture", "--port", scanner, "--baud", "auto", "--servo", "maestro", "--servo-port", servo,
                       "--servo-channel", "0", "--pan", "-90:90:30", *FAST_SERVO, "-o", out)
    assert done.returncode == 0, done.stderr
    assert f"wrote {out}" in done.stdout
    assert header(out)["fans"] == "7 of 7" and len(read_points(out)) == int(header(out)["points"]) == 7 * 180
    assert fans_in_polar_log(tmp_path / "scan.polar") == 7
    assert "capture: 100%" in done.stderr


def test_errors_are_one_line_naming_the_port():
    done = _device_cli("capture", "--port", "/dev/no-such-port", "--servo-port", "/dev/no-such-servo", "-o", "x.txt")
    assert done.returncode == 1
    errors = [line for line in done.stderr.splitlines() if not line.startswith("capture:")]
    assert len(errors) == 1 and errors[0].startswith("presure: error: /dev/no-such-port: cannot open serial port")
    assert "Traceback" not in done.stderr


def test_a_vanishing_device_is_one_line_with_the_partial_file(simulator, tmp_path):
    scanner, servo = simulator("--faults", "vanish-after=2")
    out = tmp_path / "scan.txt"
    done = _device_cli("capture", "--port", scanner, "--servo-port", servo, "--pan", "-90:90:30", *FAST_SERVO,
                       "-o", out)
    assert done.returncode == 1 and "Traceback" not in done.stderr
    last = done.stderr.splitlines()[-1]
    assert last.startswith(f"presure: error: {scanner}: serial port failed")
    assert last.endswith(f"partial scan (2 of 7 fans) kept in {tmp_path / 'scan.partial.txt'}")
    assert not out.exists() and header(tmp_path / "scan.partial.txt")["fans"] == "2 of 7"


@pytest.mark.parametrize("stop, ends", [(signal.SIGINT, "cancelled"), (signal.SIGKILL, "killed")])
def test_a_stopped_capture_keeps_what_it_captured(simulator, tmp_path, stop, ends):
    scanner, servo = simulator()
    partial_log = tmp_path / "scan.partial.polar"
    capture = subprocess.Popen([sys.executable, "-m", "presure_addon.device.cli", "capture", "--port", scanner,
                                "--servo-port", servo, "--settle", "0.02", "--slew", "100000", "-o",
                                str(tmp_path / "scan.txt")], cwd=ROOT, text=True,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 8
    while not (partial_log.exists() and fans_in_polar_log(partial_log) >= 3) and time.monotonic() < deadline:
        time.sleep(0.02)
    capture.send_signal(stop)
    _, stderr = capture.communicate(timeout=5)
    assert capture.returncode != 0
    partial = header(tmp_path / "scan.partial.txt")
    captured = fans_in_polar_log(partial_log)
    assert 3 <= captured < 181 and not (tmp_path / "scan.txt").exists()
    assert len(read_points(tmp_path / "scan.partial.txt")) == captured * 180
    if ends == "cancelled":
        assert partial["PARTIAL"] == f"cancelled after {captured} of 181 fans"
        assert stderr.splitlines()[-1].startswith(f"presure: error: {scanner}: cancelled after {captured} of 181")
    else:
        assert partial["PARTIAL"].startswith("capture in progress, or the capturing process died")


def test_simulate_device_usage_errors():
    done = _device_cli("simulate-device", "--faults", "speed=3")
    assert done.returncode == 2 and "argument --faults" in done.stderr
    done = _device_cli("simulate-device", "--room", "no-such-room")
    assert done.returncode == 1 and done.stderr.startswith("presure: error: unknown room 'no-such-room'")
    assert len(done.stderr.splitlines()) == 1
