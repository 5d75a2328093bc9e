#!/usr/bin/env bash
# Regenerates bench/RESULTS.md and bench/plots/*.png from measurements taken
# on this machine, in one command:
#
#   bench/report.sh                 # measure everything (~12 min), then render
#   bench/report.sh --quick         # shorter runs, one repeat (~4 min)
#   bench/report.sh --kernel        # the kernel only (~3 min, best of 5), then render
#                                   # with the service's data kept as it is
#   bench/report.sh --render-only   # re-render from bench/plots/data/
#   bench/report.sh --speed-only    # re-measure only the speed rule's figures
#                                   # (~3 min), keep the rest, render
#
# Environment: BUILD (default build/release: where bench/jointlimits-bench,
# bench/load/jointlimits-load, bench/load/jointlimits-null-server and
# server/jointlimits-server are), SERVER (default $BUILD/server/jointlimits-server),
# GHZ (default: ghz on PATH or in $(go env GOPATH)/bin; the cross-check is
# skipped without it), SERVER_CPU / CLIENT_CPU (default 1 / 0).
#
# What it runs (raw output kept in bench/plots/data/):
#   1. jointlimits-bench, JSON (kernel.json), pinned to SERVER_CPU; its
#      ratio table on stderr -> kernel_ratios.txt.
#   2. jointlimits-load, spawning jointlimits-null-server and
#      jointlimits-server (server on SERVER_CPU, generator on CLIENT_CPU),
#      each scenario on both in turn (load.jsonl): the headline scenarios
#      (repeated, medians reported), a batch-size sweep, a small S/W/B grid
#      for the best frames/s; the speed rule at B = 64 with and without
#      timestamps (load_speed.jsonl).
#   3. perf record of the real server under two loads (perf_*.txt).
#   4. ghz against the real server, next to jointlimits-load on the same
#      scenario (ghz_*.json, load_ghz.jsonl).
#   5. bench/load/report.py renders RESULTS.md and the plots (matplotlib).
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${BUILD:-$ROOT/build/release}
case "$BUILD" in /*) ;; *) BUILD=$ROOT/$BUILD ;; esac
SERVER=${SERVER:-$BUILD/server/jointlimits-server}
LOAD=$BUILD/bench/load/jointlimits-load
NULL=$BUILD/bench/load/jointlimits-null-server
KBENCH=${KBENCH:-$BUILD/bench/jointlimits-bench}
SERVER_CPU=${SERVER_CPU:-1}
CLIENT_CPU=${CLIENT_CPU:-0}
DATA=$ROOT/bench/plots/data
# Debian's python3 (python3-matplotlib), not whatever python3 is first on PATH.
PY=${PYTHON:-$( [[ -x /usr/bin/python3 ]] && echo /usr/bin/python3 || command -v python3 )}
MODE=full
for a in "$@"; do
  case "$a" in
    --quick) MODE=quick ;;
    --kernel) MODE=kernel ;;
    --render-only) MODE=render ;;
    --speed-only) MODE=speed ;;
    -h|--help) sed -n '2,31p' "$0"; exit 0 ;;
    *) echo "report.sh: unknown argument $a" >&2; exit 2 ;;
  esac
done

# The kernel's benchmark, pinned to SERVER_CPU: kernel.json (its JSON),
# kernel_console.txt, kernel_ratios.txt (its ratio table, stderr).
run_kernel() {  # min_time repetitions
  echo "report.sh: jointlimits-bench" >&2
  # JSON through --benchmark_out: jointlimits-bench looks for
  # --benchmark_format=json only after benchmark::Initialize has consumed it,
  # so that flag alone still prints the console table.
  taskset -c "$SERVER_CPU" "$KBENCH" --benchmark_out="$DATA/kernel.json" \
    --benchmark_out_format=json --benchmark_color=false \
    --benchmark_min_time="$1" --benchmark_repetitions="$2" \
    > "$DATA/kernel_console.txt" 2> "$DATA/kernel_ratios.txt"
}

if [[ $MODE == kernel ]]; then
  [[ -x $KBENCH ]] || { echo "report.sh: $KBENCH missing: build first (cmake --build $BUILD)" >&2; exit 1; }
  mkdir -p "$DATA"
  before=$(cut -d' ' -f1-3 /proc/loadavg)
  run_kernel 0.3 5
  {
    echo "date=$(date -u +%Y-%m-%dT%H:%M:%SZ)"
    echo "commit=$(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || echo none)$(git -C "$ROOT" diff --quiet HEAD -- core bench ':!bench/plots' ':!bench/RESULTS.md' 2>/dev/null || echo '+local changes')"
    echo "loadavg_before=$before"
    echo "loadavg_after=$(cut -d' ' -f1-3 /proc/loadavg)"
    echo "motion_joints=$(sed -n 's/.*real motion (\([0-9]*\) joints.*/\1/p' "$DATA/kernel_ratios.txt" | head -1)"
  } > "$DATA/kernel_machine.txt"
