"""ctypes mirrors of claploc's shared-memory messages and the service QoS.

Mirrors shared-types/src/lib.rs (`Header`, `Landmark`, `LandmarkFrame`,
type name "claploc::LandmarkFrameV2", 808 bytes; `Pose2d`, `ResetRequest`,
type name "claploc::ResetRequestV2", 160 bytes; `FusedPose`, type name
"claploc::FusedPoseV1", 136 bytes) and services/runtime/src/topics.rs
(`Qos::FRAMES`, `Qos::REPORTS`, `Qos::STREAM`): iceoryx2
compares only the size, alignment and type name when a service is opened, so
the sizes are asserted here and the QoS below must stay equal to the Rust
side's.
"""

import ctypes
import time

import iceoryx2 as iox

MAX_LANDMARKS = 32
MAX_RESET_POSES = 4

# Labels (shared_types::Label).
LABELS = {"L": 0, "T": 1, "X": 2, "G": 3}

# Services (shared_types::names) and their paired event services.
DETECTIONS = "claploc/detections"
LANDMARKS = "claploc/landmarks"
RESET = "claploc/reset"
POSE = "claploc/pose"
NOTIFY_SUFFIX = "/notify"

# Kinds of ResetRequest.kind (shared_types::reset_kind).
SET_POSE = 1
OWN_HALF = 2
GLOBAL = 3
FALLEN = 4

# services/runtime/src/topics.rs, Qos::FRAMES
SUBSCRIBER_BUFFER = 80
MAX_PUBLISHERS = 2
MAX_SUBSCRIBERS = 8
# Qos::max_event_ports(): max(publishers + subscribers, 16)
MAX_EVENT_PORTS = max(MAX_PUBLISHERS + MAX_SUBSCRIBERS, 16)
# services/runtime/src/topics.rs, Qos::REPORTS (claploc/reset, claploc/health)
REPORTS_SUBSCRIBER_BUFFER = 16
REPORTS_MAX_PUBLISHERS = 16
REPORTS_MAX_SUBSCRIBERS = 8
REPORTS_MAX_EVENT_PORTS = max(REPORTS_MAX_PUBLISHERS + REPORTS_MAX_SUBSCRIBERS, 16)
# services/runtime/src/topics.rs, Qos::STREAM (claploc/pose, the 500 Hz streams)
STREAM_SUBSCRIBER_BUFFER = 1024
STREAM_MAX_PUBLISHERS = 2
STREAM_MAX_SUBSCRIBERS = 8

# Status bits of FusedPose.status (shared_types::pose_status).
LOCALIZED = 1 << 0
ODOMETRY_ONLY = 1 << 1
RESET_BIT = 1 << 2
NOT_LOCALIZED = 1 << 3
FALLEN_BIT = 1 << 4
CANDIDATES = 1 << 5


class Header(ctypes.Structure):
    """shared_types::Header: 4 x u64, 32 bytes."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("origin_ns", ctypes.c_uint64),
        ("publish_ns", ctypes.c_uint64),
    ]


class Landmark(ctypes.Structure):
    """shared_types::Landmark: 24 bytes."""

    _fields_ = [
        ("label", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 3),
        ("confidence", ctypes.c_float),
        ("x", ctypes.c_double),
        ("y", ctypes.c_double),
    ]


class LandmarkFrame(ctypes.Structure):
    """shared_types::LandmarkFrame: 808 bytes, alignment 8."""

    _fields_ = [
        ("header", Header),
        ("count", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("landmarks", Landmark * MAX_LANDMARKS),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust side's #[type_name]: iceoryx2 checks it on open."""
        return "claploc::LandmarkFrameV2"


class Pose2d(ctypes.Structure):
    """shared_types::Pose2d: x, y (m), theta (rad), 24 bytes."""

    _fields_ = [
        ("x", ctypes.c_double),
        ("y", ctypes.c_double),
        ("theta", ctypes.c_double),
    ]


