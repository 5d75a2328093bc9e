"""FrameBatch and FrameResult to and from bytes with numpy, without a Python
loop over the rotations.

The float arrays of both messages are packed repeated fields: on the wire a
tag, a length and the little-endian float32s themselves. A batch is its
small fields serialized by protobuf, followed by the rotations field written
straight from the array's bytes (protobuf merges fields in any order); a
result is walked field by field (a handful per message) and its arrays are
taken with numpy.frombuffer. Anything unexpected (an unpacked float field,
say from another implementation) falls back to protobuf's own parser.
"""

from __future__ import annotations

from typing import List, Optional, Tuple

import numpy as np

from jointlimits.v1 import jointlimits_pb2 as pb

_F32 = np.dtype("<f4")
_BATCH_ROTATIONS_TAG = bytes([(4 << 3) | 2])  # FrameBatch.rotations, packed
_STATUS = 3  # FrameResult fields
_FLOAT_FIELDS = {4: "swing_excess_deg", 5: "twist_excess_deg", 6: "rotations",
                 9: "speed_excess_deg_s"}


def _varint(n: int) -> bytes:
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        if n:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def _read_varint(data: bytes, pos: int) -> Tuple[int, int]:
    result = shift = 0
    while True:
        b = data[pos]
        pos += 1
        result |= (b & 0x7F) << shift
        if b < 0x80:
            return result, pos
        shift += 7
        if shift > 63:
            raise ValueError("varint too long")


def encode_batch(seq: int, limit_set: str, rotations: np.ndarray, clamp: bool,
                 projection: int, report_excess: bool, subject: str = "",
                 frame_time_us: Optional[np.ndarray] = None) -> bytes:
    """The serialized FrameBatch; `rotations` has shape (frames, joints, 4),
    `frame_time_us` (int64) one timestamp per frame. The timestamps go
    through protobuf (zigzag varints, one per frame, not per quaternion)."""
    head = pb.FrameBatch(seq=seq, limit_set=limit_set,
                         frame_count=rotations.shape[0], clamp=clamp,
                         projection=projection, report_excess=report_excess,
                         subject=subject)
    if frame_time_us is not None and frame_time_us.size:
        head.frame_time_us.extend(frame_time_us.tolist())
    head = head.SerializeToString()
    payload = np.ascontiguousarray(rotations, dtype=_F32).tobytes()
    if not payload:
        return head
    return b"".join((head, _BATCH_ROTATIONS_TAG, _varint(len(payload)),
                     payload))


class RawResult:
    """A FrameResult with its arrays as numpy arrays (None when absent):
    status (uint8), swing_excess_deg, twist_excess_deg, rotations,
    speed_excess_deg_s (float32, flat); the other fields as in the
    message."""

    __slots__ = ("seq", "limit_set_version", "violating_frames", "error",
                 "status", "swing_excess_deg", "twist_excess_deg", "rotations",
                 "speed_excess_deg_s")

    def __init__(self) -> None:
        self.seq = 0
        self.limit_set_version = 0
        self.violating_frames = 0
        self.error: Optional[pb.BatchError] = None
        self.status = np.zeros(0, dtype=np.uint8)
        self.swing_excess_deg: Optional[np.ndarray] = None
        self.twist_excess_deg: Optional[np.ndarray] = None
        self.rotations: Optional[np.ndarray] = None
        self.speed_excess_deg_s: Optional[np.ndarray] = None


def _from_message(msg: pb.FrameResult) -> RawResult:
    r = RawResult()
    r.seq, r.limit_set_version = msg.seq, msg.limit_set_version
    r.violating_frames = msg.violating_frames
    r.error = msg.error if msg.HasField("error") else None
    r.status = np.frombuffer(msg.status, dtype=np.uint8).copy()
    for name in _FLOAT_FIELDS.values():
        values = getattr(msg, name)
        if len(values):
            setattr(r, name, np.array(values, dtype=np.float32))
    return r


def decode_result(data: bytes) -> RawResult:
    """Parses a serialized FrameResult."""
    small: List[bytes] = []
    arrays = {}
    status = None
    pos, n = 0, len(data)
    try:
        while pos < n:
            start = pos
            key, pos = _read_varint(data, pos)
            field, wire = key >> 3, key & 7
            if wire == 2:
                length, pos = _read_varint(data, pos)
                end = pos + length
                if end > n:
                    raise ValueError("truncated field")
                if field == _STATUS:
                    status = (pos, length)  # a bytes field: the last wins
                elif field in _FLOAT_FIELDS:
                    if length % 4:
                        raise ValueError("packed floats of odd length")
                    arrays.setdefault(field, []).append((pos, length))
                else:
                    small.append(data[start:end])
                pos = end
            elif wire == 0:
                _, pos = _read_varint(data, pos)
                small.append(data[start:pos])
            elif wire == 5 and field not in _FLOAT_FIELDS:
                pos += 4
                small.append(data[start:pos])
            elif wire == 1:
                pos += 8
                small.append(data[start:pos])
            else:
                raise ValueError("unexpected field encoding")
        if pos != n:
            raise ValueError("truncated message")
    except (ValueError, IndexError):
        return _from_message(pb.FrameResult.FromString(data))

    msg = pb.FrameResult.FromString(b"".join(small))
    r = RawResult()
    r.seq, r.limit_set_version = msg.seq, msg.limit_set_version
    r.violating_frames = msg.violating_frames
    r.error = msg.error if msg.HasField("error") else None
    if status is not None:
        r.status = np.frombuffer(data, dtype=np.uint8, count=status[1],
                                 offset=status[0]).copy()
    for field, chunks in arrays.items():
        parts = [np.frombuffer(data, dtype=_F32, count=length // 4,
                               offset=offset) for offset, length in chunks]
        # One copy: writable, native-endian float32, independent of `data`.
        value = (parts[0] if len(parts) == 1 else np.concatenate(parts))
        setattr(r, _FLOAT_FIELDS[field], value.astype(np.float32, copy=True))
    return r
