#!/usr/bin/env bash
# Set up a virtual environment with the project and its test extra (and Debian's chromium
# for the browser test), then run the whole suite.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v chromium >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    # Playwright's own browser download fails on these machines; Debian's chromium works.
    DEBIAN_FRONTEND=noninteractive apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
  else
    echo "note: chromium not found; install Debian's 'chromium' for the browser test" >&2
  fi
fi
. scripts/venv.sh
ensure_venv ".[test]"
venv_hint
export MPLBACKEND=Agg
# pytest exits 5 when it collects nothing; under set -e that fails the run, as it should.
.venv/bin/python -m pytest -q -p no:cacheprovider "$@"
