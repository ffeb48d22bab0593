"""A DDS participant that does not use hand_runtime: hand-written IdlStructs, ROS 2 names.

    plain_cyclone_peer.py listen   # print the first rt/hand/joint_states sample as JSON
    plain_cyclone_peer.py talk     # publish rt/hand/cmd JointStates for 20 s
    plain_cyclone_peer.py call     # call service /hand/sim/reset (std_srvs/Trigger)
"""

import json
import sys
import time
from dataclasses import dataclass, field

from cyclonedds.core import Qos, Policy
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.idl import IdlStruct, types
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration
import os

LOOPBACK = (
    '<CycloneDDS><Domain Id="any"><General><Interfaces><NetworkInterface name="lo" '
    'multicast="false"/></Interfaces><AllowMulticast>false</AllowMulticast></General>'
    '<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>64'
    '</MaxAutoParticipantIndex><Peers><Peer address="127.0.0.1"/></Peers></Discovery>'
    '</Domain></CycloneDDS>'
)


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: types.int32 = 0
    nanosec: types.uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header = field(default_factory=Header)
    name: types.sequence[str] = field(default_factory=list)
    position: types.sequence[types.float64] = field(default_factory=list)
    velocity: types.sequence[types.float64] = field(default_factory=list)
    effort: types.sequence[types.float64] = field(default_factory=list)


@dataclass
class TriggerRequest(IdlStruct, typename="std_srvs::srv::dds_::Trigger_Request_"):
    guid: types.uint64 = 0
    seq: types.int64 = 0
    structure_needs_at_least_one_member: types.uint8 = 0


@dataclass
class TriggerResponse(IdlStruct, typename="std_srvs::srv::dds_::Trigger_Response_"):
    guid: types.uint64 = 0
    seq: types.int64 = 0
    success: bool = False
    message: str = ""


def main(mode: str) -> None:
    domain_id = int(os.environ["ROS_DOMAIN_ID"])
    # The test session's discovery tag (root conftest.py), or this peer is never found.
    tag = os.environ.get("HAND_TEST_DDS_TAG")
    config = LOOPBACK.replace("</Discovery>", f"<Tag>{tag}</Tag></Discovery>") if tag \
        else LOOPBACK
    domain = Domain(domain_id, config)  # noqa: F841 - keeps the configured domain alive
    dp = DomainParticipant(domain_id)
    qos = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)),
              Policy.History.KeepLast(10))
    if mode == "listen":
        reader = DataReader(dp, Topic(dp, "rt/hand/joint_states", JointState), qos=qos)
        deadline = time.time() + 20
        while time.time() < deadline:
            for s in reader.take(N=1):
                print(json.dumps({"name": s.name, "position": list(s.position),
                                  "frame_id": s.header.frame_id, "sec": s.header.stamp.sec}))
                return
            time.sleep(0.01)
        sys.exit(1)
    if mode == "talk":
        writer = DataWriter(dp, Topic(dp, "rt/hand/cmd", JointState), qos=qos)
        deadline = time.time() + 20
        while time.time() < deadline:
            writer.write(JointState(header=Header(Time(7, 8), "plain"), name=["a", "b"],
                                    position=[0.5, -1.5]))
            time.sleep(0.05)
        return
    if mode == "call":
        writer = DataWriter(dp, Topic(dp, "rq/hand/sim/resetRequest", TriggerRequest), qos=qos)
        reader = DataReader(dp, Topic(dp, "rr/hand/sim/resetReply", TriggerResponse), qos=qos)
        deadline = time.time() + 20
        while time.time() < deadline:
            writer.write(TriggerRequest(guid=4242, seq=17))
            time.sleep(0.1)
            for r in reader.take(N=10):
                print(json.dumps({"guid": r.guid, "seq": r.seq, "success": r.success,
                                  "message": r.message}))
                return
        sys.exit(1)


if __name__ == "__main__":
    main(sys.argv[1])
