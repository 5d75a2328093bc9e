"""Every conformance vector through the Python client against a real server:
what the client gets is held to the vector by the one checker
(tests/reference/vector_check.py), with the tolerances of the vector files.
This runner holds no rule and no tolerance. The stream cases
(tests/vectors/streams/: subjects, timestamps, the speed rule) each run on
a server of their own, started with the case's server_args."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

from jointlimits import Batch, Client, Projection

REPO = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(REPO / "tests" / "reference"))
import vector_check  # noqa: E402

VECTORS_DIR = Path(os.environ.get("JOINTLIMITS_VECTORS_DIR") or REPO / "tests" / "vectors")
FILES = vector_check.vector_files(VECTORS_DIR)
STREAM_FILES = vector_check.stream_files(VECTORS_DIR)


def _projection(name: str) -> Projection:
    return {"PROJECTION_RADIAL": Projection.RADIAL,
            "PROJECTION_NEAREST": Projection.NEAREST}[name]


def test_vectors_are_there():
    assert len(FILES) >= 20, f"too few vectors in {VECTORS_DIR}"


def _put(client, v):
    stored = client.put(v.limit_set)
    assert stored.name == v.limit_set["name"]
    assert len(stored.joints) == v.joints
    return stored


def _listed(a):
    return None if a is None else np.asarray(a, float).reshape(-1).tolist()


def _got(client, v, r, via):
    """A results entry (vector_check's format) for what the client got; the
    clamped rotations are evaluated again."""
    got = {"vector": v.name, "via": via,
           "status": np.asarray(r.status).reshape(-1).tolist(),
           "violating_frames": r.violating_frames,
           "swing_excess_deg": _listed(r.swing_excess_deg),
           "twist_excess_deg": _listed(r.twist_excess_deg),
           "rotations": _listed(r.rotations)}
    if v.clamp and r.rotations is not None:
        again = client.evaluate(v.limit_set["name"], r.rotations,
                                projection=_projection(v.projection), report_excess=True)
        got["again"] = {"swing_excess_deg": _listed(again.swing_excess_deg),
                        "twist_excess_deg": _listed(again.twist_excess_deg)}
    return {k: x for k, x in got.items() if x is not None}


def _judge(v, got):
    fails = vector_check.compare(v, got)
    assert not fails, (f"{v.name} ({got['via']}): {len(fails)} mismatches\n"
                       + "\n".join(fails[:vector_check.MAX_REPORTED]))


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_vector_evaluate(client, path):
    v = vector_check.load_vector(path)
    v.name = path.stem
    stored = _put(client, v)
    r = client.evaluate(v.limit_set["name"], v.rotations, clamp=v.clamp,
                        projection=_projection(v.projection),
                        report_excess=v.report_excess)
    assert r.status.shape == (v.frames, v.joints) and r.status.dtype.name == "uint8"
    if v.clamp:
        assert r.rotations.shape == (v.frames, v.joints, 4)
    if v.report_excess:
        assert r.swing_excess_deg.shape == (v.frames, v.joints)
    assert r.limit_set_version == stored.version
    _judge(v, _got(client, v, r, "evaluate"))


def test_every_vector_through_one_stream(client):
    """All vectors as the batches of one stream: results in order, each as
    good as through evaluate."""
    vectors = []
    for p in FILES:
        v = vector_check.load_vector(p)
        v.name = p.stem
        vectors.append(v)
    for v in vectors:
        _put(client, v)
    batches = (Batch(v.limit_set["name"], v.rotations, v.clamp,
                     _projection(v.projection), v.report_excess) for v in vectors)
    results = list(client.stream(batches))
    assert [r.seq for r in results] == list(range(1, len(vectors) + 1))
    for v, r in zip(vectors, results):
        _judge(v, _got(client, v, r, "stream"))


def test_stream_cases_are_there():
    assert len(STREAM_FILES) >= 5, f"too few stream cases in {VECTORS_DIR}"


def _batch_got(client, b, r):
    """A stream case's batch entry for what the client got."""
    if r.error is not None:
        return {"seq": b.seq, "error": {"code": r.error.code.value[0],
                                        "message": r.error.details}}
    v = b.expected
    got = _got(client, v, r, "stream")
    del got["vector"], got["via"]
    if r.speed_excess_deg_s is not None:
        got["speed_excess_deg_s"] = _listed(r.speed_excess_deg_s)
    got["seq"] = b.seq
    return got


@pytest.mark.parametrize("path", STREAM_FILES, ids=[p.stem for p in STREAM_FILES])
def test_stream_case(tmp_path, path):
    from conftest import Server
    case = vector_check.load_stream(path)
    server = Server(tmp_path / "data", args=case.server_args).start()
    try:
        with Client(server.addr, timeout=30.0) as client:
            for ls in case.limit_sets:
                client.put(ls)
            batches = (Batch(b.limit_set, b.rotations, b.clamp,
                             _projection(b.projection), b.report_excess,
                             subject=b.subject, frame_time_us=b.frame_time_us)
                       for b in case.batches)
            results = list(client.stream(batches, raise_errors=False))
            assert len(results) == len(case.batches)
            entries = {"vector": case.name, "via": "Stream",
                       "batches": [_batch_got(client, b, r)
                                   for b, r in zip(case.batches, results)]}
            unary = []
            for b in case.batches:
                if not b.unary_same:
                    continue
                r = client.evaluate(b.limit_set, b.rotations, clamp=b.clamp,
                                    projection=_projection(b.projection),
                                    report_excess=b.report_excess,
                                    subject=b.subject,
                                    frame_time_us=b.frame_time_us)
                unary.append(_batch_got(client, b, r))
            evaluated = {"vector": case.name, "via": "Evaluate", "batches": unary}
    finally:
        server.stop()
    for entry in (entries, evaluated):
        fails = vector_check.compare_stream(case, entry)
        assert not fails, (f"{case.name} ({entry['via']}): {len(fails)} mismatches\n"
                           + "\n".join(fails[:vector_check.MAX_REPORTED]))
