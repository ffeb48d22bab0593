"""Graspable objects added to a scene through mujoco.MjSpec: sphere, cylinder, box."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import mujoco

# seed 004_e10886e0809e0078: prehensile and precision grasps of a sphere of radius 2.75 cm.
SEED_SPHERE_RADIUS = 0.0275
PRESENTER_TIMECONST = 0.005  # s, solref of the presenter's weld (chosen, see add_objects)


@dataclass(frozen=True)
class SceneObject:
    """A free rigid body. `size` is as MJCF has it: sphere (r,), cylinder (r, half-length),
    box (half x, half y, half z), in m; mass in kg; friction (slide, spin, roll)."""

    name: str
    shape: str
    size: tuple[float, ...]
    pos: tuple[float, float, float]
    mass: float
    friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)
    rgba: tuple[float, float, float, float] = (0.85, 0.35, 0.2, 1.0)
    quat: tuple[float, float, float, float] = field(default=(1.0, 0.0, 0.0, 0.0))


_SHAPES = {"sphere": (mujoco.mjtGeom.mjGEOM_SPHERE, 1),
           "cylinder": (mujoco.mjtGeom.mjGEOM_CYLINDER, 2),
           "box": (mujoco.mjtGeom.mjGEOM_BOX, 3)}


def validate(obj: SceneObject) -> None:
    if obj.shape not in _SHAPES:
        raise ValueError(f"object '{obj.name}': shape must be one of {', '.join(_SHAPES)}, "
                         f"got '{obj.shape}'")
    need = _SHAPES[obj.shape][1]
    if len(obj.size) != need or any(s <= 0 for s in obj.size):
        raise ValueError(f"object '{obj.name}': a {obj.shape} needs {need} positive size "
                         f"value(s) in m, got {list(obj.size)}")
    if obj.mass <= 0:
        raise ValueError(f"object '{obj.name}': mass must be > 0 kg, got {obj.mass}")


def presenter_name(obj_name: str) -> str:
    """The weld equality that holds object `obj_name` in place (see add_objects)."""
    return f"{obj_name}_presenter"


def add_objects(spec: mujoco.MjSpec, objects: Sequence[SceneObject],
                present: bool = False) -> None:
    """Add each object as a free body `<name>` with one geom `<name>_geom`.

    present: also weld each object to the world at its start pose (equality
    `<name>_presenter`, active from the start), as a grasping benchmark's presenter holds
    the object out to the hand until the grasp has closed; the simulation releases it by
    deactivating the weld (``HandSimulation.release_objects``)."""
    for obj in objects:
        validate(obj)
        geom_type, _ = _SHAPES[obj.shape]
        body = spec.worldbody.add_body(name=obj.name, pos=list(obj.pos), quat=list(obj.quat))
        body.add_freejoint(name=f"{obj.name}_free")
        size = list(obj.size) + [0.0] * (3 - len(obj.size))
        body.add_geom(name=f"{obj.name}_geom", type=geom_type, size=size, mass=obj.mass,
                      friction=list(obj.friction), rgba=list(obj.rgba), condim=4)
        if present:
            weld = spec.add_equality(type=mujoco.mjtEq.mjEQ_WELD, name=presenter_name(obj.name),
                                     name1=obj.name, name2="world",
                                     objtype=mujoco.mjtObj.mjOBJ_BODY)
            data = list(weld.data)
            # anchor: the object's centre (in body2 = world); a zero relpose quaternion
            # makes MuJoCo weld the pose the object has at qpos0. An anchor elsewhere lets
            # the object swing about it: the weld's rotation part is as soft as its
            # translation (solref 0.02 s), so it pendulums.
            data[0:3] = list(obj.pos)
            data[3:10] = [0.0] * 7
            weld.data = data
            # stiff, as a presenting arm is: fingers pressing a few N on the held object
            # move it < 1 mm (MuJoCo's default 0.02 s lets a bad grasp push it ~1 cm);
            # MuJoCo keeps the time constant >= 2 timesteps (refsafe) at any physics rate
            weld.solref = [PRESENTER_TIMECONST, 1.0]
            weld.active = True


def parse_objects(specs: Sequence[dict]) -> list[SceneObject]:
    """Objects from config dicts: {name, shape, size, pos, mass, [friction], [rgba]}."""
    out = []
    for i, raw in enumerate(specs):
        missing = {"name", "shape", "size", "pos", "mass"} - set(raw)
        if missing:
            raise ValueError(f"scene object #{i}: missing {', '.join(sorted(missing))}")
        obj = SceneObject(name=str(raw["name"]), shape=str(raw["shape"]),
                          size=tuple(float(v) for v in raw["size"]),
                          pos=tuple(float(v) for v in raw["pos"]), mass=float(raw["mass"]),
                          friction=tuple(float(v) for v in raw.get("friction", (1.0, 0.005,
                                                                              0.0001))),
                          rgba=tuple(float(v) for v in raw.get("rgba", (0.85, 0.35, 0.2, 1.0))))
        validate(obj)
        out.append(obj)
    return out
