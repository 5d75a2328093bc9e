"""Helpers for the jointlimits-server integration tests.

Generates the Python stubs (protoc + grpc_python_plugin) into a temporary
directory at import time, starts real server processes on free loopback
ports, and builds limit sets and batches. The spot checks' math is the numpy
reference's (tests/reference/jlref.py, put on sys.path here).

Environment (set by ctest, see CMakeLists.txt):
  JOINTLIMITS_SERVER_BIN           path of jointlimits-server (required)
  JOINTLIMITS_SOURCE_DIR           the repository root (default: ../..)
  JOINTLIMITS_PROTOC               protoc (default: protoc on PATH)
  JOINTLIMITS_GRPC_PYTHON_PLUGIN   grpc_python_plugin
"""

import atexit
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

HERE = Path(__file__).resolve().parent

# A Python channel with no call in progress reads its socket only on the
# backup poller (every 5 s by default), so it would acknowledge a draining
# server's GOAWAY ping late and hold up the server's shutdown. Poll often.
os.environ.setdefault("GRPC_CLIENT_CHANNEL_BACKUP_POLL_INTERVAL_MS", "50")

import grpc  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(HERE.parent / "reference"))
import jlref  # noqa: E402

SOURCE_DIR = Path(os.environ.get("JOINTLIMITS_SOURCE_DIR", HERE.parents[1]))
SERVER_BIN = os.environ.get("JOINTLIMITS_SERVER_BIN", "")
PROTOC = os.environ.get("JOINTLIMITS_PROTOC") or shutil.which("protoc") or "protoc"
GRPC_PYTHON_PLUGIN = (os.environ.get("JOINTLIMITS_GRPC_PYTHON_PLUGIN")
                      or shutil.which("grpc_python_plugin")
                      or "/usr/bin/grpc_python_plugin")
EXAMPLES_DIR = SOURCE_DIR / "examples"
# Bounds on how long something may take are multiplied by this
# (scripts/sanitizers.sh sets it: sanitized servers are slower).
TIMEOUT_SCALE = float(os.environ.get("JOINTLIMITS_TEST_TIMEOUT_SCALE", "1"))


def _generate_stubs():
    out = Path(tempfile.mkdtemp(prefix="jointlimits-stubs-"))
    atexit.register(shutil.rmtree, out, True)
    proto_root = SOURCE_DIR / "proto"
    test_root = HERE / "protos"
    # The one health.proto (the server's, proto/grpc/health/v1/) compiled as
    # testing_protos/health.proto: generated as grpc/health/v1/health_pb2.py
    # it would shadow grpcio's own `grpc` package. The wire names come from
    # its package line, not from the file's path.
    health_root = out / "health-src"
    (health_root / "testing_protos").mkdir(parents=True)
    shutil.copyfile(proto_root / "grpc" / "health" / "v1" / "health.proto",
                    health_root / "testing_protos" / "health.proto")
    cmd = [
        PROTOC, f"-I{proto_root}", f"-I{test_root}", f"-I{health_root}",
        f"--python_out={out}", f"--grpc_out={out}",
        f"--plugin=protoc-gen-grpc={GRPC_PYTHON_PLUGIN}",
        "jointlimits/v1/jointlimits.proto",
        "testing_protos/health.proto",
        "testing_protos/reflection.proto",
    ]
    subprocess.run(cmd, check=True, cwd=str(out))
    sys.path.insert(0, str(out))


_generate_stubs()

from google.protobuf import json_format  # noqa: E402
from jointlimits.v1 import jointlimits_pb2 as pb  # noqa: E402
from jointlimits.v1 import jointlimits_pb2_grpc as pb_grpc  # noqa: E402
from testing_protos import health_pb2  # noqa: E402
from testing_protos import health_pb2_grpc  # noqa: E402
from testing_protos import reflection_pb2  # noqa: E402
from testing_protos import reflection_pb2_grpc  # noqa: E402

SERVING = health_pb2.HealthCheckResponse.SERVING
NOT_SERVING = health_pb2.HealthCheckResponse.NOT_SERVING

# Status byte bits: the wire contract's StatusBit.
SWING_OUTSIDE = pb.STATUS_BIT_SWING_OUTSIDE
TWIST_OUTSIDE = pb.STATUS_BIT_TWIST_OUTSIDE
RENORMALIZED = pb.STATUS_BIT_RENORMALIZED
INVALID_INPUT = pb.STATUS_BIT_INVALID_INPUT

