"""Health, reflection, SIGTERM/SIGINT drain, flags and environment, message
limits and the log of failed calls."""

import os
import queue
import signal
import subprocess
import threading
import time

import grpc
import pytest
from google.protobuf import descriptor_pb2

import jlserver
from jlserver import (IDENTITY, NOT_SERVING, SERVING, batch, health_pb2, pb,
                      put, reflection_pb2, reflection_pb2_grpc, rpc_code)

SERVICES = ["jointlimits.v1.LimitSets", "jointlimits.v1.Constraints"]


class OpenStream:
    """A Stream call whose batches are fed one by one from the test."""

    def __init__(self, server, timeout=60):
        self._q = queue.Queue()
        self.call = server.constraints().Stream(self._requests(),
                                                timeout=timeout)

    def _requests(self):
        while True:
            item = self._q.get()
            if item is None:
                return
            yield item

    def send(self, b):
        self._q.put(b)

    def close(self):
        self._q.put(None)

    def drain(self):
        """All remaining results, and the final status code."""
        out = []
        try:
            for r in self.call:
                out.append(r)
            return out, grpc.StatusCode.OK, ""
        except grpc.RpcError as e:
            return out, e.code(), e.details()
        finally:
            self.close()


def test_health_serving(server):
    for service in [""] + SERVICES:
        r = server.health().Check(
            health_pb2.HealthCheckRequest(service=service), timeout=5)
        assert r.status == SERVING, service
    code, _ = rpc_code(server.health().Check,
                       health_pb2.HealthCheckRequest(service="no.Such"),
                       timeout=5)
    assert code == grpc.StatusCode.NOT_FOUND


def test_reflection(server):
    stub = reflection_pb2_grpc.ServerReflectionStub(server.channel())
    reqs = [reflection_pb2.ServerReflectionRequest(list_services=""),
            reflection_pb2.ServerReflectionRequest(
                file_containing_symbol="jointlimits.v1.Constraints")]
    listed, described = list(stub.ServerReflectionInfo(iter(reqs), timeout=10))
    names = {s.name for s in listed.list_services_response.service}
    assert set(SERVICES) <= names, names
    files = [descriptor_pb2.FileDescriptorProto.FromString(b) for b in
             described.file_descriptor_response.file_descriptor_proto]
    ours = [f for f in files if f.name == "jointlimits/v1/jointlimits.proto"]
    assert ours, [f.name for f in files]
    assert "FrameBatch" in {m.name for m in ours[0].message_type}
    assert {s.name for s in ours[0].service} == {"LimitSets", "Constraints"}


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_drains_streams_and_exits_zero(make_server, sig):
    # A shutdown timeout far beyond the bound below: the drain finishes the
    # batches in flight without waiting for it, however loaded the machine.
    server = make_server(args=["--shutdown-timeout-s", "60"])
    put(server, jlserver.simple_set("d"))
    stream = OpenStream(server)
    for i in range(10):
        stream.send(batch(i, "d", [[IDENTITY]] * 8))
    first = [next(stream.call) for _ in range(10)]
    # Batches in flight when the signal arrives.
    for i in range(10, 400):
        stream.send(batch(i, "d", [[IDENTITY]] * 8))
    time.sleep(0.05)
    started = time.monotonic()
    server.proc.send_signal(sig)
    rest, code, details = stream.drain()
    assert server.proc.wait(15) == 0
    elapsed = time.monotonic() - started
    seqs = [r.seq for r in first + rest]
    # Every batch the server read was answered, in order, without gaps.
    assert seqs == list(range(len(seqs)))
    assert all(not r.HasField("error") for r in first + rest)
    assert code in (grpc.StatusCode.OK, grpc.StatusCode.UNAVAILABLE), code
    if code == grpc.StatusCode.UNAVAILABLE and len(seqs) < 400:
        assert "shutting down" in details or details
    assert elapsed < 30, elapsed
    assert "draining" in server.log() and "stopped" in server.log()


def test_health_goes_not_serving_on_drain(make_server):
    # gRPC's built-in health service ends Watch calls only when the shutdown
    # deadline cancels them: keep that short here.
    server = make_server(args=["--shutdown-timeout-s", "1"])
    watch = server.health().Watch(health_pb2.HealthCheckRequest(service=""),
                                  timeout=30)
    assert next(watch).status == SERVING
    started = time.monotonic()
    server.proc.send_signal(signal.SIGTERM)
    statuses = []
    try:
        for r in watch:
            statuses.append(r.status)
    except grpc.RpcError:
        pass
    assert NOT_SERVING in statuses, statuses
    assert server.proc.wait(15) == 0
    assert time.monotonic() - started < 1 + 3 * jlserver.TIMEOUT_SCALE


