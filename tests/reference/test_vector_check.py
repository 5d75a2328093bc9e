"""The checker's own tests: the reference's answers conform, and results
that break a rule do not (a checker that passes everything would hide every
runner's bug)."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import vector_check as vc

HERE = Path(__file__).resolve().parent


def _expected_entry(v: vc.Vector) -> dict:
    """What a perfect runner would write: the reference's own answers."""
    n = v.frames * v.joints
    got = {"vector": v.name, "via": "test", "status": v.status.tolist(),
           "violating_frames": int((v.status.reshape(v.frames, v.joints) & vc.VERDICT)
                                   .any(axis=1).sum())}
    if v.report_excess:
        got["swing_excess_deg"] = v.swing.tolist()
        got["twist_excess_deg"] = v.twist.tolist()
    if v.clamp:
        got["rotations"] = v.clamped.reshape(-1).tolist()
        got["again"] = {"swing_excess_deg": [0.0] * n, "twist_excess_deg": [0.0] * n}
    return got


def _vector(name: str) -> vc.Vector:
    v = vc.load_vector(vc.VECTORS_DIR / f"{name}.json")
    v.name = name
    return v


@pytest.mark.parametrize("name", ["polygon_8_radial", "hygiene_mixed", "frames_ellipse_nearest"])
def test_the_reference_conforms(name):
    v = _vector(name)
    assert vc.compare(v, _expected_entry(v)) == []


def _first(v: vc.Vector, want) -> int:
    """The first quaternion i for which want(i) holds."""
    for i in range(v.frames * v.joints):
        if want(i):
            return i
    raise AssertionError("no such quaternion in the vector")


def test_each_rule_can_fail():
    v = _vector("polygon_8_radial")
    assert v.clamp and v.report_excess
    good = _expected_entry(v)
    cases = []

    bad = copy.deepcopy(good)  # 1: hygiene bit
    bad["status"][0] ^= vc.RENORMALIZED
    cases.append(("hygiene", bad))
    bad = copy.deepcopy(good)  # 1: unknown bit
    bad["status"][0] |= 64
    cases.append(("unknown bits", bad))
    i = _first(v, lambda i: not v.near_boundary[i] and v.status[i] & vc.SWING_OUTSIDE)
    bad = copy.deepcopy(good)  # 1: verdict
    bad["status"][i] &= ~vc.SWING_OUTSIDE
    cases.append(("verdict", bad))
    bad = copy.deepcopy(good)  # 2: excess beyond the tolerance
    bad["swing_excess_deg"][i] += 10 * v.tol(i)
    cases.append(("swing excess", bad))
    bad = copy.deepcopy(good)  # 3: clamped rotation elsewhere
    bad["rotations"][4 * i: 4 * i + 4] = [0.0, 0.0, 0.0, 1.0]
    cases.append(("clamped rotation", bad))
    bad = copy.deepcopy(good)  # 4: clamped output still outside
    bad["again"]["swing_excess_deg"][i] = 1.0
    cases.append(("still", bad))
    bad = copy.deepcopy(good)  # 5: violating frames
    bad["violating_frames"] += 1
    cases.append(("violating_frames", bad))
    bad = copy.deepcopy(good)  # fields
    del bad["again"]
    cases.append(("evaluated again", bad))
    bad = copy.deepcopy(good)
    del bad["swing_excess_deg"]
    cases.append(("not returned", bad))
    for what, entry in cases:
        fails = vc.compare(v, entry)
        assert any(what in f for f in fails), (what, fails)


def test_command_line(tmp_path):
    v = _vector("twist_ranges")
    good = _expected_entry(v)
    bad = copy.deepcopy(good)
    bad["status"][0] |= 64

    def run(results):
        path = tmp_path / "results.json"
        path.write_text(json.dumps({"format": vc.RESULTS_FORMAT, "runner": "t",
                                    "results": results}))
        return subprocess.run([sys.executable, str(HERE / "vector_check.py"), str(path)],
                              capture_output=True, text=True)

    ok = run([good])
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert "1 of 1 results conform" in ok.stdout
    failed = run([good, bad])
    assert failed.returncode == 1 and "FAIL twist_ranges" in failed.stdout
    unknown = run([dict(good, vector="no_such_vector")])
    assert unknown.returncode == 2


