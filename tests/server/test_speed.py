"""The speed rule through the service: max_speed_deg_s stored and validated,
subjects and timestamps on Stream and Evaluate, errors naming the frame and
the subject, the gap and subject flags, histories across a replaced set."""

import queue
import threading

import grpc
import numpy as np
import pytest
from google.protobuf import json_format

import jlserver
from jlref import axis_angle
from jlserver import pb, put, rpc_code, status_bytes

TOO_FAST = 0x10
INVALID = 0x08


def speed_set(name, speeds, twist=None):
    joints = []
    for i, v in enumerate(speeds):
        j = jlserver.free_joint(f"j{i}", twist=twist)
        j.max_speed_deg_s = v
        joints.append(j)
    return jlserver.limit_set(name, joints)


def timed(seq, set_name, frames, times, subject="", **kw):
    b = jlserver.batch(seq, set_name, frames, **kw)
    b.subject = subject
    b.frame_time_us.extend(int(t) for t in times)
    return b


def about_x(deg):
    return axis_angle([1, 0, 0], deg)


class Stream:
    """A Stream call fed one batch at a time: send() returns its result."""

    def __init__(self, server):
        self.q = queue.Queue()
        self.results = server.constraints().Stream(iter(self.q.get, None),
                                                   timeout=60)

    def send(self, b):
        self.q.put(b)
        return next(self.results)

    def close(self):
        self.q.put(None)
        assert list(self.results) == []


def test_max_speed_is_stored_and_validated(server):
    s = speed_set("fast", [720.0, 0.0])
    stored = put(server, s)
    assert stored.joints[0].max_speed_deg_s == 720.0
    got = server.limit_sets().GetLimitSet(pb.GetLimitSetRequest(name="fast"),
                                          timeout=10)
    assert got.joints[0].max_speed_deg_s == 720.0
    text = json_format.MessageToJson(got)
    assert "maxSpeedDegS" in text
    for bad in (-1.0, float("nan"), float("inf")):
        s = speed_set("bad", [10.0, bad])
        code, details = rpc_code(put, server, s)
        assert code == grpc.StatusCode.INVALID_ARGUMENT
        assert 'joint "j1"' in details and "max_speed_deg_s" in details


def test_stream_keeps_a_history_per_subject(server):
    put(server, speed_set("s", [600.0, 0.0]))  # 10 deg per 60 Hz frame
    st = Stream(server)
    frames = [[about_x(0), about_x(0)], [about_x(5), about_x(90)]]
    r = st.send(timed(1, "s", frames, [0, 16667], subject="a",
                      report_excess=True))
    assert list(status_bytes(r)) == [0, 0, 0, 0]  # j1 has no speed limit
    assert list(r.speed_excess_deg_s) == [0, 0, 0, 0]
    # b's first frame: no verdict, whatever it is.
    r = st.send(timed(2, "s", [[about_x(170), about_x(0)]], [40000],
                      subject="b"))
    assert list(status_bytes(r)) == [0, 0]
    # a's next batch follows a's last frame (5 deg): 95 deg later.
    r = st.send(timed(3, "s", [[about_x(100), about_x(0)]], [33334],
                      subject="a", report_excess=True))
    assert list(status_bytes(r)) == [TOO_FAST, 0]
    assert r.speed_excess_deg_s[0] == pytest.approx(95 / 0.016667 - 600,
                                                    rel=1e-5)
    assert r.violating_frames == 0  # too fast is not outside the pose limits
    # Without timestamps: no rule, no speed excess, history kept.
    r = st.send(jlserver.batch(4, "s", [[about_x(0), about_x(0)]],
                               report_excess=True))
    assert list(status_bytes(r)) == [0, 0] and len(r.speed_excess_deg_s) == 0
    r = st.send(timed(5, "s", [[about_x(103), about_x(0)]], [50000],
                      subject="a"))
    assert list(status_bytes(r)) == [0, 0]  # 3 deg from 100
    st.close()
    # A new Stream call starts without histories.
    st = Stream(server)
    r = st.send(timed(1, "s", [[about_x(0), about_x(0)]], [60000],
                      subject="a"))
    assert list(status_bytes(r)) == [0, 0]
    st.close()


def test_clamp_follows_at_the_limits_speed(server):
    put(server, speed_set("c", [300.0]))  # 3 deg per 10 ms
    st = Stream(server)
    frames = [[about_x(0)]] + [[about_x(31)]] * 12
    r = st.send(timed(1, "c", frames, [10000 * k for k in range(13)],
                      subject="p", clamp=True))
    st_ = status_bytes(r)
    out = np.asarray(r.rotations).reshape(-1, 4)
    for k in range(1, 11):
        assert st_[k] == TOO_FAST
        angle = np.degrees(2 * np.arctan2(out[k][0], out[k][3]))
        assert angle == pytest.approx(3.0 * k, abs=1e-3)
    assert st_[11] == 0 and st_[12] == 0  # 1 deg left, then none
    assert np.degrees(2 * np.arctan2(out[12][0], out[12][3])) == pytest.approx(
        31.0, abs=1e-3)
    st.close()


def test_evaluate_applies_the_rule_within_its_batch(server):
    put(server, speed_set("u", [100.0]))
    frames = [[about_x(0)], [about_x(50)], [about_x(50.5)]]
    r = server.constraints().Evaluate(
        timed(1, "u", frames, [0, 10000, 20000], subject="z",
              report_excess=True), timeout=10)
    assert list(status_bytes(r)) == [0, TOO_FAST, 0]
    assert r.speed_excess_deg_s[1] == pytest.approx(5000 - 100, rel=1e-5)
    # Nothing is remembered between Evaluate calls.
    r = server.constraints().Evaluate(
        timed(2, "u", [[about_x(120)]], [30000], subject="z"), timeout=10)
    assert list(status_bytes(r)) == [0]


