"""hand_sim."""
