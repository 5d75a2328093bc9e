"""A soak (reliability): a minute of mixed load (long pipelined
streams, short and cancelled streams on fresh connections, unary
evaluations, puts, deletes, gets, lists, health checks) with the server's
resident memory, threads and open files sampled every second from
/proc/PID/status.

It fails when the resident set grows by more than JOINTLIMITS_SOAK_MAX_
GROWTH_MIB (16 MiB) over the second half of the run. The first half is the
warm-up (gRPC's thread pool, malloc's per-thread arenas, protobuf arenas
and the streams' recycled buffers reach their working size there); after
it, a server that holds nothing per call stays flat within a few MiB of
allocator noise (this run's figure is printed). 16 MiB over the ~10^5
calls of a second half catches a leak of a couple of hundred bytes per call
(the figure printed says how many exactly), yet leaves room for malloc
trimming at its own pace. Also: no unexpected error, results unchanged
throughout, open files back to where they started once the clients are
gone, and a clean exit (0) on SIGTERM (under ASan that includes
LeakSanitizer's check at exit).

JOINTLIMITS_SOAK_SECONDS sets the length (60). Under a sanitizer (ASan's
quarantine and TSan's shadow memory grow by design) the memory bound is
not applied; the figures are still printed.
"""

import itertools
import os
import random
import statistics
import threading
import time

import grpc
import numpy as np

import jlserver
import relsupport
from jlserver import batch, health_pb2, health_pb2_grpc, pb, pb_grpc

MIB = 1024


def random_frames(rng, frames, joints):
    out = np.empty((frames, joints, 4))
    for f in range(frames):
        for j in range(joints):
            out[f, j] = jlserver.swing_twist_quat(
                rng.uniform(0, 360), rng.uniform(0, 150),
                rng.uniform(-150, 150))
    return out


