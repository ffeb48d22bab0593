# The Pupin hand (seed 003_9124894946db046b): five identical 4-DoF tendon-driven finger
# modules (side swing + 3 flexion joints), wrist yaw and pitch, forearm twist = 23 joints.
# Every number says where it comes from: "seed 003" etc., or "chosen" with the reason.
# Units: SI (m, kg, rad, N, N*m, s). Frames: see hand_description/layout.py (palm faces +z,
# fingers point +x, thumb on -y; forearm origin = wrist centre).
name: pupin
description: >
  Pupin hand (seed 003): 5 identical 4-DoF finger modules scaled by finger position, 20
  tendons each pulled by a Futaba S3305 servo through a series spring (k = 3.30 kg/cm),
  passive return springs, wrist yaw/pitch and forearm twist on direct servos. 23 joints.
actuation: tendon

# chosen: PLA, 1240 kg/m^3 -- seed 003 says the first prototype was 3D printed
density: 1240.0
# chosen: palm box from the wrist centre to the knuckles; x = index metacarpal 8.99 cm
# (seed 003 Table 1), width 8.4 cm (4 fingers x 19 mm + margin), thickness 2 cm
palm_size: [0.0899, 0.084, 0.02]
# chosen: room for 23 servos of 49.5 x 20 x 38 mm (seed 003 Table 1) in two rows
forearm_size: [0.25, 0.09, 0.05]
# chosen: printed shell, electronics and drums; the servos (23 x 46.5 g) are added on top
forearm_mass: 0.30

# seed 003 Table 1: measured human index finger (cm): metacarpal 8.99, proximal 4.34,
# middle 2.71, distal 2.42. The Pupin modules share this shape, scaled per finger.
reference_finger:
  proximal: 0.0434
  middle: 0.0271
  distal: 0.0242
# chosen: same module for all fingers (seed 003: "all fingers have the same shape")
link_radius:
  proximal: 0.008
  middle: 0.0075
  distal: 0.007

# Finger joint defaults. lower/upper: chosen, anthropomorphic ranges inside what a
# single-acting tendon can reach (the tendon pulls toward +, the spring returns to lower).
# stiffness/springref: chosen return springs (seed 003 Fig. 4a: extension is passive),
# preloaded by 0.5 rad against the lower stop so they beat joint + tendon friction at rest,
# and at full flexion take at most ~40 % of a 30 N tendon's torque.
# pulley_radius: chosen, fits inside the link radius; it is the tendon moment arm.
# damping: chosen, about critical for the tendon-spring / phalanx resonance.
joint_defaults:
  abd: {kind: abd, lower: 0.0, upper: 0.35, stiffness: 0.02, springref: -0.5, damping: 0.002, pulley_radius: 0.005}
  mcp: {kind: flex, link: proximal, lower: 0.0, upper: 1.57, stiffness: 0.03, springref: -0.5, damping: 0.002, pulley_radius: 0.005}
  pip: {kind: flex, link: middle, lower: 0.0, upper: 1.57, stiffness: 0.02, springref: -0.5, damping: 0.0015, pulley_radius: 0.004}
  dip: {kind: flex, link: distal, lower: 0.0, upper: 1.22, stiffness: 0.015, springref: -0.5, damping: 0.001, pulley_radius: 0.0035}

# Fingers. scale: chosen, finger length relative to the index (approximate anthropometric
# ratios; seed 003 says "the length will be adjusted by position of the finger").
# base: knuckle (MCP) position and frame in the palm frame; x = finger direction, z =
# flexion side. Knuckle x of the index = metacarpal 8.99 cm (seed 003), others chosen;
# 19 mm spacing (chosen) leaves 3 mm between 16 mm wide fingers.
# abd_sign: positive swing spreads away from the middle finger (thumb: opposition).
fingers:
  thumb:
    scale: 0.9
    joints: [abd, mcp, pip, dip]
    abd_sign: -1  # lifts the thumb out of the palm plane (opposition)
    # chosen: thumb at the radial base of the palm, pointing forward-radially and rolled
    # so that flexion curls it across the palm toward the other fingertips
    base: {pos: [0.025, -0.035, 0.004], x: [0.7071, -0.7071, 0.0], z: [0.5, 0.5, 0.7071]}
    overrides:
      abd: {upper: 1.0, stiffness: 0.03}
  index:
    scale: 1.0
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

