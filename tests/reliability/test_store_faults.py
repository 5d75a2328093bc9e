"""The store under faults (reliability): SIGKILL in a loop of
concurrent writes, a data directory that turns read-only, a full one, and
files damaged the ways an interrupted write or a crash damages them.

The read-only and full cases need a file system that refuses writes even to
root: a tmpfs (mounted here; needs CAP_SYS_ADMIN, so a VM or a privileged
container) remounted read-only or filled up. The read-only case is also run
with the server as nobody on a directory it may not write (setpriv), which
works in any container where the tests run as root.
"""

import os
import random
import shutil

import grpc
import pytest

import jlserver
import killloop
import relsupport
from jlserver import batch, pb, put, rpc_code, status_bytes, swing_twist_quat

WRITERS = 4
SETS_PER_WRITER = 3
# A store error is the server's problem, not the client's: never OK, never
# INVALID_ARGUMENT or NOT_FOUND, never UNKNOWN (a status nobody chose).
STORE_ERROR_CODES = (grpc.StatusCode.INTERNAL, grpc.StatusCode.UNAVAILABLE,
                     grpc.StatusCode.RESOURCE_EXHAUSTED,
                     grpc.StatusCode.FAILED_PRECONDITION)


def served_state(server):
    return {n: (s.version, killloop.token_of(s))
            for n, s in relsupport.list_sets(server).items()}


def start(server):
    server.start()
    return server


# -- SIGKILL in a loop of concurrent writes ------------------------------------------

def run_round(server, model, counts, rng, data_dir, r):
    rnd = killloop.Round(server, model, counts, rng, WRITERS,
                         duration=rng.uniform(0.15, 0.6))
    rnd.run()
    counts.temp_files_after_kill += len(relsupport.temp_files(data_dir))
    disk = killloop.read_disk(data_dir)  # fails on a partial file
    counts.files_read += len(disk)
    return rnd, disk


def test_sigkill_loop_keeps_every_acknowledged_write(tmp_path):
    rounds = int(os.environ.get("JOINTLIMITS_KILL_ROUNDS", "20"))
    seed = int(os.environ.get("JOINTLIMITS_KILL_SEED", "20261212"))
    rng = random.Random(seed)
    data_dir = tmp_path / "data"
    model = killloop.Model(WRITERS, SETS_PER_WRITER)
    counts = killloop.Counts()
    server = jlserver.ServerProcess(data_dir, log_path=tmp_path / "server.log")
    start(server)
    try:
        for r in range(rounds):
            rnd, disk = run_round(server, model, counts, rng, data_dir, r)
            # On disk, before any restart: every file complete, and the
            # model's state (or the write in flight's).
            killloop.check(model, rnd, disk, counts, f"round {r}, on disk")
            log_before = len(server.log())
            start(server)  # must come up on whatever the kill left
            assert served_state(server) == disk, f"round {r}: served != disk"
            assert relsupport.temp_files(data_dir) == [], \
                f"round {r}: temporary files left after the restart"
            restart_log = server.log()[log_before:]
            assert "damaged" not in restart_log and \
                "skipping" not in restart_log, restart_log
    finally:
        server.kill()
    relsupport.report(
        "store.sigkill_loop", seed=seed, rounds=counts.rounds,
        writers=WRITERS, writes_attempted=counts.acked_puts +
        counts.acked_deletes + counts.in_flight + counts.unexpected_errors,
        writes_acknowledged=counts.acked_puts +
        counts.acked_deletes, puts_acknowledged=counts.acked_puts,
        deletes_acknowledged=counts.acked_deletes,
        writes_killed_in_flight=counts.in_flight,
        in_flight_found_on_disk=counts.in_flight_landed,
        in_flight_not_on_disk=counts.in_flight_not_landed,
        acknowledged_states_checked=counts.acked_checked,
        acknowledged_writes_lost=0,
        set_files_read_after_kills=counts.files_read, partial_files_found=0,
        temp_files_left_by_kills=counts.temp_files_after_kill)
    # The loop must really have cut writes and acknowledged some in every
    # round on average (a slow disk acknowledges fewer: no more is asked).
    assert counts.in_flight >= rounds, counts
    assert counts.acked_puts + counts.acked_deletes >= 2 * rounds, counts


