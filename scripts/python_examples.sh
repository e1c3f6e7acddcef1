#!/usr/bin/env bash
# Runs the Python examples (examples/python/) against a freshly started
# server and checks what they write:
#
#   scripts/python_examples.sh [--venv-only]
#
# A venv gets examples/python/requirements.txt (VENV=DIR keeps and reuses
# one; by default it is temporary). The server is BIN (default: the release
# binary, else the debug one, else a release build), started as
# scripts/readme_curl.sh does, on a port the OS picks. Outputs go to
# OUT_DIR (default: temporary). Checks: the plot is a non-trivial PNG, the
# CSV has a row per goal and method with finite metrics, the study's
# numbers are finite, and a refused request makes a script print the
# server's error object and exit non-zero. --venv-only (with VENV) only
# prepares the venv, so that CI can download the packages while the tests
# run.
set -euo pipefail
cd "$(dirname "$0")/.."

source scripts/lib/python_server.sh "$@"
out=${OUT_DIR:-$work/out}
mkdir -p "$out"

prepare_venv examples/python/requirements.txt
py=$venv/bin/python
(( venv_only )) && exit 0

start_server
export MUSCULOPLAN_URL="http://$addr"

# -------------------------------------------------------------- examples
step "plan_fig4.py"
"$py" examples/python/plan_fig4.py --out "$out/fig4_path.png"
step "sweep_batch.py (6 x 6 goals, 2 methods: 72 requests, two batches)"
"$py" examples/python/sweep_batch.py --out "$out/sweep.csv" --n 6
step "robustness_study.py (100 plants, seed 1)"
"$py" examples/python/robustness_study.py --samples 100 --seed 1 --json "$out/robustness.json" \
  | tee "$work/robustness.txt"

step "outputs"
"$py" - "$out" 72 <<'PY'
import csv, json, math, struct, sys
out, rows_expected = sys.argv[1], int(sys.argv[2])

def check(ok, what):
    if not ok:
        sys.exit(f"FAIL: {what}")

png = open(f"{out}/fig4_path.png", "rb").read()
check(png[:8] == b"\x89PNG\r\n\x1a\n", "fig4_path.png is not a PNG")
width, height = struct.unpack(">II", png[16:24])
check(len(png) > 10_000 and width >= 400 and height >= 300,
      f"fig4_path.png is {len(png)} bytes, {width}x{height}")
print(f"  fig4_path.png: {len(png)} bytes, {width}x{height}")

rows = list(csv.DictReader(open(f"{out}/sweep.csv")))
check(len(rows) == rows_expected, f"sweep.csv has {len(rows)} rows, expected {rows_expected}")
ok = [r for r in rows if not r["error"]]
for r in ok:
    for k in ("goal_x", "goal_y", "final_error", "max_deviation"):
        check(math.isfinite(float(r[k])), f"sweep.csv: {k} = {r[k]!r}")
    check(r["settling_time"] == "" or math.isfinite(float(r["settling_time"])),
          f"sweep.csv: settling_time = {r['settling_time']!r}")
for m in ("shaped", "conventional"):
    check(any(r["method"] == m for r in ok), f"sweep.csv: no successful {m} row")
print(f"  sweep.csv: {len(rows)} rows, {len(rows) - len(ok)} failed requests")

study = json.load(open(f"{out}/robustness.json"))
check(set(study["methods"]) >= {"shaped", "conventional"}, f"methods {sorted(study['methods'])}")
for m, s in study["methods"].items():
    for k in ("p50", "p90", "drift_per_mm"):
        v = s[k]
        check(isinstance(v, (int, float)) and math.isfinite(v) and v >= 0, f"robustness {m}.{k} = {v!r}")
    check(s["p50"] <= s["p90"], f"robustness {m}: p50 > p90")
print(f"  robustness.json: {', '.join(sorted(study['methods']))} finite")
PY
for m in shaped conventional; do
  grep -q "^$m " "$work/robustness.txt" || fail "no $m line in the study's table"
done

step "a refused request: the script prints the error object and exits non-zero"
if "$py" examples/python/robustness_study.py --samples 0 > "$work/refused.out" 2> "$work/refused.err"; then
  fail "robustness_study.py --samples 0 exited 0"
fi
if ! grep -q 'HTTP 422' "$work/refused.err" || ! grep -q '"error":{"code"' "$work/refused.err"; then
  cat "$work/refused.err" >&2
  fail "no HTTP status or error object on stderr"
fi
sed 's/^/  /' "$work/refused.err"

stop_server
step "python examples passed"
