"""The capture node: coloured markers on a human hand in RGB-D images -> human joint angles
and, with retarget:=true, joint targets for the robot hand.

Subscribes /camera/rgb/image_raw (rgb8/bgr8), /camera/depth_registered/image_raw (16UC1 mm
or 32FC1 m, registered to the colour image), /camera/rgb/camera_info (approximate time
sync of colour and depth). Publishes, relative to its namespace (/hand by default):
capture/markers (visualization_msgs/MarkerArray, the 22 tracked points of seed 003 in the
camera frame, alpha = confidence), capture/human_joint_states (sensor_msgs/JointState, the
human hand model's 22 joints: the 14 of seed 003, the 5 side swings and the wrist, rad),
capture/debug_image (rgb8, detections drawn) and, when retarget is true, joint_targets
(trajectory_msgs/JointTrajectory, one point, the robot's joints within its limits).

Calibration of the subject: with subject_file empty the node first asks for a flat, still
hand (calibration_flat_frames), then for slow finger motion (calibration_motion_frames),
fits the skeleton and holds it; `subject_save` writes it for the next session. While the
flat frames do not show all 22 markers (a grasp, a turned hand) the node keeps waiting and
says so, at most every few seconds; nothing is published before the subject is calibrated.
Bad input (wrong encoding or size, missing camera info, all-zero depth) is logged, at most
every few seconds, and nothing is published from it.
"""

from __future__ import annotations

import array
import time
from typing import Any

import cv2
import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, Image, JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from hand_runtime import ParameterSpec, declare_parameters, run_node
from hand_skill_capture import skeleton as sk
from hand_skill_capture.camera_calibration import CameraCalibration, DepthModel
from hand_skill_capture.capture_pipeline import JOINT_NAMES, CaptureFrame, HandCapture
from hand_skill_capture.image_input import (
    ApproximateSync, InputError, camera_matrix, check_sizes, decode_depth, decode_rgb)
from hand_skill_capture.marker_tracker import MARKER_COLOURS, MarkerDetector, MarkerLabeller
from hand_skill_capture.retarget import Retargeter

_WARN_PERIOD = 5.0  # s between repeats of one warning


def _check_parameters(p: dict[str, Any]) -> None:
    """Refuse, at start and with the parameter's name, values the capture cannot run on."""
    problems = []
    for name in ("calibration_flat_frames", "calibration_motion_frames"):
        if p[name] < 1:
            problems.append(f"{name} must be >= 1 frame, got {p[name]}")
    for name, unit in (("sync_slop", "s"), ("marker_radius", "m"), ("min_cutoff", "Hz")):
        if not (np.isfinite(p[name]) and p[name] > 0):
            problems.append(f"{name} must be > 0 {unit}, got {p[name]}")
    if not (np.isfinite(p["beta"]) and p["beta"] >= 0):
        problems.append(f"beta must be >= 0 s/rad, got {p['beta']}")
    if not (0.0 <= p["min_confidence"] <= 1.0):
        problems.append(f"min_confidence must be in [0, 1], got {p['min_confidence']}")
    if problems:
        raise ValueError("; ".join(problems))


