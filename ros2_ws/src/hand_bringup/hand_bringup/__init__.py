"""hand_bringup."""
