#!/usr/bin/env python3
"""Streams batches of random poses of a whole skeleton and reports how many
frames break its limits.

    python3 stream_frames.py [--addr 127.0.0.1:50051] [LIMIT_SET.json]

LIMIT_SET.json defaults to the repository's examples/human_skeleton.json.
"""

import argparse
from pathlib import Path

import numpy as np

from jointlimits import Batch, Client, Projection, load_limit_set

DEFAULT = Path(__file__).resolve().parents[3] / "examples" / "human_skeleton.json"


def random_poses(rng, frames, joints, spread=0.2):
    """Unit quaternions (x, y, z, w) near the identity."""
    q = np.zeros((frames, joints, 4), np.float32)
    q[..., 3] = 1.0
    q[..., :3] = rng.normal(scale=spread, size=(frames, joints, 3))
    return q / np.linalg.norm(q, axis=2, keepdims=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--addr", default="127.0.0.1:50051")
    ap.add_argument("--batches", type=int, default=20)
    ap.add_argument("limit_set", nargs="?", default=str(DEFAULT))
    args = ap.parse_args()
    limits = load_limit_set(args.limit_set)
    joints = len(limits.joints)
    rng = np.random.default_rng(1)
    with Client(args.addr, timeout=5) as client:
        client.put(limits)
        batches = (Batch(limits.name, random_poses(rng, 60, joints), clamp=True,
                         projection=Projection.NEAREST) for _ in range(args.batches))
        total = 0
        for r in client.stream(batches):
            total += r.violating_frames
            print(f"batch {r.seq}: {r.violating_frames} of {r.status.shape[0]} "
                  f"frames outside; clamped shape {r.rotations.shape}")
        print(f"{total} frames clamped in {args.batches} batches")


if __name__ == "__main__":
    main()
