#!/usr/bin/env bash
# Writes every output that a pure refactoring must leave unchanged into DIR:
# the full plan responses of the nine presets (with their default
# simulations), the four figures of Fig. 4, and `scenario all --json`.
# Wall-clock fields (`solve_seconds`) are masked; everything else is kept
# byte for byte, so `diff -r BEFORE AFTER` after a refactoring must print
# nothing.
#
#   scripts/golden.sh target/debug/musculoplan /tmp/golden-before
set -euo pipefail
bin=${1:?usage: golden.sh BINARY DIR}
dir=${2:?usage: golden.sh BINARY DIR}
mkdir -p "$dir"
mask() { sed -E 's/("solve_seconds": )[-0-9.eE+]+/\10/'; }
for name in fig4 table3-a table3-b table3-c table3-d table3-e table3-f table3-g table3-h; do
  "$bin" scenarios "$name" > "$dir/$name.request.json"
  "$bin" plan "$dir/$name.request.json" | mask > "$dir/$name.response.json"
done
for kind in path timeseries tension potential; do
  "$bin" plot "$kind" "$dir/fig4.request.json" > "$dir/fig4.$kind.svg"
done
"$bin" scenario all --json | mask > "$dir/scenario-all.json"
(cd "$dir" && sha256sum -- * > SHA256SUMS)