CHANNEL_OPTIONS = [
    ("grpc.max_receive_message_length", 256 << 20),
    ("grpc.max_send_message_length", 256 << 20),
    # Never share a subchannel (and its reconnect backoff) between channels.
    ("grpc.use_local_subchannel_pool", 1),
]


class _CallDetails(grpc.ClientCallDetails):
    def __init__(self, method, timeout, metadata, credentials,
                 wait_for_ready, compression):
        self.method = method
        self.timeout = timeout
        self.metadata = metadata
        self.credentials = credentials
        self.wait_for_ready = wait_for_ready
        self.compression = compression


class BearerToken(grpc.UnaryUnaryClientInterceptor,
                  grpc.UnaryStreamClientInterceptor,
                  grpc.StreamUnaryClientInterceptor,
                  grpc.StreamStreamClientInterceptor):
    """Adds `authorization: Bearer <token>` to every call of a channel (call
    credentials would need TLS; this works on plaintext too)."""

    def __init__(self, token):
        self._entry = ("authorization", f"Bearer {token}")

    def _details(self, d):
        metadata = list(d.metadata or []) + [self._entry]
        return _CallDetails(d.method, d.timeout, metadata, d.credentials,
                            d.wait_for_ready, d.compression)

    def intercept_unary_unary(self, continuation, d, request):
        return continuation(self._details(d), request)

    def intercept_unary_stream(self, continuation, d, request):
        return continuation(self._details(d), request)

    def intercept_stream_unary(self, continuation, d, requests):
        return continuation(self._details(d), requests)

    def intercept_stream_stream(self, continuation, d, requests):
        return continuation(self._details(d), requests)


