#!/usr/bin/env bash
# Install everything the tests need (into .venv) and run the test suite.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/bootstrap.sh"
cd "$root"
exec "${LBRTRACK_VENV:-$root/.venv}/bin/python" -m pytest "$@"
