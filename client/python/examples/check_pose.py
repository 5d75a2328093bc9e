#!/usr/bin/env python3
"""Stores an elbow limit and checks and clamps two poses against it.

    python3 check_pose.py [--addr 127.0.0.1:50051]
"""

import argparse
import math

import jointlimits
from jointlimits import Client, Projection

ELBOW = {
    "name": "elbow",
    "joints": [{
        "joint": "r_elbow",
        "ellipse": {"halfAngleXDeg": 10, "halfAngleYDeg": 145},
        "twist": {"minDeg": -80, "maxDeg": 90},
    }],
}


def about_x(deg):
    """The rotation by `deg` degrees about +x, as (x, y, z, w)."""
    h = math.radians(deg) / 2
    return [math.sin(h), 0.0, 0.0, math.cos(h)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--addr", default="127.0.0.1:50051")
    args = ap.parse_args()
    with Client(args.addr, timeout=5) as client:
        stored = client.put(ELBOW)
        print(f"stored {stored.name} version {stored.version}")
        # Frames x joints x 4: 90 degrees about x is inside, 170 is not.
        poses = [[about_x(90)], [about_x(170)]]
        r = client.evaluate("elbow", poses, clamp=True, report_excess=True,
                            projection=Projection.RADIAL)
        for f in range(len(poses)):
            bits = int(r.status[f, 0])
            verdict = "outside" if bits & jointlimits.STATUS_SWING_OUTSIDE else "inside"
            print(f"frame {f}: status {bits} ({verdict}), swing excess "
                  f"{r.swing_excess_deg[f, 0]:.3f} deg, clamped "
                  f"{[round(float(c), 6) for c in r.rotations[f, 0]]}")


if __name__ == "__main__":
    main()
