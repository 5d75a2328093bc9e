"""The stream conformance vectors: tests/vectors/streams/*.json.

Each case is one Stream call: limit sets stored first, then batches with a
subject and (mostly) timestamps, evaluated by the reference's speed rule
(jlref.evaluate_frames) with one history per (limit set, subject), at most
max_subjects of them, least recently used dropped first, exactly as the
server keeps them. The format is in tests/vectors/README.md.
"""

from __future__ import annotations

import json
import math
from collections import OrderedDict

import numpy as np

import jlref
import make_vectors as mv
from jlref import NEAREST, RADIAL

FORMAT = "jointlimits-stream-vectors/1"
DEFAULT_MAX_GAP_MS = 250
DEFAULT_MAX_SUBJECTS = 4096

SPEED_TOLERANCES = {
    # |speed excess - expected| <= (speed_angle_tol_deg + the previous result
    # rotation's own tolerance) / dt: written out per quaternion.
    "speed_angle_tol_deg": 1e-3,
    # A turn within this (plus the previous result's tolerance) of the
    # allowed angle is near_speed: bit 4 may go either way.
    "near_speed_deg": 1e-3,
}


class Batch:
    """One FrameBatch: rotations frames x joints x 4 (float32 values)."""

    def __init__(self, limit_set, subject, rotations, times=None, clamp=False,
                 report_excess=True, projection=RADIAL):
        self.limit_set = limit_set
        self.subject = subject
        self.rotations = rotations
        self.times = times  # None: no frame_time_us
        self.clamp = clamp
        self.report_excess = report_excess
        self.projection = projection


def check_times(times, frames, history):
    """None, or (message parts the error must contain)."""
    if len(times) != frames:
        return ["frame_time_us", "timestamps"]
    if history is not None and times[0] <= history.time_us:
        return ["frame_time_us", "frame 0", "last frame"]
    for f in range(1, len(times)):
        if times[f] <= times[f - 1]:
            return ["frame_time_us", f"frame {f} "]
    return None


