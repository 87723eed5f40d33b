"""An independent ROS 2 client for `claploc ros2`'s tests: the Eclipse
Cyclone DDS Python binding (`cyclonedds` from PyPI, the DDS of
rmw_cyclonedds), with the ROS 2 messages written here as IDL structs under
ROS 2's DDS type names (`geometry_msgs::msg::dds_::PoseWithCovarianceStamped_`)
and topic names (`rt/claploc/pose`, service `rq/...Request`, `rr/...Reply`).
Nothing of claploc's own code is used.

Driven line by line over stdin, it answers on stdout (one line each):

  wait_poses N TIMEOUT     N PoseWithCovarianceStamped from /claploc/pose:
                           "pose {json}" each, then "poses done"
  wait_tf N TIMEOUT        N TFMessage from /tf: "tf {json}" each, then "tf done"
  initialpose X Y YAW VX VY VYAW
                           one /initialpose (frame map) with those variances
  markings KIND            a MarkingArray on /soccer_vision_3d/markings stamped
                           now, and (KIND good) its GoalpostArray: KIND good, an
                           L with rays, a T without, a post; wrong_frame (frame
                           "camera"); nan (an L at NaN); truncated (a message
                           of the MarkingArray type name that is too short)
  relocalize TIMEOUT       calls /reinitialize_global_localization
                           (std_srvs/srv/Empty, rmw_cyclonedds' request
                           header): "reply" when answered
  wait_diagnostics TIMEOUT one DiagnosticArray: "diagnostics {json}"
  intersections N RATE R X Y [R X Y ...]
                           N MarkingArrays at RATE Hz, stamped now, of the
                           intersections with R rays (2 L, 3 T, 4 X, no rays
                           given) at X Y in base_footprint: "sent intersections"
  wait_pile N TIMEOUT      N non-empty PoseArrays from /claploc/pile: "pile
                           {json}" each, then "pile done"
  walk N RATE GZ           a standing robot turning at GZ rad/s: /tf_static
                           (base_link -> imu_link, the knees -> the soles), then
                           N times at RATE Hz a sensor_msgs/Imu (frame
                           imu_link, stamped now), the knees on /tf and a
                           biped_interfaces/Phase (DOUBLE_STANCE for the first
                           half, LEFT_STANCE after): "sent walk {json}" with
                           each Imu's and /tf's stamp and CLOCK_MONOTONIC at
                           its write
  bad_sensors              an Imu in frame "base_link", one with a NaN rate, one
                           5 s old, one truncated (a header under the Imu type
                           name), a Phase of 7, a /tf with a NaN translation,
                           each a few times: "sent bad_sensors"
  quit

  python ros2_client.py --domain ID
"""

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass, field
from typing import List

from cyclonedds.core import InstanceState, Policy, Qos, ReadCondition, SampleState, ViewState, WaitSet
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float32, float64, int32, int64, sequence, uint8, uint32, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class PoseArray(IdlStruct, typename="geometry_msgs::msg::dds_::PoseArray_"):
    header: Header = field(default_factory=Header)
    poses: sequence[Pose] = field(default_factory=list)


@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose = field(default_factory=Pose)
    covariance: array[float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
class PoseWithCovarianceStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovarianceStamped_"):
    header: Header = field(default_factory=Header)
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)


@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@dataclass
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)


@dataclass
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: sequence[TransformStamped] = field(default_factory=list)


@dataclass
class KeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    key: str = ""
    value: str = ""


@dataclass
class DiagnosticStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    level: uint8 = 0
    name: str = ""
    message: str = ""
    hardware_id: str = ""
    values: sequence[KeyValue] = field(default_factory=list)


