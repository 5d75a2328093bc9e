"""The SIGKILL loop of the store: concurrent writers, a SIGKILL at a random
moment, a restart, and an exact check of what survived against a model of
every acknowledged write.

Each writer owns a few sets (puts and deletes; it is their only writer, so
the version each put must get is known) and also puts to one set shared by
all writers. Every put carries a unique token in its first joint's name, so
that what is on disk tells which write it was. After the kill, a set must be
exactly as its last acknowledged write left it, or as the write in flight
on it at the kill would leave it (that write may or may not have reached the
disk before the kill; both are right). The shared set must hold its highest
acknowledged version or a later one written by a write in flight.
"""

import dataclasses
import random
import signal
import threading
import time
from pathlib import Path

import grpc

import jlserver
import relsupport
from jlserver import pb, pb_grpc

SHARED = "shared"
# Codes a call cut by the kill may end with.
KILLED_CODES = (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.CANCELLED,
                grpc.StatusCode.DEADLINE_EXCEEDED, grpc.StatusCode.UNKNOWN,
                grpc.StatusCode.INTERNAL)


def content(name, token, joints):
    """A set whose first joint's name carries `token`; `joints` of them, so
    that some files are large (a longer window for the kill)."""
    js = [jlserver.ellipse_joint(f"t_{token}", 30, 30, (-10, 10))]
    js += [jlserver.ellipse_joint(f"j{i}", 20 + i % 50, 40, (-45, 45))
           for i in range(joints - 1)]
    return jlserver.limit_set(name, js)


def token_of(s):
    assert s.joints and s.joints[0].joint.startswith("t_"), s.name
    return s.joints[0].joint[2:]


@dataclasses.dataclass
class InFlight:
    name: str
    op: str  # "put" or "delete"
    token: str = ""


@dataclasses.dataclass
class Counts:
    rounds: int = 0
    acked_puts: int = 0
    acked_deletes: int = 0
    in_flight: int = 0           # calls the kill cut before their answer
    in_flight_landed: int = 0    # ... whose effect is there after the restart
    in_flight_not_landed: int = 0
    acked_checked: int = 0       # sets whose last acknowledged state was checked
    temp_files_after_kill: int = 0
    unexpected_errors: int = 0
    files_read: int = 0          # set files read back after a kill (complete)


class Model:
    """What the acknowledged writes say the store holds."""

    def __init__(self, writers, sets_per_writer):
        self.owned = {w: [f"w{w}s{k}" for k in range(sets_per_writer)]
                      for w in range(writers)}
        # name -> (version, token), or None when absent (own sets only).
        self.state = {n: None for names in self.owned.values() for n in names}
        # The shared set: the state the round started from, and what this
        # round acknowledged: version -> token.
        self.shared_base = None
        self.shared_acked = {}
        self.lock = threading.Lock()


class Round:
    """One start, concurrent writes, SIGKILL."""

    def __init__(self, server, model, counts, rng, writers, duration):
        self.server = server
        self.model = model
        self.counts = counts
        self.rng = rng
        self.writers = writers
        self.duration = duration
        self.in_flight = {}  # writer -> InFlight cut by the kill
        self.errors = []
        self.stop = threading.Event()
        self.killed = False  # set just before the SIGKILL

    def _writer(self, w, seed):
        rng = random.Random(seed)
        ch = relsupport.channel(self.server.address)
        stub = pb_grpc.LimitSetsStub(ch)
        counter = 0
        try:
            while not self.stop.is_set():
                counter += 1
                token = f"{seed}x{counter}"
                if rng.random() < 0.25:
                    op = InFlight(SHARED, "put", token)
                else:
                    name = rng.choice(self.model.owned[w])
                    op = InFlight(name, "delete" if rng.random() < 0.2
                                  else "put", token)
                joints = rng.choice((1, 2, 3, 40, 250))
                self.in_flight[w] = op
                try:
                    if op.op == "put":
                        r = stub.PutLimitSet(pb.PutLimitSetRequest(
                            limit_set=content(op.name, token, joints)),
                            timeout=10 * relsupport.TIMEOUT_SCALE)
                        self._acked_put(op, r.version)
                    else:
                        try:
                            stub.DeleteLimitSet(pb.DeleteLimitSetRequest(
                                name=op.name),
                                timeout=10 * relsupport.TIMEOUT_SCALE)
                        except grpc.RpcError as e:
                            if e.code() != grpc.StatusCode.NOT_FOUND:
                                raise
                        self._acked_delete(op)
                except grpc.RpcError as e:
                    if e.code() in KILLED_CODES and self.killed:
                        return  # cut by the kill: stays in self.in_flight
                    self.errors.append((op, e.code(), e.details()))
                    self.counts.unexpected_errors += 1
                    return
                del self.in_flight[w]
        finally:
            ch.close()

    def _acked_put(self, op, version):
        m = self.model
        with m.lock:
            if op.name == SHARED:
                assert version not in m.shared_acked, \
                    f"two puts acknowledged as version {version} of {SHARED}"
                base = m.shared_base[0] if m.shared_base else 0
                assert version > base, (version, m.shared_base)
                m.shared_acked[version] = op.token
            else:
                before = m.state[op.name]
                want = 1 if before is None else before[0] + 1
                assert version == want, \
                    f"put of {op.name} got version {version}, want {want}"
                m.state[op.name] = (version, op.token)
            self.counts.acked_puts += 1

    def _acked_delete(self, op):
        with self.model.lock:
            self.model.state[op.name] = None
            self.counts.acked_deletes += 1

    def run(self):
        threads = [threading.Thread(target=self._writer,
                                    args=(w, self.rng.randrange(1 << 30)))
                   for w in range(self.writers)]
        for t in threads:
            t.start()
        time.sleep(self.duration)
        self.killed = True
        self.server.proc.send_signal(signal.SIGKILL)
        self.server.proc.wait()
        self.server.close_channel()
        self.stop.set()
        for t in threads:
            t.join(30)
            assert not t.is_alive(), "a writer hung after the kill"
        self.counts.rounds += 1
        self.counts.in_flight += len(self.in_flight)
        assert not self.errors, self.errors