class StreamCase:
    def __init__(self, name, description, sets, batches,
                 max_gap_ms=DEFAULT_MAX_GAP_MS,
                 max_subjects=DEFAULT_MAX_SUBJECTS):
        self.name = name
        self.description = description
        self.sets = sets  # name -> [Joint]
        self.batches = batches
        self.max_gap_ms = max_gap_ms
        self.max_subjects = max_subjects

    def server_args(self):
        args = []
        if self.max_gap_ms != DEFAULT_MAX_GAP_MS:
            args.append(f"--speed-max-gap-ms={self.max_gap_ms}")
        if self.max_subjects != DEFAULT_MAX_SUBJECTS:
            args.append(f"--max-subjects-per-stream={self.max_subjects}")
        return args

    def limit_set_json(self, name):
        return {"name": name,
                "joints": [mv.joint_json(j) for j in self.sets[name]]}

    # The simulation of one Stream call.

    def run(self):
        lru = OrderedDict()  # (set, subject) -> (History, per-joint tol)
        out = []
        for seq, b in enumerate(self.batches, start=1):  # seq 0 is unset on the wire
            joints = self.sets[b.limit_set]
            key = (b.limit_set, b.subject)
            before = lru.get(key)
            if b.times is not None:
                err = check_times(b.times, len(b.rotations),
                                  before[0] if before else None)
                if err is not None:
                    out.append(self.error_json(seq, b, err))
                    continue
            exp, after = self.expect(b, joints, before)
            if b.times is not None:
                if key in lru:
                    lru.move_to_end(key)
                elif len(lru) >= self.max_subjects:
                    lru.popitem(last=False)
                lru[key] = after
            # Evaluate (unary) applies the rule within the batch alone.
            unary, _ = self.expect(b, joints, None)
            same = json.dumps(unary["expected"]) == json.dumps(exp["expected"])
            out.append(self.batch_json(seq, b, exp, same))
        return out

    def expect(self, b, joints, before):
        """The expected answer of one batch, and the subject's history (and
        its tolerances) after it."""
        tol = mv.TOLERANCES
        gap_us = self.max_gap_ms * 1000
        F, J = len(b.rotations), len(joints)
        if b.times is not None:
            hist, hist_tol = before if before else (None, [0.0] * J)
            rows, new_hist = jlref.evaluate_frames(
                joints, b.rotations, b.times, hist, b.projection, b.clamp,
                gap_us)
        else:
            rows = [[jlref.SpeedResult(pose=jlref.evaluate(j, q, b.projection))
                     for j, q in zip(joints, frame)] for frame in b.rotations]
            new_hist, hist_tol = None, None
        ex = {k: [] for k in ("status", "swing", "twist", "speed", "rot", "nb",
                              "n180", "tie", "ns", "speed_tol")}
        loose = []
        violating = 0
        for f, row in enumerate(rows):
            any_out = False
            next_tol = []
            for j, (joint, sr) in enumerate(zip(joints, row)):
                i = f * J + j
                q = b.rotations[f][j]
                r = sr.pose
                pose_only = jlref.evaluate(joint, q, b.projection)
                fl = mv.pose_flags(joint, q, pose_only, b.projection)
                qtol = fl.loose if fl.loose is not None else tol["angle_tol_deg"]
                near_speed = 0
                stol = 0.0
                if not math.isnan(sr.theta_deg):
                    margin = SPEED_TOLERANCES["near_speed_deg"] + hist_tol[j]
                    dt_s = (b.times[f] - (b.times[f - 1] if f else
                                          before[0].time_us)) * 1e-6
                    near_speed = int(abs(sr.theta_deg - sr.allowed_deg) < margin)
                    stol = (SPEED_TOLERANCES["speed_angle_tol_deg"] +
                            hist_tol[j]) / dt_s
                    if near_speed and b.clamp:
                        raise ValueError(
                            f"{self.name}: batch {b.subject!r} frame {f} joint "
                            f"{j}: a turn at its limit in a clamped chain")
                if sr.target is not None:
                    # Turned toward the input, then clamped: the result also
                    # carries the previous result's tolerance; the turned
                    # rotation must not sit on a pose boundary (it would be
                    # ill-conditioned, and clamp chains depend on it).
                    t = jlref.evaluate(joint, sr.target, b.projection)
                    tf = mv.pose_flags(joint, sr.target, t, b.projection)
                    if tf.nb or tf.n180 or tf.tie or tf.loose is not None:
                        raise ValueError(
                            f"{self.name}: frame {f} joint {j}: the turned "
                            "rotation is ill-conditioned")
                    qtol = tol["angle_tol_deg"] + hist_tol[j]
                    if qtol > 2 * tol["angle_tol_deg"]:
                        loose.append((i, mv.ceil2(qtol)))
                elif fl.loose is not None:
                    loose.append((i, fl.loose))
                ex["status"].append(r.status)
                ex["swing"].append(r.swing_excess)
                ex["twist"].append(r.twist_excess)
                ex["speed"].append(sr.speed_excess)
                ex["rot"].append(r.clamped)
                ex["nb"].append(fl.nb)
                ex["n180"].append(fl.n180)
                ex["tie"].append(fl.tie)
                ex["ns"].append(near_speed)
                ex["speed_tol"].append(stol)
                any_out |= bool(r.status & 3)
                if b.clamp:
                    # What the next frame's turn is measured from.
                    t_ = qtol + (tol["near_boundary_deg"] if fl.nb else 0.0)
                    if fl.n180 or fl.tie:
                        t_ = 180.0
                    next_tol.append(t_ if not r.status & jlref.INVALID_INPUT
                                    else 0.0)
                else:
                    next_tol.append(0.0)
            violating += any_out
            hist_tol = next_tol
        expected = {"status": ex["status"]}
        if b.report_excess:
            expected["swing_excess_deg"] = ex["swing"]
            expected["twist_excess_deg"] = ex["twist"]
            if b.times is not None:
                expected["speed_excess_deg_s"] = ex["speed"]
        if b.clamp:
            expected["rotations"] = [c for q in ex["rot"] for c in q]
        expected["violating_frames"] = violating
        res = {"expected": expected, "loose": loose, "nb": ex["nb"],
               "n180": ex["n180"], "tie": ex["tie"], "ns": ex["ns"],
               "speed_tol": ex["speed_tol"] if b.times is not None else None}
        return res, ((new_hist, hist_tol) if new_hist is not None else None)

    # JSON.

    def head(self, seq, b):
        F = len(b.rotations)
        J = len(self.sets[b.limit_set])
        parts = [
            '"seq": %d' % seq,
            '"limit_set": %s' % json.dumps(b.limit_set),
            '"subject": %s' % json.dumps(b.subject),
            '"frame_count": %d' % F,
            '"joint_count": %d' % J,
            '"options": %s' % json.dumps({"clamp": b.clamp,
                                          "projection": b.projection,
                                          "report_excess": b.report_excess}),
        ]
        if b.times is not None:
            parts.append('"frame_time_us": %s' % json.dumps(
                [int(t) for t in b.times], separators=(",", ":")))
        flat = [c for frame in b.rotations for q in frame for c in q]
        parts.append('"rotations": %s' % rows(flat, mv.f32_json, 4 * J, 6))
        return parts

    def error_json(self, seq, b, contains):
        parts = self.head(seq, b)
        parts.append('"error": %s' % json.dumps(
            {"code": 3, "message_contains": contains + ["subject"]}))
        return "    {\n" + ",\n".join("      " + p for p in parts) + "\n    }"

    def batch_json(self, seq, b, exp, unary_same):
        J = len(self.sets[b.limit_set])
        parts = self.head(seq, b)
        e = exp["expected"]
        items = ['"status": %s' % json.dumps(e["status"], separators=(",", ":"))]
        for k in ("swing_excess_deg", "twist_excess_deg", "speed_excess_deg_s"):
            if k in e:
                items.append('"%s": [%s]' % (k, ",".join(mv.f64_json(v)
                                                       for v in e[k])))
        if "rotations" in e:
            items.append('"rotations": %s' % rows(e["rotations"], mv.f64_json,
                                                   4 * J, 8))
        items.append('"violating_frames": %d' % e["violating_frames"])
        parts.append('"expected": {\n%s\n      }' % ",\n".join(
            "        " + it for it in items))
        parts.append('"loose_tol_deg": {%s}' % ",".join(
            '"%d":%s' % (i, mv.f64_json(t)) for i, t in exp["loose"]))
        for key, flag in (("near_boundary", "nb"), ("near_180", "n180"),
                          ("near_tie", "tie"), ("near_speed", "ns")):
            parts.append('"%s": %s' % (key, json.dumps(exp[flag],
                                                       separators=(",", ":"))))
        if exp["speed_tol"] is not None:
            parts.append('"speed_tol_deg_s": [%s]' % ",".join(
                mv.f64_json(v) for v in exp["speed_tol"]))
        parts.append('"unary_same": %s' % json.dumps(unary_same))
        return "    {\n" + ",\n".join("      " + p for p in parts) + "\n    }"

    def to_json(self):
        batches = self.run()
        tolerances = dict(mv.TOLERANCES, **SPEED_TOLERANCES)
        sets = [self.limit_set_json(n) for n in self.sets]
        parts = [
            '  "format": %s' % json.dumps(FORMAT),
            '  "name": %s' % json.dumps(self.name),
            '  "description": %s' % json.dumps(self.description),
            '  "server_args": %s' % json.dumps(self.server_args()),
            '  "speed_max_gap_ms": %d' % self.max_gap_ms,
            '  "max_subjects_per_stream": %d' % self.max_subjects,
            '  "tolerances": %s' % json.dumps(tolerances),
            '  "limit_sets": [\n%s\n  ]' % ",\n".join(
                "    " + json.dumps(s, separators=(",", ":")) for s in sets),
            '  "batches": [\n%s\n  ]' % ",\n".join(batches),
        ]
        count = sum(len(b.rotations) * len(self.sets[b.limit_set])
                    for b in self.batches)
        return "{\n" + ",\n".join(parts) + "\n}\n", count


