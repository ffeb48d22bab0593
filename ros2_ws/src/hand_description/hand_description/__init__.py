"""hand_description: the hand as data -- parameters, generated MJCF/URDF and tendon geometry.

>>> from hand_description import load_hand
>>> hand = load_hand("pupin")
>>> hand.joint_names[:2], hand.P(hand.joint_limits.mean(axis=1)).shape
(['thumb_abd', 'thumb_mcp'], (23, 20))
"""

from __future__ import annotations

from pathlib import Path

from .model import HandModel
from .parameters import PRESETS, HandParameterError, HandParameters, load_parameters

__all__ = ["HandModel", "HandParameterError", "HandParameters", "PRESETS", "load_hand",
           "load_parameters"]


def load_hand(preset: str | Path = "pupin") -> HandModel:
    """A HandModel for a preset name (``PRESETS``) or a path to a YAML parameter file."""
    from .generate import ensure_generated

    params, out = ensure_generated(preset)
    return HandModel(out / "hand.xml", out / "scene.xml", out / "hand.urdf", parameters=params)