elif [[ $MODE != render ]]; then
  for f in "$SERVER" "$LOAD" "$NULL" "$KBENCH"; do
    [[ -x $f ]] || { echo "report.sh: $f missing: build first (cmake --build $BUILD)" >&2; exit 1; }
  done
  if [[ $MODE == quick ]]; then REPEAT=1; DUR=1.5; WARM=0.5; SDUR=1; KMIN=0.1
  else REPEAT=4; DUR=3; WARM=0.7; SDUR=2.5; KMIN=0.3; fi
  KREP=$([[ $MODE == quick ]] && echo 1 || echo 3)
fi

# The speed rule's cost at B = 64, with and without timestamps, on the same
# batches (motion=walk: a limb turning at 120 deg/s), into load_speed.jsonl.
speed_load() {
  local sc=""
  for c in 0 1; do
    for t in 0 1; do sc+="S=1,W=8,B=64,J=30,clamp=$c,T=$t,motion=walk;"; done
  done
  echo "report.sh: jointlimits-load speed" >&2
  "$LOAD" --spawn "null=$NULL" --spawn "real=$SERVER" \
    --server-cpu "$SERVER_CPU" --client-cpu "$CLIENT_CPU" \
    --json --tag speed --repeat "$REPEAT" --duration "$DUR" --warmup "$WARM" \
    --scenarios "$sc" > "$DATA/load_speed.jsonl"
}

if [[ $MODE == speed ]]; then
  # Only the speed rule's figures, in files of their own (and their own
  # machine_speed.txt); the rest of the data stays as measured.
  mkdir -p "$DATA"
  rm -f "$DATA/kernel_speed.json" "$DATA/load_speed.jsonl" "$DATA/machine_speed.txt"
  {
    echo "date=$(date -u +%Y-%m-%dT%H:%M:%SZ)"
    echo "commit=$(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || echo none)$(git -C "$ROOT" diff --quiet HEAD -- server core 2>/dev/null || echo '+local changes')"
    echo "loadavg_before=$(cut -d' ' -f1-3 /proc/loadavg)"
  } > "$DATA/machine_speed.txt"
  echo "report.sh: jointlimits-bench BM_Clip30" >&2
  taskset -c "$SERVER_CPU" "$KBENCH" --benchmark_filter='^BM_Clip30' \
    --benchmark_out="$DATA/kernel_speed.json" --benchmark_out_format=json \
    --benchmark_color=false --benchmark_min_time="$KMIN" \
    --benchmark_repetitions="$KREP" > /dev/null 2>&1
  # The benchmark's path relative to the checkout (no machine paths kept).
  "$PY" -c 'import json, os, sys
path, root = sys.argv[1:3]
d = json.load(open(path))
c = d.get("context", {})
if os.path.isabs(c.get("executable", "")): c["executable"] = os.path.relpath(c["executable"], root)
json.dump(d, open(path, "w"), indent=1)' "$DATA/kernel_speed.json" "$ROOT"
  speed_load
  echo "loadavg_after=$(cut -d' ' -f1-3 /proc/loadavg)" >> "$DATA/machine_speed.txt"
  MODE=render
fi