class ResetRequest(ctypes.Structure):
    """shared_types::ResetRequest: 160 bytes, alignment 8. For SET_POSE,
    `count` (1 to MAX_RESET_POSES) candidate `poses`; `spread` zeros for the
    configured one."""

    _fields_ = [
        ("header", Header),
        ("kind", ctypes.c_uint32),
        ("count", ctypes.c_uint32),
        ("poses", Pose2d * MAX_RESET_POSES),
        ("spread", ctypes.c_double * 3),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust side's #[type_name]: iceoryx2 checks it on open."""
        return "claploc::ResetRequestV2"


class FusedPose(ctypes.Structure):
    """shared_types::FusedPose: 136 bytes, alignment 8."""

    _fields_ = [
        ("header", Header),
        ("pose", Pose2d),
        ("cov", ctypes.c_double * 9),
        ("status", ctypes.c_uint32),
        ("resets", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust side's #[type_name]: iceoryx2 checks it on open."""
        return "claploc::FusedPoseV1"


assert ctypes.sizeof(Header) == 32
assert ctypes.sizeof(Pose2d) == 24
assert ctypes.sizeof(ResetRequest) == 160 and ctypes.alignment(ResetRequest) == 8
assert ResetRequest.count.offset == 36 and ResetRequest.poses.offset == 40
assert ResetRequest.spread.offset == 136
assert ctypes.sizeof(FusedPose) == 136 and FusedPose.status.offset == 128
assert ctypes.sizeof(Landmark) == 24 and Landmark.x.offset == 8
assert ctypes.sizeof(LandmarkFrame) == 808 and ctypes.alignment(LandmarkFrame) == 8
assert LandmarkFrame.count.offset == 32 and LandmarkFrame.landmarks.offset == 40


def monotonic_ns() -> int:
    """CLOCK_MONOTONIC ns, the clock of Header.origin_ns / publish_ns."""
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


def node(prefix: str, name: str) -> "iox.Node":
    """A node under the stack's iceoryx2 prefix (the built-in defaults
    otherwise, as the Rust side uses)."""
    config = iox.config.default()
    config.global_cfg.prefix = iox.FileName.new(prefix)
    return (
        iox.NodeBuilder.new()
        .name(iox.NodeName.new(name))
        .config(config)
        .create(iox.ServiceType.Ipc)
    )


def _pubsub(n: "iox.Node", name: str, payload, buffer: int, publishers: int, subscribers: int):
    return (
        n.service_builder(iox.ServiceName.new(name))
        .publish_subscribe(payload)
        .subscriber_max_buffer_size(buffer)
        .history_size(0)
        .max_publishers(publishers)
        .max_subscribers(subscribers)
        .enable_safe_overflow(True)
        .open_or_create()
    )


def frame_service(n: "iox.Node", name: str):
    """Opens (or creates) a LandmarkFrame service with the Rust side's QoS."""
    return _pubsub(n, name, LandmarkFrame, SUBSCRIBER_BUFFER, MAX_PUBLISHERS, MAX_SUBSCRIBERS)


def reset_service(n: "iox.Node"):
    """Opens (or creates) claploc/reset (ResetRequest, Qos::REPORTS)."""
    return _pubsub(
        n, RESET, ResetRequest, REPORTS_SUBSCRIBER_BUFFER, REPORTS_MAX_PUBLISHERS, REPORTS_MAX_SUBSCRIBERS
    )


def pose_service(n: "iox.Node"):
    """Opens (or creates) claploc/pose (FusedPose, Qos::STREAM)."""
    return _pubsub(
        n, POSE, FusedPose, STREAM_SUBSCRIBER_BUFFER, STREAM_MAX_PUBLISHERS, STREAM_MAX_SUBSCRIBERS
    )


def event_service(n: "iox.Node", name: str, ports: int = MAX_EVENT_PORTS):
    """Opens (or creates) the event service paired with `name` (`ports`:
    the data service's Qos::max_event_ports(); REPORTS_MAX_EVENT_PORTS for
    claploc/reset)."""
    return (
        n.service_builder(iox.ServiceName.new(name + NOTIFY_SUFFIX))
        .event()
        .max_notifiers(ports)
        .max_listeners(ports)
        .open_or_create()
    )
