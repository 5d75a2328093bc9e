#!/usr/bin/env python3
"""Smoke test of jointlimits-load (ctest bench.load_smoke): about 2 seconds of
load against a real jointlimits-server that the generator starts itself.
Passes when every line printed is a JSON object with frames_per_s > 0 and no
errors. No figure is asserted beyond that.

usage: smoke_test.py JOINTLIMITS_LOAD JOINTLIMITS_SERVER
"""
import json
import subprocess
import sys


def main() -> int:
    load, server = sys.argv[1], sys.argv[2]
    cmd = [load, "--spawn", "real=" + server, "--no-pin", "--json",
           "--duration", "1.5", "--warmup", "0.3",
           "--scenarios", "S=2,W=4,B=8,J=30,clamp=1"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=12)
    sys.stderr.write(proc.stderr)
    lines = [l for l in proc.stdout.splitlines() if l.strip()]
    if proc.returncode != 0:
        print(f"FAIL: exit code {proc.returncode}")
        return 1
    if len(lines) != 1:
        print(f"FAIL: want one JSON line, got {len(lines)}: {proc.stdout!r}")
        return 1
    try:
        run = json.loads(lines[0])
    except json.JSONDecodeError as e:
        print(f"FAIL: not JSON ({e}): {lines[0]!r}")
        return 1
    for key in ("S", "W", "B", "J", "batches_per_s", "frames_per_s",
                "p50_us", "p99_us", "p999_us", "server_cpu_s"):
        if key not in run:
            print(f"FAIL: no {key} in {run}")
            return 1
    if not run["frames_per_s"] > 0 or run["errors"] != 0:
        print(f"FAIL: frames_per_s {run['frames_per_s']}, errors {run['errors']}")
        return 1
    print(f"ok: {run['frames_per_s']:.0f} frames/s, p99 {run['p99_us']} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