class CaptureNode(Node):
    PARAMETERS = [
        ParameterSpec("retarget", False, "also publish joint_targets for the robot hand"),
        ParameterSpec("retarget_file", "", "retargeting YAML (empty: this package's "
                      "config/retarget_pupin.yaml)"),
        ParameterSpec("calibration_file", "", "camera YAML from `hand-capture calibrate` "
                      "(empty: intrinsics from camera_info, no depth correction)"),
        ParameterSpec("subject_file", "", "the subject's skeleton YAML (empty: calibrate "
                      "at start: hold the hand flat, then move the fingers)"),
        ParameterSpec("subject_save", "", "write the skeleton calibrated at start here"),
        ParameterSpec("calibration_flat_frames", 15, "frames of the flat, still hand"),
        ParameterSpec("calibration_motion_frames", 40, "frames of finger motion used"),
        ParameterSpec("sync_slop", 0.02, "most seconds between colour and depth stamps"),
        ParameterSpec("min_cutoff", 1.5, "One Euro filter cutoff at rest, Hz"),
        ParameterSpec("beta", 0.3, "One Euro filter speed coefficient, s/rad"),
        ParameterSpec("marker_radius", 0.005, "radius of the marker spheres, m"),
        ParameterSpec("debug_image", True, "publish capture/debug_image"),
        ParameterSpec("min_confidence", 0.3, "tracking confidence (palm markers seen x "
                      "skeleton agreement with the markers) below which no joint targets "
                      "are published: the estimate is garbage; fingers hidden but "
                      "predicted from the seen ones do not stop them"),
    ]

    def __init__(self, **kwargs: Any) -> None:
        kwargs.setdefault("namespace", "/hand")
        super().__init__("hand_capture", **kwargs)
        self.p = declare_parameters(self, self.PARAMETERS)
        _check_parameters(self.p)
        self.calibration = (CameraCalibration.from_yaml_checked(self.p["calibration_file"])
                            if self.p["calibration_file"] else None)
        self.depth_model = self.calibration.depth if self.calibration else DepthModel()
        subject = (sk.HandSkeleton.from_yaml(self.p["subject_file"])
                   if self.p["subject_file"] else None)
        self.capture = HandCapture(subject, n_flat=int(self.p["calibration_flat_frames"]),
                                   n_motion=int(self.p["calibration_motion_frames"]),
                                   min_cutoff=float(self.p["min_cutoff"]),
                                   beta=float(self.p["beta"]))
        self.retargeter = (Retargeter.from_yaml(self.p["retarget_file"] or None)
                           if self.p["retarget"] else None)
        self.detector = MarkerDetector(marker_radius=float(self.p["marker_radius"]))
        self.labeller = MarkerLabeller()
        self.sync = ApproximateSync(float(self.p["sync_slop"]))
        self.info: CameraInfo | None = None
        self._warned: dict[str, float] = {}
        self._announced_calibration = subject is not None
        # images: the newest two only. With the sensor profile's 5 a frame that takes
        # longer than the camera period queues the next ones, and each target is then
        # computed from an image up to 5 frames old (measured: 0.2-0.5 s behind the hand
        # on a loaded machine); dropping the stale ones keeps the lag one frame. Best
        # effort: matches any camera driver, reliable or not.
        images = QoSProfile(depth=2, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.create_subscription(Image, "/camera/rgb/image_raw", self._on_rgb, images)
        self.create_subscription(Image, "/camera/depth_registered/image_raw", self._on_depth,
                                 images)
        self.create_subscription(CameraInfo, "/camera/rgb/camera_info", self._on_info,
                                 qos_profile_sensor_data)
        self.markers_pub = self.create_publisher(MarkerArray, "capture/markers", 10)
        self.joints_pub = self.create_publisher(JointState, "capture/human_joint_states", 10)
        self.debug_pub = self.create_publisher(Image, "capture/debug_image", 2)
        self.targets_pub = (self.create_publisher(JointTrajectory, "joint_targets", 10)
                            if self.retargeter else None)
        self.frame_seconds: list[float] = []
        self._frames, self._report_at = 0, time.monotonic()
        self.get_logger().info(
            "capture ready" + ("" if subject else f": calibrating, hold the hand flat and "
                               f"still for {self.p['calibration_flat_frames']} frames, then "
                               "move the fingers slowly")
            + (f"; retargeting onto {self.retargeter.robot.name}" if self.retargeter else ""))

    # -- input ---------------------------------------------------------------------------
    def _warn(self, key: str, text: str) -> None:
        now = time.monotonic()
        if now - self._warned.get(key, -1e9) >= _WARN_PERIOD:
            self._warned[key] = now
            self.get_logger().warning(text)

    def _on_info(self, msg: CameraInfo) -> None:
        self.info = msg

    def _on_rgb(self, msg: Image) -> None:
        pair = self.sync.add_rgb(msg)
        if pair:
            self._frame(*pair)

    def _on_depth(self, msg: Image) -> None:
        pair = self.sync.add_depth(msg)
        if pair:
            self._frame(*pair)

    def _intrinsics(self) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
        if self.calibration is not None:
            c = self.calibration
            return c.camera_matrix, c.distortion, (c.width, c.height)
        if self.info is None:
            raise InputError("no camera_info received on /camera/rgb/camera_info yet (and no "
                             "calibration_file): waiting, nothing published")
        return camera_matrix(self.info)

    # -- one frame -----------------------------------------------------------------------
    def _frame(self, rgb_msg: Image, depth_msg: Image) -> None:
        start = time.perf_counter()
        try:
            k, dist, size = self._intrinsics()
            rgb, depth = decode_rgb(rgb_msg), decode_depth(depth_msg)
            check_sizes(rgb, depth, size)
        except InputError as exc:
            self._warn(type(exc).__name__ + str(exc)[:20], f"camera input refused: {exc}")
            return
        depth = self.depth_model.correct(depth)
        stamp = rgb_msg.header.stamp.sec + 1e-9 * rgb_msg.header.stamp.nanosec
        blobs = self.detector.detect(rgb, depth, k, dist)
        points, conf = self.labeller.label(blobs, self.capture.predicted_points(stamp))
        dropped, was_calibrated = False, self.capture.calibrated
        try:
            out = self.capture.process(stamp, points, conf)
        except (ValueError, np.linalg.LinAlgError, FloatingPointError) as exc:
            # the core refuses its input; never let one frame take the node down
            self._warn("process", f"frame dropped, nothing published: {exc}")
            out, dropped = None, True
        if not self.capture.calibrated:
            problem = self.capture.calibration_problem
            if problem:
                self._warn("calibration_problem", f"{problem}; still waiting, nothing "
                           "published (or give subject_file:=<a skeleton saved with "
                           "subject_save>)")
            else:
                self._warn("calibrating", f"calibrating the subject: "
                           f"{100 * self.capture.calibration_progress:.0f} %")
        elif not self._announced_calibration:
            self._announced_calibration = True
            lengths = self.capture.skeleton.fingers["index"].lengths
            self.get_logger().info(f"subject calibrated: index segments "
                                   f"{np.round(lengths * 100, 2).tolist()} cm")
            if self.p["subject_save"]:
                self.capture.skeleton.to_yaml(self.p["subject_save"])
                self.get_logger().info(f"subject written to {self.p['subject_save']}")
        if out is not None:
            self._publish(rgb_msg.header, out)
        elif was_calibrated and not dropped:  # the frame that completes calibration has none
            self._warn("lost", "hand not found: fewer than 3 palm markers seen")
        # the debug image (a copy, drawing and a 0.9 MB message a frame) only when someone
        # looks at it
        if self.p["debug_image"] and self.debug_pub.get_subscription_count():
            self._publish_debug(rgb_msg.header, rgb, blobs, out, k)
        self.frame_seconds.append(time.perf_counter() - start)
        del self.frame_seconds[:-300]
        self._frames += 1
        now = time.monotonic()
        if now - self._report_at >= 10.0:
            self.get_logger().info(
                f"{self._frames / (now - self._report_at):.1f} frames/s processed, median "
                f"{1000 * float(np.median(self.frame_seconds)):.1f} ms per frame")
            self._frames, self._report_at = 0, now

    def _publish(self, header: Any, out: CaptureFrame) -> None:
        js = JointState()
        js.header.stamp = header.stamp
        js.header.frame_id = header.frame_id
        js.name = list(JOINT_NAMES)
        js.position = out.angles.tolist()
        self.joints_pub.publish(js)
        self.markers_pub.publish(self._marker_array(header, out))
        if self.retargeter is None or self.targets_pub is None:
            return
        if out.tracking_confidence < float(self.p["min_confidence"]):
            self._warn("unsure", "hand seen too poorly for joint targets (tracking "
                       f"confidence {out.tracking_confidence:.2f} < min_confidence: palm "
                       "markers lost or the skeleton does not fit them): holding, nothing "
                       "published")
            return
        result = self.retargeter(out.angles)
        traj = JointTrajectory()
        # header.stamp stays 0, "start on arrival": a trajectory's stamp is its start time
        # on the receiver's clock, and the image's (camera wall time) is not the robot's
        # when the controller follows the simulator's /clock (capture.launch.yaml): the
        # controller would wait decades to start. The image stamp is on the joint states.
        traj.joint_names = list(self.retargeter.joint_names)
        point = JointTrajectoryPoint()
        point.positions = result.positions.tolist()
        traj.points = [point]
        self.targets_pub.publish(traj)

    def _marker_array(self, header: Any, out: CaptureFrame) -> MarkerArray:
        markers = MarkerArray()
        for i, (name, p, c) in enumerate(zip(sk.MARKERS, out.points, out.point_confidence)):
            m = Marker()
            m.header.stamp, m.header.frame_id = header.stamp, header.frame_id
            m.ns, m.id, m.text = "capture", i, name
            m.type, m.action = Marker.SPHERE, Marker.ADD
            m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in p)
            m.pose.orientation.w = 1.0
            m.scale.x = m.scale.y = m.scale.z = 2 * float(self.p["marker_radius"])
            r, g, b = MARKER_COLOURS[name.removeprefix("marker_").split("_", 1)[0]]
            m.color.r, m.color.g, m.color.b, m.color.a = r, g, b, float(max(c, 0.05))
            markers.markers.append(m)
        return markers

    def _publish_debug(self, header: Any, rgb: np.ndarray, blobs: list, out: CaptureFrame | None,
                       k: np.ndarray) -> None:
        img = rgb.copy()
        for b in blobs:
            cv2.circle(img, (int(round(b.u)), int(round(b.v))), 7,
                       (255, 255, 255) if b.point is not None else (128, 128, 128), 1)
        if out is not None:
            uvw = out.points @ k.T
            uv = uvw[:, :2] / np.maximum(uvw[:, 2:3], 1e-6)
            for f in sk.FINGERS:
                chain = [sk.MARKERS.index(m) for m in sk.marker_chain(f)]
                pts = np.round(uv[chain]).astype(int)
                cv2.polylines(img, [pts.reshape(-1, 1, 2)], False, (255, 255, 255), 1)
        msg = Image()
        msg.header.stamp, msg.header.frame_id = header.stamp, header.frame_id
        msg.height, msg.width = img.shape[:2]
        msg.encoding, msg.step = "rgb8", img.shape[1] * 3
        # one block copy into the uint8[] field's array.array: the generated setter takes
        # that as it is, but copies an ndarray (and checks bytes) element by element
        data = array.array("B")
        data.frombytes(np.ascontiguousarray(img))
        msg.data = data
        self.debug_pub.publish(msg)


def main(argv: list[str] | None = None) -> int:
    return run_node(CaptureNode, executable="capture_node", description=__doc__, argv=argv)


if __name__ == "__main__":
    raise SystemExit(main())