@dataclass
class DiagnosticArray(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    header: Header = field(default_factory=Header)
    status: sequence[DiagnosticStatus] = field(default_factory=list)


@dataclass
class Confidence(IdlStruct, typename="soccer_vision_attribute_msgs::msg::dds_::Confidence_"):
    confidence: float32 = -1.0


@dataclass
class MarkingEllipse(IdlStruct, typename="soccer_vision_3d_msgs::msg::dds_::MarkingEllipse_"):
    diameter: float64 = 0.0
    center: Pose = field(default_factory=Pose)
    confidence: Confidence = field(default_factory=Confidence)


@dataclass
class MarkingIntersection(IdlStruct, typename="soccer_vision_3d_msgs::msg::dds_::MarkingIntersection_"):
    center: Point = field(default_factory=Point)
    num_rays: int32 = 0
    rays: sequence[Vector3] = field(default_factory=list)
    confidence: Confidence = field(default_factory=Confidence)


@dataclass
class MarkingSegment(IdlStruct, typename="soccer_vision_3d_msgs::msg::dds_::MarkingSegment_"):
    start: Point = field(default_factory=Point)
    end: Point = field(default_factory=Point)
    confidence: Confidence = field(default_factory=Confidence)


@dataclass
class MarkingArray(IdlStruct, typename="soccer_vision_3d_msgs::msg::dds_::MarkingArray_"):
    header: Header = field(default_factory=Header)
    ellipses: sequence[MarkingEllipse] = field(default_factory=list)
    intersections: sequence[MarkingIntersection] = field(default_factory=list)
    segments: sequence[MarkingSegment] = field(default_factory=list)


@dataclass
class TruncatedMarkingArray(IdlStruct, typename="soccer_vision_3d_msgs::msg::dds_::MarkingArray_"):
    """The MarkingArray's type name over a header alone: a message of the
    wrong size for the type, as a broken or mismatched publisher sends."""
    header: Header = field(default_factory=Header)


@dataclass
class BoundingBox3D(IdlStruct, typename="vision_msgs::msg::dds_::BoundingBox3D_"):
    center: Pose = field(default_factory=Pose)
    size: Vector3 = field(default_factory=Vector3)


@dataclass
class GoalpostAttributes(IdlStruct, typename="soccer_vision_attribute_msgs::msg::dds_::Goalpost_"):
    side: uint8 = 0
    team: uint8 = 0


@dataclass
class Goalpost(IdlStruct, typename="soccer_vision_3d_msgs::msg::dds_::Goalpost_"):
    bb: BoundingBox3D = field(default_factory=BoundingBox3D)
    attributes: GoalpostAttributes = field(default_factory=GoalpostAttributes)
    confidence: Confidence = field(default_factory=Confidence)


@dataclass
class GoalpostArray(IdlStruct, typename="soccer_vision_3d_msgs::msg::dds_::GoalpostArray_"):
    header: Header = field(default_factory=Header)
    posts: sequence[Goalpost] = field(default_factory=list)


@dataclass
class Imu(IdlStruct, typename="sensor_msgs::msg::dds_::Imu_"):
    header: Header = field(default_factory=Header)
    orientation: Quaternion = field(default_factory=Quaternion)
    orientation_covariance: array[float64, 9] = field(default_factory=lambda: [0.0] * 9)
    angular_velocity: Vector3 = field(default_factory=Vector3)
    angular_velocity_covariance: array[float64, 9] = field(default_factory=lambda: [0.0] * 9)
    linear_acceleration: Vector3 = field(default_factory=Vector3)
    linear_acceleration_covariance: array[float64, 9] = field(default_factory=lambda: [0.0] * 9)


@dataclass
class TruncatedImu(IdlStruct, typename="sensor_msgs::msg::dds_::Imu_"):
    """The Imu's type name over a header alone (a message of the wrong size)."""
    header: Header = field(default_factory=Header)


@dataclass
class Phase(IdlStruct, typename="biped_interfaces::msg::dds_::Phase_"):
    header: Header = field(default_factory=Header)
    phase: int32 = 0


LEFT_STANCE, RIGHT_STANCE, DOUBLE_STANCE = 0, 1, 2

# The standing robot of `walk`: the IMU 0.1 m above base_link, the knees
# 0.3 m below the hips, the soles 0.3 m below the knees and 0.02 m ahead.
# The soles in imu_link are then (0.02, +-0.1, -0.7).
IMU_IN_BASE = (0.0, 0.0, 0.1)
KNEES_IN_BASE = {"l_knee": (0.0, 0.1, -0.3), "r_knee": (0.0, -0.1, -0.3)}
SOLES_IN_KNEES = {"l_sole": ("l_knee", (0.02, 0.0, -0.3)), "r_sole": ("r_knee", (0.02, 0.0, -0.3))}


def transform(parent: str, child: str, xyz, stamp: "Time") -> "TransformStamped":
    return TransformStamped(
        header=Header(stamp=stamp, frame_id=parent), child_frame_id=child,
        transform=Transform(translation=Vector3(x=xyz[0], y=xyz[1], z=xyz[2])))


# std_srvs/srv/Empty as rmw_cyclonedds puts it on DDS: the request header
# (the client's GUID's last 8 bytes, a sequence number) before the payload,
# whose one member stands for the empty structure.
@dataclass
class EmptyRequest(IdlStruct, typename="std_srvs::srv::dds_::Empty_Request_"):
    client_guid: uint64 = 0
    sequence_number: int64 = 0
    structure_needs_at_least_one_member: uint8 = 0


@dataclass
class EmptyResponse(IdlStruct, typename="std_srvs::srv::dds_::Empty_Response_"):
    client_guid: uint64 = 0
    sequence_number: int64 = 0
    structure_needs_at_least_one_member: uint8 = 0


def qos(reliable: bool, depth: int, transient_local: bool = False) -> Qos:
    return Qos(
        Policy.Reliability.Reliable(duration(milliseconds=100)) if reliable else Policy.Reliability.BestEffort,
        Policy.Durability.TransientLocal if transient_local else Policy.Durability.Volatile,
        Policy.History.KeepLast(depth),
        # plain CDR, as ROS 2's middlewares write
        Policy.DataRepresentation(use_cdrv0_representation=True),
    )


def yaw_of(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def stamp_ns(t: Time) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


def now_time() -> Time:
    ns = time.time_ns()
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def say(line: str) -> None:
    print(line, flush=True)


def wait_matched(writer: DataWriter, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if writer.get_matched_subscriptions():
            return True
        time.sleep(0.02)
    return False


def take_n(dp, reader: DataReader, n: int, timeout: float):
    """N samples, each with CLOCK_MONOTONIC when it was taken: the reader
    is waited on (a WaitSet), so that the time is the arrival's."""
    out = []
    end = time.monotonic() + timeout
    waitset = WaitSet(dp)
    condition = ReadCondition(reader, SampleState.Any | ViewState.Any | InstanceState.Any)
    waitset.attach(condition)
    while len(out) < n and time.monotonic() < end:
        waitset.wait(duration(milliseconds=50))
        got = reader.take(N=n - len(out))
        now = time.monotonic_ns()
        out.extend((s, now) for s in got if s is not None)
    waitset.detach(condition)
    return out


def sleep_until(t: float) -> None:
    d = t - time.monotonic()
    if d > 0:
        time.sleep(d)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--domain", type=int, required=True)
    args = ap.parse_args()

    dp = DomainParticipant(args.domain)

    def topic(cls, name):
        return Topic(dp, name, cls)

    poses = DataReader(dp, topic(PoseWithCovarianceStamped, "rt/claploc/pose"), qos=qos(True, 100))
    tf = DataReader(dp, topic(TFMessage, "rt/tf"), qos=qos(True, 100))
    diagnostics = DataReader(dp, topic(DiagnosticArray, "rt/diagnostics"), qos=qos(True, 10))
    pile = DataReader(dp, topic(PoseArray, "rt/claploc/pile"), qos=qos(True, 10))
    initialpose = DataWriter(dp, topic(PoseWithCovarianceStamped, "rt/initialpose"), qos=qos(True, 10))
    markings = DataWriter(dp, topic(MarkingArray, "rt/soccer_vision_3d/markings"), qos=qos(False, 5))
    goalposts = DataWriter(dp, topic(GoalpostArray, "rt/soccer_vision_3d/goalposts"), qos=qos(False, 5))
    truncated = None
    imu = DataWriter(dp, topic(Imu, "rt/imu/data"), qos=qos(False, 100))
    phase = DataWriter(dp, topic(Phase, "rt/walk_support_state"), qos=qos(False, 10))
    tf_out = DataWriter(dp, topic(TFMessage, "rt/tf"), qos=qos(True, 100))
    tf_static = DataWriter(dp, topic(TFMessage, "rt/tf_static"), qos=qos(True, 100, transient_local=True))
    truncated_imu = None
    request = DataWriter(
        dp, topic(EmptyRequest, "rq/reinitialize_global_localizationRequest"), qos=qos(True, 10))
    reply = DataReader(
        dp, topic(EmptyResponse, "rr/reinitialize_global_localizationReply"), qos=qos(True, 10))
    guid = 0x0123456789ABCDEF
    seq = 0
    say("ready")

    for line in sys.stdin:
        words = line.split()
        if not words:
            continue
        cmd = words[0]
        if cmd == "quit":
            break
        if cmd == "wait_poses":
            got = take_n(dp, poses, int(words[1]), float(words[2]))
            for m, at in got:
                p = m.pose.pose
                say("pose " + json.dumps({
                    "received_mono_ns": at,
                    "stamp_ns": stamp_ns(m.header.stamp),
                    "frame": m.header.frame_id,
                    "x": p.position.x, "y": p.position.y, "z": p.position.z,
                    "yaw": yaw_of(p.orientation),
                    "qnorm": math.sqrt(p.orientation.x ** 2 + p.orientation.y ** 2
                                       + p.orientation.z ** 2 + p.orientation.w ** 2),
                    "cov": list(m.pose.covariance),
                }))
            say(f"poses done {len(got)}")
        elif cmd == "wait_tf":
            got = take_n(dp, tf, int(words[1]), float(words[2]))
            for m, _ in got:
                say("tf " + json.dumps([{
                    "stamp_ns": stamp_ns(t.header.stamp),
                    "parent": t.header.frame_id,
                    "child": t.child_frame_id,
                    "x": t.transform.translation.x,
                    "y": t.transform.translation.y,
                    "yaw": yaw_of(t.transform.rotation),
                } for t in m.transforms]))
            say(f"tf done {len(got)}")
        elif cmd == "initialpose":
            x, y, yaw, vx, vy, vyaw = map(float, words[1:7])
            if not wait_matched(initialpose, 20.0):
                say("error: /initialpose: no subscription matched")
                continue
            m = PoseWithCovarianceStamped()
            m.header = Header(stamp=now_time(), frame_id="map")
            m.pose.pose.position = Point(x=x, y=y)
            m.pose.pose.orientation = Quaternion(z=math.sin(yaw / 2), w=math.cos(yaw / 2))
            cov = [0.0] * 36
            cov[0], cov[7], cov[35] = vx, vy, vyaw
            m.pose.covariance = cov
            initialpose.write(m)
            say("sent initialpose")
        elif cmd == "markings":
            kind = words[1]
            if not (wait_matched(markings, 20.0) and wait_matched(goalposts, 20.0)):
                say("error: detections: no subscription matched")
                continue
            stamp = now_time()
            if kind == "truncated":
                if truncated is None:
                    # another participant: one holds one type per topic name
                    dp2 = DomainParticipant(args.domain)
                    truncated = DataWriter(
                        dp2, Topic(dp2, "rt/soccer_vision_3d/markings", TruncatedMarkingArray),
                        qos=qos(False, 5))
                    wait_matched(truncated, 20.0)
                    # best effort: the bridge's reader may match this new
                    # participant later than it matched the reader; a sample
                    # written before that is lost, so give discovery time and
                    # send a few (each one is counted)
                    time.sleep(1.0)
                for _ in range(3):
                    truncated.write(TruncatedMarkingArray(header=Header(stamp=stamp, frame_id="base_footprint")))
                    time.sleep(0.1)
                say("sent markings")
                continue
            frame = "camera" if kind == "wrong_frame" else "base_footprint"
            lx = math.nan if kind == "nan" else 2.0
            m = MarkingArray(header=Header(stamp=stamp, frame_id=frame))
            m.intersections = [
                MarkingIntersection(
                    center=Point(x=lx, y=1.0), num_rays=2,
                    rays=[Vector3(x=1.0, y=0.0), Vector3(x=0.0, y=1.0)],
                    confidence=Confidence(0.9)),
                MarkingIntersection(center=Point(x=3.0, y=-0.5), num_rays=3),
            ]
            markings.write(m)
            if kind == "good":
                g = GoalpostArray(header=Header(stamp=stamp, frame_id=frame))
                post = Goalpost()
                post.bb.center.position = Point(x=4.5, y=0.75, z=0.4)
                post.confidence = Confidence(0.8)
                g.posts = [post]
                goalposts.write(g)
            say(f"sent markings {stamp_ns(stamp)}")
        elif cmd == "intersections":
            n, rate = int(words[1]), float(words[2])
            spec = [float(w) for w in words[3:]]
            if not wait_matched(markings, 20.0):
                say("error: intersections: no subscription matched")
                continue
            start = time.monotonic()
            for i in range(n):
                sleep_until(start + i / rate)
                m = MarkingArray(header=Header(stamp=now_time(), frame_id="base_footprint"))
                m.intersections = [
                    MarkingIntersection(center=Point(x=spec[k + 1], y=spec[k + 2]), num_rays=int(spec[k]),
                                        confidence=Confidence(0.9))
                    for k in range(0, len(spec) - 2, 3)]
                markings.write(m)
            say("sent intersections")
        elif cmd == "wait_pile":
            n, timeout = int(words[1]), float(words[2])
            got = []
            end = time.monotonic() + timeout
            while len(got) < n and time.monotonic() < end:
                for m, _ in take_n(dp, pile, 1, max(0.0, end - time.monotonic())):
                    if m.poses:
                        got.append(m)
            for m in got:
                say("pile " + json.dumps({
                    "stamp_ns": stamp_ns(m.header.stamp),
                    "frame": m.header.frame_id,
                    "poses": [[p.position.x, p.position.y, yaw_of(p.orientation)] for p in m.poses],
                }))
            say(f"pile done {len(got)}")
        elif cmd == "relocalize":
            timeout = float(words[1])
            if not wait_matched(request, 20.0):
                say("error: relocalize: no server matched")
                continue
            # the reply writer must have matched this reader too
            end = time.monotonic() + timeout
            while time.monotonic() < end and not reply.get_matched_publications():
                time.sleep(0.02)
            seq += 1
            request.write(EmptyRequest(client_guid=guid, sequence_number=seq))
            answered = False
            while time.monotonic() < end and not answered:
                for r in reply.take(N=10):
                    if r is not None and r.sequence_number == seq and r.client_guid == guid:
                        answered = True
                time.sleep(0.01)
            say("reply" if answered else "error: no reply")
        elif cmd == "wait_diagnostics":
            got = take_n(dp, diagnostics, 1, float(words[1]))
            if got:
                m = got[0][0]
                say("diagnostics " + json.dumps([{
                    "level": s.level, "name": s.name, "message": s.message,
                    "values": {kv.key: kv.value for kv in s.values},
                } for s in m.status]))
            else:
                say("error: no diagnostics")
        elif cmd == "walk":
            n, rate, gz = int(words[1]), float(words[2]), float(words[3])
            if not all(wait_matched(w, 20.0) for w in (imu, phase, tf_out, tf_static)):
                say("error: walk: no subscription matched")
                continue
            # best effort: the bridge's readers may match a moment after this
            # writer matched them; samples before that are lost
            time.sleep(1.0)
            stamp = now_time()
            statics = [transform("base_link", "imu_link", IMU_IN_BASE, stamp)]
            statics += [transform(k, s_, xyz, stamp) for s_, (k, xyz) in SOLES_IN_KNEES.items()]
            tf_static.write(TFMessage(transforms=statics))
            sent = {"imu": [], "tf": []}
            start = time.monotonic()
            for i in range(n):
                sleep_until(start + i / rate)
                stamp = now_time()
                ph = DOUBLE_STANCE if i < n // 2 else LEFT_STANCE
                phase.write(Phase(header=Header(stamp=stamp), phase=ph))
                sent["tf"].append([stamp_ns(stamp), time.monotonic_ns()])
                tf_out.write(TFMessage(transforms=[
                    transform("base_link", k, xyz, stamp) for k, xyz in KNEES_IN_BASE.items()]))
                m = Imu(header=Header(stamp=stamp, frame_id="imu_link"))
                m.angular_velocity = Vector3(z=gz)
                m.linear_acceleration = Vector3(z=9.80665)
                m.orientation_covariance = [-1.0] + [0.0] * 8
                sent["imu"].append([stamp_ns(stamp), time.monotonic_ns()])
                imu.write(m)
            say("sent walk " + json.dumps(sent))
        elif cmd == "bad_sensors":
            if truncated_imu is None:
                dp3 = DomainParticipant(args.domain)
                truncated_imu = DataWriter(dp3, Topic(dp3, "rt/imu/data", TruncatedImu), qos=qos(False, 5))
                wait_matched(truncated_imu, 20.0)
                time.sleep(1.0)
            for _ in range(3):
                stamp = now_time()
                for frame, gz, age in (("base_link", 0.0, 0), ("imu_link", math.nan, 0),
                                       ("imu_link", 0.0, 5_000_000_000)):
                    ns = stamp_ns(stamp) - age
                    m = Imu(header=Header(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000),
                                          frame_id=frame))
                    m.angular_velocity = Vector3(z=gz)
                    m.linear_acceleration = Vector3(z=9.80665)
                    imu.write(m)
                truncated_imu.write(TruncatedImu(header=Header(stamp=stamp, frame_id="imu_link")))
                phase.write(Phase(header=Header(stamp=stamp), phase=7))
                tf_out.write(TFMessage(transforms=[transform("base_link", "junk", (math.nan, 0.0, 0.0), stamp)]))
                time.sleep(0.1)
            say("sent bad_sensors")
        else:
            say(f"error: unknown command {cmd!r}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
