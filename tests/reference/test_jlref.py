"""Checks of the numpy reference itself: hand-computed cases from the model's
definitions and the README, and brute-force cross-checks of its geometry."""

import math

import numpy as np
import pytest

import jlref
from jlref import NEAREST, RADIAL, Joint


def st(psi, alpha, t=0.0):
    return jlref.qmul(jlref.swing_to(psi, alpha), jlref.twist_about_z(t))


def ellipse(a, b, twist=None, **kw):
    return Joint(name="e", kind="ellipse", ellipse=(a, b), twist=twist, **kw)


def polygon(vertices, twist=None):
    return Joint(name="p", kind="polygon", vertices=vertices, twist=twist)


def random_polygon(rng, n):
    gaps = rng.uniform(0.3, 1.0, size=n)
    gaps = gaps / gaps.sum() * 360.0
    while gaps.max() >= 175.0:
        gaps = rng.uniform(0.3, 1.0, size=n)
        gaps = gaps / gaps.sum() * 360.0
    az = rng.uniform(0, 360) + np.concatenate([[0.0], np.cumsum(gaps[:-1])])
    return [(float(p), float(a)) for p, a in zip(rng.uniform(5, 160, size=n), az)]


# -- hand-computed ------------------------------------------------------------------

def test_readme_elbow():
    j = ellipse(10, 145, twist=(-80, 90))
    h = math.radians(45)
    r = jlref.evaluate(j, [math.sin(h), 0, 0, math.cos(h)])  # 90 deg about x
    assert r.status == 0 and r.psi == pytest.approx(90)
    # 90 deg about x moves +z to -y: azimuth -90, where f = b = 145.
    assert jlref.decompose([math.sin(h), 0, 0, math.cos(h)]).alpha == pytest.approx(-90)
    h = math.radians(85)  # 170 deg: 25 out
    r = jlref.evaluate(j, [math.sin(h), 0, 0, math.cos(h)], RADIAL)
    assert r.status == jlref.SWING_OUTSIDE
    assert r.swing_excess == pytest.approx(25)
    h = math.radians(72.5)
    assert jlref.rotation_angle(r.clamped, [math.sin(h), 0, 0, math.cos(h)]) < 1e-9


def test_twist_wraparound_example():
    rng = (-150.0, 100.0)
    assert jlref.twist_excess(rng, 175.0) == pytest.approx(35.0)
    assert jlref.twist_clamp(rng, 175.0) == -150.0
    assert jlref.twist_excess(rng, 120.0) == pytest.approx(20.0)
    assert jlref.twist_clamp(rng, 120.0) == 100.0
    assert jlref.twist_clamp(rng, 155.0) == 100.0  # tie: the plain clamp
    assert jlref.twist_excess(rng, 0.0) == 0.0
    # t = 180 is -180: inside a range that starts at -180.
    assert jlref.twist_excess((-180.0, -170.0), 180.0) == 0.0
    j = Joint(name="w", twist=rng)
    r = jlref.evaluate(j, st(0, 0, 175.0))
    assert r.status == jlref.TWIST_OUTSIDE and r.twist_excess == pytest.approx(35.0)
    assert jlref.decompose(r.clamped).t == pytest.approx(-150.0)


def test_twist_of_a_half_turn_about_z_is_180():
    for q in ([0, 0, 1, 0], [0, 0, -1, 0]):
        assert jlref.decompose(q).t == 180.0
    assert jlref.decompose([1, 0, 0, 0]).t == 0.0  # 180-degree swing: identity twist
    assert jlref.decompose([1, 0, 0, 0]).psi == pytest.approx(180.0)


def test_ellipse_axes():
    j = ellipse(20, 70)
    for alpha, f in ((0, 20), (90, 70), (180, 20), (-90, 70), (270, 70)):
        assert jlref.boundary_polar(j, alpha) == pytest.approx(f)
    c = math.cos(math.radians(30)) * 70
    s = math.sin(math.radians(30)) * 20
    assert jlref.boundary_polar(j, 30) == pytest.approx(20 * 70 / math.hypot(c, s))


