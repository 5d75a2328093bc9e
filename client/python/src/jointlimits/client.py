"""The jointlimits client: limit-set CRUD, and checking and clamping batches
of pose frames, over gRPC with numpy arrays in and out."""

from __future__ import annotations

import enum
import itertools
import json
import os
from dataclasses import dataclass
from typing import Any, Iterable, Iterator, List, Mapping, Optional, Union

import grpc
import numpy as np
from google.protobuf import json_format

from jointlimits import _wire
from jointlimits.v1 import jointlimits_pb2 as pb
from jointlimits.v1 import jointlimits_pb2_grpc as pb_grpc

__all__ = [
    "Batch",
    "Client",
    "EvalResult",
    "JointLimitsError",
    "LimitSetLike",
    "Projection",
    "Tls",
    "load_limit_set",
    "STATUS_SWING_OUTSIDE",
    "STATUS_TWIST_OUTSIDE",
    "STATUS_RENORMALIZED",
    "STATUS_INVALID_INPUT",
    "STATUS_TOO_FAST",
]

# Bits of the per-(frame, joint) status byte: the wire contract's StatusBit.
#: the swing lies outside its boundary
STATUS_SWING_OUTSIDE = pb.STATUS_BIT_SWING_OUTSIDE
#: the twist lies outside its range
STATUS_TWIST_OUTSIDE = pb.STATUS_BIT_TWIST_OUTSIDE
#: the input was not unit length and was renormalized
STATUS_RENORMALIZED = pb.STATUS_BIT_RENORMALIZED
#: non-finite or near-zero input (rest pose returned)
STATUS_INVALID_INPUT = pb.STATUS_BIT_INVALID_INPUT
#: faster than max_speed_deg_s since the subject's last frame
STATUS_TOO_FAST = pb.STATUS_BIT_TOO_FAST

# Batches and results can be large: allow 256 MiB messages (the server's own
# limit is its --max-message-mb).
_CHANNEL_OPTIONS = [
    ("grpc.max_receive_message_length", 256 << 20),
    ("grpc.max_send_message_length", 256 << 20),
]

LimitSetLike = Union[pb.LimitSet, Mapping[str, Any], str]
"""A limit set: the message, its protobuf JSON mapping as a dict, or that
JSON as a string."""


class Projection(enum.IntEnum):
    """How a rotation outside its limit is pulled back (the proto's
    Projection)."""

    RADIAL = pb.PROJECTION_RADIAL
    """The paper's step 4: keep the swing azimuth, move the swing to the
    boundary along its meridian (the default)."""
    NEAREST = pb.PROJECTION_NEAREST
    """Move the swing direction to the geodesically closest allowed point."""


class JointLimitsError(Exception):
    """A failed call, carrying the gRPC status code.

    Attributes:
        code: the grpc.StatusCode (e.g. grpc.StatusCode.NOT_FOUND).
        details: the server's (or the transport's) message.
        seq: for a batch rejected inside a stream, its sequence number.
    """

    def __init__(self, code: grpc.StatusCode, details: str,
                 seq: Optional[int] = None) -> None:
        super().__init__(f"{code.name}: {details}")
        self.code = code
        self.details = details
        self.seq = seq

    @classmethod
    def from_rpc_error(cls, e: grpc.RpcError) -> "JointLimitsError":
        code = e.code() if hasattr(e, "code") else grpc.StatusCode.UNKNOWN
        details = e.details() if hasattr(e, "details") else str(e)
        return cls(code or grpc.StatusCode.UNKNOWN, details or "")


def _status_code(value: int) -> grpc.StatusCode:
    for code in grpc.StatusCode:
        if code.value[0] == value:
            return code
    return grpc.StatusCode.UNKNOWN


