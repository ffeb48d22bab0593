"""hand_description."""
