#!/usr/bin/env bash
# Builds the container image of docker/Dockerfile around the locally built
# binary and checks it the way `docker run` / `docker stop` would use it:
#
#   scripts/container_smoke.sh [--install-only]
#
# No Docker engine and no image registry are reachable here, so:
#   * the image is the Dockerfile's `prebuilt` target (the same runtime
#     settings as the default target, with the binary copied in rather than
#     compiled in a Rust image), built by buildah;
#   * its base (RUNTIME_BASE) is made locally in place of
#     gcr.io/distroless/cc-debian12:nonroot: the binary's shared-library
#     closure (what `ldd` lists, taken from this Debian 12 host, i.e. the
#     glibc and libgcc that distroless cc-debian12 ships too) plus the files
#     distroless's layout provides that the service relies on: /etc/passwd
#     and /etc/group with nonroot = 65532:65532, /home/nonroot, /tmp 1777.
#     It has no ca-certificates, tzdata, libssl or libstdc++ (the binary
#     needs none of them);
#   * podman runs it (vfs storage, runc, cgroupfs: what works on these VMs),
#     with compose.yaml's hardening (read-only root, no capabilities,
#     no-new-privileges) and a published loopback port.
#
# Checks: /healthz, /readyz, a Fig. 4 plan through the published port, the
# process's uid inside the container (the Dockerfile's USER), the image's
# HEALTHCHECK command run inside the container, JSON logs, and SIGTERM
# draining: `podman stop` during an in-flight request (a robustness study)
# lets it answer 200 and the container exit 0 within the stop timeout, the
# server's log showing the shutdown begin before the request finished.
#
# Binary: BIN=... or $CARGO_TARGET_DIR/release/musculoplan (built if
# missing). Installs buildah, podman and runc with apt-get if missing;
# --install-only stops there (CI installs them while the tests run).
# Everything it creates (storage, containers, images) lives in one
# temporary directory, removed on exit.
set -euo pipefail
cd "$(dirname "$0")/.."

install_only=0
case ${1:-} in
  --install-only) install_only=1 ;;
  "") ;;
  *) echo "usage: $0 [--install-only]" >&2; exit 2 ;;
esac

STOP_TIMEOUT=${STOP_TIMEOUT:-30}
started_at=$SECONDS
step() { printf '== [%3ds] %s\n' $((SECONDS - started_at)) "$*"; }
fail() { echo "FAIL: $*" >&2; exit 1; }

# ---------------------------------------------------------------- tools
missing=()
for tool in buildah podman runc curl jq; do
  command -v "$tool" >/dev/null || missing+=("$tool")
