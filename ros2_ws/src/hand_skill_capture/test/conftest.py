import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

import synthetic_hand  # noqa: E402

from hand_skill_capture import skeleton as sk  # noqa: E402


@pytest.fixture(scope="session")
def subject() -> sk.HandSkeleton:
    """The subject calibrated from noisy MuJoCo frames (flat pose, then free motion)."""
    rng = np.random.default_rng(7)
    flat, motion = synthetic_hand.calibration_frames(rng)
    return sk.calibrate(flat, motion)