# -- stream cases ---------------------------------------------------------------------

def _stream_entries(case: vc.StreamCase, via: str = "Stream") -> dict:
    """What a perfect runner would write for a stream case."""
    batches = []
    want = case.batches if via == "Stream" else [b for b in case.batches if b.unary_same]
    for b in want:
        if b.error is not None:
            batches.append({"seq": b.seq, "error": {
                "code": b.error["code"],
                "message": " ".join(b.error["message_contains"])}})
            continue
        e = _expected_entry(b.expected)
        del e["vector"], e["via"]
        if b.expected.speed is not None:
            e["speed_excess_deg_s"] = b.expected.speed.tolist()
        e["seq"] = b.seq
        batches.append(e)
    return {"vector": case.name, "via": via, "batches": batches}


@pytest.mark.parametrize("path", vc.stream_files(), ids=lambda p: p.stem)
def test_the_reference_conforms_on_streams(path):
    case = vc.load_stream(path)
    for via in ("Stream", "Evaluate"):
        assert vc.compare_stream(case, _stream_entries(case, via)) == []


def test_each_stream_rule_can_fail():
    case = vc.load_stream(vc.VECTORS_DIR / vc.STREAMS / "speed_errors.json")
    good = _stream_entries(case)
    assert vc.compare_stream(case, good) == []
    answered = [i for i, b in enumerate(case.batches)
                if b.error is None and b.expected.speed is not None and
                (b.expected.status & vc.TOO_FAST).any()]
    rejected = [i for i, b in enumerate(case.batches) if b.error is not None]
    k = answered[0]
    q = int(np.flatnonzero(case.batches[k].expected.status & vc.TOO_FAST)[0])
    cases = []
    bad = copy.deepcopy(good)  # the speed verdict
    bad["batches"][k]["status"][q] &= ~vc.TOO_FAST
    cases.append(("speed verdict", bad))
    bad = copy.deepcopy(good)  # the speed excess
    bad["batches"][k]["speed_excess_deg_s"][q] += 1.0
    cases.append(("speed excess", bad))
    bad = copy.deepcopy(good)  # speed excess where not too fast
    z = int(np.flatnonzero((case.batches[k].expected.status & vc.TOO_FAST) == 0)[0])
    bad["batches"][k]["speed_excess_deg_s"][z] = 5.0
    cases.append(("not too fast but speed excess", bad))
    bad = copy.deepcopy(good)  # a rejected batch answered
    bad["batches"][rejected[0]] = dict(good["batches"][k], seq=case.batches[rejected[0]].seq)
    cases.append(("expected the batch to be rejected", bad))
    bad = copy.deepcopy(good)  # the message
    bad["batches"][rejected[0]]["error"]["message"] = "no"
    cases.append(("lacks", bad))
    bad = copy.deepcopy(good)  # a batch missing
    del bad["batches"][-1]
    cases.append(("expected", bad))
    bad = copy.deepcopy(good)  # bit 4 without timestamps
    untimed = vc.load_stream(vc.VECTORS_DIR / vc.STREAMS / "speed_first_frames_and_gaps.json")
    u = _stream_entries(untimed)
    i = [n for n, b in enumerate(untimed.batches) if b.frame_time_us is None][0]
    u["batches"][i]["status"][0] |= vc.TOO_FAST
    cases.append(("unknown bits", (untimed, u)))
    for what, entry in cases:
        c, e = entry if isinstance(entry, tuple) else (case, entry)
        fails = vc.compare_stream(c, e)
        assert any(what in f for f in fails), (what, fails)