def make_channel(address, credentials=None, token=None, options=()):
    """A channel to `address`: TLS with `credentials` (grpc.ssl_channel_
    credentials) or plaintext, sending `token` as a bearer token."""
    opts = CHANNEL_OPTIONS + list(options)
    if credentials is None:
        channel = grpc.insecure_channel(address, options=opts)
    else:
        channel = grpc.secure_channel(address, credentials, options=opts)
    if token is not None:
        channel = grpc.intercept_channel(channel, BearerToken(token))
    return channel


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class ServerProcess:
    """A jointlimits-server child process on a free loopback port."""

    def __init__(self, data_dir, seed_dir=None, args=(), env=None,
                 log_path=None, use_flags=True, credentials=None, token=None,
                 metrics=False):
        """credentials: channel credentials for a TLS server (its own channel
        and the health checks use them); token: a bearer token its own
        channel sends; metrics: serve Prometheus metrics on a free port
        (metrics_port() says which) instead of none (many servers run at
        once on this machine: the default port would collide)."""
        self.metrics = metrics
        self.credentials = credentials
        self.token = token
        self.data_dir = Path(data_dir)
        self.seed_dir = seed_dir
        self.args = list(args)
        self.env = env
        self.use_flags = use_flags
        self.log_path = Path(log_path or (self.data_dir.parent /
                                          f"{self.data_dir.name}-server.log"))
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        self.proc = None
        self.address = None
        self._channel = None

    # -- life cycle ---------------------------------------------------------

    def command(self):
        cmd = [SERVER_BIN]
        if self.use_flags:
            cmd += ["--listen", self.address, "--data-dir", str(self.data_dir),
                    "--log-level", "debug", "--metrics-listen",
                    "127.0.0.1:0" if self.metrics else "off"]
            if self.seed_dir is not None:
                cmd += ["--seed-dir", str(self.seed_dir)]
        return cmd + self.args

    def start(self, timeout=20.0, expect_serving=True):
        assert SERVER_BIN, "JOINTLIMITS_SERVER_BIN is not set"
        for _ in range(5):
            self.address = f"127.0.0.1:{free_port()}"
            env = dict(os.environ if self.env is None else self.env)
            if not self.use_flags:
                env.setdefault("JOINTLIMITS_LISTEN", self.address)
                if self.metrics:
                    env["JOINTLIMITS_METRICS_LISTEN"] = "127.0.0.1:0"
                else:
                    env.setdefault("JOINTLIMITS_METRICS_LISTEN", "off")
                self.address = env["JOINTLIMITS_LISTEN"]
            with open(self.log_path, "ab") as log:
                self._log_offset = log.tell()
                self.proc = subprocess.Popen(self.command(), stdout=log,
                                             stderr=subprocess.STDOUT, env=env)
            if not expect_serving:
                return self
            if self.wait_serving(timeout):
                return self
            if self.proc.poll() is not None and "cannot listen" in self.log():
                continue  # lost a race for the port: try another
            raise RuntimeError(
                f"server did not become SERVING (exit {self.proc.poll()}):\n"
                + self.log())
        raise RuntimeError("no free port found\n" + self.log())

    def metrics_port(self):
        """The port of the metrics endpoint, from the log since the last
        start (metrics=True)."""
        m = re.search(r"metrics: .* \(port (\d+)\)", self.started_log())
        assert m, "no metrics port in the log:\n" + self.started_log()
        return int(m.group(1))

    def metrics_text(self, timeout=5.0):
        """GET /metrics: the Prometheus text exposition."""
        url = f"http://127.0.0.1:{self.metrics_port()}/metrics"
        with urllib.request.urlopen(url, timeout=timeout) as r:
            return r.read().decode()

    def health_status(self, service="", timeout=2.0):
        """The health status on a fresh channel (no reconnect backoff), or
        None when the server does not answer."""
        with make_channel(self.address, self.credentials) as channel:
            try:
                return health_pb2_grpc.HealthStub(channel).Check(
                    health_pb2.HealthCheckRequest(service=service),
                    timeout=timeout).status
            except grpc.RpcError:
                return None

    def _log_level(self):
        cmd = self.command()
        if "--log-level" in cmd[:-1]:
            return cmd[cmd.index("--log-level") + 1]
        env = os.environ if self.env is None else self.env
        return env.get("JOINTLIMITS_LOG_LEVEL", "info")

    def started_log(self):
        """The log since the last start."""
        try:
            with open(self.log_path, "rb") as f:
                f.seek(getattr(self, "_log_offset", 0))
                return f.read().decode(errors="replace")
        except FileNotFoundError:
            return ""

    def wait_serving(self, timeout=20.0):
        """True once this process says it serves and health says SERVING.
        (Health alone could be another process's: other test suites on this
        machine start servers on free ports too.)"""
        deadline = time.monotonic() + timeout
        host, port = self.address.rsplit(":", 1)
        logs_info = self._log_level() in ("trace", "debug", "info")
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                return False
            try:
                socket.create_connection((host, int(port)), timeout=1).close()
            except OSError:
                time.sleep(0.01)
                continue
            if ((not logs_info or " I serving " in self.started_log())
                    and self.health_status() == SERVING):
                return True
            time.sleep(0.01)
        return False

    def stop(self, sig=signal.SIGTERM, timeout=20.0):
        """Sends `sig` and waits; returns the exit code."""
        self.close_channel()
        if self.proc is None or self.proc.poll() is not None:
            return None if self.proc is None else self.proc.returncode
        self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise

    def kill(self):
        self.close_channel()
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()

    def __enter__(self):
        return self.start() if self.proc is None else self

    def __exit__(self, *exc):
        self.kill()

    def log(self):
        try:
            return self.log_path.read_text(errors="replace")
        except FileNotFoundError:
            return ""

    # -- clients ------------------------------------------------------------

    def channel(self):
        if self._channel is None:
            self._channel = make_channel(self.address, self.credentials,
                                         self.token)
        return self._channel

    def close_channel(self):
        if self._channel is not None:
            self._channel.close()
            self._channel = None

    def limit_sets(self):
        return pb_grpc.LimitSetsStub(self.channel())

    def constraints(self):
        return pb_grpc.ConstraintsStub(self.channel())

    def health(self):
        return health_pb2_grpc.HealthStub(self.channel())


# -- metrics ------------------------------------------------------------------

_SAMPLE = re.compile(r'^([a-zA-Z_:][a-zA-Z0-9_:]*)(?:\{(.*)\})?\s+(\S+)$')
_LABEL = re.compile(r'([a-zA-Z_][a-zA-Z0-9_]*)="((?:[^"\\]|\\.)*)"')


