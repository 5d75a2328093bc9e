from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from typing import ClassVar as _ClassVar, Iterable as _Iterable, Mapping as _Mapping, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor
PROJECTION_NEAREST: Projection
PROJECTION_RADIAL: Projection
STATUS_BIT_INVALID_INPUT: StatusBit
STATUS_BIT_NONE: StatusBit
STATUS_BIT_RENORMALIZED: StatusBit
STATUS_BIT_SWING_OUTSIDE: StatusBit
STATUS_BIT_TOO_FAST: StatusBit
STATUS_BIT_TWIST_OUTSIDE: StatusBit

class BatchError(_message.Message):
    __slots__ = ["code", "message"]
    CODE_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    code: int
    message: str
    def __init__(self, code: _Optional[int] = ..., message: _Optional[str] = ...) -> None: ...

class DeleteLimitSetRequest(_message.Message):
    __slots__ = ["expected_version", "name"]
    EXPECTED_VERSION_FIELD_NUMBER: _ClassVar[int]
    NAME_FIELD_NUMBER: _ClassVar[int]
    expected_version: int
    name: str
    def __init__(self, name: _Optional[str] = ..., expected_version: _Optional[int] = ...) -> None: ...

class DeleteLimitSetResponse(_message.Message):
    __slots__ = ["deleted_version"]
    DELETED_VERSION_FIELD_NUMBER: _ClassVar[int]
    deleted_version: int
    def __init__(self, deleted_version: _Optional[int] = ...) -> None: ...

class FrameBatch(_message.Message):
    __slots__ = ["clamp", "frame_count", "frame_time_us", "limit_set", "projection", "report_excess", "rotations", "seq", "subject"]
    CLAMP_FIELD_NUMBER: _ClassVar[int]
    FRAME_COUNT_FIELD_NUMBER: _ClassVar[int]
    FRAME_TIME_US_FIELD_NUMBER: _ClassVar[int]
    LIMIT_SET_FIELD_NUMBER: _ClassVar[int]
    PROJECTION_FIELD_NUMBER: _ClassVar[int]
    REPORT_EXCESS_FIELD_NUMBER: _ClassVar[int]
    ROTATIONS_FIELD_NUMBER: _ClassVar[int]
    SEQ_FIELD_NUMBER: _ClassVar[int]
    SUBJECT_FIELD_NUMBER: _ClassVar[int]
    clamp: bool
    frame_count: int
    frame_time_us: _containers.RepeatedScalarFieldContainer[int]
    limit_set: str
    projection: Projection
    report_excess: bool
    rotations: _containers.RepeatedScalarFieldContainer[float]
    seq: int
    subject: str
    def __init__(self, seq: _Optional[int] = ..., limit_set: _Optional[str] = ..., frame_count: _Optional[int] = ..., rotations: _Optional[_Iterable[float]] = ..., clamp: bool = ..., projection: _Optional[_Union[Projection, str]] = ..., report_excess: bool = ..., subject: _Optional[str] = ..., frame_time_us: _Optional[_Iterable[int]] = ...) -> None: ...

class FrameResult(_message.Message):
    __slots__ = ["error", "limit_set_version", "rotations", "seq", "speed_excess_deg_s", "status", "swing_excess_deg", "twist_excess_deg", "violating_frames"]
    ERROR_FIELD_NUMBER: _ClassVar[int]
    LIMIT_SET_VERSION_FIELD_NUMBER: _ClassVar[int]
    ROTATIONS_FIELD_NUMBER: _ClassVar[int]
    SEQ_FIELD_NUMBER: _ClassVar[int]
    SPEED_EXCESS_DEG_S_FIELD_NUMBER: _ClassVar[int]
    STATUS_FIELD_NUMBER: _ClassVar[int]
    SWING_EXCESS_DEG_FIELD_NUMBER: _ClassVar[int]
    TWIST_EXCESS_DEG_FIELD_NUMBER: _ClassVar[int]
    VIOLATING_FRAMES_FIELD_NUMBER: _ClassVar[int]
    error: BatchError
    limit_set_version: int
    rotations: _containers.RepeatedScalarFieldContainer[float]
    seq: int
    speed_excess_deg_s: _containers.RepeatedScalarFieldContainer[float]
    status: bytes
    swing_excess_deg: _containers.RepeatedScalarFieldContainer[float]
    twist_excess_deg: _containers.RepeatedScalarFieldContainer[float]
    violating_frames: int
    def __init__(self, seq: _Optional[int] = ..., limit_set_version: _Optional[int] = ..., status: _Optional[bytes] = ..., swing_excess_deg: _Optional[_Iterable[float]] = ..., twist_excess_deg: _Optional[_Iterable[float]] = ..., rotations: _Optional[_Iterable[float]] = ..., error: _Optional[_Union[BatchError, _Mapping]] = ..., violating_frames: _Optional[int] = ..., speed_excess_deg_s: _Optional[_Iterable[float]] = ...) -> None: ...

class GetLimitSetRequest(_message.Message):
    __slots__ = ["name"]
    NAME_FIELD_NUMBER: _ClassVar[int]
    name: str
    def __init__(self, name: _Optional[str] = ...) -> None: ...

