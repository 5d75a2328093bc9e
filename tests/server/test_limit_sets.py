"""LimitSets: CRUD, versions, compare-and-swap, invalid sets, names."""

import json

import grpc
import pytest

import jlserver
from jlserver import pb, put, rpc_code, simple_set


def get(server, name):
    return server.limit_sets().GetLimitSet(pb.GetLimitSetRequest(name=name),
                                           timeout=10)


def list_sets(server):
    return list(server.limit_sets().ListLimitSets(
        pb.ListLimitSetsRequest(), timeout=10).limit_sets)


def delete(server, name, expected_version=0):
    return server.limit_sets().DeleteLimitSet(
        pb.DeleteLimitSetRequest(name=name, expected_version=expected_version),
        timeout=10)


def test_crud_and_versions(server, data_dir):
    s = simple_set("arm", half_angle=30)
    stored = put(server, s)
    assert stored.version == 1
    assert stored.name == "arm"
    assert list(stored.joints) == list(s.joints)
    assert get(server, "arm") == stored

    s2 = simple_set("arm", half_angle=40, joints=2)
    stored2 = put(server, s2)
    assert stored2.version == 2
    assert get(server, "arm").joints[0].ellipse.half_angle_x_deg == 40
    assert len(get(server, "arm").joints) == 2
    assert put(server, s2).version == 3  # every replace counts

    put(server, simple_set("leg"))
    put(server, simple_set("Body.v2-x_y"))
    listed = list_sets(server)
    assert [x.name for x in listed] == ["Body.v2-x_y", "arm", "leg"]
    assert [x.version for x in listed] == [1, 3, 1]

    assert delete(server, "arm").deleted_version == 3
    code, details = rpc_code(get, server, "arm")
    assert code == grpc.StatusCode.NOT_FOUND
    assert "arm" in details
    assert not (data_dir / "arm.json").exists()
    assert [x.name for x in list_sets(server)] == ["Body.v2-x_y", "leg"]

    # A new set after a delete starts again at version 1.
    assert put(server, simple_set("arm")).version == 1


def test_put_ignores_client_version(server):
    s = simple_set("v")
    s.version = 42
    assert put(server, s).version == 1
    s.version = 7
    assert put(server, s).version == 2


def test_empty_list(server):
    assert list_sets(server) == []


def test_put_compare_and_swap(server):
    assert put(server, simple_set("cas", 30)).version == 1
    assert put(server, simple_set("cas", 31), expected_version=1).version == 2

    code, details = rpc_code(put, server, simple_set("cas", 99),
                             expected_version=1)
    assert code == grpc.StatusCode.FAILED_PRECONDITION
    assert "version 2" in details and "expected 1" in details
    current = get(server, "cas")
    assert current.version == 2
    assert current.joints[0].ellipse.half_angle_x_deg == 31

    # A conditional create of a missing set fails and creates nothing.
    code, _ = rpc_code(put, server, simple_set("missing"), expected_version=3)
    assert code == grpc.StatusCode.FAILED_PRECONDITION
    assert rpc_code(get, server, "missing")[0] == grpc.StatusCode.NOT_FOUND


def test_delete_compare_and_swap(server, data_dir):
    put(server, simple_set("d"))
    put(server, simple_set("d"))
    code, details = rpc_code(delete, server, "d", expected_version=1)
    assert code == grpc.StatusCode.FAILED_PRECONDITION
    assert "version 2" in details
    assert get(server, "d").version == 2
    assert (data_dir / "d.json").exists()
    assert delete(server, "d", expected_version=2).deleted_version == 2
    assert rpc_code(get, server, "d")[0] == grpc.StatusCode.NOT_FOUND


def test_delete_missing_is_not_found(server):
    code, details = rpc_code(delete, server, "nope")
    assert code == grpc.StatusCode.NOT_FOUND
    assert "nope" in details


def test_put_without_limit_set(server):
    code, details = rpc_code(server.limit_sets().PutLimitSet,
                             pb.PutLimitSetRequest(), timeout=10)
    assert code == grpc.StatusCode.INVALID_ARGUMENT
    assert "limit_set" in details


