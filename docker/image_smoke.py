"""The Python-client half of docker/test-image.sh: talks to the server in the
container through the jointlimits package (client/python).

    python image_smoke.py ADDR write    # put, CAS, evaluate, stream
    python image_smoke.py ADDR verify   # after a restart: the sets and versions
    python image_smoke.py ADDR ro-initial   # --read-only-dir: served, writes refused
    python image_smoke.py ADDR ro-updated   # ... and reloaded after a ConfigMap-style swap

Prints one line per check; exits non-zero at the first failure.
"""

import sys
import time

import grpc
import numpy as np

import jointlimits
from jointlimits import Batch, Client, JointLimitsError

SMOKE = {
    "name": "docker_smoke",
    "joints": [{
        "joint": "r_elbow",
        "ellipse": {"half_angle_x_deg": 10, "half_angle_y_deg": 145},
        "twist": {"min_deg": -80, "max_deg": 90},
    }],
}
H = 0.70710678
# (frames, joints=1, 4): identity; 90 deg about x (swing toward -y, inside
# 145); 90 deg about y (swing toward +x, 80 deg past the 10-deg half angle);
# 120 deg about z (twist 30 deg past 90).
FRAMES = np.array([
    [[0, 0, 0, 1]],
    [[H, 0, 0, H]],
    [[0, H, 0, H]],
    [[0, 0, 0.8660254, 0.5]],
], dtype=np.float32)


def ok(what):
    print(f"  ok: {what}")


def expect(cond, what):
    if not cond:
        raise SystemExit(f"FAILED: {what}")
    ok(what)


def evaluate(c, version):
    r = c.evaluate("docker_smoke", FRAMES, clamp=True, report_excess=True)
    expect(r.limit_set_version == version, f"evaluate ran against version {version}")
    expect(r.status[:, 0].tolist() == [0, 0, jointlimits.STATUS_SWING_OUTSIDE,
                                        jointlimits.STATUS_TWIST_OUTSIDE],
           f"status bytes {r.status[:, 0].tolist()} == [0, 0, 1, 2]")
    expect(r.violating_frames == 2, "2 violating frames")
    expect(abs(float(r.swing_excess_deg[2, 0]) - 80.0) < 0.05,
           f"swing excess {r.swing_excess_deg[2, 0]:.3f} deg ~ 80")
    expect(abs(float(r.twist_excess_deg[3, 0]) - 30.0) < 0.05,
           f"twist excess {r.twist_excess_deg[3, 0]:.3f} deg ~ 30")
    np.testing.assert_allclose(r.rotations[0, 0], FRAMES[0, 0], atol=1e-5)
    np.testing.assert_allclose(r.rotations[1, 0], FRAMES[1, 0], atol=1e-5)
    # The twist clamped to 90 deg about z.
    np.testing.assert_allclose(np.abs(r.rotations[3, 0]), [0, 0, H, H], atol=1e-4)
    ok("clamped rotations (inside unchanged, twist clamped to 90 deg)")
    # Clamped rotations lie on the boundary: they evaluate inside or within
    # float rounding of it (the core may flag 1e-6 deg as outside).
    again = c.evaluate("docker_smoke", r.rotations, report_excess=True)
    worst = float(max(again.swing_excess_deg.max(), again.twist_excess_deg.max()))
    expect(worst < 1e-3, f"clamped frames evaluate on the boundary (worst excess {worst:.2g} deg)")


def write(c):
    names = [s.name for s in c.list()]
    expect("human_skeleton" in names, f"seeded example set present ({names})")
    try:
        c.delete("docker_smoke")
    except JointLimitsError as e:
        if e.code != grpc.StatusCode.NOT_FOUND:
            raise
    v1 = c.put(SMOKE)
    expect(v1.version == 1, "put docker_smoke: version 1")
    v2 = c.put(SMOKE, expected_version=1)
    expect(v2.version == 2, "put docker_smoke with expected_version 1: version 2")
    try:
        c.put(SMOKE, expected_version=1)
        raise SystemExit("FAILED: a stale expected_version was accepted")
    except JointLimitsError as e:
        expect(e.code == grpc.StatusCode.FAILED_PRECONDITION,
               "stale expected_version: FAILED_PRECONDITION")
    evaluate(c, 2)
    results = list(c.stream([Batch("docker_smoke", FRAMES, report_excess=True)] * 8))
    expect(len(results) == 8 and all(r.violating_frames == 2 for r in results),
           "stream: 8 batches, 8 results")


def verify(c):
    s = c.get("docker_smoke")
    expect(s.version == 2, f"docker_smoke still there at version {s.version} == 2")
    expect(len(s.joints) == 1 and s.joints[0].joint == "r_elbow", "its joints kept")
    cli = c.get("docker_cli")
    expect(cli.version == 1, "docker_cli (put by the CLI) still at version 1")
    seed = c.get("human_skeleton")
    expect(seed.version == 1, "seeded set not re-seeded (version 1)")
    evaluate(c, 2)


def ro_initial(c):
    sets = {s.name: s.version for s in c.list()}
    expect(sets == {"human_skeleton": 1}, f"read-only dir served: {sets}")
    for what, call in (("put", lambda: c.put(SMOKE)),
                       ("delete", lambda: c.delete("human_skeleton"))):
        try:
            call()
            raise SystemExit(f"FAILED: {what} accepted in read-only mode")
        except JointLimitsError as e:
            expect(e.code == grpc.StatusCode.FAILED_PRECONDITION,
                   f"{what} refused with FAILED_PRECONDITION")
    joints = len(c.get("human_skeleton").joints)
    r = c.evaluate("human_skeleton", np.tile(np.float32([0, 0, 0, 1]), (3, joints, 1)))
    expect(not r.outside.any() and r.limit_set_version == 1, "evaluate against the mounted set")


def ro_updated(c):
    deadline = time.monotonic() + 30
    while True:
        sets = {s.name: s.version for s in c.list()}
        if sets == {"human_skeleton": 2, "docker_smoke": 7}:
            break
        if time.monotonic() > deadline:
            raise SystemExit(f"FAILED: after the swap the server serves {sets}")
        time.sleep(0.2)
    ok(f"reloaded after the ..data swap: {sets}")
    r = c.evaluate("docker_smoke", FRAMES)
    expect(r.limit_set_version == 7 and r.violating_frames == 2, "the new set evaluates (version 7)")


def main():
    addr, phase = sys.argv[1], sys.argv[2]
    print(f"python client ({phase}) against {addr}:")
    with Client(addr, timeout=10) as c:
        {"write": write, "verify": verify, "ro-initial": ro_initial,
         "ro-updated": ro_updated}[phase](c)


if __name__ == "__main__":
    main()