class JointLimit(_message.Message):
    __slots__ = ["child_frame", "ellipse", "joint", "max_speed_deg_s", "parent_frame", "polygon", "twist"]
    CHILD_FRAME_FIELD_NUMBER: _ClassVar[int]
    ELLIPSE_FIELD_NUMBER: _ClassVar[int]
    JOINT_FIELD_NUMBER: _ClassVar[int]
    MAX_SPEED_DEG_S_FIELD_NUMBER: _ClassVar[int]
    PARENT_FRAME_FIELD_NUMBER: _ClassVar[int]
    POLYGON_FIELD_NUMBER: _ClassVar[int]
    TWIST_FIELD_NUMBER: _ClassVar[int]
    child_frame: Quat
    ellipse: SwingEllipse
    joint: str
    max_speed_deg_s: float
    parent_frame: Quat
    polygon: SwingPolygon
    twist: TwistRange
    def __init__(self, joint: _Optional[str] = ..., parent_frame: _Optional[_Union[Quat, _Mapping]] = ..., child_frame: _Optional[_Union[Quat, _Mapping]] = ..., polygon: _Optional[_Union[SwingPolygon, _Mapping]] = ..., ellipse: _Optional[_Union[SwingEllipse, _Mapping]] = ..., twist: _Optional[_Union[TwistRange, _Mapping]] = ..., max_speed_deg_s: _Optional[float] = ...) -> None: ...

class KeyOrientation(_message.Message):
    __slots__ = ["azimuth_deg", "polar_deg"]
    AZIMUTH_DEG_FIELD_NUMBER: _ClassVar[int]
    POLAR_DEG_FIELD_NUMBER: _ClassVar[int]
    azimuth_deg: float
    polar_deg: float
    def __init__(self, polar_deg: _Optional[float] = ..., azimuth_deg: _Optional[float] = ...) -> None: ...

class LimitSet(_message.Message):
    __slots__ = ["joints", "name", "version"]
    JOINTS_FIELD_NUMBER: _ClassVar[int]
    NAME_FIELD_NUMBER: _ClassVar[int]
    VERSION_FIELD_NUMBER: _ClassVar[int]
    joints: _containers.RepeatedCompositeFieldContainer[JointLimit]
    name: str
    version: int
    def __init__(self, name: _Optional[str] = ..., joints: _Optional[_Iterable[_Union[JointLimit, _Mapping]]] = ..., version: _Optional[int] = ...) -> None: ...

class ListLimitSetsRequest(_message.Message):
    __slots__ = []
    def __init__(self) -> None: ...

class ListLimitSetsResponse(_message.Message):
    __slots__ = ["limit_sets"]
    LIMIT_SETS_FIELD_NUMBER: _ClassVar[int]
    limit_sets: _containers.RepeatedCompositeFieldContainer[LimitSet]
    def __init__(self, limit_sets: _Optional[_Iterable[_Union[LimitSet, _Mapping]]] = ...) -> None: ...

class PutLimitSetRequest(_message.Message):
    __slots__ = ["expected_version", "limit_set"]
    EXPECTED_VERSION_FIELD_NUMBER: _ClassVar[int]
    LIMIT_SET_FIELD_NUMBER: _ClassVar[int]
    expected_version: int
    limit_set: LimitSet
    def __init__(self, limit_set: _Optional[_Union[LimitSet, _Mapping]] = ..., expected_version: _Optional[int] = ...) -> None: ...

class Quat(_message.Message):
    __slots__ = ["w", "x", "y", "z"]
    W_FIELD_NUMBER: _ClassVar[int]
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    Z_FIELD_NUMBER: _ClassVar[int]
    w: float
    x: float
    y: float
    z: float
    def __init__(self, x: _Optional[float] = ..., y: _Optional[float] = ..., z: _Optional[float] = ..., w: _Optional[float] = ...) -> None: ...

class SwingEllipse(_message.Message):
    __slots__ = ["half_angle_x_deg", "half_angle_y_deg"]
    HALF_ANGLE_X_DEG_FIELD_NUMBER: _ClassVar[int]
    HALF_ANGLE_Y_DEG_FIELD_NUMBER: _ClassVar[int]
    half_angle_x_deg: float
    half_angle_y_deg: float
    def __init__(self, half_angle_x_deg: _Optional[float] = ..., half_angle_y_deg: _Optional[float] = ...) -> None: ...

class SwingPolygon(_message.Message):
    __slots__ = ["vertices"]
    VERTICES_FIELD_NUMBER: _ClassVar[int]
    vertices: _containers.RepeatedCompositeFieldContainer[KeyOrientation]
    def __init__(self, vertices: _Optional[_Iterable[_Union[KeyOrientation, _Mapping]]] = ...) -> None: ...

class TwistRange(_message.Message):
    __slots__ = ["max_deg", "min_deg"]
    MAX_DEG_FIELD_NUMBER: _ClassVar[int]
    MIN_DEG_FIELD_NUMBER: _ClassVar[int]
    max_deg: float
    min_deg: float
    def __init__(self, min_deg: _Optional[float] = ..., max_deg: _Optional[float] = ...) -> None: ...

class Projection(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = []

class StatusBit(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = []
