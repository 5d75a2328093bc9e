"""Bearer tokens (--tokens): scopes per method, UNAUTHENTICATED and
PERMISSION_DENIED, health and reflection open, reloading the file (an open
stream whose token is revoked ends), and tokens never in the log."""

import os
import queue
import subprocess
import time

import grpc
import pytest

import jlserver
from jlserver import (IDENTITY, SERVING, batch, health_pb2, pb, put,
                      reflection_pb2, reflection_pb2_grpc, rpc_code)

READ = "read-token-R0123456789abcdef"
ADMIN = "admin-token-A0123456789abcdef"
LATER = "later-token-L0123456789abcdef"
UNKNOWN = "unknown-token-U0123456789abcdef"
ALL_TOKENS = [READ, ADMIN, LATER, UNKNOWN]


def write_tokens(path, text):
    """Replaces the file atomically (a new inode), as a Secret update does."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.chmod(0o600)
    os.replace(tmp, path)


@pytest.fixture
def tokens_file(tmp_path):
    path = tmp_path / "tokens"
    write_tokens(path, f"# test tokens\nreader read {READ}\n"
                       f"ops admin {ADMIN}\n")
    return path


@pytest.fixture
def authed(make_server, tokens_file):
    """A server with tokens; its own channel sends the admin token."""
    s = make_server(args=["--tokens", str(tokens_file),
                          "--reload-interval-s", "0.2"], token=ADMIN)
    put(s, jlserver.simple_set("s"))
    return s


def calls(channel):
    """Every method, as (name, scope needed, fn raising on failure)."""
    sets = jlserver.pb_grpc.LimitSetsStub(channel)
    cons = jlserver.pb_grpc.ConstraintsStub(channel)
    one = batch(1, "s", [[IDENTITY]])

    def stream():
        results = list(cons.Stream(iter([one, one]), timeout=10))
        assert len(results) == 2 and not results[0].HasField("error")

    return [
        ("Evaluate", "read", lambda: cons.Evaluate(one, timeout=10)),
        ("Stream", "read", stream),
        ("GetLimitSet", "read",
         lambda: sets.GetLimitSet(pb.GetLimitSetRequest(name="s"), timeout=10)),
        ("ListLimitSets", "read",
         lambda: sets.ListLimitSets(pb.ListLimitSetsRequest(), timeout=10)),
        ("PutLimitSet", "admin",
         lambda: sets.PutLimitSet(pb.PutLimitSetRequest(
             limit_set=jlserver.simple_set("s")), timeout=10)),
        ("DeleteLimitSet", "admin",
         lambda: sets.DeleteLimitSet(pb.DeleteLimitSetRequest(name="gone"),
                                     timeout=10)),
    ]


def test_without_a_token_every_method_is_unauthenticated(authed):
    with jlserver.make_channel(authed.address) as channel:
        for name, _, fn in calls(channel):
            code, details = rpc_code(fn)
            assert code == grpc.StatusCode.UNAUTHENTICATED, name
            assert "authorization: Bearer" in details, details


@pytest.mark.parametrize("header", [
    f"Bearer {UNKNOWN}", f"Basic {READ}", READ, "Bearer", "Bearer ",
    f"Bearer {READ}x", f"Bearer {READ[:-1]}", f"Bearer {ADMIN.upper()}"])
def test_bad_tokens_are_unauthenticated(authed, header):
    with jlserver.make_channel(authed.address) as channel:
        stub = jlserver.pb_grpc.ConstraintsStub(channel)
        code, _ = rpc_code(stub.Evaluate, batch(1, "s", [[IDENTITY]]),
                           metadata=[("authorization", header)], timeout=10)
        assert code == grpc.StatusCode.UNAUTHENTICATED, header


def test_two_authorization_entries_are_unauthenticated(authed):
    with jlserver.make_channel(authed.address) as channel:
        stub = jlserver.pb_grpc.ConstraintsStub(channel)
        code, details = rpc_code(
            stub.Evaluate, batch(1, "s", [[IDENTITY]]),
            metadata=[("authorization", f"Bearer {ADMIN}"),
                      ("authorization", f"Bearer {READ}")], timeout=10)
        assert code == grpc.StatusCode.UNAUTHENTICATED
        assert "more than once" in details


def test_read_scope_reads_but_cannot_write(authed):
    with jlserver.make_channel(authed.address, token=READ) as channel:
        for name, scope, fn in calls(channel):
            if scope == "read":
                fn()
            else:
                code, details = rpc_code(fn)
                assert code == grpc.StatusCode.PERMISSION_DENIED, name
                assert name in details and "admin" in details, details
    # Nothing was written.
    assert authed.limit_sets().GetLimitSet(
        pb.GetLimitSetRequest(name="s"), timeout=10).version == 1


def test_admin_scope_does_everything(authed):
    with jlserver.make_channel(authed.address, token=ADMIN) as channel:
        for name, _, fn in calls(channel):
            if name == "DeleteLimitSet":
                assert rpc_code(fn)[0] == grpc.StatusCode.NOT_FOUND  # authorized
            else:
                fn()
    # The scheme is case-insensitive.
    with jlserver.make_channel(authed.address) as channel:
        jlserver.pb_grpc.LimitSetsStub(channel).ListLimitSets(
            pb.ListLimitSetsRequest(), metadata=[("authorization",
                                                  f"bearer {ADMIN}")],
            timeout=10)


def test_health_and_reflection_need_no_token(authed):
    with jlserver.make_channel(authed.address) as channel:
        r = jlserver.health_pb2_grpc.HealthStub(channel).Check(
            health_pb2.HealthCheckRequest(service="jointlimits.v1.Constraints"),
            timeout=5)
        assert r.status == SERVING
        stub = reflection_pb2_grpc.ServerReflectionStub(channel)
        (listed,) = list(stub.ServerReflectionInfo(iter([
            reflection_pb2.ServerReflectionRequest(list_services="")]),
            timeout=10))
        names = {x.name for x in listed.list_services_response.service}
        assert "jointlimits.v1.Constraints" in names


def test_stream_without_token_ends_at_once(authed):
    with jlserver.make_channel(authed.address, token=UNKNOWN) as channel:
        call = jlserver.pb_grpc.ConstraintsStub(channel).Stream(
            iter([batch(i, "s", [[IDENTITY]]) for i in range(3)]), timeout=10)
        got = []
        with pytest.raises(grpc.RpcError) as e:
            for r in call:
                got.append(r)
        assert e.value.code() == grpc.StatusCode.UNAUTHENTICATED
        assert got == []


class OpenStream:
    def __init__(self, stub, **kwargs):
        self.q = queue.Queue()
        self.call = stub.Stream(iter(self.q.get, None), **kwargs)

    def ask(self, b):
        self.q.put(b)
        return next(self.call)


def wait_for(predicate, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


def evaluate_code(address, token):
    with jlserver.make_channel(address, token=token) as channel:
        try:
            jlserver.pb_grpc.ConstraintsStub(channel).Evaluate(
                batch(1, "s", [[IDENTITY]]), timeout=10)
            return grpc.StatusCode.OK
        except grpc.RpcError as e:
            return e.code()


def test_token_file_reload(authed, tokens_file):
    with jlserver.make_channel(authed.address, token=READ) as channel:
        stream = OpenStream(jlserver.pb_grpc.ConstraintsStub(channel),
                            timeout=60)
        assert stream.ask(batch(1, "s", [[IDENTITY]])).seq == 1
        assert evaluate_code(authed.address, LATER) == \
            grpc.StatusCode.UNAUTHENTICATED

        # A new token, and READ revoked.
        write_tokens(tokens_file, f"ops admin {ADMIN}\nlater read {LATER}\n")
        wait_for(lambda: evaluate_code(authed.address, LATER)
                 == grpc.StatusCode.OK)
        assert evaluate_code(authed.address, READ) == \
            grpc.StatusCode.UNAUTHENTICATED
        # The open stream's token is checked again before its next batch.
        stream.q.put(batch(2, "s", [[IDENTITY]]))
        with pytest.raises(grpc.RpcError) as e:
            next(stream.call)
        assert e.value.code() == grpc.StatusCode.UNAUTHENTICATED
        stream.q.put(None)

    # A broken file is logged by line and changes nothing.
    write_tokens(tokens_file, f"ops admin {ADMIN}\nlater {LATER} read\n")
    wait_for(lambda: "token file line 2" in authed.log())
    assert evaluate_code(authed.address, LATER) == grpc.StatusCode.OK
    # Nor does a missing one.
    tokens_file.unlink()
    wait_for(lambda: "cannot stat" in authed.log())
    assert evaluate_code(authed.address, ADMIN) == grpc.StatusCode.OK
    # An empty file: nobody is let in.
    write_tokens(tokens_file, "# nobody\n")
    wait_for(lambda: evaluate_code(authed.address, ADMIN)
             == grpc.StatusCode.UNAUTHENTICATED)


def test_streams_with_valid_tokens_survive_a_reload(authed, tokens_file):
    with jlserver.make_channel(authed.address, token=READ) as channel:
        stream = OpenStream(jlserver.pb_grpc.ConstraintsStub(channel),
                            timeout=60)
        assert stream.ask(batch(1, "s", [[IDENTITY]])).seq == 1
        write_tokens(tokens_file, f"reader read {READ}\nlater read {LATER}\n")
        wait_for(lambda: "tokens: reloaded" in authed.log())
        assert stream.ask(batch(2, "s", [[IDENTITY]])).seq == 2
        stream.q.put(None)
        assert list(stream.call) == []


def test_tokens_never_reach_the_log(authed, tokens_file):
    with jlserver.make_channel(authed.address) as channel:
        stub = jlserver.pb_grpc.ConstraintsStub(channel)
        for token in ALL_TOKENS:
            try:
                stub.Evaluate(batch(1, "s", [[IDENTITY]]), timeout=10,
                              metadata=[("authorization", f"Bearer {token}")])
            except grpc.RpcError:
                pass
    # A token in the wrong column of a broken file.
    write_tokens(tokens_file, f"ops {LATER} admin\n")
    wait_for(lambda: "token file line 1" in authed.log())
    authed.stop()
    log = authed.log()
    assert "call failed" in log and "UNAUTHENTICATED" in log  # logged calls
    for token in ALL_TOKENS:
        assert token not in log
        assert token[:16] not in log


def test_without_tokens_the_server_says_so(server):
    assert "authentication: none (no --tokens)" in server.log()
    assert "UNAUTHENTICATED" not in server.log()


@pytest.mark.parametrize("content,words", [
    (None, ["cannot open"]),
    ("a read short\n", ["line 1", "16 to 1024"]),
    (f"a read {READ}\nb write {ADMIN}\n", ["line 2", "read or admin"]),
    (f"a read {READ}\na admin {ADMIN}\n", ["line 2", "twice"]),
    (f"a read {READ}\nb admin {READ}\n", ["line 2", "also the token"]),
])
def test_bad_token_file_stops_the_start(tmp_path, content, words):
    path = tmp_path / "tokens"
    if content is not None:
        path.write_text(content)
    r = subprocess.run([jlserver.SERVER_BIN, "--listen",
                        f"127.0.0.1:{jlserver.free_port()}", "--data-dir",
                        str(tmp_path / "d"), "--tokens", str(path)],
                       capture_output=True, text=True, timeout=20)
    assert r.returncode == 1, r
    for w in words:
        assert w in r.stderr, r.stderr
    for token in (READ, ADMIN):
        assert token not in r.stderr


def test_world_readable_token_file_is_warned_about(make_server, tmp_path):
    path = tmp_path / "tokens"
    path.write_text(f"ops admin {ADMIN}\n")
    path.chmod(0o644)
    s = make_server(args=["--tokens", str(path)])
    assert "readable by every user" in s.log()


def test_tokens_from_the_environment(tmp_path, tokens_file):
    env = dict(os.environ, JOINTLIMITS_TOKENS=str(tokens_file))
    s = jlserver.ServerProcess(tmp_path / "d", env=env, token=READ,
                               log_path=tmp_path / "env.log")
    with s:
        s.limit_sets().ListLimitSets(pb.ListLimitSetsRequest(), timeout=10)
        assert rpc_code(put, s, jlserver.simple_set("x"))[0] == \
            grpc.StatusCode.PERMISSION_DENIED


def test_writes_are_logged_with_the_token_name(authed):
    authed.limit_sets().DeleteLimitSet(pb.DeleteLimitSetRequest(name="s"),
                                       timeout=10)
    log = authed.log()
    assert ('write: method=/jointlimits.v1.LimitSets/PutLimitSet peer=ipv4:'
            in log)
    put_line = [l for l in log.splitlines()
                if "write: method=/jointlimits.v1.LimitSets/PutLimitSet" in l]
    assert 'set="s" version=1 principal=ops' in put_line[0]
    assert any("DeleteLimitSet" in l and 'set="s" version=1 principal=ops' in l
               for l in log.splitlines() if "write:" in l)


def test_oversized_authorization_is_refused(authed):
    """gRPC's 8 KiB limit on request metadata holds: a huge header is
    RESOURCE_EXHAUSTED before it reaches the token check."""
    with jlserver.make_channel(authed.address) as channel:
        stub = jlserver.pb_grpc.LimitSetsStub(channel)
        code, _ = rpc_code(stub.ListLimitSets, pb.ListLimitSetsRequest(),
                           metadata=[("authorization", "Bearer " + "x" * 20000)],
                           timeout=10)
        assert code == grpc.StatusCode.RESOURCE_EXHAUSTED
    # (The server may close that connection: a fresh one for the rest.)
    with jlserver.make_channel(authed.address) as channel:
        stub = jlserver.pb_grpc.LimitSetsStub(channel)
        code, _ = rpc_code(stub.ListLimitSets, pb.ListLimitSetsRequest(),
                           metadata=[("authorization", "Bearer " + "x" * 2000)],
                           timeout=10)
        assert code == grpc.StatusCode.UNAUTHENTICATED
    assert authed.health_status() == SERVING


def test_a_fifo_as_token_file_does_not_hang_the_start(tmp_path):
    path = tmp_path / "tokens"
    os.mkfifo(path)
    r = subprocess.run([jlserver.SERVER_BIN, "--listen",
                        f"127.0.0.1:{jlserver.free_port()}", "--data-dir",
                        str(tmp_path / "d"), "--tokens", str(path)],
                       capture_output=True, text=True, timeout=20)
    assert r.returncode == 1, r
    assert "not a regular file" in r.stderr
