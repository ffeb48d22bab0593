"""Human joint angles -> robot joint targets, finger by finger, within the robot's limits.

Each robot joint is `offset + scale * <one human joint>` (a per-joint linear calibration
read from YAML), clamped to the robot's joint limits from hand_description. The human
thumb's opposition drives the robot thumb's side swing; its IP joint is shared between
the robot thumb's PIP and DIP.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from hand_description import HandModel, load_hand
from hand_runtime.package_share import PackageNotFoundError, package_share_directory

from .capture_pipeline import JOINT_NAMES as HUMAN_JOINTS

CONFIG_NAME = "retarget_pupin.yaml"


def default_config_path() -> Path:
    """This package's config/retarget_pupin.yaml, from its share directory (a colcon
    install, or the source tree of an editable install)."""
    try:
        path = package_share_directory("hand_skill_capture") / "config" / CONFIG_NAME
    except PackageNotFoundError as exc:
        raise FileNotFoundError(f"{CONFIG_NAME} not found ({exc}); pass a retargeting YAML "
                                "explicitly") from None
    if not path.is_file():
        raise FileNotFoundError(f"{CONFIG_NAME} not found at {path}; pass a retargeting YAML "
                                "explicitly")
    return path


@dataclass
class RetargetResult:
    positions: np.ndarray  # (n_robot,) rad, within limits
    clamped: list[str]  # robot joints whose mapped value was outside the limits


class Retargeter:
    """Maps the capture's 22 human joints to the robot's joints (robot joint order)."""

    def __init__(self, config: dict, robot: HandModel | None = None) -> None:
        if not isinstance(config, dict) or not isinstance(config.get("joints"), dict):
            raise ValueError("retargeting config: expected a mapping with 'joints'")
        self.robot = robot if robot is not None else load_hand(str(config.get("robot", "pupin")))
        self.joint_names = list(self.robot.joint_names)
        joints = config["joints"]
        unknown = sorted(set(joints) - set(self.joint_names))
        if unknown:
            raise ValueError(f"retargeting config: not joints of {self.robot.name!r}: {unknown}")
        n = len(self.joint_names)
        self.source = np.full(n, -1, dtype=int)
        self.scale, self.offset = np.zeros(n), np.zeros(n)
        for i, name in enumerate(self.joint_names):
            spec = joints.get(name)
            if spec is None:
                continue  # unmapped: held at offset 0 (clamped into the limits)
            human = spec.get("human") if isinstance(spec, dict) else None
            if human not in HUMAN_JOINTS:
                raise ValueError(f"retargeting config: {name}.human must be one of the human "
                                 f"joints {list(HUMAN_JOINTS)}, got {human!r}")
            self.source[i] = HUMAN_JOINTS.index(human)
            try:
                self.scale[i] = float(spec.get("scale", 1.0))
                self.offset[i] = float(spec.get("offset", 0.0))
            except (TypeError, ValueError) as exc:
                raise ValueError(f"retargeting config: {name}: scale/offset must be numbers") from exc
            if not (np.isfinite(self.scale[i]) and np.isfinite(self.offset[i])):
                raise ValueError(f"retargeting config: {name}: scale/offset must be finite")
        self.lower, self.upper = self.robot.joint_limits.T

    @classmethod
    def from_yaml(cls, path: str | Path | None = None, robot: HandModel | None = None) -> Retargeter:
        path = Path(path) if path else default_config_path()
        return cls(yaml.safe_load(path.read_text()), robot)

    def __call__(self, human: np.ndarray) -> RetargetResult:
        """human: (22,) angles in the capture's order (rad); NaN counts as 0."""
        human = np.nan_to_num(np.asarray(human, dtype=float).reshape(len(HUMAN_JOINTS)))
        raw = self.offset + self.scale * np.where(self.source >= 0, human[self.source], 0.0)
        out = np.clip(raw, self.lower, self.upper)
        clamped = [n for n, r, o in zip(self.joint_names, raw, out) if abs(r - o) > 1e-9]
        return RetargetResult(out, clamped)