class Load:
    def __init__(self, address, skeleton_joints, seconds):
        self.address = address
        self.joints = skeleton_joints
        self.stop = threading.Event()
        self.errors = []
        self.calls = 0  # every call or batch answered
        self.lock = threading.Lock()
        rng = np.random.default_rng(11)
        self.payloads = [random_frames(rng, 8, skeleton_joints)
                         for _ in range(3)]
        self.expected = None
        self.threads = []

    def count(self, n=1):
        with self.lock:
            self.calls += n

    def fail(self, what):
        with self.lock:
            if len(self.errors) < 20:
                self.errors.append(what)

    def batch(self, seq, variant, clamp):
        return batch(seq, "human_skeleton", self.payloads[variant],
                     clamp=clamp, report_excess=True)

    def compute_expected(self):
        ch = relsupport.channel(self.address)
        stub = pb_grpc.ConstraintsStub(ch)
        self.expected = {}
        for v in range(3):
            for clamp in (False, True):
                r = stub.Evaluate(self.batch(0, v, clamp), timeout=10)
                self.expected[v, clamp] = r
        ch.close()

    def check(self, seq, v, clamp, r):
        want = self.expected[v, clamp]
        if (r.HasField("error") or r.seq != seq or r.status != want.status or
                r.violating_frames != want.violating_frames or
                list(r.rotations) != list(want.rotations)):
            self.fail(("changed result", seq, v, clamp, str(r)[:300]))

    # -- the workers ---------------------------------------------------------------

    def long_stream(self, index):
        """A pipelined stream for the whole run; 1 batch in 50 is bad."""
        sent = []

        def requests():
            for seq in itertools.count():
                if self.stop.is_set():
                    return
                if seq % 50 == 49:
                    b = batch(seq, "no_such_set" if seq % 100 == 49 else
                              "human_skeleton", self.payloads[0][:1, :3])
                    sent.append(None)
                else:
                    v, clamp = seq % 3, seq % 2 == 0
                    b = self.batch(seq, v, clamp)
                    sent.append((v, clamp))
                yield b

        ch = relsupport.channel(self.address)
        try:
            n = 0
            for r in pb_grpc.ConstraintsStub(ch).Stream(requests(),
                                                        timeout=3600):
                what = sent[n]
                if what is None:
                    if not r.HasField("error"):
                        self.fail(("bad batch accepted", r.seq))
                else:
                    self.check(n, *what, r)
                n += 1
                self.count()
            if n != len(sent):
                self.fail(("results missing", len(sent), n))
        except grpc.RpcError as e:
            self.fail(("long stream ended", e.code(), e.details()))
        finally:
            ch.close()

    def short_streams(self):
        """Streams of 20 batches, a fresh connection every 5; one stream in
        4 cancelled half-way."""
        rng = random.Random(3)
        ch = None
        for i in itertools.count():
            if self.stop.is_set():
                break
            if i % 5 == 0:
                if ch is not None:
                    ch.close()
                ch = relsupport.channel(self.address)
            reqs = [self.batch(s, s % 3, False) for s in range(20)]
            call = pb_grpc.ConstraintsStub(ch).Stream(iter(reqs), timeout=60)
            cancel_at = rng.randrange(1, 19) if i % 4 == 3 else None
            try:
                for n, r in enumerate(call):
                    self.check(n, n % 3, False, r)
                    self.count()
                    if n == cancel_at:
                        call.cancel()
            except grpc.RpcError as e:
                if not (cancel_at is not None and
                        e.code() == grpc.StatusCode.CANCELLED):
                    self.fail(("short stream", e.code(), e.details()))
        if ch is not None:
            ch.close()

    def unary(self):
        ch = relsupport.channel(self.address)
        stub = pb_grpc.ConstraintsStub(ch)
        for i in itertools.count():
            if self.stop.is_set():
                break
            try:
                v, clamp = i % 3, i % 2 == 1
                self.check(0, v, clamp,
                           stub.Evaluate(self.batch(0, v, clamp), timeout=10))
                # Two frames of one joint: "churn" has 1, 5 or 30 joints.
                stub.Evaluate(batch(0, "churn", self.payloads[0][:2, :1]),
                              timeout=10)
                self.count(2)
            except grpc.RpcError as e:
                # "churn" may have a joint count other than 1 at that moment.
                if e.code() != grpc.StatusCode.INVALID_ARGUMENT:
                    self.fail(("unary", e.code(), e.details()))
                self.count(2)
        ch.close()

    def writer(self):
        """Replaces "churn" with sets of 1..30 joints and polygons of up to
        64 vertices; creates and deletes temporary sets (at most 50 at a
        time) about 20 times a second."""
        rng = random.Random(5)
        ch = relsupport.channel(self.address)
        stub = pb_grpc.LimitSetsStub(ch)
        for i in itertools.count():
            if self.stop.is_set():
                break
            try:
                joints = []
                for j in range(rng.choice((1, 1, 5, 30))):
                    n = rng.randrange(3, 65)
                    joints.append(jlserver.polygon_joint(
                        f"p{j}", [(40 + 20 * (k % 2), 360 * k / n)
                                  for k in range(n)], twist=(-60, 60)))
                stub.PutLimitSet(pb.PutLimitSetRequest(
                    limit_set=jlserver.limit_set("churn", joints)), timeout=10)
                stub.PutLimitSet(pb.PutLimitSetRequest(
                    limit_set=jlserver.simple_set(f"tmp-{i % 50}", 30 + i % 20,
                                                  joints=1 + i % 8)),
                    timeout=10)
                if i >= 25:
                    stub.DeleteLimitSet(pb.DeleteLimitSetRequest(
                        name=f"tmp-{(i - 25) % 50}"), timeout=10)
                self.count(3)
            except grpc.RpcError as e:
                self.fail(("writer", e.code(), e.details()))
            time.sleep(0.05)
        ch.close()

    def reader(self):
        ch = relsupport.channel(self.address)
        sets = pb_grpc.LimitSetsStub(ch)
        health = health_pb2_grpc.HealthStub(ch)
        for i in itertools.count():
            if self.stop.is_set():
                break
            try:
                sets.GetLimitSet(pb.GetLimitSetRequest(name="human_skeleton"),
                                 timeout=10)
                listed = sets.ListLimitSets(pb.ListLimitSetsRequest(),
                                            timeout=10)
                if len(listed.limit_sets) > 80:
                    self.fail(("store grows", len(listed.limit_sets)))
                code, _ = jlserver.rpc_code(
                    sets.GetLimitSet, pb.GetLimitSetRequest(name="missing"),
                    timeout=10)
                if code != grpc.StatusCode.NOT_FOUND:
                    self.fail(("get missing", code))
                if health.Check(health_pb2.HealthCheckRequest(),
                                timeout=10).status != jlserver.SERVING:
                    self.fail("not serving")
                self.count(4)
            except grpc.RpcError as e:
                self.fail(("reader", e.code(), e.details()))
            time.sleep(0.01)
        ch.close()

    def start(self):
        targets = [(self.long_stream, (i,)) for i in range(4)]
        targets += [(self.short_streams, ()), (self.unary, ()),
                    (self.writer, ()), (self.reader, ())]
        self.threads = [threading.Thread(target=f, args=a, daemon=True)
                        for f, a in targets]
        for t in self.threads:
            t.start()

    def join(self):
        self.stop.set()
        for t in self.threads:
            t.join(60)
        return [t for t in self.threads if t.is_alive()]