def rows(values, fmt, per_row, indent):
    items = [fmt(v) for v in values]
    lines = [",".join(items[i:i + per_row]) for i in range(0, len(items), per_row)]
    pad = " " * indent
    return ("[\n" + ",\n".join(pad + "  " + ln for ln in lines) + "\n" + pad +
            "]") if lines else "[]"


# -- motion ----------------------------------------------------------------------

def f32q(q):
    return [float(mv.f32(c)) for c in q]


def about(axis, deg):
    a = np.asarray(axis, float)
    return jlref.axis_angle(a / np.linalg.norm(a), deg)


def walk(rng, start, frames, step_deg):
    """A smooth random walk of `frames` unit rotations: each turns by about
    step_deg about a slowly changing axis."""
    q = np.asarray(start, float)
    axis = rng.normal(size=3)
    out = []
    for _ in range(frames):
        axis = axis + 0.3 * rng.normal(size=3)
        q = jlref.qnormalize(jlref.qmul(about(axis, step_deg * rng.uniform(0.5, 1.0)), q))
        out.append(q.copy())
    return out


def inside_start(rng, joint):
    """A rotation well inside the joint's pose limits (q = P q_c C^-1)."""
    alpha = rng.uniform(-180, 180)
    f = jlref.boundary_polar(joint, alpha)
    psi = min(f, 170.0) * rng.uniform(0.0, 0.4)
    t = 0.0
    if joint.twist_limited():
        lo, hi = joint.twist
        t = lo + (hi - lo) * rng.uniform(0.35, 0.65)
    q_c = mv.st(psi, alpha, t)
    return jlref.qmul(jlref.qmul(joint.P(), q_c), jlref.qconj(joint.C()))


