"""Session-wide test settings: DDS stays on loopback, in a domain of its own."""

import os
import random

# Each test session gets its own DDS domain so parallel sessions on one machine and
# leftover processes never cross-talk; discovery stays on loopback (DESIGN.md).
os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(100, 230)))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("CYCLONEDDS_URI", None)
os.environ.setdefault("HAND_RMW", "dds")
os.environ.setdefault("MUJOCO_GL", "egl")
