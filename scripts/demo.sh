#!/usr/bin/env bash
# The README's main job: set up .venv if needed, then convert every sample room into out/.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
cd "$root"
exec .venv/bin/python -m presure_addon convert sample_scans -o "${1:-out}" "${@:2}"
