"""The human demonstrator seen by a simulated Kinect v1, with its ground truth.

Publishes, every frame and with one stamp: /camera/rgb/image_raw (rgb8),
/camera/depth_registered/image_raw (16UC1, mm, 0 = no depth), /camera/rgb/camera_info
(the intrinsics the images were rendered with), /diagnostics once a second (frames
published, rendered and late), and in the node's namespace (/hand by
default) demonstrator/joint_states (the 22 human joints, rad, rad/s) and
demonstrator/markers (visualization_msgs/MarkerArray: the 22 true marker points in
frame camera_rgb_optical_frame, id = index in the marker order, text = marker name,
colour = the marker's colour). First (calibration_s > 0, from the first camera
subscriber on) the calibration phase a capture node without a subject skeleton needs:
the flat, open hand held still, then finger motion; then the grasp.
Renders offscreen with MuJoCo on Mesa (MUJOCO_GL=egl by
default, no GPU or display needed), and only while the colour or depth image has a
subscriber.
"""

from __future__ import annotations

from hand_sim.gl_preflight import require_gl_library

require_gl_library("demonstrator_node")  # before mujoco is imported below

import time  # noqa: E402
from typing import Any  # noqa: E402

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from rclpy.clock import Clock, ClockType  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from sensor_msgs.msg import CameraInfo, Image, JointState  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

from hand_runtime import ParameterSpec, declare_parameters, run_node  # noqa: E402
from hand_runtime.fixed_layout_encoders import JointStateEncoder  # noqa: E402
from hand_sim.camera_encoders import ImageEncoder  # noqa: E402
from hand_sim.demonstrator import DEFAULT_DISTANCE, Demonstrator  # noqa: E402
from hand_sim.demonstrator_scene import MARKER_COLOURS, marker_finger  # noqa: E402
from hand_sim.grasp_trajectories import ALIASES, GRASPS  # noqa: E402
from hand_sim.kinect import KinectDepthNoise, KinectIntrinsics  # noqa: E402

OPTICAL_FRAME = "camera_rgb_optical_frame"  # the openni driver's frame name


def camera_info_msg(intrinsics: KinectIntrinsics, frame_id: str) -> CameraInfo:
    """sensor_msgs/CameraInfo of the ideal pinhole the images are rendered with."""
    info = CameraInfo()
    info.header.frame_id = frame_id
    info.height, info.width = intrinsics.height, intrinsics.width
    info.distortion_model = "plumb_bob"
    k = intrinsics.K
    info.d = [0.0] * 5
    info.k = k.reshape(-1).tolist()
    info.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    info.p = [k[0, 0], 0.0, k[0, 2], 0.0, 0.0, k[1, 1], k[1, 2], 0.0, 0.0, 0.0, 1.0, 0.0]
    return info


