# The 17-DoF dexterous hand (seed 001_9aa6dd060c2e06e4): thumb 4 DoF (swing + 3 flexion),
# index..little 3 flexion joints each (no side swing: "lateral movements are omitted for
# the fingers, except the thumb"), one wrist joint = 17 DoF. Motors drive every joint
# directly (seed 001: micro DC motor, gearbox, four-bar linkage), so there are no tendons.
# Every number says where it comes from. Units SI. Frames as the Pupin hand (layout.py).
name: dexterous17
description: >
  17-DoF dexterous hand (seed 001): thumb 4 DoF, four 3-DoF fingers, wrist pitch; phalanges
  44.8/30.2/22.4 mm (thumb) and 34.8/23.5/17.4 mm (fingers), ratio 2 : 1.35 : 1; aluminium
  alloy; a position servo on every joint.
actuation: direct

# seed 001: "aluminum alloys"; 2700 kg/m^3 is the usual density of such alloys (chosen value)
density: 2700.0
# chosen: palm box from the wrist centre to the knuckles, sized for 87 mm fingers
palm_size: [0.085, 0.08, 0.02]
# chosen: a short forearm/wrist housing
forearm_size: [0.12, 0.08, 0.05]
# chosen
forearm_mass: 0.25

# seed 001 table: index, middle, ring, little phalanges 34.8 / 23.5 / 17.4 mm
reference_finger:
  proximal: 0.0348
  middle: 0.0235
  distal: 0.0174
# chosen: 16 mm wide fingers
link_radius:
  proximal: 0.008
  middle: 0.0075
  distal: 0.007

# chosen ranges (anthropomorphic); direct drive, so no return springs; damping chosen
joint_defaults:
  abd: {kind: abd, lower: 0.0, upper: 1.0, stiffness: 0.0, springref: 0.0, damping: 0.005}
  mcp: {kind: flex, link: proximal, lower: 0.0, upper: 1.57, stiffness: 0.0, springref: 0.0, damping: 0.005}
  pip: {kind: flex, link: middle, lower: 0.0, upper: 1.57, stiffness: 0.0, springref: 0.0, damping: 0.005}
  dip: {kind: flex, link: distal, lower: 0.0, upper: 1.22, stiffness: 0.0, springref: 0.0, damping: 0.005}

fingers:
  thumb:
    joints: [abd, mcp, pip, dip]
    abd_sign: -1  # lifts the thumb out of the palm plane (opposition)
    # seed 001 table: thumb 44.8 / 30.2 / 22.4 mm
    links: {proximal: 0.0448, middle: 0.0302, distal: 0.0224}
    # chosen: as the Pupin thumb
    base: {pos: [0.022, -0.035, 0.004], x: [0.7071, -0.7071, 0.0], z: [0.5, 0.5, 0.7071]}
  index:
    joints: [mcp, pip, dip]
    base: {pos: [0.085, -0.0285, 0.0], x: [1.0, 0.0, 0.0], z: [0.0, 0.0, 1.0]}
  middle:
    joints: [mcp, pip, dip]
    base: {pos: [0.087, -0.0095, 0.0], x: [1.0, 0.0, 0.0], z: [0.0, 0.0, 1.0]}
  ring:
    joints: [mcp, pip, dip]
    base: {pos: [0.084, 0.0095, 0.0], x: [1.0, 0.0, 0.0], z: [0.0, 0.0, 1.0]}
  little:
    joints: [mcp, pip, dip]
    base: {pos: [0.078, 0.0285, 0.0], x: [1.0, 0.0, 0.0], z: [0.0, 0.0, 1.0]}

# seed 001: "including the wrist joint ... 17 DOFs": one wrist joint, flexion (chosen axis)
wrist:
  - {name: wrist_pitch, axis: [0, -1, 0], lower: -1.05, upper: 1.05, damping: 0.05, armature: 0.001}

# seed 001: Coulomb friction coefficient 0.1 at the revolute joints
joint_friction: 0.1
# The MuJoCo frictionloss of every joint is joint_friction x pin radius x load:
# chosen: a 1.5 mm pin carrying ~13.3 N (a finger's working tendon load) -> 0.002 N*m
joint_pin_radius: 0.0015
joint_load: 13.3
# unused for direct drive (the servo's rotor inertia is the armature)
finger_armature: 2.0e-6

# chosen: as the Pupin hand
contact:
  condim: 4
  friction: [1.0, 0.005, 0.0001]
  solref: [0.005, 1.0]
  solimp: [0.9, 0.95, 0.001]
  cone: elliptic
  impratio: 10.0

servo:
  # chosen: same slew limit as the Pupin servos
  speed: 5.0
  # seed 001 joint-torque table: MCP needs up to 433 N*mm; 0.5 N*m leaves a margin (chosen)
  torque: 0.5
  # chosen: micro DC motor with gearbox
  mass: 0.02
  # chosen: 0.5 N*m at ~5 deg of error
  kp: 5.0
  kv: 0.05
  # chosen: geared micro motor output inertia
  rotor_inertia: 1.0e-4
  damping: 0.01
  # unused for direct drive (ctrlrange = joint range)
  angle_range: [-3.1416, 3.1416]

camera: {distance: 0.75, azimuth: -90.0, elevation: 50.0, fovy: 43.0, target: [0.06, 0.0, 0.02]}