def parse_metrics(text):
    """The samples of a Prometheus text exposition: {(name, frozenset of
    (label, value)): value}."""
    out = {}
    for line in text.splitlines():
        if not line or line.startswith("#"):
            continue
        m = _SAMPLE.match(line)
        assert m, f"not a sample line: {line!r}"
        labels = frozenset(_LABEL.findall(m.group(2) or ""))
        out[(m.group(1), labels)] = float(m.group(3))
    return out


def sample(samples, name, **labels):
    """The value of the one sample `name` with exactly `labels` (None when
    absent)."""
    return samples.get((name, frozenset(labels.items())))


# -- limit sets ---------------------------------------------------------------

def quat_msg(q):
    return pb.Quat(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def ellipse_joint(name, ax, ay, twist=None, parent=None, child=None):
    j = pb.JointLimit(joint=name)
    j.ellipse.half_angle_x_deg = ax
    j.ellipse.half_angle_y_deg = ay
    _finish_joint(j, twist, parent, child)
    return j


def polygon_joint(name, vertices, twist=None, parent=None, child=None):
    """vertices: [(polar_deg, azimuth_deg), ...], counter-clockwise."""
    j = pb.JointLimit(joint=name)
    for polar, azimuth in vertices:
        j.polygon.vertices.add(polar_deg=polar, azimuth_deg=azimuth)
    _finish_joint(j, twist, parent, child)
    return j


def free_joint(name, twist=None):
    j = pb.JointLimit(joint=name)
    _finish_joint(j, twist, None, None)
    return j


def _finish_joint(j, twist, parent, child):
    if twist is not None:
        j.twist.min_deg, j.twist.max_deg = twist
    if parent is not None:
        j.parent_frame.CopyFrom(quat_msg(parent))
    if child is not None:
        j.child_frame.CopyFrom(quat_msg(child))


def limit_set(name, joints):
    s = pb.LimitSet(name=name)
    s.joints.extend(joints)
    return s


def simple_set(name, half_angle=30.0, twist=(-45.0, 45.0), joints=1):
    return limit_set(name, [ellipse_joint(f"j{i}", half_angle, half_angle,
                                          twist) for i in range(joints)])


def load_example(name="human_skeleton"):
    text = (EXAMPLES_DIR / f"{name}.json").read_text()
    return json_format.Parse(text, pb.LimitSet())


def read_set_file(path):
    return json_format.Parse(Path(path).read_text(), pb.LimitSet())


def put(server, s, expected_version=0, timeout=10):
    return server.limit_sets().PutLimitSet(
        pb.PutLimitSetRequest(limit_set=s, expected_version=expected_version),
        timeout=timeout)


def rpc_code(fn, *args, **kwargs):
    """Calls fn; returns (grpc.StatusCode, details) of the error it raises."""
    try:
        fn(*args, **kwargs)
    except grpc.RpcError as e:
        return e.code(), e.details()
    raise AssertionError(f"{fn} did not fail")


# -- batches ------------------------------------------------------------------

def batch(seq, set_name, rotations, frame_count=None, clamp=False,
          report_excess=False, projection=pb.PROJECTION_RADIAL):
    """rotations: array of shape (frames, joints, 4), (x, y, z, w)."""
    r = np.asarray(rotations, dtype=np.float32)
    if frame_count is None:
        frame_count = r.shape[0] if r.ndim == 3 else 0
    b = pb.FrameBatch(seq=seq, limit_set=set_name, frame_count=frame_count,
                      clamp=clamp, report_excess=report_excess,
                      projection=projection)
    b.rotations.extend(r.ravel().tolist())
    return b


def status_bytes(result):
    return np.frombuffer(result.status, dtype=np.uint8)


# -- rotations, with the numpy reference (tests/reference/jlref.py) -----------

IDENTITY = jlref.IDENTITY


def swing_twist_quat(alpha_deg, psi_deg, twist_deg=0.0):
    """q_c = swing * twist: +z swung by psi toward azimuth alpha, after a
    twist about +z (the reference's swing_to and twist_about_z)."""
    return jlref.qmul(jlref.swing_to(psi_deg, alpha_deg),
                      jlref.twist_about_z(twist_deg))


def ref_joint(joint):
    """A JointLimit message as the reference's Joint (for boundary_polar)."""
    return jlref.Joint.from_json(json_format.MessageToDict(joint))
