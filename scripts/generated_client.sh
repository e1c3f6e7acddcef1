#!/usr/bin/env bash
# Generates a Python client from openapi.yaml with openapi-python-client and
# drives a freshly started server through it:
#
#   scripts/generated_client.sh [--venv-only]
#
# A venv gets scripts/generated_client/requirements.txt (VENV=DIR keeps and
# reuses one; by default it is temporary). The client is generated into
# target/generated-client/ (OUT_DIR overrides), from the committed
# openapi.yaml: what a lab generates its own client from. The server is BIN
# (default: the release binary, else the debug one, else a release build),
# on a port the OS picks. scripts/generated_client/check.py then plans
# Fig. 4 and compares the typed answer with the raw JSON, reads the presets,
# gets a typed 422, and parses every bridge message of the document's tagged
# unions with the generated model classes. The generator's warnings are
# printed; an unparsable schema fails the script. --venv-only (with VENV)
# only prepares the venv, so that CI can download the packages while the
# tests run.
set -euo pipefail
cd "$(dirname "$0")/.."

source scripts/lib/python_server.sh "$@"
prepare_venv scripts/generated_client/requirements.txt
(( venv_only )) && exit 0

# -------------------------------------------------------------- generate
out=${OUT_DIR:-${CARGO_TARGET_DIR:-target}/generated-client}
step "openapi-python-client generate → $out/musculoplan_client"
rm -rf "$out"
mkdir -p "$out"
# --meta none: the package alone, no pyproject (it is imported from $out).
# The formatter (ruff) is not installed: the code is used, not read.
"$venv/bin/openapi-python-client" generate --path openapi.yaml --meta none \
  --output-path "$out/musculoplan_client" > "$work/generate.log" 2>&1 \
  || { cat "$work/generate.log" >&2; fail "generation failed"; }
# Warnings name what the generator skipped. A schema it cannot parse is a
# model missing from every client made this way: fatal. A response body it
# does not model (the figure's image/svg+xml) is left to the caller: shown.
if grep -q "Unable to parse schema" "$work/generate.log"; then
  cat "$work/generate.log" >&2
  fail "openapi-python-client could not parse a schema of openapi.yaml"
fi
grep -E "^(WARNING|Cannot parse)" "$work/generate.log" | sed 's/^/  generator: /' || true
[[ -f $out/musculoplan_client/models/server_message_frame.py ]] \
  || fail "no model class for the bridge's frame message"

start_server

# ----------------------------------------------------------------- check
step "the generated client against the server"
"$venv/bin/python" scripts/generated_client/check.py "$out" "http://$addr"

stop_server
step "generated client passed"
