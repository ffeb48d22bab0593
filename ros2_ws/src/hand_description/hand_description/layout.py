"""The hand as a neutral kinematic tree, built once from HandParameters.

Both generators (MJCF and URDF) serialise this tree, so the two files cannot disagree on
joints, limits, frames or link lengths. Frame conventions (binding for other packages):

* ``forearm`` is the root; its origin is the wrist centre, +x points from the elbow to the
  fingers, +z is the palm normal (the palm faces +z, fingers curl toward +z), and for this
  right hand the thumb is on the -y side.
* Each finger link frame sits on its joint axis, +x along the link, +z on the palm side.
  Flexion joints turn about -y (positive = flexion), abduction about +-z of the knuckle.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .parameters import Finger, FingerJoint, HandParameters

SITE_GAP = 1.05  # routing sites sit 5 % outside the pulley so the wrap starts cleanly at q=0
SITE_SPAN = 1.5  # guide sites sit 1.5 pulley radii before and after a joint axis
CROSS_BACK = 1.0  # knuckle guide of the cables crossing the first flexion joint, pulley radii
ENTRY_BACK = 4.0  # their palm entry, pulley radii behind that joint's axis (further back: the
# cable turns more from the wrist, nearer: a stronger pull on the abduction)
PREWRAP = 0.5  # rad of wrap left on a driving pulley at the upper limit (minus tangency)
WRIST_LINK_MASS = 0.01  # kg, chosen: small gimbal parts between the wrist axes


@dataclass
class Joint:
    name: str
    type: str  # "hinge" or "slide"
    axis: np.ndarray
    lower: float
    upper: float
    stiffness: float = 0.0
    springref: float = 0.0
    damping: float = 0.0
    frictionloss: float = 0.0
    armature: float = 0.0
    effort: float = 0.0  # N*m, for the URDF limit tag
    velocity: float = 0.0  # rad/s, for the URDF limit tag


@dataclass
class Geom:
    name: str
    type: str  # box, sphere, capsule, cylinder
    size: tuple[float, ...]  # MuJoCo size (half sizes; capsule/cylinder: radius, half length)
    pos: np.ndarray
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    collide: bool = True
    group: int = 0
    rgba: tuple[float, float, float, float] = (0.8, 0.8, 0.8, 1.0)


@dataclass
class Site:
    name: str
    pos: np.ndarray
    size: float = 0.001
    group: int = 3
    rgba: tuple[float, float, float, float] = (0.9, 0.2, 0.2, 1.0)


@dataclass
class Body:
    name: str
    pos: np.ndarray
    rot: np.ndarray  # 3x3, body frame in the parent frame
    mass: float
    com: np.ndarray
    inertia: np.ndarray  # principal moments about com, body axes
    joint: Joint | None = None
    geoms: list[Geom] = field(default_factory=list)
    sites: list[Site] = field(default_factory=list)
    children: list[Body] = field(default_factory=list)
    urdf: bool = True  # drums are MuJoCo-only

    def walk(self):
        yield self
        for child in self.children:
            yield from child.walk()


@dataclass
class Tendon:
    name: str
    drum: str  # slide joint name
    path: list[tuple[str, ...]]  # ("site", name) or ("geom", name, sidesite)
    pulleys: list[str]


@dataclass
class HandLayout:
    root: Body
    tendons: list[Tendon]
    excludes: list[tuple[str, str]]
    tips: list[str]  # tip site names, finger order

    def body(self, name: str) -> Body:
        return next(b for b in self.root.walk() if b.name == name)


def _cyl_inertia(mass: float, r: float, length: float) -> np.ndarray:
    """Solid cylinder along x."""
    return np.array([mass * r**2 / 2, mass * (3 * r**2 + length**2) / 12,
                     mass * (3 * r**2 + length**2) / 12])


def _box_inertia(mass: float, size: np.ndarray) -> np.ndarray:
    x, y, z = size
    return mass / 12 * np.array([y**2 + z**2, x**2 + z**2, x**2 + y**2])


def _sphere_inertia(mass: float, r: float) -> np.ndarray:
    return np.full(3, 0.4 * mass * r**2)


def _frame(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def _hinge(j: FingerJoint, axis: np.ndarray, p: HandParameters) -> Joint:
    effort = p.tendons.rated_tension * j.pulley_radius if p.tendons else p.servo.torque
    return Joint(j.name, "hinge", axis, j.lower, j.upper, stiffness=j.stiffness,
                 springref=j.springref, damping=j.damping + (0 if p.tendons else p.servo.damping),
                 frictionloss=p.joint_frictionloss,
                 armature=p.finger_armature if p.tendons else p.servo.rotor_inertia,
                 effort=effort, velocity=p.servo.speed)


def _link_body(f: Finger, jt: FingerJoint, pos: np.ndarray, rot: np.ndarray,
               p: HandParameters) -> Body:
    length, r = f.links[jt.link], f.radii[jt.link]
    mass = p.density * np.pi * r**2 * length
    distal = jt.link == list(f.links)[-1]
    end = length - r if distal else length  # the rounded tip ends exactly at the link length
    geom = Geom(f"{f.name}_{jt.link}_geom", "capsule", (r, end / 2), np.array([end / 2, 0, 0]),
                axis=np.array([1.0, 0, 0]), rgba=(0.85, 0.85, 0.8, 1))
    body = Body(f"{f.name}_{jt.link}", pos, rot, mass, np.array([length / 2, 0, 0]),
                _cyl_inertia(mass, r, length), _hinge(jt, np.array([0.0, -1, 0]), p), [geom])
    if distal:
        # touch sensor volume: the whole distal link, so every pad contact counts
        body.sites.append(Site(f"{f.name}_tip", np.array([length, 0, 0]), size=length,
                               group=4, rgba=(0.2, 0.9, 0.2, 0.3)))
    return body


def _knuckle_body(f: Finger, jt: FingerJoint, p: HandParameters) -> Body:
    r = f.radii["proximal"]
    mass = p.density * 4 / 3 * np.pi * r**3
    geom = Geom(f"{f.name}_knuckle_geom", "sphere", (r,), np.zeros(3), rgba=(0.7, 0.7, 0.7, 1))
    return Body(f"{f.name}_knuckle", f.base_pos, _frame(f.base_x, f.base_z), mass, np.zeros(3),
                _sphere_inertia(mass, r), _hinge(jt, np.array([0.0, 0, f.abd_sign]), p), [geom])


def _finger_chain(f: Finger, p: HandParameters) -> Body:
    """knuckle (if the finger swings) -> proximal -> middle -> distal, nested."""
    first: Body | None = None
    parent: Body | None = None
    offset = 0.0
    for jt in f.joints:
        if jt.kind == "abd":
            body = _knuckle_body(f, jt, p)
        elif parent is None:
            body = _link_body(f, jt, f.base_pos, _frame(f.base_x, f.base_z), p)
        else:
            body = _link_body(f, jt, np.array([offset, 0, 0]), np.eye(3), p)
        offset = 0.0 if jt.kind == "abd" else f.links[jt.link]
        if parent is None:
            first = body
        else:
            parent.children.append(body)
        parent = body
    assert first is not None
    return first


def _bend_side(axis: np.ndarray) -> np.ndarray:
    """Direction the link end moves for positive rotation: the tendon's side of the joint."""
    return np.cross(axis, np.array([1.0, 0, 0]))


