"""Where each tendon's cable slides: its crossings and their wrap angles.

Capstan friction (seed 003_9124894946db046b eq. (4), F' = F e^(-mu alpha)) acts where the
cable slides over a guide, a pulley or a joint it crosses, not where it is fixed. For a
MuJoCo spatial tendon read as a cable:

* it is fixed at its first site (the servo drum end, where the series spring sits, seed
  003 Fig. 4a) and at its last site (the anchor on the link it drives);
* path points on the body of the first site, and the run of points on the body of the
  last site (the driving pulley the cable is wound on and unwinds from), do not slide;
* every other path point slides, and all points of one body slide at the same rate (the
  segments between them are fixed in that body). One run of consecutive points on one
  body is a *crossing*; its wrap angle is how far the path turns there.

The cable slides past a crossing at the rate the path length from the crossing to the
anchor changes, so a spatial tendon over that sub-path (``sub_path``) has exactly the
sliding velocity as its velocity: that is where a simulator puts the friction.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class Crossing:
    """One place a tendon's cable slides over a body."""

    name: str  # "<tendon>@<body>"
    tendon: int  # tendon id in the model it was read from
    tendon_name: str
    body: str  # the body the cable slides over
    elements: tuple[int, ...]  # model wrap indices (tendon_adr-based) of this crossing
    sub_path: tuple[tuple[str, ...], ...]  # ("site", name) / ("geom", name, sidesite) hops


def _element(model: mujoco.MjModel, e: int) -> tuple[str, int, int]:
    """(kind, object id, body id) of wrap element e; kind "site", "geom" or "other"."""
    typ = int(model.wrap_type[e])
    obj = int(model.wrap_objid[e])
    if typ == int(mujoco.mjtWrap.mjWRAP_SITE):
        return "site", obj, int(model.site_bodyid[obj])
    if typ in (int(mujoco.mjtWrap.mjWRAP_CYLINDER), int(mujoco.mjtWrap.mjWRAP_SPHERE)):
        return "geom", obj, int(model.geom_bodyid[obj])
    return "other", obj, -1


def _hop(model: mujoco.MjModel, e: int) -> tuple[str, ...] | None:
    kind, obj, _ = _element(model, e)
    if kind == "site":
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, obj)
        return ("site", name) if name else None
    if kind == "geom":
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, obj)
        side = int(model.wrap_prm[e])
        side_name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, side) if side >= 0 else ""
        return ("geom", name, side_name or "") if name else None
    return None


def tendon_crossings(model: mujoco.MjModel, tendons: list[int] | None = None) -> list[Crossing]:
    """The crossings of each spatial tendon (all tendons, or the given ids), path order.

    Tendons with pulleys (branching paths), joint wraps or unnamed path objects have none.
    """
    out: list[Crossing] = []
    ids = range(model.ntendon) if tendons is None else tendons
    for t in ids:
        adr, num = int(model.tendon_adr[t]), int(model.tendon_num[t])
        elems = [_element(model, e) for e in range(adr, adr + num)]
        hops = [_hop(model, e) for e in range(adr, adr + num)]
        if num < 3 or any(k == "other" for k, _, _ in elems) or any(h is None for h in hops):
            continue
        if elems[0][0] != "site" or elems[-1][0] != "site":
            continue
        first_body, last_body = elems[0][2], elems[-1][2]
        end = num - 1
        while end > 0 and elems[end - 1][2] == last_body:
            end -= 1  # the run on the anchor's body: wound on, not sliding
        start = 1
        while start < end and elems[start][2] == first_body:
            start += 1  # fixed with the drum end
        tname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TENDON, t) or f"tendon_{t}"
        i = start
        while i < end:
            j = i
            while j + 1 < end and elems[j + 1][2] == elems[i][2]:
                j += 1
            # the sub-path must begin at a site: a crossing that starts with a geom starts
            # its sub-path at the site before it (on another body: stated approximation)
            k = i if elems[i][0] == "site" else i - 1
            body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, elems[i][2]) or "world"
            out.append(Crossing(f"{tname}@{body}", t, tname, body,
                                tuple(range(adr + i, adr + j + 1)),
                                tuple(hops[k:])))
            i = j + 1
    return out


class CrossingWraps:
    """Wrap angle of each crossing from a solved MjData (after mj_tendon / mj_forward).

    The turning angle at a path point is the angle between the incoming and outgoing
    segments; a crossing's wrap is the sum over its points (a geom's two tangent points
    together give the arc it wraps). Index arrays are cached per wrapping state.
    """

    def __init__(self, model: mujoco.MjModel, crossings: list[Crossing]) -> None:
        self.model = model
        self.crossings = crossings
        self._cache: dict[bytes, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}

    def _indices(self, data: mujoco.MjData) -> tuple[np.ndarray, ...]:
        key = data.ten_wrapnum.tobytes()
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        m = self.model
        objs = data.wrap_obj.reshape(-1)
        prev, cur, nxt, owner = [], [], [], []
        for c_index, c in enumerate(self.crossings):
            t = c.tendon
            adr, num = int(data.ten_wrapadr[t]), int(data.ten_wrapnum[t])
            # walk the model elements and the solved points together
            point = adr
            for e in range(int(m.tendon_adr[t]), int(m.tendon_adr[t] + m.tendon_num[t])):
                kind, obj, _ = _element(m, e)
                if kind == "site":
                    pts = [point]
                    point += 1
                elif point < adr + num and objs[point] == obj:
                    pts = [point, point + 1]
                    point += 2
                else:
                    pts = []  # geom not wrapped: a straight segment past it
                if e in c.elements:
                    for p in pts:
                        if adr < p < adr + num - 1:
                            prev.append(p - 1)
                            cur.append(p)
                            nxt.append(p + 1)
                            owner.append(c_index)
        out = tuple(np.asarray(a, dtype=int) for a in (prev, cur, nxt, owner))
        if len(self._cache) > 64:
            self._cache.clear()
        self._cache[key] = out
        return out

    def __call__(self, data: mujoco.MjData) -> np.ndarray:
        prev, cur, nxt, owner = self._indices(data)
        pts = data.wrap_xpos.reshape(-1, 3)
        a = pts[cur] - pts[prev]
        b = pts[nxt] - pts[cur]
        cross = np.linalg.norm(np.cross(a, b), axis=1)
        angle = np.arctan2(cross, np.einsum("ij,ij->i", a, b))
        return np.bincount(owner, weights=angle, minlength=len(self.crossings))
