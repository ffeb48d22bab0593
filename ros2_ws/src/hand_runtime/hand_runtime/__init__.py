"""hand_runtime."""