def test_polygon_at_vertices_and_symmetric_midpoint():
    verts = [(40, 0), (40, 120), (40, 240)]
    j = polygon(verts)
    for p, a in verts:
        assert jlref.boundary_polar(j, a) == pytest.approx(p)
    # The minor arc between (40, 0) and (40, 120) crosses azimuth 60 at the
    # normalized chord midpoint: tan(polar) = tan(40) cos(60).
    want = math.degrees(math.atan(math.tan(math.radians(40)) * math.cos(math.radians(60))))
    assert jlref.boundary_polar(j, 60) == pytest.approx(want)


def test_hygiene():
    j = ellipse(30, 30, parent=jlref.axis_angle([0, 0, 1], 90.0),
                child=jlref.axis_angle([1, 0, 0], 30.0))
    rest = jlref.qmul(j.P(), jlref.qconj(j.C()))
    for q in ([0, 0, 0, 0], [math.nan, 0, 0, 1], [0, math.inf, 0, 1], [3e-7, 0, 0, 0]):
        r = jlref.evaluate(j, q)
        assert r.status == jlref.INVALID_INPUT
        assert r.swing_excess == r.twist_excess == 0.0
        assert jlref.rotation_angle(r.clamped, rest) < 1e-12
    assert jlref.evaluate(j, [0, 0, 3e-6, 3e-6]).status & jlref.RENORMALIZED
    assert jlref.evaluate(j, 2.0 * j.P()).status & jlref.RENORMALIZED
    assert not jlref.evaluate(j, 1.0005 * j.P()).status & jlref.RENORMALIZED
    assert jlref.evaluate(j, [1e20, 0, 0, 1e20]).status & jlref.RENORMALIZED


# -- properties -------------------------------------------------------------------

def test_decompose_round_trip():
    rng = np.random.default_rng(1)
    for _ in range(300):
        psi, alpha, t = rng.uniform(0.5, 179.5), rng.uniform(-179, 179), rng.uniform(-179, 179)
        q = st(psi, alpha, t)
        for s in (1.0, -1.0):
            d = jlref.decompose(s * q)
            assert (d.psi, d.alpha, d.t) == pytest.approx((psi, alpha, t), abs=1e-9)
        a = jlref.rotate(q, jlref.Z)
        assert np.allclose(a, jlref.direction(psi, alpha), atol=1e-12)


def test_polygon_boundary_lies_on_the_edge_arcs():
    rng = np.random.default_rng(2)
    for _ in range(20):
        j = polygon(random_polygon(rng, int(rng.integers(3, 12))))
        dirs = [jlref.direction(p, a) for p, a in j.vertices]
        for alpha in rng.uniform(-180, 180, size=20):
            b = jlref.direction(jlref.boundary_polar(j, alpha), alpha)
            # On some edge's great circle and between its ends.
            ok = False
            for i in range(len(dirs)):
                v0, v1 = dirs[i], dirs[(i + 1) % len(dirs)]
                n = np.cross(v0, v1)
                n /= np.linalg.norm(n)
                if abs(np.dot(b, n)) < 1e-9 and np.dot(np.cross(v0, b), n) >= -1e-9 \
                        and np.dot(np.cross(b, v1), n) >= -1e-9:
                    ok = True
            assert ok, (j.vertices, alpha)


def _boundary_samples(j, per_edge=4000):
    """Dense points of the boundary curve: uniform in azimuth for an ellipse,
    uniform along each edge arc (slerp) for a polygon."""
    if j.kind == "ellipse":
        a, b = j.ellipse
        al = np.radians(np.linspace(0.0, 360.0, 200000, endpoint=False))
        f = np.radians(a * b / np.hypot(b * np.cos(al), a * np.sin(al)))
        return np.stack([np.sin(f) * np.cos(al), np.sin(f) * np.sin(al), np.cos(f)], axis=1)
    pts = []
    dirs = [jlref.direction(p, a) for p, a in j.vertices]
    s = np.linspace(0.0, 1.0, per_edge)[:, None]
    for i in range(len(dirs)):
        v0, v1 = dirs[i], dirs[(i + 1) % len(dirs)]
        om = math.acos(np.clip(np.dot(v0, v1), -1, 1))
        pts.append((np.sin((1 - s) * om) * v0 + np.sin(s * om) * v1) / math.sin(om))
    return np.concatenate(pts)