def read_disk(data_dir):
    """{name: (version, token)} of the set files; every one must parse
    completely (a partial file fails here)."""
    out = {}
    for file_name in relsupport.set_files(data_dir):
        path = Path(data_dir) / file_name
        try:
            s = jlserver.read_set_file(path)
        except Exception as e:  # noqa: BLE001 - any parse error is a failure
            raise AssertionError(f"partial or damaged file {path}: {e}")
        assert s.name == file_name[:-5], (path, s.name)
        out[s.name] = (s.version, token_of(s))
    return out


def check(model, rnd, stored, counts, where, commit=True):
    """`stored`: {name: (version, token)} found after the kill. Raises
    AssertionError naming the first set that breaks the model; on success
    (and with `commit`), makes `stored` the model's state for the next
    round."""
    by_name = {op.name: op for op in rnd.in_flight.values()
               if op.name != SHARED}
    shared_in_flight = {op.token for op in rnd.in_flight.values()
                        if op.name == SHARED and op.op == "put"}
    expected_names = set(model.state) | {SHARED}
    extra = set(stored) - expected_names
    assert not extra, f"{where}: sets nobody wrote: {sorted(extra)}"
    landed = 0
    for name, acked in model.state.items():
        got = stored.get(name)
        op = by_name.get(name)
        if op is not None:
            if op.op == "put":
                after = ((1 if acked is None else acked[0] + 1), op.token)
            else:
                after = None
            if got == after and got != acked:
                landed += 1
                continue
        assert got == acked, (
            f"{where}: {name} is {got}, but its last acknowledged write left "
            f"{acked}" + (f" (and the write in flight, {op}, would leave "
                          f"{after})" if op else ""))
        counts.acked_checked += 1
    # The shared set.
    got = stored.get(SHARED)
    acked = dict(model.shared_acked)
    if model.shared_base is not None:
        acked.setdefault(model.shared_base[0], model.shared_base[1])
    if acked:
        top = max(acked)
        assert got is not None, f"{where}: {SHARED} is gone (acked v{top})"
        version, token = got
        assert version >= top, (
            f"{where}: {SHARED} has version {version}, below the acknowledged "
            f"{top}")
        if version in acked:
            assert token == acked[version], (
                f"{where}: {SHARED} v{version} holds write {token}, but that "
                f"version was acknowledged for {acked[version]}")
            counts.acked_checked += 1
        else:
            assert token in shared_in_flight, (
                f"{where}: {SHARED} v{version} holds {token}, neither "
                f"acknowledged nor in flight")
            landed += 1
    elif got is not None:
        assert got[1] in shared_in_flight, (where, got)
        landed += 1
    if not commit:
        return
    counts.in_flight_landed += landed
    counts.in_flight_not_landed += len(rnd.in_flight) - landed
    # Next round's model: what is there now.
    for name in model.state:
        model.state[name] = stored.get(name)
    model.shared_base = stored.get(SHARED)
    model.shared_acked = {}
