"""hand_servo_bridge: the Futaba command-type servo bus, its transports, an emulator and the bridge node."""
