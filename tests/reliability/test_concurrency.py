"""Concurrency (reliability): replaces and deletes of limit sets
while 16 streams (and unary calls) evaluate against them; every result must
be consistent with exactly one version of its set, and no stream may end
with anything but OK.

Every version of a set identifies itself. A content number k (unique over
the test) is written into the limits: joint j is a 30-degree cone when bit j
of k is set and a 60-degree cone otherwise, and every batch swings every
joint by 45 degrees, so the status bytes of a result spell k (outside =
bit set). Even k have 16 joints, odd k 12, so a batch shaped for one is
rejected by the other (INVALID_ARGUMENT, naming the version it met). The
writers record each acknowledged (version, k); a result is consistent when
its status spells the k its version was acknowledged with, its excess
agrees, and its shape is that version's.

Sets: "swap" replaced back to back by two writers (never deleted, so its
versions are unique), "flicker" put and deleted in a loop (NOT_FOUND in
between is a documented per-batch error; its versions restart at 1, so the
pair (version, k) identifies it), "steady" never changed.
"""

import itertools
import os
import re
import statistics
import threading
import time

import grpc
import jlserver
import relsupport
from jlserver import SWING_OUTSIDE, batch, pb, pb_grpc, swing_twist_quat

STREAMS = 16
UNARY_THREADS = 2
FRAMES = 2
PROBE = swing_twist_quat(20, 45)
STEADY_K = 0xA5A4  # even: 16 joints


def joints_of(k):
    return 16 if k % 2 == 0 else 12


def content(name, k):
    return jlserver.limit_set(name, [
        jlserver.ellipse_joint(f"j{j}", *((30, 30) if k >> j & 1 else (60, 60)),
                               twist=(-90, 90))
        for j in range(joints_of(k))])


def bits(k):
    return [k >> j & 1 for j in range(joints_of(k))]


def probe(joints):
    return batch(0, "", [[PROBE] * joints] * FRAMES, report_excess=True)


class Writers:
    """The writers of "swap" and "flicker"; acked: what they were told."""

    def __init__(self, address):
        self.address = address
        self.k = itertools.count(1)
        self.k_lock = threading.Lock()
        self.acked = {"swap": {}, "flicker": set()}  # swap: v -> k
        self.lock = threading.Lock()
        self.stop = threading.Event()
        self.errors = []
        self.puts = 0
        self.deletes = 0
        self.latencies = []  # seconds per Put or Delete

    def timed(self, call, request):
        started = time.monotonic()
        r = call(request, timeout=10 * relsupport.TIMEOUT_SCALE)
        with self.lock:
            self.latencies.append(time.monotonic() - started)
        return r

    def next_k(self, shape=None):
        with self.k_lock:
            while True:
                k = next(self.k)
                if shape is None or joints_of(k) == shape:
                    return k

    def _run(self, fn):
        ch = relsupport.channel(self.address)
        try:
            fn(pb_grpc.LimitSetsStub(ch))
        except Exception as e:  # noqa: BLE001
            self.errors.append(repr(e))
        finally:
            ch.close()

    def swap(self, stub):
        while not self.stop.is_set():
            k = self.next_k()
            r = self.timed(stub.PutLimitSet, pb.PutLimitSetRequest(
                limit_set=content("swap", k)))
            with self.lock:
                assert r.version not in self.acked["swap"], r.version
                self.acked["swap"][r.version] = k
                self.puts += 1

    def flicker(self, stub):
        while not self.stop.is_set():
            k = self.next_k(shape=16)
            r = self.timed(stub.PutLimitSet, pb.PutLimitSetRequest(
                limit_set=content("flicker", k)))
            with self.lock:
                self.acked["flicker"].add((r.version, k))
                self.puts += 1
            time.sleep(0.005)
            self.timed(stub.DeleteLimitSet,
                       pb.DeleteLimitSetRequest(name="flicker"))
            with self.lock:
                self.deletes += 1
            time.sleep(0.003)

    def start(self):
        self.threads = [threading.Thread(target=self._run, args=(f,))
                        for f in (self.swap, self.swap, self.flicker)]
        for t in self.threads:
            t.start()

    def join(self):
        self.stop.set()
        for t in self.threads:
            t.join(60)


# (target set, joints of the batch)
TARGETS = [("swap", 16), ("swap", 12), ("flicker", 16), ("steady", 16)]


