"""The Python client against a real server: CRUD, error codes, shapes and
options of evaluate, and streams."""

from __future__ import annotations

import json
import math
import socket
import time
from pathlib import Path

import grpc
import numpy as np
import pytest

import jointlimits
from jointlimits import Batch, Client, JointLimitsError, Projection, pb

REPO = Path(__file__).resolve().parents[3]

ELBOW = {"name": "elbow", "joints": [
    {"joint": "r_elbow", "ellipse": {"halfAngleXDeg": 10, "halfAngleYDeg": 145},
     "twist": {"minDeg": -80, "maxDeg": 90}}]}

IDENTITY = [0.0, 0.0, 0.0, 1.0]


def about_x(deg):
    h = math.radians(deg) / 2
    return [math.sin(h), 0.0, 0.0, math.cos(h)]


def arm(name, joints=2, half_angle=30.0):
    return {"name": name, "joints": [
        {"joint": f"j{i}", "ellipse": {"halfAngleXDeg": half_angle,
                                       "halfAngleYDeg": half_angle},
         "twist": {"minDeg": -45, "maxDeg": 45}} for i in range(joints)]}


def code_of(fn, *args, **kwargs):
    with pytest.raises(JointLimitsError) as e:
        fn(*args, **kwargs)
    assert isinstance(e.value.code, grpc.StatusCode)
    return e.value


# -- limit sets ---------------------------------------------------------------------

def test_crud_and_versions(client):
    stored = client.put(arm("crud_a"))
    assert isinstance(stored, pb.LimitSet)
    assert stored.name == "crud_a" and stored.version == 1
    assert client.get("crud_a") == stored
    assert client.put(arm("crud_a", joints=3)).version == 2
    assert len(client.get("crud_a").joints) == 3
    client.put(arm("crud_b"))
    names = [s.name for s in client.list()]
    assert names == sorted(names) and {"crud_a", "crud_b"} <= set(names)
    assert client.delete("crud_a") == 2
    err = code_of(client.get, "crud_a")
    assert err.code == grpc.StatusCode.NOT_FOUND and "crud_a" in err.details
    assert "crud_a" not in [s.name for s in client.list()]


def test_put_accepts_message_dict_json_and_snake_case(client):
    msg = jointlimits.load_limit_set(REPO / "examples" / "human_skeleton.json")
    assert client.put(msg).version == 1
    as_json = json.dumps(dict(ELBOW, name="elbow_json"))
    assert client.put(as_json).joints[0].ellipse.half_angle_y_deg == 145
    snake = {"name": "elbow_snake", "joints": [
        {"joint": "r_elbow", "ellipse": {"half_angle_x_deg": 10, "half_angle_y_deg": 145},
         "twist": {"min_deg": -80, "max_deg": 90}}]}
    assert client.get(client.put(snake).name).joints[0].twist.max_deg == 90
    with pytest.raises(TypeError):
        client.put(42)


def test_compare_and_swap(client):
    assert client.put(arm("cas")).version == 1
    assert client.put(arm("cas", half_angle=31), expected_version=1).version == 2
    err = code_of(client.put, arm("cas", half_angle=99), expected_version=1)
    assert err.code == grpc.StatusCode.FAILED_PRECONDITION
    assert client.get("cas").joints[0].ellipse.half_angle_x_deg == 31
    err = code_of(client.delete, "cas", expected_version=1)
    assert err.code == grpc.StatusCode.FAILED_PRECONDITION
    assert client.delete("cas", expected_version=2) == 2


def test_invalid_limit_is_invalid_argument_naming_the_joint(client):
    bad = {"name": "bad", "joints": [{"joint": "l_knee", "polygon": {"vertices": [
        {"polarDeg": 30}, {"polarDeg": 30, "azimuthDeg": 120}]}}]}
    err = code_of(client.put, bad)
    assert err.code == grpc.StatusCode.INVALID_ARGUMENT
    assert "l_knee" in err.details
    assert code_of(client.get, "bad").code == grpc.StatusCode.NOT_FOUND


