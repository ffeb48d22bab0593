"""A real rclpy (ROS 2 Jazzy) node that the interop tests talk to; plain rclpy only.

- relays every type named in argv[1] (a JSON list): /interop/in/<Name> -> decoded by rclpy -> /interop/out/<Name>
- /interop/peer_now (builtin_interfaces/Time): its ROS clock (use_sim_time:=true, so it
  follows our /clock) every 50 ms of steady time; /interop/sim_ticks (std_msgs/UInt32):
  how often a 0.1 s timer on that sim-time clock has fired
- serves /interop/peer_trigger (std_srvs/Trigger)
- runs the JSON commands sent on /interop/cmd (std_msgs/String) one at a time, answering
  each on /interop/report (std_msgs/String, reliable, transient local, depth 100)
"""

import importlib
import json
import sys
import time

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

LATCHED = QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def cls_of(name):
    pkg, kind, cls = name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), cls)


class Peer(Node):
    def __init__(self, relay):
        super().__init__("jazzy_peer", namespace="/interop",
                         parameter_overrides=[Parameter("use_sim_time", value=True)])
        from builtin_interfaces.msg import Time
        from std_msgs.msg import String, UInt32
        from std_srvs.srv import Trigger
        self.String = String
        self.pending = []
        self.keep = []
        for name in relay:
            short = name.rsplit("/", 1)[1]
            pub = self.create_publisher(cls_of(name), f"/interop/out/{short}", 10)
            self.create_subscription(cls_of(name), f"/interop/in/{short}",
                                     lambda m, pub=pub: pub.publish(m), 10)
        self.report_pub = self.create_publisher(String, "/interop/report", LATCHED)
        self.create_subscription(String, "/interop/cmd",
                                 lambda m: self.pending.append(json.loads(m.data)), LATCHED)
        now_pub = self.create_publisher(Time, "/interop/peer_now", 10)
        self.create_timer(0.05, lambda: now_pub.publish(self.get_clock().now().to_msg()),
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        ticks_pub = self.create_publisher(UInt32, "/interop/sim_ticks", 10)
        self.ticks = 0

        def tick():
            self.ticks += 1
            ticks_pub.publish(UInt32(data=self.ticks))
        self.create_timer(0.1, tick)  # the node's clock: sim time
        self.create_service(Trigger, "/interop/peer_trigger", self.on_trigger)
        from rcl_interfaces.msg import ParameterDescriptor
        # the same read-only parameter as the interop probe's: `ros2 param` must treat
        # both alike
        self.declare_parameter("frame", "palm",
                               ParameterDescriptor(description="frame", read_only=True))

    def on_trigger(self, request, response):
        response.success, response.message = True, "peer"
        return response

    def report(self, **fields):
        self.report_pub.publish(self.String(data=json.dumps(fields)))

    def spin_for(self, seconds, until=lambda: False):
        end = time.monotonic() + seconds
        while time.monotonic() < end and not until():
            rclpy.spin_once(self, timeout_sec=0.02)

    # -- commands -------------------------------------------------------------------------
    def run(self, cmd):
        getattr(self, "op_" + cmd["op"])(cmd)

    def op_late_sub(self, cmd):
        """A transient-local subscription made now: how many latched samples it gets."""
        got = []
        qos = QoSProfile(depth=cmd["depth"], durability=DurabilityPolicy.TRANSIENT_LOCAL)
        sub = self.create_subscription(self.String, cmd["topic"], lambda m: got.append(m.data),
                                       qos)
        self.spin_for(3.0, lambda: len(got) >= cmd["depth"])
        self.spin_for(0.3)
        self.destroy_subscription(sub)
        self.report(op="late_sub", id=cmd["id"], data=got)

    def op_tl_pub(self, cmd):
        qos = QoSProfile(depth=cmd["depth"], durability=DurabilityPolicy.TRANSIENT_LOCAL)
        pub = self.create_publisher(self.String, cmd["topic"], qos)
        for i in range(cmd["count"]):
            pub.publish(self.String(data=f"tl{i}"))
        self.keep.append(pub)
        self.report(op="tl_pub", id=cmd["id"])

    def op_pub(self, cmd):
        """Publish `count` strings with the given reliability, 20 ms apart."""
        reliability = ReliabilityPolicy[cmd["reliability"].upper()]
        pub = self.create_publisher(self.String, cmd["topic"],
                                    QoSProfile(depth=10, reliability=reliability))
        # Publish once some reader has matched (discovery takes a moment on a busy host).
        self.spin_for(10.0, lambda: pub.get_subscription_count() > 0)
        for i in range(cmd["count"]):
            pub.publish(self.String(data=f"m{i}"))
            self.spin_for(0.02)
        self.keep.append(pub)
        self.report(op="pub", id=cmd["id"])

    def op_call(self, cmd):
        """Fresh clients that call as soon as the service is ready: replies received."""
        srv = cls_of(cmd["type"])
        replies = []
        for _ in range(cmd["times"]):
            client = self.create_client(srv, cmd["service"])
            deadline = time.monotonic() + 5.0
            # Poll tightly (rclpy's wait_for_service sleeps between checks), so the call
            # goes out the moment the service looks ready: the race rmw_cyclonedds covers.
            while not client.service_is_ready() and time.monotonic() < deadline:
                time.sleep(0.0002)
            if client.service_is_ready():
                future = client.call_async(srv.Request())
                rclpy.spin_until_future_complete(self, future, timeout_sec=2.0)
                if future.done() and future.result() is not None:
                    replies.append(future.result().message)
            self.destroy_client(client)
        self.report(op="call", id=cmd["id"], replies=replies)


def main():
    rclpy.init()
    peer = Peer(json.loads(sys.argv[1]))
    peer.report(op="ready")
    try:
        while rclpy.ok():
            rclpy.spin_once(peer, timeout_sec=0.05)
            while peer.pending:
                peer.run(peer.pending.pop(0))
    except KeyboardInterrupt:
        pass
    finally:
        peer.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