@dataclass(frozen=True)
class EvalResult:
    """The result of one batch of `frames` frames of `joints` joints.

    Attributes:
        status: (frames, joints) uint8 status bytes (STATUS_* bits).
        swing_excess_deg: (frames, joints) float32 degrees outside the swing
            boundary (0 inside), or None unless report_excess was asked.
        twist_excess_deg: (frames, joints) float32 degrees outside the twist
            range (0 inside), or None unless report_excess was asked.
        rotations: (frames, joints, 4) float32 clamped rotations (x, y, z, w),
            or None unless clamp was asked.
        violating_frames: frames with any joint outside (swing or twist).
        limit_set_version: the version of the set evaluated against.
        seq: the batch's sequence number (in a stream, 1 for the first).
        error: for stream(..., raise_errors=False), the rejection of this
            batch (then every array is empty); otherwise None.
        speed_excess_deg_s: (frames, joints) float32 degrees per second above
            each joint's max_speed_deg_s (0 within it or without a verdict),
            or None unless report_excess was asked with frame_time_us.
    """

    status: np.ndarray
    swing_excess_deg: Optional[np.ndarray]
    twist_excess_deg: Optional[np.ndarray]
    rotations: Optional[np.ndarray]
    violating_frames: int
    limit_set_version: int
    seq: int = 0
    error: Optional[JointLimitsError] = None
    speed_excess_deg_s: Optional[np.ndarray] = None

    @property
    def outside(self) -> np.ndarray:
        """(frames, joints) bool: swing or twist outside its limit."""
        return (self.status & (STATUS_SWING_OUTSIDE | STATUS_TWIST_OUTSIDE)) != 0

    @property
    def too_fast(self) -> np.ndarray:
        """(frames, joints) bool: faster than the joint's speed limit."""
        return (self.status & STATUS_TOO_FAST) != 0


@dataclass(frozen=True)
class Batch:
    """One batch for Client.stream: the same arguments as Client.evaluate.

    subject names whose frames these are (the speed rule keeps a history
    per limit set and subject on a stream); frame_time_us, one timestamp per
    frame in microseconds, increasing within the subject, turns the speed
    rule on for the batch (None: checked without it)."""

    limit_set: str
    rotations: Any  # array-like of shape (frames, joints, 4)
    clamp: bool = False
    projection: Projection = Projection.RADIAL
    report_excess: bool = False
    subject: str = ""
    frame_time_us: Any = None  # array-like of frames int64, or None


def load_limit_set(path: Union[str, "os.PathLike[str]"]) -> pb.LimitSet:
    """Reads a limit-set file (the protobuf JSON mapping of LimitSet, as in
    examples/)."""
    with open(path, encoding="utf-8") as f:
        return json_format.Parse(f.read(), pb.LimitSet())


def _as_limit_set(limit_set: LimitSetLike) -> pb.LimitSet:
    if isinstance(limit_set, pb.LimitSet):
        return limit_set
    if isinstance(limit_set, str):
        return json_format.Parse(limit_set, pb.LimitSet())
    if isinstance(limit_set, Mapping):
        # Through JSON text, so that "NaN"/"Infinity" strings and both field
        # name styles parse exactly as the protobuf JSON mapping says.
        return json_format.Parse(json.dumps(limit_set), pb.LimitSet())
    raise TypeError(f"not a limit set: {type(limit_set).__name__}")


def _as_rotations(rotations: Any) -> np.ndarray:
    r = np.ascontiguousarray(rotations, dtype=np.float32)
    if r.ndim != 3 or r.shape[2] != 4:
        raise ValueError("rotations must have shape (frames, joints, 4), "
                         f"got {r.shape}")
    return r


def _make_batch(seq: int, b: Batch) -> "tuple[bytes, tuple[int, int], bool]":
    """The serialized FrameBatch (the array's bytes go in as they are)."""
    r = _as_rotations(b.rotations)
    times = None
    if b.frame_time_us is not None:
        times = np.asarray(b.frame_time_us, dtype=np.int64).ravel()
    data = _wire.encode_batch(seq, b.limit_set, r, bool(b.clamp),
                              int(b.projection), bool(b.report_excess),
                              b.subject, times)
    return data, (r.shape[0], r.shape[1]), times is not None and times.size > 0


