#!/usr/bin/env bash
# opq side by side with Storm: installs stormpy into a venv (benches/storm/.venv, or $VENV)
# and runs compare.py. Never part of CI. See compare.py for the environment variables.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
venv=${VENV:-$here/.venv}
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet stormpy
fi
exec "$venv/bin/python" "$here/compare.py" "$@"
