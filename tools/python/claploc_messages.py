"""ctypes mirrors of claploc's shared-memory messages and the service QoS.

Mirrors every message of shared-types/src/lib.rs (`MESSAGES`: ImuSample,
LegKinematics, LandmarkFrame, Odometry, Hypotheses, LocalEstimate,
GlobalEstimate, FusedPose, Particles, ResetRequest, Health, TruthPose, Progress,
Calibration; and
the types they nest, `TYPES`) and services/runtime/src/topics.rs
(`Qos::FRAMES`, `Qos::REPORTS`, `Qos::STREAM`): iceoryx2 compares only the
size, alignment and type name when a service is opened, so the sizes are
asserted here, and check_layouts.py compares every field's offset and size,
every type name and every constant with the Rust side's (`claploc layouts`;
tools/python/ci_check.sh and `cargo test -p claploc` run it). The QoS below
must stay equal to the Rust side's.

The module imports iceoryx2 only when a node or service is opened, so the
layouts can be checked (and the UDP forms used) without it.
"""

import ctypes
import struct
import time

MAX_LANDMARKS = 32
MAX_HYPOTHESES = 4096
MAX_FEET = 4
MAX_REJECT_REASONS = 16
SERVICE_NAME_LEN = 24
MAX_RESET_POSES = 4
MAX_COUNTED = 16
MAX_PARTICLE_SAMPLES = 128

# Labels (shared_types::Label).
LABELS = {"L": 0, "T": 1, "X": 2, "G": 3}

# Services (shared_types::names) and their paired event services.
IMU = "claploc/imu"
KINEMATICS = "claploc/kinematics"
DETECTIONS = "claploc/detections"
LANDMARKS = "claploc/landmarks"
ODOMETRY = "claploc/odometry"
RESET = "claploc/reset"
POSE = "claploc/pose"
HEALTH = "claploc/health"
CALIBRATION = "claploc/calibration"
PARTICLES = "claploc/particles"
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

# Status bits of Odometry.status (shared_types::odometry_status).
ODOMETRY_VALID = 1 << 0
ODOMETRY_FALLEN = 1 << 1
ODOMETRY_REINITIALISED = 1 << 2

# Status bits of Calibration.status (shared_types::calibration_status).
CALIBRATION_ENABLED = 1 << 0
CALIBRATION_FROZEN = 1 << 1
CALIBRATION_SCALE_LEARNED = 1 << 2
CALIBRATION_BEARING_LEARNED = 1 << 3
CALIBRATION_LATENCY_LEARNED = 1 << 4
CALIBRATION_TILT_LEARNED = 1 << 5

# The constants of `claploc layouts` by their names there.
CONSTANTS = {
    "MAX_LANDMARKS": MAX_LANDMARKS,
    "MAX_HYPOTHESES": MAX_HYPOTHESES,
    "MAX_FEET": MAX_FEET,
    "MAX_REJECT_REASONS": MAX_REJECT_REASONS,
    "SERVICE_NAME_LEN": SERVICE_NAME_LEN,
    "MAX_RESET_POSES": MAX_RESET_POSES,
    "MAX_COUNTED": MAX_COUNTED,
    "MAX_PARTICLE_SAMPLES": MAX_PARTICLE_SAMPLES,
    "ODOMETRY_VALID": ODOMETRY_VALID,
    "ODOMETRY_FALLEN": ODOMETRY_FALLEN,
    "ODOMETRY_REINITIALISED": ODOMETRY_REINITIALISED,
    "POSE_LOCALIZED": LOCALIZED,
    "POSE_ODOMETRY_ONLY": ODOMETRY_ONLY,
    "POSE_RESET": RESET_BIT,
    "POSE_NOT_LOCALIZED": NOT_LOCALIZED,
    "POSE_FALLEN": FALLEN_BIT,
    "POSE_CANDIDATES": CANDIDATES,
    "RESET_SET_POSE": SET_POSE,
    "RESET_OWN_HALF": OWN_HALF,
    "RESET_GLOBAL": GLOBAL,
    "RESET_FALLEN": FALLEN,
    "CALIBRATION_ENABLED": CALIBRATION_ENABLED,
    "CALIBRATION_FROZEN": CALIBRATION_FROZEN,
    "CALIBRATION_SCALE_LEARNED": CALIBRATION_SCALE_LEARNED,
    "CALIBRATION_BEARING_LEARNED": CALIBRATION_BEARING_LEARNED,
    "CALIBRATION_LATENCY_LEARNED": CALIBRATION_LATENCY_LEARNED,
    "CALIBRATION_TILT_LEARNED": CALIBRATION_TILT_LEARNED,
}