def times_at(start, count, step_us):
    return [start + int(round(k * step_us)) for k in range(count)]


def frames_of(tracks):
    """Per-joint lists of rotations -> frames x joints (float32)."""
    return [[f32q(t[f]) for t in tracks] for f in range(len(tracks[0]))]


# -- the cases ---------------------------------------------------------------------

def speed_joint(name, speed, kind="ellipse", twist=(-90.0, 90.0), **kw):
    if kind == "ellipse":
        j = mv.ellipse_joint(name, kw.get("a", 80.0), kw.get("b", 60.0),
                             twist=twist)
    else:
        j = mv.free_joint(name, twist=twist)
    j.max_speed = speed
    return j


def first_frames_and_gaps():
    rng = mv.rng_for("speed_first_frames_and_gaps")
    js = [speed_joint("arm", 360.0), speed_joint("free", 0.0, kind="none",
                                                 twist=None),
          speed_joint("leg", 720.0, kind="none", twist=(-120.0, 120.0))]
    start = [inside_start(rng, j) for j in js]
    tracks = [walk(rng, s, 40, 3.0) for s in start]
    # Teleports: arm at frames 3, 12, 20, 26, 33; leg at 12.
    for f in (3, 12, 20, 26, 33):
        tracks[0][f] = jlref.qmul(about([0, 1, 0.2], 60.0), tracks[0][f])
    tracks[2][12] = jlref.qmul(about([1, 0, 0], 45.0), tracks[2][12])
    fr = frames_of(tracks)
    # 60 Hz timestamps rounded to microseconds (gaps of 16666 and 16667).
    t = times_at(5_000_000, 14, 16666.67)
    t += [t[-1] + 250001 + x for x in times_at(0, 8, 16666.67)]
    t += [t[-1] + 250000 + 8333 * k for k in range(6)]
    t += [t[-1] + 5_000_000 + x for x in (0, 16000, 300000, 316667, 333000,
                                          350100, 366000, 383333)]
    assert len(t) == 36
    batches = [
        Batch("speed.gaps", "avatar-1", fr[0:8], t[0:8]),
        # Follows the first batch's last frame.
        Batch("speed.gaps", "avatar-1", fr[8:14], t[8:14]),
        # 250001 us after the last frame: no verdict for its first frame.
        Batch("speed.gaps", "avatar-1", fr[14:22], t[14:22]),
        # No timestamps: checked without the rule; the history stays.
        Batch("speed.gaps", "avatar-1", fr[22:26]),
        # Exactly 250000 us after the last timed frame: a verdict.
        Batch("speed.gaps", "avatar-1", fr[26:32], t[22:28]),
        # 5 s later (no verdict), then a gap of 284 ms inside the batch, then
        # uneven gaps.
        Batch("speed.gaps", "avatar-1", fr[32:40], t[28:36]),
    ]
    return StreamCase("speed_first_frames_and_gaps", "One subject over six "
                      "batches at 60 Hz with teleports: first frames, a gap of "
                      "250001 us (no verdict) and of exactly 250000 us "
                      "(verdict), a batch without timestamps (history kept), a "
                      "gap within a batch, a joint without a speed limit; "
                      "check only.", {"speed.gaps": js}, batches)


