# The 22-DoF human hand (seed 000_7fedc087662c98aa): wrist 3 DoF (gimbal), each finger MCP
# 2 DoF + PIP + DIP, the thumb "has only two phalanges" (MCP 2 DoF + IP) = 3 + 16 + 3 = 22.
# Palm a parallelepiped, phalanges cylinders (seed 000). Position actuators on every joint:
# this is the demonstrator seen by the simulated Kinect, carrying the 22 tracked points of
# seed 003 Fig. 11. Every number says where it comes from. Units SI; frames as layout.py.
name: human22
description: >
  22-DoF human hand (seed 000): wrist 3, MCP 2, PIP/DIP 1, thumb with two phalanges, natural
  joint ranges, density 1.3 g/cm^3; the camera demonstrator with the 22 tracked marker
  points of seed 003 (5 tips, 3 wrist, 14 joints).
actuation: direct

# seed 000 prints "p=13 g/cm'" (scan of the paper): 13 g/cm^3 would be denser than lead, so
# the decimal point is lost; 1.3 g/cm^3 (bone/tissue-like) is used
density: 1300.0
# seed 003 Table 1: index metacarpal 8.99 cm (palm length); width/thickness chosen
palm_size: [0.0899, 0.084, 0.025]
# chosen: forearm segment as a box (about 1.6 % of a 75 kg body, Dempster-like)
forearm_size: [0.25, 0.07, 0.06]
forearm_mass: 1.2

# seed 003 Table 1: the measured human index finger, proximal 4.34, middle 2.71, distal 2.42 cm
reference_finger:
  proximal: 0.0434
  middle: 0.0271
  distal: 0.0242
# chosen: human finger widths ~18/16/14 mm
link_radius:
  proximal: 0.009
  middle: 0.008
  distal: 0.007

# Natural ranges (chosen; seed 000 cites Lin, Wu & Huang 2000 for them without numbers):
# MCP abduction +-15 deg, MCP flexion 0..90, PIP 0..110, DIP 0..90, thumb IP 0..80 deg.
joint_defaults:
  abd: {kind: abd, lower: -0.2618, upper: 0.2618, stiffness: 0.0, springref: 0.0, damping: 0.005}
  mcp: {kind: flex, link: proximal, lower: 0.0, upper: 1.5708, stiffness: 0.0, springref: 0.0, damping: 0.005}
  pip: {kind: flex, link: middle, lower: 0.0, upper: 1.9199, stiffness: 0.0, springref: 0.0, damping: 0.005}
  dip: {kind: flex, link: distal, lower: 0.0, upper: 1.5708, stiffness: 0.0, springref: 0.0, damping: 0.005}
  ip: {kind: flex, link: distal, lower: 0.0, upper: 1.3963, stiffness: 0.0, springref: 0.0, damping: 0.005}

# scale: chosen finger length relative to the index (approximate anthropometric ratios)
fingers:
  thumb:
    joints: [abd, mcp, ip]
    abd_sign: -1  # lifts the thumb out of the palm plane (opposition)
    # chosen (anthropometric): thumb proximal 3.5 cm, distal 2.9 cm
    links: {proximal: 0.035, distal: 0.029}
    base: {pos: [0.025, -0.035, 0.004], x: [0.7071, -0.7071, 0.0], z: [0.5, 0.5, 0.7071]}
    # chosen: thumb MCP swing 0..60 deg (opposition), flexion 0..60 deg
    overrides:
      abd: {lower: 0.0, upper: 1.0472}
      mcp: {upper: 1.0472}
  index:
    joints: [abd, mcp, pip, dip]
    abd_sign: -1
    base: {pos: [0.0899, -0.0285, 0.0], x: [1.0, 0.0, 0.0], z: [0.0, 0.0, 1.0]}
  middle:
    scale: 1.10
    joints: [abd, mcp, pip, dip]
    abd_sign: -1
    base: {pos: [0.0920, -0.0095, 0.0], x: [1.0, 0.0, 0.0], z: [0.0, 0.0, 1.0]}
  ring:
    scale: 1.05
    joints: [abd, mcp, pip, dip]
    abd_sign: 1
    base: {pos: [0.0890, 0.0095, 0.0], x: [1.0, 0.0, 0.0], z: [0.0, 0.0, 1.0]}
  little:
    scale: 0.85
    joints: [abd, mcp, pip, dip]
    abd_sign: 1
    base: {pos: [0.0830, 0.0285, 0.0], x: [1.0, 0.0, 0.0], z: [0.0, 0.0, 1.0]}

# seed 000: wrist 3 DoF (gimbal). Ranges chosen (normal range of motion): pronation/
# supination +-85 deg, radial 20 / ulnar 30 deg, extension 70 / flexion 80 deg.
wrist:
  - {name: forearm_roll, axis: [1, 0, 0], lower: -1.4835, upper: 1.4835, damping: 0.05, armature: 0.001}
  - {name: wrist_yaw, axis: [0, 0, 1], lower: -0.3491, upper: 0.5236, damping: 0.05, armature: 0.001}
  - {name: wrist_pitch, axis: [0, -1, 0], lower: -1.2217, upper: 1.3963, damping: 0.05, armature: 0.001}

# chosen: as seed 001 (no value for a human joint in the seeds)
joint_friction: 0.1
# chosen: frictionloss = 0.1 x 1 mm lever x 10 N = 0.001 N*m
joint_pin_radius: 0.001
joint_load: 10.0
finger_armature: 1.0e-4

# chosen: skin on skin, as the robot hands
contact:
  condim: 4
  friction: [1.0, 0.005, 0.0001]
  solref: [0.005, 1.0]
  solimp: [0.9, 0.95, 0.001]
  cone: elliptic
  impratio: 10.0

# muscle-equivalent position actuators (chosen; the demonstrator is posed, not studied)
servo:
  speed: 5.0
  torque: 2.0
  mass: 0.0
  kp: 2.0
  kv: 0.05
  rotor_inertia: 1.0e-4
  damping: 0.01
  angle_range: [-3.1416, 3.1416]

# The 22 tracked points of seed 003 Fig. 11 (sites, drawn as coloured spheres on the palm
# side): 5 fingertips (red), 3 wrist points (blue), 14 joints (green): 3 per finger + 2
# thumb joints. Joint markers sit on the joint axis at the palm-side skin.
markers:
  - marker_thumb_tip
  - marker_index_tip
  - marker_middle_tip
  - marker_ring_tip
  - marker_little_tip
  - marker_wrist_radial
  - marker_wrist_center
  - marker_wrist_ulnar
  - marker_thumb_mcp
  - marker_thumb_ip
  - marker_index_mcp
  - marker_index_pip
  - marker_index_dip
  - marker_middle_mcp
  - marker_middle_pip
  - marker_middle_dip
  - marker_ring_mcp
  - marker_ring_pip
  - marker_ring_dip
  - marker_little_mcp
  - marker_little_pip
  - marker_little_dip

# seed 003: Kinect capture at 70-80 cm
camera: {distance: 0.75, azimuth: -90.0, elevation: 55.0, fovy: 43.0, target: [0.07, 0.0, 0.02]}
