"""A ROS 2 peer built on Eclipse Cyclone DDS (an independent DDS implementation) for `pqs live`.

Usage: cyclone_peer.py LOG --domain D [--expect-csv REPLAY_CSV] [--timeout S]

Reads the detections of a pqs-simulated log with mcap-ros2-support, publishes them one at a
time on `rt/detections` (type `vision_msgs::msg::dds_::Detection2DArray_`, XCDR1 as ROS 2
writes it), waits after each for the node's answer on `rt/pqs/region`
(`std_msgs::msg::dds_::String_`), and finally sends a reset on `rt/pqs/reset`
(`std_msgs::msg::dds_::Empty_`). With --expect-csv, the regions must equal the last column of
`pqs replay --csv`, frame for frame. Prints a one-line JSON summary; exits non-zero on failure.

Run it only inside a network namespace holding only `lo`, with CYCLONEDDS_URI restricting
Cyclone to `lo` without multicast (tests/python/cyclone_lo.xml): the test script does both.
"""

import argparse
import json
import sys
import time
from dataclasses import dataclass, field

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import final
from cyclonedds.idl.types import array, float32, float64, int32, sequence, uint8, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


# The ROS 2 messages as rosidl maps them to DDS: module `pkg::msg::dds_`, type `Name_`.
@final
@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@final
@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@final
@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@final
@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@final
@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@final
@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose = field(default_factory=Pose)
    covariance: array[float64, 36] = field(default_factory=lambda: [0.0] * 36)


@final
@dataclass
class ObjectHypothesis(IdlStruct, typename="vision_msgs::msg::dds_::ObjectHypothesis_"):
    class_id: str = ""
    score: float64 = 0.0


@final
@dataclass
class ObjectHypothesisWithPose(
    IdlStruct, typename="vision_msgs::msg::dds_::ObjectHypothesisWithPose_"
):
    hypothesis: ObjectHypothesis = field(default_factory=ObjectHypothesis)
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)


@final
@dataclass
class Point2D(IdlStruct, typename="vision_msgs::msg::dds_::Point2D_"):
    x: float64 = 0.0
    y: float64 = 0.0


@final
@dataclass
class Pose2D(IdlStruct, typename="vision_msgs::msg::dds_::Pose2D_"):
    position: Point2D = field(default_factory=Point2D)
    theta: float64 = 0.0


@final
@dataclass
class BoundingBox2D(IdlStruct, typename="vision_msgs::msg::dds_::BoundingBox2D_"):
    center: Pose2D = field(default_factory=Pose2D)
    size_x: float64 = 0.0
    size_y: float64 = 0.0


@final
@dataclass
class Detection2D(IdlStruct, typename="vision_msgs::msg::dds_::Detection2D_"):
    header: Header = field(default_factory=Header)
    results: sequence[ObjectHypothesisWithPose] = field(default_factory=list)
    bbox: BoundingBox2D = field(default_factory=BoundingBox2D)
    id: str = ""


@final
@dataclass
class Detection2DArray(IdlStruct, typename="vision_msgs::msg::dds_::Detection2DArray_"):
    header: Header = field(default_factory=Header)
    detections: sequence[Detection2D] = field(default_factory=list)


@final
@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str = ""


@final
@dataclass
class Empty(IdlStruct, typename="std_msgs::msg::dds_::Empty_"):
    structure_needs_at_least_one_member: uint8 = 0


@final
@dataclass
class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    label: str = ""
    size: uint32 = 0
    stride: uint32 = 0


@final
@dataclass
class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    dim: sequence[MultiArrayDimension] = field(default_factory=list)
    data_offset: uint32 = 0


@final
@dataclass
class Float64MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    layout: MultiArrayLayout = field(default_factory=MultiArrayLayout)
    data: sequence[float64] = field(default_factory=list)


@final
@dataclass
class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@final
@dataclass
class ColorRGBA(IdlStruct, typename="std_msgs::msg::dds_::ColorRGBA_"):
    r: float32 = 0.0
    g: float32 = 0.0
    b: float32 = 0.0
    a: float32 = 0.0


@final
@dataclass
class CompressedImage(IdlStruct, typename="sensor_msgs::msg::dds_::CompressedImage_"):
    header: Header = field(default_factory=Header)
    format: str = ""
    data: sequence[uint8] = field(default_factory=list)


@final
@dataclass
class UVCoordinate(IdlStruct, typename="visualization_msgs::msg::dds_::UVCoordinate_"):
    u: float32 = 0.0
    v: float32 = 0.0


@final
@dataclass
class MeshFile(IdlStruct, typename="visualization_msgs::msg::dds_::MeshFile_"):
    filename: str = ""
    data: sequence[uint8] = field(default_factory=list)


