"""grpc.health.v1 tells the truth: NOT_SERVING from the moment the port
opens until the limit sets are loaded, and a Watch call never holds up the
server's shutdown."""

import json
import signal
import socket
import threading
import time

import grpc

import jlserver
from jlserver import NOT_SERVING, SERVING, health_pb2, health_pb2_grpc


def test_not_serving_until_the_store_is_loaded(tmp_path):
    # A store big enough that loading it takes a while: the health answers
    # while it loads must all be NOT_SERVING.
    data = tmp_path / "data"
    data.mkdir()
    example = json.loads((jlserver.EXAMPLES_DIR / "human_skeleton.json")
                         .read_text())
    example.pop("name", None)
    text = json.dumps(example)
    for i in range(1500):
        (data / f"set{i:04d}.json").write_text(text)
    s = jlserver.ServerProcess(data, log_path=tmp_path / "server.log")
    s.start(expect_serving=False)
    try:
        seen = []
        host, port = s.address.rsplit(":", 1)
        deadline = time.monotonic() + 60
        # The port opens before the sets load; wait for it (a channel that
        # failed to connect would back off for a second and miss the load).
        while True:
            assert s.proc.poll() is None, s.log()
            assert time.monotonic() < deadline
            try:
                socket.create_connection((host, int(port)), timeout=1).close()
                break
            except OSError:
                time.sleep(0.002)
        with jlserver.make_channel(s.address) as channel:
            stub = health_pb2_grpc.HealthStub(channel)
            while time.monotonic() < deadline:
                assert s.proc.poll() is None, s.log()
                try:
                    status = stub.Check(health_pb2.HealthCheckRequest(),
                                        timeout=2).status
                except grpc.RpcError:
                    time.sleep(0.002)
                    continue  # not listening yet
                # The server logs "serving" before it says SERVING.
                if status == SERVING:
                    assert " I serving 1500 limit sets" in s.started_log()
                    break
                seen.append(status)
        assert seen, "never saw the server before it had loaded: " + s.log()
        assert set(seen) == {NOT_SERVING}, seen
        assert status == SERVING
    finally:
        s.kill()


def test_watch_does_not_hold_up_shutdown(make_server):
    # A long shutdown timeout: the Watch must end by itself, not be cut off.
    server = make_server(args=["--shutdown-timeout-s", "60"])
    watch = server.health().Watch(health_pb2.HealthCheckRequest(service=""),
                                  timeout=60)
    assert next(watch).status == SERVING
    other = server.health().Watch(
        health_pb2.HealthCheckRequest(service="jointlimits.v1.Constraints"),
        timeout=60)
    assert next(other).status == SERVING
    statuses, ended = [], threading.Event()

    def read():
        try:
            for r in watch:
                statuses.append(r.status)
        except grpc.RpcError as e:
            statuses.append(e.code())
        ended.set()

    reader = threading.Thread(target=read)
    reader.start()
    started = time.monotonic()
    server.proc.send_signal(signal.SIGTERM)
    assert server.proc.wait(30) == 0
    elapsed = time.monotonic() - started
    assert ended.wait(10)
    reader.join()
    assert statuses == [NOT_SERVING], statuses  # then the call ended with OK
    assert [r.status for r in other] == [NOT_SERVING]
    assert elapsed < 10, elapsed


def test_watch_of_an_unknown_service(server):
    watch = server.health().Watch(
        health_pb2.HealthCheckRequest(service="no.Such"), timeout=10)
    assert next(watch).status == \
        health_pb2.HealthCheckResponse.SERVICE_UNKNOWN
    watch.cancel()