@pytest.mark.parametrize("name", ["", "../x", "a b", "x" * 129])
def test_bad_names_are_invalid_argument(client, name):
    assert code_of(client.get, name).code == grpc.StatusCode.INVALID_ARGUMENT
    assert code_of(client.delete, name).code == grpc.StatusCode.INVALID_ARGUMENT
    assert code_of(client.put, arm(name)).code == grpc.StatusCode.INVALID_ARGUMENT


def test_missing_delete_is_not_found(client):
    assert code_of(client.delete, "never_there").code == grpc.StatusCode.NOT_FOUND


# -- evaluate ---------------------------------------------------------------------

def test_readme_example(client):
    client.put(ELBOW)
    r = client.evaluate("elbow", [[IDENTITY], [about_x(90)]], clamp=True,
                        report_excess=True)
    assert r.status.tolist() == [[0], [0]]
    assert r.violating_frames == 0
    np.testing.assert_allclose(r.rotations[1, 0], about_x(90), atol=1e-6)


def test_shapes_dtypes_and_options(client):
    client.put(arm("shapes", joints=3))
    rots = np.tile(np.array(about_x(100), np.float32), (5, 3, 1))  # 100 deg: outside
    r = client.evaluate("shapes", rots)
    assert r.status.shape == (5, 3) and r.status.dtype == np.uint8
    assert (r.status & jointlimits.STATUS_SWING_OUTSIDE).all()
    assert r.outside.all() and r.violating_frames == 5
    assert r.swing_excess_deg is None and r.twist_excess_deg is None and r.rotations is None

    r = client.evaluate("shapes", rots, clamp=True, report_excess=True)
    assert r.swing_excess_deg.shape == (5, 3) and r.swing_excess_deg.dtype == np.float32
    np.testing.assert_allclose(r.swing_excess_deg, 70.0, atol=1e-4)
    np.testing.assert_array_equal(r.twist_excess_deg, 0.0)
    assert r.rotations.shape == (5, 3, 4) and r.rotations.dtype == np.float32
    np.testing.assert_allclose(r.rotations[2, 1], about_x(30), atol=1e-6)

    again = client.evaluate("shapes", r.rotations, report_excess=True)
    assert (again.swing_excess_deg <= 1e-4).all()

    empty = client.evaluate("shapes", np.zeros((0, 3, 4)), clamp=True, report_excess=True)
    assert empty.status.shape == (0, 3) and empty.rotations.shape == (0, 3, 4)
    assert empty.violating_frames == 0


def test_projection_changes_the_clamp(client):
    # A thin ellipse: radial keeps the azimuth, nearest moves toward +-x.
    client.put({"name": "thin", "joints": [
        {"joint": "j", "ellipse": {"halfAngleXDeg": 60, "halfAngleYDeg": 5}}]})
    h = math.radians(40) / 2
    a = math.radians(60)  # swing of 40 deg toward azimuth 60 deg
    q = [[[-math.sin(a) * math.sin(h), math.cos(a) * math.sin(h), 0.0, math.cos(h)]]]
    radial = client.evaluate("thin", q, clamp=True, report_excess=True)
    nearest = client.evaluate("thin", q, clamp=True, report_excess=True,
                              projection=Projection.NEAREST)
    assert radial.status[0, 0] == nearest.status[0, 0] == 1
    # The excess is psi - f(alpha) whichever the projection.
    assert radial.swing_excess_deg[0, 0] == pytest.approx(nearest.swing_excess_deg[0, 0], abs=1e-4)
    # The nearest point is closer to the input than the radial one.
    def angle_to_input(r):
        return 2 * math.degrees(math.acos(min(1.0, abs(float(np.dot(r.rotations[0, 0], q[0][0]))))))
    assert angle_to_input(nearest) < angle_to_input(radial) - 1.0


def test_hygiene_statuses(client):
    client.put(arm("hyg", joints=1))
    rots = [[[0, 0, 0, 0]], [[float("nan"), 0, 0, 1]], [[0, 0, 0, 2.0]], [[0, 0, 0, 1.0005]]]
    r = client.evaluate("hyg", rots, clamp=True, report_excess=True)
    assert r.status[:, 0].tolist() == [8, 8, 4, 0]
    np.testing.assert_allclose(r.rotations[0, 0], IDENTITY)  # the rest pose
    np.testing.assert_allclose(r.rotations[2, 0], IDENTITY, atol=1e-7)
    assert r.swing_excess_deg[:2].tolist() == [[0.0], [0.0]]


