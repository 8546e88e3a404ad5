#!/usr/bin/env bash
# The Blender tests on Blender 4.2 LTS (the oldest Blender the extension supports), in their own
# environment .venv-bpy42. CI runs this after scripts/test.sh.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh" .venv-bpy42 requirements-bpy42.txt
cd "$root"
exec .venv-bpy42/bin/python -m pytest -q tests/test_blender_*.py tests/test_export_blender.py "$@"
