#!/usr/bin/env bash
# Regenerates the figure screenshots in docs/ from the paper's Fig. 4
# scenario (and Table 3 G for the potential field, the paper's Fig. 11):
# `musculoplan plot KIND` writes SVG, rsvg-convert (Debian librsvg2-bin)
# renders it to PNG.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v rsvg-convert >/dev/null || { echo "needs rsvg-convert (apt-get install librsvg2-bin)" >&2; exit 1; }
cargo build --release --quiet
bin=target/release/musculoplan
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$bin" scenarios fig4 > "$tmp/fig4.json"
"$bin" scenarios table3-g > "$tmp/g.json"
for kind in path timeseries tension potential; do
  "$bin" plot "$kind" "$tmp/fig4.json" > "$tmp/$kind.svg"
  rsvg-convert -o "docs/plot-$kind.png" "$tmp/$kind.svg"
  echo "docs/plot-$kind.png: SVG $(wc -c < "$tmp/$kind.svg") bytes"
done
"$bin" plot potential "$tmp/g.json" > "$tmp/potential-g.svg"
rsvg-convert -o docs/plot-potential-table3-g.png "$tmp/potential-g.svg"
echo "docs/plot-potential-table3-g.png: SVG $(wc -c < "$tmp/potential-g.svg") bytes"
