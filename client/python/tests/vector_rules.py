"""Loading the conformance vectors (tests/vectors/*.json) and comparing a
result with them, by the rules of tests/vectors/README.md."""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np

REPO = Path(__file__).resolve().parents[3]
VECTORS_DIR = Path(os.environ.get("JOINTLIMITS_VECTORS_DIR") or REPO / "tests" / "vectors")

HEMISPHERE_SLACK = 1e-6


def vector_files() -> List[Path]:
    return sorted(VECTORS_DIR.glob("*.json"))


def _num(v) -> float:
    """A number of the protobuf JSON mapping ("NaN", "Infinity" allowed)."""
    return float(v)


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

    def tol(self, i: int) -> float:
        return max(self.angle_tol, self.loose_tol.get(i, 0.0))

    def free_swing(self, joint: int) -> bool:
        j = self.limit_set["joints"][joint]
        return "polygon" not in j and "ellipse" not in j


def load(path: Path) -> Vector:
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
        swing=np.array(exp["swing_excess_deg"], float) if opt["report_excess"] else None,
        twist=np.array(exp["twist_excess_deg"], float) if opt["report_excess"] else None,
        clamped=np.array(exp["rotations"], float).reshape(n, 4) if opt["clamp"] else None,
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


def compare(v: Vector, result, again=None) -> List[str]:
    """Failures of `result` (a jointlimits.EvalResult for v's batch) against
    the vector; `again` is the result of re-evaluating the clamped rotations
    with report_excess (each must be inside its limit)."""
    fails: List[str] = []
    n = v.frames * v.joints
    status = np.asarray(result.status).reshape(n)
    if v.report_excess:
        if result.swing_excess_deg is None or result.twist_excess_deg is None:
            return ["excess was asked for but not returned"]
        swing = np.asarray(result.swing_excess_deg, float).reshape(n)
        twist = np.asarray(result.twist_excess_deg, float).reshape(n)
    elif result.swing_excess_deg is not None or result.twist_excess_deg is not None:
        fails.append("excess returned but not asked for")
    if v.clamp:
        if result.rotations is None:
            return fails + ["clamp was asked for but no rotations returned"]
        rot = np.asarray(result.rotations, float).reshape(n, 4)
        a_sw = np.asarray(again.swing_excess_deg, float).reshape(n)
        a_tw = np.asarray(again.twist_excess_deg, float).reshape(n)
    elif result.rotations is not None:
        fails.append("rotations returned but clamp not asked for")
    inputs = v.rotations.reshape(n, 4).astype(float)

    for i in range(n):
        want, have = int(v.status[i]), int(status[i])
        invalid = bool(want & 8)
        tol = v.tol(i)
        where = f"[{i}]"
        if have & ~15:
            fails.append(f"{where} status {have} has unknown bits")
        if (have & 12) != (want & 12):
            fails.append(f"{where} hygiene bits: status {have}, expected {want}")
        if not v.near_boundary[i] and (have & 3) != (want & 3):
            fails.append(f"{where} verdict: status {have}, expected {want}")
        same = have == want

        if v.report_excess:
            gs, gt = swing[i], twist[i]
            if not (math.isfinite(gs) and math.isfinite(gt) and gs >= 0 and gt >= 0):
                fails.append(f"{where} excess not finite and >= 0: {gs}, {gt}")
            elif invalid and (gs != 0 or gt != 0):
                fails.append(f"{where} invalid input reports excess {gs}, {gt}")
            else:
                if not have & 1 and gs != 0:
                    fails.append(f"{where} swing inside but excess {gs}")
                if not have & 2 and gt != 0:
                    fails.append(f"{where} twist inside but excess {gt}")
                if same and not v.near_180[i]:
                    if abs(gs - v.swing[i]) > tol:
                        fails.append(f"{where} swing excess {gs}, expected {v.swing[i]} (tol {tol})")
                    if abs(gt - v.twist[i]) > tol:
                        fails.append(f"{where} twist excess {gt}, expected {v.twist[i]} (tol {tol})")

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

    outside = (status.reshape(v.frames, v.joints) & 3).any(axis=1).sum()
    if result.violating_frames != outside:
        fails.append(f"violating_frames {result.violating_frames}, status bytes say {outside}")
    if not v.near_boundary.any():
        expected = (v.status.reshape(v.frames, v.joints) & 3).any(axis=1).sum()
        if result.violating_frames != expected:
            fails.append(f"violating_frames {result.violating_frames}, expected {expected}")
    return fails
