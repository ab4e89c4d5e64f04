#!/usr/bin/env bash
# Set up a virtual environment with the project and its test extra (and Debian's chromium,
# nginx and build-essential for the browser, remote-access and C-export tests), then run the
# whole suite.
set -euo pipefail
cd "$(dirname "$0")/.."
# Debian packages the tests use: chromium for the browser tests (Playwright's own browser
# download fails on these machines; Debian's chromium works), nginx and openssl for the
# remote-access tests (scripts/serve-remote.sh), a C compiler and make for the exported C
# controller (tests/test_export.py: build-essential).
missing=()
command -v chromium >/dev/null 2>&1 || missing+=(chromium)
{ command -v gcc && command -v make; } >/dev/null 2>&1 || missing+=(build-essential)
{ command -v nginx || [ -x /usr/sbin/nginx ]; } >/dev/null 2>&1 || missing+=(nginx)
command -v openssl >/dev/null 2>&1 || missing+=(openssl)
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    DEBIAN_FRONTEND=noninteractive apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
  else
    echo "note: ${missing[*]} not found; install Debian's ${missing[*]} for the browser, remote-access and C-export tests" >&2
  fi
fi
. scripts/venv.sh
ensure_venv ".[test]"
venv_hint
export MPLBACKEND=Agg
# pytest exits 5 when it collects nothing; under set -e that fails the run, as it should.
.venv/bin/python -m pytest -q -p no:cacheprovider "$@"
