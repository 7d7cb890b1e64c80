#!/usr/bin/env bash
# Create (or reuse) the project's virtual environment in .venv and install lbrtrack into it with
# the development tools. Safe to run repeatedly; used by scripts/demo.sh, scripts/test.sh, .ci/run.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${LBRTRACK_VENV:-$root/.venv}"
py="${PYTHON:-python3}"
if [ ! -x "$venv/bin/python" ]; then
  "$py" -m venv "$venv"
fi
stamp="$venv/.lbrtrack-installed"
# reinstall (and so rebuild the native core) when the project file or the C++ sources change
newer=""
if [ -f "$stamp" ]; then
  newer="$(find "$root/pyproject.toml" "$root/CMakeLists.txt" "$root/native" -newer "$stamp" -print -quit)"
fi
if [ ! -f "$stamp" ] || [ -n "$newer" ]; then
  "$venv/bin/python" -m pip install --quiet --upgrade pip
  "$venv/bin/python" -m pip install --quiet -e "$root[dev]"
  touch "$stamp"
fi
if ! "$venv/bin/python" -c "import lbrtrack._core" 2>/dev/null; then
  echo "lbrtrack: the native core is not built (no C++ compiler?); live sessions use the Python path" >&2
fi
