"""Constraints.Evaluate: verdicts, excess and clamping against the example
set and simple sets, checked with the numpy reference (jlref), and
every error."""

import math

import grpc
import numpy as np
import pytest

import jlref
import jlserver
from jlserver import (IDENTITY, INVALID_INPUT, RENORMALIZED, SWING_OUTSIDE,
                      TWIST_OUTSIDE, batch, pb, put, rpc_code, status_bytes,
                      swing_twist_quat)


@pytest.fixture
def skeleton(server):
    example = jlserver.load_example()
    stored = put(server, example)
    assert stored.version == 1
    return stored


def evaluate(server, b):
    return server.constraints().Evaluate(b, timeout=10)


def joint_index(s, name):
    return [j.joint for j in s.joints].index(name)


def identity_frames(s, frames=1):
    return np.tile(IDENTITY, (frames, len(s.joints), 1))


def test_identity_is_inside(server, skeleton):
    r = evaluate(server, batch(7, "human_skeleton", identity_frames(skeleton)))
    assert r.seq == 7
    assert r.limit_set_version == 1
    assert not r.HasField("error")
    assert list(status_bytes(r)) == [0] * len(skeleton.joints)
    assert r.violating_frames == 0
    # Only what was asked for.
    assert len(r.swing_excess_deg) == 0
    assert len(r.twist_excess_deg) == 0
    assert len(r.rotations) == 0


@pytest.mark.parametrize("elbow", ["l_elbow", "r_elbow"])
def test_elbow_swing_of_170_degrees_is_outside(server, skeleton, elbow):
    k = joint_index(skeleton, elbow)
    frames = identity_frames(skeleton, 2)
    frames[1, k] = swing_twist_quat(90, 170)  # flexion (+y) by 170 degrees
    frames[0, k] = swing_twist_quat(90, 120)  # 120 degrees is fine
    r = evaluate(server, batch(1, "human_skeleton", frames, clamp=True,
                               report_excess=True))
    st = status_bytes(r).reshape(2, len(skeleton.joints))
    assert st[0].tolist() == [0] * len(skeleton.joints)
    assert st[1, k] == SWING_OUTSIDE
    assert st[1].sum() == SWING_OUTSIDE
    assert r.violating_frames == 1

    # Excess: psi - f(alpha) of the elbow's polygon at alpha = 90.
    f = jlref.boundary_polar(jlserver.ref_joint(skeleton.joints[k]), 90)
    excess = np.array(r.swing_excess_deg).reshape(2, -1)
    assert excess[1, k] == pytest.approx(170 - f, abs=1e-3)
    assert np.count_nonzero(excess) == 1
    assert np.count_nonzero(r.twist_excess_deg) == 0

    # The clamped rotation is on the boundary, at the same azimuth.
    clamped = np.array(r.rotations, dtype=float).reshape(2, -1, 4)
    d = jlref.decompose(clamped[1, k])
    psi, alpha, t = d.psi, d.alpha, d.t
    assert psi == pytest.approx(f, abs=1e-3)
    assert alpha == pytest.approx(90, abs=1e-3)
    assert t == pytest.approx(0, abs=1e-3)
    # Inside rotations come back unchanged.
    np.testing.assert_allclose(clamped[0], frames[0], atol=1e-6)
    # And the clamped frame checks as inside.
    r2 = evaluate(server, batch(2, "human_skeleton", clamped,
                                report_excess=True))
    assert max(r2.swing_excess_deg) < 1e-3


def test_wrist_twist_outside(server, skeleton):
    k = joint_index(skeleton, "r_wrist")  # twist range [-10, 10]
    frames = identity_frames(skeleton)
    frames[0, k] = swing_twist_quat(0, 0, 30)
    r = evaluate(server, batch(1, "human_skeleton", frames, clamp=True,
                               report_excess=True))
    assert status_bytes(r)[k] == TWIST_OUTSIDE
    assert r.twist_excess_deg[k] == pytest.approx(20, abs=1e-3)
    clamped = np.array(r.rotations, dtype=float).reshape(-1, 4)
    assert jlref.decompose(clamped[k]).t == pytest.approx(10, abs=1e-3)


def test_twist_excess_is_measured_around_the_circle(server):
    put(server, jlserver.limit_set("circle", [
        jlserver.free_joint("j", twist=(-150, 100))]))
    r = evaluate(server, batch(1, "circle", [[swing_twist_quat(0, 0, 175)]],
                               clamp=True, report_excess=True))
    assert status_bytes(r)[0] == TWIST_OUTSIDE
    assert r.twist_excess_deg[0] == pytest.approx(35, abs=1e-3)
    t = jlref.decompose(np.array(r.rotations, dtype=float)).t
    assert t == pytest.approx(-150, abs=1e-3)


def test_ellipse_boundary(server):
    put(server, jlserver.limit_set("ell", [
        jlserver.ellipse_joint("j", 30, 60)]))
    cases = [  # (alpha, psi, outside)
        (0, 29, False), (0, 31, True), (180, 31, True),
        (90, 59, False), (90, 61, True), (270, 61, True),
        (45, 30, False), (45, 60, True),
    ]
    rots = [[swing_twist_quat(a, p)] for a, p, _ in cases]
    r = evaluate(server, batch(1, "ell", rots, report_excess=True))
    st = status_bytes(r)
    for (a, p, outside), s, e in zip(cases, st, r.swing_excess_deg):
        assert bool(s & SWING_OUTSIDE) == outside, (a, p)
        al = math.radians(a)
        f = 30 * 60 / math.hypot(60 * math.cos(al), 30 * math.sin(al))
        assert e == pytest.approx(max(0.0, p - f), abs=1e-3), (a, p)
    assert r.violating_frames == sum(1 for c in cases if c[2])