def test_idle_stream_does_not_hold_up_shutdown(make_server):
    server = make_server(args=["--shutdown-timeout-s", "60"])
    put(server, jlserver.simple_set("idle"))
    stream = OpenStream(server)
    stream.send(batch(1, "idle", [[IDENTITY]]))
    assert next(stream.call).seq == 1
    started = time.monotonic()
    server.proc.send_signal(signal.SIGTERM)
    rest, code, details = stream.drain()
    assert rest == []
    assert code == grpc.StatusCode.UNAVAILABLE
    assert "shutting down" in details
    assert server.proc.wait(30) == 0
    assert time.monotonic() - started < 30  # not the 60 s timeout


def test_stuck_client_is_cut_off_within_the_shutdown_timeout(make_server):
    s = make_server(args=["--shutdown-timeout-s", "1"])
    put(s, jlserver.simple_set("big"))
    stream = OpenStream(s)
    big = batch(0, "big", [[IDENTITY]] * 50000, clamp=True, report_excess=True)
    for i in range(60):  # ~75 MB of results the client never reads
        big.seq = i
        stream.send(big)
    time.sleep(0.5)
    started = time.monotonic()
    s.proc.send_signal(signal.SIGTERM)
    assert s.proc.wait(15) == 0
    assert time.monotonic() - started < 1 + 3 * jlserver.TIMEOUT_SCALE
    stream.close()


def test_environment_variables(tmp_path):
    seed = tmp_path / "seed"
    seed.mkdir()
    (seed / "env_seed.json").write_text(
        '{"joints": [{"joint": "j", "ellipse": '
        '{"halfAngleXDeg": 20, "halfAngleYDeg": 20}}]}')
    data = tmp_path / "envdata"
    env = dict(os.environ,
               JOINTLIMITS_DATA_DIR=str(data),
               JOINTLIMITS_SEED_DIR=str(seed),
               JOINTLIMITS_LOG_LEVEL="debug",
               JOINTLIMITS_MAX_MESSAGE_MB="1")
    s = jlserver.ServerProcess(data, env=env, use_flags=False,
                               log_path=tmp_path / "env.log")
    with s:
        got = s.limit_sets().GetLimitSet(pb.GetLimitSetRequest(name="env_seed"),
                                         timeout=5)
        assert got.version == 1
        assert (data / "env_seed.json").is_file()
        # 1 MiB request limit from the environment.
        code, _ = rpc_code(s.constraints().Evaluate,
                           batch(1, "env_seed", [[IDENTITY]] * 100000),
                           timeout=10)
        assert code == grpc.StatusCode.RESOURCE_EXHAUSTED
        assert " D " in s.log()  # debug lines


def test_flags_override_environment(make_server, tmp_path):
    env = dict(os.environ, JOINTLIMITS_DATA_DIR=str(tmp_path / "from-env"))
    s = make_server(tmp_path / "from-flag", env=env)
    put(s, jlserver.simple_set("here"))
    assert (tmp_path / "from-flag" / "here.json").is_file()
    assert not (tmp_path / "from-env").exists()


def test_max_message_mb(make_server):
    s = make_server(args=["--max-message-mb", "1"])
    put(s, jlserver.simple_set("m"))
    code, _ = rpc_code(s.constraints().Evaluate,
                       batch(1, "m", [[IDENTITY]] * 100000), timeout=10)
    assert code == grpc.StatusCode.RESOURCE_EXHAUSTED
    # Just under the limit works, and its larger response goes out.
    r = s.constraints().Evaluate(
        batch(2, "m", [[IDENTITY]] * 60000, clamp=True, report_excess=True),
        timeout=10)
    assert len(r.rotations) == 240000


@pytest.mark.parametrize("args,code", [
    (["--help"], 0), (["--version"], 0), (["--bogus"], 2),
    (["--max-message-mb", "0"], 2), (["--log-level", "loud"], 2),
    (["--listen"], 2)])
def test_command_line(args, code):
    r = subprocess.run([jlserver.SERVER_BIN] + args, capture_output=True,
                       timeout=10)
    assert r.returncode == code, r


# Highway's x86 targets, best first, and the one each --simd cap stops at.
SIMD_ORDER = ["AVX3_DL", "AVX3", "AVX2", "SSE4", "SSSE3", "EMU128", "SCALAR"]
SIMD_CAP_STOP = {"avx512": "AVX3", "avx3": "AVX3", "avx2": "AVX2",
                 "sse4": "SSE4", "ssse3": "SSSE3", "scalar": "EMU128"}


def simd_line(server):
    """(target, cap, available) from the start-up line "SIMD: evaluating
    with T (--simd C; available: A B ...)"."""
    line = next(l for l in server.started_log().splitlines() if " SIMD: " in l)
    words = line.replace("(", " ").replace(")", " ").replace(";", " ").split()
    return (words[words.index("with") + 1], words[words.index("--simd") + 1],
            words[words.index("available:") + 1:])


