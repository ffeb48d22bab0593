"""MJCF generator: the hand model (hand.xml) and a scene that includes it (scene.xml)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Iterable

import mujoco
import numpy as np

from .layout import Body, Geom, HandLayout, Joint, build_layout
from .parameters import HandParameters


def fmt(values: float | Iterable[float], digits: int = 6) -> str:
    """Deterministic number text (generated files are compared as text)."""
    vals = [values] if np.isscalar(values) else list(values)  # type: ignore[arg-type]
    out = []
    for v in vals:
        s = f"{float(v):.{digits}g}"
        out.append("0" if s in ("-0", "0") else s)
    return " ".join(out)


def _quat(rot: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot).ravel())
    return q


def _sub(parent: ET.Element, tag: str, **attrs: str) -> ET.Element:
    return ET.SubElement(parent, tag, {k: v for k, v in attrs.items() if v is not None})


def _geom(parent: ET.Element, g: Geom, contact: dict) -> None:
    attrs = {"name": g.name, "type": g.type, "size": fmt(g.size), "pos": fmt(g.pos),
             "rgba": fmt(g.rgba, 3), "group": str(g.group)}
    if g.type in ("capsule", "cylinder"):
        attrs["zaxis"] = fmt(g.axis)
    if g.collide:
        attrs.update(condim=str(contact["condim"]), friction=fmt(contact["friction"]),
                     solref=fmt(contact["solref"]), solimp=fmt(contact["solimp"]))
    else:
        attrs.update(contype="0", conaffinity="0", mass="0")
    _sub(parent, "geom", **attrs)


# chosen: stiff joint stops. MuJoCo's default limit (20 ms time constant, impedance 0.9)
# let a 40 N tendon push the light distal phalanges ~1 rad past their stops; 5 ms (as
# the contacts) with impedance 0.99 keeps it to hundredths of a radian.
LIMIT_SOLREF = (0.005, 1.0)
LIMIT_SOLIMP = (0.99, 0.999, 0.001)


def _joint(parent: ET.Element, j: Joint) -> None:
    attrs = {"name": j.name, "type": j.type, "axis": fmt(j.axis), "range": fmt([j.lower, j.upper]),
             "damping": fmt(j.damping), "armature": fmt(j.armature),
             "solreflimit": fmt(LIMIT_SOLREF), "solimplimit": fmt(LIMIT_SOLIMP)}
    if j.stiffness > 0:
        attrs.update(stiffness=fmt(j.stiffness), springref=fmt(j.springref))
    if j.frictionloss > 0:
        attrs["frictionloss"] = fmt(j.frictionloss)
    _sub(parent, "joint", **attrs)


def _body(parent: ET.Element, b: Body, contact: dict) -> None:
    el = _sub(parent, "body", name=b.name, pos=fmt(b.pos))
    if not np.allclose(b.rot, np.eye(3)):
        el.set("quat", fmt(_quat(b.rot), 9))
    _sub(el, "inertial", pos=fmt(b.com), mass=fmt(b.mass), diaginertia=fmt(b.inertia))
    if b.joint is not None:
        _joint(el, b.joint)
    for g in b.geoms:
        _geom(el, g, contact)
    for s in b.sites:
        _sub(el, "site", name=s.name, pos=fmt(s.pos), size=fmt(s.size), group=str(s.group),
             rgba=fmt(s.rgba, 3))
    for child in b.children:
        _body(el, child, contact)


def _custom(root: ET.Element, p: HandParameters, layout: HandLayout) -> None:
    """Names and servo data in the model itself, so HandModel.from_mjcf needs nothing else."""
    custom = _sub(root, "custom")
    _sub(custom, "text", name="hand_joint_names", data=" ".join(p.joint_names))
    _sub(custom, "text", name="hand_finger_names", data=" ".join(f.name for f in p.fingers))
    if p.markers:
        _sub(custom, "text", name="hand_marker_names", data=" ".join(p.markers))
    numbers = {"servo_speed": p.servo.speed, "servo_torque": p.servo.torque,
               "joint_friction": p.joint_friction}
    if p.tendons is not None:
        t = p.tendons
        numbers.update(spring_stiffness=t.spring_stiffness, drum_radius=t.drum_radius,
                       rated_tension=t.rated_tension,
                       pulley_friction=t.pulley_friction)
    for key, value in numbers.items():
        _sub(custom, "numeric", name=key, data=fmt(value))


def _tendons(root: ET.Element, p: HandParameters, layout: HandLayout,
             slack: dict[str, float] | None) -> None:
    if not layout.tendons:
        return
    t = p.tendons
    assert t is not None
    el = _sub(root, "tendon")
    for tendon in layout.tendons:
        # deadband springlength "0 L": no force while slack, k*(length - L) once taut.
        # No frictionloss here: MuJoCo's would resist the spring's stretch rate; capstan
        # friction belongs where the cable slides (hand_sim adds it per crossing).
        length = "0 0" if slack is None else fmt([0.0, slack[tendon.name]], 10)
        sp = _sub(el, "spatial", name=tendon.name, stiffness=fmt(t.spring_stiffness),
                  springlength=length, width=fmt(t.width),
                  rgba="0.95 0.95 0.3 1")
        for hop in tendon.path:
            if hop[0] == "site":
                _sub(sp, "site", site=hop[1])
            else:
                _sub(sp, "geom", geom=hop[1], sidesite=hop[2])


def _actuators(root: ET.Element, p: HandParameters, layout: HandLayout) -> None:
    s = p.servo
    el = _sub(root, "actuator")
    force = fmt([-s.torque, s.torque])
    drums = {tn.name.removesuffix("_tendon"): tn.drum for tn in layout.tendons}
    joints = {b.joint.name: b.joint for b in layout.root.walk() if b.joint is not None}
    for name in p.joint_names:
        if name in drums:
            # gear 1/r_w: actuator length = drum angle rad, actuator force = drum torque N*m
            _sub(el, "position", name=f"{name}_servo", joint=drums[name],
                 gear=fmt(1.0 / p.tendons.drum_radius), kp=fmt(s.kp), kv=fmt(s.kv),
                 forcerange=force, ctrlrange=fmt(s.angle_range))
        else:
            j = joints[name]
            _sub(el, "position", name=f"{name}_servo", joint=name, kp=fmt(s.kp), kv=fmt(s.kv),
                 forcerange=force, ctrlrange=fmt([j.lower, j.upper]))


def _sensors(root: ET.Element, layout: HandLayout) -> None:
    """Named for what MuJoCo measures: a touch sensor sums the normal force of every
    contact inside the site's volume (the whole distal link, whatever it touches, the
    hand itself included); a force sensor at the tip site reads the force the distal link
    receives from its parent through the last joint (a joint reaction, not contact)."""
    el = _sub(root, "sensor")
    for tip in layout.tips:
        finger = tip.removesuffix("_tip")
        _sub(el, "touch", name=f"{finger}_distal_touch", site=tip)
    for tip in layout.tips:
        finger = tip.removesuffix("_tip")
        _sub(el, "force", name=f"{finger}_distal_joint_force", site=tip)


def _hand_tree(p: HandParameters, layout: HandLayout, slack: dict[str, float] | None) -> ET.Element:
    root = ET.Element("mujoco", model=p.name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(root, "option", timestep="0.001", gravity="0 0 -9.81",
                  integrator="implicitfast", cone=p.contact["cone"],
                  impratio=fmt(p.contact["impratio"]))
    _custom(root, p, layout)
    world = ET.SubElement(root, "worldbody")
    _body(world, layout.root, p.contact)
    contact = _sub(root, "contact")
    for a, b in layout.excludes:
        _sub(contact, "exclude", body1=a, body2=b)
    _tendons(root, p, layout, slack)
    _actuators(root, p, layout)
    _sensors(root, layout)
    return root


def _text(root: ET.Element, header: str) -> str:
    ET.indent(root, space="  ")
    return f"<!-- {header} -->\n" + ET.tostring(root, encoding="unicode") + "\n"


def _slack_lengths(xml: str, layout: HandLayout) -> dict[str, float]:
    """L = each tendon's path length at q = 0 with every drum at 0 (taut, zero force)."""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    mujoco.mj_tendon(model, data)
    return {t.name: float(data.ten_length[i]) for i, t in enumerate(layout.tendons)}