def test_evaluate_errors(client):
    client.put(arm("errs", joints=2))
    err = code_of(client.evaluate, "no_such_set", [[IDENTITY]])
    assert err.code == grpc.StatusCode.NOT_FOUND and "no_such_set" in err.details
    err = code_of(client.evaluate, "errs", [[IDENTITY, IDENTITY, IDENTITY]])
    assert err.code == grpc.StatusCode.INVALID_ARGUMENT
    with pytest.raises(ValueError):
        client.evaluate("errs", [IDENTITY, IDENTITY])  # (joints, 4): no frame axis
    with pytest.raises(ValueError):
        client.evaluate("errs", np.zeros((2, 2, 3)))


def test_deadline_is_the_client_timeout():
    # A socket that accepts connections but never speaks HTTP/2: every call
    # hangs until its deadline.
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as mute:
        mute.bind(("127.0.0.1", 0))
        mute.listen(8)
        addr = "127.0.0.1:%d" % mute.getsockname()[1]
        with Client(addr, timeout=0.5) as c:
            start = time.monotonic()
            assert code_of(c.list).code == grpc.StatusCode.DEADLINE_EXCEEDED
            assert time.monotonic() - start < 5.0


def test_stream_deadline(client):
    client.put(arm("slow", joints=1))

    def slow():
        yield Batch("slow", [[IDENTITY]])
        time.sleep(3.0)
        yield Batch("slow", [[IDENTITY]])

    seen = []
    with pytest.raises(JointLimitsError) as e:
        for r in client.stream(slow(), timeout=1.0):
            seen.append(r.seq)
    assert e.value.code == grpc.StatusCode.DEADLINE_EXCEEDED
    assert seen == [1]


def test_unreachable_server():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        addr = "127.0.0.1:%d" % s.getsockname()[1]  # bound, not listening
        with Client(addr, timeout=5.0) as c:
            assert code_of(c.list).code in (grpc.StatusCode.UNAVAILABLE,
                                            grpc.StatusCode.DEADLINE_EXCEEDED)


# -- stream -----------------------------------------------------------------------

def test_stream_results_in_order(client):
    client.put(arm("streamed", joints=2))
    rng = np.random.default_rng(7)
    batches = []
    for k in range(40):
        q = rng.normal(size=(k % 5 + 1, 2, 4)).astype(np.float32)
        q /= np.linalg.norm(q, axis=2, keepdims=True)
        batches.append(Batch("streamed", q, clamp=k % 2 == 0, report_excess=k % 3 == 0))
    results = list(client.stream(iter(batches)))
    assert [r.seq for r in results] == list(range(1, 41))
    for b, r in zip(batches, results):
        single = client.evaluate(b.limit_set, b.rotations, b.clamp, b.projection, b.report_excess)
        np.testing.assert_array_equal(r.status, single.status)
        assert (r.rotations is None) == (not b.clamp)
        assert (r.swing_excess_deg is None) == (not b.report_excess)
        if b.clamp:
            np.testing.assert_array_equal(r.rotations, single.rotations)


def test_stream_rejected_batch(client):
    client.put(arm("streamed2", joints=1))
    good = Batch("streamed2", [[IDENTITY]])
    bad = Batch("no_such_set", [[IDENTITY]])
    results = list(client.stream([good, bad, good], raise_errors=False))
    assert [r.seq for r in results] == [1, 2, 3]
    assert results[0].error is None and results[2].error is None
    assert results[1].error.code == grpc.StatusCode.NOT_FOUND
    assert results[1].error.seq == 2
    seen = []
    with pytest.raises(JointLimitsError) as e:
        for r in client.stream([good, bad, good]):
            seen.append(r.seq)
    assert e.value.code == grpc.StatusCode.NOT_FOUND and e.value.seq == 2
    assert seen == [1]


def test_stream_bad_shape_raises_after_the_good_batches(client):
    client.put(arm("streamed3", joints=1))
    seen = []
    with pytest.raises(ValueError):
        for r in client.stream([Batch("streamed3", [[IDENTITY]]),
                                Batch("streamed3", [IDENTITY])]):
            seen.append(r.seq)
    assert seen == [1]
