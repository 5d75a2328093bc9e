#!/usr/bin/python3
"""Writes the conformance vectors tests/vectors/*.json from the reference.

Usage: make_vectors.py [--out DIR]   write (default: tests/vectors)
       make_vectors.py --check         regenerate into a temporary directory
                                       and compare with tests/vectors
       make_vectors.py --compare A B   compare two directories of vectors

Deterministic: every case draws from its own seeded generator, and numbers
are printed in a fixed format, so re-running on the same machine reproduces
the files byte for byte. Another CPU may move the expected angles by
rounding, so --check (a ctest) compares those to within REGEN_TOL_DEG and
everything else exactly. The format is described in tests/vectors/README.md.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import zlib
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import jlref  # noqa: E402
from jlref import NEAREST, RADIAL  # noqa: E402

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
FORMAT = "jointlimits-vectors/1"
STREAMS = "streams"  # the Stream cases' subdirectory (stream_vectors.py)

TOLERANCES = {
    "angle_tol_deg": 1e-4,       # clamped rotations and excess angles
    "norm_tol": 1.001e-3,        # | |clamped| - 1 | (inputs within 1e-3 of unit
                                 #  may come back as given)
    "near_boundary_deg": 1e-3,   # what near_boundary means
    "near_180_deg": 0.01,        # what near_180 means
}

# Float32 kernels round q_c = P^-1 q C to a few ulps. Where the answer itself
# is that sensitive (the twist and azimuth near a half-turn swing, steep
# boundaries), a quaternion gets loose_tol_deg = SENSITIVITY_FACTOR * s, s
# the largest change of the reference's answer when one component of the
# input moves by PERTURBATION * |q|; only where that exceeds 2 angle_tol_deg.
PERTURBATION = 2.0 ** -22
SENSITIVITY_FACTOR = 4.0


# -- numbers ---------------------------------------------------------------------

def f32(v):
    return np.float32(v)


def f32_json(v):
    """A float32 value: its shortest decimal (also exact when parsed as a
    double and then rounded to float), or a protobuf JSON special string."""
    v = f32(v)
    if np.isnan(v):
        return '"NaN"'
    if np.isinf(v):
        return '"Infinity"' if v > 0 else '"-Infinity"'
    s = str(v)
    if s.endswith(".0"):
        s = s[:-2]
    if s == "-0":
        s = "-0.0"
    assert np.float32(float(s)).tobytes() == v.tobytes(), (s, v)
    return s


def f64_json(v):
    s = "%.9g" % v
    return "0" if s == "-0" else s


def ceil2(v):
    """v rounded up to two significant digits."""
    m = 10.0 ** (math.floor(math.log10(v)) - 1)
    return float("%.2g" % (math.ceil(v / m - 1e-9) * m))


def num(v):
    """A limit-set number (double): as short as it round-trips."""
    if float(v).is_integer() and abs(v) < 1e15:
        return int(v)
    return float(v)


# -- limit sets as protobuf JSON -----------------------------------------------------

def quat_json(q):
    """Quat as protobuf JSON: float fields, zeros omitted (proto3)."""
    d = {}
    for k, v in zip("xyzw", q):
        if f32(v) != 0:
            d[k] = json.loads(f32_json(v))
    return d


def joint_json(j):
    d = {"joint": j.name}
    if not np.array_equal(j.parent, jlref.IDENTITY):
        d["parentFrame"] = quat_json(j.parent)
    if not np.array_equal(j.child, jlref.IDENTITY):
        d["childFrame"] = quat_json(j.child)
    if j.kind == "polygon":
        verts = []
        for p, a in j.vertices:
            v = {"polarDeg": num(p)}
            if a != 0:
                v["azimuthDeg"] = num(a)
            verts.append(v)
        d["polygon"] = {"vertices": verts}
    elif j.kind == "ellipse":
        d["ellipse"] = {"halfAngleXDeg": num(j.ellipse[0]),
                        "halfAngleYDeg": num(j.ellipse[1])}
    if j.twist is not None:
        t = {}
        if j.twist[0] != 0:
            t["minDeg"] = num(j.twist[0])
        if j.twist[1] != 0:
            t["maxDeg"] = num(j.twist[1])
        d["twist"] = t
    if j.max_speed:
        d["maxSpeedDegS"] = num(j.max_speed)
    return d


def snake_case(obj):
    """The same JSON with the proto's original snake_case field names."""
    names = {"parentFrame": "parent_frame", "childFrame": "child_frame",
             "polarDeg": "polar_deg", "azimuthDeg": "azimuth_deg",
             "halfAngleXDeg": "half_angle_x_deg",
             "halfAngleYDeg": "half_angle_y_deg",
             "minDeg": "min_deg", "maxDeg": "max_deg",
             "maxSpeedDegS": "max_speed_deg_s"}
    if isinstance(obj, dict):
        return {names.get(k, k): snake_case(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [snake_case(v) for v in obj]
    return obj


# -- random limits and inputs ----------------------------------------------------------

def random_unit_quat(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def random_frame(rng):
    """A unit quaternion rounded to float32 (as the wire carries it)."""
    return np.array([float(f32(c)) for c in random_unit_quat(rng)])


def random_polygon(rng, n, polar_lo=10.0, polar_hi=120.0, start=None):
    """n vertices, counter-clockwise, every azimuth gap in [2, 170]."""
    while True:
        gaps = rng.uniform(0.2, 1.0, size=n)
        gaps = gaps / gaps.sum() * 360.0
        if gaps.max() < 170.0 and gaps.min() > 2.0:
            break
    a0 = rng.uniform(-180.0, 180.0) if start is None else start
    az = a0 + np.concatenate([[0.0], np.cumsum(gaps[:-1])])
    polar = rng.uniform(polar_lo, polar_hi, size=n)
    return [(round(float(p), 3), round(float(a), 3)) for p, a in zip(polar, az)]


def random_twist(rng):
    lo = rng.uniform(-170.0, 60.0)
    hi = rng.uniform(lo + 5.0, min(lo + 300.0, 175.0))
    return (round(float(lo), 3), round(float(hi), 3))


def random_joint(rng, name, frames=True):
    kind = rng.choice(["polygon", "polygon", "ellipse", "none"])
    j = jlref.Joint(name=name)
    if frames:
        j.parent, j.child = random_frame(rng), random_frame(rng)
    if kind == "polygon":
        j.kind = "polygon"
        j.vertices = random_polygon(rng, int(rng.integers(3, 17)),
                                    polar_lo=5.0, polar_hi=150.0)
    elif kind == "ellipse":
        j.kind = "ellipse"
        j.ellipse = (round(float(rng.uniform(3, 170)), 3),
                     round(float(rng.uniform(3, 170)), 3))
    if rng.random() < 0.8:
        j.twist = random_twist(rng)
    return j


def constraint_sample(rng, joint):
    """A q_c that exercises this joint's limit: mostly near its boundary."""
    mode = rng.random()
    if mode < 0.3:
        return random_unit_quat(rng)
    alpha = rng.uniform(-180.0, 180.0)
    f = jlref.boundary_polar(joint, alpha)
    if joint.kind == "none":
        psi = math.degrees(math.acos(rng.uniform(-1.0, 1.0)))
    elif mode < 0.85:
        psi = f + rng.normal(0.0, 10.0)
    else:
        psi = f * rng.uniform(0.0, 0.95)
    psi = min(max(psi, 0.0), 179.5)
    if joint.twist_limited() and rng.random() < 0.7:
        end = joint.twist[int(rng.integers(0, 2))]
        t = end + rng.normal(0.0, 20.0)
    else:
        t = rng.uniform(-180.0, 180.0)
    return jlref.qmul(jlref.swing_to(psi, alpha), jlref.twist_about_z(t))


def to_input(joint, q_c, rng=None):
    """q = P q_c C^-1, a random sign, rounded to float32."""
    q = jlref.qmul(jlref.qmul(joint.P(), q_c), jlref.qconj(joint.C()))
    if rng is not None and rng.random() < 0.5:
        q = -q
    return [float(f32(c)) for c in q]


def random_inputs(rng, joints, frames):
    return [[to_input(j, constraint_sample(rng, j), rng) for j in joints]
            for _ in range(frames)]


# -- one case ----------------------------------------------------------------------

def sensitivity(joint, q, r0, projection):
    """(s, flips): the largest change of the outputs under the input
    perturbations, and whether one of them changes the verdict."""
    q = np.asarray(q, float)
    step = PERTURBATION * float(np.linalg.norm(q))
    s, flips = 0.0, False
    for k in range(4):
        qp = q.copy()
        qp[k] += step
        r = jlref.evaluate(joint, qp, projection, margins=False)
        if (r.status ^ r0.status) & 3:
            flips = True
            continue
        s = max(s, abs(r.swing_excess - r0.swing_excess),
                abs(r.twist_excess - r0.twist_excess),
                jlref.rotation_angle(r.clamped, r0.clamped))
    return s, flips


@dataclass
class PoseFlags:
    nb: int       # near_boundary
    n180: int     # near_180
    tie: int      # near_tie
    loose: Optional[float]  # loose_tol_deg, or None


def pose_flags(joint, q, r, projection):
    """The comparison flags of one input quaternion (its pose Result r)."""
    tol = TOLERANCES
    valid = not r.status & jlref.INVALID_INPUT
    s, flips = sensitivity(joint, q, r, projection) if valid else (0.0, False)
    near_180 = valid and r.psi > 180.0 - tol["near_180_deg"]
    tie = valid and (r.nearest_tie < tol["near_boundary_deg"] or
                     r.twist_tie < tol["near_boundary_deg"])
    loose = SENSITIVITY_FACTOR * s
    keep = loose > 2 * tol["angle_tol_deg"] and not (near_180 or tie)
    nb = int(valid and (flips or r.swing_margin < tol["near_boundary_deg"] or
                        r.twist_margin < tol["near_boundary_deg"]))
    return PoseFlags(nb, int(near_180), int(tie), ceil2(loose) if keep else None)


class Case:
    def __init__(self, name, description, joints, rotations, projection=RADIAL,
                 clamp=True, report_excess=True, snake=False, limit_set=None):
        self.name = name
        self.description = description
        self.joints = joints
        self.rotations = rotations  # frames x joints x 4 float32 values
        self.projection = projection
        self.clamp = clamp
        self.report_excess = report_excess
        if limit_set is None:
            limit_set = {"name": "vec." + name,
                         "joints": [joint_json(j) for j in joints]}
        self.limit_set = snake_case(limit_set) if snake else limit_set

    def evaluate(self):
        out = {k: [] for k in ("status", "swing", "twist", "rot", "nb", "n180",
                               "tie", "loose")}
        for frame in self.rotations:
            assert len(frame) == len(self.joints)
            for j, q in zip(self.joints, frame):
                r = jlref.evaluate(j, q, self.projection)
                fl = pose_flags(j, q, r, self.projection)
                if fl.loose is not None:
                    out["loose"].append((len(out["status"]), fl.loose))
                out["status"].append(r.status)
                out["swing"].append(r.swing_excess)
                out["twist"].append(r.twist_excess)
                out["rot"].append(r.clamped)
                out["nb"].append(fl.nb)
                out["n180"].append(fl.n180)
                out["tie"].append(fl.tie)
        return out

    def to_json(self):
        ev = self.evaluate()
        J = len(self.joints)
        F = len(self.rotations)

        def rows(values, fmt, per_row, indent):
            """A number array, one frame per line."""
            items = [fmt(v) for v in values]
            lines = [",".join(items[i:i + per_row])
                     for i in range(0, len(items), per_row)]
            pad = " " * indent
            return ("[\n" + ",\n".join(pad + "  " + ln for ln in lines) +
                    "\n" + pad + "]") if lines else "[]"

        flat_in = [c for frame in self.rotations for q in frame for c in q]
        flat_out = [c for q in ev["rot"] for c in q]
        options = {"clamp": self.clamp,
                   "projection": self.projection,
                   "report_excess": self.report_excess}
        parts = [
            '  "format": %s' % json.dumps(FORMAT),
            '  "name": %s' % json.dumps(self.name),
            '  "description": %s' % json.dumps(self.description),
            '  "limit_set": %s' % json.dumps(self.limit_set, separators=(",", ":")),
            '  "frame_count": %d' % F,
            '  "joint_count": %d' % J,
            '  "options": %s' % json.dumps(options),
            '  "tolerances": %s' % json.dumps(TOLERANCES),
            '  "rotations": %s' % rows(flat_in, f32_json, 4 * J, 2),
        ]
        exp = ['    "status": %s' % json.dumps(ev["status"], separators=(",", ":"))]
        if self.report_excess:
            exp.append('    "swing_excess_deg": [%s]' % ",".join(
                f64_json(v) for v in ev["swing"]))
            exp.append('    "twist_excess_deg": [%s]' % ",".join(
                f64_json(v) for v in ev["twist"]))
        if self.clamp:
            exp.append('    "rotations": %s' % rows(flat_out, f64_json, 4 * J, 4))
        parts.append('  "expected": {\n%s\n  }' % ",\n".join(exp))
        parts.append('  "loose_tol_deg": {%s}' % ",".join(
            '"%d":%s' % (i, f64_json(t)) for i, t in ev["loose"]))
        for key, flag in (("near_boundary", "nb"), ("near_180", "n180"),
                          ("near_tie", "tie")):
            parts.append('  "%s": %s' % (key, json.dumps(ev[flag], separators=(",", ":"))))
        return "{\n" + ",\n".join(parts) + "\n}\n", F * J


# -- the cases ---------------------------------------------------------------------

def rng_for(name):
    return np.random.default_rng(zlib.crc32(name.encode()))


def polygon_joint(name, vertices, twist=None, parent=None, child=None):
    j = jlref.Joint(name=name, kind="polygon", vertices=list(vertices), twist=twist)
    if parent is not None:
        j.parent = np.array(parent, float)
    if child is not None:
        j.child = np.array(child, float)
    return j


def ellipse_joint(name, a, b, twist=None, parent=None, child=None):
    j = jlref.Joint(name=name, kind="ellipse", ellipse=(a, b), twist=twist)
    if parent is not None:
        j.parent = np.array(parent, float)
    if child is not None:
        j.child = np.array(child, float)
    return j


def free_joint(name, twist=None):
    return jlref.Joint(name=name, twist=twist)


def qc_inputs(joint, qcs):
    """Frames of one joint given in its constraint frame."""
    return [[to_input(joint, np.asarray(q, float))] for q in qcs]


def st(psi, alpha, t=0.0):
    return jlref.qmul(jlref.swing_to(psi, alpha), jlref.twist_about_z(t))


def single(name, desc, joint, frames, projection=RADIAL, **kw):
    rng = rng_for(name)
    return Case(name, desc, [joint], random_inputs(rng, [joint], frames),
                projection, **kw)


def basic_cases():
    cases = []
    # The README's example, exactly.
    elbow = ellipse_joint("r_elbow", 10, 145, twist=(-80, 90))
    cases.append(Case(
        "readme_elbow", "The README example: identity and 90 deg about x are "
        "inside an ellipse (10, 145) with twist [-80, 90].", [elbow],
        [[[0, 0, 0, 1]], [[float(f32(0.7071068)), 0, 0, float(f32(0.7071068))]]]))

    # Twist ranges with no swing limit, incl. the wrap-around example (t = 175 in
    # [-150, 100] is 35 out toward -150).
    wrap = free_joint("wrist", twist=(-150, 100))
    ts = [175, -175, 125, 100, -150, 0, 99.9, -150.1, 180, 155, 154, 156,
          -100, 160, -179]
    cases.append(Case(
        "twist_wraparound", "Swing unlimited, twist [-150, 100]: t = 175 is 35 "
        "out toward -150 (not 75); t = 155 is a tie (plain clamp gives 100).",
        [wrap], qc_inputs(wrap, [st(20.0 * (k % 4), 37.0 * k, t)
                                 for k, t in enumerate(ts)])))

    # Twist ranges of every shape, on an ellipse, identity frames.
    tw = [ellipse_joint("zero_width", 40, 60, twist=(0, 0)),
          ellipse_joint("full", 40, 60, twist=(-180, 180)),
          ellipse_joint("top", 50, 30, twist=(170, 180)),
          ellipse_joint("bottom", 50, 30, twist=(-180, -170)),
          ellipse_joint("narrow", 80, 80, twist=(-10, 10)),
          ellipse_joint("offset", 80, 20, twist=(30, 150)),
          free_joint("free_range", twist=(-90, 45))]
    cases.append(Case("twist_ranges", "Zero-width, full, end-touching, narrow "
                      "and offset twist ranges, 37 frames.", tw,
                      random_inputs(rng_for("twist_ranges"), tw, 37)))

    # Polygons.
    tri = polygon_joint("tri", [(40, 0), (60, 120), (30, 240)], twist=(-45, 45))
    cases.append(single("polygon_triangle_radial", "A triangle, radial clamp.", tri, 200))
    cases.append(single("polygon_triangle_nearest", "A triangle, nearest clamp.", tri, 200, NEAREST))
    sq = polygon_joint("square", [(45, 45), (45, 135), (45, 225), (45, 315)])
    cases.append(single("polygon_square_nearest", "A square of 45 deg corners, "
                        "no twist limit, nearest clamp.", sq, 150, NEAREST))
    r8 = rng_for("polygon8")
    p8 = polygon_joint("p8", random_polygon(r8, 8), twist=random_twist(r8))
    cases.append(single("polygon_8_radial", "8 random vertices, radial.", p8, 200))
    cases.append(single("polygon_8_nearest", "8 random vertices, nearest.", p8, 200, NEAREST))
    r64 = rng_for("polygon64")
    p64 = polygon_joint("p64", random_polygon(r64, 64, 20, 100), twist=(-60, 75))
    cases.append(single("polygon_64_radial", "64 random vertices, radial.", p64, 200))
    cases.append(single("polygon_64_nearest", "64 random vertices, nearest.", p64, 200, NEAREST))
    cases.append(single("polygon_wrapping_list", "Vertex azimuths listed from "
                        "300 and wrapping past 360 to 20 and on.",
                        polygon_joint("wrap", [(50, 300), (70, 350), (40, 20),
                                               (65, 100), (35, 200)], twist=(-20, 120)),
                        120))
    cases.append(single("polygon_azimuths_beyond_360", "Azimuths 400..700 and "
                        "negative ones: only their value mod 360 matters.",
                        polygon_joint("big_az", [(30, 400), (60, 500), (45, 600),
                                                 (80, 700)]), 100, NEAREST))
    cases.append(single("polygon_negative_azimuths", "Azimuths from -170.",
                        polygon_joint("neg_az", [(25, -170), (55, -60), (35, 45),
                                                 (70, 120)], twist=(-30, 30)), 100))
    rw = rng_for("polygon_wide")
    wide = polygon_joint("wide", random_polygon(rw, 12, 100, 170), twist=(-120, 120))
    cases.append(single("polygon_wide_radial", "12 vertices at polar 100..170: "
                        "a region covering most of the sphere.", wide, 150))
    cases.append(single("polygon_wide_nearest", "The wide polygon, nearest.", wide, 150, NEAREST))
    rt = rng_for("polygon_thin")
    thin = polygon_joint("thin", random_polygon(rt, 6, 2, 10), twist=(-5, 5))
    cases.append(single("polygon_thin_nearest", "6 vertices at polar 2..10, "
                        "twist [-5, 5], nearest.", thin, 150, NEAREST))
    cases.append(single("polygon_thin_radial", "The thin polygon, radial.", thin, 150))

    # Ellipses.
    for name, a, b, tw_ in (("elbow", 10, 145, (-80, 90)), ("circle", 30, 30, None),
                            ("wide", 170, 60, (-30, 30)), ("tiny", 2, 5, (-2, 2)),
                            ("flat", 3, 170, (0, 90))):
        j = ellipse_joint(name, a, b, twist=tw_)
        for proj, tag in ((RADIAL, "radial"), (NEAREST, "nearest")):
            cases.append(single(f"ellipse_{name}_{tag}", f"Ellipse ({a}, {b}), "
                                f"twist {tw_}, {tag} clamp.", j, 120, proj))

    # No swing limit.
    cases.append(single("none_twist", "Swing unlimited, twist [-30, 45].",
                        free_joint("free", twist=(-30, 45)), 120))
    cases.append(single("none_none", "No limit at all: every valid input comes "
                        "back unchanged.", free_joint("loose"), 60))
    return cases


def frame_cases():
    cases = []
    rf = rng_for("frames")
    pj = polygon_joint("p_framed", random_polygon(rf, 7, 20, 90), twist=(-70, 40),
                       parent=random_frame(rf), child=random_frame(rf))
    ej = ellipse_joint("e_framed", 35, 70, twist=(-20, 100),
                       parent=random_frame(rf), child=random_frame(rf))
    only_p = ellipse_joint("parent_only", 50, 25, twist=(-45, 45),
                           parent=random_frame(rf))
    only_c = polygon_joint("child_only", [(30, 10), (50, 130), (70, 250)],
                           child=random_frame(rf))
    half_turn = ellipse_joint("half_turn_frames", 60, 40, twist=(-30, 60),
                              parent=[0, 0, 1, 0], child=[1, 0, 0, 0])
    for j in (pj, ej):
        for proj, tag in ((RADIAL, "radial"), (NEAREST, "nearest")):
            cases.append(single(f"frames_{j.kind}_{tag}", f"Non-identity parent "
                                f"and child frames, {j.kind}, {tag}.", j, 150, proj))
    mix = [only_p, only_c, half_turn]
    cases.append(Case("frames_one_sided", "Only P, only C, and 180-degree frames "
                      "(whose JSON omits w = 0).", mix,
                      random_inputs(rng_for("frames_one_sided"), mix, 60)))
    return cases


def many_cases():
    cases = []
    r = rng_for("many_joints")
    js = [random_joint(r, f"joint_{i:02d}") for i in range(60)]
    cases.append(Case("many_joints_radial", "60 joints of mixed limits and "
                      "random frames, 20 frames.", js, random_inputs(r, js, 20)))
    r = rng_for("many_joints_nearest")
    js = [random_joint(r, f"j{i}") for i in range(40)]
    cases.append(Case("many_joints_nearest", "40 joints, 12 frames, nearest.",
                      js, random_inputs(r, js, 12), NEAREST))
    r = rng_for("many_frames")
    js = [random_joint(r, f"limb{i}") for i in range(4)]
    cases.append(Case("many_frames", "4 joints, 301 frames (joint-major blocks "
                      "and a tail).", js, random_inputs(r, js, 301)))
    r = rng_for("one_joint_many_frames")
    j = random_joint(r, "solo")
    cases.append(Case("one_joint_many_frames", "1 joint, 1000 frames.", [j],
                      random_inputs(r, [j], 1000), NEAREST))
    one = [random_joint(rng_for("single_frame"), f"k{i}") for i in range(33)]
    cases.append(Case("single_frame", "33 joints in one frame.", one,
                      random_inputs(rng_for("single_frame_in"), one, 1)))
    return cases


def special_inputs(rng):
    """Hygiene inputs: (quaternion, note)."""
    nan, inf = float("nan"), float("inf")
    s = [[nan, 0, 0, 1], [0, inf, 0, 1], [0, 0, -inf, 0.5], [nan] * 4,
         [inf, -inf, inf, -inf], [0, 0, 0, 0], [-0.0, -0.0, -0.0, -0.0],
         [1e-40, 0, 0, 0], [3e-7, 0, 0, 0], [1e-30, 1e-30, 1e-30, 1e-30],
         [0, 0, 2e-6, 2e-6], [3e-6, -1e-6, 0, 5e-6],
         [1e20, 0, 0, 1e20], [3e38, 3e38, 0, 0], [3.4028235e38, 0, 0, 0],
         [1e30, 1, 1, 1], [nan, 1e30, 0, 0], [1e-20, 0, 0, 1]]
    for scale in (0.5, 2.0, 100.0, 1e-3, 0.9985, 1.0005, 0.9995, 1.002, 1e6):
        s.append(list(random_unit_quat(rng) * scale))
    return [[float(f32(c)) for c in q] for q in s]


def hygiene_cases():
    cases = []
    r = rng_for("hygiene")
    j = ellipse_joint("hygiene", 30, 50, twist=(-40, 40), parent=random_frame(r),
                      child=random_frame(r))
    rows = [[q] for q in special_inputs(r)]
    for proj, tag in ((RADIAL, "radial"), (NEAREST, "nearest")):
        cases.append(Case(f"hygiene_{tag}", "NaN, Inf, zero, tiny, huge and "
                          "non-unit inputs (bit 2 renormalized, bit 3 invalid: "
                          "rest pose P C^-1, excess 0).", [j], rows, proj))
    # Special inputs scattered among ordinary ones, several joints: SIMD lanes
    # that mix both.
    r = rng_for("hygiene_mixed")
    js = [random_joint(r, f"h{i}") for i in range(5)]
    frames = random_inputs(r, js, 40)
    specials = special_inputs(r)
    for k in range(70):
        f, jj = int(r.integers(0, 40)), int(r.integers(0, 5))
        frames[f][jj] = specials[k % len(specials)]
    cases.append(Case("hygiene_mixed", "Hygiene inputs scattered among "
                      "ordinary ones, 5 joints x 40 frames.", js, frames))
    return cases


def edge_cases():
    cases = []
    verts = [(40, 0), (60, 90), (50, 180), (30, 270)]
    j = polygon_joint("edges", verts, twist=(-60, 60))
    mid_alpha = 45.0
    qcs = [
        [0, 0, 0, 1], [0, 0, 0, -1],                       # identity, both signs
        st(0, 0, 30), st(0, 0, -59.9),                     # psi = 0, twist only
        [0, 0, 1, 0], [0, 0, -1, 0], st(0, 0, 179.99),     # t = +-180 (w = 0)
        st(40, 0), st(60, 90, 10), st(30, 270, -10),       # on vertices
        st(jlref.boundary_polar(j, mid_alpha), mid_alpha), # on an edge
        st(jlref.boundary_polar(j, 135.0) + 0.01, 135.0),  # just outside
        st(jlref.boundary_polar(j, 225.0) - 0.01, 225.0),  # just inside
        [1, 0, 0, 0], [0, 1, 0, 0], [0.6, 0.8, 0, 0],      # psi = 180
        st(179.995, 33), st(179.9, 100, 20), st(179.5, -120, -70),
        st(170, 10, 90), [0.6, 0, 0.8, 0], [0, -0.8, 0.6, 0],  # w = 0, swung
        st(20, 10, 60), st(20, 10, -60), st(20, 10, 60.01),  # twist at the ends
    ]
    for proj, tag in ((RADIAL, "radial"), (NEAREST, "nearest")):
        cases.append(Case(f"edge_cases_{tag}", "Identity, psi = 0 and near 180, "
                          "t = +-180, w = 0, a' on a vertex and on an edge, twist "
                          "exactly at its ends.", [j],
                          qc_inputs(j, qcs), proj))
    return cases


def option_cases():
    r = rng_for("options")
    js = [random_joint(r, f"o{i}") for i in range(3)]
    frames = random_inputs(r, js, 30)
    return [
        Case("options_check_only", "clamp = false, report_excess = false: "
             "status only.", js, frames, clamp=False, report_excess=False),
        Case("options_excess_only", "report_excess only.", js, frames,
             clamp=False, report_excess=True),
        Case("options_clamp_only", "clamp only, nearest.", js, frames, NEAREST,
             clamp=True, report_excess=False),
        Case("snake_case_names", "The limit set in the proto's original "
             "snake_case field names.", js, frames, snake=True),
    ]


def example_cases():
    path = REPO / "examples" / "human_skeleton.json"
    doc = json.loads(path.read_text())
    js = [jlref.Joint.from_json(j) for j in doc["joints"]]
    cases = []
    for proj, tag in ((RADIAL, "radial"), (NEAREST, "nearest")):
        name = f"human_skeleton_{tag}"
        ls = dict(doc, name="vec." + name)
        cases.append(Case(name, "examples/human_skeleton.json, 24 frames, "
                          f"{tag}.", js, random_inputs(rng_for(name), js, 24),
                          proj, limit_set=ls))
    return cases


def all_cases():
    return (basic_cases() + frame_cases() + many_cases() + hygiene_cases() +
            edge_cases() + option_cases() + example_cases())


def stream_cases():
    """The Stream cases (speed rule, subjects): stream_vectors.py."""
    import stream_vectors  # imports this module: loaded on first use
    return stream_vectors.all_cases()


def write_dir(out_dir, cases):
    out_dir.mkdir(parents=True, exist_ok=True)
    names = [c.name for c in cases]
    assert len(set(names)) == len(names), "duplicate case names"
    for old in out_dir.glob("*.json"):
        if old.stem not in names:
            old.unlink()
    total_q, total_b = 0, 0
    for c in cases:
        text, count = c.to_json()
        (out_dir / f"{c.name}.json").write_text(text)
        total_q += count
        total_b += len(text)
    print(f"{len(cases)} cases, {total_q} quaternions, {total_b} bytes "
          f"in {out_dir}")


def write(out_dir):
    write_dir(out_dir, all_cases())
    write_dir(out_dir / STREAMS, stream_cases())


# -- the staleness check ---------------------------------------------------------------

# Regenerating on another machine moves the reference's double-precision
# answers by rounding only: numpy picks SIMD kernels by CPU (on AVX-512 its
# sin, cos and arctan2 are other polynomials) and OpenBLAS picks its dot
# kernels by CPU, a few ulps apart; every answer is a well-conditioned
# function of those (the ellipse NEAREST point too: a simple root, found by
# bisection), so it moves by about 1e-12 deg. `--check` therefore compares the
# expected excess angles and clamped rotations to within REGEN_TOL_DEG, 1e-6
# deg: 1 % of the 1e-4 deg the consumers are held to, so any change of the
# reference that a consumer could notice is caught, and a million times what
# rounding moves. On top of it comes the quantum of the printed number (9
# significant digits: 1e-6 deg for an excess above 100 deg), by which a
# rounding flip of the last digit changes it. Everything else compares
# exactly: case names, counts, inputs, options, status bytes, flags, the
# indices of loose tolerances; the loose tolerances' values (4 s rounded up
# to 2 significant digits) to within one step of that rounding.
REGEN_TOL_DEG = 1e-6
TOLERANT = ("swing_excess_deg", "twist_excess_deg", "rotations")
# The stream cases' speed figures (deg/s) are angles over the frame gap:
# they may move by REGEN_TOL_DEG over the shortest gap of a case, at most
# 1 / 1e-3 s. Their tolerances (speed_tol_deg_s) likewise.
REGEN_TOL_DEG_S = REGEN_TOL_DEG * 1e3
TOLERANT_SPEED = ("speed_excess_deg_s",)


def print_quantum(v):
    """The spacing of f64_json's 9 significant digits at |v|."""
    v = abs(float(v))
    return 0.0 if v == 0.0 else 10.0 ** (math.floor(math.log10(v)) - 8)


def compare_case(old, new):
    """Differences between two parsed vector files: (problems, largest
    deviation in degrees seen in the tolerant fields)."""
    problems, worst = [], 0.0
    if set(old) != set(new):
        problems.append(f"keys differ: {sorted(set(old) ^ set(new))}")
        return problems, worst
    for key in sorted(old):
        a, b = old[key], new[key]
        if key == "expected":
            if set(a) != set(b):
                problems.append(f"expected: keys differ: {sorted(set(a) ^ set(b))}")
                continue
            for k in sorted(a):
                if k in TOLERANT_SPEED:
                    problems += compare_numbers(f"expected.{k}", a[k], b[k],
                                                REGEN_TOL_DEG_S)
                    continue
                if k not in TOLERANT:
                    if a[k] != b[k]:
                        diff = [i for i, (x, y) in enumerate(zip(a[k], b[k])) if x != y]
                        problems.append(f"expected.{k} differs" + (
                            f" (length {len(a[k])} vs {len(b[k])})" if len(a[k]) != len(b[k])
                            else f" at {diff[:5]}"))
                    continue
                if len(a[k]) != len(b[k]):
                    problems.append(f"expected.{k}: length {len(a[k])} vs {len(b[k])}")
                    continue
                if k == "rotations":
                    for i in range(0, len(a[k]), 4):
                        qa, qb = np.array(a[k][i:i + 4]), np.array(b[k][i:i + 4])
                        dev = jlref.rotation_angle(qa, qb)
                        quantum = math.degrees(2.0 * math.hypot(
                            *[max(print_quantum(x), print_quantum(y)) for x, y in zip(qa, qb)]))
                        worst = max(worst, dev)
                        if not dev <= REGEN_TOL_DEG + quantum:
                            problems.append(f"expected.rotations[{i // 4}] moved by {dev:.3g} deg "
                                            f"(allowed {REGEN_TOL_DEG + quantum:.3g})")
                else:
                    for i, (x, y) in enumerate(zip(a[k], b[k])):
                        dev = abs(x - y)
                        allowed = REGEN_TOL_DEG + max(print_quantum(x), print_quantum(y))
                        worst = max(worst, dev)
                        if not dev <= allowed:
                            problems.append(f"expected.{k}[{i}] moved by {dev:.3g} deg "
                                            f"(allowed {allowed:.3g})")
        elif key == "batches":
            # Stream cases: every batch is compared like a case.
            if len(a) != len(b):
                problems.append(f"batches: {len(a)} vs {len(b)}")
                continue
            for i, (x, y) in enumerate(zip(a, b)):
                p, dev = compare_case(x, y)
                problems += [f"batches[{i}].{q}" for q in p]
                worst = max(worst, dev)
        elif key == "speed_tol_deg_s":
            problems += compare_numbers(key, a, b, REGEN_TOL_DEG_S)
        elif key == "loose_tol_deg":
            if set(a) != set(b):
                problems.append(f"loose_tol_deg: indices differ: {sorted(set(a) ^ set(b))}")
                continue
            for i in sorted(a, key=int):
                step = 10.0 ** (math.floor(math.log10(max(a[i], b[i]))) - 1)
                if not abs(a[i] - b[i]) <= step * (1 + 1e-9):
                    problems.append(f"loose_tol_deg[{i}]: {a[i]} vs {b[i]}")
        elif a != b:
            problems.append(f"{key} differs")
    return problems, worst


def compare_numbers(what, a, b, tol):
    """Problems of two lists of numbers that must agree within tol (plus the
    quantum of their printing)."""
    if len(a) != len(b):
        return [f"{what}: length {len(a)} vs {len(b)}"]
    out = []
    for i, (x, y) in enumerate(zip(a, b)):
        allowed = tol + max(print_quantum(x), print_quantum(y))
        if not abs(x - y) <= allowed:
            out.append(f"{what}[{i}] moved by {abs(x - y):.3g} (allowed {allowed:.3g})")
    return out


def vector_paths(root):
    """name -> path of every vector file: the cases and the stream cases."""
    return {p.relative_to(root).as_posix(): p
            for p in sorted(root.glob("*.json")) + sorted(root.glob(STREAMS + "/*.json"))}


def compare_dirs(committed, fresh, limit=10):
    """0 when every vector file of `fresh` matches `committed` (the rules
    above); prints what differs."""
    old = vector_paths(committed)
    new = vector_paths(fresh)
    bad, worst, identical = [], 0.0, 0
    for n in sorted(set(new) | set(old)):
        if n not in old or n not in new:
            print(f"{committed / n}: {'missing' if n not in old else 'not generated any more'}")
            bad.append(n)
            continue
        text_old, text_new = old[n].read_bytes(), new[n].read_bytes()
        if text_old == text_new:
            identical += 1
            continue
        problems, dev = compare_case(json.loads(text_old), json.loads(text_new))
        worst = max(worst, dev)
        if problems:
            bad.append(n)
            print(f"{committed / n}: stale: " + "; ".join(problems[:limit]) +
                  (f"; and {len(problems) - limit} more" if len(problems) > limit else ""))
    if bad:
        print(f"{len(bad)} vector files differ: run {Path(__file__).name} and "
              "commit tests/vectors")
        return 1
    print(f"{len(new)} vector files up to date ({identical} byte for byte; the "
          f"others within {REGEN_TOL_DEG:g} deg, largest deviation {worst:.3g} deg)")
    return 0


def check(committed):
    """0 when regenerating reproduces `committed` (compare_dirs)."""
    with tempfile.TemporaryDirectory(prefix="jointlimits-vectors-") as tmp:
        write(Path(tmp))
        return compare_dirs(committed, Path(tmp))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "tests" / "vectors")
    ap.add_argument("--check", action="store_true",
                    help="compare a fresh run with --out instead of writing")
    ap.add_argument("--compare", nargs=2, type=Path, metavar=("COMMITTED", "FRESH"),
                    help="compare two directories of vector files")
    args = ap.parse_args()
    if args.compare:
        return compare_dirs(*args.compare)
    if args.check:
        return check(args.out)
    write(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