HEADER = ("Generated by hand_description from {src}; do not edit, run "
          "'hand-description generate' (preset {name})")


def hand_xml(p: HandParameters) -> str:
    """The hand-only MJCF text (forearm fixed at the world origin)."""
    layout = build_layout(p)
    header = HEADER.format(src=p.source.name, name=p.name)
    slack = None
    if layout.tendons:
        slack = _slack_lengths(_text(_hand_tree(p, layout, None), header), layout)
    return _text(_hand_tree(p, layout, slack), header)


def _look_at(pos: np.ndarray, target: np.ndarray) -> str:
    fwd = (target - pos) / np.linalg.norm(target - pos)
    right = np.cross(fwd, [0.0, 0, 1])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    return fmt(np.concatenate([right, up]))


def scene_xml(p: HandParameters, hand_file: str = "hand.xml") -> str:
    """Table, lights and a Kinect-like camera around the included hand."""
    cam = p.camera
    target = np.asarray(cam.get("target", [0.06, 0.0, 0.02]), dtype=float)
    dist = float(cam.get("distance", 0.75))  # seed 003: captured at 70-80 cm
    az, el = np.radians(cam.get("azimuth", -90.0)), np.radians(cam.get("elevation", 50.0))
    pos = target + dist * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    root = ET.Element("mujoco", model=f"{p.name}_scene")
    ET.SubElement(root, "include", file=hand_file)
    visual = ET.SubElement(root, "visual")
    ET.SubElement(visual, "quality", offsamples="0", shadowsize="0")  # fast CPU rendering
    ET.SubElement(visual, "global", offwidth="640", offheight="480")
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", name="key", pos="0.3 -0.3 1.2", dir="-0.25 0.25 -1",
                  directional="true", diffuse="0.7 0.7 0.7")
    ET.SubElement(world, "light", name="fill", pos="-0.3 0.4 1.0", dir="0.3 -0.4 -1",
                  directional="true", diffuse="0.3 0.3 0.3")
    table_top = -0.12  # chosen: the forearm stands on a pedestal 12 cm above the table
    ET.SubElement(world, "geom", name="floor", type="plane", size="2 2 0.05",
                  pos=fmt([0, 0, table_top - 0.75]), rgba="0.5 0.5 0.55 1")
    ET.SubElement(world, "geom", name="table", type="box", size="0.4 0.4 0.02",
                  pos=fmt([0, 0, table_top - 0.02]), rgba="0.55 0.4 0.25 1", friction="1 0.005 0.0001")
    fz = p.forearm_size[2] / 2
    ped_h = (-fz - table_top) / 2
    ET.SubElement(world, "geom", name="pedestal", type="box", size=fmt([0.04, 0.03, ped_h]),
                  pos=fmt([-0.15, 0, table_top + ped_h]), rgba="0.3 0.3 0.3 1")
    ET.SubElement(world, "camera", name="kinect", pos=fmt(pos), xyaxes=_look_at(pos, target),
                  fovy=fmt(cam.get("fovy", 43.0)))  # Kinect v1: 43 deg vertical field of view
    header = HEADER.format(src=p.source.name, name=p.name)
    return _text(root, header)
