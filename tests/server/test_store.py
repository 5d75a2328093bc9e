"""The store: restarts, damaged files, seeding, SIGKILL during writes, the
data-directory lock."""

import json
import os
import signal
import threading
import time

import grpc

import jlserver
from jlserver import pb, put, simple_set


def list_sets(server):
    return list(server.limit_sets().ListLimitSets(
        pb.ListLimitSetsRequest(), timeout=10).limit_sets)


def set_files(data_dir):
    return sorted(p.name for p in data_dir.iterdir()
                  if not p.name.startswith("."))


def test_restart_keeps_data(make_server, data_dir):
    s = make_server()
    put(s, simple_set("a", 30))
    put(s, simple_set("a", 35))
    put(s, simple_set("b", 40, joints=3))
    put(s, simple_set("c"))
    s.limit_sets().DeleteLimitSet(pb.DeleteLimitSetRequest(name="c"),
                                  timeout=10)
    before = list_sets(s)
    assert s.stop() == 0

    s2 = make_server(data_dir)
    after = list_sets(s2)
    assert after == before
    assert [(x.name, x.version) for x in after] == [("a", 2), ("b", 1)]
    # Versions go on from where they were.
    assert put(s2, simple_set("a", 36)).version == 3


def test_damaged_files_are_skipped(make_server, data_dir):
    s = make_server()
    put(s, simple_set("good"))
    put(s, simple_set("garbage"))
    put(s, simple_set("wrongname"))
    assert s.stop() == 0

    damaged = {
        "garbage.json": b"{ this is not json",
        "empty.json": b"",
        "binary.json": bytes(range(256)),
        # Valid JSON, but not a valid limit set: the core rejects it.
        "invalid.json": json.dumps({
            "name": "invalid", "version": "1",
            "joints": [{"joint": "knee",
                        "ellipse": {"halfAngleXDeg": 0,
                                    "halfAngleYDeg": 30}}]}).encode(),
        # The name inside disagrees with the file name.
        "wrongname.json": json.dumps({"name": "other", "version": "1"}).encode(),
        # An unknown field.
        "unknown.json": json.dumps({"name": "unknown", "colour": "red"}).encode(),
        # Not a valid set name as a file name.
        "-bad.json": json.dumps({"name": "x"}).encode(),
    }
    for name, data in damaged.items():
        (data_dir / name).write_bytes(data)
    (data_dir / "dir.json").mkdir()
    mtimes = {n: os.stat(data_dir / n).st_mtime_ns for n in damaged}

    s2 = make_server(data_dir)
    assert [x.name for x in list_sets(s2)] == ["good"]
    log = s2.log()
    for name in list(damaged) + ["dir.json"]:
        assert str(data_dir / name) in log, name
    # Left untouched.
    for name, data in damaged.items():
        assert (data_dir / name).read_bytes() == data
        assert os.stat(data_dir / name).st_mtime_ns == mtimes[name]
    # And the server still works, even for a name whose file was damaged.
    assert put(s2, simple_set("wrongname")).version == 1


def test_seed_dir_on_first_start(make_server, tmp_path, data_dir):
    seed = tmp_path / "seed"
    seed.mkdir()
    example = jlserver.load_example()
    (seed / "human_skeleton.json").write_text(
        (jlserver.EXAMPLES_DIR / "human_skeleton.json").read_text())
    (seed / "second.json").write_text(json.dumps(
        {"joints": [{"joint": "j", "ellipse": {"halfAngleXDeg": 20,
                                              "halfAngleYDeg": 20}}]}))
    (seed / "broken.json").write_text("{")
    (seed / "README.md").write_text("not a limit set")

    s = make_server(data_dir, seed_dir=seed)
    sets = {x.name: x for x in list_sets(s)}
    assert sorted(sets) == ["human_skeleton", "second"]
    assert sets["human_skeleton"].version == 1
    assert list(sets["human_skeleton"].joints) == list(example.joints)
    assert set_files(data_dir) == ["human_skeleton.json", "second.json"]
    assert str(seed / "broken.json") in s.log()
    # Seeding happens once: an emptied store stays empty.
    for name in sets:
        s.limit_sets().DeleteLimitSet(pb.DeleteLimitSetRequest(name=name),
                                      timeout=10)
    assert s.stop() == 0
    s2 = make_server(data_dir, seed_dir=seed)
    assert list_sets(s2) == []


def test_seed_dir_ignored_when_store_has_sets(make_server, tmp_path, data_dir):
    s = make_server()
    put(s, simple_set("mine"))
    assert s.stop() == 0
    s2 = make_server(data_dir, seed_dir=jlserver.EXAMPLES_DIR)
    assert [x.name for x in list_sets(s2)] == ["mine"]


