#!/usr/bin/env bash
# Run the Python reference implementation in its own virtualenv.
#
#   scripts/reference/run.sh [--venv DIR] selfcheck|compare|bench [args...]
#
# The venv defaults to <repo>/target/pyref-venv (created on first use and
# filled from requirements.txt; re-installed when requirements.txt changes).
# compare/bench use $MUSCULOPLAN_BIN, else <repo>/target/release/musculoplan
# (built with `cargo build --release` if missing).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
venv="$repo/target/pyref-venv"
if [[ "${1:-}" == "--venv" ]]; then venv="$2"; shift 2; fi
cmd="${1:-selfcheck}"; shift || true

py="$venv/bin/python"
stamp="$venv/.requirements.sha256"
want="$(sha256sum "$here/requirements.txt" | cut -d' ' -f1)"
if [[ ! -x "$py" ]]; then
  python3 -m venv "$venv"
fi
if [[ ! -f "$stamp" || "$(cat "$stamp")" != "$want" ]]; then
  "$py" -m pip install --quiet --upgrade pip
  "$py" -m pip install --quiet -r "$here/requirements.txt"
  echo "$want" > "$stamp"
fi

bin="${MUSCULOPLAN_BIN:-$repo/target/release/musculoplan}"
need_bin() {
  if [[ ! -x "$bin" ]]; then (cd "$repo" && cargo build --release); fi
  export MUSCULOPLAN_BIN="$bin"
}

case "$cmd" in
  selfcheck) exec "$py" "$here/musculo.py" "$@" ;;
  compare)   need_bin; exec "$py" "$here/compare.py" --bin "$bin" "$@" ;;
  bench)     exec "$py" "$here/bench.py" "$@" ;;
  *) echo "usage: $0 [--venv DIR] selfcheck|compare|bench [args...]" >&2; exit 2 ;;
esac
