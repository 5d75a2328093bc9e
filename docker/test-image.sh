#!/usr/bin/env bash
# `make test-image`: builds the image (docker/build.sh: docker where an engine
# answers, podman otherwise) and tests it for real:
#   - the image: non-root user, a HEALTHCHECK, every shared library resolved,
#     no compiler in it; its size is printed;
#   - a container on the host network (a free loopback port through
#     JOINTLIMITS_LISTEN) with a named volume becomes healthy, runs as non-root
#     and has seeded the example sets;
#   - from the host, the Python client (client/python, installed into a venv
#     under build/) and the CLI (build/release's on the host when built, and
#     the image's own through exec) put limit sets and evaluate frames;
#   - after a restart, and in a new container on the same volume, the sets are
#     there with their versions; SIGTERM stops the server with exit code 0;
#   - read-only mode as docker/k8s/ runs it (--read-only-dir on a read-only,
#     ConfigMap-style mount, read-only root filesystem): sets served, writes
#     refused, a kubelet-style ..data swap reloaded with the new versions.
# Containers and the volume are removed at the end, pass or fail.
#
# Environment: JOINTLIMITS_IMAGE (default jointlimits:test),
# JOINTLIMITS_TEST_SKIP_BUILD=1 (test an image already built),
# JOINTLIMITS_CLI (host CLI; default build/release/client/cpp/jointlimits),
# and those of docker/engine.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck source=docker/engine.sh
source docker/engine.sh

image=${JOINTLIMITS_IMAGE:-jointlimits:test}
work=build/docker-test
host_cli=${JOINTLIMITS_CLI:-build/release/client/cpp/jointlimits}
run_id=jl-test-$$-$RANDOM
volume=$run_id-store
containers=()
current=""
passed=0
t0=$SECONDS

# The engine's stderr without podman's complaint that there is no systemd to
# schedule health checks (they are run here explicitly instead).
eng() {
  "${ENGINE[@]}" "$@" 2> >(grep -v 'systemd connection' >&2)
}

pass() {
  passed=$((passed + 1))
  echo "test-image: ok: $*"
}

fail() {
  echo "test-image: FAILED: $*" >&2
  if [[ -n $current ]]; then
    echo "--- logs of $current ---" >&2
    eng logs "$current" 2>&1 | tail -40 >&2 || true
  fi
  echo "test-image: $passed passed, 1 failed"
  exit 1
}

cleanup() {
  local c
  for c in "${containers[@]}"; do
    "${ENGINE[@]}" rm -f -v "$c" >/dev/null 2>&1 || true
  done
  "${ENGINE[@]}" volume rm -f "$volume" >/dev/null 2>&1 || true
}

engine_setup
trap cleanup EXIT
mkdir -p "$work"

# --- the image -----------------------------------------------------------------
if [[ -z ${JOINTLIMITS_TEST_SKIP_BUILD:-} ]]; then
  b0=$SECONDS
  docker/build.sh --tag "$image" || fail "docker/build.sh"
  pass "image $image built in $((SECONDS - b0)) s"
fi
size=$(eng image inspect --format '{{.Size}}' "$image") || fail "no image $image"
echo "test-image: image size: $((size / 1000000)) MB ($size bytes)"

user=$(eng image inspect --format '{{.Config.User}}' "$image")
[[ -n $user && ${user%%:*} != 0 && ${user%%:*} != root ]] || fail "image user is '$user' (root)"
pass "image runs as user $user"

hc=$(eng image inspect --format '{{json .Config.Healthcheck}}' "$image")
[[ $hc == *jointlimits-healthcheck* ]] || fail "no HEALTHCHECK in the image ($hc)"
pass "HEALTHCHECK: $hc"

# Inside the image, without starting the server.
in_image() { eng run --rm --network host --entrypoint /bin/sh "$image" -c "$1"; }

unresolved=$(in_image 'ldd /usr/local/bin/jointlimits-server /usr/local/bin/jointlimits | grep "not found" || true')
[[ -z $unresolved ]] || fail "unresolved shared libraries: $unresolved"
pass "every shared library of jointlimits-server and jointlimits resolves"

