#!/usr/bin/env bash
# Set up a virtual environment with the project (once: pip runs again only when
# pyproject.toml changes), then start the browser workbench.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/venv.sh
ensure_venv .
venv_hint
exec .venv/bin/workbench serve "$@"
