#!/usr/bin/env python3
"""The one rulebook of the conformance vectors: judges what a runner got.

Every runner (the core's, the C++, Python and Go clients') only evaluates the
vectors of tests/vectors/ and writes what it got into a results file; this
checker holds each result to its vector, with every tolerance read from the
vector file, by the rules of tests/vectors/README.md ("How to compare"). A
changed rule or tolerance is one edit here (or in the vector files, which
tests/reference/make_vectors.py writes).

    vector_check.py [--vectors DIR] RESULTS.json...

prints one line per result (and its first mismatches) and exits 1 when any
result fails, 2 when a results file is malformed.

A results file (`"format": "jointlimits-results/1"`):

    {"format": "jointlimits-results/1",
     "runner": "who evaluated, e.g. core on AVX3",
     "results": [{
       "vector": "<stem of the vector file>",
       "via": "how, e.g. Evaluate or Stream",
       "status": [int, ...],              # one status byte per quaternion
       "violating_frames": int,
       "swing_excess_deg": [num, ...],    # only the fields the runner got back
       "twist_excess_deg": [num, ...],
       "rotations": [num, ...],           # 4 per quaternion
       "again": {"swing_excess_deg": [...], "twist_excess_deg": [...]}
     }, ...]}

A stream case (tests/vectors/streams/*.json, `jointlimits-stream-vectors/1`)
is one result entry per way it was run:

       {"vector": "streams/<stem>", "via": "Stream" or "Evaluate",
        "batches": [{"seq": int, ...the fields above..., "speed_excess_deg_s":
                     [num, ...]},          # answered batches
                    {"seq": int, "error": {"code": int, "message": str}},
                    ...]}

"Stream": every batch of the case, in order, on one Stream of a server
started with the case's server_args; "Evaluate": each batch whose
unary_same is true, alone through Evaluate (`again` for a clamped batch is
the returned rotations evaluated again without timestamps).

Numbers are JSON numbers or the strings "NaN", "Infinity", "-Infinity" (as in
the protobuf JSON mapping). `again` is the runner's re-evaluation of the
returned clamped rotations (same set, same projection, with excess), present
when the vector clamps.

Adding a rule: write it in `compare` below (and in tests/vectors/README.md);
if it needs a new per-vector tolerance or flag, make_vectors.py writes it into
every vector file and `load_vector` reads it. Fields a runner must return for
the rule go into the results format above, and each runner's writer adds them.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np

from jlref import (INVALID_INPUT, RENORMALIZED, SWING_OUTSIDE, TOO_FAST,
                   TWIST_OUTSIDE)

REPO = Path(__file__).resolve().parents[2]
VECTORS_DIR = Path(os.environ.get("JOINTLIMITS_VECTORS_DIR") or REPO / "tests" / "vectors")
RESULTS_FORMAT = "jointlimits-results/1"
STREAM_FORMAT = "jointlimits-stream-vectors/1"
STREAMS = "streams"  # the stream cases' subdirectory

VERDICT = SWING_OUTSIDE | TWIST_OUTSIDE
HYGIENE = RENORMALIZED | INVALID_INPUT
KNOWN_BITS = VERDICT | HYGIENE
# Normalized dot product of a clamped output with its input at least this.
HEMISPHERE_SLACK = 1e-6
# Mismatches printed per result.
MAX_REPORTED = 15


def vector_files(vectors_dir: Path = VECTORS_DIR) -> List[Path]:
    return sorted(Path(vectors_dir).glob("*.json"))


def stream_files(vectors_dir: Path = VECTORS_DIR) -> List[Path]:
    return sorted((Path(vectors_dir) / STREAMS).glob("*.json"))


def _num(v) -> float:
    """A number of the protobuf JSON mapping ("NaN", "Infinity" allowed)."""
    return float(v)


def _nums(values) -> np.ndarray:
    return np.array([_num(x) for x in values], dtype=float)


@dataclass
class Vector:
    name: str
    limit_set: dict
    frames: int
    joints: int
    rotations: np.ndarray  # (frames, joints, 4) float32
    clamp: bool
    projection: str
    report_excess: bool
    status: np.ndarray  # (n,) uint8
    swing: Optional[np.ndarray]
    twist: Optional[np.ndarray]
    clamped: Optional[np.ndarray]  # (n, 4)
    near_boundary: np.ndarray
    near_180: np.ndarray
    near_tie: np.ndarray
    loose_tol: Dict[int, float]
    angle_tol: float
    norm_tol: float
    near_boundary_deg: float

    # A stream case's batch (the speed rule): the expected speed excess
    # (None: not asked for or no timestamps), where bit 4 may go either way,
    # and the speed excess's tolerance.
    speed: Optional[np.ndarray] = None
    near_speed: Optional[np.ndarray] = None
    speed_tol: Optional[np.ndarray] = None
    timed: bool = False

    def tol(self, i: int) -> float:
        return max(self.angle_tol, self.loose_tol.get(i, 0.0))

    def free_swing(self, joint: int) -> bool:
        j = self.limit_set["joints"][joint]
        return "polygon" not in j and "ellipse" not in j


def load_vector(path: Path) -> Vector:
    d = json.loads(Path(path).read_text())
    assert d["format"] == "jointlimits-vectors/1", path
    F, J = d["frame_count"], d["joint_count"]
    rot = np.array([_num(x) for x in d["rotations"]], dtype=np.float32).reshape(F, J, 4)
    exp, opt, tol = d["expected"], d["options"], d["tolerances"]
    n = F * J
    v = Vector(
        name=d["name"], limit_set=d["limit_set"], frames=F, joints=J, rotations=rot,
        clamp=opt["clamp"], projection=opt["projection"],
        report_excess=opt["report_excess"],
        status=np.array(exp["status"], dtype=np.uint8),
        swing=_nums(exp["swing_excess_deg"]) if opt["report_excess"] else None,
        twist=_nums(exp["twist_excess_deg"]) if opt["report_excess"] else None,
        clamped=_nums(exp["rotations"]).reshape(n, 4) if opt["clamp"] else None,
        near_boundary=np.array(d["near_boundary"], bool),
        near_180=np.array(d["near_180"], bool),
        near_tie=np.array(d["near_tie"], bool),
        loose_tol={int(k): float(t) for k, t in d["loose_tol_deg"].items()},
        angle_tol=tol["angle_tol_deg"], norm_tol=tol["norm_tol"],
        near_boundary_deg=tol["near_boundary_deg"])
    assert len(v.status) == n and len(v.near_boundary) == n, path
    return v


def rotation_angle_deg(a, b) -> float:
    """Angle of the rotation between two quaternions (normalized first)."""
    a = np.asarray(a, float) / np.linalg.norm(a)
    b = np.asarray(b, float) / np.linalg.norm(b)
    if np.dot(a, b) < 0:
        b = -b
    return math.degrees(4.0 * math.atan2(np.linalg.norm(a - b), np.linalg.norm(a + b)))


def _field(got: dict, key: str, n: int, fails: List[str]) -> Optional[np.ndarray]:
    values = got.get(key)
    if values is None:
        return None
    out = _nums(values)
    if out.size != n:
        fails.append(f"{key}: {out.size} values, expected {n}")
        return None
    return out


def compare(v: Vector, got: dict) -> List[str]:
    """Failures of one result entry `got` (see the module's docstring) against
    the vector `v`; empty when it conforms."""
    fails: List[str] = []
    n = v.frames * v.joints
    status = np.asarray(got.get("status", []), dtype=np.int64).reshape(-1)
    if status.size != n:
        return [f"status: {status.size} bytes, expected {n}"]
    swing = _field(got, "swing_excess_deg", n, fails)
    twist = _field(got, "twist_excess_deg", n, fails)
    if v.report_excess:
        if swing is None or twist is None:
            return fails + ["excess was asked for but not returned"]
    elif swing is not None or twist is not None:
        fails.append("excess returned but not asked for")
    rotations = _field(got, "rotations", 4 * n, fails)
    if v.clamp:
        if rotations is None:
            return fails + ["clamp was asked for but no rotations returned"]
        rot = rotations.reshape(n, 4)
        again = got.get("again") or {}
        a_sw = _field(again, "swing_excess_deg", n, fails)
        a_tw = _field(again, "twist_excess_deg", n, fails)
        if a_sw is None or a_tw is None:
            return fails + ["the clamped rotations were not evaluated again"]
    elif rotations is not None:
        fails.append("rotations returned but clamp not asked for")
    inputs = v.rotations.reshape(n, 4).astype(float)

    speed = _field(got, "speed_excess_deg_s", n, fails)
    if v.timed and v.report_excess:
        if speed is None:
            return fails + ["speed excess was asked for but not returned"]
    elif speed is not None:
        fails.append("speed excess returned but not asked for (or no timestamps)")
    known = KNOWN_BITS | (TOO_FAST if v.timed else 0)

    for i in range(n):
        want, have = int(v.status[i]), int(status[i])
        invalid = bool(want & INVALID_INPUT)
        tol = v.tol(i)
        where = f"[{i}]"
        # 1. Status bits.
        if have & ~known:
            fails.append(f"{where} status {have} has unknown bits")
        if (have & HYGIENE) != (want & HYGIENE):
            fails.append(f"{where} hygiene bits: status {have}, expected {want}")
        if not v.near_boundary[i] and (have & VERDICT) != (want & VERDICT):
            fails.append(f"{where} verdict: status {have}, expected {want}")
        same = (have & ~TOO_FAST) == (want & ~TOO_FAST)

        # 1b. The speed rule (stream cases): bit 4 and the speed excess.
        if v.timed:
            if not v.near_speed[i] and (have & TOO_FAST) != (want & TOO_FAST):
                fails.append(f"{where} speed verdict: status {have}, expected {want}")
            if speed is not None:
                gv = speed[i]
                if not (math.isfinite(gv) and gv >= 0):
                    fails.append(f"{where} speed excess not finite and >= 0: {gv}")
                elif not have & TOO_FAST and gv != 0:
                    fails.append(f"{where} not too fast but speed excess {gv}")
                elif have & want & TOO_FAST and abs(gv - v.speed[i]) > v.speed_tol[i]:
                    fails.append(f"{where} speed excess {gv}, expected {v.speed[i]} "
                                 f"(tol {v.speed_tol[i]})")

        # 2. Excess.
        if v.report_excess:
            gs, gt = swing[i], twist[i]
            if not (math.isfinite(gs) and math.isfinite(gt) and gs >= 0 and gt >= 0):
                fails.append(f"{where} excess not finite and >= 0: {gs}, {gt}")
            elif invalid and (gs != 0 or gt != 0):
                fails.append(f"{where} invalid input reports excess {gs}, {gt}")
            else:
                if not have & SWING_OUTSIDE and gs != 0:
                    fails.append(f"{where} swing inside but excess {gs}")
                if not have & TWIST_OUTSIDE and gt != 0:
                    fails.append(f"{where} twist inside but excess {gt}")
                if same and not v.near_180[i]:
                    if abs(gs - v.swing[i]) > tol:
                        fails.append(f"{where} swing excess {gs}, expected {v.swing[i]} (tol {tol})")
                    if abs(gt - v.twist[i]) > tol:
                        fails.append(f"{where} twist excess {gt}, expected {v.twist[i]} (tol {tol})")

        # 3. Clamped rotation; 4. the clamped output is inside.
        if v.clamp:
            q, e = rot[i], v.clamped[i]
            if not np.all(np.isfinite(q)):
                fails.append(f"{where} clamped rotation not finite: {q}")
                continue
            if abs(np.linalg.norm(q) - 1.0) > v.norm_tol:
                fails.append(f"{where} clamped rotation has norm {np.linalg.norm(q)}")
            if invalid:
                if rotation_angle_deg(q, e) > tol:
                    fails.append(f"{where} invalid input: output {q} is not the rest pose {e}")
                continue
            qin = inputs[i]
            dot = float(np.dot(q, qin)) / (np.linalg.norm(q) * np.linalg.norm(qin))
            if dot < -HEMISPHERE_SLACK:
                fails.append(f"{where} output not in the input's hemisphere")
            if same and not v.near_180[i] and not v.near_tie[i]:
                ang = rotation_angle_deg(q, e)
                if ang > tol:
                    fails.append(f"{where} clamped rotation is {ang:.3g} deg from the "
                                 f"expected (tol {tol})")
            slack = tol + v.near_boundary_deg
            if a_sw[i] > slack:
                fails.append(f"{where} clamped output still {a_sw[i]} deg outside (swing)")
            if a_tw[i] > slack and not (v.near_180[i] and v.free_swing(i % v.joints)):
                fails.append(f"{where} clamped output still {a_tw[i]} deg outside (twist)")

    # 5. Violating frames.
    violating = got.get("violating_frames")
    if violating is None:
        fails.append("violating_frames not returned")
        return fails
    outside = int((status.reshape(v.frames, v.joints) & VERDICT).any(axis=1).sum())
    if violating != outside:
        fails.append(f"violating_frames {violating}, status bytes say {outside}")
    if not v.near_boundary.any():
        expected = int((v.status.reshape(v.frames, v.joints) & VERDICT).any(axis=1).sum())
        if violating != expected:
            fails.append(f"violating_frames {violating}, expected {expected}")
    return fails


@dataclass
class StreamBatch:
    """One FrameBatch of a stream case, and what it should get: `error`
    (code and message_contains) or `expected` (a Vector of this batch)."""
    seq: int
    limit_set: str
    subject: str
    frames: int
    joints: int
    clamp: bool
    projection: str
    report_excess: bool
    frame_time_us: Optional[List[int]]
    rotations: np.ndarray  # (frames, joints, 4) float32
    error: Optional[dict]
    expected: Optional[Vector]
    unary_same: bool


@dataclass
class StreamCase:
    name: str  # "streams/<stem>"
    server_args: List[str]
    limit_sets: List[dict]
    batches: List[StreamBatch]


def load_stream(path: Path) -> StreamCase:
    d = json.loads(Path(path).read_text())
    assert d["format"] == STREAM_FORMAT, path
    tol = d["tolerances"]
    sets = {s["name"]: s for s in d["limit_sets"]}
    batches = []
    for b in d["batches"]:
        F, J, opt = b["frame_count"], b["joint_count"], b["options"]
        rot = np.array([_num(x) for x in b["rotations"]],
                       dtype=np.float32).reshape(F, J, 4)
        times = b.get("frame_time_us")
        expected = None
        if "expected" in b:
            e, n = b["expected"], F * J
            timed = times is not None
            expected = Vector(
                name=f"{path.stem}#{b['seq']}", limit_set=sets[b["limit_set"]],
                frames=F, joints=J, rotations=rot, clamp=opt["clamp"],
                projection=opt["projection"], report_excess=opt["report_excess"],
                status=np.array(e["status"], dtype=np.uint8),
                swing=_nums(e["swing_excess_deg"]) if opt["report_excess"] else None,
                twist=_nums(e["twist_excess_deg"]) if opt["report_excess"] else None,
                clamped=_nums(e["rotations"]).reshape(n, 4) if opt["clamp"] else None,
                near_boundary=np.array(b["near_boundary"], bool),
                near_180=np.array(b["near_180"], bool),
                near_tie=np.array(b["near_tie"], bool),
                loose_tol={int(k): float(t) for k, t in b["loose_tol_deg"].items()},
                angle_tol=tol["angle_tol_deg"], norm_tol=tol["norm_tol"],
                near_boundary_deg=tol["near_boundary_deg"],
                speed=(_nums(e["speed_excess_deg_s"])
                       if "speed_excess_deg_s" in e else None),
                near_speed=np.array(b["near_speed"], bool),
                speed_tol=_nums(b["speed_tol_deg_s"]) if timed else None,
                timed=timed)
            assert len(expected.status) == n, path
        batches.append(StreamBatch(
            seq=b["seq"], limit_set=b["limit_set"], subject=b["subject"],
            frames=F, joints=J, clamp=opt["clamp"], projection=opt["projection"],
            report_excess=opt["report_excess"], frame_time_us=times,
            rotations=rot, error=b.get("error"), expected=expected,
            unary_same=bool(b.get("unary_same"))))
    return StreamCase(name=f"{STREAMS}/{Path(path).stem}",
                      server_args=list(d["server_args"]),
                      limit_sets=list(d["limit_sets"]), batches=batches)


def compare_batch(b: StreamBatch, got: dict) -> List[str]:
    """Failures of one batch's entry against the stream case's batch."""
    if b.error is not None:
        err = got.get("error")
        if not isinstance(err, dict):
            return [f"expected the batch to be rejected ({b.error['code']}), got an answer"]
        fails = []
        if err.get("code") != b.error["code"]:
            fails.append(f"error code {err.get('code')}, expected {b.error['code']}")
        message = str(err.get("message", ""))
        for word in b.error["message_contains"]:
            if word not in message:
                fails.append(f"error message {message!r} lacks {word!r}")
        extra = [k for k in got if k not in ("seq", "error")]
        if extra:
            fails.append(f"a rejected batch returned {extra}")
        return fails
    if "error" in got:
        return [f"rejected: {got['error']}"]
    return compare(b.expected, got)


def compare_stream(case: StreamCase, got: dict) -> List[str]:
    """Failures of one entry (a Stream or the Evaluate calls) of a stream
    case."""
    via = got.get("via")
    entries = got.get("batches")
    if not isinstance(entries, list):
        return ["no batches"]
    if via == "Stream":
        want = case.batches
    elif via == "Evaluate":
        want = [b for b in case.batches if b.unary_same]
    else:
        return [f"via {via!r}: expected Stream or Evaluate"]
    if [e.get("seq") for e in entries] != [b.seq for b in want]:
        return [f"batches {[e.get('seq') for e in entries]}, expected "
                f"{[b.seq for b in want]}"]
    fails = []
    for b, e in zip(want, entries):
        fails += [f"batch {b.seq}: {f}" for f in compare_batch(b, e)]
    return fails


class ResultsError(Exception):
    """A malformed results file."""


def check_results(doc: dict, vectors_dir: Path = VECTORS_DIR) -> List[str]:
    """Judges a parsed results file; returns one report line per result
    (each failing one followed by its first mismatches), failures marked
    with a leading "FAIL"."""
    if doc.get("format") != RESULTS_FORMAT:
        raise ResultsError(f"format is {doc.get('format')!r}, expected {RESULTS_FORMAT!r}")
    runner = doc.get("runner", "?")
    results = doc.get("results")
    if not isinstance(results, list) or not results:
        raise ResultsError("no results")
    vectors: Dict[str, object] = {}
    lines: List[str] = []
    for got in results:
        name = got.get("vector")
        path = Path(vectors_dir) / f"{name}.json"
        if not isinstance(name, str) or not path.is_file():
            raise ResultsError(f"result for unknown vector {name!r} (not in {vectors_dir})")
        stream = name.startswith(STREAMS + "/")
        if name not in vectors:
            vectors[name] = load_stream(path) if stream else load_vector(path)
        label = f"{name} ({runner}{', ' + got['via'] if got.get('via') else ''})"
        fails = (compare_stream(vectors[name], got) if stream
                 else compare(vectors[name], got))
        if fails:
            lines.append(f"FAIL {label}: {len(fails)} mismatches")
            lines.extend("  " + f for f in fails[:MAX_REPORTED])
        else:
            lines.append(f"ok   {label}")
    return lines


def main(argv: Sequence[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--vectors", type=Path, default=VECTORS_DIR,
                    help="the vector directory (default: tests/vectors, or "
                         "$JOINTLIMITS_VECTORS_DIR)")
    ap.add_argument("results", nargs="+", type=Path, help="results files")
    args = ap.parse_args(argv)
    failed = checked = 0
    for path in args.results:
        try:
            lines = check_results(json.loads(path.read_text()), args.vectors)
        except (OSError, ValueError, ResultsError) as e:
            print(f"{path}: malformed results: {e}", file=sys.stderr)
            return 2
        for line in lines:
            print(line)
        checked += sum(1 for line in lines if not line.startswith("  "))
        failed += sum(1 for line in lines if line.startswith("FAIL"))
    print(f"vector_check: {checked - failed} of {checked} results conform")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
