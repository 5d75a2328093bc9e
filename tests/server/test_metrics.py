"""The Prometheus endpoint (--metrics-listen): counters that equal the
traffic sent, bounded labels, the flag's error and off cases."""

import os
import queue
import re
import socket
import subprocess
import time

import grpc
import numpy as np
import pytest

import jlserver
from jlserver import (IDENTITY, batch, parse_metrics, pb, put, rpc_code,
                      sample, status_bytes)

EVALUATE = dict(grpc_type="unary", grpc_service="jointlimits.v1.Constraints",
                grpc_method="Evaluate")
STREAM = dict(grpc_type="bidi_stream", grpc_service="jointlimits.v1.Constraints",
              grpc_method="Stream")
PUT = dict(grpc_type="unary", grpc_service="jointlimits.v1.LimitSets",
           grpc_method="PutLimitSet")

# Joints of simple_set: swing within 30 degrees, twist within +-45.
INSIDE = IDENTITY
SWING_OUT = jlserver.swing_twist_quat(0, 60)            # swing only
TWIST_OUT = jlserver.swing_twist_quat(0, 0, 90)         # twist only
BOTH_OUT = jlserver.swing_twist_quat(90, 50, -100)      # swing and twist


def frames(*rows):
    return np.array(rows, dtype=np.float64)


def scrape(server):
    return parse_metrics(server.metrics_text())


def test_counters_equal_the_traffic(make_server):
    s = make_server(metrics=True)
    put(s, jlserver.simple_set("m", joints=2))
    bad = jlserver.limit_set("bad", [jlserver.ellipse_joint("k", 0, 9)])
    assert rpc_code(put, s, bad)[0] == grpc.StatusCode.INVALID_ARGUMENT

    evaluate = [
        frames([INSIDE, INSIDE], [SWING_OUT, INSIDE], [TWIST_OUT, BOTH_OUT]),
        frames([BOTH_OUT, BOTH_OUT]),
        frames([INSIDE, INSIDE]),
    ]
    statuses = []
    for i, rot in enumerate(evaluate):
        r = s.constraints().Evaluate(batch(i, "m", rot, clamp=True), timeout=10)
        statuses.append(status_bytes(r))
    code, _ = rpc_code(s.constraints().Evaluate, batch(9, "ghost", [[INSIDE]]),
                       timeout=10)
    assert code == grpc.StatusCode.NOT_FOUND

    stream_batches = [batch(i, "m", frames([SWING_OUT, TWIST_OUT]) if i % 2
                            else frames([INSIDE, INSIDE], [INSIDE, SWING_OUT]))
                      for i in range(4)]
    wrong_length = batch(4, "m", [[INSIDE]])        # 1 joint for a 2-joint set
    unknown = batch(5, "nobody", [[INSIDE]])
    results = list(s.constraints().Stream(
        iter(stream_batches + [wrong_length, unknown]), timeout=20))
    assert [r.HasField("error") for r in results] == [False] * 4 + [True] * 2
    statuses += [status_bytes(r) for r in results[:4]]

    all_status = np.concatenate(statuses)
    want_frames = sum(len(b) for b in evaluate) + 6
    want_swing = int(np.count_nonzero(all_status & jlserver.SWING_OUTSIDE))
    want_twist = int(np.count_nonzero(all_status & jlserver.TWIST_OUTSIDE))
    # The rotations above were chosen so: known before the server answered.
    assert (want_swing, want_twist) == (8, 6)

    m = scrape(s)
    assert sample(m, "jointlimits_frames_evaluated_total",
                  limit_set="m") == want_frames
    assert sample(m, "jointlimits_rotations_evaluated_total",
                  limit_set="m") == 2 * want_frames
    assert sample(m, "jointlimits_rotations_outside_total", limit_set="m",
                  kind="swing") == want_swing
    assert sample(m, "jointlimits_rotations_outside_total", limit_set="m",
                  kind="twist") == want_twist
    assert sample(m, "jointlimits_batch_errors_total", limit_set="m",
                  code="InvalidArgument") == 1
    # Names of sets not held never become labels.
    assert sample(m, "jointlimits_batch_errors_total", limit_set="",
                  code="NotFound") == 2
    assert not any("ghost" in str(k) or "nobody" in str(k) for k in m)
    assert sample(m, "jointlimits_kernel_seconds_count") == 7
    assert sample(m, "jointlimits_store_writes_total", op="put",
                  result="ok") == 1
    assert sample(m, "jointlimits_store_writes_total", op="put",
                  result="InvalidArgument") == 1
    assert sample(m, "jointlimits_limit_sets") == 1
    assert sample(m, "jointlimits_streams_open") == 0

    assert sample(m, "grpc_server_started_total", **EVALUATE) == 4
    assert sample(m, "grpc_server_handled_total", grpc_code="OK",
                  **EVALUATE) == 3
    assert sample(m, "grpc_server_handled_total", grpc_code="NotFound",
                  **EVALUATE) == 1
    assert sample(m, "grpc_server_msg_received_total", **EVALUATE) == 4
    assert sample(m, "grpc_server_msg_sent_total", **EVALUATE) == 3
    assert sample(m, "grpc_server_handling_seconds_count", **EVALUATE) == 4
    assert sample(m, "grpc_server_started_total", **STREAM) == 1
    assert sample(m, "grpc_server_handled_total", grpc_code="OK", **STREAM) == 1
    assert sample(m, "grpc_server_msg_received_total", **STREAM) == 6
    assert sample(m, "grpc_server_msg_sent_total", **STREAM) == 6
    assert sample(m, "grpc_server_handled_total", grpc_code="OK", **PUT) == 1
    assert sample(m, "grpc_server_handled_total", grpc_code="InvalidArgument",
                  **PUT) == 1
    # Every code of every method exists from the start, at 0.
    assert sample(m, "grpc_server_handled_total", grpc_code="DataLoss",
                  **STREAM) == 0

    info = [k for k in m if k[0] == "jointlimits_build_info"]
    assert len(info) == 1 and m[info[0]] == 1
    labels = dict(info[0][1])
    assert labels["version"] == "0.1.0" and labels["simd_target"], labels
    assert sample(m, "process_resident_memory_bytes") > 1 << 20
    assert sample(m, "process_cpu_seconds_total") > 0
    assert sample(m, "process_open_fds") > 0


