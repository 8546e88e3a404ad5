"""Build and validate the PreSuRe Blender extension: one zip per platform in build/.

    .venv/bin/python scripts/build_extension.py [--platform linux-x64 ...]

Downloads the wheels blender_manifest.toml lists (scipy per platform, pyserial
for all; never numpy, Blender ships it) into build/wheels/ once, stages
presure_addon/ + the manifest (narrowed to one platform and its wheels) in
build/extension/, then runs Blender's own extension tool, blender_ext.py
(inside the bpy wheel; plain Python, no Blender needed): build, then validate
the zip. Output: build/presure-<version>-<platform>.zip.
"""
import argparse
import importlib.util
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BUILD = ROOT / "build"
MANIFEST = ROOT / "blender_manifest.toml"

# Blender platform -> how its wheels' platform tags look.
PLATFORM_TAGS = {
    "linux-x64": re.compile(r"manylinux.*_x86_64"),
    "windows-x64": re.compile(r"win_amd64"),
    "macos-x64": re.compile(r"macosx_.*_(x86_64|universal2)"),
    "macos-arm64": re.compile(r"macosx_.*_(arm64|universal2)"),
}


def wheel_platform_tag(wheel):
    """PEP 427: name-version(-build)?-python-abi-platform.whl."""
    return Path(wheel).name[:-len(".whl")].split("-")[-1]


def wheels_for(platform, wheels):
    tags = {w: wheel_platform_tag(w) for w in wheels}
    return [w for w in wheels if tags[w] == "any" or PLATFORM_TAGS[platform].search(tags[w])]


def download(wheel, into):
    """Fetch exactly the wheel file the manifest names, unless already there."""
    target = into / Path(wheel).name
    if target.exists():
        return target
    name, version, python = target.name.split("-")[:3]
    command = [sys.executable, "-m", "pip", "download", "--quiet", "--no-deps", "--only-binary=:all:",
               "--dest", str(into), f"{name}=={version}"]
    tag = wheel_platform_tag(wheel)
    if tag != "any":
        command += ["--python-version", python[2:3] + "." + python[3:], "--platform", tag.split(".")[0]]
    subprocess.run(command, check=True)
    if not target.exists():
        sys.exit(f"pip did not fetch {target.name}; update the wheels list in {MANIFEST.name}")
    return target


def blender_ext():
    """Path of blender_ext.py in the installed bpy wheel (found without importing bpy)."""
    spec = importlib.util.find_spec("bpy")
    if spec is None:
        sys.exit("bpy is not installed in this Python; run scripts/setup.sh")
    found = sorted(Path(spec.submodule_search_locations[0]).glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    if not found:
        sys.exit("blender_ext.py not found inside the bpy package")
    return found[-1]


def staged_manifest(text, platform, wheels):
    listed = "".join(f'  "{w}",\n' for w in wheels)
    text = re.sub(r"^wheels = \[.*?\]", f"wheels = [\n{listed}]", text, count=1, flags=re.S | re.M)
    return re.sub(r"^platforms = \[.*?\]", f'platforms = ["{platform}"]', text, count=1, flags=re.S | re.M)


def build(platform, manifest_text, wheels, tool):
    stage = BUILD / "extension"
    shutil.rmtree(stage, ignore_errors=True)
    shutil.copytree(ROOT / "presure_addon", stage, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    chosen = wheels_for(platform, wheels)
    (stage / "wheels").mkdir()
    for wheel in chosen:
        shutil.copy2(BUILD / "wheels" / Path(wheel).name, stage / "wheels")
    (stage / MANIFEST.name).write_text(staged_manifest(manifest_text, platform, chosen))
    version = tomllib.loads(manifest_text)["version"]
    output = BUILD / f"presure-{version}-{platform}.zip"
    output.unlink(missing_ok=True)
    subprocess.run([sys.executable, str(tool), "build", "--source-dir", str(stage), "--output-filepath",
                    str(output)], check=True)
    subprocess.run([sys.executable, str(tool), "validate", str(output)], check=True)
    return output


def main(argv=None):
    manifest_text = MANIFEST.read_text()
    manifest = tomllib.loads(manifest_text)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--platform", action="append", choices=manifest["platforms"],
                        help="build only this platform (repeatable); default: every platform in the manifest")
    args = parser.parse_args(argv)
    wheels = manifest["wheels"]
    if any(Path(w).name.startswith("numpy-") for w in wheels):
        sys.exit("never bundle numpy: Blender ships its own")
    platforms = args.platform or manifest["platforms"]
    (BUILD / "wheels").mkdir(parents=True, exist_ok=True)
    for wheel in sorted({w for p in platforms for w in wheels_for(p, wheels)}):
        try:
            download(wheel, BUILD / "wheels")
        except subprocess.CalledProcessError:
            sys.exit(f"could not download {Path(wheel).name} (is PyPI reachable?)")
    tool = blender_ext()
    for platform in platforms:
        try:
            print(build(platform, manifest_text, wheels, tool))
        except subprocess.CalledProcessError as err:
            sys.exit(f"{platform}: {Path(err.cmd[1]).name} {err.cmd[2]} failed (see its messages above)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
