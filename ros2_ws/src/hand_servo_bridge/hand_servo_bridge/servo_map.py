"""The servo map: each named servo's bus segment, Futaba ID and mounting (YAML)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import yaml

from hand_runtime.package_share import PackageNotFoundError, package_share_directory
from hand_servo_bridge import protocol as p

SERVO_RANGE = math.radians(150.0)  # +-150.0 deg of servo angle (memory 08h/0Ah limits)


class ServoMapError(ValueError):
    pass


@dataclass(frozen=True)
class ServoMount:
    name: str
    segment: int
    servo_id: int
    sign: int
    zero: float         # drum (or joint) angle at servo angle 0, rad
    drum_radius: float  # m; 0: turns its joint directly

    def to_output(self, servo_angle: float) -> float:
        """Servo angle (REP 103, rad) -> drum or joint angle, rad."""
        return self.zero + self.sign * servo_angle

    def to_servo(self, output_angle: float) -> float:
        return (output_angle - self.zero) * self.sign


@dataclass(frozen=True)
class ServoMap:
    servos: tuple[ServoMount, ...]
    baud: int = 115200
    return_delay_index: int = 0

    @property
    def names(self) -> list[str]:
        return [s.name for s in self.servos]

    @property
    def segments(self) -> list[int]:
        return sorted({s.segment for s in self.servos})

    def on_segment(self, segment: int) -> list[int]:
        """Indices (in map order) of the servos on one segment."""
        return [i for i, s in enumerate(self.servos) if s.segment == segment]

    def ordered_as(self, names: Sequence[str]) -> ServoMap:
        """The same map in another servo order (e.g. hand_description's)."""
        by_name = {s.name: s for s in self.servos}
        missing = [n for n in names if n not in by_name]
        if missing:
            raise ServoMapError(f"servo map has no entry for {', '.join(missing)}")
        return ServoMap(tuple(by_name[n] for n in names), self.baud, self.return_delay_index)


def parse_servo_map(data: dict[str, Any], source: str = "servo map") -> ServoMap:
    if not isinstance(data, dict) or not isinstance(data.get("servos"), dict):
        raise ServoMapError(f"{source}: expected a mapping with 'servos: {{name: {{...}}}}'")
    baud = int(data.get("baud", 115200))
    if baud not in p.BAUD_RATES and baud not in (460800, 1000000):
        raise ServoMapError(f"{source}: baud {baud} is not a Futaba rate {p.BAUD_RATES}")
    delay = int(data.get("return_delay_index", 0))
    if not 0 <= delay <= 255:
        raise ServoMapError(f"{source}: return_delay_index must be 0-255")
    servos, seen = [], set()
    for name, entry in data["servos"].items():
        try:
            mount = ServoMount(str(name), int(entry["segment"]), int(entry["id"]),
                               int(entry.get("sign", 1)), float(entry.get("zero", 0.0)),
                               float(entry.get("drum_radius", 0.0)))
        except (KeyError, TypeError, ValueError) as exc:
            raise ServoMapError(f"{source}: servo {name}: needs segment, id, sign, zero, "
                                f"drum_radius ({exc})") from None
        if not 1 <= mount.servo_id <= p.MAX_SERVO_ID:
            raise ServoMapError(f"{source}: servo {name}: id must be 1-127")
        if mount.sign not in (1, -1):
            raise ServoMapError(f"{source}: servo {name}: sign must be +1 or -1")
        if not 0 <= mount.segment < 64:
            raise ServoMapError(f"{source}: servo {name}: segment must be 0-63")
        if mount.drum_radius < 0:
            raise ServoMapError(f"{source}: servo {name}: drum_radius must be >= 0")
        if (mount.segment, mount.servo_id) in seen:
            raise ServoMapError(f"{source}: two servos with id {mount.servo_id} on segment "
                                f"{mount.segment}")
        seen.add((mount.segment, mount.servo_id))
        servos.append(mount)
    return ServoMap(tuple(servos), baud, delay)


def default_servo_map_path() -> Path:
    """This package's config/servo_map.yaml, from its share directory (a colcon install,
    or the source tree of an editable install)."""
    try:
        path = package_share_directory("hand_servo_bridge") / "config" / "servo_map.yaml"
    except PackageNotFoundError as exc:
        raise ServoMapError(f"cannot find config/servo_map.yaml ({exc}): give the "
                            "servo_map parameter") from None
    if not path.is_file():
        raise ServoMapError(f"cannot find {path}: give the servo_map parameter")
    return path


def load_servo_map(path: str | Path | None = None) -> ServoMap:
    path = Path(path) if path else default_servo_map_path()
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ServoMapError(f"cannot read servo map {path}: {exc}") from None
    return parse_servo_map(data, str(path))