def test_the_kill_check_catches_lost_and_partial_writes(tmp_path):
    """The check of the loop above, fed a store with one acknowledged write
    undone, rolled back, or replaced by another, and with a torn file: it
    must fail on each (and pass on the real one)."""
    data_dir = tmp_path / "data"
    model = killloop.Model(WRITERS, SETS_PER_WRITER)
    counts = killloop.Counts()
    rng = random.Random(7)
    server = jlserver.ServerProcess(data_dir, log_path=tmp_path / "server.log")
    start(server)
    try:
        for attempt in range(5):
            rnd, disk = run_round(server, model, counts, rng, data_dir, 0)
            busy = {op.name for op in rnd.in_flight.values()}
            victims = [n for n, s in model.state.items()
                       if s is not None and s[0] >= 2 and n not in busy]
            if victims:
                break
            killloop.check(model, rnd, disk, counts, "warm-up")
            start(server)
        assert victims, "no set with two acknowledged versions to tamper with"
        victim = victims[0]
        version, token = model.state[victim]
        throwaway = killloop.Counts()
        tampered = {
            "lost": {n: v for n, v in disk.items() if n != victim},
            "rolled back": {**disk, victim: (version - 1, token)},
            "other content": {**disk, victim: (version, token + "-other")},
        }
        for what, stored in tampered.items():
            with pytest.raises(AssertionError, match=victim):
                killloop.check(model, rnd, stored, throwaway, what,
                               commit=False)
        # A torn file (the write not atomic) fails the read of the disk.
        torn = tmp_path / "torn"
        shutil.copytree(data_dir, torn)
        path = torn / f"{victim}.json"
        path.write_bytes(path.read_bytes()[:-7])
        with pytest.raises(AssertionError, match="partial or damaged"):
            killloop.read_disk(torn)
        # And the untouched store passes.
        killloop.check(model, rnd, disk, throwaway, "real")
    finally:
        server.kill()


# -- a data directory that turns read-only ---------------------------------------------

PROBE = swing_twist_quat(20, 45)  # 45 degrees of swing


def probe_batch(seq, name, joints=1):
    return batch(seq, name, [[PROBE] * joints])


def keeps_serving(server, expected):
    """Evaluate, Stream, Get, List and health still work, and serve
    `expected` ({name: LimitSet})."""
    assert server.health_status() == jlserver.SERVING
    assert relsupport.list_sets(server) == expected
    for name, s in expected.items():
        got = server.limit_sets().GetLimitSet(pb.GetLimitSetRequest(name=name),
                                              timeout=10)
        assert got == s
        r = server.constraints().Evaluate(
            probe_batch(1, name, len(s.joints)), timeout=10)
        assert r.limit_set_version == s.version
        assert len(r.status) == len(s.joints)
    name, s = sorted(expected.items())[0]
    results = list(server.constraints().Stream(
        iter([probe_batch(i, name, len(s.joints)) for i in range(50)]),
        timeout=30))
    assert [r.seq for r in results] == list(range(50))
    assert all(not r.HasField("error") and r.limit_set_version == s.version
               for r in results)


def failing_writes(server, stored, cause_words):
    """Put (a replace and a new set) and Delete all fail with a store error
    whose message says why; nothing changes. Returns the codes."""
    codes = {}
    calls = {
        "replace": lambda: put(server, jlserver.simple_set("a", 50)),
        "create": lambda: put(server, jlserver.simple_set("new", 50)),
        "delete": lambda: server.limit_sets().DeleteLimitSet(
            pb.DeleteLimitSetRequest(name="b"), timeout=10),
    }
    for what, call in calls.items():
        code, details = rpc_code(call)
        codes[what] = (code.name, details)
        assert code in STORE_ERROR_CODES, (what, code, details)
        assert any(w in details for w in cause_words), (what, details)
    assert relsupport.list_sets(server) == stored
    return codes