def test_parent_and_child_frames(server):
    p = jlref.axis_angle([1, 0, 0], 90)
    put(server, jlserver.limit_set("framed", [
        jlserver.ellipse_joint("j", 30, 30, parent=p)]))
    # q = P gives q_c = P^-1 P = identity: inside. The identity is 90 out.
    r = evaluate(server, batch(1, "framed", [[p], [IDENTITY]], clamp=True,
                               report_excess=True))
    assert status_bytes(r).tolist() == [0, SWING_OUTSIDE]
    assert r.swing_excess_deg[1] == pytest.approx(60, abs=1e-3)
    # A clamped q_c' comes back as P q_c'.
    clamped = np.array(r.rotations, dtype=float).reshape(2, 4)
    q_c = jlref.qmul(jlref.qconj(p), clamped[1])
    assert jlref.decompose(q_c).psi == pytest.approx(30, abs=1e-3)


def test_renormalized_and_invalid_inputs(server):
    put(server, jlserver.simple_set("norm", 30))
    rots = [[IDENTITY * 2.0], [[np.nan, 0, 0, 1]], [[0, 0, 0, 0]],
            [[np.inf, 0, 0, 1]]]
    r = evaluate(server, batch(1, "norm", rots, clamp=True,
                               report_excess=True))
    st = status_bytes(r)
    assert st[0] & RENORMALIZED and not st[0] & SWING_OUTSIDE
    for s in st[1:]:
        assert s & INVALID_INPUT
    clamped = np.array(r.rotations).reshape(-1, 4)
    assert np.all(np.isfinite(clamped))
    for q in clamped[1:]:  # the rest pose P C^-1: the identity here
        np.testing.assert_allclose(np.abs(q), IDENTITY, atol=1e-6)
    assert list(r.swing_excess_deg[1:]) == [0, 0, 0]


def test_nearest_projection_is_inside(server, skeleton):
    k = joint_index(skeleton, "l_shoulder")
    frames = identity_frames(skeleton)
    frames[0, k] = swing_twist_quat(200, 100)  # medial, far beyond 40-ish
    for projection in (pb.PROJECTION_RADIAL, pb.PROJECTION_NEAREST):
        r = evaluate(server, batch(1, "human_skeleton", frames, clamp=True,
                                   projection=projection))
        assert status_bytes(r)[k] & SWING_OUTSIDE
        clamped = np.array(r.rotations, dtype=float).reshape(1, -1, 4)
        r2 = evaluate(server, batch(2, "human_skeleton", clamped,
                                    report_excess=True))
        assert max(r2.swing_excess_deg) < 1e-3


def test_many_frames_count_violations(server, skeleton):
    rng = np.random.default_rng(1)
    frames = identity_frames(skeleton, 50)
    bad = rng.choice(50, size=17, replace=False)
    k = joint_index(skeleton, "r_knee")
    for f in bad:
        frames[f, k] = swing_twist_quat(90, 150)  # knee flexion of 150 > 135
    r = evaluate(server, batch(1, "human_skeleton", frames))
    assert r.violating_frames == 17
    st = status_bytes(r).reshape(50, -1)
    assert sorted(np.nonzero(st[:, k])[0].tolist()) == sorted(bad.tolist())


def test_empty_batch(server, skeleton):
    r = evaluate(server, pb.FrameBatch(seq=3, limit_set="human_skeleton"))
    assert r.seq == 3 and r.status == b"" and r.violating_frames == 0
    assert r.limit_set_version == 1


def test_unknown_set_is_not_found(server):
    code, details = rpc_code(evaluate, server,
                             batch(1, "nope", [[IDENTITY]]))
    assert code == grpc.StatusCode.NOT_FOUND
    assert "nope" in details


@pytest.mark.parametrize("floats,frame_count", [
    (13 * 4, 1), (14 * 4 + 1, 1), (14 * 4, 2), (0, 1), (14 * 4 * 3, 2)])
def test_wrong_rotations_length(server, skeleton, floats, frame_count):
    b = pb.FrameBatch(seq=1, limit_set="human_skeleton",
                      frame_count=frame_count)
    b.rotations.extend([0.0] * floats)
    code, details = rpc_code(evaluate, server, b)
    assert code == grpc.StatusCode.INVALID_ARGUMENT
    assert "rotations" in details and "14" in details


def test_unknown_projection(server, skeleton):
    b = batch(1, "human_skeleton", identity_frames(skeleton), clamp=True)
    b.projection = 7
    code, details = rpc_code(evaluate, server, b)
    assert code == grpc.StatusCode.INVALID_ARGUMENT
    assert "projection" in details


def test_result_version_follows_replace(server):
    put(server, jlserver.simple_set("ver", 30))
    q = [[swing_twist_quat(0, 45)]]
    r1 = evaluate(server, batch(1, "ver", q))
    put(server, jlserver.simple_set("ver", 60))
    r2 = evaluate(server, batch(2, "ver", q))
    assert (r1.limit_set_version, status_bytes(r1)[0]) == (1, SWING_OUTSIDE)
    assert (r2.limit_set_version, status_bytes(r2)[0]) == (2, 0)