if [[ $MODE == full || $MODE == quick ]]; then
  rm -rf "$DATA"; mkdir -p "$DATA"
  TMP=$(mktemp -d /tmp/jointlimits-report-XXXXXX)
  SRV_PID=""
  cleanup() { [[ -n $SRV_PID ]] && kill "$SRV_PID" 2>/dev/null; rm -rf "$TMP"; }
  trap cleanup EXIT

  # --- the machine ---------------------------------------------------------
  {
    echo "date=$(date -u +%Y-%m-%dT%H:%M:%SZ)"
    echo "model=$(lscpu | sed -n 's/^Model name: *//p')"
    echo "cpus=$(nproc)"
    echo "threads_per_core=$(lscpu | sed -n 's/^Thread(s) per core: *//p')"
    echo "hypervisor=$(lscpu | sed -n 's/^Hypervisor vendor: *//p')"
    echo "l2=$(lscpu | sed -n 's/^L2 cache: *//p')"
    echo "kernel=$(uname -r)"
    echo "os=$(. /etc/os-release && echo "$PRETTY_NAME")"
    echo "grpc=$(dpkg-query -W -f='${Version}' libgrpc++1.51 2>/dev/null || echo unknown)"
    echo "protobuf=$(dpkg-query -W -f='${Version}' libprotobuf32 2>/dev/null || echo unknown)"
    echo "compiler=$(c++ --version | head -1)"
    echo "commit=$(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || echo none)$(git -C "$ROOT" diff --quiet HEAD -- server core 2>/dev/null || echo '+local changes')"
    echo "server_bin=${SERVER#"$ROOT"/}"  # relative to the checkout when in it
    echo "server_note=${SERVER_NOTE:-}"
    echo "loadavg_before=$(cut -d' ' -f1-3 /proc/loadavg)"
    echo "server_cpu=$SERVER_CPU"
    echo "client_cpu=$CLIENT_CPU"
    echo "mode=$MODE"
  } > "$DATA/machine.txt"

  # --- 1. the kernel ---------------------------------------------------------
  run_kernel "$KMIN" "$KREP"

  # --- 2. the service against the null service -------------------------------
  # REAL: the real server's command line (default $SERVER).
  run_load() {  # tag, repeat, duration, scenarios...
    local tag=$1 rep=$2 dur=$3 sc=$4 hist=()
    # Histograms only where they are plotted (the headline's W = 1 runs).
    [[ $tag == headline ]] && hist=(--histograms)
    echo "report.sh: jointlimits-load $tag" >&2
    "$LOAD" --spawn "null=$NULL" --spawn "real=${REAL:-$SERVER}" \
      --server-cpu "$SERVER_CPU" --client-cpu "$CLIENT_CPU" \
      --json "${hist[@]}" --tag "$tag" --repeat "$rep" \
      --duration "$dur" --warmup "$WARM" --scenarios "$sc" >> "$DATA/load.jsonl"
  }
  # The headline scenarios: B = 1 and 64 at J = 30, check and clamp; W = 1 for latency.
  HEAD=""
  for c in 0 1; do
    HEAD+="S=1,W=32,B=1,J=30,clamp=$c;S=1,W=8,B=64,J=30,clamp=$c;"
    HEAD+="S=1,W=1,B=1,J=30,clamp=$c;S=1,W=1,B=64,J=30,clamp=$c;"
  done
  run_load headline "$REPEAT" "$DUR" "$HEAD"
  # Where the machine has AVX-512, the B = 1 and B = 64 scenarios and the
  # sweep's batch sizes around the best again with the server's kernel capped
  # at AVX2 (--simd avx2): most servers users rent have no AVX-512. Where it
  # has none, the runs above are the AVX2 figures already.
  if grep -qw avx512f /proc/cpuinfo; then
    echo "simd_best=AVX3" >> "$DATA/machine.txt"
    AVX2SC=""
    for c in 0 1; do AVX2SC+="S=1,W=32,B=1,J=30,clamp=$c;S=1,W=8,B=64,J=30,clamp=$c;"; done
    AVX2SC+="S=1,W=8,B=128,J=30,clamp=1;S=1,W=8,B=256,J=30,clamp=1;S=2,W=16,B=256,J=30,C=2,clamp=1"
    REAL="$SERVER --simd avx2" run_load avx2 "$REPEAT" "$DUR" "$AVX2SC"
  else
    echo "simd_best=AVX2 or less" >> "$DATA/machine.txt"
  fi
  speed_load
  # Throughput against batch size (one stream, 8 in flight).
  SWEEP=""
  for c in 0 1; do
    for b in 1 2 4 8 16 32 64 128 256 1024; do SWEEP+="S=1,W=8,B=$b,J=30,clamp=$c;"; done
  done
  run_load sweep 2 "$SDUR" "$SWEEP"
  # The best S, W, B for frames/s with clamp.
  GRID=""
  for s in 1 2 4; do
    for w in 4 16; do
      for b in 64 256; do GRID+="S=$s,W=$w,B=$b,J=30,C=$s,clamp=1;"; done
    done
  done
  run_load grid 1 "$SDUR" "$GRID"
  # The same for the best configurations with nothing pinned: the server may
  # use both cores (the generator shares them).
  echo "report.sh: jointlimits-load unpinned" >&2
  "$LOAD" --spawn "null=$NULL" --spawn "real=$SERVER" --no-pin --json --tag unpinned \
    --repeat 2 --duration "$SDUR" --warmup "$WARM" \
    --scenarios "S=2,W=16,B=256,J=30,C=2,clamp=1;S=4,W=16,B=256,J=30,C=4,clamp=1;S=4,W=16,B=64,J=30,C=4,clamp=1" \
    >> "$DATA/load.jsonl"

  # --- 2b. user-space instructions per batch (callgrind): immune to the
  # other load on the machine. The server runs under callgrind; the counters
  # are zeroed when jointlimits-load's measured window opens and dumped when
  # it closes (--on-window-start/-end), and divided by the batches answered
  # in the window.
  if command -v valgrind > /dev/null && command -v callgrind_control > /dev/null \
      && [[ $MODE == full ]]; then
    for sc in "S=1,W=32,B=1,J=30,clamp=1" "S=1,W=8,B=64,J=30,clamp=1"; do
      for srv in "null:$NULL" "real:$SERVER"; do
        label=${srv%%:*}; bin=${srv#*:}
        echo "report.sh: callgrind $label $sc" >&2
        port=$("$PY" -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
        rm -rf "$TMP/cg" "$TMP"/cg.out*; mkdir -p "$TMP/cg"
        valgrind --tool=callgrind --callgrind-out-file="$TMP/cg.out" "$bin" \
          --listen "127.0.0.1:$port" --data-dir "$TMP/cg" --log-level warn 2> /dev/null &
        vp=$!
        n=$("$LOAD" --target "cg=127.0.0.1:$port" --no-pin --json --duration 6 --warmup 3 \
              --on-window-start "callgrind_control --zero $vp > /dev/null" \
              --on-window-end "callgrind_control --dump=window $vp > /dev/null" \
              --scenarios "$sc" 2> /dev/null \
            | "$PY" -c 'import json,sys; print(json.loads(sys.stdin.readline())["batches"])' || echo 0)
        kill "$vp"; wait "$vp" 2> /dev/null || true
        f=$(ls "$TMP"/cg.out.* 2> /dev/null | head -1)
        ir=$([[ -n $f ]] && grep -E "^(summary|totals):" "$f" | head -1 | awk '{print $2}')
        echo "$label $sc ${n:-0} ${ir:-0}" >> "$DATA/callgrind.txt"
      done
    done
  fi

  # --- 3 and 4: a real server started here, for perf and ghz -------------------
  PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
  ADDR=127.0.0.1:$PORT
  mkdir -p "$TMP/data"
  taskset -c "$SERVER_CPU" "$SERVER" --listen "$ADDR" --data-dir "$TMP/data" \
    --log-level warn 2> "$TMP/server.log" &
  SRV_PID=$!
  target_load() {  # tag, duration, scenarios
    taskset -c "$CLIENT_CPU" "$LOAD" --target "real=$ADDR" --target-pid "$SRV_PID" \
      --no-pin --json --tag "$1" --duration "$2" --warmup "$WARM" \
      --scenarios "$3"
  }
  if command -v perf > /dev/null; then
    for p in "b1:S=1,W=32,B=1,J=30,clamp=1" "b64:S=1,W=8,B=64,J=30,clamp=1"; do
      name=${p%%:*}; sc=${p#*:}
      echo "report.sh: perf $name" >&2
      target_load "perf-$name" 6 "$sc" > "$DATA/load_perf_$name.jsonl" &
      LP=$!
      sleep "$WARM"; sleep 0.5
      perf record -F 1999 -g -p "$SRV_PID" -o "$TMP/perf-$name.data" -- sleep 4 \
        > /dev/null 2>&1 || true
      wait "$LP"
      perf report -i "$TMP/perf-$name.data" --stdio --no-children -g none --sort dso \
        --percent-limit 0.5 2> /dev/null | grep -v '^#' | grep -v '^$' | grep '%' \
        > "$DATA/perf_${name}_dso.txt" || true
      perf report -i "$TMP/perf-$name.data" --stdio --no-children -g none \
        --sort dso,sym --percent-limit 0.7 2> /dev/null | grep -v '^#' | grep -v '^$' \
        | grep '%' > "$DATA/perf_${name}_sym.txt" || true
    done
  fi

  GHZ=${GHZ:-$(command -v ghz || true)}
  if [[ -z $GHZ ]] && command -v go > /dev/null && [[ -x $(go env GOPATH)/bin/ghz ]]; then
    GHZ=$(go env GOPATH)/bin/ghz
  fi
  if [[ -n $GHZ ]]; then
    # The set load-j30 exists (Put by the runs above); one batch of B frames.
    for g in "1:1:0" "1:32:0" "64:8:1"; do
      IFS=: read -r b c clamp <<< "$g"
      python3 - "$b" "$clamp" > "$TMP/batch.json" <<'EOF'
import json, math, random, sys
b, clamp = int(sys.argv[1]), sys.argv[2] == "1"
rng = random.Random(7)
rot = []
for _ in range(b * 30):
    v = [rng.gauss(0, 1) for _ in range(4)]
    n = math.sqrt(sum(x * x for x in v))
    rot += [x / n for x in v]
print(json.dumps({"limit_set": "load-j30", "frame_count": b, "clamp": clamp,
                  "rotations": rot}))
EOF
      echo "report.sh: ghz B=$b c=$c" >&2
      if ! grep -q "^ghz=" "$DATA/machine.txt"; then
        v=$(go version -m "$GHZ" 2> /dev/null | awk '$1 == "mod" {print $2 " " $3}')
        echo "ghz=${v:-$("$GHZ" --version 2>&1 | head -1)}" >> "$DATA/machine.txt"
      fi
      (
        taskset -c "$CLIENT_CPU" "$GHZ" --insecure --proto "$ROOT/proto/jointlimits/v1/jointlimits.proto" \
          --import-paths "$ROOT/proto" --call jointlimits.v1.Constraints/Evaluate \
          --data-file "$TMP/batch.json" --connections 1 -c "$c" \
          --duration "${DUR}s" --format json "$ADDR" > "$DATA/ghz_b${b}_c${c}.json" 2> /dev/null || true
        times > "$TMP/times"  # this subshell's, then its children's (ghz's) CPU
        # Keep ghz's summary, not its per-call details (megabytes), and its
        # paths relative to the checkout.
        "$PY" -c 'import json, os, sys
path, root = sys.argv[1:3]
d = json.load(open(path))
d.pop("details", None)
o = d.get("options", {})
rel = lambda p: os.path.relpath(p, root) if os.path.isabs(p) else p
if "proto" in o: o["proto"] = rel(o["proto"])
o["import-paths"] = [rel(p) for p in o.get("import-paths", [])]
json.dump(d, open(path, "w"))' "$DATA/ghz_b${b}_c${c}.json" "$ROOT" 2> /dev/null || true
        sed -n 2p "$TMP/times" > "$DATA/ghz_b${b}_c${c}.cpu"
      )
      target_load ghz "$DUR" "M=unary,S=1,W=$c,B=$b,J=30,clamp=$clamp" >> "$DATA/load_ghz.jsonl"
    done
  else
    echo "report.sh: no ghz (go install github.com/bojand/ghz/cmd/ghz@v0.120.0); cross-check skipped" >&2
  fi
  kill "$SRV_PID"; wait "$SRV_PID" 2> /dev/null || true; SRV_PID=""
  echo "loadavg_after=$(cut -d' ' -f1-3 /proc/loadavg)" >> "$DATA/machine.txt"
fi

"$PY" "$ROOT/bench/load/report.py" --data "$DATA" --out "$ROOT/bench/RESULTS.md" \
  --plots "$ROOT/bench/plots"