def clamped_history():
    rng = mv.rng_for("speed_clamped_history")
    js = [speed_joint("shoulder", 200.0, a=100.0, b=70.0, twist=(-80, 80)),
          speed_joint("elbow", 500.0, a=10.0, b=140.0, twist=(-60, 90)),
          speed_joint("neck", 1000.0, kind="none", twist=(-50, 50)),
          speed_joint("spine", 0.0, a=30.0, b=30.0, twist=(-20, 20))]
    start = [inside_start(rng, j) for j in js]
    tracks = [walk(rng, s, 36, 1.0) for s in start]
    # A teleport of 90 deg that stays: the clamped output chases the input
    # at the limit's speed over the following frames and batches.
    jump = about([0.3, 1.0, 0.1], 90.0)
    for f in range(4, 36):
        tracks[0][f] = jlref.qmul(jump, tracks[0][f])
    # The neck jumps 40 deg out of its twist range once.
    tracks[2][9] = jlref.qmul(about([0, 0, 1], 40.0), tracks[2][9])
    fr = frames_of(tracks)
    t0 = 1_000
    ts = times_at(t0, 36, 8333.33)
    batches = [
        Batch("speed.clamp", "p", fr[0:10], ts[0:10], clamp=True),
        Batch("speed.clamp", "p", fr[10:22], ts[10:22], clamp=True,
              projection=NEAREST),
        Batch("speed.clamp", "p", fr[22:36], ts[22:36], clamp=True),
    ]
    return StreamCase("speed_clamped_history", "clamp = true: a shoulder "
                      "teleports 90 deg and stays, and its clamped output "
                      "follows at 200 deg/s across three batches (the history "
                      "is the clamped rotation); a neck jumps out of its twist "
                      "range (turned, then clamped into it); 120 Hz.",
                      {"speed.clamp": js}, batches)


def invalid_frames():
    rng = mv.rng_for("speed_invalid_frames")
    js = [speed_joint("a", 300.0), speed_joint("b", 300.0, kind="none",
                                               twist=None)]
    start = [inside_start(rng, j) for j in js]
    tracks = [walk(rng, s, 24, 2.0) for s in start]
    fr = frames_of(tracks)
    nan = float("nan")
    fr[2][0] = [nan, 0.0, 0.0, 1.0]           # invalid: no verdict here, next
    fr[3][0] = f32q(jlref.qmul(about([1, 0, 0], 50), tracks[0][3]))
    fr[5][1] = [0.0, 0.0, 0.0, 0.0]           # invalid
    fr[7][0] = [-c for c in fr[7][0]]         # -q: the same rotation
    fr[8][0] = [2.0 * c for c in fr[8][0]]    # renormalized
    fr[9][1] = [0.5 * c for c in f32q(jlref.qmul(about([0, 1, 0], 40), tracks[1][9]))]
    fr[13][0] = [float("inf"), 0.0, 0.0, 1.0]  # invalid, clamped batch
    fr[14][0] = f32q(jlref.qmul(about([0, 0, 1], 30), tracks[0][14]))
    fr[17][1] = [-c for c in f32q(jlref.qmul(about([1, 1, 0], 70), tracks[1][17]))]
    fr[20][0] = [3e-7, 0.0, 0.0, 0.0]          # invalid (tiny) at a batch end
    fr[21][0] = f32q(jlref.qmul(about([1, 0, 0], 60), tracks[0][21]))
    ts = times_at(100, 24, 10000)
    batches = [
        Batch("speed.invalid", "x", fr[0:12], ts[0:12]),
        Batch("speed.invalid", "x", fr[12:21], ts[12:21], clamp=True),
        Batch("speed.invalid", "x", fr[21:24], ts[21:24], clamp=True),
    ]
    return StreamCase("speed_invalid_frames", "Invalid inputs (NaN, zero, Inf, "
                      "tiny) give no verdict to their frame and to the next "
                      "(also across batches), -q and non-unit inputs are judged "
                      "like q; check then clamp.", {"speed.invalid": js},
                      batches)