def setup_sets(server):
    put(server, jlserver.simple_set("a", 30))
    put(server, jlserver.simple_set("a", 35))  # version 2
    put(server, jlserver.simple_set("b", 40, joints=3))
    put(server, jlserver.load_example())
    return relsupport.list_sets(server)


def recovers(server, data_dir, stored, restart=True):
    """Writes work again, versions go on without a gap, a restart keeps
    everything, no temporary file is left."""
    assert put(server, jlserver.simple_set("a", 40)).version == \
        stored["a"].version + 1
    assert put(server, jlserver.simple_set("new", 40)).version == 1
    server.limit_sets().DeleteLimitSet(pb.DeleteLimitSetRequest(name="new"),
                                       timeout=10)
    after = relsupport.list_sets(server)
    assert relsupport.temp_files(data_dir) == []
    if restart:
        server.kill()
        server.start()
        assert relsupport.list_sets(server) == after


def test_data_dir_turns_read_only(tmp_path):
    """The data directory made immutable (chattr +i: no file may be created,
    renamed or removed in it, even by root) while the server runs. A live
    `mount -o remount,ro` cannot be used: the kernel refuses it (EBUSY)
    while the server holds its `.lock` open for writing."""
    relsupport.require_mount(pytest)
    mnt = tmp_path / "mnt"
    # On a tmpfs in the test's own mount namespace, so that an immutable
    # directory never outlives the test.
    with relsupport.tmpfs(mnt, "16m"):
        data_dir = mnt / "data"
        server = jlserver.ServerProcess(data_dir,
                                        log_path=tmp_path / "server.log")
        start(server)
        try:
            stored = setup_sets(server)
            files = relsupport.snapshot_files(data_dir)
            if not relsupport.set_immutable(data_dir, True):
                pytest.skip("chattr +i is not permitted here "
                            "(CAP_LINUX_IMMUTABLE)")
            try:
                codes = failing_writes(server, stored,
                                       ["Operation not permitted"])
                keeps_serving(server, stored)
                assert relsupport.snapshot_files(data_dir) == files
            finally:
                relsupport.set_immutable(data_dir, False)
            recovers(server, data_dir, stored)
        finally:
            server.kill()
    relsupport.report("store.dir_turns_read_only", codes=codes)


def test_restart_on_a_read_only_file_system(tmp_path):
    """The store's file system mounted read-only (a read-only volume, a file
    system the kernel remounted read-only after errors) when the server
    starts. It must either serve what is stored (and refuse writes with a
    store error), or refuse to start, promptly, saying why; never hang,
    crash, or serve less than is stored."""
    relsupport.require_mount(pytest)
    mnt = tmp_path / "mnt"
    with relsupport.tmpfs(mnt, "16m"):
        data_dir = mnt / "data"
        server = jlserver.ServerProcess(data_dir,
                                        log_path=tmp_path / "server.log")
        start(server)
        try:
            stored = setup_sets(server)
            files = relsupport.snapshot_files(data_dir)
            assert server.stop() == 0
            relsupport.remount(mnt, "ro")
            server.start(expect_serving=False)
            if server.wait_serving(20):
                keeps_serving(server, stored)
                codes = failing_writes(server, stored,
                                       ["Read-only file system"])
                outcome = {"serves": True, "codes": codes}
            else:
                code = server.proc.wait(20)
                assert code not in (0, None) and code > 0, code  # no signal
                tail = server.log().splitlines()[-3:]
                assert any(str(data_dir) in line and
                           "Read-only file system" in line
                           for line in tail), tail
                outcome = {"serves": False, "exit": code,
                           "says": tail[-1].split(" ", 2)[-1]}
            server.kill()
            assert relsupport.snapshot_files(data_dir) == files
            relsupport.remount(mnt, "rw")
            start(server)
            assert relsupport.list_sets(server) == stored
            recovers(server, data_dir, stored)
        finally:
            server.kill()
    relsupport.report("store.restart_on_read_only_fs", **outcome)


