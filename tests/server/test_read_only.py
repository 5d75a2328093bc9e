"""Read-only mode (--read-only-dir): serving a directory of limit-set files
(plain, or laid out as a mounted Kubernetes ConfigMap), reloading it when it
changes with new versions, skipping invalid files while the previous good
version stays, and refusing writes with FAILED_PRECONDITION."""

import json
import os
import threading
import time

import grpc
import numpy as np
import pytest

import jlserver
from jlserver import (IDENTITY, SWING_OUTSIDE, batch, pb, put, rpc_code,
                      status_bytes, swing_twist_quat)


def set_json(half_angle, version=None, name=None):
    doc = {"joints": [{"joint": "j", "ellipse": {
        "halfAngleXDeg": half_angle, "halfAngleYDeg": half_angle}}]}
    if version is not None:
        doc["version"] = str(version)
    if name is not None:
        doc["name"] = name
    return json.dumps(doc)


def write(path, text):
    tmp = path.with_name("." + path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def get(server, name):
    return server.limit_sets().GetLimitSet(pb.GetLimitSetRequest(name=name),
                                           timeout=10)


def names_and_versions(server):
    return [(x.name, x.version) for x in server.limit_sets().ListLimitSets(
        pb.ListLimitSetsRequest(), timeout=10).limit_sets]


def wait_for(predicate, timeout=15.0):
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


def version_of(server, name):
    try:
        return get(server, name).version
    except grpc.RpcError as e:
        assert e.code() == grpc.StatusCode.NOT_FOUND
        return 0


@pytest.fixture
def sets_dir(tmp_path):
    d = tmp_path / "limit-sets"
    d.mkdir()
    write(d / "narrow.json", set_json(30))
    return d


@pytest.fixture
def ro(make_server, sets_dir, tmp_path):
    return make_server(tmp_path / "unused-data",
                       args=["--read-only-dir", str(sets_dir),
                             "--reload-interval-s", "0.1"])


def test_serves_the_directory_and_refuses_writes(ro, sets_dir, tmp_path):
    assert names_and_versions(ro) == [("narrow", 1)]
    q = [[swing_twist_quat(0, 45)]]
    r = ro.constraints().Evaluate(batch(1, "narrow", q), timeout=10)
    assert (r.limit_set_version, status_bytes(r)[0]) == (1, SWING_OUTSIDE)
    for fn in (lambda: put(ro, jlserver.simple_set("new")),
               lambda: put(ro, jlserver.simple_set("narrow")),
               lambda: ro.limit_sets().DeleteLimitSet(
                   pb.DeleteLimitSetRequest(name="narrow"), timeout=10),
               lambda: ro.limit_sets().DeleteLimitSet(
                   pb.DeleteLimitSetRequest(name="../x"), timeout=10)):
        code, details = rpc_code(fn)
        assert code == grpc.StatusCode.FAILED_PRECONDITION
        assert "read-only" in details and str(sets_dir) in details
    assert names_and_versions(ro) == [("narrow", 1)]
    assert sorted(p.name for p in sets_dir.iterdir()) == ["narrow.json"]
    # No store: the data directory is never created.
    assert not (tmp_path / "unused-data").exists()
    assert "read-only" in ro.log()


def test_reload_on_change_with_new_versions(ro, sets_dir):
    q = [[swing_twist_quat(0, 45)]]
    write(sets_dir / "narrow.json", set_json(60))
    wait_for(lambda: version_of(ro, "narrow") == 2)
    r = ro.constraints().Evaluate(batch(1, "narrow", q), timeout=10)
    assert (r.limit_set_version, status_bytes(r)[0]) == (2, 0)
    # A new file is a new set; the same content rewritten is no new version.
    write(sets_dir / "wide.json", set_json(80))
    write(sets_dir / "narrow.json", set_json(60))
    wait_for(lambda: version_of(ro, "wide") == 1)
    time.sleep(0.5)
    assert names_and_versions(ro) == [("narrow", 2), ("wide", 1)]
    # A removed file takes its set with it.
    (sets_dir / "wide.json").unlink()
    wait_for(lambda: version_of(ro, "wide") == 0)
    code, _ = rpc_code(ro.constraints().Evaluate, batch(1, "wide", q),
                       timeout=10)
    assert code == grpc.StatusCode.NOT_FOUND


def test_invalid_files_are_skipped_and_the_good_version_stays(ro, sets_dir):
    bad = {
        "narrow.json": "{ truncated",                      # damaged
        "other.json": set_json(0),                          # the core refuses
        "named.json": set_json(30, name="not-named"),       # name mismatch
        "-dash.json": set_json(30),                         # invalid name
        "unknown.json": json.dumps({"colour": "red"}),      # unknown field
    }
    for name, text in bad.items():
        write(sets_dir / name, text)
    (sets_dir / "dir.json").mkdir()
    os.mkfifo(sets_dir / "fifo.json")  # must not hang the poller
    for name in list(bad) + ["dir.json", "fifo.json"]:
        wait_for(lambda: str(sets_dir / name) in ro.log())
    assert names_and_versions(ro) == [("narrow", 1)]
    assert "still serving version 1" in ro.log()
    # Logged once, not on every poll.
    time.sleep(0.5)
    assert ro.log().count(str(sets_dir / "narrow.json")) == 2  # served, bad
    # Fixed: the next version.
    write(sets_dir / "narrow.json", set_json(31))
    wait_for(lambda: version_of(ro, "narrow") == 2)
    assert get(ro, "narrow").joints[0].ellipse.half_angle_x_deg == 31


def test_versions_from_the_files(make_server, tmp_path):
    d = tmp_path / "sets"
    d.mkdir()
    write(d / "v.json", set_json(30, version=41))
    s = make_server(args=["--read-only-dir", str(d),
                          "--reload-interval-s", "0.1"])
    assert names_and_versions(s) == [("v", 41)]
    # A change without a higher version is refused; with one, served.
    write(d / "v.json", set_json(35, version=41))
    wait_for(lambda: "is not above the version served" in s.log())
    assert get(s, "v").joints[0].ellipse.half_angle_x_deg == 30
    write(d / "v.json", set_json(35, version=42))
    wait_for(lambda: version_of(s, "v") == 42)
    # Without a version: +1 from the one served.
    write(d / "v.json", set_json(36))
    wait_for(lambda: version_of(s, "v") == 43)


def make_configmap(root, generation, files):
    """The kubelet's layout: ..<generation>/<key> files, ..data -> it, and a
    <key> -> ..data/<key> symlink per key."""
    gen = root / f"..{generation}"
    gen.mkdir()
    for key, text in files.items():
        (gen / key).write_text(text)
    tmp = root / "..data_tmp"
    os.symlink(gen.name, tmp)
    os.replace(tmp, root / "..data")  # the atomic swap
    for key in files:
        if not (root / key).is_symlink():
            os.symlink(f"..data/{key}", root / key)
    for link in root.iterdir():
        if not link.name.startswith(".") and link.name not in files:
            link.unlink()


def test_configmap_updates(make_server, tmp_path):
    cm = tmp_path / "configmap"
    cm.mkdir()
    make_configmap(cm, "2024_01_01_00_00_00.1", {
        "arm.json": set_json(30), "leg.json": set_json(20)})
    s = make_server(args=["--read-only-dir", str(cm),
                          "--reload-interval-s", "0.1"])
    assert names_and_versions(s) == [("arm", 1), ("leg", 1)]
    make_configmap(cm, "2024_01_01_00_01_00.2", {
        "arm.json": set_json(45), "leg.json": set_json(20),
        "neck.json": set_json(50)})
    wait_for(lambda: names_and_versions(s) ==
             [("arm", 2), ("leg", 1), ("neck", 1)])
    make_configmap(cm, "2024_01_01_00_02_00.3", {"arm.json": set_json(45)})
    wait_for(lambda: names_and_versions(s) == [("arm", 2)])


def test_each_batch_sees_one_version_during_reloads(ro, sets_dir):
    # Odd versions: a 30-degree cone (45 degrees is outside); even: 60.
    q = swing_twist_quat(10, 45)
    stop = threading.Event()

    def flip():
        half = 30
        while not stop.is_set():
            half = 60 if half == 30 else 30
            write(sets_dir / "narrow.json", set_json(half))
            time.sleep(0.15)

    # The stream goes on until its answers have seen three versions (however
    # fast or slow this machine runs the batches and the reloads), at most
    # 16 batches ahead of the answers; 60 s without them is a failure.
    versions = set()
    answered = [0]

    def requests():
        deadline = time.monotonic() + 60
        i = 0
        while len(versions) < 3 and time.monotonic() < deadline:
            if i - answered[0] >= 16:
                time.sleep(0.001)
                continue
            yield batch(i, "narrow", [[q]] * 64)
            i += 1

    writer = threading.Thread(target=flip)
    writer.start()
    last = 0
    try:
        for r in ro.constraints().Stream(requests(), timeout=120):
            assert not r.HasField("error"), r.error
            v = r.limit_set_version
            assert v >= last
            last = v
            want = SWING_OUTSIDE if v % 2 == 1 else 0
            assert status_bytes(r).tolist() == [want] * 64, (r.seq, v)
            versions.add(v)
            answered[0] += 1
    finally:
        stop.set()
        writer.join()
    assert len(versions) >= 3, versions


def test_missing_directory_stops_the_start(make_server, tmp_path):
    s = make_server(start=False, args=["--read-only-dir",
                                       str(tmp_path / "nope")])
    s.start(expect_serving=False)
    assert s.proc.wait(20) == 1
    assert "cannot list the read-only directory" in s.log()


def test_read_only_with_tokens_checks_scope_first(make_server, sets_dir,
                                                  tmp_path):
    tokens = tmp_path / "tokens"
    tokens.write_text("r read read-token-0123456789abcdef\n"
                      "a admin admin-token-0123456789abcdef\n")
    tokens.chmod(0o600)
    s = make_server(args=["--read-only-dir", str(sets_dir), "--tokens",
                          str(tokens)], token="read-token-0123456789abcdef")
    assert names_and_versions(s) == [("narrow", 1)]
    assert rpc_code(put, s, jlserver.simple_set("x"))[0] == \
        grpc.StatusCode.PERMISSION_DENIED
    with jlserver.make_channel(s.address,
                               token="admin-token-0123456789abcdef") as ch:
        code, _ = rpc_code(jlserver.pb_grpc.LimitSetsStub(ch).PutLimitSet,
                           pb.PutLimitSetRequest(
                               limit_set=jlserver.simple_set("x")), timeout=10)
        assert code == grpc.StatusCode.FAILED_PRECONDITION


def test_read_only_from_the_environment(tmp_path, sets_dir):
    env = dict(os.environ, JOINTLIMITS_READ_ONLY_DIR=str(sets_dir),
               JOINTLIMITS_DATA_DIR=str(tmp_path / "d"),
               JOINTLIMITS_SEED_DIR=str(jlserver.EXAMPLES_DIR))
    s = jlserver.ServerProcess(tmp_path / "d", env=env, use_flags=False,
                               log_path=tmp_path / "env.log")
    with s:
        assert names_and_versions(s) == [("narrow", 1)]  # not the seeds
        assert not (tmp_path / "d").exists()
