"""Recorded grasps: human joints and robot targets over time, one small YAML file each.

`hand-capture save --name cylindrical` records one from the capture's topics;
`grasp_player_node` plays one onto joint_targets (teleoperation by recorded skill).
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

_NAME = re.compile(r"^[A-Za-z0-9_\-]+$")


def library_dir() -> Path:
    """$HAND_GRASP_LIBRARY, else ~/.local/share/hand_skill_capture/grasps."""
    env = os.environ.get("HAND_GRASP_LIBRARY")
    return Path(env) if env else Path.home() / ".local/share/hand_skill_capture/grasps"


def check_name(name: str) -> str:
    """A grasp name: letters, digits, '_' and '-' only (never a path: no '/', no '..')."""
    if not _NAME.match(name):
        raise ValueError(f"grasp name {name!r}: use letters, digits, '_' and '-' (a path "
                         "is not a name)")
    return name


def grasp_path(name_or_path: str, directory: str | Path | None = None) -> Path:
    """A grasp name in the library (or an explicit .yaml path)."""
    if name_or_path.endswith((".yaml", ".yml")) or "/" in name_or_path:
        return Path(name_or_path)
    return Path(directory or library_dir()) / f"{check_name(name_or_path)}.yaml"


@dataclass
class GraspRecording:
    name: str
    times: np.ndarray  # (n,) s from the first sample, increasing
    human_joints: list[str]
    human: np.ndarray  # (n, len(human_joints)) rad
    robot_joints: list[str]
    robot: np.ndarray  # (n, len(robot_joints)) rad

    def __post_init__(self) -> None:
        self.times = np.asarray(self.times, float)
        self.human = np.asarray(self.human, float).reshape(len(self.times), len(self.human_joints))
        self.robot = np.asarray(self.robot, float).reshape(len(self.times), len(self.robot_joints))
        if len(self.times) == 0:
            raise ValueError(f"grasp {self.name!r} has no samples")
        if np.any(np.diff(self.times) <= 0):
            raise ValueError(f"grasp {self.name!r}: times must increase")
        if not (np.isfinite(self.human).all() and np.isfinite(self.robot).all()):
            raise ValueError(f"grasp {self.name!r}: non-finite joint values")

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def robot_at(self, t: float) -> np.ndarray:
        """Robot targets at t s (linear between samples, held outside)."""
        return np.array([np.interp(t, self.times, col) for col in self.robot.T])

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        doc = {"name": self.name, "human_joints": list(self.human_joints),
               "robot_joints": list(self.robot_joints),
               "samples": [{"t": round(float(t), 4), "human": np.round(h, 5).tolist(),
                            "robot": np.round(r, 5).tolist()}
                           for t, h, r in zip(self.times, self.human, self.robot)]}
        path.write_text(f"# recorded grasp '{self.name}' (hand-capture save): rad, s\n"
                        + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))
        return path

    @classmethod
    def load(cls, path: str | Path) -> GraspRecording:
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no recorded grasp at {path}")
        try:
            doc = yaml.safe_load(path.read_text())
            samples = doc["samples"]
            return cls(str(doc["name"]), [s["t"] for s in samples], list(doc["human_joints"]),
                       [s["human"] for s in samples], list(doc["robot_joints"]),
                       [s["robot"] for s in samples])
        except (KeyError, TypeError, ValueError, yaml.YAMLError) as exc:
            raise ValueError(f"{path}: not a recorded grasp ({exc})") from exc