def test_unwritable_data_dir_for_an_unprivileged_server(tmp_path):
    if not relsupport.can_drop_privileges():
        pytest.skip("needs root and setpriv to run the server as nobody")
    public = relsupport.public_dir("jl-unprivileged-")
    try:
        binary = relsupport.public_copy_of_server(public)
        data_dir = public / "data"
        data_dir.mkdir()
        os.chown(data_dir, relsupport.NOBODY_UID, relsupport.NOBODY_GID)
        server = relsupport.UnprivilegedServer(
            data_dir, binary, log_path=tmp_path / "server.log")
        start(server)
        try:
            assert relsupport.proc_status(server.proc.pid)["Uid"].split()[1] \
                == str(relsupport.NOBODY_UID)
            stored = setup_sets(server)
            files = relsupport.snapshot_files(data_dir)
            data_dir.chmod(0o555)  # the server may no longer create files
            codes = failing_writes(server, stored, ["Permission denied"])
            keeps_serving(server, stored)
            assert relsupport.snapshot_files(data_dir) == files
            data_dir.chmod(0o755)
            recovers(server, data_dir, stored)
        finally:
            server.kill()
    finally:
        shutil.rmtree(public, ignore_errors=True)
    relsupport.report("store.unwritable_dir_unprivileged", codes=codes)


# -- a full data directory -------------------------------------------------------------

def test_full_file_system(tmp_path):
    relsupport.require_mount(pytest)
    mnt = tmp_path / "mnt"
    with relsupport.tmpfs(mnt, "2m"):
        data_dir = mnt / "data"
        server = jlserver.ServerProcess(data_dir,
                                        log_path=tmp_path / "server.log")
        start(server)
        try:
            stored = setup_sets(server)
            files = relsupport.snapshot_files(data_dir)
            filler = mnt / "filler"
            filled = relsupport.fill_file_system(filler)
            codes = {}
            # A replace: small and large (a large one fails in write(), a
            # small one perhaps already in creating the temporary file).
            big = jlserver.limit_set("a", [
                jlserver.ellipse_joint(f"j{i}", 20 + i % 40, 30, (-30, 30))
                for i in range(200)])
            for what, s in [("replace large", big),
                            ("replace small", jlserver.simple_set("a", 50)),
                            ("create", jlserver.simple_set("new", 50))]:
                code, details = rpc_code(put, server, s)
                codes[what] = (code.name, details)
                assert code in STORE_ERROR_CODES, (what, code, details)
                assert "No space left on device" in details, (what, details)
            assert relsupport.list_sets(server) == stored
            assert relsupport.snapshot_files(data_dir) == files
            assert relsupport.temp_files(data_dir) == []
            keeps_serving(server, stored)
            # A delete needs no space: it works on a full disk.
            server.limit_sets().DeleteLimitSet(
                pb.DeleteLimitSetRequest(name="b"), timeout=10)
            del stored["b"]
            filler.unlink()
            recovers(server, data_dir, stored)
        finally:
            server.kill()
    relsupport.report("store.full_fs", codes=codes, filler_bytes=filled)


# -- files damaged by an interrupted write or a crash ----------------------------------

