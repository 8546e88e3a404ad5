#!/usr/bin/env bash
# The Blender tests on Blender 4.2 LTS (the oldest Blender the extension supports), in their own
# environment .venv-bpy42. CI runs this after scripts/test.sh.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh" .venv-bpy42 requirements-bpy42.txt
cd "$root"
# The bpy 4.2 module can crash while the interpreter shuts down, after every test has run and
# reported; exit with pytest's own code before that teardown.
exec .venv-bpy42/bin/python -c '
import os, sys, pytest
code = int(pytest.main(sys.argv[1:]))
sys.stdout.flush(); sys.stderr.flush()
os._exit(code)' -q tests/test_blender_*.py tests/test_export_blender.py "$@"
