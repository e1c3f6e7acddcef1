# Shared by every script that starts the server (readme_curl.sh, loadtest.sh,
# schemathesis.sh, faults.sh, sink_timing.sh, and through python_server.sh
# python_examples.sh and generated_client.sh). Source it from the repository
# root. It defines:
#
#   server_start LOG CMD...  runs CMD (the binary and its arguments, in the
#                            caller's environment) with its output in LOG, on
#                            a port the OS picks unless CMD or
#                            MUSCULOPLAN_LISTEN names one; waits until the
#                            server logs its address (text or JSON log: at
#                            least RUST_LOG=info for musculoplan) and answers
#                            GET /healthz with 200; sets `server_pid`, `addr`
#                            (host:port) and `url` (http://addr). A server that
#                            exits or does not answer within 60 s ends the
#                            script (status 1).
#   server_stop              SIGTERM, then waits: returns the server's exit
#                            status
#   at_exit CMD              runs CMD (eval'd, with the script's exit status
#                            in $?) when the script exits
#
# On exit a server still running is stopped (SIGTERM, SIGKILL after 10 s)
# and, after a failure, the end of its log shown; then the at_exit commands
# run, in the order given.

server_pid=
server_log=
addr=
url=
server_exit_hooks=()

at_exit() { server_exit_hooks+=("$1"); }

server_on_exit() {
  local rc=$? hook
  # A failing hook (or the `(exit rc)` that hands it the status) must not
  # end the cleanup early.
  set +e
  if [[ -n $server_pid ]] && kill -0 "$server_pid" 2>/dev/null; then
    kill -TERM "$server_pid" 2>/dev/null || true
    for _ in $(seq 100); do kill -0 "$server_pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$server_pid" 2>/dev/null || true
  fi
  if (( rc != 0 )) && [[ -n $server_log && -f $server_log ]]; then
    echo "--- server log (last 20 lines)" >&2; tail -20 "$server_log" >&2
  fi
  for hook in "${server_exit_hooks[@]}"; do
    (exit "$rc"); eval "$hook"
  done
  exit "$rc"
}
trap server_on_exit EXIT
# A signal ends the script through exit, so that the cleanup runs.
trap 'exit 130' INT
trap 'exit 143' TERM

server_start() {
  local log=$1 listen=${MUSCULOPLAN_LISTEN:-127.0.0.1:0} given= i
  shift
  addr= url=
  for (( i = 1; i <= $#; i++ )); do
    if [[ ${!i} == --listen ]]; then given=$(( i + 1 )); given=${!given}; fi
    if [[ ${!i} == --listen=* ]]; then given=${!i#--listen=}; fi
  done
  if [[ -n $given ]]; then
    listen=
    # A fixed port needs no log line to be found.
    if [[ $given != *:0 ]]; then addr=$given; fi
  fi
  server_log=$log
  if [[ -n $listen ]]; then
    MUSCULOPLAN_LISTEN=$listen "$@" > "$log" 2>&1 &
  else
    "$@" > "$log" 2>&1 &
  fi
  server_pid=$!
  for _ in $(seq 600); do
    if [[ -z $addr ]]; then
      addr=$(grep -oE 'addr("?:"|=)[0-9.]+:[0-9]+' "$log" | head -1 | grep -oE '[0-9.]+:[0-9]+$' || true)
    fi
    if [[ -n $addr ]] && curl -sf -m 1 -o /dev/null "http://$addr/healthz"; then
      url=http://$addr
      return 0
    fi
    kill -0 "$server_pid" 2>/dev/null || {
      echo "the server exited before it answered /healthz" >&2; exit 1
    }
    sleep 0.1
  done
  echo "the server did not answer /healthz within 60 s" >&2; exit 1
}

server_stop() {
  local pid=$server_pid code
  server_pid=
  kill -TERM "$pid"
  wait "$pid" && code=0 || code=$?
  return "$code"
}
