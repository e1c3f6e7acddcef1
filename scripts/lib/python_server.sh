# Shared by the scripts that drive a freshly started server from Python
# (python_examples.sh, generated_client.sh, ros2_interop.sh). Source it from the repository
# root with the script's arguments: `[--venv-only]`. It defines:
#
#   venv_only                1 with --venv-only (only prepare the venv)
#   step MSG / fail MSG      progress line with the elapsed time / abort
#   work                     a temporary directory, removed on exit
#   prepare_venv REQS        $VENV (default: temporary) with REQS installed,
#                            reused while REQS is unchanged; sets `venv`
#   start_server             BIN (default: the release binary, else the
#                            debug one, else a release build) on a port the
#                            OS picks; sets `server_pid` and `addr`
#   stop_server              SIGTERM, and a clean exit expected
#
# On exit the server is stopped and, after a failure, the end of its log
# shown.

venv_only=0
case ${1:-} in
  --venv-only) venv_only=1 ;;
  "") ;;
  *) echo "usage: $0 [--venv-only]" >&2; exit 2 ;;
esac
if (( venv_only )) && [[ -z ${VENV:-} ]]; then
  echo "--venv-only needs VENV=DIR (a temporary venv would be removed at once)" >&2; exit 2
fi

started_at=$SECONDS
step() { printf '== [%3ds] %s\n' $((SECONDS - started_at)) "$*"; }
fail() { echo "FAIL: $*" >&2; exit 1; }

work=$(mktemp -d)
server_pid=
cleanup() {
  local rc=$?
  if [[ -n $server_pid ]] && kill -0 "$server_pid" 2>/dev/null; then kill "$server_pid"; fi
  if (( rc != 0 )) && [[ -f $work/server.log ]]; then
    echo "--- server log (last 20 lines)" >&2; tail -20 "$work/server.log" >&2
  fi
  rm -rf "$work"
  exit "$rc"
}
trap cleanup EXIT
# A signal ends the script through exit, so that cleanup runs.
trap 'exit 130' INT
trap 'exit 143' TERM

prepare_venv() {
  local requirements=$1 want
  venv=${VENV:-$work/venv}
  want=$(sha256sum "$requirements" | cut -d' ' -f1)
  if [[ ! -x $venv/bin/python || $(cat "$venv/.requirements.sha256" 2>/dev/null) != "$want" ]]; then
    step "venv $venv: pip install -r $requirements"
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q --disable-pip-version-check -r "$requirements"
    echo "$want" > "$venv/.requirements.sha256"
  fi
}

start_server() {
  local target=${CARGO_TARGET_DIR:-target} bin=${BIN:-} b
  if [[ -z $bin ]]; then
    for b in "$target/release/musculoplan" "$target/debug/musculoplan"; do
      [[ -x $b ]] && { bin=$b; break; }
    done
  fi
  if [[ -z $bin ]]; then
    cargo build --release --locked --bin musculoplan
    bin=$target/release/musculoplan
  fi
  [[ -x $bin ]] || fail "no binary at $bin"
  step "server: $bin"
  MUSCULOPLAN_LISTEN=127.0.0.1:0 RUST_LOG=info "$bin" > "$work/server.log" 2>&1 &
  server_pid=$!
  addr=
  for _ in $(seq 1 300); do
    addr=$(grep -o 'addr=127\.0\.0\.1:[0-9]*' "$work/server.log" | head -1 | cut -d= -f2 || true)
    [[ -n $addr ]] && break
    kill -0 "$server_pid" 2>/dev/null || fail "server exited"
    sleep 0.1
  done
  [[ -n $addr ]] || fail "server did not report its address"
  echo "  at http://$addr"
}

stop_server() {
  local code
  kill -TERM "$server_pid"
  wait "$server_pid" && code=0 || code=$?
  server_pid=
  (( code == 0 )) || fail "server exited with $code after SIGTERM"
}
