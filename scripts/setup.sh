#!/usr/bin/env bash
# Create the project's virtual environment (.venv) with pinned dependencies and the package.
# Idempotent: a second call only re-checks the pins.  Needs python3.11 on PATH (or $PYTHON).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
py="${PYTHON:-python3.11}"
command -v "$py" >/dev/null 2>&1 || py=python3
if [ ! -x "$here/.venv/bin/python" ]; then
  "$py" -m venv "$here/.venv"
fi
"$here/.venv/bin/python" -m pip install -q --disable-pip-version-check -r "$here/requirements.txt"
"$here/.venv/bin/python" -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e "$here"
# the package's bytecode, as pip writes it for an installed package: an editable install has
# none, and where PYTHONDONTWRITEBYTECODE is set (CI images) Python would otherwise compile
# every module of every command anew (0.2-0.3 s a command, measured).  A .pyc records its
# source's size and time, so an edited module is compiled again, never read stale.
"$here/.venv/bin/python" -m compileall -q "$here/spacecraft_nodes"
