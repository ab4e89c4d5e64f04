# Sourced by start.sh and test.sh (from the repository root): ensure_venv TARGET makes .venv
# hold the project installed editable as TARGET ("." or ".[test]"). pip runs only when that
# has not been done yet for this pyproject.toml, Python and checkout: the stamp
# .venv/.workbench-install holds that key on its first line, then the targets installed.
ensure_venv() {
  local target=$1 stamp=.venv/.workbench-install key
  key="python $(python3 -c 'import sys; print(sys.version.split()[0])'), $(pwd), pyproject.toml $(sha256sum pyproject.toml | cut -d' ' -f1)"
  if [ -x .venv/bin/workbench ] && [ -f "$stamp" ] && [ "$(head -n 1 "$stamp")" = "$key" ]; then
    # ".[test]" needs that install; "." is satisfied by any install under this key.
    if tail -n +2 "$stamp" | grep -qxF -- "$target" || { [ "$target" = . ] && [ "$(wc -l < "$stamp")" -gt 1 ]; }; then
      return 0
    fi
  fi
  echo "setting up .venv: pip install -e '$target' (again only when pyproject.toml changes)" >&2
  [ -x .venv/bin/python ] || python3 -m venv .venv
  .venv/bin/python -m pip install -q --upgrade pip
  .venv/bin/python -m pip install -q -e "$target"
  { [ -f "$stamp" ] && [ "$(head -n 1 "$stamp")" = "$key" ]; } || echo "$key" > "$stamp"
  echo "$target" >> "$stamp"
}

# venv_hint: how to reach the installed command, which setup does not put on the PATH.
venv_hint() {
  echo "headless: $PWD/.venv/bin/workbench --help (or: source $PWD/.venv/bin/activate; workbench --help)" >&2
}