# Wrist and forearm, chain order forearm -> roll -> yaw -> pitch -> palm (seed 003 Fig. 8).
# Ranges chosen (human-like, within the S3305's +-150 deg). armature = servo output
# inertia (see servo.rotor_inertia), damping = servo back-EMF (see servo.damping).
wrist:
  - {name: forearm_roll, axis: [1, 0, 0], lower: -1.57, upper: 1.57, damping: 0.178, armature: 0.005}
  - {name: wrist_yaw, axis: [0, 0, 1], lower: -0.35, upper: 0.52, damping: 0.178, armature: 0.005}
  - {name: wrist_pitch, axis: [0, -1, 0], lower: -1.05, upper: 1.05, damping: 0.178, armature: 0.005}

# seed 001: Coulomb friction coefficient 0.1 at the revolute joints
joint_friction: 0.1
# The MuJoCo frictionloss of every joint is joint_friction x pin radius x load:
# chosen: a 1.5 mm pin carrying ~13.3 N (a finger's working tendon load) -> 0.002 N*m
joint_pin_radius: 0.0015
joint_load: 13.3
# chosen: numerical armature on the light phalanges (keeps dt = 1 ms well inside stability)
finger_armature: 2.0e-6

# Fingertip and palm skin: seed 003 plans synthetic rubber or polyurethane pads. Dry
# silicone skin on smooth hard surfaces measures a friction coefficient above 1 (silicone
# skin L7350, "Experimental investigation of a polymer coating in sliding contact with
# skin-equivalent silicone rubber in an aqueous environment", Tribology Transactions 53,
# pp. 1-6); 1.0 is taken, the low end of that. Torsional friction (condim 4, seed 002:
# soft fingers carry torsional moments). Elliptic cones (the friction cone itself, not its
# pyramid approximation) with impratio 10 (MuJoCo's advice for grasping: stiffer
# friction than normal, so a held object does not creep). Stiff but damped for 1 ms;
# impedance 0.99-0.999 (measured: MuJoCo's 0.9-0.95 let a grasped sphere creep ~1 mm/s).
contact:
  condim: 4
  friction: [1.0, 0.005, 0.0001]
  solref: [0.005, 1.0]
  solimp: [0.99, 0.999, 0.001]
  cone: elliptic
  impratio: 10.0

# Futaba S3305 (seed 003 Table 1): 5.00 rad/s, 0.89 N*m, 46.5 g.
servo:
  speed: 5.00
  torque: 0.89
  mass: 0.0465
  # chosen: stall torque at 3 deg of error (0.89 / 0.0524 rad)
  kp: 17.0
  # chosen: extra velocity feedback for a damping ratio near 0.8 with the rotor inertia
  kv: 0.3
  # chosen: output-side inertia of a geared RC motor, ~1e-7 kg m^2 rotor x (250:1)^2
  rotor_inertia: 0.005
  # seed 003 Table 1: a DC motor's linear torque-speed line, 0.89 N*m / 5.00 rad/s
  damping: 0.178
  # drum angle range (ctrlrange): the S3305 turns +-150 deg (Futaba command
  # protocol), 300 deg of travel; drum angle 0 = tendon just taut at q = 0
  angle_range: [-0.2, 5.0]

tendons:
  # seed 003: k = 3.30 kg/cm = 3.30 * 9.80665 N / 0.01 m
  spring_stiffness: 3236.2
  # seed 003 eq. (4): mu = 0.14 over the joint pulleys; the simulator applies it at every
  # guide and joint the cable slides across (hand_description.routing)
  pulley_friction: 0.14
  # seed 003: "the winding drum ... enables the radial force of 89 N" from 0.89 N*m.
  # The one tendon tension limit (f_max of eq. (2)): the controller's clamp, the
  # simulator's servo set-point limit, the bridge's command clamp, `hand grasp` and the
  # URDF joint effort (= rated_tension x pulley radius) all read it. Seed 003's "desired
  # 30 N force per finger" is a grasp-force goal the hand meets, not a limit.
  rated_tension: 89.0
  # chosen: 10 mm lever. Seed 003 says "diameter of 10 mm", but its own 89 N figure is
  # 0.89 N*m over 10 mm (the S3305 stall torque, seed 003); a 10 mm radius keeps stall torque = rated tension and
  # its 300 deg of servo travel (52 mm of cable) covers a full fist (26 mm of excursion)
  # plus the spring stretch at 30 N (9 mm). A 5 mm drum is a one-line change here.
  drum_radius: 0.010
  # chosen: a small winch drum
  drum_mass: 0.005
  # chosen: 0.8 mm Dyneema line (seed 003 prefers Dyneema), drawing width only
  width: 0.0008

# seed 003: Kinect capture at 70-80 cm
camera: {distance: 0.75, azimuth: -90.0, elevation: 50.0, fovy: 43.0, target: [0.06, 0.0, 0.02]}
