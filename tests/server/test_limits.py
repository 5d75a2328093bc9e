"""Resource limits: frames per batch, joints per set, vertices per polygon,
sets in the store, concurrent streams (each named in its error), their
defaults, and the keepalive and connection policy."""

import queue
import re
import subprocess
import threading
import time

import grpc
import pytest

import jlserver
from jlserver import IDENTITY, batch, pb, put, rpc_code


def evaluate(server, b):
    return server.constraints().Evaluate(b, timeout=30)


def test_defaults_are_documented_in_help():
    r = subprocess.run([jlserver.SERVER_BIN, "--help"], capture_output=True,
                       text=True, timeout=10)
    assert r.returncode == 0
    defaults = {
        "--max-message-mb": "64", "--max-frames-per-batch": "65536",
        "--max-joints-per-set": "256", "--max-polygon-vertices": "1024",
        "--max-limit-sets": "10000", "--max-streams": "1024",
        "--max-connection-idle-s": "1800", "--max-connection-age-s": "1800",
        "--reload-interval-s": "1",
    }
    for flag, value in defaults.items():
        # e.g. "--max-streams UINT:UINT in [1 - 1000000]=1024 (Env:..."
        pattern = re.escape(flag) + r" [^\n]*=" + re.escape(value) + r" \(Env:"
        assert re.search(pattern, r.stdout), (flag, r.stdout)


def test_frames_per_batch_default(server):
    put(server, jlserver.simple_set("f"))
    r = evaluate(server, batch(1, "f", [[IDENTITY]] * 65536))
    assert len(r.status) == 65536
    code, details = rpc_code(evaluate, server,
                             batch(2, "f", [[IDENTITY]] * 65537))
    assert code == grpc.StatusCode.INVALID_ARGUMENT
    assert "65536" in details and "--max-frames-per-batch" in details


def test_frames_per_batch_flag_in_a_stream(make_server):
    s = make_server(args=["--max-frames-per-batch", "10"])
    put(s, jlserver.simple_set("f"))
    reqs = [batch(1, "f", [[IDENTITY]] * 10), batch(2, "f", [[IDENTITY]] * 11),
            batch(3, "f", [[IDENTITY]] * 3)]
    results = list(s.constraints().Stream(iter(reqs), timeout=10))
    assert [r.seq for r in results] == [1, 2, 3]
    assert not results[0].HasField("error") and len(results[0].status) == 10
    assert results[1].error.code == grpc.StatusCode.INVALID_ARGUMENT.value[0]
    assert "--max-frames-per-batch" in results[1].error.message
    assert len(results[2].status) == 3  # the stream went on


def ring(n, polar=30.0):
    return [(polar, 360.0 * i / n) for i in range(n)]


def test_joints_and_vertices_defaults(server):
    many = jlserver.limit_set("many", [jlserver.ellipse_joint(f"j{i}", 30, 30)
                                       for i in range(256)])
    assert put(server, many).version == 1
    many.joints.append(jlserver.ellipse_joint("j256", 30, 30))
    code, details = rpc_code(put, server, many)
    assert code == grpc.StatusCode.INVALID_ARGUMENT
    assert "257" in details and "256" in details

    poly = jlserver.limit_set("poly", [jlserver.polygon_joint("p", ring(1024))])
    assert put(server, poly).version == 1
    poly = jlserver.limit_set("poly", [jlserver.polygon_joint("p", ring(1025))])
    code, details = rpc_code(put, server, poly)
    assert code == grpc.StatusCode.INVALID_ARGUMENT
    assert "1025" in details and "1024" in details
    assert get_version(server, "poly") == 1  # the valid one stays


def get_version(server, name):
    return server.limit_sets().GetLimitSet(pb.GetLimitSetRequest(name=name),
                                           timeout=10).version


def test_joints_and_vertices_flags(make_server, data_dir):
    s = make_server(args=["--max-joints-per-set", "3",
                          "--max-polygon-vertices", "8"])
    ok = jlserver.limit_set("x", [jlserver.ellipse_joint(f"j{i}", 30, 30)
                                  for i in range(3)])
    put(s, ok)
    ok.joints.append(jlserver.ellipse_joint("j3", 30, 30))
    code, details = rpc_code(put, s, ok)
    assert code == grpc.StatusCode.INVALID_ARGUMENT
    assert "--max-joints-per-set" in details
    code, details = rpc_code(put, s, jlserver.limit_set(
        "y", [jlserver.polygon_joint("elbow", ring(9))]))
    assert code == grpc.StatusCode.INVALID_ARGUMENT
    assert "--max-polygon-vertices" in details and "elbow" in details
    assert not (data_dir / "y.json").exists()