def test_streams_open_gauge(make_server):
    s = make_server(metrics=True)
    put(s, jlserver.simple_set("g"))
    q = queue.Queue()

    def requests():  # blocks until told: the stream stays open
        while (item := q.get()) is not None:
            yield item

    call = s.constraints().Stream(requests(), timeout=20)
    q.put(batch(1, "g", [[INSIDE]]))
    assert next(call).seq == 1
    assert sample(scrape(s), "jointlimits_streams_open") == 1
    q.put(None)
    assert list(call) == []
    deadline = time.monotonic() + 10
    while sample(scrape(s), "jointlimits_streams_open") != 0:
        assert time.monotonic() < deadline
        time.sleep(0.05)


def test_per_joint_only_with_the_flag(make_server, tmp_path):
    rot = frames([SWING_OUT, INSIDE], [SWING_OUT, TWIST_OUT])
    plain = make_server(tmp_path / "plain", metrics=True)
    put(plain, jlserver.simple_set("pj", joints=2))
    plain.constraints().Evaluate(batch(1, "pj", rot), timeout=10)
    assert not [k for k in scrape(plain)
                if k[0] == "jointlimits_joint_rotations_outside_total"]

    s = make_server(tmp_path / "joints", metrics=True,
                    args=["--metrics-per-joint"])
    put(s, jlserver.simple_set("pj", joints=2))
    s.constraints().Evaluate(batch(1, "pj", rot), timeout=10)
    m = scrape(s)
    name = "jointlimits_joint_rotations_outside_total"
    assert sample(m, name, limit_set="pj", joint="j0", kind="swing") == 2
    assert sample(m, name, limit_set="pj", joint="j0", kind="twist") == 0
    assert sample(m, name, limit_set="pj", joint="j1", kind="swing") == 0
    assert sample(m, name, limit_set="pj", joint="j1", kind="twist") == 1