@pytest.mark.parametrize("kind", ["polygon", "ellipse"])
def test_nearest_boundary_point_beats_brute_force(kind):
    rng = np.random.default_rng(3 if kind == "polygon" else 4)
    for _ in range(6):
        if kind == "polygon":
            j = polygon(random_polygon(rng, int(rng.integers(3, 10))))
        else:
            j = ellipse(*rng.uniform(3, 170, size=2))
        samples = _boundary_samples(j)
        for _ in range(15):
            p = rng.normal(size=3)
            p /= np.linalg.norm(p)
            dist, pts = jlref.boundary_candidates(j, p)
            brute = np.degrees(np.arccos(np.clip(samples @ p, -1, 1)))
            # The reference's point is on the boundary and no farther than
            # the best sample; the samples are dense enough to come close.
            assert dist[0] <= brute.min() + 1e-7
            assert brute.min() - dist[0] < 0.05
            assert abs(jlref.polar_of(pts[0]) -
                       jlref.boundary_polar(j, jlref.azimuth_of(pts[0]))) < 1e-6


def test_ellipse_nearest_point_is_exact_to_rounding():
    """The nearest ellipse point sits where the distance is stationary to
    far better than the vectors' comparison needs (1e-6 deg): the vertex of
    the parabola through the distances at alpha and alpha +- 3e-4 deg (its
    own error, cubic term and rounding, is below 1e-8 deg) is within 1e-7
    deg of it (a golden section alone is 3e-6 deg off)."""
    rng = np.random.default_rng(8)
    worst = 0.0
    for _ in range(8):
        a, b = rng.uniform(3, 170, size=2)
        for _ in range(10):
            p = rng.normal(size=3)
            p /= np.linalg.norm(p)
            dist, pts = jlref.boundary_candidates(ellipse(a, b), p)
            alpha = jlref.azimuth_of(pts[0])

            def d(al):
                return math.radians(jlref.angle_between(
                    p, np.array(jlref._ellipse_point(a, b, al))))
            h = 3e-4
            dm, d0, dp = d(alpha - h), d(alpha), d(alpha + h)
            curv = dp - 2 * d0 + dm
            if curv < 1e-12:  # a flat minimum: the vertex is ill-defined
                continue
            vertex = alpha - 0.5 * h * (dp - dm) / curv
            worst = max(worst, abs(vertex - alpha))
    assert worst < 1e-7, worst


def test_circle_nearest_is_radial():
    j = ellipse(30, 30)
    for alpha in (10.3, 100.0, -77.0):
        q = st(33.0, alpha, 5.0)
        a = jlref.evaluate(j, q, RADIAL).clamped
        b = jlref.evaluate(j, q, NEAREST).clamped
        assert jlref.rotation_angle(a, b) < 1e-6


def test_clamp_is_valid_idempotent_and_nearest_no_farther():
    rng = np.random.default_rng(5)
    for k in range(150):
        if k % 2:
            j = polygon(random_polygon(rng, int(rng.integers(3, 9))), twist=(-40.0, 70.0))
        else:
            j = ellipse(*rng.uniform(5, 150, size=2), twist=(-10.0, 10.0))
        j.parent = jlref.qnormalize(rng.normal(size=4))
        j.child = jlref.qnormalize(rng.normal(size=4))
        q = jlref.qnormalize(rng.normal(size=4))
        outs = {}
        for proj in (RADIAL, NEAREST):
            r = jlref.evaluate(j, q, proj)
            out = r.clamped
            assert abs(np.linalg.norm(out) - 1) < 1e-12 and np.dot(out, q) >= 0
            again = jlref.evaluate(j, out, proj)
            assert again.swing_excess < 1e-9 and again.twist_excess < 1e-9
            assert jlref.rotation_angle(again.clamped, out) < 1e-7
            outs[proj] = out
        # NEAREST's swing direction is never farther from the input's.
        a = jlref.rotate(jlref.qmul(jlref.qmul(jlref.qconj(j.P()), q), j.C()), jlref.Z)

        def direction_of(out):
            return jlref.rotate(jlref.qmul(jlref.qmul(jlref.qconj(j.P()), out), j.C()), jlref.Z)
        assert (jlref.angle_between(a, direction_of(outs[NEAREST])) <=
                jlref.angle_between(a, direction_of(outs[RADIAL])) + 1e-9)