@pytest.mark.parametrize("times,frames,words", [
    ([0, 10], 3, ["frame_time_us", "got 2 timestamps", "frame_count 3"]),
    ([0, 10, 10], 3, ["frame 2 (10 us) is not after frame 1"]),
    ([0, 20, 10], 3, ["frame 2 (10 us) is not after frame 1 (20 us)"]),
])
def test_bad_timestamps_name_the_frame_and_the_subject(server, times, frames,
                                                       words):
    put(server, speed_set("t", [100.0]))
    b = timed(7, "t", [[about_x(0)]] * frames, times, subject="avatar-9")
    code, details = rpc_code(server.constraints().Evaluate, b, timeout=10)
    assert code == grpc.StatusCode.INVALID_ARGUMENT
    for w in words + ['subject "avatar-9"']:
        assert w in details, details


def test_a_rejected_batch_leaves_the_history(server):
    put(server, speed_set("r", [100.0]))
    st = Stream(server)
    st.send(timed(1, "r", [[about_x(0)]], [1000], subject="a"))
    r = st.send(timed(2, "r", [[about_x(90)]], [1000], subject="a"))
    assert r.HasField("error") and r.error.code == 3
    assert "not after the subject's last frame (1000 us)" in r.error.message
    r = st.send(timed(3, "r", [[about_x(0)], [about_x(1)]], [900, 2000],
                      subject="a"))
    assert r.HasField("error")
    # Rotations of the wrong length: rejected before the history is touched.
    b = timed(4, "r", [[about_x(90)]], [2000], subject="a")
    del b.rotations[-1]
    assert st.send(b).HasField("error")
    r = st.send(timed(5, "r", [[about_x(0.5)]], [11000], subject="a"))
    assert list(status_bytes(r)) == [0]  # against frame 1000, 0 deg
    st.close()


def test_subject_length_is_bounded(server):
    put(server, speed_set("n", [100.0]))
    b = timed(1, "n", [[about_x(0)]], [0], subject="x" * 257)
    code, details = rpc_code(server.constraints().Evaluate, b, timeout=10)
    assert code == grpc.StatusCode.INVALID_ARGUMENT
    assert "subject" in details and "257 bytes" in details
    b.subject = "x" * 256
    server.constraints().Evaluate(b, timeout=10)


def test_replaced_set_keeps_histories_only_with_the_same_joint_count(server):
    put(server, speed_set("live", [100.0, 100.0]))
    st = Stream(server)
    two = [[about_x(0), about_x(0)]]
    st.send(timed(1, "live", two, [0], subject="a"))
    # A new version, same joint count, another limit: the history stays.
    put(server, speed_set("live", [50.0, 50.0]))
    r = st.send(timed(2, "live", [[about_x(1), about_x(0)]], [10000],
                      subject="a"))
    assert r.limit_set_version == 2
    assert list(status_bytes(r)) == [TOO_FAST, 0]  # 100 deg/s > 50
    # Three joints now: the history is dropped, the next frame is a first.
    put(server, speed_set("live", [50.0, 50.0, 50.0]))
    r = st.send(timed(3, "live", [[about_x(90)] * 3], [20000], subject="a"))
    assert r.limit_set_version == 3
    assert list(status_bytes(r)) == [0, 0, 0]
    r = st.send(timed(4, "live", [[about_x(0)] * 3], [30000], subject="a"))
    assert list(status_bytes(r)) == [TOO_FAST] * 3
    st.close()


def test_gap_and_subject_flags(make_server):
    s = make_server(args=["--speed-max-gap-ms", "20",
                          "--max-subjects-per-stream", "2"])
    put(s, speed_set("g", [100.0]))
    st = Stream(s)
    one = lambda deg: [[about_x(deg)]]  # noqa: E731
    st.send(timed(1, "g", one(0), [0], subject="a"))
    assert status_bytes(st.send(timed(2, "g", one(90), [20000],
                                      subject="a")))[0] == TOO_FAST
    assert status_bytes(st.send(timed(3, "g", one(0), [40001],
                                      subject="a")))[0] == 0  # gap > 20 ms
    st.send(timed(4, "g", one(0), [0], subject="b"))
    st.send(timed(5, "g", one(0), [0], subject="c"))  # drops a
    r = st.send(timed(6, "g", one(90), [50000], subject="a"))
    assert status_bytes(r)[0] == 0  # a was dropped: a first frame
    r = st.send(timed(7, "g", one(90), [10000], subject="c"))
    assert status_bytes(r)[0] == TOO_FAST  # c is remembered
    st.close()


def test_many_subjects_on_many_streams(server):
    """Threads streaming interleaved subjects with teleports: each result
    matches what that subject's own frames imply."""
    put(server, speed_set("m", [300.0, 300.0, 300.0]))
    errors = []

    def run(tid):
        rng = np.random.default_rng(tid)
        try:
            st = Stream(server)
            clock = {}
            last = {}
            for k in range(200):
                subj = f"s{int(rng.integers(0, 20))}"
                t = clock.get(subj, 0) + 10000
                clock[subj] = t
                jump = rng.random() < 0.2
                deg = (last.get(subj, 0.0) + (40.0 if jump else 1.0)) % 360
                r = st.send(timed(k, "m", [[about_x(deg)] * 3], [t],
                                  subject=subj))
                want = TOO_FAST if (subj in last and jump) else 0
                if list(status_bytes(r)) != [want] * 3:
                    errors.append((tid, k, subj, list(status_bytes(r)), want))
                last[subj] = deg
            st.close()
        except Exception as e:  # noqa: BLE001
            errors.append((tid, repr(e)))

    threads = [threading.Thread(target=run, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