@final
@dataclass
class Marker(IdlStruct, typename="visualization_msgs::msg::dds_::Marker_"):
    header: Header = field(default_factory=Header)
    ns: str = ""
    id: int32 = 0
    type: int32 = 0
    action: int32 = 0
    pose: Pose = field(default_factory=Pose)
    scale: Point = field(default_factory=Point)
    color: ColorRGBA = field(default_factory=ColorRGBA)
    lifetime: Duration = field(default_factory=Duration)
    frame_locked: bool = False
    points: sequence[Point] = field(default_factory=list)
    colors: sequence[ColorRGBA] = field(default_factory=list)
    texture_resource: str = ""
    texture: CompressedImage = field(default_factory=CompressedImage)
    uv_coordinates: sequence[UVCoordinate] = field(default_factory=list)
    text: str = ""
    mesh_resource: str = ""
    mesh_file: MeshFile = field(default_factory=MeshFile)
    mesh_use_embedded_materials: bool = False


@final
@dataclass
class MarkerArray(IdlStruct, typename="visualization_msgs::msg::dds_::MarkerArray_"):
    markers: sequence[Marker] = field(default_factory=list)


def late_map(dp, reliable, timeout: float):
    """The map's markers as a reader created now, long after the node published them, gets
    them: reliable and transient local on both sides."""
    reader = DataReader(
        dp,
        Topic(dp, "rt/pqs/map", MarkerArray),
        qos=Qos(reliable, Policy.Durability.TransientLocal, Policy.History.KeepLast(1)),
    )
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        samples = reader.take(N=1)
        if samples:
            return samples[0]
        time.sleep(0.01)
    return None


# std_srvs/srv/Empty as rmw_cyclonedds carries it: the request id in-band, before the body
# (the client GUID's last 8 bytes, then the sequence number).
@final
@dataclass
class EmptyRequest(IdlStruct, typename="std_srvs::srv::dds_::Empty_Request_"):
    client_guid: array[uint8, 8] = field(default_factory=lambda: [0] * 8)
    sequence_high: int32 = 0
    sequence_low: uint32 = 0
    structure_needs_at_least_one_member: uint8 = 0


@final
@dataclass
class EmptyResponse(IdlStruct, typename="std_srvs::srv::dds_::Empty_Response_"):
    client_guid: array[uint8, 8] = field(default_factory=lambda: [0] * 8)
    sequence_high: int32 = 0
    sequence_low: uint32 = 0
    structure_needs_at_least_one_member: uint8 = 0


def header_of(h) -> Header:
    return Header(Time(h.stamp.sec, h.stamp.nanosec), h.frame_id)


