# Shared by the scripts that run Python against a started server
# (scripts/python_examples.sh, scripts/ros2_interop.sh); sourced, not run.
#
#   venv_args "$@"          [--venv-only] into $venv_only; exit 2 on anything
#                           else, or on --venv-only without VENV (a temporary
#                           venv would be removed at once)
#   step MESSAGE            a progress line with the seconds since the start
#   fail MESSAGE            print and exit 1
#   ensure_venv REQS DIR    DIR holds a venv with `pip install -r REQS`,
#                           reinstalled when REQS changed (a stamp of its hash)

started_at=$SECONDS
step() { printf '== [%3ds] %s\n' $((SECONDS - started_at)) "$*"; }
fail() { echo "FAIL: $*" >&2; exit 1; }

venv_args() {
  venv_only=0
  case ${1:-} in
    --venv-only) venv_only=1 ;;
    "") ;;
    *) echo "usage: $0 [--venv-only]" >&2; exit 2 ;;
  esac
  if (( venv_only )) && [[ -z ${VENV:-} ]]; then
    echo "--venv-only needs VENV=DIR (a temporary venv would be removed at once)" >&2; exit 2
  fi
}

ensure_venv() {
  local reqs=$1 dir=$2 want
  want=$(sha256sum "$reqs" | cut -d' ' -f1)
  if [[ ! -x $dir/bin/python || $(cat "$dir/.requirements.sha256" 2>/dev/null) != "$want" ]]; then
    step "venv $dir: pip install -r $reqs"
    python3 -m venv "$dir"
    "$dir/bin/pip" install -q --disable-pip-version-check -r "$reqs"
    echo "$want" > "$dir/.requirements.sha256"
  fi
}
