# Where each servo of the Pupin hand sits on the bus, and how it is mounted.
# Read by hand_servo_bridge's bridge_node (and, as the hardware's truth, by its emulator).
#   segment:     RS-485 segment of the forearm gateway (CAN ID pair 0x600+s / 0x680+s)
#   id:          Futaba servo ID, 1-127 (unique on its segment; unique here for clarity)
#   sign:        +1 or -1: drum angle grows with (+1) or against (-1) the servo's REP 103
#                angle (counter-clockwise positive seen from the label side)
#   zero:        drum (or joint) angle at servo angle 0, rad: the servo's mechanical zero
#                is drum angle 2.4 rad on the finger drums (hand_description)
#   drum_radius: m; 0 for servos that turn their joint directly (forearm, wrist)
# Fingers on different segments are served in parallel; the wrist has its own segment.
baud: 115200            # every servo's baud rate (memory 06h)
return_delay_index: 0   # memory 07h: reply 100 us + n x 50 us after the request
servos:
  thumb_abd_servo:      {segment: 0, id:  1, sign:  1, zero: 2.4, drum_radius: 0.01}
  thumb_mcp_servo:      {segment: 0, id:  2, sign:  1, zero: 2.4, drum_radius: 0.01}
  thumb_pip_servo:      {segment: 0, id:  3, sign:  1, zero: 2.4, drum_radius: 0.01}
  thumb_dip_servo:      {segment: 0, id:  4, sign:  1, zero: 2.4, drum_radius: 0.01}
  index_abd_servo:      {segment: 1, id:  5, sign:  1, zero: 2.4, drum_radius: 0.01}
  index_mcp_servo:      {segment: 1, id:  6, sign:  1, zero: 2.4, drum_radius: 0.01}
  index_pip_servo:      {segment: 1, id:  7, sign:  1, zero: 2.4, drum_radius: 0.01}
  index_dip_servo:      {segment: 1, id:  8, sign:  1, zero: 2.4, drum_radius: 0.01}
  middle_abd_servo:     {segment: 2, id:  9, sign:  1, zero: 2.4, drum_radius: 0.01}
  middle_mcp_servo:     {segment: 2, id: 10, sign:  1, zero: 2.4, drum_radius: 0.01}
  middle_pip_servo:     {segment: 2, id: 11, sign:  1, zero: 2.4, drum_radius: 0.01}
  middle_dip_servo:     {segment: 2, id: 12, sign:  1, zero: 2.4, drum_radius: 0.01}
  ring_abd_servo:       {segment: 3, id: 13, sign: -1, zero: 2.4, drum_radius: 0.01}
  ring_mcp_servo:       {segment: 3, id: 14, sign: -1, zero: 2.4, drum_radius: 0.01}
  ring_pip_servo:       {segment: 3, id: 15, sign: -1, zero: 2.4, drum_radius: 0.01}
  ring_dip_servo:       {segment: 3, id: 16, sign: -1, zero: 2.4, drum_radius: 0.01}
  little_abd_servo:     {segment: 4, id: 17, sign: -1, zero: 2.4, drum_radius: 0.01}
  little_mcp_servo:     {segment: 4, id: 18, sign: -1, zero: 2.4, drum_radius: 0.01}
  little_pip_servo:     {segment: 4, id: 19, sign: -1, zero: 2.4, drum_radius: 0.01}
  little_dip_servo:     {segment: 4, id: 20, sign: -1, zero: 2.4, drum_radius: 0.01}
  forearm_roll_servo:   {segment: 5, id: 21, sign:  1, zero: 0.0, drum_radius: 0.0}
  wrist_yaw_servo:      {segment: 5, id: 22, sign: -1, zero: 0.0, drum_radius: 0.0}
  wrist_pitch_servo:    {segment: 5, id: 23, sign:  1, zero: 0.0, drum_radius: 0.0}
