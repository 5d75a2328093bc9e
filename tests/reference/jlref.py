"""A plain double-precision reference of the joint-limit model.

Written from the model's conventions (below) and Liu & Prakash, "The
Parameterization of Joint Rotation with the Unit Quaternion", not from the C++ code: speed is no goal, trigonometry is used freely, and
every quantity is computed the way the definitions state it.

Conventions (all angles in degrees, quaternions (x, y, z, w)):
  q_c = P^-1 q C; a clamped q_c' is returned as P q_c' C^-1.
  q_c = swing * twist, twist about +z (Jolt's GetSwingTwist: twist =
  (0, 0, z, w) / |(z, w)| on q_c made w >= 0; identity when z = w = 0).
  t = 2 atan2(z, w) in (-180, 180]; psi = angle(+z, a'), alpha = azimuth of
  a' = R(q_c) z from +x toward +y.
  Valid iff psi <= f(alpha) and t in [min, max] (around the circle: t = 180
  is -180).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

SWING_OUTSIDE = 1
TWIST_OUTSIDE = 2
RENORMALIZED = 4
INVALID_INPUT = 8
TOO_FAST = 16   # bit 4: faster than max_speed_deg_s since the previous frame

NORM_TOLERANCE = 1e-3  # |norm - 1| above this: renormalized (bit 2)
MIN_NORM = 1e-6        # norm below this (or non-finite): invalid (bit 3)

RADIAL = "PROJECTION_RADIAL"
NEAREST = "PROJECTION_NEAREST"

Z = np.array([0.0, 0.0, 1.0])
IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


# -- quaternions and directions ------------------------------------------------

def qmul(a, b):
    """Hamilton product (the paper's eq. 1) of (x, y, z, w) quaternions."""
    av, aw = np.asarray(a[:3], float), float(a[3])
    bv, bw = np.asarray(b[:3], float), float(b[3])
    v = aw * bv + bw * av + np.cross(av, bv)
    return np.array([v[0], v[1], v[2], aw * bw - float(np.dot(av, bv))])


def qconj(q):
    return np.array([-q[0], -q[1], -q[2], q[3]], dtype=float)


def qnormalize(q):
    q = np.asarray(q, float)
    return q / math.sqrt(float(np.dot(q, q)))


def axis_angle(axis, angle_deg):
    """The rotation by angle_deg about the unit axis."""
    h = math.radians(angle_deg) / 2.0
    a = np.asarray(axis, float)
    return np.array([a[0] * math.sin(h), a[1] * math.sin(h),
                     a[2] * math.sin(h), math.cos(h)])


def rotate(q, v):
    """R_q(v) = q (0, v) q^-1 (the paper's eq. 2)."""
    p = qmul(qmul(q, [v[0], v[1], v[2], 0.0]), qconj(q))
    return p[:3]


def angle_between(a, b):
    """Angle between two unit 3-vectors, degrees: atan2(|a x b|, a . b)."""
    return math.degrees(math.atan2(float(np.linalg.norm(np.cross(a, b))),
                                   float(np.dot(a, b))))


def rotation_angle(a, b):
    """Angle of the rotation between unit quaternions a and b, degrees, in
    [0, 180]: 2 acos(|a . b|), computed as 4 atan2(|a - s b|, |a + s b|)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    s = -1.0 if float(np.dot(a, b)) < 0 else 1.0
    return math.degrees(4.0 * math.atan2(float(np.linalg.norm(a - s * b)),
                                         float(np.linalg.norm(a + s * b))))


def direction(polar_deg, azimuth_deg):
    p, a = math.radians(polar_deg), math.radians(azimuth_deg)
    return np.array([math.sin(p) * math.cos(a), math.sin(p) * math.sin(a),
                     math.cos(p)])


def polar_of(v):
    return math.degrees(math.atan2(math.hypot(v[0], v[1]), v[2]))


def azimuth_of(v):
    return math.degrees(math.atan2(v[1], v[0]))


def swing_to(polar_deg, azimuth_deg):
    """The direct rotation (paper eq. 7) taking +z to direction(polar, az):
    about u = z x a' / |z x a'| = (-sin az, cos az, 0) by the polar angle."""
    a = math.radians(azimuth_deg)
    return axis_angle([-math.sin(a), math.cos(a), 0.0], polar_deg)


def twist_about_z(t_deg):
    return axis_angle([0.0, 0.0, 1.0], t_deg)


def wrap180(a):
    """a as an angle in (-180, 180]."""
    r = math.fmod(a, 360.0)
    if r <= -180.0:
        r += 360.0
    elif r > 180.0:
        r -= 360.0
    return r


def circle_distance(a, b):
    """The shorter way around the circle between angles a and b, [0, 180]."""
    d = math.fmod(a - b, 360.0) % 360.0
    return min(d, 360.0 - d)


# -- limits ----------------------------------------------------------------------

def _get(d, camel, snake, default=None):
    if camel in d:
        return d[camel]
    return d.get(snake, default)


def _float(v):
    """A protobuf JSON number (or "NaN"/"Infinity" string) as a float."""
    return float(v)


@dataclass
class Joint:
    """One joint's limit, as in the proto's JointLimit."""
    name: str
    parent: np.ndarray = field(default_factory=lambda: IDENTITY.copy())
    child: np.ndarray = field(default_factory=lambda: IDENTITY.copy())
    kind: str = "none"  # "none", "polygon" or "ellipse"
    vertices: list = field(default_factory=list)  # [(polar_deg, azimuth_deg)]
    ellipse: tuple = (0.0, 0.0)  # (half_angle_x_deg, half_angle_y_deg)
    twist: Optional[tuple] = None  # (min_deg, max_deg) or None: unlimited
    max_speed: float = 0.0  # max_speed_deg_s; 0: no speed limit

    # The frames as unit quaternions (the wire carries float32 values).
    def P(self):
        return qnormalize(self.parent)

    def C(self):
        return qnormalize(self.child)

    @staticmethod
    def from_json(j):
        """From the protobuf JSON mapping of JointLimit (lowerCamelCase or
        the original snake_case field names)."""
        def quat(name_c, name_s):
            q = _get(j, name_c, name_s)
            if q is None:
                return IDENTITY.copy()
            return np.array([_float(q.get(k, 0.0)) for k in "xyzw"])
        out = Joint(name=j["joint"], parent=quat("parentFrame", "parent_frame"),
                    child=quat("childFrame", "child_frame"))
        if "polygon" in j:
            out.kind = "polygon"
            out.vertices = [
                (_float(_get(v, "polarDeg", "polar_deg", 0.0)),
                 _float(_get(v, "azimuthDeg", "azimuth_deg", 0.0)))
                for v in j["polygon"].get("vertices", [])]
        elif "ellipse" in j:
            e = j["ellipse"]
            out.kind = "ellipse"
            out.ellipse = (_float(_get(e, "halfAngleXDeg", "half_angle_x_deg", 0.0)),
                           _float(_get(e, "halfAngleYDeg", "half_angle_y_deg", 0.0)))
        if "twist" in j:
            t = j["twist"]
            out.twist = (_float(_get(t, "minDeg", "min_deg", 0.0)),
                         _float(_get(t, "maxDeg", "max_deg", 0.0)))
        out.max_speed = _float(_get(j, "maxSpeedDegS", "max_speed_deg_s", 0.0))
        return out

    def twist_limited(self):
        return self.twist is not None and not (self.twist[0] <= -180.0 and
                                               self.twist[1] >= 180.0)


# -- swing boundary ----------------------------------------------------------------

class _Polygon:
    """A polygon's vertices as directions, its edge normals and sectors."""

    def __init__(self, vertices):
        self.polar = np.array([p for p, _ in vertices], float)
        self.az = np.array([a for _, a in vertices], float)
        self.v0 = np.array([direction(p, a) for p, a in vertices])
        self.v1 = np.roll(self.v0, -1, axis=0)
        self.n = np.cross(self.v0, self.v1)          # n_z > 0 (counter-clockwise)
        self.un = self.n / np.linalg.norm(self.n, axis=1)[:, None]
        self.gap = (np.roll(self.az, -1) - self.az) % 360.0

    def edge_for(self, alpha_deg):
        """Index i of the edge i -> i+1 whose azimuth sector holds alpha."""
        into = (alpha_deg - self.az) % 360.0
        hit = np.flatnonzero(into <= self.gap)
        if hit.size:
            return int(hit[0])
        # Rounding put alpha a hair past a sector end: it sits on a vertex.
        miss = np.minimum(into - self.gap, 360.0 - into)
        return int(np.argmin(miss))


_POLYGONS = {}


def _polygon(joint):
    key = tuple(joint.vertices)
    if key not in _POLYGONS:
        _POLYGONS[key] = _Polygon(joint.vertices)
    return _POLYGONS[key]


def boundary_polar(joint, alpha_deg):
    """f(alpha): the polar angle at which the half-meridian at azimuth alpha
    meets the swing boundary (180 when the swing is unlimited)."""
    if joint.kind == "ellipse":
        a, b = joint.ellipse
        al = math.radians(alpha_deg)
        return a * b / math.hypot(b * math.cos(al), a * math.sin(al))
    if joint.kind == "polygon":
        g = _polygon(joint)
        n = g.n[g.edge_for(alpha_deg)]
        # A point of the half-meridian: (sin p cos a, sin p sin a, cos p).
        # On the edge's great circle: sin p (n . m) + cos p n_z = 0, with
        # m = (cos a, sin a, 0) and n_z > 0 (counter-clockwise, gap < 180).
        al = math.radians(alpha_deg)
        nm = n[0] * math.cos(al) + n[1] * math.sin(al)
        return math.degrees(math.atan2(n[2], -nm))
    return 180.0


def _angles(p, pts):
    """Angles in degrees between unit p and each row of pts."""
    cr = np.linalg.norm(np.cross(pts, p), axis=-1)
    return np.degrees(np.arctan2(cr, pts @ p))


def _polygon_candidates(g, p):
    """Per edge, the point of the minor arc v0 -> v1 nearest to p."""
    foot = p[None, :] - (g.un @ p)[:, None] * g.un
    fn = np.linalg.norm(foot, axis=1)
    c = foot / np.where(fn > 1e-15, fn, 1.0)[:, None]
    on_arc = ((np.einsum("ij,ij->i", np.cross(g.v0, c), g.un) >= 0) &
              (np.einsum("ij,ij->i", np.cross(c, g.v1), g.un) >= 0) &
              (fn > 1e-15))
    d0, d1, dc = _angles(p, g.v0), _angles(p, g.v1), _angles(p, c)
    end = np.where((d0 <= d1)[:, None], g.v0, g.v1)
    pts = np.where(on_arc[:, None], c, end)
    dist = np.where(on_arc, dc, np.minimum(d0, d1))
    return dist, pts


def _ellipse_point(a, b, alpha_deg):
    al = math.radians(alpha_deg)
    f = math.radians(a * b / math.hypot(b * math.cos(al), a * math.sin(al)))
    return (math.sin(f) * math.cos(al), math.sin(f) * math.sin(al), math.cos(f))


def _ellipse_slope(a, b, p, alpha_deg):
    """d(p . c)/d(alpha) for c = _ellipse_point(a, b, alpha), per radian:
    zero where the geodesic distance from p to the curve is stationary.
    f = a b / H, H = hypot(b cos al, a sin al), dH/dal = (a^2 - b^2) sin al
    cos al / H; c' = (f' cos f cos al - sin f sin al, f' cos f sin al +
    sin f cos al, -f' sin f)."""
    al = math.radians(alpha_deg)
    ca, sa = math.cos(al), math.sin(al)
    h = math.hypot(b * ca, a * sa)
    f = math.radians(a * b / h)
    df = -math.radians(a * b * (a * a - b * b) * sa * ca / h ** 3)
    sf, cf = math.sin(f), math.cos(f)
    return (float(p[0]) * (df * cf * ca - sf * sa) +
            float(p[1]) * (df * cf * sa + sf * ca) - float(p[2]) * df * sf)


def _ellipse_polish(a, b, p, alpha_deg, width_deg=1e-3):
    """The golden section resolves a flat minimum only to about sqrt(eps)
    of its bracket (1e-6 deg of boundary, more than rounding noise between
    machines); the distance's stationary point is a simple root of the
    slope, which bisection finds to the last bits. Kept as found when the
    slope does not change sign across alpha +- width_deg (a degenerate
    minimum, where every point is as good)."""
    lo, hi = alpha_deg - width_deg, alpha_deg + width_deg
    s_lo, s_hi = _ellipse_slope(a, b, p, lo), _ellipse_slope(a, b, p, hi)
    if not (s_lo > 0.0 > s_hi):
        return alpha_deg
    while True:
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            return mid
        if _ellipse_slope(a, b, p, mid) > 0.0:
            lo = mid
        else:
            hi = mid


def _golden_min(fn, lo, hi, iters=80):
    g = (math.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = fn(x1), fn(x2)
    for _ in range(iters):
        if f1 <= f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - g * (hi - lo)
            f1 = fn(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + g * (hi - lo)
            f2 = fn(x2)
    return 0.5 * (lo + hi)


_ELLIPSE_GRIDS = {}


def _ellipse_grid(a, b, n=2048):
    """Sample azimuths of the boundary curve: uniform in alpha, plus uniform
    in the curve's (a cos s, b sin s) parameter, which crowds where the curve
    turns fast; and the boundary points there."""
    key = (a, b)
    if key not in _ELLIPSE_GRIDS:
        s = np.arange(n) * (2.0 * math.pi / n)
        al = np.concatenate([np.arange(n) * (360.0 / n),
                             np.degrees(np.arctan2(b * np.sin(s), a * np.cos(s))) % 360.0])
        al = np.sort(al)
        al = al[np.concatenate([[True], np.diff(al) > 1e-6])]  # no near-duplicates
        r = np.radians(al)
        f = np.radians(a * b / np.hypot(b * np.cos(r), a * np.sin(r)))
        pts = np.stack([np.sin(f) * np.cos(r), np.sin(f) * np.sin(r), np.cos(f)], axis=1)
        _ELLIPSE_GRIDS[key] = (al, pts)
    return _ELLIPSE_GRIDS[key]


def _ellipse_candidates(a, b, p):
    al, pts = _ellipse_grid(a, b)
    dist = _angles(p, pts)
    is_min = (dist <= np.roll(dist, 1)) & (dist <= np.roll(dist, -1))
    idx = np.flatnonzero(is_min)
    idx = idx[np.argsort(dist[idx], kind="stable")][:4]
    px, py, pz = float(p[0]), float(p[1]), float(p[2])

    def d_of(alpha):
        x, y, z = _ellipse_point(a, b, alpha)
        cr = math.sqrt((py * z - pz * y) ** 2 + (pz * x - px * z) ** 2 +
                       (px * y - py * x) ** 2)
        return math.atan2(cr, px * x + py * y + pz * z)

    m = len(al)
    out_d, out_p = [], []
    for k in idx:
        lo = al[k - 2] - (360.0 if k < 2 else 0.0)
        hi = al[(k + 2) % m] + (360.0 if k + 2 >= m else 0.0)
        best = _ellipse_polish(a, b, p, _golden_min(d_of, lo, hi))
        c = np.array(_ellipse_point(a, b, best))
        out_d.append(math.degrees(d_of(best)))
        out_p.append(c)
    return np.array(out_d), np.array(out_p)


def boundary_candidates(joint, p):
    """Local minima of the geodesic distance from unit p to the boundary
    curve: (distances_deg, points), nearest first; empty for no limit."""
    if joint.kind == "polygon":
        dist, pts = _polygon_candidates(_polygon(joint), p)
    elif joint.kind == "ellipse":
        dist, pts = _ellipse_candidates(joint.ellipse[0], joint.ellipse[1], p)
    else:
        return np.zeros(0), np.zeros((0, 3))
    order = np.argsort(dist, kind="stable")
    return dist[order], pts[order]


def swing_inside(joint, psi_deg, alpha_deg):
    if joint.kind == "none":
        return True
    return psi_deg <= boundary_polar(joint, alpha_deg)


# -- twist range -------------------------------------------------------------------

def twist_excess(rng, t_deg):
    """The smallest rotation about z that brings t into [min, max], measured
    around the circle; 0 inside (t = 180 is also -180)."""
    if rng is None:
        return 0.0
    lo, hi = rng
    if lo <= t_deg <= hi:
        return 0.0
    return min(circle_distance(t_deg, lo), circle_distance(t_deg, hi))


def twist_clamp(rng, t_deg):
    """The end of the range the excess measured; on a tie, the end a plain
    clamp of t gives."""
    if twist_excess(rng, t_deg) == 0.0:
        return t_deg
    lo, hi = rng
    d_lo, d_hi = circle_distance(t_deg, lo), circle_distance(t_deg, hi)
    if d_lo < d_hi:
        return lo
    if d_hi < d_lo:
        return hi
    return lo if t_deg < lo else hi


# -- evaluation --------------------------------------------------------------------

@dataclass
class SwingTwist:
    q: np.ndarray       # q_c with w >= 0 (w = 0: z >= 0)
    swing: np.ndarray   # (x, y, 0, w)
    twist: np.ndarray   # (0, 0, z, w)
    psi: float
    alpha: float
    t: float


def decompose(q_c):
    """q_c = swing * twist, the twist about +z."""
    q = np.array(q_c, dtype=float)
    if q[3] < 0 or (q[3] == 0 and q[2] < 0):
        q = -q
    s = math.hypot(q[2], q[3])
    if s == 0.0:  # a 180-degree swing: the twist is the identity
        twist, t = IDENTITY.copy(), 0.0
    else:
        twist = np.array([0.0, 0.0, q[2] / s, q[3] / s])
        t = wrap180(math.degrees(2.0 * math.atan2(q[2], q[3])))
    swing = qmul(q, qconj(twist))
    swing[2] = 0.0  # zero in exact arithmetic
    # swing = (u sin(psi/2), cos(psi/2)), u = (-sin alpha, cos alpha, 0).
    sin_half = math.hypot(swing[0], swing[1])
    psi = math.degrees(2.0 * math.atan2(sin_half, swing[3]))
    alpha = math.degrees(math.atan2(-swing[0], swing[1])) if sin_half > 0 else 0.0
    return SwingTwist(q, swing, twist, psi, alpha, t)


@dataclass
class Result:
    status: int
    swing_excess: float
    twist_excess: float
    clamped: np.ndarray       # unit (x, y, z, w)
    psi: float = math.nan     # of q_c
    swing_margin: float = math.inf  # geodesic distance of a' to the boundary
    twist_margin: float = math.inf  # distance of t to the nearer range end
    nearest_tie: float = math.inf   # NEAREST: gap to the runner-up distance
    twist_tie: float = math.inf     # twist clamp: |d(t, min) - d(t, max)|


def evaluate(joint, q, projection=RADIAL, margins=True):
    """Evaluates one input quaternion (the float32 values, as doubles).
    margins=False skips the distances to the boundary (swing_margin stays
    infinite) where RADIAL does not need them."""
    q = np.asarray(q, dtype=float)
    P, C = joint.P(), joint.C()
    norm = float(np.linalg.norm(q)) if np.all(np.isfinite(q)) else math.nan
    if not norm >= MIN_NORM:
        rest = qnormalize(qmul(P, qconj(C)))
        return Result(INVALID_INPUT, 0.0, 0.0, rest)
    status = RENORMALIZED if abs(norm - 1.0) > NORM_TOLERANCE else 0
    qn = q / norm

    st = decompose(qmul(qmul(qconj(P), qn), C))
    a_dir = direction(st.psi, st.alpha)
    res = Result(status, 0.0, 0.0, qn.copy(), psi=st.psi)

    # Swing.
    swing = st.swing
    if joint.kind != "none":
        f = boundary_polar(joint, st.alpha)
        if margins or projection != RADIAL:
            dist, pts = boundary_candidates(joint, a_dir)
            res.swing_margin = float(dist[0])
        if st.psi > f:
            res.status |= SWING_OUTSIDE
            res.swing_excess = st.psi - f
            if projection == RADIAL:
                swing = swing_to(f, st.alpha)
            else:
                best = pts[0]
                far = [d for d, c in zip(dist[1:], pts[1:])
                       if angle_between(c, best) > 1e-3]
                if far:
                    res.nearest_tie = float(far[0] - dist[0])
                swing = swing_to(polar_of(best), azimuth_of(best))

    # Twist.
    twist = st.twist
    if joint.twist_limited():
        lo, hi = joint.twist
        res.twist_margin = min(circle_distance(st.t, lo), circle_distance(st.t, hi))
        res.twist_excess = twist_excess(joint.twist, st.t)
        if res.twist_excess > 0.0:
            res.status |= TWIST_OUTSIDE
            if circle_distance(lo, hi) > 0.0:  # two distinct ends
                res.twist_tie = abs(circle_distance(st.t, lo) -
                                    circle_distance(st.t, hi))
            twist = twist_about_z(twist_clamp(joint.twist, st.t))

    if res.status & (SWING_OUTSIDE | TWIST_OUTSIDE):
        out = qnormalize(qmul(qmul(P, qmul(swing, twist)), qconj(C)))
        if float(np.dot(out, qn)) < 0.0:
            out = -out  # the input's hemisphere
        res.clamped = out
    return res


# -- the speed rule ------------------------------------------------------------------
#
# Per subject, the previous frame's result rotation of each joint (the clamped
# one when the batch clamps, else the input) and its time. The speed of joint
# j at frame f is rotation_angle(q_prev, q_f) (2 acos |<q_prev^, q_f^>|) over
# the time since the previous frame; too fast when above max_speed. No verdict
# for a subject's first frame, after a gap over max_gap_us, or when either
# rotation is invalid input. With clamp, a too-fast joint is first turned from
# q_prev toward q_f by the allowed angle (slerp on the shorter arc), then
# clamped into its pose limits, and returned in the input's hemisphere.

@dataclass
class History:
    """One subject's history: per joint (rotation, invalid) and the time."""
    rotations: list
    invalid: list
    time_us: int


@dataclass
class SpeedResult:
    """One (frame, joint) under the speed rule: the pose Result of the input
    (status with TOO_FAST added, clamped after the speed rule) and speed
    figures (theta_deg/allowed_deg: nan without a verdict)."""
    pose: Result
    speed_excess: float = 0.0
    theta_deg: float = math.nan
    allowed_deg: float = math.nan
    result_rotation: Optional[np.ndarray] = None  # what the history keeps
    target: Optional[np.ndarray] = None  # the slerped rotation, when clamped


def slerp_toward(a, b, angle_deg):
    """The rotation angle_deg from unit a toward unit b on the shorter arc
    (angle_deg below their angle): sin((1-u) O) / sin O a + sin(u O) /
    sin O b, O the half angle, u = angle / their angle."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if float(np.dot(a, b)) < 0.0:
        b = -b
    theta = rotation_angle(a, b)
    om = math.radians(theta) / 2.0
    u = angle_deg / theta
    return (math.sin((1.0 - u) * om) * a + math.sin(u * om) * b) / math.sin(om)


def evaluate_frames(joints, frames, times, history, projection=RADIAL,
                    clamp=True, max_gap_us=250000, margins=True):
    """One batch of frames (frames x joints input quaternions) with its
    timestamps, for one subject whose History is `history` (None: none yet).
    Returns (per frame a list of SpeedResult, the new History)."""
    out = []
    for f, frame in enumerate(frames):
        row = []
        now = int(times[f])
        dt = None if history is None else now - history.time_us
        verdict = dt is not None and 0 < dt <= max_gap_us
        new_rot, new_inv = [], []
        for j, (joint, q) in enumerate(zip(joints, frame)):
            q = np.asarray(q, float)
            r = evaluate(joint, q, projection, margins=margins)
            sr = SpeedResult(pose=r)
            invalid = bool(r.status & INVALID_INPUT)
            if (verdict and joint.max_speed > 0 and not invalid and
                    not history.invalid[j]):
                prev = qnormalize(history.rotations[j])
                qn = qnormalize(q)
                theta = rotation_angle(prev, qn)
                allowed = joint.max_speed * dt * 1e-6
                sr.theta_deg, sr.allowed_deg = theta, allowed
                if theta > allowed:
                    r.status |= TOO_FAST
                    sr.speed_excess = theta / (dt * 1e-6) - joint.max_speed
                    if clamp:
                        target = slerp_toward(prev, qn, allowed)
                        if float(np.dot(target, qn)) < 0.0:
                            target = -target
                        sr.target = target
                        c = evaluate(joint, target, projection,
                                     margins=False).clamped
                        if float(np.dot(c, qn)) < 0.0:
                            c = -c
                        r.clamped = c
            sr.result_rotation = r.clamped.copy() if clamp else q.copy()
            new_rot.append(sr.result_rotation)
            new_inv.append(invalid)
            row.append(sr)
        out.append(row)
        history = History(new_rot, new_inv, now)
    return out, history
