#!/usr/bin/env bash
# The ROS 2 sink (`musculoplan bridge --sink ros2:///...`) against an
# independent DDS implementation, Eclipse Cyclone DDS (PyPI `cyclonedds`,
# whose wheel bundles the C library):
#
#   scripts/ros2_interop.sh [--venv-only]
#
# A venv gets scripts/ros2_interop/requirements.txt (VENV=DIR keeps and
# reuses one; by default it is temporary). The binary is BIN (default: a
# debug build with `--features ros2`). Then, inside a private network
# namespace (`unshare -n`: only its own loopback, with multicast routed to
# it, so that no discovery traffic can reach the host's interfaces),
# scripts/ros2_interop/interop.py starts the server, a Cyclone DDS
# subscriber and the bridge, runs an execution, and checks that the
# subscriber received every journalled frame in order, between the startup
# and the shutdown safe set-points. Needs root (or CAP_SYS_ADMIN) for the
# namespace. --venv-only (with VENV) only prepares the venv, so that CI can
# download the package while the tests run.
set -euo pipefail
cd "$(dirname "$0")/.."

source scripts/lib/python_server.sh "$@"
# The server runs inside the namespace, started by interop.py: on a failure
# show its log and the bridge's.
cleanup() {
  local rc=$?
  if (( rc != 0 )); then
    for log in server bridge; do
      if [[ -f $work/$log.log ]]; then
        echo "--- $log log (last 20 lines)" >&2; tail -20 "$work/$log.log" >&2
      fi
    done
  fi
  rm -rf "$work"
  exit "$rc"
}

prepare_venv scripts/ros2_interop/requirements.txt
py=$venv/bin/python
(( venv_only )) && exit 0

bin=${BIN:-}
if [[ -z $bin ]]; then
  step "cargo build --locked --features ros2 --bin musculoplan"
  cargo build --locked --features ros2 --bin musculoplan
  bin=${CARGO_TARGET_DIR:-target}/debug/musculoplan
fi
[[ -x $bin ]] || fail "no binary at $bin"
bin=$(realpath "$bin")

# ------------------------------------------------------- the namespace
# Everything below runs in a new network namespace: its loopback up, with
# multicast enabled and 224.0.0.0/4 routed to it (DDS discovery), and no
# other interface. It ends with the script's last process.
step "interop in a private network namespace: server, bridge --sink ros2://, Cyclone DDS subscriber"
unshare -n sh -c '
  set -e
  ip link set lo up
  ip link set lo multicast on
  ip route add 224.0.0.0/4 dev lo
  n=$(ip -o link show | wc -l)
  [ "$n" -eq 1 ] || { echo "the namespace has $n interfaces, expected only lo" >&2; exit 1; }
  exec "$0" scripts/ros2_interop/interop.py "$1" "$2"
' "$py" "$bin" "$work" || fail "the ROS 2 interop check failed"
step "ros2 interop passed"