def _route_finger(f: Finger, palm: Body, bodies: dict[str, Body]) -> list[Tendon]:
    """Sites and pulleys on each joint, then one tendon per joint (seed 003 Fig. 9).

    A tendon enters the finger on the palm above the first flexion axis (on the
    abduction axis), then runs along the palm side of each link at 1.05 r from the joint
    axes it crosses (guided by sites 1.5 r either side of the joint), and ends wound on the
    pulley of the joint it drives: anchored on the child's pulley rim, pre-wrapped by
    upper + 0.5 rad, so flexing unwinds it at a constant moment arm r and the wrap angle
    (capstan, eq. (4)) is about upper + 0.2 - q (the last 0.3 rad is tangency).

    Where a tendon crosses a flexion joint it does not drive, it runs on the palm
    (concave) side between a guide on the parent behind the axis and one on the child in
    front of it, so it flexes that joint over the whole range (no pulley can hold it there:
    on the concave side a cable leaves the axis as the joint bends).
    """
    tendons, flex_path = [], []
    swings = any(j.kind == "abd" for j in f.joints)
    first_flex = next((j for j in f.joints if j.kind == "flex"), None)
    for jt in f.joints:
        child = bodies[f"{f.name}_{jt.link}"]
        parent = _parent_of(child, palm)
        assert child.joint is not None
        side, fwd, r = _bend_side(child.joint.axis), np.array([1.0, 0, 0]), jt.pulley_radius
        rim = lambda angle, radius: radius * (np.cos(angle) * fwd + np.sin(angle) * side)  # noqa: E731
        anchor = np.pi / 2 - (jt.upper + PREWRAP)
        middle = (np.pi / 2 - jt.upper / 2 + anchor) / 2
        if swings and jt is first_flex:
            # Flexors enter the finger on the palm, on the abduction axis straight above the
            # first flexion axis: swinging the finger neither pulls them nor bends them
            # back on themselves (the cable runs forward from the wrist all the way).
            knuckle = bodies[f"{f.name}_knuckle"]
            palm.sites.append(Site(f"{jt.name}_before", knuckle.pos + knuckle.rot @ (
                child.pos + child.rot @ (SITE_GAP * r * side))))
            # The tendons that cross the joint cannot enter there: a cable from a point
            # straight above the axis to the proximal link swings to the back of the axis
            # past ~0.95 rad (it would extend the joint). They pass it from a guide on the
            # knuckle CROSS_BACK r behind the axis (on the palm side up to the upper
            # limit, moment arm 0.88-1.45 r), reached from a palm site in line behind it, so
            # the cable runs straight at rest; the price is a small centring pull on the
            # abduction (about CROSS_BACK r sin(abd): at most 2.2 mm on the fingers, 4.7 mm on
            # the thumb at 1 rad).
            palm.sites.append(Site(f"{jt.name}_entry", knuckle.pos + knuckle.rot @ (
                child.pos + child.rot @ (-ENTRY_BACK * r * fwd + SITE_GAP * r * side))))
            knuckle.sites.append(Site(f"{jt.name}_cross", child.pos + child.rot @ (
                -CROSS_BACK * r * fwd + SITE_GAP * r * side)))
        else:
            parent.sites.append(Site(f"{jt.name}_before", child.pos + child.rot @ (
                -SITE_SPAN * r * fwd + SITE_GAP * r * side)))
        child.sites.append(Site(f"{jt.name}_pass", SITE_SPAN * r * fwd + SITE_GAP * r * side))
        child.sites.append(Site(f"{jt.name}_side", rim(middle, 2.0 * r)))
        child.sites.append(Site(f"{jt.name}_anchor", rim(anchor, SITE_GAP * r)))
        child.geoms.append(Geom(f"{jt.name}_pulley", "cylinder", (r, 0.003), np.zeros(3),
                                axis=child.joint.axis, collide=False, group=3,
                                rgba=(0.3, 0.3, 0.9, 1)))
        drive = [("site", f"{jt.name}_before"), ("geom", f"{jt.name}_pulley", f"{jt.name}_side"),
                 ("site", f"{jt.name}_anchor")]
        path = (drive if jt.kind == "abd" else flex_path + drive)
        if jt.kind == "flex":
            if swings and jt is first_flex:
                flex_path = flex_path + [("site", f"{jt.name}_entry"), ("site", f"{jt.name}_cross"),
                                         ("site", f"{jt.name}_pass")]
            else:
                flex_path = flex_path + [("site", f"{jt.name}_before"),
                                         ("site", f"{jt.name}_pass")]
        tendons.append(Tendon(f"{jt.name}_tendon", f"{jt.name}_drum", list(path),
                              [f"{jt.name}_pulley"]))
    return tendons