class StreamRun:
    def __init__(self, address, index, stop):
        self.address = address
        self.index = index
        self.stop = stop
        self.sent = []      # target index per seq
        self.results = []
        self.code = None
        self.details = ""
        self.templates = []
        for name, joints in TARGETS:
            b = probe(joints)
            b.limit_set = name
            self.templates.append(b)

    def requests(self):
        for seq in itertools.count():
            if self.stop.is_set():
                return
            t = (seq + self.index) % len(TARGETS)
            b = pb.FrameBatch()
            b.CopyFrom(self.templates[t])
            b.seq = seq
            self.sent.append(t)
            yield b

    def run(self):
        ch = relsupport.channel(self.address)
        try:
            call = pb_grpc.ConstraintsStub(ch).Stream(self.requests(),
                                                      timeout=300)
            for r in call:
                self.results.append(r)
            self.code = grpc.StatusCode.OK
        except grpc.RpcError as e:
            self.code, self.details = e.code(), e.details()
        finally:
            ch.close()


class UnaryRun(StreamRun):
    def run(self):
        ch = relsupport.channel(self.address)
        stub = pb_grpc.ConstraintsStub(ch)
        try:
            for b in self.requests():
                try:
                    self.results.append(stub.Evaluate(
                        b, timeout=30 * relsupport.TIMEOUT_SCALE))
                except grpc.RpcError as e:
                    # A unary call's batch error is its status: keep it in
                    # the stream's form, to check it the same way.
                    r = pb.FrameResult(seq=b.seq)
                    r.error.code = e.code().value[0]
                    r.error.message = e.details()
                    self.results.append(r)
            self.code = grpc.StatusCode.OK
        finally:
            ch.close()


_expected = {}


def expected(k):
    """(status bytes, swing excess) of a probe batch on content k."""
    if k not in _expected:
        row = bits(k)
        _expected[k] = (bytes([SWING_OUTSIDE * b for b in row] * FRAMES),
                        [15.0 * b for b in row] * FRAMES)  # 45 - 30 degrees
    return _expected[k]


VERSION_IN_MESSAGE = re.compile(r'limit set "swap" version (\d+)')


class Checker:
    """Checks every result against the writers' acknowledgements."""

    def __init__(self, acked):
        self.swap = acked["swap"]
        self.flicker = {}  # v -> set of k
        for v, k in acked["flicker"]:
            self.flicker.setdefault(v, set()).add(k)
        self.counts = {"ok": 0, "invalid_argument": 0, "not_found": 0}
        self.swap_versions = set()
        self.flicker_ks = set()

    def result(self, where, target, r, last):
        name, joints = TARGETS[target]
        if r.HasField("error"):
            code = grpc.StatusCode(next(c for c in grpc.StatusCode
                                        if c.value[0] == r.error.code))
            if name == "swap":
                assert code == grpc.StatusCode.INVALID_ARGUMENT, (where, r)
                m = VERSION_IN_MESSAGE.search(r.error.message)
                assert m, (where, r.error.message)
                v = int(m.group(1))
                assert v in self.swap, (where, "unacknowledged version", v)
                assert joints_of(self.swap[v]) != joints, (
                    where, f"rejected by v{v}, which has {joints} joints")
                self.counts["invalid_argument"] += 1
            else:
                assert name == "flicker" and \
                    code == grpc.StatusCode.NOT_FOUND, (where, r)
                self.counts["not_found"] += 1
            return last
        v = r.limit_set_version
        if name == "steady":
            assert v == 1, (where, v)
            k = STEADY_K
        elif name == "swap":
            assert v in self.swap, (where, "unacknowledged version", v)
            k = self.swap[v]
            assert joints_of(k) == joints, (where, v, k)
            assert v >= last, (where, f"v{v} after v{last} in one stream")
            self.swap_versions.add(v)
            last = v
        else:
            ks = [k for k in self.flicker.get(v, ())
                  if r.status == expected(k)[0]]
            assert ks, (where, f"flicker v{v} with status {r.status!r} was "
                        f"never acknowledged")
            k = ks[0]
            assert k >= last, (where, f"flicker k={k} after k={last}")
            self.flicker_ks.add(k)
            last = k
        status, excess = expected(k)
        if r.status != status:
            got = jlserver.status_bytes(r).reshape(FRAMES, -1).tolist()
            raise AssertionError(
                f"{where}: {name} v{v} is k={k}, {bits(k)} outside, but the "
                f"result says {got}: not one version")
        assert len(r.swing_excess_deg) == len(excess) and all(
            abs(a - b) <= 1e-3 for a, b in zip(r.swing_excess_deg, excess)), (
                where, list(r.swing_excess_deg), excess)
        assert r.violating_frames == (FRAMES if k else 0), (where, r)
        self.counts["ok"] += 1
        return last

    def run(self, where, run):
        assert len(run.results) == len(run.sent), (
            where, f"{len(run.sent)} batches sent, {len(run.results)} results")
        assert [r.seq for r in run.results] == list(range(len(run.sent))), \
            where
        last = {"swap": 0, "flicker": 0, "steady": 0}
        for r, target in zip(run.results, run.sent):
            name = TARGETS[target][0]
            last[name] = self.result((where, r.seq), target, r, last[name])


