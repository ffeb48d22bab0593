"""hand_skill_capture: capture a human grasp from RGB-D marker images and map it to the robot.

Cores (no middleware): `skeleton` (calibrated hand skeleton and per-frame fit),
`one_euro` and `temporal` (filtering, occlusion), `retarget` (human joints to robot
joints), `camera_calibration` (intrinsics, depth model), `marker_tracker` (images to
labelled 3-D points). Shells: `capture_node`, `cli` (`hand-capture`).
"""