def _parent_of(child: Body, root: Body) -> Body:
    return next(b for b in root.walk() if child in b.children)


def _forearm(p: HandParameters) -> Body:
    size = p.forearm_size
    n_servos = len(p.joint_names)
    mass = p.forearm_mass + n_servos * p.servo.mass
    centre = np.array([-0.02 - size[0] / 2, 0, 0])  # 2 cm gap behind the wrist centre
    geom = Geom("forearm_geom", "box", tuple(size / 2), centre, rgba=(0.4, 0.4, 0.45, 1))
    return Body("forearm", np.zeros(3), np.eye(3), mass, centre, _box_inertia(mass, size), None,
                [geom])


def _wrist_chain(p: HandParameters, forearm: Body) -> Body:
    """forearm -> (roll link) -> (yaw link) -> palm; the last wrist joint moves the palm."""
    parent = forearm
    link_names = {"forearm_roll": "wrist_roll_link", "wrist_yaw": "wrist_yaw_link"}
    for i, w in enumerate(p.wrist):
        last = i == len(p.wrist) - 1
        joint = Joint(w.name, "hinge", w.axis, w.lower, w.upper, damping=w.damping,
                      frictionloss=p.joint_frictionloss, armature=w.armature,
                      effort=p.servo.torque, velocity=p.servo.speed)
        if last:
            body = _palm(p, joint)
        else:
            body = Body(link_names[w.name], np.zeros(3), np.eye(3), WRIST_LINK_MASS, np.zeros(3),
                        _sphere_inertia(WRIST_LINK_MASS, 0.01), joint)
        parent.children.append(body)
        parent = body
    if not p.wrist:
        parent = _palm(p, None)
        forearm.children.append(parent)
    return parent


