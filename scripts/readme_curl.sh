#!/usr/bin/env bash
# Runs the README's curl examples verbatim against a freshly started server
# and checks each one's HTTP status against the `# expect NNN` line above it.
#
#   scripts/readme_curl.sh [SNIPPET]     (default: README.md)
#
# Uses target/release/musculoplan (built if missing; BIN=... overrides),
# started with no subcommand, as `cargo run --release` would, on a free port
# chosen by the OS (MUSCULOPLAN_LISTEN=127.0.0.1:0). The examples are not
# edited: curl's status goes to stderr through a private .curlrc, and `MP`
# is set to the server's address.
set -euo pipefail
cd "$(dirname "$0")/.."

snippet=${1:-}
if [[ -z $snippet ]]; then
  snippet=README.md
fi
bin=${BIN:-target/release/musculoplan}
if [[ ! -x $bin ]]; then
  cargo build --release --locked
fi

source scripts/lib/server.sh
work=$(mktemp -d)
at_exit 'rm -rf "$work"'

# Every curl of the examples reports its status on stderr, stdout untouched
# (pipes between curls keep working).
printf 'write-out = "%%{stderr}HTTP_STATUS %%{http_code}\\n"\n' > "$work/.curlrc"

RUST_LOG=info server_start "$work/server.log" "$bin"
export MP=$url
echo "server at $MP (pid $server_pid)"

# Collect (expectation, command) pairs from ```sh blocks. A command runs
# from a `curl` line to the line where its quotes balance and no trailing
# backslash continues it.
in_block=0 expect= cmd= ran=0 failed=0
run_one() {
  local status
  if ! MP=$MP CURL_HOME=$work bash -c "$cmd" > "$work/out" 2> "$work/err"; then
    echo "FAIL (exit status) $cmd" >&2; cat "$work/err" >&2; failed=$((failed + 1)); return
  fi
  status=$(grep '^HTTP_STATUS ' "$work/err" | tail -1 | cut -d' ' -f2)
  if [[ $status != "$expect" ]]; then
    echo "FAIL: got $status, expected $expect: $cmd" >&2; head -c 500 "$work/out" >&2; echo >&2
    failed=$((failed + 1))
  elif [[ ! -s $work/out ]]; then
    echo "FAIL: empty body: $cmd" >&2; failed=$((failed + 1))
  else
    echo "ok $status  $(head -1 <<< "$cmd")"
  fi
  ran=$((ran + 1))
}
while IFS= read -r line || [[ -n $line ]]; do
  if [[ $line == '```sh' ]]; then in_block=1; continue; fi
  if [[ $line == '```' ]]; then in_block=0; continue; fi
  (( in_block )) || continue
  if [[ -n $cmd ]]; then
    cmd+=$'\n'"$line"
  elif [[ $line =~ ^#\ expect\ ([0-9]{3})$ ]]; then
    expect=${BASH_REMATCH[1]}; continue
  elif [[ $line == curl* ]]; then
    [[ -n $expect ]] || { echo "no '# expect' before: $line" >&2; exit 1; }
    cmd=$line
  else
    continue
  fi
  quotes=${cmd//[^\']/}
  if [[ $cmd != *\\ ]] && (( ${#quotes} % 2 == 0 )); then
    run_one
    cmd= expect=
  fi
done < "$snippet"

# Graceful shutdown: SIGTERM, and the server exits cleanly.
server_stop && code=0 || code=$?
if (( code != 0 )); then echo "FAIL: server exited with $code after SIGTERM" >&2; failed=$((failed + 1)); fi
grep -q 'shutting down' "$work/server.log" || { echo "FAIL: no shutdown log line" >&2; failed=$((failed + 1)); }

echo "$ran examples from $snippet, $failed failed"
(( ran > 0 && failed == 0 ))