class Header(ctypes.Structure):
    """shared_types::Header: 4 x u64, 32 bytes."""

    TYPE_NAME = "claploc::HeaderV1"
    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("origin_ns", ctypes.c_uint64),
        ("publish_ns", ctypes.c_uint64),
    ]


class Landmark(ctypes.Structure):
    """shared_types::Landmark: 24 bytes."""

    TYPE_NAME = "claploc::LandmarkV1"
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

    TYPE_NAME = "claploc::LandmarkFrameV2"


class Pose2d(ctypes.Structure):
    """shared_types::Pose2d: x, y (m), theta (rad), 24 bytes."""

    TYPE_NAME = "claploc::Pose2dV1"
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

    TYPE_NAME = "claploc::ResetRequestV2"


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

    TYPE_NAME = "claploc::FusedPoseV1"


class ImuSample(ctypes.Structure):
    """shared_types::ImuSample: gyro (rad/s), specific force (m/s^2), body frame."""

    TYPE_NAME = "claploc::ImuSampleV1"
    _fields_ = [
        ("header", Header),
        ("gyro", ctypes.c_double * 3),
        ("accel", ctypes.c_double * 3),
    ]

    @classmethod
    def type_name(cls) -> str:
        """The Rust side's #[type_name]: iceoryx2 checks it on open."""
        return cls.TYPE_NAME


class Foot(ctypes.Structure):
    """shared_types::Foot: contact and has_cov 0 or 1, pos (m), cov (m^2)."""

    TYPE_NAME = "claploc::FootV1"
    _fields_ = [
        ("id", ctypes.c_uint8),
        ("contact", ctypes.c_uint8),
        ("has_cov", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 5),
        ("pos", ctypes.c_double * 3),
        ("cov", ctypes.c_double * 3),
    ]