def second_half_growth(samples):
    """samples: [(t, rss_kib)] over the run. The growth over the second
    half: the median of the last 5 samples less the median of the 5 around
    the middle, in KiB; and the least-squares slope over the second half
    times its length."""
    t_end = samples[-1][0]
    mid = min(range(len(samples)), key=lambda i: abs(samples[i][0] - t_end / 2))
    around = [rss for _, rss in samples[max(0, mid - 2):mid + 3]]
    last = [rss for _, rss in samples[-5:]]
    growth = statistics.median(last) - statistics.median(around)
    half = samples[mid:]
    ts = np.array([t for t, _ in half])
    rs = np.array([r for _, r in half], dtype=float)
    slope = np.polyfit(ts, rs, 1)[0] if len(half) >= 3 else 0.0
    return growth, slope * (ts[-1] - ts[0])


def test_second_half_growth_detects_a_leak():
    """The measure above on made-up runs: flat with noise and a warm-up
    step passes; a steady leak of 1 MiB/s fails a 16 MiB bound."""
    rng = random.Random(1)
    flat = [(t, 30000 + (8000 if t > 5 else 0) + rng.randint(-300, 300))
            for t in range(61)]
    leak = [(t, 30000 + 1024 * t) for t in range(61)]
    assert abs(second_half_growth(flat)[0]) < 1024
    assert abs(second_half_growth(flat)[1]) < 1024
    assert second_half_growth(leak)[0] > 16 * MIB
    assert second_half_growth(leak)[1] > 16 * MIB


def test_soak_memory_is_bounded(tmp_path):
    seconds = float(os.environ.get("JOINTLIMITS_SOAK_SECONDS", "60"))
    bound_mib = float(os.environ.get("JOINTLIMITS_SOAK_MAX_GROWTH_MIB", "16"))
    server = relsupport.QuietServer(tmp_path / "data",
                                    seed_dir=jlserver.EXAMPLES_DIR,
                                    log_path=tmp_path / "server.log")
    server.start()
    try:
        pid = server.proc.pid
        sanitizer = relsupport.sanitizer_of(pid)
        server.close_channel()
        skeleton = relsupport.list_sets(server)["human_skeleton"]
        server.close_channel()
        time.sleep(0.5)
        fds_idle = relsupport.fd_count(pid)
        initial = relsupport.rss_kib(pid)
        threads_initial = relsupport.thread_count(pid)

        load = Load(server.address, len(skeleton.joints), seconds)
        load.compute_expected()
        jlserver.put(server, jlserver.simple_set("churn"))
        server.close_channel()
        load.start()
        started = time.monotonic()
        samples, threads, calls = [], [], []
        while True:
            t = time.monotonic() - started
            samples.append((t, relsupport.rss_kib(pid)))
            threads.append(relsupport.thread_count(pid))
            calls.append(load.calls)
            if t >= seconds:
                break
            time.sleep(max(0.0, len(samples) - (time.monotonic() - started)))
        hung = load.join()
        assert not hung, f"{len(hung)} load threads did not stop"
        assert server.proc.poll() is None, "the server died"
        assert not load.errors, load.errors

        after_load = relsupport.rss_kib(pid)
        fds_settled = relsupport.wait_until(
            lambda: relsupport.fd_count(pid) <= fds_idle + 2, timeout=10)
        fds_after = relsupport.fd_count(pid)
        growth, trend = second_half_growth(samples)
        mid = len(samples) // 2
        calls_second_half = calls[-1] - calls[mid]
        peak = max(r for _, r in samples)
        relsupport.report(
            "soak", seconds=round(samples[-1][0], 1), sanitizer=sanitizer,
            calls=calls[-1], calls_per_s=round(calls[-1] / samples[-1][0]),
            rss_initial_mib=round(initial / MIB, 1),
            rss_peak_mib=round(peak / MIB, 1),
            rss_final_mib=round(samples[-1][1] / MIB, 1),
            rss_after_load_mib=round(after_load / MIB, 1),
            rss_at_half_mib=round(samples[mid][1] / MIB, 1),
            growth_second_half_mib=round(growth / MIB, 2),
            trend_second_half_mib=round(trend / MIB, 2),
            bound_mib=bound_mib,
            calls_second_half=calls_second_half,
            detectable_leak_bytes_per_call=round(
                bound_mib * MIB * 1024 / max(1, calls_second_half)),
            threads_initial=threads_initial, threads_peak=max(threads),
            threads_final=threads[-1], fds_idle=fds_idle,
            fds_after=fds_after)
        assert fds_settled, (
            f"open files: {fds_idle} idle before the load, {fds_after} after "
            f"it (every client gone)")
        if not sanitizer:
            assert growth <= bound_mib * MIB and trend <= bound_mib * MIB, (
                f"resident memory grew {growth / MIB:.1f} MiB (trend "
                f"{trend / MIB:.1f} MiB) over the second half, bound "
                f"{bound_mib} MiB: {samples}")
        # Threads do not pile up: the second half ends with no more than the
        # first half's peak plus a few.
        assert threads[-1] <= max(threads[:mid + 1]) + 4, threads
        assert server.stop(timeout=30) == 0, server.log()[-2000:]
    finally:
        server.kill()
