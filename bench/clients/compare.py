#!/usr/bin/env python3
"""Frames per second of the Python client against the C++ client on the same
scenario (figures, not a test): one jointlimits-server on loopback holding
examples/human_skeleton.json (14 joints), batches of random unit quaternions
that ask for the clamped rotations and the excess, through a Stream (window
8) and through unary Evaluate calls. Each client runs in turn, interleaved,
REPEAT times; the median of each is printed, with the ratio to the C++
client's of the same run. "python-tolist" is the previous Python wire path
(a per-element list into and out of the protobuf fields), kept here as the
baseline of the numpy one.

usage: compare.py SERVER CLIENT_FPS [--repeat N] [--batches N]
  (make bench-clients passes build/release's binaries)
"""

import argparse
import json
import os
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "client" / "python" / "src"))

import numpy as np  # noqa: E402

import jointlimits  # noqa: E402
from jointlimits.v1 import jointlimits_pb2 as pb  # noqa: E402
from jointlimits.v1 import jointlimits_pb2_grpc as pb_grpc  # noqa: E402


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rotations(frames, joints, seed):
    q = np.random.default_rng(seed).normal(size=(frames, joints, 4))
    return (q / np.linalg.norm(q, axis=2, keepdims=True)).astype(np.float32)


def python_fps(client, mode, rot, batches):
    start = time.perf_counter()
    if mode == "evaluate":
        for _ in range(batches):
            r = client.evaluate("human_skeleton", rot, clamp=True,
                                report_excess=True)
            assert r.rotations.shape == rot.shape
    else:
        b = jointlimits.Batch("human_skeleton", rot, clamp=True,
                              report_excess=True)
        n = 0
        for r in client.stream(iter([b] * batches)):
            assert r.rotations.shape == rot.shape
            n += 1
        assert n == batches
    return batches * rot.shape[0] / (time.perf_counter() - start)


def tolist_fps(channel, mode, rot, batches):
    """The previous client's wire path: lists in, lists out."""
    stub = pb_grpc.ConstraintsStub(channel)
    frames, joints = rot.shape[:2]

    def message(seq):
        m = pb.FrameBatch(seq=seq, limit_set="human_skeleton",
                          frame_count=frames, clamp=True, report_excess=True)
        m.rotations.extend(rot.ravel().tolist())
        return m

    def arrays(r):
        out = (np.asarray(r.rotations, dtype=np.float32).reshape(frames, joints, 4),
               np.asarray(r.swing_excess_deg, dtype=np.float32),
               np.asarray(r.twist_excess_deg, dtype=np.float32))
        assert out[0].shape == rot.shape
        return out

    start = time.perf_counter()
    if mode == "evaluate":
        for i in range(batches):
            arrays(stub.Evaluate(message(i + 1), timeout=30))
    else:
        for r in stub.Stream((message(i + 1) for i in range(batches)),
                             timeout=600):
            arrays(r)
    return batches * frames / (time.perf_counter() - start)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("server")
    ap.add_argument("client_fps")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--batches", type=int, default=300)
    args = ap.parse_args()

    tmp = tempfile.mkdtemp(prefix="jointlimits-client-bench-")
    addr = f"127.0.0.1:{free_port()}"
    log = open(os.path.join(tmp, "server.log"), "w")
    server = subprocess.Popen(
        [args.server, "--listen", addr, "--data-dir", os.path.join(tmp, "data"),
         "--seed-dir", str(ROOT / "examples"), "--metrics-listen", "127.0.0.1:0",
         "--log-level", "info"], stdout=log, stderr=subprocess.STDOUT)
    try:
        with jointlimits.Client(addr, timeout=2) as c:
            deadline = time.monotonic() + 30
            while True:
                try:
                    c.get("human_skeleton")
                    break
                except jointlimits.JointLimitsError:
                    assert time.monotonic() < deadline, "server did not start"
                    time.sleep(0.1)
        text = Path(log.name).read_text()
        port = re.search(r"metrics: .* \(port (\d+)\)", text).group(1)
        metrics = urllib.request.urlopen(
            f"http://127.0.0.1:{port}/metrics", timeout=5).read().decode()
        simd = re.search(r'simd_target="([^"]+)"', metrics).group(1)
        load = os.getloadavg()
        print(f"server SIMD target {simd}; load average before "
              f"{load[0]:.1f} {load[1]:.1f} {load[2]:.1f} on {os.cpu_count()} cores")

        scenarios = [("stream", 64, args.batches), ("evaluate", 64, args.batches // 2),
                     ("evaluate", 1, args.batches * 4)]
        results = {}
        import grpc
        channel = grpc.insecure_channel(addr, options=[
            ("grpc.max_receive_message_length", 256 << 20),
            ("grpc.max_send_message_length", 256 << 20)])
        with jointlimits.Client(addr, timeout=30) as c:
            for mode, frames, batches in scenarios:
                rot = rotations(frames, 14, seed=frames)
                key = f"{mode} B={frames}"
                for _ in range(args.repeat):
                    out = subprocess.run(
                        [args.client_fps, "--addr", addr, "--set", "human_skeleton",
                         "--mode", mode, "--frames-per-batch", str(frames),
                         "--batches", str(batches)],
                        capture_output=True, text=True, check=True, timeout=600)
                    results.setdefault((key, "cpp"), []).append(
                        json.loads(out.stdout)["frames_per_s"])
                    results.setdefault((key, "python"), []).append(
                        python_fps(c, mode, rot, batches))
                    results.setdefault((key, "python-tolist"), []).append(
                        tolist_fps(channel, mode, rot, batches))
        channel.close()
        load = os.getloadavg()
        print(f"load average after {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}")
        print(f"{'scenario (14 joints, clamp + excess)':40} {'client':14} "
              f"{'frames/s':>12} {'/ cpp':>7}")
        for mode, frames, _ in scenarios:
            key = f"{mode} B={frames}"
            cpp = statistics.median(results[(key, "cpp")])
            for who in ("cpp", "python", "python-tolist"):
                fps = statistics.median(results[(key, who)])
                print(f"{key:40} {who:14} {fps:12.0f} {fps / cpp:7.2f}")
    finally:
        server.terminate()
        server.wait(20)


if __name__ == "__main__":
    main()