def errors():
    rng = mv.rng_for("speed_errors")
    js = [speed_joint("a", 400.0)]
    tr = walk(rng, inside_start(rng, js[0]), 20, 2.0)
    tr[11] = jlref.qmul(about([0, 1, 0], 45), tr[11])
    fr = frames_of([tr])
    ts = times_at(1_000_000, 20, 16667)
    batches = [
        Batch("speed.errors", "e", fr[0:5], ts[0:5]),
        Batch("speed.errors", "e", fr[5:8], ts[5:7]),              # count
        Batch("speed.errors", "e", fr[5:8], [ts[5], ts[6], ts[6]]),  # equal
        Batch("speed.errors", "e", fr[5:8], [ts[5], ts[7], ts[6]]),  # back
        Batch("speed.errors", "e", fr[5:8], [ts[4]] + ts[6:8]),    # = last
        Batch("speed.errors", "e", fr[5:8], [ts[3]] + ts[6:8]),    # < last
        Batch("speed.errors", "e", fr[5:10], ts[5:10]),            # goes on
        Batch("speed.errors", "e", fr[10:14], ts[10:14], clamp=True),
        Batch("speed.errors", "e", fr[14:16], [ts[13], ts[14]], clamp=True),
        Batch("speed.errors", "e", fr[14:20], ts[14:20], clamp=True),
    ]
    return StreamCase("speed_errors", "Timestamps of the wrong count, equal, "
                      "decreasing, or not after the subject's last frame: "
                      "INVALID_ARGUMENT naming frame_time_us, the frame and "
                      "the subject; the stream goes on and the history is "
                      "unchanged (the next good batch follows the last good "
                      "frame).", {"speed.errors": js}, batches)


def subjects_interleaved():
    rng = mv.rng_for("speed_subjects_interleaved")
    set_a = [speed_joint("hip", 300.0, kind="none", twist=(-90, 90)),
             speed_joint("knee", 600.0, a=120.0, b=20.0, twist=(-30, 30)),
             speed_joint("head", 250.0, a=60.0, b=60.0, twist=None)]
    set_b = [speed_joint("hand", 900.0, kind="none", twist=None)]
    subjects = ["", "avatar-7", "avatar-8", "\u00e9l\u00e8ve", "x" * 100,
                "avatar-9"]
    motion = {}
    for s in subjects:
        starts = [inside_start(rng, j) for j in set_a]
        motion[("a", s)] = [walk(rng, q, 30, 2.5) for q in starts]
        motion[("b", s)] = [walk(rng, inside_start(rng, set_b[0]), 30, 6.0)]
    # Teleports for some subjects only.
    for s, f, j in (("avatar-7", 7, 0), ("", 11, 1), ("x" * 100, 4, 2),
                    ("avatar-9", 19, 1)):
        tr = motion[("a", s)][j]
        tr[f] = jlref.qmul(about([1, 0.5, 0], 70), tr[f])
    motion[("b", "avatar-8")][0][13] = jlref.qmul(
        about([0, 0, 1], 120), motion[("b", "avatar-8")][0][13])
    pos = {k: 0 for k in motion}
    clock = {k: 2_000_000 + 1000 * i for i, k in enumerate(motion)}
    batches = []
    order = list(motion)
    step = 0
    while any(p < 30 for p in pos.values()):
        k = order[int(rng.integers(0, len(order)))]
        if pos[k] >= 30:
            continue
        step += 1
        n = int(rng.integers(1, 5))
        n = min(n, 30 - pos[k])
        tracks = motion[k]
        fr = [[f32q(t[pos[k] + f]) for t in tracks] for f in range(n)]
        ts = [clock[k] + 16667 * f for f in range(n)]
        clock[k] += 16667 * n
        pos[k] += n
        set_name = "speed.subjects.a" if k[0] == "a" else "speed.subjects.b"
        batches.append(Batch(set_name, k[1], fr, ts,
                             clamp=bool(step % 3 == 0)))
    return StreamCase("speed_subjects_interleaved", "Six subjects (one the "
                      "empty string, one non-ASCII, one 100 bytes long) on two "
                      "limit sets, their batches interleaved at random on one "
                      "stream: each (set, subject) has its own history.",
                      {"speed.subjects.a": set_a, "speed.subjects.b": set_b},
                      batches)