def _palm(p: HandParameters, joint: Joint | None) -> Body:
    size = p.palm_size
    mass = p.density * float(np.prod(size))
    centre = np.array([size[0] / 2, 0, 0])
    geom = Geom("palm_geom", "box", tuple(size / 2), centre, rgba=(0.8, 0.8, 0.75, 1))
    palm = Body("palm", np.zeros(3), np.eye(3), mass, centre, _box_inertia(mass, size), joint,
                [geom])
    # where an object rests in the palm: its surface centre, z = palm normal
    palm.sites.append(Site("palm_center", np.array([0.65 * size[0], 0, size[2] / 2]),
                           size=0.005, group=4))
    return palm


def _drums(p: HandParameters, forearm: Body, tendons: list[Tendon]) -> None:
    """One drum body per tendon in the forearm: a slide joint whose qpos is r_w * theta.

    Drums sit in two rows (seed 003: servos "in two rows arranged in a cascade"); the slide
    axis points from the wrist centre to the drum, so taking up cable (+qpos) lengthens the
    tendon path one to one.
    """
    t, s = p.tendons, p.servo
    assert t is not None
    lo, hi = s.angle_range
    for i, tendon in enumerate(tendons):
        row, col = divmod(i, 10)
        pos = np.array([-0.06 - 0.018 * col, 0.012 * (row - 0.5) * 2, -0.01 + 0.02 * row])
        axis = pos / np.linalg.norm(pos)
        joint = Joint(tendon.drum, "slide", axis, t.drum_radius * (lo - 0.2),
                      t.drum_radius * (hi + 0.2),
                      damping=s.damping / t.drum_radius**2,  # back-EMF, at the cable
                      armature=s.rotor_inertia / t.drum_radius**2)  # B / r_w^2
        geom = Geom(f"{tendon.drum}_geom", "cylinder", (t.drum_radius, 0.003), np.zeros(3),
                    axis=np.array([0.0, 1, 0]), collide=False, group=1, rgba=(0.9, 0.6, 0.1, 1))
        site = Site(f"{tendon.drum}_site", np.zeros(3))
        drum = Body(f"{tendon.drum}_body", pos, np.eye(3), t.drum_mass, np.zeros(3),
                    _sphere_inertia(t.drum_mass, t.drum_radius), joint, [geom], [site], urdf=False)
        forearm.children.append(drum)
        tendon.path.insert(0, ("site", "wrist_center"))
        tendon.path.insert(0, ("site", f"{tendon.drum}_site"))


def _markers(p: HandParameters, palm: Body, bodies: dict[str, Body]) -> None:
    """The 22 tracked points of seed 003 Fig. 11 as visible coloured sites (human22)."""
    sx, sy, sz = p.palm_size
    wrist = {"marker_wrist_radial": np.array([0.0, -sy / 2, sz / 2]),
             "marker_wrist_center": np.array([0.0, 0, sz / 2]),
             "marker_wrist_ulnar": np.array([0.0, sy / 2, sz / 2])}
    for name in p.markers:
        if name in wrist:
            palm.sites.append(Site(name, wrist[name], 0.006, 0, (0.1, 0.3, 1.0, 1)))
            continue
        finger, point = name.removeprefix("marker_").split("_", 1)
        f = next(x for x in p.fingers if x.name == finger)
        if point == "tip":
            last = list(f.links)[-1]
            body, pos = bodies[f"{finger}_{last}"], np.array([f.links[last], 0, 0])
            rgba = (1.0, 0.1, 0.1, 1)
        else:
            link = next(j.link for j in f.joints if j.key == point)
            body, pos, rgba = bodies[f"{finger}_{link}"], np.zeros(3), (0.1, 0.9, 0.1, 1)
        body.sites.append(Site(name, pos + np.array([0, 0, f.radii[body.name.split('_')[1]]]),
                               0.006, 0, rgba))


def build_layout(p: HandParameters) -> HandLayout:
    """The full tree: forearm, drums, wrist chain, palm, fingers, routing and markers."""
    forearm = _forearm(p)
    palm = _wrist_chain(p, forearm)
    for f in p.fingers:
        palm.children.append(_finger_chain(f, p))
    bodies = {b.name: b for b in forearm.walk()}
    tendons: list[Tendon] = []
    if p.tendons is not None:
        palm.sites.append(Site("wrist_center", np.zeros(3)))  # on all three wrist axes
        for f in p.fingers:
            tendons += _route_finger(f, palm, bodies)
        _drums(p, forearm, tendons)
    _markers(p, palm, bodies)
    excludes = [("palm", f"{f.name}_proximal") for f in p.fingers]
    tips = [f"{f.name}_tip" for f in p.fingers]
    return HandLayout(forearm, tendons, excludes, tips)