INVALID_SETS = [
    # (description, joint, words the message must contain)
    ("two vertices",
     jlserver.polygon_joint("l_knee", [(30, 0), (30, 120)]), ["l_knee"]),
    ("azimuth gap of 190 degrees",
     jlserver.polygon_joint("l_shoulder",
                            [(30, 0), (30, 90), (30, 170), (30, 360)]),
     ["l_shoulder"]),
    ("polar angle of 180",
     jlserver.polygon_joint("hip", [(180, 0), (30, 120), (30, 240)]),
     ["hip"]),
    ("polar angle of 0",
     jlserver.polygon_joint("hip", [(0, 0), (30, 120), (30, 240)]), ["hip"]),
    ("ellipse half angle 0",
     jlserver.ellipse_joint("neck", 0, 30), ["neck"]),
    ("ellipse half angle 180",
     jlserver.ellipse_joint("neck", 30, 180), ["neck"]),
    ("twist min > max",
     jlserver.ellipse_joint("wrist", 30, 30, twist=(20, -20)), ["wrist"]),
    ("twist beyond 180",
     jlserver.ellipse_joint("wrist", 30, 30, twist=(-190, 0)), ["wrist"]),
    ("clockwise polygon",
     jlserver.polygon_joint("ankle", [(30, 240), (30, 120), (30, 0)]),
     ["ankle"]),
]


@pytest.mark.parametrize("description,joint,words", INVALID_SETS,
                         ids=[x[0] for x in INVALID_SETS])
def test_invalid_set_is_rejected(server, data_dir, description, joint, words):
    s = jlserver.limit_set("bad", [jlserver.ellipse_joint("ok", 30, 30), joint])
    code, details = rpc_code(put, server, s)
    assert code == grpc.StatusCode.INVALID_ARGUMENT, details
    for w in words:
        assert w in details, details
    assert rpc_code(get, server, "bad")[0] == grpc.StatusCode.NOT_FOUND
    assert not (data_dir / "bad.json").exists()
    # An invalid replace leaves the current version alone.
    put(server, jlserver.limit_set("bad", [jlserver.ellipse_joint("ok", 30, 30)]))
    assert rpc_code(put, server, s)[0] == grpc.StatusCode.INVALID_ARGUMENT
    assert get(server, "bad").version == 1


VALID_NAMES = ["a", "Z", "0", "a-b_c.d", "x" * 128, "v1.2.3", "a..b", "a-"]
INVALID_NAMES = ["", "../x", "..", ".", ".hidden", "a/b", "/etc/passwd", "-a",
                 "_a", "a b", "x" * 129, "caf\u00e9", "a\\b", "a\nb", "a:b",
                 "..\\x", "a*"]


@pytest.mark.parametrize("name", VALID_NAMES)
def test_valid_names(server, data_dir, name):
    assert put(server, simple_set(name)).name == name
    assert get(server, name).version == 1
    assert (data_dir / f"{name}.json").is_file()
    assert delete(server, name).deleted_version == 1


@pytest.mark.parametrize("name", INVALID_NAMES, ids=repr)
def test_invalid_names(server, data_dir, tmp_path, name):
    for fn in (lambda: put(server, simple_set(name)),
               lambda: get(server, name),
               lambda: delete(server, name),
               lambda: server.constraints().Evaluate(
                   jlserver.batch(1, name, [[jlserver.IDENTITY]]), timeout=10)):
        code, details = rpc_code(fn)
        assert code == grpc.StatusCode.INVALID_ARGUMENT, (name, details)
        assert "name" in details or "limit_set" in details
    # Nothing was created, inside the data dir or beside it.
    assert sorted(p.name for p in data_dir.iterdir()
                  if not p.name.startswith(".")) == []
    assert not (tmp_path / "x.json").exists()
    assert list_sets(server) == []


def test_file_is_protobuf_json_with_version(server, data_dir):
    put(server, simple_set("filed", twist=(-10, 20)))
    stored = put(server, simple_set("filed", twist=(-10, 30)))
    path = data_dir / "filed.json"
    doc = json.loads(path.read_text())
    assert doc["name"] == "filed"
    assert doc["version"] in ("2", 2)
    assert jlserver.read_set_file(path) == stored
    # No temporary files are left behind.
    assert [p.name for p in data_dir.iterdir() if ".tmp" in p.name] == []


def test_example_round_trip(server):
    example = jlserver.load_example()
    stored = put(server, example)
    assert stored.version == 1
    assert list(stored.joints) == list(example.joints)
    names = [j.joint for j in stored.joints]
    for joint in ["l_shoulder", "r_shoulder", "l_elbow", "r_elbow", "l_wrist",
                  "r_wrist", "l_hip", "r_hip", "l_knee", "r_knee", "l_ankle",
                  "r_ankle", "neck", "spine"]:
        assert joint in names