def _result(msg: "_wire.RawResult", shape: "tuple[int, int]", clamp: bool,
            report_excess: bool, timed: bool = False) -> EvalResult:
    frames, joints = shape
    n = frames * joints

    def check(name: str, got: int, want: int) -> None:
        if got != want:
            raise JointLimitsError(
                grpc.StatusCode.INTERNAL,
                f"server returned {got} {name} values, expected {want}")

    def floats(a: Optional[np.ndarray]) -> np.ndarray:
        return np.zeros(0, dtype=np.float32) if a is None else a

    check("status", msg.status.size, n)
    status = msg.status.reshape(frames, joints)
    swing = twist = rotations = None
    if report_excess:
        swing, twist = floats(msg.swing_excess_deg), floats(msg.twist_excess_deg)
        check("swing_excess_deg", swing.size, n)
        check("twist_excess_deg", twist.size, n)
        swing, twist = swing.reshape(frames, joints), twist.reshape(frames, joints)
    speed = None
    if report_excess and timed:
        speed = floats(msg.speed_excess_deg_s)
        check("speed_excess_deg_s", speed.size, n)
        speed = speed.reshape(frames, joints)
    if clamp:
        rotations = floats(msg.rotations)
        check("rotations", rotations.size, 4 * n)
        rotations = rotations.reshape(frames, joints, 4)
    return EvalResult(status=status, swing_excess_deg=swing, twist_excess_deg=twist,
                      rotations=rotations, violating_frames=msg.violating_frames,
                      limit_set_version=msg.limit_set_version, seq=msg.seq,
                      speed_excess_deg_s=speed)


PathOrPem = Union[str, "os.PathLike[str]", bytes]
"""A PEM file's path, or its content as bytes."""


@dataclass(frozen=True)
class Tls:
    """TLS to a server started with --tls-cert (and mutual TLS when it has
    --tls-client-ca).

    Attributes:
        ca: the CA certificates that sign the server's certificate (a PEM
            file's path or its bytes); None: the system's roots.
        cert, key: this client's certificate chain and private key, for
            mutual TLS (both or neither).
        server_name: the name the server's certificate must carry, when it
            is not the address's host.
    """

    ca: Optional[PathOrPem] = None
    cert: Optional[PathOrPem] = None
    key: Optional[PathOrPem] = None
    server_name: Optional[str] = None

    def credentials(self) -> grpc.ChannelCredentials:
        if (self.cert is None) != (self.key is None):
            raise ValueError("Tls: cert and key go together")
        return grpc.ssl_channel_credentials(
            root_certificates=_pem(self.ca, "ca"),
            private_key=_pem(self.key, "key"),
            certificate_chain=_pem(self.cert, "cert"))


def _pem(value: Optional[PathOrPem], what: str) -> Optional[bytes]:
    if value is None or isinstance(value, bytes):
        return value
    try:
        with open(value, "rb") as f:
            return f.read()
    except OSError as e:
        raise ValueError(f"Tls.{what}: cannot read {os.fspath(value)}: "
                         f"{e.strerror}") from None


def _check_token(token: str) -> None:
    # The value of an HTTP/2 header: visible ASCII, no spaces. The message
    # never repeats the token.
    if not token or any(not ("!" <= c <= "~") for c in token):
        raise ValueError("token: empty, or contains a space or a character "
                         "that cannot be sent in a header")


