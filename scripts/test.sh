#!/usr/bin/env bash
# Set up the environment (idempotent) and run the whole test suite.  .ci/run calls this.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$here/scripts/setup.sh"
# the browser tests (tests/live) drive Debian's Chromium; install it when missing and we may
# (root with apt), else those tests skip and say why
if ! command -v chromium >/dev/null 2>&1 && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium) >/dev/null 2>&1 \
    || echo "scripts/test.sh: could not install chromium; the browser tests will be skipped" >&2
fi
cd "$here"
# two workers (pytest-xdist), one test file each at a time: a file's module-scoped graphs are
# built once, and the files' ROS domains are their own (tests/conftest.py), so workers never hear
# each other; pass -n 0 to run in this one process
exec "$here/.venv/bin/python" -m pytest -q -p no:cacheprovider -n "${SPACECRAFT_TEST_WORKERS:-2}" --dist loadfile "$@"
