"""Hand parameters: load a preset YAML file and validate it into frozen dataclasses.

Every number lives in the YAML files under ``presets/`` with the seed it comes from; this
module only checks shapes, signs and names, so a bad file fails loudly with the file, the
field and what was expected (``HandParameterError``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

PRESET_DIR = Path(__file__).resolve().parent / "presets"
PRESETS: tuple[str, ...] = ("pupin", "dexterous17", "human22")
FINGERS: tuple[str, ...] = ("thumb", "index", "middle", "ring", "little")
JOINT_KINDS: tuple[str, ...] = ("abd", "flex")
LINK_NAMES: tuple[str, ...] = ("proximal", "middle", "distal")
WRIST_JOINTS: tuple[str, ...] = ("forearm_roll", "wrist_yaw", "wrist_pitch")


class HandParameterError(ValueError):
    """A hand parameter file is invalid; the message names file, field and expectation."""


@dataclass(frozen=True)
class FingerJoint:
    """One finger joint. ``kind`` abd swings about the knuckle z axis, flex bends about -y."""

    name: str  # full name, e.g. "index_mcp"
    key: str  # "abd", "mcp", "pip", "dip", "ip"
    kind: str
    link: str  # the body the joint moves: "knuckle" for abd, else a LINK_NAMES entry
    lower: float
    upper: float
    stiffness: float  # N*m/rad return spring
    springref: float  # rad, spring rest angle (beyond the lower limit = preload)
    damping: float  # N*m*s/rad
    pulley_radius: float  # m, tendon moment arm at this joint (tendon hands)


@dataclass(frozen=True)
class Finger:
    name: str
    scale: float
    joints: tuple[FingerJoint, ...]
    links: dict[str, float]  # link name -> length m, in chain order
    radii: dict[str, float]  # link name -> capsule radius m
    base_pos: np.ndarray  # knuckle position in the palm frame, m
    base_x: np.ndarray  # knuckle frame x axis (finger direction) in the palm frame
    base_z: np.ndarray  # knuckle frame z axis (flexion side) in the palm frame
    abd_sign: float  # +1: abd positive rotates about +z of the knuckle frame


@dataclass(frozen=True)
class WristJoint:
    name: str
    axis: np.ndarray
    lower: float
    upper: float
    damping: float
    armature: float


@dataclass(frozen=True)
class Tendons:
    spring_stiffness: float  # N/m series spring
    pulley_friction: float  # capstan mu
    rated_tension: float  # N: the one tendon tension limit (controller, sim, bridge, URDF)
    drum_radius: float  # m
    drum_mass: float  # kg
    width: float  # m, drawing width only


@dataclass(frozen=True)
class Servo:
    speed: float  # rad/s
    torque: float  # N*m
    mass: float  # kg
    kp: float  # N*m/rad
    kv: float  # N*m*s/rad
    rotor_inertia: float  # kg*m^2 at the output shaft
    damping: float  # N*m*s/rad at the output shaft
    angle_range: tuple[float, float]  # rad, drum ctrlrange (tendon hands)


@dataclass(frozen=True)
class HandParameters:
    """A validated hand preset. ``source`` is the YAML file it came from."""

    name: str
    description: str
    source: Path
    actuation: str  # "tendon" or "direct"
    density: float  # kg/m^3
    palm_size: np.ndarray  # full x, y, z extent, m (palm box from the wrist centre)
    forearm_size: np.ndarray  # full x, y, z extent, m
    forearm_mass: float  # kg, structure + electronics (servos added separately)
    fingers: tuple[Finger, ...]
    wrist: tuple[WristJoint, ...]
    joint_friction: float  # Coulomb coefficient (seed 001)
    joint_pin_radius: float  # m, friction lever of a joint pin
    joint_load: float  # N, nominal load a joint pin carries
    finger_armature: float  # kg*m^2
    contact: dict[str, Any]
    servo: Servo
    tendons: Tendons | None
    markers: tuple[str, ...] = field(default=())
    camera: dict[str, Any] = field(default_factory=dict)

    @property
    def joint_frictionloss(self) -> float:
        """N*m, MuJoCo frictionloss of each joint: Coulomb mu x pin radius x load."""
        return self.joint_friction * self.joint_pin_radius * self.joint_load

    @property
    def joint_names(self) -> list[str]:
        """The fixed joint order: finger joints thumb..little, then the wrist joints."""
        return [j.name for f in self.fingers for j in f.joints] + [w.name for w in self.wrist]

    @property
    def tendon_names(self) -> list[str]:
        if self.tendons is None:
            return []
        return [f"{j.name}_tendon" for f in self.fingers for j in f.joints]

    @property
    def servo_names(self) -> list[str]:
        return [f"{n}_servo" for n in self.joint_names]


class _Reader:
    """Typed access to a YAML mapping that raises HandParameterError with the field path."""

    def __init__(self, source: Path) -> None:
        self.source = source

    def fail(self, path: str, expected: str, got: Any = None) -> HandParameterError:
        tail = "" if got is None else f", got {got!r}"
        return HandParameterError(f"{self.source}: field '{path}': expected {expected}{tail}")

    def mapping(self, data: Any, path: str) -> dict[str, Any]:
        if not isinstance(data, dict):
            raise self.fail(path, "a mapping", data)
        return data

    def get(self, data: dict[str, Any], key: str, path: str, default: Any = ...) -> Any:
        if key not in data:
            if default is ...:
                raise self.fail(f"{path}.{key}".lstrip("."), "a value (missing)")
            return default
        return data[key]

    def number(self, data: dict, key: str, path: str, *, positive: bool = False,
               nonneg: bool = False, default: Any = ...) -> float:
        value = self.get(data, key, path, default)
        where = f"{path}.{key}".lstrip(".")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(where, "a number", value)
        if positive and not value > 0:
            raise self.fail(where, "a positive number", value)
        if nonneg and value < 0:
            raise self.fail(where, "a non-negative number", value)
        return float(value)

    def vector(self, data: dict, key: str, path: str, n: int, *, positive: bool = False) -> np.ndarray:
        value = self.get(data, key, path)
        where = f"{path}.{key}".lstrip(".")
        ok = isinstance(value, list) and len(value) == n
        ok = ok and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        if not ok:
            raise self.fail(where, f"a list of {n} numbers", value)
        arr = np.asarray(value, dtype=float)
        if positive and np.any(arr <= 0):
            raise self.fail(where, f"{n} positive numbers", value)
        return arr


def _finger_joint(rd: _Reader, finger: str, key: str, spec: dict, path: str) -> FingerJoint:
    kind = rd.get(spec, "kind", path)
    if kind not in JOINT_KINDS:
        raise rd.fail(f"{path}.kind", f"one of {list(JOINT_KINDS)}", kind)
    link = "knuckle" if kind == "abd" else rd.get(spec, "link", path)
    if kind == "flex" and link not in LINK_NAMES:
        raise rd.fail(f"{path}.link", f"one of {list(LINK_NAMES)}", link)
    lower = rd.number(spec, "lower", path)
    upper = rd.number(spec, "upper", path)
    if not upper > lower:
        raise rd.fail(f"{path}.upper", f"a number greater than lower ({lower})", upper)
    return FingerJoint(
        name=f"{finger}_{key}", key=key, kind=kind, link=link, lower=lower, upper=upper,
        stiffness=rd.number(spec, "stiffness", path, nonneg=True),
        springref=rd.number(spec, "springref", path),
        damping=rd.number(spec, "damping", path, nonneg=True),
        pulley_radius=rd.number(spec, "pulley_radius", path, positive=True, default=0.005),
    )


def _unit(rd: _Reader, v: np.ndarray, path: str) -> np.ndarray:
    norm = float(np.linalg.norm(v))
    if norm < 1e-9:
        raise rd.fail(path, "a non-zero vector", v.tolist())
    return v / norm


def _finger(rd: _Reader, name: str, spec: dict, doc: dict) -> Finger:
    path = f"fingers.{name}"
    spec = rd.mapping(spec, path)
    scale = rd.number(spec, "scale", path, positive=True, default=1.0)
    defaults = rd.mapping(rd.get(doc, "joint_defaults", ""), "joint_defaults")
    keys = rd.get(spec, "joints", path)
    if not isinstance(keys, list) or not keys:
        raise rd.fail(f"{path}.joints", "a non-empty list of joint keys", keys)
    overrides = rd.mapping(spec.get("overrides", {}), f"{path}.overrides")
    joints = []
    for key in keys:
        if key not in defaults:
            raise rd.fail(f"{path}.joints", f"keys defined in joint_defaults {list(defaults)}", key)
        merged = {**rd.mapping(defaults[key], f"joint_defaults.{key}"),
                  **rd.mapping(overrides.get(key, {}), f"{path}.overrides.{key}")}
        joints.append(_finger_joint(rd, name, key, merged, f"{path}.overrides.{key}"))
    links = _finger_links(rd, spec, doc, joints, scale, path)
    radii_src = rd.mapping(rd.get(doc, "link_radius", ""), "link_radius")
    radii = {ln: rd.number(radii_src, ln, "link_radius", positive=True) for ln in links}
    base = rd.mapping(rd.get(spec, "base", path), f"{path}.base")
    x = _unit(rd, rd.vector(base, "x", f"{path}.base", 3), f"{path}.base.x")
    z = rd.vector(base, "z", f"{path}.base", 3)
    z = _unit(rd, z - x * float(z @ x), f"{path}.base.z")  # Gram-Schmidt: z exactly normal to x
    sign = rd.number(spec, "abd_sign", path, default=1.0)
    if sign not in (-1.0, 1.0):
        raise rd.fail(f"{path}.abd_sign", "+1 or -1", sign)
    return Finger(name=name, scale=scale, joints=tuple(joints), links=links, radii=radii,
                  base_pos=rd.vector(base, "pos", f"{path}.base", 3), base_x=x, base_z=z,
                  abd_sign=sign)


def _finger_links(rd: _Reader, spec: dict, doc: dict, joints: list[FingerJoint],
                  scale: float, path: str) -> dict[str, float]:
    """Link lengths: explicit ``links`` of the finger, else ``scale`` x reference_finger."""
    chain = [j.link for j in joints if j.kind == "flex"]
    if len(set(chain)) != len(chain):
        raise rd.fail(f"{path}.joints", "flexion joints that each move a different link", chain)
    if "links" in spec:
        src, factor, where = rd.mapping(spec["links"], f"{path}.links"), 1.0, f"{path}.links"
    else:
        src, factor, where = rd.mapping(rd.get(doc, "reference_finger", ""),
                                        "reference_finger"), scale, "reference_finger"
    return {ln: factor * rd.number(src, ln, where, positive=True) for ln in chain}


def _wrist(rd: _Reader, doc: dict) -> tuple[WristJoint, ...]:
    items = rd.get(doc, "wrist", "")
    if not isinstance(items, list):
        raise rd.fail("wrist", "a list of joints", items)
    out = []
    for i, spec in enumerate(items):
        path = f"wrist[{i}]"
        spec = rd.mapping(spec, path)
        name = rd.get(spec, "name", path)
        if name not in WRIST_JOINTS:
            raise rd.fail(f"{path}.name", f"one of {list(WRIST_JOINTS)}", name)
        lower, upper = rd.number(spec, "lower", path), rd.number(spec, "upper", path)
        if not upper > lower:
            raise rd.fail(f"{path}.upper", f"a number greater than lower ({lower})", upper)
        out.append(WristJoint(name=name, axis=_unit(rd, rd.vector(spec, "axis", path, 3), path),
                              lower=lower, upper=upper,
                              damping=rd.number(spec, "damping", path, nonneg=True),
                              armature=rd.number(spec, "armature", path, nonneg=True)))
    return tuple(out)


def _servo(rd: _Reader, doc: dict) -> Servo:
    s = rd.mapping(rd.get(doc, "servo", ""), "servo")
    rng = rd.vector(s, "angle_range", "servo", 2)
    if not rng[1] > rng[0]:
        raise rd.fail("servo.angle_range", "[lower, upper] with upper > lower", rng.tolist())
    return Servo(speed=rd.number(s, "speed", "servo", positive=True),
                 torque=rd.number(s, "torque", "servo", positive=True),
                 mass=rd.number(s, "mass", "servo", nonneg=True),
                 kp=rd.number(s, "kp", "servo", positive=True),
                 kv=rd.number(s, "kv", "servo", nonneg=True),
                 rotor_inertia=rd.number(s, "rotor_inertia", "servo", positive=True),
                 damping=rd.number(s, "damping", "servo", nonneg=True),
                 angle_range=(float(rng[0]), float(rng[1])))


def _tendons(rd: _Reader, doc: dict) -> Tendons:
    t = rd.mapping(rd.get(doc, "tendons", ""), "tendons")
    out = Tendons(spring_stiffness=rd.number(t, "spring_stiffness", "tendons", positive=True),
                  pulley_friction=rd.number(t, "pulley_friction", "tendons", nonneg=True),
                  rated_tension=rd.number(t, "rated_tension", "tendons", positive=True),
                  drum_radius=rd.number(t, "drum_radius", "tendons", positive=True),
                  drum_mass=rd.number(t, "drum_mass", "tendons", positive=True),
                  width=rd.number(t, "width", "tendons", positive=True))
    if "max_tension" in t:  # a second limit once disagreed with rated_tension: one is kept
        raise rd.fail("tendons.max_tension", "absent: the tendon limit is rated_tension",
                      t["max_tension"])
    return out


CONES = ("pyramidal", "elliptic")


def _contact(rd: _Reader, doc: dict) -> dict[str, Any]:
    """condim, friction, solref, solimp of every hand geom; cone and impratio (options)."""
    c = dict(rd.mapping(rd.get(doc, "contact", ""), "contact"))
    condim = rd.get(c, "condim", "contact")
    if condim not in (1, 3, 4, 6):
        raise rd.fail("contact.condim", "1, 3, 4 or 6", condim)
    for key, n in (("friction", 3), ("solref", 2), ("solimp", 3)):
        c[key] = rd.vector(c, key, "contact", n).tolist()
    c["cone"] = c.get("cone", "pyramidal")
    if c["cone"] not in CONES:
        raise rd.fail("contact.cone", f"one of {list(CONES)}", c["cone"])
    c["impratio"] = rd.number(c, "impratio", "contact", positive=True, default=1.0)
    return c


def _read_yaml(source: Path) -> dict[str, Any]:
    try:
        text = source.read_text(encoding="utf-8")
    except OSError as exc:
        raise HandParameterError(f"{source}: cannot read parameter file: {exc}") from exc
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise HandParameterError(f"{source}: not valid YAML: {exc}") from exc
    if not isinstance(doc, dict):
        raise HandParameterError(f"{source}: field '<root>': expected a mapping")
    return doc


def preset_path(preset: str | Path) -> Path:
    """The YAML file of a preset name, or the given path when it is a file."""
    if str(preset) in PRESETS:
        return PRESET_DIR / f"{preset}.yaml"
    path = Path(preset)
    if path.suffix in (".yaml", ".yml") or path.exists():
        return path
    raise HandParameterError(f"unknown hand preset {str(preset)!r}: expected one of "
                             f"{list(PRESETS)} or a path to a YAML parameter file")


def load_parameters(preset: str | Path) -> HandParameters:
    """Load and validate a preset (by name) or a custom YAML parameter file (by path)."""
    source = preset_path(preset)
    doc = _read_yaml(source)
    rd = _Reader(source)
    fingers_doc = rd.mapping(rd.get(doc, "fingers", ""), "fingers")
    for name in fingers_doc:
        if name not in FINGERS:
            raise rd.fail(f"fingers.{name}", f"a finger name in {list(FINGERS)}", name)
    actuation = rd.get(doc, "actuation", "")
    if actuation not in ("tendon", "direct"):
        raise rd.fail("actuation", "'tendon' or 'direct'", actuation)
    name = rd.get(doc, "name", "")
    if not isinstance(name, str) or not name.isidentifier():
        raise rd.fail("name", "an identifier-like string", name)
    markers = doc.get("markers", [])
    if not isinstance(markers, list) or not all(isinstance(m, str) for m in markers):
        raise rd.fail("markers", "a list of marker names", markers)
    return HandParameters(
        name=name, description=str(doc.get("description", "")).strip(), source=source,
        actuation=actuation,
        density=rd.number(doc, "density", "", positive=True),
        palm_size=rd.vector(doc, "palm_size", "", 3, positive=True),
        forearm_size=rd.vector(doc, "forearm_size", "", 3, positive=True),
        forearm_mass=rd.number(doc, "forearm_mass", "", positive=True),
        fingers=tuple(_finger(rd, f, fingers_doc[f], doc) for f in FINGERS if f in fingers_doc),
        wrist=_wrist(rd, doc),
        joint_friction=rd.number(doc, "joint_friction", "", nonneg=True),
        joint_pin_radius=rd.number(doc, "joint_pin_radius", "", nonneg=True),
        joint_load=rd.number(doc, "joint_load", "", nonneg=True),
        finger_armature=rd.number(doc, "finger_armature", "", nonneg=True),
        contact=_contact(rd, doc),
        servo=_servo(rd, doc),
        tendons=_tendons(rd, doc) if actuation == "tendon" else None,
        markers=tuple(markers),
        camera=rd.mapping(doc.get("camera", {}), "camera"),
    )