def test_replace_and_delete_under_16_streams(tmp_path):
    seconds = float(os.environ.get("JOINTLIMITS_CONCURRENCY_SECONDS", "6"))
    server = jlserver.ServerProcess(tmp_path / "data",
                                    log_path=tmp_path / "server.log")
    server.start()
    try:
        jlserver.put(server, content("steady", STEADY_K))
        writers = Writers(server.address)
        writers.start()
        assert relsupport.wait_until(lambda: writers.acked["swap"], 10)
        stop = threading.Event()
        runs = [StreamRun(server.address, i, stop) for i in range(STREAMS)]
        runs += [UnaryRun(server.address, i, stop)
                 for i in range(UNARY_THREADS)]
        threads = [threading.Thread(target=r.run) for r in runs]
        started = time.monotonic()
        for t in threads:
            t.start()
        time.sleep(seconds)
        # On a slow or loaded machine, on until the race has really been run
        # (the counts asserted below), not a fixed time.
        relsupport.wait_until(
            lambda: (min(len(r.results) for r in runs[:STREAMS]) >= 20 and
                     min(len(r.results) for r in runs[STREAMS:]) >= 1 and
                     len(writers.acked["swap"]) >= 5 and writers.deletes > 0),
            timeout=60 * relsupport.TIMEOUT_SCALE, interval=0.1)
        stop.set()
        for t in threads:
            t.join(120)
            assert not t.is_alive(), "a stream did not end"
        elapsed = time.monotonic() - started
        writers.join()
        assert not writers.errors, writers.errors
        assert server.proc.poll() is None, "the server died"

        for i, run in enumerate(runs):
            assert run.code == grpc.StatusCode.OK, (i, run.code, run.details)
        checker = Checker(writers.acked)
        for i, run in enumerate(runs):
            checker.run(("stream" if i < STREAMS else "unary", i), run)
        batches = sum(len(r.results) for r in runs)
        relsupport.report(
            "concurrency", streams=STREAMS, unary_threads=UNARY_THREADS,
            seconds=round(elapsed, 1), batches=batches,
            batches_per_s=round(batches / elapsed),
            puts=writers.puts, deletes=writers.deletes,
            swap_versions_seen=len(checker.swap_versions),
            flicker_versions_seen=len(checker.flicker_ks),
            write_latency_ms_median=round(
                1000 * statistics.median(writers.latencies), 1),
            write_latency_ms_max=round(1000 * max(writers.latencies), 1),
            **checker.counts)
        # The race was really run: results from many versions, both shapes
        # rejected, the flickering set both found and not.
        assert len(checker.swap_versions) >= 5, checker.swap_versions
        assert checker.counts["invalid_argument"] > 0
        assert checker.counts["not_found"] > 0 and checker.flicker_ks
        # Every stream did real work; a unary thread at least one call (a
        # TSan server, saturated by the streams, answers few).
        assert min(len(r.results) for r in runs[:STREAMS]) >= 20
        assert min(len(r.results) for r in runs[STREAMS:]) >= 1
        assert server.stop() == 0
    finally:
        server.kill()


def test_the_checker_catches_a_torn_or_stale_result():
    """The checks above, fed results that mix two versions, claim the wrong
    version, or go back in time: each must fail."""
    acked = {"swap": {1: 2, 2: 4, 3: 5}, "flicker": {(1, 6)}}
    good = Checker(acked)

    def result(k, v, joints=None):
        joints = joints or joints_of(k)
        r = pb.FrameResult(seq=0, limit_set_version=v,
                           violating_frames=FRAMES if k else 0)
        row = [SWING_OUTSIDE if k >> j & 1 else 0 for j in range(joints)]
        r.status = bytes(row * FRAMES)
        r.swing_excess_deg.extend([15.0 * b for b in row] * FRAMES)
        return r

    swap16 = 0
    assert good.result("ok", swap16, result(4, 2), 0) == 2
    torn = result(4, 2)
    torn.status = bytes(result(2, 1).status[:16]) + bytes(torn.status[16:])
    cases = {
        "torn frames": (swap16, torn, 0),
        "wrong version": (swap16, result(2, 2), 0),
        "back in time": (swap16, result(2, 1), 2),
        "unacknowledged": (swap16, result(8, 9), 0),
        "flicker never put": (2, result(8, 1), 0),
    }
    for what, (target, r, last) in cases.items():
        try:
            Checker(acked).result(what, target, r, last)
        except AssertionError:
            continue
        raise AssertionError(f"the checker missed: {what}")
