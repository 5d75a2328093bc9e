"""Every conformance vector through the Python client against a real server,
with the tolerances of tests/vectors (rules in vector_rules.py)."""

from __future__ import annotations

import pytest

import jointlimits
from jointlimits import Batch, Projection

import vector_rules

FILES = vector_rules.vector_files()


def _projection(name: str) -> Projection:
    return {"PROJECTION_RADIAL": Projection.RADIAL,
            "PROJECTION_NEAREST": Projection.NEAREST}[name]


def test_vectors_are_there():
    assert len(FILES) >= 20, f"too few vectors in {vector_rules.VECTORS_DIR}"


def _put(client, v):
    stored = client.put(v.limit_set)
    assert stored.name == v.limit_set["name"]
    assert len(stored.joints) == v.joints
    return stored


def _again(client, v, result):
    """Re-evaluates the clamped rotations: each must be inside."""
    if not v.clamp:
        return None
    return client.evaluate(v.limit_set["name"], result.rotations,
                           projection=_projection(v.projection), report_excess=True)


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_vector_evaluate(client, path):
    v = vector_rules.load(path)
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
    fails = vector_rules.compare(v, r, _again(client, v, r))
    assert not fails, f"{v.name}: {len(fails)} mismatches\n" + "\n".join(fails[:15])


def test_every_vector_through_one_stream(client):
    """All vectors as the batches of one stream: results in order, each as
    good as through evaluate."""
    vectors = [vector_rules.load(p) for p in FILES]
    for v in vectors:
        _put(client, v)
    batches = (Batch(v.limit_set["name"], v.rotations, v.clamp,
                     _projection(v.projection), v.report_excess) for v in vectors)
    results = list(client.stream(batches))
    assert [r.seq for r in results] == list(range(1, len(vectors) + 1))
    for v, r in zip(vectors, results):
        fails = vector_rules.compare(v, r, _again(client, v, r))
        assert not fails, f"{v.name} (stream): {len(fails)} mismatches\n" + "\n".join(fails[:15])