def test_port_in_use_is_a_clear_error(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        grpc_address = f"127.0.0.1:{jlserver.free_port()}"
        r = subprocess.run(
            [jlserver.SERVER_BIN, "--listen", grpc_address, "--data-dir",
             str(tmp_path / "d"), "--metrics-listen", f"127.0.0.1:{port}"],
            capture_output=True, text=True, timeout=30)
    assert r.returncode == 1, r
    assert f"cannot serve metrics on 127.0.0.1:{port} (--metrics-listen)" \
        in r.stderr, r.stderr
    assert "listening on" not in r.stderr  # failed before taking the gRPC port


def test_off_serves_nothing(server):
    assert "metrics: off" in server.log()


def test_environment_variable(tmp_path):
    env = dict(os.environ, JOINTLIMITS_DATA_DIR=str(tmp_path / "d"))
    s = jlserver.ServerProcess(tmp_path / "d", use_flags=False, metrics=True,
                               env=env, log_path=tmp_path / "env.log")
    with s:
        assert "jointlimits_build_info" in s.metrics_text()


def test_read_only_reloads(make_server, tmp_path):
    d = tmp_path / "ro"
    d.mkdir()
    (d / "a.json").write_text(
        '{"joints": [{"joint": "j", "ellipse": '
        '{"halfAngleXDeg": 20, "halfAngleYDeg": 20}}]}')
    s = make_server(tmp_path / "unused", metrics=True,
                    args=["--read-only-dir", str(d), "--reload-interval-s",
                          "0.05"])

    def reloads(result):
        return sample(scrape(s), "jointlimits_read_only_reloads_total",
                      result=result)

    assert (reloads("ok"), reloads("error")) == (0, 0)
    (d / "b.json").write_text(
        '{"joints": [{"joint": "j", "ellipse": '
        '{"halfAngleXDeg": 30, "halfAngleYDeg": 30}}]}')
    deadline = time.monotonic() + 20
    while reloads("ok") != 1:
        assert time.monotonic() < deadline, s.log()
        time.sleep(0.05)
    (d / "c.json").write_text('{"joints": [{"joint": "j", "ellipse": {}}]}')
    while reloads("error") != 1:
        assert time.monotonic() < deadline, s.log()
        time.sleep(0.05)
    time.sleep(0.3)  # a bad file is counted once, not at every poll
    assert (reloads("ok"), reloads("error")) == (1, 1)
    assert sample(scrape(s), "jointlimits_limit_sets") == 2


@pytest.mark.parametrize("kind", ["evaluate", "stream"])
def test_unknown_names_share_one_series(make_server, kind):
    s = make_server(metrics=True)
    names = [f"nope{i}" for i in range(25)]
    if kind == "evaluate":
        for n in names:
            rpc_code(s.constraints().Evaluate, batch(1, n, [[INSIDE]]),
                     timeout=10)
    else:
        list(s.constraints().Stream(
            iter([batch(i, n, [[INSIDE]]) for i, n in enumerate(names)]),
            timeout=20))
    m = scrape(s)
    assert sample(m, "jointlimits_batch_errors_total", limit_set="",
                  code="NotFound") == len(names)
    assert not any("nope" in str(k) for k in m)


def test_build_info_names_the_simd_target_in_use(make_server):
    s = make_server(metrics=True, args=["--simd", "scalar"])
    used = re.search(r"SIMD: evaluating with (\S+)", s.started_log()).group(1)
    info = [dict(k[1]) for k in scrape(s) if k[0] == "jointlimits_build_info"]
    assert [i["simd_target"] for i in info] == [used], (info, used)


def test_rotations_too_fast_count_as_speed(make_server):
    s = make_server(metrics=True)
    fast = jlserver.simple_set("fast", half_angle=60.0, twist=(-90.0, 90.0))
    fast.joints[0].max_speed_deg_s = 90.0
    put(s, fast)
    # 45 degrees in 0.1 s is 450 deg/s: the second frame of each batch is
    # too fast (and inside its swing and twist limits).
    rot = frames([INSIDE], [jlserver.swing_twist_quat(0, 45)])
    statuses = []
    for i in range(3):
        b = batch(i, "fast", rot)
        b.subject = f"s{i}"
        b.frame_time_us.extend([0, 100000])
        statuses.append(status_bytes(s.constraints().Evaluate(b, timeout=10)))
    st = np.concatenate(statuses)
    too_fast = int(np.count_nonzero(st & 16))
    assert too_fast == 3, st
    m = scrape(s)
    assert sample(m, "jointlimits_rotations_outside_total", limit_set="fast",
                  kind="speed") == too_fast
    assert sample(m, "jointlimits_rotations_outside_total", limit_set="fast",
                  kind="swing") == 0