def test_q_and_minus_q_agree():
    rng = np.random.default_rng(6)
    j = polygon(random_polygon(rng, 6), twist=(-30.0, 30.0))
    for _ in range(100):
        q = jlref.qnormalize(rng.normal(size=4))
        a, b = jlref.evaluate(j, q), jlref.evaluate(j, -q)
        assert a.status == b.status
        assert a.swing_excess == pytest.approx(b.swing_excess, abs=1e-9)
        assert jlref.rotation_angle(a.clamped, b.clamped) < 1e-7


# -- the speed rule --------------------------------------------------------------------

def about_x(deg):
    h = math.radians(deg) / 2
    return [math.sin(h), 0.0, 0.0, math.cos(h)]


def test_speed_rule_by_hand():
    j = Joint(name="s", max_speed=600.0)  # 10 deg per 60 Hz frame
    frames = [[about_x(0)], [about_x(5)], [about_x(95)], [about_x(95)]]
    times = [0, 16667, 33334, 33334 + 250001]
    out, h = jlref.evaluate_frames([j], frames, times, None, clamp=False)
    assert [r[0].pose.status for r in out] == [0, 0, jlref.TOO_FAST, 0]
    assert out[2][0].speed_excess == pytest.approx(90 / 0.016667 - 600)
    assert out[1][0].theta_deg == pytest.approx(5)
    assert math.isnan(out[3][0].theta_deg)  # after the gap: no verdict
    assert h.time_us == times[-1]
    # The history carries over to the next batch.
    out, _ = jlref.evaluate_frames([j], [[about_x(150)]], [times[-1] + 10000],
                                   h, clamp=False)
    assert out[0][0].pose.status == jlref.TOO_FAST


def test_speed_clamp_turns_by_the_allowed_angle_then_into_the_limits():
    j = Joint(name="s", kind="ellipse", ellipse=(20.0, 20.0), max_speed=300.0)
    frames = [[about_x(15)], [about_x(80)], [about_x(80)]]
    out, h = jlref.evaluate_frames([j], frames, [0, 20000, 40000], None,
                                   clamp=True)
    # 6 deg allowed: 15 -> 21 deg, then the 20-degree boundary.
    r = out[1][0]
    assert r.pose.status == jlref.TOO_FAST | jlref.SWING_OUTSIDE
    assert jlref.rotation_angle(r.target, about_x(21)) < 1e-9
    assert jlref.rotation_angle(r.pose.clamped, about_x(20)) < 1e-9
    # From 20 toward 80: 26 deg, the speed measured from the clamped result.
    assert out[2][0].theta_deg == pytest.approx(60)
    assert jlref.rotation_angle(out[2][0].pose.clamped, about_x(20)) < 1e-9


def test_speed_slerp_takes_the_shorter_arc_and_invalid_inputs_have_no_verdict():
    j = Joint(name="s", max_speed=100.0)
    neg = [-c for c in about_x(170)]  # the same rotation as about_x(170)
    out, h = jlref.evaluate_frames([j], [[about_x(0)], [neg]], [0, 100000],
                                   None, clamp=True)
    assert out[1][0].theta_deg == pytest.approx(170)
    c = out[1][0].pose.clamped
    assert jlref.rotation_angle(c, about_x(10)) < 1e-9
    assert float(np.dot(c, neg)) > 0  # the input's hemisphere
    nan = float("nan")
    out, h = jlref.evaluate_frames(
        [j], [[[nan, 0, 0, 1]], [about_x(90)], [about_x(0)]],
        [200000, 210000, 220000], h, clamp=False)
    assert [r[0].pose.status for r in out] == [jlref.INVALID_INPUT, 0,
                                               jlref.TOO_FAST]
