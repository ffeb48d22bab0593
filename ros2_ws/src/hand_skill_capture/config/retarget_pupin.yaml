# Human hand joints (the capture's names, as the human22 model) -> Pupin hand joints.
# Per robot joint: robot = offset + scale * human, rad, then clamped to the robot's limits
# (read from hand_description). Edit scale/offset to calibrate one subject on one robot.
#   hand-capture retarget-check --config this.yaml   prints the mapped range of every joint
robot: pupin
joints:
  # thumb: the human thumb's opposition (MCP swing out of the palm plane) is the robot
  # thumb's side swing; the human thumb has two phalanges (seed 000), the robot three
  # (seed 003): the IP flexion is shared between the robot's PIP and DIP.
  thumb_abd: {human: thumb_abd, scale: 0.95, offset: 0.0}
  thumb_mcp: {human: thumb_mcp, scale: 1.2, offset: 0.0}
  thumb_pip: {human: thumb_ip, scale: 0.7, offset: 0.0}
  thumb_dip: {human: thumb_ip, scale: 0.5, offset: 0.0}
  # fingers: one to one, but for the DIP; the robot swings only outward (0..0.35 rad), an
  # inward human swing clamps at 0.
  # DIP 0.6: the Pupin DIP flexor also crosses the PIP, with a larger moment arm there
  # (6.4 mm) than at the DIP (3.5 mm), against return springs of 0.02 (PIP) and
  # 0.015 N m/rad (DIP). A human DIP (about 2/3 of the PIP) would need the PIP flexor to
  # push in closed wraps: the static solve of the sim's own model at the retargeted
  # cylindrical / power postures asks -0.5 to -1.6 N of it at scale 1.0, still -0.4 N at
  # 0.8, and at least +0.65 N at 0.6 in every seed grasp (hand_control's
  # test_closed_postures holds them). A pull-only cable cannot push, so scale 1.0 sends
  # targets no controller can hold (7-10 deg short on the DIPs).
  index_abd: {human: index_abd, scale: 1.0, offset: 0.0}
  index_mcp: {human: index_mcp, scale: 1.0, offset: 0.0}
  index_pip: {human: index_pip, scale: 1.0, offset: 0.0}
  index_dip: {human: index_dip, scale: 0.6, offset: 0.0}
  middle_abd: {human: middle_abd, scale: 1.0, offset: 0.0}
  middle_mcp: {human: middle_mcp, scale: 1.0, offset: 0.0}
  middle_pip: {human: middle_pip, scale: 1.0, offset: 0.0}
  middle_dip: {human: middle_dip, scale: 0.6, offset: 0.0}
  ring_abd: {human: ring_abd, scale: 1.0, offset: 0.0}
  ring_mcp: {human: ring_mcp, scale: 1.0, offset: 0.0}
  ring_pip: {human: ring_pip, scale: 1.0, offset: 0.0}
  ring_dip: {human: ring_dip, scale: 0.6, offset: 0.0}
  little_abd: {human: little_abd, scale: 1.0, offset: 0.0}
  little_mcp: {human: little_mcp, scale: 1.0, offset: 0.0}
  little_pip: {human: little_pip, scale: 1.0, offset: 0.0}
  little_dip: {human: little_dip, scale: 0.6, offset: 0.0}
  # wrist: same gimbal (roll x, yaw z, pitch -y) on both hands
  forearm_roll: {human: forearm_roll, scale: 1.0, offset: 0.0}
  wrist_yaw: {human: wrist_yaw, scale: 1.0, offset: 0.0}
  wrist_pitch: {human: wrist_pitch, scale: 1.0, offset: 0.0}
