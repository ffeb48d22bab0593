"""hand_skill_capture: capture a human grasp from RGB-D marker images and map it to the robot.

Cores (no middleware): `marker_tracker` (images to labelled 3-D points), `skeleton`
(calibrated hand skeleton and per-frame fit), `one_euro` and `temporal` (filtering,
occlusion), `capture_pipeline` (calibrate, then track), `retarget` (human joints to robot
joints), `camera_calibration` (intrinsics, depth model), `image_input` (message checks,
colour/depth sync), `grasp_library` (recorded grasps). Shells: `capture_node`,
`grasp_player_node`, `cli` (`hand-capture calibrate|save`).
"""