class Client:
    """A connection to a jointlimits server.

    Args:
        addr: "host:port" of the server (or a gRPC target such as
            "dns:///jointlimits.ns.svc.cluster.local:50051").
        timeout: deadline in seconds of each unary call (None: no deadline).
        channel: an existing grpc.Channel to use instead of opening one (it
            is then not closed by close(); tls and lb are then unused).
        tls: None (plaintext, the server's default on loopback), True (TLS,
            the system's CA certificates), a Tls, or grpc.ChannelCredentials.
        token: a bearer token (the server's --tokens) sent with every call;
            it appears in no error, log or repr.
        lb: the gRPC load-balancing policy, "pick_first" or "round_robin"
            (every address the name resolves to: a headless Service).

    Every method raises JointLimitsError (with .code) when the call fails.
    Use it as a context manager, or call close().
    """

    def __init__(self, addr: str, timeout: Optional[float] = 10.0, *,
                 channel: Optional[grpc.Channel] = None,
                 tls: Union[None, bool, Tls, grpc.ChannelCredentials] = None,
                 token: Optional[str] = None,
                 lb: Optional[str] = None) -> None:
        self.addr = addr
        self.timeout = timeout
        self._metadata: tuple = ()
        if token is not None:
            _check_token(token)
            self._metadata = (("authorization", f"Bearer {token}"),)
        self._owns_channel = channel is None
        if channel is None:
            options = list(_CHANNEL_OPTIONS)
            if lb is not None:
                if lb not in ("pick_first", "round_robin"):
                    raise ValueError(f"lb: {lb!r} (want pick_first or round_robin)")
                options.append(("grpc.lb_policy_name", lb))
            if tls is None or tls is False:
                channel = grpc.insecure_channel(addr, options=options)
            else:
                if tls is True:
                    tls = Tls()
                if isinstance(tls, Tls):
                    if tls.server_name:
                        options.append(("grpc.ssl_target_name_override",
                                        tls.server_name))
                    tls = tls.credentials()
                channel = grpc.secure_channel(addr, tls, options=options)
        self._channel = channel
        self._sets = pb_grpc.LimitSetsStub(self._channel)
        # Batches and results through numpy (jointlimits._wire), not
        # per-element protobuf fields.
        self._evaluate = self._channel.unary_unary(
            "/jointlimits.v1.Constraints/Evaluate",
            request_serializer=None, response_deserializer=_wire.decode_result)
        self._stream = self._channel.stream_stream(
            "/jointlimits.v1.Constraints/Stream",
            request_serializer=None, response_deserializer=_wire.decode_result)

    def __repr__(self) -> str:
        auth = ", token=<hidden>" if self._metadata else ""
        return f"Client({self.addr!r}{auth})"

    def close(self) -> None:
        """Closes the channel (if this client opened it)."""
        if self._owns_channel:
            self._channel.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _call(self, method: Any, request: Any) -> Any:
        try:
            return method(request, timeout=self.timeout,
                          metadata=self._metadata)
        except grpc.RpcError as e:
            raise JointLimitsError.from_rpc_error(e) from None

    # -- limit sets ---------------------------------------------------------

    def put(self, limit_set: LimitSetLike, expected_version: int = 0) -> pb.LimitSet:
        """Creates or replaces a limit set; returns it as stored (with its new
        version). A nonzero expected_version makes it a compare-and-swap
        (FAILED_PRECONDITION when the stored version differs); a limit the
        server rejects is INVALID_ARGUMENT."""
        req = pb.PutLimitSetRequest(limit_set=_as_limit_set(limit_set),
                                    expected_version=expected_version)
        return self._call(self._sets.PutLimitSet, req)

    def get(self, name: str) -> pb.LimitSet:
        """Reads one limit set (NOT_FOUND when there is none)."""
        return self._call(self._sets.GetLimitSet, pb.GetLimitSetRequest(name=name))

    def list(self) -> List[pb.LimitSet]:
        """Every stored limit set, sorted by name."""
        resp = self._call(self._sets.ListLimitSets, pb.ListLimitSetsRequest())
        return list(resp.limit_sets)

    def delete(self, name: str, expected_version: int = 0) -> int:
        """Deletes a limit set; returns the version it had."""
        req = pb.DeleteLimitSetRequest(name=name, expected_version=expected_version)
        return self._call(self._sets.DeleteLimitSet, req).deleted_version

    # -- evaluation -----------------------------------------------------------

    def evaluate(self, limit_set: str, rotations: Any, clamp: bool = False,
                 projection: Projection = Projection.RADIAL,
                 report_excess: bool = False, *, subject: str = "",
                 frame_time_us: Any = None) -> EvalResult:
        """Checks (and optionally clamps) frames of joint rotations.

        Args:
            limit_set: the name of a stored limit set.
            rotations: array-like of shape (frames, joints, 4), quaternions
                (x, y, z, w), joints in the set's order.
            clamp: also return the clamped rotations.
            projection: how clamping moves an outside swing.
            report_excess: also return the swing and twist excess in degrees
                (and the speed excess, with frame_time_us).
            subject: whose frames these are (see Batch).
            frame_time_us: one timestamp per frame (microseconds,
                increasing): the speed rule within this batch (its first
                frame has no verdict; a Stream remembers each subject's last
                frame instead).

        Returns:
            An EvalResult whose arrays have the leading shape (frames, joints).

        Raises:
            ValueError: rotations do not have shape (frames, joints, 4).
            JointLimitsError: e.g. NOT_FOUND (unknown set), INVALID_ARGUMENT
                (joint count differs from the set's).
        """
        msg, shape, timed = _make_batch(0, Batch(limit_set, rotations, clamp,
                                                 projection, report_excess, subject,
                                          frame_time_us))
        resp = self._call(self._evaluate, msg)
        return _result(resp, shape, clamp, report_excess, timed)

    def stream(self, batches: Iterable[Batch], *, raise_errors: bool = True,
               timeout: Optional[float] = None) -> Iterator[EvalResult]:
        """Evaluates batches over one bidirectional stream, yielding one
        result per batch, in order (the batches are sent as the server takes
        them, so a generator of batches is consumed lazily).

        Args:
            batches: Batch objects; their seq is assigned here, from 1.
            raise_errors: a batch the server rejects raises JointLimitsError
                (ending the iteration); with False it yields an EvalResult
                whose .error is set and the stream goes on.
            timeout: a deadline in seconds for the whole stream (None: none).
        """
        shapes: dict = {}
        options: dict = {}
        bad_input: list = []

        def requests() -> Iterator[bytes]:
            # Runs on a gRPC thread: a bad batch ends the requests and is
            # raised to the caller once the answered ones are out.
            try:
                for seq, b in zip(itertools.count(1), batches):
                    msg, shape, timed = _make_batch(seq, b)
                    shapes[seq] = shape
                    options[seq] = (bool(b.clamp), bool(b.report_excess), timed)
                    yield msg
            except Exception as e:  # noqa: BLE001 - re-raised below
                bad_input.append(e)

        call = self._stream(requests(), timeout=timeout, metadata=self._metadata)
        expected_seq = 1
        try:
            for resp in call:
                if resp.seq != expected_seq:
                    raise JointLimitsError(
                        grpc.StatusCode.INTERNAL,
                        f"stream result seq {resp.seq}, expected {expected_seq}")
                shape = shapes.pop(resp.seq)
                clamp, report_excess, timed = options.pop(resp.seq)
                expected_seq += 1
                if resp.error is not None:
                    err = JointLimitsError(_status_code(resp.error.code),
                                           resp.error.message, seq=resp.seq)
                    if raise_errors:
                        raise err
                    empty = np.zeros((0, 0), dtype=np.uint8)
                    yield EvalResult(empty, None, None, None, 0, 0, resp.seq, err)
                    continue
                yield _result(resp, shape, clamp, report_excess, timed)
            if bad_input:
                raise bad_input[0]
            if shapes:
                raise JointLimitsError(
                    grpc.StatusCode.INTERNAL,
                    f"stream ended with {len(shapes)} batches unanswered")
        except grpc.RpcError as e:
            raise JointLimitsError.from_rpc_error(e) from None
        finally:
            call.cancel()
