#!/usr/bin/env bash
# Regenerates the figure screenshots in docs/ from the paper's Fig. 4
# scenario (and Table 3 G for the potential field, the paper's Fig. 11;
# Table 3 B for the tension figure of a tracking command that saturates):
# `musculoplan plot KIND` writes SVG, rsvg-convert (Debian librsvg2-bin)
# renders it to PNG. The binary is built where cargo puts it
# (CARGO_TARGET_DIR, else target/).
set -euo pipefail
cd "$(dirname "$0")/.."
command -v rsvg-convert >/dev/null || { echo "needs rsvg-convert (apt-get install librsvg2-bin)" >&2; exit 1; }
cargo build --release --quiet
bin="${CARGO_TARGET_DIR:-target}/release/musculoplan"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$bin" scenarios fig4 > "$tmp/fig4.json"
"$bin" scenarios table3-g > "$tmp/g.json"
"$bin" scenarios table3-b > "$tmp/b.json"
for kind in path timeseries tension potential; do
  "$bin" plot "$kind" "$tmp/fig4.json" > "$tmp/$kind.svg"
  rsvg-convert -o "docs/plot-$kind.png" "$tmp/$kind.svg"
  echo "docs/plot-$kind.png: SVG $(wc -c < "$tmp/$kind.svg") bytes"
done
"$bin" plot potential "$tmp/g.json" > "$tmp/potential-g.svg"
rsvg-convert -o docs/plot-potential-table3-g.png "$tmp/potential-g.svg"
echo "docs/plot-potential-table3-g.png: SVG $(wc -c < "$tmp/potential-g.svg") bytes"
"$bin" plot tension "$tmp/b.json" > "$tmp/tension-b.svg"
rsvg-convert -o docs/plot-tension-table3-b.png "$tmp/tension-b.svg"
echo "docs/plot-tension-table3-b.png: SVG $(wc -c < "$tmp/tension-b.svg") bytes"