compilers=$(in_image '
  for c in gcc g++ cc c++ cpp clang clang++ c89 c99 tcc x86_64-linux-gnu-gcc x86_64-linux-gnu-g++ \
           x86_64-linux-gnu-gcc-12 x86_64-linux-gnu-g++-12 gcc-12 g++-12 ld as; do
    command -v "$c" || true
  done
  ls /usr/lib/gcc/*/*/cc1 /usr/lib/gcc/*/*/cc1plus /usr/libexec/gcc 2>/dev/null || true
  dpkg-query -W -f "\${Package}\n" | grep -E "^(gcc|g\+\+|cpp|clang|llvm|binutils|build-essential|libgcc-[0-9]+-dev|libstdc\+\+-[0-9]+-dev)" | grep -v -- "-base$" || true')
[[ -z $compilers ]] || fail "the image carries a compiler or toolchain: $(echo $compilers)"
pass "no compiler, assembler, linker or toolchain package in the image"

not_listed=$(in_image 'cat /usr/share/jointlimits/runtime-packages-not-in-install-deps.txt 2>/dev/null || true')
if [[ -n $not_listed ]]; then
  echo "test-image: note: scripts/install-deps.sh --runtime lacks (the Dockerfile installed them): $not_listed"
fi

# --- the host's clients ----------------------------------------------------------
venv=$work/venv
if [[ ! -x $venv/bin/python ]]; then
  python3 -m venv "$venv" || fail "python3 -m venv $venv"
fi
"$venv/bin/python" -m pip install -q --disable-pip-version-check ./client/python \
  || fail "pip install ./client/python"
pass "python client installed into $venv"

if [[ -x $host_cli ]]; then
  cli_desc="host CLI $host_cli"
else
  cli_desc="the image's CLI (no $host_cli: run make test first to also test the host's)"
  host_cli=""
fi
# The CLI: the host's, or the one in the current container. Files go through
# stdin/stdout, so both take the same arguments.
cli() {
  if [[ -n $host_cli ]]; then
    "$host_cli" --addr "$addr" --timeout 10 "$@"
  else
    eng exec -i "$current" jointlimits --addr "$addr" --timeout 10 "$@"
  fi
}
image_cli() { eng exec "$current" jointlimits --addr "$addr" --timeout 10 "$@" </dev/null; }

free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
port=$(free_port)
addr=127.0.0.1:$port
# The containers share the host's network: the image's metrics default
# (0.0.0.0:9464) would collide with other servers on this machine.
metrics_addr=127.0.0.1:$(free_port)

wait_healthy() {
  local c=$1 deadline=$((SECONDS + 90)) state
  while ((SECONDS < deadline)); do
    state=$(eng inspect --format '{{.State.Status}}' "$c" 2>/dev/null || echo gone)
    [[ $state == running || $state == created || $state == configured ]] || fail "container $c is $state"
    if [[ $ENGINE_KIND == podman ]]; then
      # Podman schedules health checks with systemd timers; without systemd,
      # run the image's check now (it updates the container's health).
      eng healthcheck run "$c" >/dev/null 2>&1 && return 0
    else
      [[ $(eng inspect --format '{{.State.Health.Status}}' "$c") == healthy ]] && return 0
    fi
    sleep 1
  done
  fail "container $c not healthy within 90 s"
}

start_container() {
  local name=$1
  containers+=("$name")
  current=$name
  eng run -d --name "$name" --network host \
    -e JOINTLIMITS_LISTEN="$addr" -e JOINTLIMITS_METRICS_LISTEN="$metrics_addr" \
    -v "$volume:/var/lib/jointlimits" "$image" >/dev/null \
    || fail "run $name"
  wait_healthy "$name"
  pass "container $name healthy on $addr"
}

# --- the image's own defaults: 0.0.0.0:50051, in a network namespace of its own
# (--network none: nothing published), health through its HEALTHCHECK --------------
containers+=("$run_id-defaults")
current=$run_id-defaults
eng run -d --name "$current" --network none "$image" >/dev/null || fail "run $current"
wait_healthy "$current"
out=$(eng exec "$current" jointlimits --addr 127.0.0.1:50051 list) || fail "image CLI list on the defaults"
[[ $out == *human_skeleton* ]] || fail "the defaults do not serve the seeded examples: $out"
eng logs "$current" 2>&1 | grep -q 'metrics: Prometheus text format on http://0.0.0.0:9464/metrics' \
  || fail "the defaults do not serve metrics on 0.0.0.0:9464: $(eng logs "$current" 2>&1 | tail -5)"
pass "image defaults: healthy on 0.0.0.0:50051 (plaintext), metrics on 0.0.0.0:9464, the examples seeded into /var/lib/jointlimits"
eng rm -f -v "$current" >/dev/null
current=""

eng volume create "$volume" >/dev/null || fail "volume create $volume"

# --- first container ---------------------------------------------------------------
start_container "$run_id-a"

uids=$(eng exec "$current" sh -c 'grep "^Uid:" /proc/1/status; tr "\0" " " < /proc/1/cmdline')
echo "$uids" | grep -q jointlimits-server || fail "PID 1 is not the server: $uids"
echo "$uids" | awk '/^Uid:/ { for (i = 2; i <= 5; i++) if ($i == 0) exit 1 }' \
  || fail "the server runs as root: $uids"
pass "the server is PID 1 and not root ($(echo "$uids" | head -1 | tr -s '\t ' ' '))"

"$venv/bin/python" docker/image_smoke.py "$addr" write || fail "python client (write)"
pass "python client: seed listed, put with versions and CAS, evaluate, clamp, stream"

metrics=$(python3 -c 'import sys, urllib.request; print(urllib.request.urlopen(sys.argv[1], timeout=10).read().decode())' \
  "http://$metrics_addr/metrics") || fail "GET http://$metrics_addr/metrics"
for want in 'jointlimits_build_info{' 'grpc_server_handled_total{' 'process_resident_memory_bytes '; do
  [[ $metrics == *"$want"* ]] || fail "no $want in the metrics"
done
echo "$metrics" | grep -Eq '^jointlimits_frames_evaluated_total\{limit_set="[a-z_]+"\} [1-9]' \
  || fail "no frames counted in the metrics: $(echo "$metrics" | grep jointlimits_frames)"
pass "metrics on $metrics_addr: build info, gRPC and jointlimits_ counters, process gauges"

cat > "$work/docker_cli.json" <<'EOF'
{"name": "docker_cli", "joints": [
  {"joint": "l_knee", "ellipse": {"halfAngleXDeg": 5, "halfAngleYDeg": 140},
   "twist": {"minDeg": -10, "maxDeg": 10}},
  {"joint": "l_elbow", "ellipse": {"halfAngleXDeg": 10, "halfAngleYDeg": 145},
   "twist": {"minDeg": -80, "maxDeg": 90}}]}
EOF
cat > "$work/poses.csv" <<'EOF'
frame,joint,x,y,z,w
0,l_knee,0,0,0,1
0,l_elbow,0.7071068,0,0,0.7071068
1,l_knee,0,0.7071068,0,0.7071068
1,l_elbow,0,0,0,1
EOF
out=$(cli put /dev/stdin < "$work/docker_cli.json") || fail "CLI put: $out"
[[ $out == *"version 1"* ]] || fail "CLI put said: $out"
pass "CLI put ($cli_desc): $out"

rc=0
cli check --set docker_cli --in - --out - < "$work/poses.csv" > "$work/result.csv" || rc=$?
[[ $rc == 1 ]] || fail "CLI check exit code $rc, want 1 (a rotation outside)"
statuses=$(awk -F, 'NR > 1 { printf "%s ", $7 }' "$work/result.csv")
[[ $statuses == "0 0 1 0 " ]] || fail "CLI check statuses '$statuses', want '0 0 1 0': $(cat "$work/result.csv")"
pass "CLI check: exit 1, statuses $statuses"

cli clamp --set docker_cli --in - --out - < "$work/poses.csv" > "$work/clamped.csv" \
  || fail "CLI clamp"
rc=0
cli check --set docker_cli --in - --out - < "$work/clamped.csv" > "$work/reclamped.csv" || rc=$?
[[ $rc == 0 || $rc == 1 ]] || fail "CLI check of the clamped poses: exit $rc"
# On the boundary: inside, or outside by float rounding only.
worst=$(awk -F, 'NR > 1 { if ($8 > m) m = $8; if ($9 > m) m = $9 } END { printf "%.3g", m + 0 }' "$work/reclamped.csv")
awk -v w="$worst" 'BEGIN { exit !(w < 0.001) }' || fail "clamped poses still outside by $worst deg"
pass "CLI clamp: the clamped poses lie on the boundary (worst excess $worst deg)"

list=$(image_cli list) || fail "image CLI list"
for n in docker_cli docker_smoke human_skeleton; do
  [[ $list == *$n* ]] || fail "image CLI list lacks $n: $list"
done
pass "image CLI (exec) lists docker_cli, docker_smoke, human_skeleton"

# --- restart: the same container, then a new one on the same volume ---------------
eng restart -t 30 "$current" >/dev/null || fail "restart"
wait_healthy "$current"
pass "restarted $current, healthy again"
"$venv/bin/python" docker/image_smoke.py "$addr" verify || fail "python client (verify after restart)"
out=$(cli get docker_cli </dev/null) || fail "CLI get after restart"
[[ $out == *'"version": "1"'* || $out == *'"version":"1"'* || $out == *'version: 1'* ]] \
  || fail "CLI get docker_cli after restart: $out"
pass "after restart: docker_smoke version 2, docker_cli version 1, evaluation as before"

eng stop -t 30 "$current" >/dev/null || fail "stop"
code=$(eng inspect --format '{{.State.ExitCode}}' "$current")
[[ $code == 0 ]] || fail "the server exited with $code on SIGTERM"
pass "SIGTERM: the server drained and exited 0"
eng rm -f "$current" >/dev/null

start_container "$run_id-b"
"$venv/bin/python" docker/image_smoke.py "$addr" verify || fail "python client (verify in a new container)"
image_cli health >/dev/null || fail "image CLI health"
pass "a new container on the same volume has both sets with their versions"

eng rm -f -v "$current" >/dev/null

# --- read-only mode as docker/k8s runs it: a ConfigMap-style directory ------------
# (the kubelet's layout: KEY -> ..data/KEY, ..data -> ..VERSION, updated by one
# rename of ..data), mounted read-only, on a read-only root filesystem.
cm=$work/configmap
[[ -n $work ]] || fail "no work directory"
rm -rf "$cm" && mkdir -p "$cm/..v1" "$cm/..v2"
"$venv/bin/python" - "$cm" <<'EOF' || fail "writing the ConfigMap directories"
import json, sys
sys.path.insert(0, "docker")
import image_smoke
cm = sys.argv[1]
s = json.load(open("examples/human_skeleton.json"))
json.dump(dict(s, version="1"), open(f"{cm}/..v1/human_skeleton.json", "w"))
json.dump(dict(s, version="2"), open(f"{cm}/..v2/human_skeleton.json", "w"))
json.dump(dict(image_smoke.SMOKE, version="7"), open(f"{cm}/..v2/docker_smoke.json", "w"))
EOF
ln -s ..v1 "$cm/..data"
ln -s ..data/human_skeleton.json "$cm/human_skeleton.json"
chmod -R a+rX "$cm"
containers+=("$run_id-ro")
current=$run_id-ro
eng run -d --name "$current" --network host --read-only --tmpfs /tmp \
  -e JOINTLIMITS_LISTEN="$addr" -e JOINTLIMITS_RELOAD_INTERVAL_S=0.2 \
  -e JOINTLIMITS_METRICS_LISTEN=off \
  -v "$(pwd)/$cm:/etc/jointlimits/limit-sets:ro" \
  "$image" --read-only-dir /etc/jointlimits/limit-sets >/dev/null || fail "run $current"
wait_healthy "$current"
"$venv/bin/python" docker/image_smoke.py "$addr" ro-initial || fail "python client (read-only)"
pass "read-only mode (--read-only-dir on a ConfigMap-style mount): served, Put and Delete refused"
ln -s ..v2 "$cm/..data_tmp" && mv -T "$cm/..data_tmp" "$cm/..data"
ln -s ..data/docker_smoke.json "$cm/docker_smoke.json"
rm -rf "$cm/..v1"
"$venv/bin/python" docker/image_smoke.py "$addr" ro-updated || fail "python client (read-only, after the update)"
pass "read-only mode: the swapped directory reloaded (human_skeleton v2, docker_smoke v7)"

echo "test-image: image $image, $((size / 1000000)) MB; took $((SECONDS - t0)) s with $cli_desc"
echo "test-image: $passed passed, 0 failed"
