"""ctypes mirrors of claploc's shared-memory messages and the service QoS.

Mirrors shared-types/src/lib.rs (`Header`, `Landmark`, `LandmarkFrame`,
type name "claploc::LandmarkFrameV2", 808 bytes) and
services/runtime/src/topics.rs (`Qos::FRAMES`): iceoryx2 compares only the
size, alignment and type name when a service is opened, so the sizes are
asserted here and the QoS below must stay equal to the Rust side's.
"""

import ctypes
import time

import iceoryx2 as iox

MAX_LANDMARKS = 32

# Labels (shared_types::Label).
LABELS = {"L": 0, "T": 1, "X": 2, "G": 3}

# Services (shared_types::names) and their paired event services.
DETECTIONS = "claploc/detections"
LANDMARKS = "claploc/landmarks"
NOTIFY_SUFFIX = "/notify"

# services/runtime/src/topics.rs, Qos::FRAMES
SUBSCRIBER_BUFFER = 80
MAX_PUBLISHERS = 2
MAX_SUBSCRIBERS = 8
# Qos::max_event_ports(): max(publishers + subscribers, 16)
MAX_EVENT_PORTS = max(MAX_PUBLISHERS + MAX_SUBSCRIBERS, 16)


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


assert ctypes.sizeof(Header) == 32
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


def frame_service(n: "iox.Node", name: str):
    """Opens (or creates) a LandmarkFrame service with the Rust side's QoS."""
    return (
        n.service_builder(iox.ServiceName.new(name))
        .publish_subscribe(LandmarkFrame)
        .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
        .history_size(0)
        .max_publishers(MAX_PUBLISHERS)
        .max_subscribers(MAX_SUBSCRIBERS)
        .enable_safe_overflow(True)
        .open_or_create()
    )


def event_service(n: "iox.Node", name: str):
    """Opens (or creates) the event service paired with `name`."""
    return (
        n.service_builder(iox.ServiceName.new(name + NOTIFY_SUFFIX))
        .event()
        .max_notifiers(MAX_EVENT_PORTS)
        .max_listeners(MAX_EVENT_PORTS)
        .open_or_create()
    )