class DemonstratorNode(Node):
    PARAMETERS = [
        ParameterSpec("grasp", "cylindrical", "grasp to demonstrate (the names of `hand grasp`): "
                      f"{', '.join(GRASPS)}; aliases: {', '.join(f'{a} = {b}' for a, b in ALIASES.items())}"),
        ParameterSpec("loop", True, "repeat the grasp (release and grasp again); false: "
                      "grasp once and hold"),
        ParameterSpec("speed", 1.0, "trajectory speed factor (1: a calm ~1 s grasp)"),
        ParameterSpec("distance", DEFAULT_DISTANCE, "camera to palm centre, m (seed 003: "
                      "70-80 cm)"),
        ParameterSpec("drift", 0.0, "amplitude of the hand's slow wander across the "
                      "field of view, m (0: still)"),
        ParameterSpec("rate", 30.0, "frames per second (a Kinect v1 gives 30)"),
        ParameterSpec("depth_noise", True, "apply the Kinect depth model (false: exact "
                      "depth, still in mm and 0 beyond range)"),
        ParameterSpec("seed", 0, "random seed of the depth noise"),
        # 0 by default so that a bare node grasps as soon as it is watched; the config
        # file and capture.launch.yaml, which a capture without a subject follows, say 6 s.
        ParameterSpec("calibration_s", 0.0, "calibration phase before the grasp, s, as a "
                      "capture session starts (seed 003: segment lengths measured first): "
                      "the flat, open hand still for a quarter of it, then each finger "
                      "curls, the thumb swings, the fingers spread; the object appears "
                      "after it. The subject's clock (calibration, then grasp) starts "
                      "with the first camera subscriber. 6 s covers capture_node's "
                      "default calibration (hand_bringup's config/demonstrator.yaml, "
                      "capture.launch.yaml); 0: none (the capture node was given "
                      "subject_file)"),
    ]

    def __init__(self, **kwargs: Any) -> None:
        kwargs.setdefault("namespace", "/hand")
        super().__init__("demonstrator", **kwargs)
        self.p = declare_parameters(self, self.PARAMETERS)
        if not 0 < self.p["rate"] <= 60:
            raise ValueError(f"parameter rate must be within (0, 60] Hz, got {self.p['rate']}")
        noise = KinectDepthNoise(enabled=bool(self.p["depth_noise"]))
        self.demo = Demonstrator(self.p["grasp"], self.p["distance"], self.p["speed"],
                                 self.p["loop"], self.p["drift"], int(self.p["seed"]),
                                 noise=noise, calibration_s=float(self.p["calibration_s"]))
        intr = self.demo.intrinsics
        qos = QoSProfile(depth=2)  # reliable, shallow: a slow viewer never queues frames
        self._rgb = (self.create_publisher(Image, "/camera/rgb/image_raw", qos),
                     ImageEncoder(OPTICAL_FRAME, intr.width, intr.height, "rgb8"))
        self._depth = (self.create_publisher(Image, "/camera/depth_registered/image_raw", qos),
                       ImageEncoder(OPTICAL_FRAME, intr.width, intr.height, "16UC1"))
        # 30 small messages a second: the generated class costs next to nothing here
        self._info_pub = self.create_publisher(CameraInfo, "/camera/rgb/camera_info", qos)
        self._info = camera_info_msg(intr, OPTICAL_FRAME)
        self._joints = (self.create_publisher(JointState, "demonstrator/joint_states", 10),
                        JointStateEncoder(self.demo.hand.joint_names))
        self._markers_pub = self.create_publisher(MarkerArray, "demonstrator/markers", 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._marker_array = self._marker_template()
        self._t0 = self._now()
        # The subject starts (calibration phase or grasp) once someone watches the camera:
        # a capture node started after this one would miss the flat, open hand otherwise
        # (a loaded machine's first rendered frame came up to 3 s after start).
        self._waiting_for_viewer = True
        self._frames, self._late, self._last_report = 0, 0, time.monotonic()
        # since start, for /diagnostics: frames published, of them rendered, and late
        self._totals = {"frames": 0, "frames_rendered": 0, "late_frames": 0}
        self._watched = False
        self.create_timer(1.0 / self.p["rate"], self._tick)
        self.create_timer(1.0, self._diagnose, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"demonstrating '{self.p['grasp']}' at {self.p['distance']:.2f} m, "
            f"{intr.width}x{intr.height} at {self.p['rate']:g} Hz")

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _marker_template(self) -> MarkerArray:
        array = MarkerArray()
        for i, name in enumerate(self.demo.marker_names):
            m = Marker()
            m.header.frame_id = OPTICAL_FRAME
            m.ns, m.id, m.text = "demonstrator", i, name
            m.type, m.action = Marker.SPHERE, Marker.ADD
            m.pose.orientation.w = 1.0
            m.scale.x = m.scale.y = m.scale.z = 0.012
            r, g, b = MARKER_COLOURS[marker_finger(name)]
            m.color.r, m.color.g, m.color.b, m.color.a = r, g, b, 1.0
            array.markers.append(m)
        return array

    def _tick(self) -> None:
        start = time.monotonic()
        stamp = self.get_clock().now().nanoseconds
        sec, nanosec = divmod(stamp, 1_000_000_000)
        watched = any(pub.get_subscription_count() for pub in (self._rgb[0], self._depth[0]))
        self._watched = watched
        if self._waiting_for_viewer and watched:
            self._waiting_for_viewer = False
            self._t0 = stamp * 1e-9
            self.get_logger().info(
                f"calibration phase: flat, open hand for {self.demo.calibration.flat_s:.1f} s, "
                f"then finger motion; the grasp starts at {self.demo.calibration_s:g} s"
                if self.demo.calibration_s > 0 else "a camera subscriber: the grasp starts")
        t = 0.0 if self._waiting_for_viewer else stamp * 1e-9 - self._t0
        # Rendering is most of the CPU: skip it while no one watches the camera (the
        # ground truth is still published; it costs next to nothing).
        if watched:
            frame = self.demo.frame(t)
            q, qd, markers = frame.joint_positions, frame.joint_velocities, frame.markers
            self._rgb[0].publish(self._rgb[1].encode(sec, nanosec, frame.rgb))
            self._depth[0].publish(self._depth[1].encode(sec, nanosec, frame.depth_mm))
        else:
            q, qd = self.demo.pose(t)
            markers = self.demo.markers_in_camera()
        self._info.header.stamp.sec, self._info.header.stamp.nanosec = sec, nanosec
        self._info_pub.publish(self._info)
        self._joints[0].publish(self._joints[1].encode(sec, nanosec, q, qd, []))
        for m, p in zip(self._marker_array.markers, markers.tolist()):
            m.header.stamp.sec, m.header.stamp.nanosec = sec, nanosec
            m.pose.position.x, m.pose.position.y, m.pose.position.z = p
        self._markers_pub.publish(self._marker_array)
        self._frames += 1
        self._totals["frames"] += 1
        self._totals["frames_rendered"] += watched
        if time.monotonic() - start > 1.0 / self.p["rate"]:
            self._late += 1
            self._totals["late_frames"] += 1
        now = time.monotonic()
        if now - self._last_report >= 10.0:
            if self._late:
                self.get_logger().warning(
                    f"{self._late} of {self._frames} frames took longer than the frame "
                    f"period: the machine cannot render {self.p['rate']:g} Hz",
                    throttle_duration_sec=10.0)
            self._frames, self._late, self._last_report = 0, 0, now

    def _diagnose(self) -> None:
        """The camera's status: rendering or idle (no image subscriber), frame counts."""
        late = self._late > 0  # in the current report window
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if late else DiagnosticStatus.OK,
            name=f"{self.get_fully_qualified_name()}: camera", hardware_id="simulated_kinect",
            message=("rendering" if self._watched else "idle: no image subscriber (ground "
                     "truth only)") + (", frames late" if late else ""),
            values=[KeyValue(key=k, value=str(v)) for k, v in self._totals.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(array)

    def destroy_node(self) -> Any:
        demo = getattr(self, "demo", None)  # absent when the constructor failed
        if demo is not None:
            demo.close()  # the GL context must be freed explicitly
        return super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    return run_node(DemonstratorNode, executable="demonstrator_node", description=__doc__,
                    argv=argv)


if __name__ == "__main__":
    raise SystemExit(main())