def test_bundled_examples_seed(make_server, data_dir):
    s = make_server(data_dir, seed_dir=jlserver.EXAMPLES_DIR)
    names = [x.name for x in list_sets(s)]
    expected = sorted(p.stem for p in jlserver.EXAMPLES_DIR.glob("*.json"))
    assert names == expected
    assert "human_skeleton" in names


def test_second_server_on_same_data_dir_fails(make_server, data_dir):
    make_server()
    other = make_server(data_dir, start=False,
                        log_path=data_dir.parent / "other.log")
    other.start(expect_serving=False)
    assert other.proc.wait(20) == 1
    assert "in use" in other.log()


def test_sigkill_during_concurrent_puts_loses_nothing_acknowledged(
        make_server, data_dir):
    s = make_server()
    workers = 4
    stop = threading.Event()
    # acked[w] = list of (counter, version) acknowledged for set "w{w}".
    acked = [[] for _ in range(workers)]
    shared_acked = []  # versions acknowledged for the shared set
    errors = []

    def work(w):
        stub = s.limit_sets()
        counter = 0
        while not stop.is_set():
            counter += 1
            # The counter rides in a joint's name.
            own = jlserver.limit_set(f"w{w}", [
                jlserver.ellipse_joint(f"n{counter}", 30, 30, (-10, 10)),
                jlserver.ellipse_joint("other", 40, 20)])
            try:
                r = stub.PutLimitSet(pb.PutLimitSetRequest(limit_set=own),
                                     timeout=30)
                acked[w].append((counter, r.version))
                r = stub.PutLimitSet(
                    pb.PutLimitSetRequest(limit_set=jlserver.limit_set(
                        "shared", [jlserver.free_joint(f"w{w}n{counter}")])),
                    timeout=30)
                shared_acked.append(r.version)
            except grpc.RpcError as e:
                if e.code() not in (grpc.StatusCode.UNAVAILABLE,
                                    grpc.StatusCode.CANCELLED,
                                    grpc.StatusCode.DEADLINE_EXCEEDED):
                    errors.append(e)
                return

    threads = [threading.Thread(target=work, args=(w,)) for w in range(workers)]
    for t in threads:
        t.start()
    # The kill comes once every worker has had 6 puts acknowledged (however
    # slow this machine's fsync is today), and at least 1.5 s in.
    started = time.monotonic()
    while (time.monotonic() - started < 1.5 or
           not all(len(a) > 5 for a in acked)) and not errors:
        assert time.monotonic() - started < 60, [len(a) for a in acked]
        time.sleep(0.05)
    s.proc.send_signal(signal.SIGKILL)
    s.proc.wait()
    stop.set()
    for t in threads:
        t.join()
    assert not errors, errors
    assert all(len(a) > 5 for a in acked), [len(a) for a in acked]

    # No partial file: every set file parses completely.
    for name in set_files(data_dir):
        jlserver.read_set_file(data_dir / name)

    s2 = make_server(data_dir)
    sets = {x.name: x for x in list_sets(s2)}
    for w in range(workers):
        stored = sets[f"w{w}"]
        counter = int(stored.joints[0].joint[1:])
        last_counter, last_version = acked[w][-1]
        # The last acknowledged put, or the one in flight after it.
        assert (counter, stored.version) in (
            (last_counter, last_version),
            (last_counter + 1, last_version + 1)), (w, counter, stored.version)
    assert sets["shared"].version >= max(shared_acked)
    # Temporary files of interrupted writes are gone after the restart.
    assert [p.name for p in data_dir.iterdir() if ".tmp-" in p.name] == []


def test_writes_never_follow_a_planted_symlink(make_server, data_dir,
                                               tmp_path):
    """A <name>.json symlink planted in the data directory is replaced by the
    write (rename over it), never written through; a delete removes the link,
    not its target."""
    s = make_server()
    outside = tmp_path / "outside.json"
    outside.write_text("precious")
    (data_dir / "planted.json").symlink_to(outside)
    (data_dir / "gone.json").symlink_to(outside)
    put(s, simple_set("planted"))
    assert outside.read_text() == "precious"
    assert not (data_dir / "planted.json").is_symlink()
    assert jlserver.read_set_file(data_dir / "planted.json").name == "planted"
    # gone.json was never loaded (the server started before it was planted),
    # so a delete of "gone" is NOT_FOUND and leaves the link and its target.
    code, _ = jlserver.rpc_code(
        s.limit_sets().DeleteLimitSet, pb.DeleteLimitSetRequest(name="gone"),
        timeout=10)
    assert code == grpc.StatusCode.NOT_FOUND
    assert outside.read_text() == "precious"
    s.limit_sets().DeleteLimitSet(pb.DeleteLimitSetRequest(name="planted"),
                                  timeout=10)
    assert outside.read_text() == "precious"
    assert not (data_dir / "planted.json").exists()