def lru_eviction():
    rng = mv.rng_for("speed_lru_eviction")
    js = [speed_joint("j", 100.0, kind="none", twist=None)]
    # Every subject alternates between two rotations 90 deg apart, one frame
    # per batch: every frame with a verdict is too fast, a first frame is not.
    base = {s: inside_start(rng, js[0]) for s in "abcde"}
    far = {s: jlref.qmul(about([0, 1, 0], 90), base[s]) for s in "abcde"}
    count = {s: 0 for s in "abcde"}
    clock = {s: 10_000 for s in "abcde"}
    batches = []

    def frame(s, timed=True):
        q = base[s] if count[s] % 2 == 0 else far[s]
        count[s] += 1
        clock[s] += 20000
        return Batch("speed.lru", s, [[f32q(q)]], [clock[s]] if timed else None,
                     clamp=False)

    # Capacity 3 (oldest first): a b c -> [a b c]; a refreshes -> [b c a];
    # d drops b -> [c a d]; b (a first frame again) drops c -> [a d b]; a, d
    # remembered -> [b a d]; c drops b -> [a d c]; a batch of e without
    # timestamps neither enters the map nor refreshes anything; b drops a;
    # d remembered; e drops c.
    for s in "abca" "db" "ad" "c":
        batches.append(frame(s))
    batches.append(frame("e", timed=False))
    for s in "bde":
        batches.append(frame(s))
    return StreamCase("speed_lru_eviction", "--max-subjects-per-stream=3: "
                      "five subjects, one frame per batch, each turning 90 deg "
                      "per 20 ms (too fast) when remembered; the least "
                      "recently used subject is dropped first and its next "
                      "frame is a first frame; a batch without timestamps "
                      "neither enters nor refreshes the map.",
                      {"speed.lru": js}, batches, max_subjects=3)


def short_gap_flag():
    rng = mv.rng_for("speed_short_gap")
    js = [speed_joint("j", 90.0, kind="none", twist=None)]
    tr = walk(rng, inside_start(rng, js[0]), 12, 1.0)
    tr[6] = jlref.qmul(about([1, 0, 0], 20), tr[6])
    fr = frames_of([tr])
    ts = [0, 10000, 20000, 70000, 80000, 90000, 100000, 160000, 170000,
          180000, 190000, 200000]
    return StreamCase("speed_max_gap_flag", "--speed-max-gap-ms=50: frames "
                      "more than 50 ms apart get no verdict.",
                      {"speed.gap50": js},
                      [Batch("speed.gap50", "s", fr, ts)], max_gap_ms=50)


def skeleton_motion():
    """The example skeleton with speed limits, smooth motion with a few
    fast moves, clamp and check, one subject; each batch's first frame is
    checked against the one before."""
    path = mv.REPO / "examples" / "human_skeleton.json"
    doc = json.loads(path.read_text())
    js = [jlref.Joint.from_json(j) for j in doc["joints"]]
    rng = mv.rng_for("speed_skeleton")
    for j in js:
        j.max_speed = float(rng.choice([300.0, 450.0, 600.0, 900.0]))
    tracks = [walk(rng, inside_start(rng, j), 24, 2.0) for j in js]
    for f, j in ((5, 3), (9, 0), (14, 7), (18, 5)):
        if j < len(js):
            tracks[j][f] = jlref.qmul(about([0.2, 1.0, 0.4], 25.0), tracks[j][f])
    fr = frames_of(tracks)
    ts = times_at(0, 24, 16666.67)
    batches = [Batch("speed.skeleton", "hero", fr[0:8], ts[0:8]),
               Batch("speed.skeleton", "hero", fr[8:16], ts[8:16], clamp=True),
               Batch("speed.skeleton", "hero", fr[16:24], ts[16:24])]
    return StreamCase("speed_skeleton", "examples/human_skeleton.json with "
                      "speed limits of 300..900 deg/s, 24 frames of smooth "
                      "motion with four fast moves in three batches (check, "
                      "clamp, check).", {"speed.skeleton": js}, batches)


def all_cases():
    return [first_frames_and_gaps(), clamped_history(), invalid_frames(),
            errors(), subjects_interleaved(), lru_eviction(), short_gap_flag(),
            skeleton_motion()]