def detections_of(log: str) -> list:
    """The log's detection messages (not the ground-truth boxes), converted, in order."""
    out = []
    topic = None
    with open(log, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, _message, m in reader.iter_decoded_messages():
            if schema.name != "vision_msgs/msg/Detection2DArray":
                continue
            if channel.topic.startswith("/pqs/ground_truth/"):
                continue
            topic = topic or channel.topic
            if channel.topic != topic:
                continue
            dets = []
            for d in m.detections:
                results = []
                for r in d.results:
                    p = r.pose.pose
                    results.append(
                        ObjectHypothesisWithPose(
                            ObjectHypothesis(r.hypothesis.class_id, r.hypothesis.score),
                            PoseWithCovariance(
                                Pose(
                                    Point(p.position.x, p.position.y, p.position.z),
                                    Quaternion(
                                        p.orientation.x,
                                        p.orientation.y,
                                        p.orientation.z,
                                        p.orientation.w,
                                    ),
                                ),
                                list(r.pose.covariance),
                            ),
                        )
                    )
                c = d.bbox.center
                dets.append(
                    Detection2D(
                        header_of(d.header),
                        results,
                        BoundingBox2D(
                            Pose2D(Point2D(c.position.x, c.position.y), c.theta),
                            d.bbox.size_x,
                            d.bbox.size_y,
                        ),
                        d.id,
                    )
                )
            out.append(Detection2DArray(header_of(m.header), dets))
    return out


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("log")
    parser.add_argument("--domain", type=int, required=True)
    parser.add_argument("--expect-csv")
    parser.add_argument("--timeout", type=float, default=20.0)
    parser.add_argument(
        "--call-reset-service",
        action="store_true",
        help="also call /pqs/reset (std_srvs/srv/Empty, the Cyclone request/reply mapping)",
    )
    args = parser.parse_args()

    messages = detections_of(args.log)
    assert messages, "no detections in the log"

    xcdr1 = Policy.DataRepresentation(use_cdrv0_representation=True)
    reliable = Policy.Reliability.Reliable(duration(milliseconds=100))
    dp = DomainParticipant(args.domain)
    det_topic = Topic(dp, "rt/detections", Detection2DArray)
    region_topic = Topic(dp, "rt/pqs/region", String)
    reset_topic = Topic(dp, "rt/pqs/reset", Empty)
    belief_topic = Topic(dp, "rt/pqs/belief", Float64MultiArray)
    belief_markers_reader = DataReader(
        dp,
        Topic(dp, "rt/pqs/belief/markers", MarkerArray),
        qos=Qos(reliable, Policy.History.KeepLast(100000)),
    )
    belief_reader = DataReader(
        dp, belief_topic, qos=Qos(reliable, Policy.History.KeepLast(100000))
    )
    writer = DataWriter(
        dp, det_topic, qos=Qos(reliable, Policy.History.KeepLast(100), xcdr1)
    )
    reset_writer = DataWriter(
        dp, reset_topic, qos=Qos(reliable, Policy.History.KeepLast(10), xcdr1)
    )
    reader = DataReader(
        dp,
        region_topic,
        qos=Qos(
            reliable,
            Policy.Durability.TransientLocal,
            Policy.History.KeepLast(100000),
        ),
    )

    deadline = time.monotonic() + args.timeout
    while not (
        writer.get_matched_subscriptions() and reader.get_matched_publications()
    ):
        if time.monotonic() > deadline:
            print("cyclone_peer: pqs live was not discovered", file=sys.stderr)
            return 1
        time.sleep(0.02)
    # Discovery of the node's readers by Cyclone does not mean the node has matched us yet.
    time.sleep(0.5)

    regions = []
    for i, m in enumerate(messages):
        writer.write(m)
        deadline = time.monotonic() + args.timeout
        got = None
        while got is None:
            samples = reader.take(N=1)
            if samples:
                got = samples[0].data
                break
            if time.monotonic() > deadline:
                print(f"cyclone_peer: no region for detection {i}", file=sys.stderr)
                return 1
            time.sleep(0.0002)
        regions.append(got)

    while not reset_writer.get_matched_subscriptions():
        if time.monotonic() > deadline:
            print("cyclone_peer: reset topic not matched", file=sys.stderr)
            return 1
        time.sleep(0.02)
    reset_writer.write(Empty())
    time.sleep(0.5)

    summary = {"sent": len(messages), "regions": len(regions)}
    beliefs = belief_reader.take(N=100000)
    summary["beliefs"] = len(beliefs)
    if not beliefs:
        print("cyclone_peer: no belief received", file=sys.stderr)
        return 1
    last = beliefs[-1]
    ids = last.layout.dim[0].label.split(",")
    if len(ids) != len(last.data) or not ids[0].startswith("R"):
        print(f"cyclone_peer: belief layout {last.layout} for {len(last.data)} entries", file=sys.stderr)
        return 1
    if abs(sum(last.data) - 1.0) > 1e-6:
        print(f"cyclone_peer: belief sums to {sum(last.data)}", file=sys.stderr)
        return 1
    if ids[max(range(len(ids)), key=lambda i: last.data[i])] != regions[-1]:
        print("cyclone_peer: the belief's best region is not the region published", file=sys.stderr)
        return 1
    belief_markers = belief_markers_reader.take(N=100000)
    summary["belief_markers"] = len(belief_markers)
    if not belief_markers or not any(m.ns == "belief" for b in belief_markers for m in b.markers):
        print("cyclone_peer: no belief markers received", file=sys.stderr)
        return 1
    late = late_map(dp, reliable, args.timeout)
    if late is None:
        print("cyclone_peer: a late reader of /pqs/map got nothing", file=sys.stderr)
        return 1
    kinds = {m.ns for m in late.markers}
    summary["map_markers"] = len(late.markers)
    labels = sum(m.ns == "region_labels" for m in late.markers)
    if not {"landmarks", "region_outlines", "region_labels"} <= kinds or labels != len(ids):
        print(f"cyclone_peer: map markers {kinds}, {labels} region labels", file=sys.stderr)
        return 1
    if args.call_reset_service:
        req_topic = Topic(dp, "rq/pqs/resetRequest", EmptyRequest)
        rep_topic = Topic(dp, "rr/pqs/resetReply", EmptyResponse)
        req_writer = DataWriter(
            dp, req_topic, qos=Qos(reliable, Policy.History.KeepLast(10), xcdr1)
        )
        rep_reader = DataReader(
            dp, rep_topic, qos=Qos(reliable, Policy.History.KeepLast(10))
        )
        deadline = time.monotonic() + args.timeout
        while not (
            req_writer.get_matched_subscriptions() and rep_reader.get_matched_publications()
        ):
            if time.monotonic() > deadline:
                print("cyclone_peer: reset service not matched", file=sys.stderr)
                return 1
            time.sleep(0.02)
        time.sleep(0.5)
        guid = list(range(1, 9))
        req_writer.write(EmptyRequest(guid, 0, 7, 0))
        answered = False
        while not answered:
            for sample in rep_reader.take(N=10):
                r = sample.data if hasattr(sample, "data") else sample
                answered = answered or (r.sequence_low == 7)
            if time.monotonic() > deadline:
                print("cyclone_peer: the reset service did not answer", file=sys.stderr)
                return 1
            time.sleep(0.005)
        summary["service_answered"] = True
    if args.expect_csv:
        with open(args.expect_csv) as f:
            expected = [line.rstrip("\n").rsplit(",", 1)[-1] for line in f.readlines()[1:]]
        diffs = [i for i, (a, b) in enumerate(zip(regions, expected)) if a != b]
        summary["differing_frames"] = len(diffs)
        if len(expected) != len(regions) or diffs:
            print(
                f"cyclone_peer: {len(diffs)} frames differ from replay "
                f"(first {diffs[:5]}), {len(regions)} vs {len(expected)} frames",
                file=sys.stderr,
            )
            print(json.dumps(summary))
            return 1
    assert all(r.startswith("R") for r in regions), regions[:10]
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