done
if (( ${#missing[@]} )); then
  step "apt-get install ${missing[*]}"
  apt-get update -qq
  # netavark + iptables publish the port for rootful podman; uidmap and
  # containers-common are what buildah and podman need besides themselves.
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    "${missing[@]}" netavark aardvark-dns iptables uidmap golang-github-containers-common >/dev/null
fi
(( install_only )) && exit 0

bin=${BIN:-${CARGO_TARGET_DIR:-target}/release/musculoplan}
if [[ ! -x $bin ]]; then
  step "cargo build --release (no $bin)"
  cargo build --release --locked --bin musculoplan
fi
[[ -x $bin ]] || fail "no binary at $bin"

# ------------------------------------------------------------ workspace
work=$(mktemp -d)
tag=smoke-$$
base_image=localhost/musculoplan-base:$tag
image=localhost/musculoplan:$tag
ctr=musculoplan-$tag
# A private store: nothing touches the machine's own images or containers,
# and removing the directory removes every layer.
store=(--root "$work/storage" --runroot "$work/run" --storage-driver vfs)
bh() { buildah "${store[@]}" "$@"; }
pm() {
  podman "${store[@]}" --runtime runc --cgroup-manager cgroupfs \
    --events-backend file --tmpdir "$work/podman-tmp" "$@"
}
# podman's lock file lives in /dev/shm whatever the store: removed on exit
# unless it was there before (another podman user's).
lock=/dev/shm/libpod_lock
[[ -e $lock ]] && own_lock=0 || own_lock=1
curl_pids=()
cleanup() {
  local rc=$?
  set +e
  for p in "${curl_pids[@]}"; do kill "$p" 2>/dev/null; done
  if (( rc != 0 )) && [[ -d $work/storage ]]; then
    echo "--- container log (last 40 lines)" >&2
    pm logs --tail 40 "$ctr" 2>&1 | sed 's/^/  /' >&2
  fi
  pm rm -f -t 0 "$ctr" >/dev/null 2>&1
  pm rmi -f "$image" "$base_image" >/dev/null 2>&1
  bh rm --all >/dev/null 2>&1
  # Leftover mounts (a container's /dev/shm) must go before rm -rf.
  grep -o " $work/[^ ]*" /proc/mounts | sort -r | while read -r m; do umount -l "$m"; done
  rm -rf "$work"
  (( own_lock )) && rm -f "$lock"
  exit "$rc"
}
trap cleanup EXIT
# A signal ends the script through exit, so that cleanup runs.
trap 'exit 130' INT
trap 'exit 143' TERM
mkdir -p "$work/podman-tmp"
# netavark, not CNI: Debian's podman ships a CNI config whose plugins are
# only recommended, and buildah warns about every missing one otherwise.
printf '[network]\nnetwork_backend = "netavark"\n' > "$work/containers.conf"
export CONTAINERS_CONF=$work/containers.conf

# ------------------------------------------------------------ base image
step "base image: $bin's library closure + distroless's user layout"
root=$work/base/rootfs
mkdir -p "$root"/{etc,tmp,home/nonroot,usr/local/bin}
chmod 1777 "$root/tmp"
chown 65532:65532 "$root/home/nonroot"
chmod 700 "$root/home/nonroot"
# ldd prints "name => /path (addr)" for libraries and "/path (addr)" for the
# loader; each is copied to the path the loader looks it up at.
libs=$(ldd "$bin" | awk '$2 == "=>" && $3 ~ /^\// { print $3 } $1 ~ /^\// { print $1 }')
[[ -n $libs ]] || fail "ldd found no libraries for $bin (static binary?)"
for lib in $libs; do
  mkdir -p "$root$(dirname "$lib")"
  cp -L "$lib" "$root$lib"
done
echo "  libraries: $(tr '\n' ' ' <<< "$libs")"
cat > "$root/etc/passwd" <<'EOF'
root:x:0:0:root:/root:/sbin/nologin
nobody:x:65534:65534:nobody:/nonexistent:/sbin/nologin
nonroot:x:65532:65532:nonroot:/home/nonroot:/sbin/nologin
EOF
cat > "$root/etc/group" <<'EOF'
root:x:0:
nobody:x:65534:
nonroot:x:65532:
EOF
cp /etc/os-release "$root/etc/os-release"
# ADD of a local tar unpacks it with the owners recorded in it, which COPY
# of a directory would reset to root.
tar -C "$root" --numeric-owner -cf "$work/base/rootfs.tar" .
printf 'FROM scratch\nADD rootfs.tar /\n' > "$work/base/Containerfile"
bh bud --quiet --format docker --isolation chroot \
  -f "$work/base/Containerfile" -t "$base_image" "$work/base" >/dev/null

# ----------------------------------------------------------- image
step "image: docker/Dockerfile --target prebuilt on $base_image"
mkdir -p "$work/ctx"
cp "$bin" "$work/ctx/musculoplan"
# --format docker: the OCI format has no HEALTHCHECK, buildah would drop it.
bh bud --quiet --format docker --isolation chroot --target prebuilt \
  --build-arg RUNTIME_BASE="$base_image" \
  -f docker/Dockerfile -t "$image" "$work/ctx" >/dev/null
user=$(pm image inspect -f '{{.Config.User}}' "$image")
[[ $user == nonroot:nonroot ]] || fail "image user is '$user', expected nonroot:nonroot"
health_cmd=$(pm image inspect -f '{{json .Config.Healthcheck.Test}}' "$image")
[[ $health_cmd == '["CMD","/usr/local/bin/musculoplan","healthcheck"]' ]] \
  || fail "image health check is $health_cmd"
echo "  $image: $(pm image inspect -f '{{.Size}}' "$image") bytes, user $user"

# ----------------------------------------------------------- run
step "run: read-only, no capabilities, port 8080 on a free loopback port"
# The image's health check stays (podman healthcheck run uses it below),
# but its schedule would be a systemd timer, and there is no systemd here.
# The limits on open files and processes: podman's defaults (1048576 and
# more) are above what these VMs let root grant (no CAP_SYS_RESOURCE), and
# runc then refuses to start the container. The host's own open-files hard
# limit is always allowed; a thousand processes of the container's user
# are plenty for the server (a few dozen threads).
export DISABLE_HC_SYSTEMD=true
nofile=$(ulimit -Hn)
nproc=1000
pm run -d --name "$ctr" -p 127.0.0.1::8080 \
  --read-only --cap-drop ALL --security-opt no-new-privileges \
  --ulimit "nofile=$nofile:$nofile" --ulimit "nproc=$nproc:$nproc" \
  "$image" >/dev/null
hostport=$(pm port "$ctr" 8080/tcp)
[[ $hostport =~ ^127\.0\.0\.1:[0-9]+$ ]] || fail "published port is '$hostport'"
mp=http://$hostport
for _ in $(seq 1 100); do
  curl -sf -o /dev/null "$mp/healthz" && break
  [[ $(pm inspect -f '{{.State.Running}}' "$ctr") == true ]] || fail "container exited"
  sleep 0.2
done
echo "  listening on $mp"

# ----------------------------------------------------------- checks
step "GET /healthz, GET /readyz"
curl -sf "$mp/healthz" | jq -e '.status == "ok"' >/dev/null || fail "/healthz"
curl -sf "$mp/readyz" | jq -e '.status == "ready"' >/dev/null || fail "/readyz"

step "POST /v1/plan with GET /v1/scenarios/fig4"
curl -sf "$mp/v1/scenarios/fig4" > "$work/fig4.json" || fail "GET /v1/scenarios/fig4"
code=$(curl -s -o "$work/plan.json" -w '%{http_code}' -H 'content-type: application/json' \
  --data-binary @"$work/fig4.json" "$mp/v1/plan")
[[ $code == 200 ]] || { head -c 500 "$work/plan.json" >&2; fail "POST /v1/plan: $code"; }
# The shaped plan of Fig. 4 settles on its goal: under 1 mm of final error,
# six finite non-negative tensions.
jq -e '(.metrics.final_error | isnormal or . == 0) and .metrics.final_error < 1e-3
       and (.tension | length == 6 and all(. >= 0))' "$work/plan.json" >/dev/null \
  || fail "plan response: $(jq -c '{metrics, tension}' "$work/plan.json")"
echo "  final_error $(jq .metrics.final_error "$work/plan.json") m"

step "process user"
pid=$(pm inspect -f '{{.State.Pid}}' "$ctr")
uids=$(awk '/^Uid:/ { print $2, $3, $4, $5 }' "/proc/$pid/status")
gids=$(awk '/^Gid:/ { print $2, $3, $4, $5 }' "/proc/$pid/status")
[[ $uids == "65532 65532 65532 65532" && $gids == "65532 65532 65532 65532" ]] \
  || fail "the server runs as uid $uids, gid $gids; expected nonroot (65532)"
caps=$(awk '/^CapEff:/ { print $2 }' "/proc/$pid/status")
[[ $caps == 0000000000000000 ]] || fail "effective capabilities $caps"
echo "  uid/gid 65532 (nonroot), no capabilities"

step "HEALTHCHECK inside the container"
health=$(pm healthcheck run "$ctr" 2>&1) || fail "podman healthcheck run: $health"
echo "  ${health:-healthy}"

step "JSON logs"
pm logs "$ctr" 2> "$work/log.err" > "$work/log.out"
cat "$work/log.err" >> "$work/log.out"
jq -e -s 'length > 0' "$work/log.out" >/dev/null || fail "log lines are not JSON: $(head -3 "$work/log.out")"

step "SIGTERM draining: podman stop -t $STOP_TIMEOUT during a robustness study"
# A request that computes for seconds, not milliseconds (100 plants, each a
# 60 s simulation: about 2 s in a release build, more in a debug one), so
# that the signal surely lands while it runs; the log below proves it did.
slow='{"start":[0.2,0.4],"goal":[-0.2,0.2],"simulate":{"duration":60.0,"dt":0.01},
       "robustness":{"samples":100,"seed":1}}'
curl -s -o "$work/slow.json" -w '%{http_code}' --max-time 120 \
  -H 'content-type: application/json' -d "$slow" "$mp/v1/robustness" > "$work/slow.code" &
curl_pids+=($!)
busy=0
for _ in $(seq 1 200); do
  busy=$(curl -s "$mp/readyz" | jq '.lanes.study.busy') || busy=0
  (( busy > 0 )) && break
  sleep 0.05
done
(( busy > 0 )) || fail "the study never showed up as busy in /readyz"
t0=$(date +%s%N)
pm stop -t "$STOP_TIMEOUT" "$ctr" >/dev/null
stop_ms=$((($(date +%s%N) - t0) / 1000000))
wait "${curl_pids[0]}" || true
curl_pids=()
code=$(cat "$work/slow.code")
[[ $code == 200 ]] || fail "the in-flight study got '$code' across the stop: $(head -c 300 "$work/slow.json" 2>/dev/null)"
jq -e '.methods.shaped.final_error.p50 | isnormal' "$work/slow.json" >/dev/null \
  || fail "in-flight study body: $(head -c 300 "$work/slow.json")"
exit_code=$(pm inspect -f '{{.State.ExitCode}}' "$ctr")
[[ $exit_code == 0 ]] || fail "container exit code $exit_code after SIGTERM"
(( stop_ms < STOP_TIMEOUT * 1000 )) || fail "stop took ${stop_ms} ms, the timeout was ${STOP_TIMEOUT} s"
# The order in the server's own log: the shutdown began before the study
# finished (RFC 3339 UTC timestamps of one format compare as strings).
pm logs "$ctr" > "$work/log.out" 2>&1
order=$(jq -r -s '
  (map(select(.fields.message // "" | startswith("shutting down"))) | first | .timestamp) as $down
  | (map(select(.fields.message == "finished processing request"
                and .span.uri == "/v1/robustness")) | first | .timestamp) as $done
  | if $down == null or $done == null then "missing: shutdown \($down), study \($done)"
    elif $down < $done then "ok" else "the study finished at \($done), before the shutdown at \($down)" end
' "$work/log.out")
[[ $order == ok ]] || fail "draining not shown by the log: $order"
echo "  shutdown began while the study ran; it answered 200; exit 0 ${stop_ms} ms after the signal"

step "container smoke test passed"
