# Shared by the scripts that drive a freshly started server from Python
# (python_examples.sh, generated_client.sh, ros2_interop.sh), on server.sh.
# Source it from the repository root with the script's arguments:
# `[--venv-only]`. It defines:
#
#   venv_only                1 with --venv-only (only prepare the venv)
#   step MSG / fail MSG      progress line with the elapsed time / abort
#   work                     a temporary directory, removed on exit by
#                            `cleanup` (a script may redefine it)
#   prepare_venv REQS        $VENV (default: temporary) with REQS installed,
#                            reused while REQS is unchanged; sets `venv`
#   start_server             BIN (default: the release binary, else the
#                            debug one, else a release build) on a port the
#                            OS picks (server_start of server.sh); sets
#                            `server_pid` and `addr`
#   stop_server              SIGTERM, and a clean exit expected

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

source scripts/lib/server.sh
work=$(mktemp -d)
cleanup() { rm -rf "$work"; }
at_exit cleanup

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
  RUST_LOG=info server_start "$work/server.log" "$bin"
  echo "  at $url"
}

stop_server() {
  local code
  server_stop && code=0 || code=$?
  (( code == 0 )) || fail "server exited with $code after SIGTERM"
}
