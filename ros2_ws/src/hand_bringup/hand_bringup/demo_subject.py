"""The demonstrator's subject skeleton, for the capture node's subject_file.

The capture node calibrates a subject at start from a flat, still hand and then slow
finger motion; the simulated demonstrator goes straight into its grasp, so the demo fits
the skeleton beforehand from the demonstrator's true marker points over the same
calibration protocol (flat, each finger curls and opens, the thumb swings and curls, the
fingers spread). Only the skeleton comes from the truth; the capture then sees the grasp
in the camera images alone.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

FLEX = (0.9, 1.0, 0.6)  # mcp, pip, dip of a finger's curl, rad (well inside human limits)
THUMB = ((0.9, 0.0, 0.0), (0.9, 0.7, 0.9), (0.3, 0.6, 0.9))  # abd, mcp, ip swings
SPREAD = {"index": 0.2, "middle": 0.1, "ring": 0.15, "little": 0.2}  # abduction, rad


def calibration_postures(joint_names: list[str], n_flat: int = 6,
                         frames_per_move: int = 5) -> np.ndarray:
    """(n, len(joint_names)) postures of the calibration protocol, min-jerk moves."""
    j = {n: i for i, n in enumerate(joint_names)}
    zero = np.zeros(len(joint_names))
    moves = []
    for f in ("index", "middle", "ring", "little"):
        q = zero.copy()
        q[[j[f"{f}_mcp"], j[f"{f}_pip"], j[f"{f}_dip"]]] = FLEX
        moves += [q, zero]
    for thumb in THUMB:
        q = zero.copy()
        q[[j["thumb_abd"], j["thumb_mcp"], j["thumb_ip"]]] = thumb
        moves.append(q)
    spread = zero.copy()
    for f, a in SPREAD.items():
        spread[j[f"{f}_abd"]] = a
    moves += [spread, zero]
    out, prev = [zero] * n_flat, zero
    for target in moves:
        for s in np.linspace(0.0, 1.0, frames_per_move + 1)[1:]:
            out.append(prev + (target - prev) * (10 * s**3 - 15 * s**4 + 6 * s**5))
        prev = target
    return np.array(out)


def write_demonstrator_subject(path: Path, n_flat: int = 6) -> Path:
    """Fit the demonstrator's skeleton from its true markers and write it as YAML."""
    from hand_sim.demonstrator import Demonstrator
    from hand_skill_capture import skeleton as sk

    with Demonstrator("open_close") as demo:
        points = []
        for q in calibration_postures(demo.hand.joint_names, n_flat):
            demo.data.qpos[demo.hand.qpos_index] = q
            mujoco.mj_kinematics(demo.model, demo.data)
            mujoco.mj_camlight(demo.model, demo.data)  # the camera pose
            points.append(demo.markers_in_camera().copy())
    points = np.array(points)
    path.parent.mkdir(parents=True, exist_ok=True)
    sk.calibrate(points[:n_flat], points[n_flat:]).to_yaml(path)
    return path