def test_truncated_and_torn_files(tmp_path):
    """What a crash can leave when writes are not atomic (another tool, an
    older server, a restored backup): files cut at any point, a file padded
    with zeros (ext4 after a crash with delayed allocation), two versions
    torn together. Each is skipped and logged, left untouched; the rest
    load; the name can be written again."""
    data_dir = tmp_path / "data"
    server = jlserver.ServerProcess(data_dir, log_path=tmp_path / "server.log")
    start(server)
    sets = {}
    for name in ["keep", "cut1", "cuthalf", "cutend", "zeros", "torn"]:
        sets[name] = put(server, jlserver.limit_set(name, [
            jlserver.ellipse_joint(f"j{i}", 20 + i, 30, (-30, 30))
            for i in range(12)]))
    torn_v1 = (data_dir / "torn.json").read_bytes()
    put(server, jlserver.limit_set("torn", [
        jlserver.ellipse_joint(f"k{i}", 50, 60) for i in range(12)]))
    server.kill()
    full = {n: (data_dir / f"{n}.json").read_bytes() for n in sets}
    half = len(full["torn"]) // 2
    damaged = {
        "cut1": full["cut1"][:1],
        "cuthalf": full["cuthalf"][:len(full["cuthalf"]) // 2],
        "cutend": full["cutend"][:-3],
        "zeros": b"\0" * len(full["zeros"]),
        # The first half of version 2 over the rest of version 1.
        "torn": full["torn"][:half] + torn_v1[half:],
    }
    for name, data in damaged.items():
        (data_dir / f"{name}.json").write_bytes(data)
    before = relsupport.snapshot_files(data_dir)

    start(server)
    try:
        served = relsupport.list_sets(server)
        assert list(served) == ["keep"]
        assert served["keep"] == sets["keep"]
        log = server.log()
        for name in damaged:
            assert f"{data_dir / name}.json" in log, name
        assert relsupport.snapshot_files(data_dir) == before, "files touched"
        # The names work again (as new sets).
        for name in damaged:
            assert put(server, jlserver.simple_set(name)).version == 1
    finally:
        server.kill()


def test_leftovers_of_an_interrupted_write(tmp_path):
    """A kill between creating the temporary file and the rename leaves
    `.<name>.json.tmp-<pid>-<n>`: partial, or complete but never renamed
    (so never acknowledged). At start they are removed, and the set files
    they would have replaced are served as they were."""
    data_dir = tmp_path / "data"
    server = jlserver.ServerProcess(data_dir, log_path=tmp_path / "server.log")
    start(server)
    put(server, jlserver.simple_set("a", 30))
    a2 = put(server, jlserver.simple_set("a", 35))
    server.kill()
    a_file = (data_dir / "a.json").read_bytes()
    text_v3 = a_file.replace(b'"version": "2"', b'"version": "3"')
    assert text_v3 != a_file
    (data_dir / ".a.json.tmp-4242-17").write_bytes(text_v3[:40])
    (data_dir / ".a.json.tmp-4242-18").write_bytes(text_v3)
    (data_dir / ".b.json.tmp-4242-19").write_bytes(
        text_v3.replace(b'"a"', b'"b"'))
    start(server)
    try:
        served = relsupport.list_sets(server)
        assert served == {"a": a2}
        assert relsupport.temp_files(data_dir) == []
        assert (data_dir / "a.json").read_bytes() == a_file
        assert server.log().count("interrupted write") == 3
        r = server.constraints().Evaluate(probe_batch(1, "a"), timeout=10)
        assert r.limit_set_version == 2
        assert status_bytes(r).tolist() == [1]  # 45 > 35 degrees
    finally:
        server.kill()


def test_a_damaged_file_is_logged_on_one_line(tmp_path):
    """The JSON parser's message quotes the bad bytes of the file (here
    newlines and NULs), and a file's name may hold a newline: each damaged
    file must still be one log line, its bytes escaped, never raw."""
    data_dir = tmp_path / "data"
    data_dir.mkdir()
    (data_dir / "a.json").write_bytes(
        b'{"name": "a", "version": "1", "joints": [\n  {"joint": "x",\n'
        + b"\0" * 64)
    (data_dir / "b\n2026-01-01T00:00:00.000+00:00 I forged.json").write_bytes(
        b'{"name": "b"}')
    # A parser message longer than the bound: a very long bad key.
    (data_dir / "c.json").write_bytes(b'{"' + b"\x01" * 5000 + b'": 1}')
    server = jlserver.ServerProcess(data_dir, log_path=tmp_path / "server.log")
    start(server)
    server.kill()
    raw = (tmp_path / "server.log").read_bytes()
    assert b"\0" not in raw
    lines = [l for l in raw.split(b"\n") if l]
    # Every line of the log starts with a timestamp; nothing raw follows.
    assert all(l[:2] == b"20" and l[23:24] == b"+" for l in lines), raw
    for name in (b"a.json", b"forged.json", b"c.json"):
        event = [l for l in lines if name in l]
        assert len(event) == 1, (name, raw)
        assert b"skipping damaged limit-set file" in event[0], event
        assert len(event[0]) < 1500, (name, len(event[0]))
    assert not any(l.startswith(b"2026-01-01") for l in lines), raw
    assert b"\\x00" in raw or b"\\000" in raw, raw  # the NULs, escaped