class LegKinematics(ctypes.Structure):
    """shared_types::LegKinematics: the first `count` feet valid."""

    TYPE_NAME = "claploc::LegKinematicsV1"
    _fields_ = [
        ("header", Header),
        ("count", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("feet", Foot * MAX_FEET),
    ]

    @classmethod
    def type_name(cls) -> str:
        """The Rust side's #[type_name]: iceoryx2 checks it on open."""
        return cls.TYPE_NAME


class Odometry(ctypes.Structure):
    """shared_types::Odometry: the InEKF's state in its odometry frame."""

    TYPE_NAME = "claploc::OdometryV1"
    _fields_ = [
        ("header", Header),
        ("orientation", ctypes.c_double * 4),
        ("velocity", ctypes.c_double * 3),
        ("position", ctypes.c_double * 3),
        ("planar", Pose2d),
        ("planar_cov", ctypes.c_double * 9),
        ("status", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
    ]

    @classmethod
    def type_name(cls) -> str:
        """The Rust side's #[type_name]: iceoryx2 checks it on open."""
        return cls.TYPE_NAME


class Hypothesis(ctypes.Structure):
    """shared_types::Hypothesis: field-frame pose and weight."""

    TYPE_NAME = "claploc::HypothesisV1"
    _fields_ = [("pose", Pose2d), ("weight", ctypes.c_double)]


class Hypotheses(ctypes.Structure):
    """shared_types::Hypotheses: every pair hypothesis of one frame."""

    TYPE_NAME = "claploc::HypothesesV1"
    _fields_ = [
        ("header", Header),
        ("frame_seq", ctypes.c_uint64),
        ("odometry_at_frame", Pose2d),
        ("count", ctypes.c_uint32),
        ("truncated", ctypes.c_uint32),
        ("poses", Hypothesis * MAX_HYPOTHESES),
    ]

    @classmethod
    def type_name(cls) -> str:
        """The Rust side's #[type_name]: iceoryx2 checks it on open."""
        return cls.TYPE_NAME


class LocalEstimate(ctypes.Structure):
    """shared_types::LocalEstimate: the local cluster of one frame."""

    TYPE_NAME = "claploc::LocalEstimateV2"
    _fields_ = [
        ("header", Header),
        ("frame_seq", ctypes.c_uint64),
        ("pose", Pose2d),
        ("cov", ctypes.c_double * 9),
        ("prior", Pose2d),
        ("support", ctypes.c_uint32),
        ("total", ctypes.c_uint32),
        ("valid", ctypes.c_uint8),
        ("observations", ctypes.c_uint8),
        ("fitting", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 5),
    ]

    @classmethod
    def type_name(cls) -> str:
        """The Rust side's #[type_name]: iceoryx2 checks it on open."""
        return cls.TYPE_NAME


class GlobalEstimate(ctypes.Structure):
    """shared_types::GlobalEstimate: the K-means verifier's answer."""

    TYPE_NAME = "claploc::GlobalEstimateV2"
    _fields_ = [
        ("header", Header),
        ("centroids", Pose2d * 2),
        ("support", ctypes.c_uint32 * 2),
        ("chosen", ctypes.c_uint32),
        ("pooled", ctypes.c_uint32),
        ("valid", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 3),
        ("prior_support", ctypes.c_uint32),
    ]

    @classmethod
    def type_name(cls) -> str:
        """The Rust side's #[type_name]: iceoryx2 checks it on open."""
        return cls.TYPE_NAME


class Particles(ctypes.Structure):
    """shared_types::Particles: a subsample of fusion's particles (pose,
    weight), at fusion.particles_hz."""

    TYPE_NAME = "claploc::ParticlesV1"
    _fields_ = [
        ("header", Header),
        ("total", ctypes.c_uint32),
        ("count", ctypes.c_uint32),
        ("modes", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("samples", Hypothesis * MAX_PARTICLE_SAMPLES),
    ]

    @classmethod
    def type_name(cls) -> str:
        """The Rust side's #[type_name]: iceoryx2 checks it on open."""
        return cls.TYPE_NAME


class Health(ctypes.Structure):
    """shared_types::Health: one service's report, 1 Hz; `rejected` by the
    service's reason codes (docs/inputs.md)."""

    TYPE_NAME = "claploc::HealthV2"
    _fields_ = [
        ("header", Header),
        ("service", ctypes.c_uint8 * SERVICE_NAME_LEN),
        ("cycles", ctypes.c_uint64),
        ("deadline_misses", ctypes.c_uint64),
        ("worst_cycle_ns", ctypes.c_uint64),
        ("recent_worst_cycle_ns", ctypes.c_uint64),
        ("period_ns", ctypes.c_uint64),
        ("drops", ctypes.c_uint64),
        ("rejected", ctypes.c_uint64 * MAX_REJECT_REASONS),
        ("rss_bytes", ctypes.c_uint64),
        ("cpu_ns", ctypes.c_uint64),
    ]

    @classmethod
    def type_name(cls) -> str:
        """The Rust side's #[type_name]: iceoryx2 checks it on open."""
        return cls.TYPE_NAME

    def service_name(self) -> str:
        """The service name up to the first NUL."""
        return bytes(self.service).split(b"\0", 1)[0].decode("ascii", "replace")


class TruthPose(ctypes.Structure):
    """shared_types::TruthPose: the simulator's true pose."""

    TYPE_NAME = "claploc::TruthPoseV1"
    _fields_ = [("header", Header), ("pose", Pose2d)]

    @classmethod
    def type_name(cls) -> str:
        """The Rust side's #[type_name]: iceoryx2 checks it on open."""
        return cls.TYPE_NAME


class Calibration(ctypes.Structure):
    """shared_types::Calibration: the camera's online calibration (range
    scale, bearing offset rad, latency s, ground-projection tilt 1/m;
    applied and learned)."""

    TYPE_NAME = "claploc::CalibrationV2"
    _fields_ = [
        ("header", Header),
        ("applied", ctypes.c_double * 4),
        ("applied_std", ctypes.c_double * 4),
        ("estimate", ctypes.c_double * 4),
        ("estimate_std", ctypes.c_double * 4),
        ("sigma_factor", ctypes.c_double),
        ("frames_used", ctypes.c_uint64),
        ("batches", ctypes.c_uint32 * 4),
        ("status", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
    ]

    @classmethod
    def type_name(cls) -> str:
        """The Rust side's #[type_name]: iceoryx2 checks it on open."""
        return cls.TYPE_NAME


class Progress(ctypes.Structure):
    """shared_types::Progress: a service's counts in a lockstep replay."""

    TYPE_NAME = "claploc::ProgressV1"
    _fields_ = [
        ("header", Header),
        ("service", ctypes.c_uint8 * SERVICE_NAME_LEN),
        ("reads", ctypes.c_uint32),
        ("writes", ctypes.c_uint32),
        ("received", ctypes.c_uint64 * MAX_COUNTED),
        ("published", ctypes.c_uint64 * MAX_COUNTED),
    ]

    @classmethod
    def type_name(cls) -> str:
        """The Rust side's #[type_name]: iceoryx2 checks it on open."""
        return cls.TYPE_NAME


# Every message and every nested type, for check_layouts.py.
MESSAGES = [
    ImuSample,
    LegKinematics,
    LandmarkFrame,
    Odometry,
    Hypotheses,
    LocalEstimate,
    GlobalEstimate,
    FusedPose,
    Particles,
    ResetRequest,
    Health,
    TruthPose,
    Progress,
    Calibration,
]
TYPES = [Header, Pose2d, Foot, Landmark, Hypothesis]


assert ctypes.sizeof(Header) == 32
assert ctypes.sizeof(Pose2d) == 24
assert ctypes.sizeof(ResetRequest) == 160 and ctypes.alignment(ResetRequest) == 8
assert ResetRequest.count.offset == 36 and ResetRequest.poses.offset == 40
assert ResetRequest.spread.offset == 136
assert ctypes.sizeof(FusedPose) == 136 and FusedPose.status.offset == 128
assert ctypes.sizeof(Landmark) == 24 and Landmark.x.offset == 8
assert ctypes.sizeof(LandmarkFrame) == 808 and ctypes.alignment(LandmarkFrame) == 8
assert LandmarkFrame.count.offset == 32 and LandmarkFrame.landmarks.offset == 40
assert ctypes.sizeof(ImuSample) == 80 and ctypes.sizeof(LegKinematics) == 264
assert ctypes.sizeof(Odometry) == 216 and ctypes.sizeof(Health) == 248
assert ctypes.sizeof(Hypotheses) == 131144 and ctypes.sizeof(Progress) == 320
assert ctypes.sizeof(LocalEstimate) == 176 and ctypes.sizeof(GlobalEstimate) == 104
assert ctypes.sizeof(TruthPose) == 56 and ctypes.sizeof(Particles) == 4144
assert ctypes.sizeof(Calibration) == 200


def _iox():
    """The iceoryx2 package, imported when a node or service is opened."""
    import iceoryx2

    return iceoryx2


def monotonic_ns() -> int:
    """CLOCK_MONOTONIC ns, the clock of Header.origin_ns / publish_ns."""
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


def node(prefix: str, name: str) -> "iox.Node":
    """A node under the stack's iceoryx2 prefix (the built-in defaults
    otherwise, as the Rust side uses)."""
    iox = _iox()
    config = iox.config.default()
    config.global_cfg.prefix = iox.FileName.new(prefix)
    return (
        iox.NodeBuilder.new()
        .name(iox.NodeName.new(name))
        .config(config)
        .create(iox.ServiceType.Ipc)
    )


def _pubsub(n: "iox.Node", name: str, payload, buffer: int, publishers: int, subscribers: int):
    iox = _iox()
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
    iox = _iox()
    return (
        n.service_builder(iox.ServiceName.new(name + NOTIFY_SUFFIX))
        .event()
        .max_notifiers(ports)
        .max_listeners(ports)
        .open_or_create()
    )


def stream_service(n: "iox.Node", name: str, payload):
    """Opens (or creates) a 500 Hz stream (claploc/imu, claploc/kinematics,
    claploc/odometry, claploc/pose: Qos::STREAM) of `payload`."""
    return _pubsub(n, name, payload, STREAM_SUBSCRIBER_BUFFER, STREAM_MAX_PUBLISHERS, STREAM_MAX_SUBSCRIBERS)


def calibration_service(n: "iox.Node"):
    """Opens (or creates) claploc/calibration (Calibration, Qos::REPORTS)."""
    return _pubsub(
        n, CALIBRATION, Calibration, REPORTS_SUBSCRIBER_BUFFER, REPORTS_MAX_PUBLISHERS, REPORTS_MAX_SUBSCRIBERS
    )


def health_service(n: "iox.Node"):
    """Opens (or creates) claploc/health (Health, Qos::REPORTS)."""
    return _pubsub(
        n, HEALTH, Health, REPORTS_SUBSCRIBER_BUFFER, REPORTS_MAX_PUBLISHERS, REPORTS_MAX_SUBSCRIBERS
    )


# ---- the UDP forms of the intake (docs/inputs.md, tools/c/claploc.h) ----

UDP_IMU_MAGIC = b"CLPI"
UDP_KINEMATICS_MAGIC = b"CLPK"


def udp_imu(t: float, gyro, accel) -> bytes:
    """The binary IMU datagram (64 bytes, little endian): t (s), gyro
    (rad/s), specific force (m/s^2), body frame."""
    return struct.pack("<4sB3xd3d3d", UDP_IMU_MAGIC, 1, t, *gyro, *accel)


def udp_kinematics(t: float, feet) -> bytes:
    """The binary kinematics datagram (16 + 56 n bytes): `feet` a list of
    (id, contact, pos, cov or None)."""
    b = struct.pack("<4sBxHd", UDP_KINEMATICS_MAGIC, 1, len(feet), t)
    for foot_id, contact, pos, cov in feet:
        b += struct.pack(
            "<BBB5x3d3d", foot_id, 1 if contact else 0, 0 if cov is None else 1, *pos, *(cov or (0.0, 0.0, 0.0))
        )
    return b
