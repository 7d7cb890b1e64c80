#!/usr/bin/env bash
# Install lbrtrack (into .venv) and run the main job on the built-in emulated robot:
# emulator -> chirp -> identification -> FSF design -> hand tracking -> lbrtrack-report/.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/bootstrap.sh"
cd "$root"
exec "${LBRTRACK_VENV:-$root/.venv}/bin/lbrtrack" demo "$@"
