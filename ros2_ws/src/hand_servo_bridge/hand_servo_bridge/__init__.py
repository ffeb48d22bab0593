"""hand_servo_bridge: the Futaba command-type servo bus, its transports and the bridge node.

The emulated hardware behind the bus is a package of its own, hand_servo_emulator.
"""