@pytest.mark.parametrize("args, env, cap", [
    ([], {}, "best"), (["--simd", "avx2"], {}, "avx2"),
    (["--simd", "SSE4"], {}, "sse4"), (["--simd", "scalar"], {}, "scalar"),
    ([], {"JOINTLIMITS_SIMD": "ssse3"}, "ssse3"),
    (["--simd", "avx2"], {"JOINTLIMITS_SIMD": "scalar"}, "avx2")])
def test_simd_cap_is_honoured_and_logged(make_server, args, env, cap):
    base = {k: v for k, v in os.environ.items() if k != "JOINTLIMITS_SIMD"}
    s = make_server(args=args, env=dict(base, **env))
    target, logged_cap, available = simd_line(s)
    assert logged_cap == cap
    assert available and all(t in SIMD_ORDER for t in available), available
    assert target in available
    if cap == "best":
        assert target == available[0]
    else:  # the best available target not above the cap, else the portable one
        stop = SIMD_ORDER.index(SIMD_CAP_STOP[cap])
        allowed = [t for t in available if SIMD_ORDER.index(t) >= stop]
        assert target == (allowed[0] if allowed else available[-1])
        if cap == "scalar":
            assert target in ("EMU128", "SCALAR")
    # And evaluates: 90 deg about x takes +z to -y, 10 deg beyond the 80 deg
    # half angle toward y of a 40 x 80 ellipse.
    put(s, jlserver.limit_set("simd", [jlserver.ellipse_joint("j", 40, 80)]))
    h = 0.5 ** 0.5
    r = s.constraints().Evaluate(batch(1, "simd", [[(h, 0, 0, h)], [IDENTITY]],
                                       report_excess=True), timeout=10)
    assert list(r.status) == [1, 0]
    assert r.swing_excess_deg[0] == pytest.approx(10, abs=1e-4)


def test_simd_cap_of_the_run_reaches_the_servers(server):
    """A run capped by JOINTLIMITS_SIMD (make test-simd) runs its servers
    capped: the one every test starts logs the run's cap."""
    target, cap, available = simd_line(server)
    assert cap == os.environ.get("JOINTLIMITS_SIMD", "best").lower()


@pytest.mark.parametrize("args, env, bad", [
    (["--simd", "avx9"], {}, "avx9"), (["--simd", ""], {}, ""),
    ([], {"JOINTLIMITS_SIMD": "AVX-2"}, "AVX-2")])
def test_simd_flag_rejects_unknown_targets(tmp_path, args, env, bad):
    r = subprocess.run([jlserver.SERVER_BIN, "--data-dir", str(tmp_path)] + args,
                       env=dict(os.environ, **env), capture_output=True,
                       text=True, timeout=10)
    assert r.returncode == 2, r
    assert f'--simd: unknown SIMD target "{bad}"' in r.stderr, r.stderr
    assert "JOINTLIMITS_SIMD" in r.stderr
    assert "best, avx512, avx3, avx2, sse4, ssse3, scalar" in r.stderr


def test_busy_port_fails_to_start(server, tmp_path):
    r = subprocess.run([jlserver.SERVER_BIN, "--listen", server.address,
                        "--data-dir", str(tmp_path / "other")],
                       capture_output=True, text=True, timeout=20)
    assert r.returncode == 1
    assert "cannot listen" in r.stderr


def test_failed_calls_are_logged(server):
    code, _ = rpc_code(server.limit_sets().GetLimitSet,
                       pb.GetLimitSetRequest(name="nope"), timeout=5)
    assert code == grpc.StatusCode.NOT_FOUND
    bad = jlserver.limit_set("badset", [jlserver.ellipse_joint("kneecap", 0, 9)])
    assert rpc_code(put, server, bad)[0] == grpc.StatusCode.INVALID_ARGUMENT
    results = list(server.constraints().Stream(
        iter([batch(41, "ghost", [[IDENTITY]])]), timeout=10))
    assert results[0].error.code == grpc.StatusCode.NOT_FOUND.value[0]
    server.stop()
    lines = server.log().splitlines()

    def line_with(*words):
        found = [l for l in lines if all(w in l for w in words)]
        assert found, (words, lines)
        return found[0]

    line_with("call failed", "method=/jointlimits.v1.LimitSets/GetLimitSet",
              "peer=ipv4:127.0.0.1:", 'set="nope"', "status=NOT_FOUND")
    line_with("call failed", "method=/jointlimits.v1.LimitSets/PutLimitSet",
              "peer=ipv4:127.0.0.1:", 'set="badset"',
              "status=INVALID_ARGUMENT", "kneecap")
    line_with("batch rejected", "method=/jointlimits.v1.Constraints/Stream",
              'set="ghost"', "seq=41", "status=NOT_FOUND")
