"""The human demonstrator seen by a simulated Kinect v1, with its ground truth.

Publishes, every frame and with one stamp: /camera/rgb/image_raw (rgb8),
/camera/depth_registered/image_raw (16UC1, mm, 0 = no depth), /camera/rgb/camera_info
(the intrinsics the images were rendered with), and in the node's namespace (/hand by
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

import hand_runtime as rt  # noqa: E402
from hand_runtime.fixed_layout_encoders import JointStateEncoder  # noqa: E402
from hand_sim.camera_encoders import ImageEncoder, StampedEncoder  # noqa: E402
from hand_sim.demonstrator import DEFAULT_DISTANCE, Demonstrator  # noqa: E402
from hand_sim.demonstrator_scene import MARKER_COLOURS, marker_finger  # noqa: E402
from hand_sim.grasp_trajectories import ALIASES, GRASPS  # noqa: E402
from hand_sim.kinect import KinectDepthNoise, KinectIntrinsics  # noqa: E402

OPTICAL_FRAME = "camera_rgb_optical_frame"  # the openni driver's frame name


def camera_info_msg(intrinsics: KinectIntrinsics, frame_id: str) -> Any:
    """sensor_msgs/CameraInfo of the ideal pinhole the images are rendered with."""
    info = rt.msg_type("sensor_msgs/msg/CameraInfo")()
    info.header.frame_id = frame_id
    info.height, info.width = intrinsics.height, intrinsics.width
    info.distortion_model = "plumb_bob"
    k = intrinsics.K
    info.d = [0.0] * 5
    info.k = k.reshape(-1).tolist()
    info.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    info.p = [k[0, 0], 0.0, k[0, 2], 0.0, 0.0, k[1, 1], k[1, 2], 0.0, 0.0, 0.0, 1.0, 0.0]
    return info


class DemonstratorNode(rt.Node):
    PARAMETERS = [
        rt.ParameterSpec("grasp", "cylindrical", f"grasp to demonstrate (the names of `hand grasp`): {', '.join(GRASPS)}; "
                         f"aliases: {', '.join(f'{a} = {b}' for a, b in ALIASES.items())}"),
        rt.ParameterSpec("loop", True, "repeat the grasp (release and grasp again); false: "
                         "grasp once and hold"),
        rt.ParameterSpec("speed", 1.0, "trajectory speed factor (1: a calm ~1 s grasp)"),
        rt.ParameterSpec("distance", DEFAULT_DISTANCE, "camera to palm centre, m (seed 003: "
                         "70-80 cm)"),
        rt.ParameterSpec("drift", 0.0, "amplitude of the hand's slow wander across the "
                         "field of view, m (0: still)"),
        rt.ParameterSpec("rate", 30.0, "frames per second (a Kinect v1 gives 30)"),
        rt.ParameterSpec("depth_noise", True, "apply the Kinect depth model (false: exact "
                         "depth, still in mm and 0 beyond range)"),
        rt.ParameterSpec("seed", 0, "random seed of the depth noise"),
        # 0 by default so that a bare node still grasps at once (as before); the config
        # file and capture.launch.yaml, which a capture without a subject follows, say 6 s.
        rt.ParameterSpec("calibration_s", 0.0, "calibration phase before the grasp, s, as a "
                         "capture session starts (seed 003: segment lengths measured first): "
                         "the flat, open hand still for a quarter of it, then each finger "
                         "curls, the thumb swings, the fingers spread; the object appears "
                         "after it. Its clock starts with the first camera subscriber. 6 s "
                         "covers capture_node's default calibration (config/demonstrator."
                         "yaml, capture.launch.yaml); 0: none (the capture node was given "
                         "subject_file)"),
    ]

    def __init__(self, **kwargs: Any) -> None:
        kwargs.setdefault("namespace", "/hand")
        super().__init__("demonstrator", **kwargs)
        self.p = rt.declare_parameters(self, self.PARAMETERS)
        if not 0 < self.p["rate"] <= 60:
            raise ValueError(f"parameter rate must be within (0, 60] Hz, got {self.p['rate']}")
        noise = KinectDepthNoise(enabled=bool(self.p["depth_noise"]))
        self.demo = Demonstrator(self.p["grasp"], self.p["distance"], self.p["speed"],
                                 self.p["loop"], self.p["drift"], int(self.p["seed"]),
                                 noise=noise, calibration_s=float(self.p["calibration_s"]))
        intr = self.demo.intrinsics
        image = rt.msg_type("sensor_msgs/msg/Image")
        qos = rt.QoSProfile(depth=2)  # reliable, shallow: a slow viewer never queues frames
        self._rgb = (self.create_publisher(image, "/camera/rgb/image_raw", qos),
                     ImageEncoder(OPTICAL_FRAME, intr.width, intr.height, "rgb8"))
        self._depth = (self.create_publisher(image, "/camera/depth_registered/image_raw", qos),
                       ImageEncoder(OPTICAL_FRAME, intr.width, intr.height, "16UC1"))
        self._info = (self.create_publisher(rt.msg_type("sensor_msgs/msg/CameraInfo"),
                                            "/camera/rgb/camera_info", qos),
                      StampedEncoder(camera_info_msg(intr, OPTICAL_FRAME)))
        self._joints = (self.create_publisher(rt.msg_type("sensor_msgs/msg/JointState"),
                                              "demonstrator/joint_states", 10),
                        JointStateEncoder(self.demo.hand.joint_names))
        self._markers_pub = self.create_publisher(
            rt.msg_type("visualization_msgs/msg/MarkerArray"), "demonstrator/markers", 10)
        self._marker_array = self._marker_template()
        self._t0 = self._now()
        # With a calibration phase, the subject starts it once someone watches the camera
        # (a capture node started after this one would miss the flat hand otherwise).
        self._waiting_for_viewer = self.demo.calibration_s > 0
        self._frames, self._late, self._last_report = 0, 0, time.monotonic()
        self.create_timer(1.0 / self.p["rate"], self._tick)
        self.get_logger().info(
            f"demonstrating '{self.p['grasp']}' at {self.p['distance']:.2f} m, "
            f"{intr.width}x{intr.height} at {self.p['rate']:g} Hz")

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _marker_template(self) -> Any:
        marker_cls = rt.msg_type("visualization_msgs/msg/Marker")
        array = rt.msg_type("visualization_msgs/msg/MarkerArray")()
        for i, name in enumerate(self.demo.marker_names):
            m = marker_cls()
            m.header.frame_id = OPTICAL_FRAME
            m.ns, m.id, m.text = "demonstrator", i, name
            m.type, m.action = marker_cls.SPHERE, marker_cls.ADD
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
        if self._waiting_for_viewer and watched:
            self._waiting_for_viewer = False
            self._t0 = stamp * 1e-9
            self.get_logger().info(
                f"calibration phase: flat, open hand for {self.demo.calibration.flat_s:.1f} s, "
                f"then finger motion; the grasp starts at {self.demo.calibration_s:g} s")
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
        self._info[0].publish(self._info[1].encode(sec, nanosec))
        self._joints[0].publish(self._joints[1].encode(sec, nanosec, q, qd, []))
        for m, p in zip(self._marker_array.markers, markers.tolist()):
            m.header.stamp.sec, m.header.stamp.nanosec = sec, nanosec
            m.pose.position.x, m.pose.position.y, m.pose.position.z = p
        self._markers_pub.publish(self._marker_array)
        self._frames += 1
        if time.monotonic() - start > 1.0 / self.p["rate"]:
            self._late += 1
        now = time.monotonic()
        if now - self._last_report >= 10.0:
            if self._late:
                self.get_logger().warning(
                    f"{self._late} of {self._frames} frames took longer than the frame "
                    f"period: the machine cannot render {self.p['rate']:g} Hz",
                    throttle_duration_sec=10.0)
            self._frames, self._late, self._last_report = 0, 0, now

    def destroy_node(self) -> Any:
        demo = getattr(self, "demo", None)  # absent when the constructor failed
        if demo is not None:
            demo.close()  # the GL context must be freed explicitly
        return super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    return rt.run_node(DemonstratorNode, executable="demonstrator_node", description=__doc__,
                       argv=argv)


if __name__ == "__main__":
    raise SystemExit(main())