def test_sets_in_the_store(make_server, data_dir):
    s = make_server(args=["--max-limit-sets", "3"])
    for name in "abc":
        put(s, jlserver.simple_set(name))
    code, details = rpc_code(put, s, jlserver.simple_set("d"))
    assert code == grpc.StatusCode.RESOURCE_EXHAUSTED
    assert "--max-limit-sets" in details and "3" in details
    assert not (data_dir / "d.json").exists()
    assert put(s, jlserver.simple_set("a", 40)).version == 2  # replace: fine
    s.limit_sets().DeleteLimitSet(pb.DeleteLimitSetRequest(name="b"),
                                  timeout=10)
    assert put(s, jlserver.simple_set("d")).version == 1


class HeldStream:
    """A stream kept open by the test, answered batch by batch."""

    def __init__(self, server):
        self.q = queue.Queue()
        self.call = server.constraints().Stream(iter(self.q.get, None),
                                                timeout=60)

    def ask(self, seq):
        self.q.put(batch(seq, "st", [[IDENTITY]]))
        return next(self.call)

    def close(self):
        self.q.put(None)
        return list(self.call)


def test_concurrent_streams(make_server):
    s = make_server(args=["--max-streams", "2"])
    put(s, jlserver.simple_set("st"))
    held = [HeldStream(s), HeldStream(s)]
    assert [h.ask(i).seq for i, h in enumerate(held)] == [0, 1]
    third = HeldStream(s)
    third.q.put(batch(9, "st", [[IDENTITY]]))
    with pytest.raises(grpc.RpcError) as e:
        next(third.call)
    assert e.value.code() == grpc.StatusCode.RESOURCE_EXHAUSTED
    assert "--max-streams" in e.value.details()
    # Unary calls are not streams.
    assert evaluate(s, batch(5, "st", [[IDENTITY]])).seq == 5
    assert held[0].close() == []
    deadline = time.monotonic() + 10
    while True:  # the closed stream leaves once its call is done
        again = HeldStream(s)
        try:
            assert again.ask(7).seq == 7
            break
        except grpc.RpcError as err:
            assert err.code() == grpc.StatusCode.RESOURCE_EXHAUSTED
            assert time.monotonic() < deadline
            time.sleep(0.05)
    assert again.close() == [] and held[1].close() == []


def test_abusive_pings_close_the_connection(server):
    """A client that pings every 100 ms without sending data is cut off
    (GOAWAY too_many_pings): its open stream fails."""
    put(server, jlserver.simple_set("st"))
    options = [("grpc.keepalive_time_ms", 100),
               ("grpc.keepalive_timeout_ms", 5000),
               ("grpc.keepalive_permit_without_calls", 1),
               ("grpc.http2.max_pings_without_data", 0),
               ("grpc.http2.min_time_between_pings_ms", 100),
               ("grpc.http2.min_ping_interval_without_data_ms", 100)]
    with jlserver.make_channel(server.address, options=options) as channel:
        q = queue.Queue()
        call = jlserver.pb_grpc.ConstraintsStub(channel).Stream(
            iter(q.get, None), timeout=30)
        q.put(batch(1, "st", [[IDENTITY]]))
        assert next(call).seq == 1
        started = time.monotonic()
        with pytest.raises(grpc.RpcError) as e:
            next(call)  # idle: only pings flow
        assert e.value.code() == grpc.StatusCode.UNAVAILABLE
        assert "too many pings" in e.value.details().lower()
        assert time.monotonic() - started < 20
        q.put(None)


def test_polite_idle_stream_stays_open(server):
    """Without client pings (or with a few, far apart), an idle stream is not
    cut: control for the test above."""
    put(server, jlserver.simple_set("st"))
    held = HeldStream(server)
    assert held.ask(1).seq == 1
    time.sleep(3)
    assert held.ask(2).seq == 2
    assert held.close() == []


def watch_states(channel):
    states = []
    channel.subscribe(states.append, try_to_connect=False)
    return states


def test_idle_connections_are_closed(make_server):
    s = make_server(args=["--max-connection-idle-s", "1"])
    with jlserver.make_channel(s.address) as channel:
        states = watch_states(channel)
        jlserver.pb_grpc.LimitSetsStub(channel).ListLimitSets(
            pb.ListLimitSetsRequest(), timeout=10)
        ready, idle = grpc.ChannelConnectivity.READY, \
            grpc.ChannelConnectivity.IDLE
        deadline = time.monotonic() + 15
        # The callbacks come on another thread: READY, then IDLE after it.
        while ready not in states or idle not in states[states.index(ready):]:
            assert time.monotonic() < deadline, states
            time.sleep(0.1)
        # The next call reconnects.
        jlserver.pb_grpc.LimitSetsStub(channel).ListLimitSets(
            pb.ListLimitSetsRequest(), timeout=10)


def test_connection_age_does_not_cut_streams(make_server):
    s = make_server(args=["--max-connection-age-s", "1"])
    put(s, jlserver.simple_set("st"))
    held = HeldStream(s)
    for i in range(8):  # 4 s: well past the age (and its jitter)
        assert held.ask(i).seq == i
        time.sleep(0.5)
    assert held.close() == []
    # New calls go on a new connection.
    assert evaluate(s, batch(9, "st", [[IDENTITY]])).seq == 9
