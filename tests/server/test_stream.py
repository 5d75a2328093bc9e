"""Constraints.Stream: one result per batch, in order, with its seq; bad
batches in the middle; replacing a set while streams use it."""

import threading

import grpc
import numpy as np

import jlserver
from jlserver import (IDENTITY, SWING_OUTSIDE, batch, pb, put, status_bytes,
                      swing_twist_quat)


def random_frames(rng, frames, joints, max_swing=120.0):
    out = np.empty((frames, joints, 4))
    for f in range(frames):
        for j in range(joints):
            out[f, j] = swing_twist_quat(rng.uniform(0, 360),
                                         rng.uniform(0, max_swing),
                                         rng.uniform(-120, 120))
    return out


def test_long_pipelined_stream_with_bad_batches(server):
    skeleton = put(server, jlserver.load_example())
    joints = len(skeleton.joints)
    rng = np.random.default_rng(7)
    payloads = [random_frames(rng, 4, joints) for _ in range(5)]
    expected = []
    for i, p in enumerate(payloads):
        r = server.constraints().Evaluate(
            batch(0, "human_skeleton", p, report_excess=True), timeout=10)
        expected.append((r.status, r.violating_frames,
                         list(r.swing_excess_deg)))
    assert any(v for _, v, _ in expected), "payloads should violate somewhere"

    n = 3000
    bad = {}  # seq -> expected error code

    def requests():
        for i in range(n):
            seq = 1000 + 3 * i  # seqs are the client's: not 0..n-1
            if i % 97 == 50:
                kind = (i // 97) % 4
                if kind == 0:
                    b = batch(seq, "no_such_set", payloads[0])
                    bad[seq] = grpc.StatusCode.NOT_FOUND
                elif kind == 1:
                    b = batch(seq, "human_skeleton", payloads[0],
                              frame_count=5)
                    bad[seq] = grpc.StatusCode.INVALID_ARGUMENT
                elif kind == 2:
                    b = batch(seq, "../human_skeleton", payloads[0])
                    bad[seq] = grpc.StatusCode.INVALID_ARGUMENT
                else:
                    b = batch(seq, "human_skeleton", payloads[0])
                    b.projection = 99
                    bad[seq] = grpc.StatusCode.INVALID_ARGUMENT
            else:
                b = batch(seq, "human_skeleton", payloads[i % 5],
                          report_excess=True, clamp=(i % 2 == 0))
            yield b

    results = list(server.constraints().Stream(requests(), timeout=120))
    assert len(results) == n
    assert [r.seq for r in results] == [1000 + 3 * i for i in range(n)]
    assert len(bad) == sum(1 for i in range(n) if i % 97 == 50)
    for i, r in enumerate(results):
        if r.seq in bad:
            assert r.HasField("error"), r.seq
            assert r.error.code == bad[r.seq].value[0], (r.seq, r.error)
            assert r.error.message
            assert r.status == b"" and len(r.rotations) == 0
            continue
        assert not r.HasField("error"), (r.seq, r.error)
        assert r.limit_set_version == 1
        status, violating, excess = expected[i % 5]
        assert r.status == status
        assert r.violating_frames == violating
        np.testing.assert_allclose(r.swing_excess_deg, excess, atol=1e-6)
        assert len(r.rotations) == (4 * joints * 4 if i % 2 == 0 else 0)


def test_stream_without_batches_ends_ok(server):
    assert list(server.constraints().Stream(iter([]), timeout=10)) == []


def test_stream_of_only_bad_batches_goes_on(server):
    reqs = [batch(i, "missing", [[IDENTITY]]) for i in range(50)]
    results = list(server.constraints().Stream(iter(reqs), timeout=30))
    assert [r.seq for r in results] == list(range(50))
    assert all(r.error.code == grpc.StatusCode.NOT_FOUND.value[0]
               for r in results)


def test_concurrent_streams_are_independent(server):
    put(server, jlserver.simple_set("narrow", 10))
    put(server, jlserver.simple_set("wide", 80))
    q = [[swing_twist_quat(30, 45)]]
    outcome = {}

    def run(name):
        reqs = [batch(i, name, q) for i in range(500)]
        outcome[name] = list(server.constraints().Stream(iter(reqs),
                                                         timeout=60))

    threads = [threading.Thread(target=run, args=(n,))
               for n in ("narrow", "wide", "narrow", "wide")]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert [status_bytes(r)[0] for r in outcome["narrow"]] == [SWING_OUTSIDE] * 500
    assert [status_bytes(r)[0] for r in outcome["wide"]] == [0] * 500


def test_replace_while_streaming_keeps_each_batch_on_one_version(server):
    # Odd versions: one joint, a 30-degree cone. Even versions: two joints,
    # 60-degree cones. A batch sized for one shape is invalid for the other,
    # and a 45-degree swing is outside the first and inside the second.
    shape_a = jlserver.limit_set("swap", [jlserver.ellipse_joint("a", 30, 30)])
    shape_b = jlserver.limit_set("swap", [jlserver.ellipse_joint("a", 60, 60),
                                          jlserver.ellipse_joint("b", 60, 60)])
    assert put(server, shape_a).version == 1
    q = swing_twist_quat(10, 45)
    batch_a = lambda seq: batch(seq, "swap", [[q], [q]])  # 2 frames x 1 joint
    batch_b = lambda seq: batch(seq, "swap", [[q, q]])    # 1 frame x 2 joints

    n = 2000
    results = {}
    stop = threading.Event()

    puts_done = [0]
    put_made = threading.Condition()

    def stream(k):
        def reqs():
            for i in range(n):
                # Every 400 batches, wait (60 s at most) for one more put, so
                # that the replacements interleave with the batches however
                # slowly the writer runs on a loaded machine.
                if i and i % 400 == 0:
                    with put_made:
                        put_made.wait_for(lambda: puts_done[0] >= i // 400, 60)
                yield (batch_a if i % 2 == 0 else batch_b)(i)
        results[k] = list(server.constraints().Stream(reqs(), timeout=120))

    def replace():
        v = 1
        while not stop.is_set():
            v = put(server, shape_b if v % 2 == 1 else shape_a).version
            with put_made:
                puts_done[0] += 1
                put_made.notify_all()

    streams = [threading.Thread(target=stream, args=(k,)) for k in range(2)]
    writer = threading.Thread(target=replace)
    writer.start()
    for t in streams:
        t.start()
    for t in streams:
        t.join()
    stop.set()
    writer.join()

    versions_seen = set()
    for k, rs in results.items():
        assert [r.seq for r in rs] == list(range(n))
        last_version = 0
        for r in rs:
            is_a = r.seq % 2 == 0
            if r.HasField("error"):
                assert r.error.code == grpc.StatusCode.INVALID_ARGUMENT.value[0]
                continue
            v = r.limit_set_version
            versions_seen.add(v)
            assert v >= last_version, "versions never go back within a stream"
            last_version = v
            if is_a:
                assert v % 2 == 1, (r.seq, v)
                assert status_bytes(r).tolist() == [SWING_OUTSIDE] * 2
                assert r.violating_frames == 2
            else:
                assert v % 2 == 0, (r.seq, v)
                assert status_bytes(r).tolist() == [0, 0]
                assert r.violating_frames == 0
    assert len(versions_seen) >= 4, versions_seen
