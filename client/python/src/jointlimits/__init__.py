"""Python client of the jointlimits joint-constraint service.

    from jointlimits import Client
    with Client("127.0.0.1:50051") as c:
        r = c.evaluate("elbow", rotations, clamp=True, report_excess=True)

Quaternions are (x, y, z, w), scalar last; angles are in degrees. The
generated protobuf messages are in jointlimits.v1.jointlimits_pb2 (also
exported here as `pb`).
"""

from jointlimits.client import (
    STATUS_INVALID_INPUT,
    STATUS_RENORMALIZED,
    STATUS_SWING_OUTSIDE,
    STATUS_TOO_FAST,
    STATUS_TWIST_OUTSIDE,
    Batch,
    Client,
    EvalResult,
    JointLimitsError,
    LimitSetLike,
    Projection,
    Tls,
    load_limit_set,
)
from jointlimits.v1 import jointlimits_pb2 as pb

__version__ = "0.1.0"

__all__ = [
    "Batch",
    "Client",
    "EvalResult",
    "JointLimitsError",
    "LimitSetLike",
    "Projection",
    "Tls",
    "load_limit_set",
    "pb",
    "STATUS_SWING_OUTSIDE",
    "STATUS_TWIST_OUTSIDE",
    "STATUS_RENORMALIZED",
    "STATUS_INVALID_INPUT",
    "STATUS_TOO_FAST",
]
