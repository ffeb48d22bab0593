"""The subject's hand skeleton: calibrated once, then fitted to the 22 tracked points.

Seed 003 (the Pupin hand paper, section 5) tracks 22 points: 5 fingertips, 3 wrist points
and 14 joints (3 per finger, 2 for the thumb), and reports that the distal points are the
noisy ones (Table 1: 0.84 % average length deviation at the metacarpal, 16.11 % at the
distal phalanx). A kinematic chain with the subject's fixed segment lengths lets the
well-measured proximal points carry the distal ones: each frame is fitted as one rigid palm
(6 DoF) plus 19 finger angles, so a bad tip can only move as far as the chain allows.

The skeleton (per finger, in the palm frame): a base point and base rotation on the palm, a
side-swing (abduction) about the base z axis, then flexion about each link's -y axis (the
finger curls toward the palm normal +z, as in the human model of seed 000); each marker sits
on the back (dorsal skin) of its joint, offset along the link's -z by the finger radius
plus the marker ball's (a negative `skin`: +z is the palm side), so the
distance between two markers changes a little on flexion and the model knows it.

Calibration (`calibrate`) holds the hand flat for a few frames (that pose defines every
joint angle as zero and the wrist as neutral), then moves the fingers; a bundle adjustment
over all calibration frames estimates each finger's base, link lengths and skin offsets.
Angle conventions and names are those of the human hand model (`hand_description`'s
`human22` preset): `<f>_abd` positive spreads away from the middle finger (middle: toward
the index; thumb: opposition, out of the palm plane), flexion positive curls. Right hand:
thumb on the radial (-y) side.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from scipy.optimize import least_squares
from scipy.sparse import csr_matrix
from scipy.spatial.transform import Rotation

log = logging.getLogger(__name__)

FINGERS = ("thumb", "index", "middle", "ring", "little")
WRIST_MARKERS = ("marker_wrist_radial", "marker_wrist_center", "marker_wrist_ulnar")
WRIST_JOINTS = ("forearm_roll", "wrist_yaw", "wrist_pitch")
# joints after the side swing, per finger (the thumb has two phalanges, seed 000)
FLEX_JOINTS = {"thumb": ("mcp", "ip"), "index": ("mcp", "pip", "dip"),
               "middle": ("mcp", "pip", "dip"), "ring": ("mcp", "pip", "dip"),
               "little": ("mcp", "pip", "dip")}
# the 14 rotational joints of seed 003 (3 per finger, 2 for the thumb)
SEED_JOINTS = tuple(f"{f}_{j}" for f in FINGERS for j in FLEX_JOINTS[f])
FINGER_JOINTS = tuple(n for f in FINGERS for n in (f"{f}_abd",) + tuple(
    f"{f}_{j}" for j in FLEX_JOINTS[f]))  # 19, the human model's order
# the 22 tracked points, in the human model's order (tips, wrist, joints)
MARKERS = (tuple(f"marker_{f}_tip" for f in FINGERS) + WRIST_MARKERS
           + tuple(f"marker_{f}_{j}" for f in FINGERS for j in FLEX_JOINTS[f]))
N_MARKERS = len(MARKERS)
N_ANGLES = len(FINGER_JOINTS)
N_STATE = 6 + N_ANGLES  # palm rotation vector, palm position, finger angles
# which side a positive side swing moves the finger to (thumb: toward the palm normal)
_RADIAL_POSITIVE = {"index": True, "middle": True, "ring": False, "little": False}
# anatomical prior for the thumb's roll about its own axis at rest, refined by calibration
_THUMB_ROLL0 = np.deg2rad(45.0)
# initial skin offset, m: markers worn on the back of the fingers, a 5 mm radius ball on
# a ~8 mm finger radius (the sign: +z is the palm side); calibration estimates it
_SKIN0 = -0.013
# the knuckle markers stand on the metacarpal heads, as high as the back of the palm
# (~12.5 mm half thickness plus the ball): a few mm higher than the others
_KNUCKLE_SKIN0 = -0.0175


def _skin0(finger: str, n: int) -> np.ndarray:
    """The prior skin offsets of one finger's joint markers, m."""
    out = np.full(n, _SKIN0)
    if finger != "thumb":
        out[0] = _KNUCKLE_SKIN0
    return out

# human ranges (seed 000 model: MCP 2 DoF, PIP/DIP 1 DoF), a little wider: the fit must
# not pin a noisy flat finger against a hard stop far from the truth
_LIMITS = {"abd": (-0.35, 0.35), "mcp": (-0.15, 1.75), "pip": (-0.15, 2.05),
           "dip": (-0.15, 1.75), "ip": (-0.15, 1.55)}
_THUMB_LIMITS = {"abd": (-0.25, 1.3), "mcp": (-0.15, 1.25), "ip": (-0.15, 1.55)}


def marker_chain(finger: str) -> tuple[str, ...]:
    """The markers of one finger, base to tip."""
    return tuple(f"marker_{finger}_{j}" for j in FLEX_JOINTS[finger]) + (f"marker_{finger}_tip",)


_IDX = {m: i for i, m in enumerate(MARKERS)}
_CHAIN_IDX = {f: np.array([_IDX[m] for m in marker_chain(f)]) for f in FINGERS}
_WRIST_IDX = np.array([_IDX[m] for m in WRIST_MARKERS])
_ANGLE_SLICE: dict[str, slice] = {}
_k = 0
for _f in FINGERS:
    _ANGLE_SLICE[_f] = slice(_k, _k + 1 + len(FLEX_JOINTS[_f]))
    _k += 1 + len(FLEX_JOINTS[_f])


def angle_bounds() -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of the 19 finger angles, rad."""
    lo, hi = [], []
    for f in FINGERS:
        table = _THUMB_LIMITS if f == "thumb" else _LIMITS
        for j in ("abd",) + FLEX_JOINTS[f]:
            lo.append(table[j][0])
            hi.append(table[j][1])
    return np.array(lo), np.array(hi)


def rotvec_to_matrix(v: np.ndarray) -> np.ndarray:
    """Rodrigues, batched: (..., 3) -> (..., 3, 3)."""
    v = np.asarray(v, dtype=float)
    theta = np.linalg.norm(v, axis=-1)[..., None, None]
    small = theta < 1e-12
    k = v / np.where(small[..., 0], 1.0, theta[..., 0])
    kx = np.zeros(v.shape[:-1] + (3, 3))
    kx[..., 0, 1], kx[..., 0, 2] = -k[..., 2], k[..., 1]
    kx[..., 1, 0], kx[..., 1, 2] = k[..., 2], -k[..., 0]
    kx[..., 2, 0], kx[..., 2, 1] = -k[..., 1], k[..., 0]
    eye = np.broadcast_to(np.eye(3), kx.shape)
    return np.where(small, eye, eye + np.sin(theta) * kx + (1 - np.cos(theta)) * (kx @ kx))


def _rot_z(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = c, -s, s, c
    out[..., 2, 2] = 1.0
    return out


def _rot_flex(a: np.ndarray) -> np.ndarray:
    """Rotation about -y: the link's x turns toward +z (the finger curls to the palm side)."""
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    out[..., 0, 0], out[..., 0, 2], out[..., 2, 0], out[..., 2, 2] = c, -s, s, c
    out[..., 1, 1] = 1.0
    return out


# Every finger padded to 3 links (the thumb gets a zero-length third link at angle 0 with
# the distal skin), so all five chains are evaluated in one broadcast.
_PAD_ANGLE = np.array([k for i, f in enumerate(FINGERS) for k in
                       range(4 * i, 4 * i + 1 + len(FLEX_JOINTS[f]))])
# padded (finger, slot) of each of the 22 markers; slots 0..2 joint markers, 3 the tip
_PAD_MARKER = np.zeros(N_MARKERS, dtype=int)
for _i, _f in enumerate(FINGERS):
    _slots = list(range(len(FLEX_JOINTS[_f]))) + [3]
    for _m, _s in zip(marker_chain(_f), _slots):
        _PAD_MARKER[MARKERS.index(_m)] = 4 * _i + _s


def chain_markers(base: np.ndarray, rot: np.ndarray, sign: np.ndarray, lengths: np.ndarray,
                  skin: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Padded finger markers in the palm frame.

    base (5, 3), rot (5, 3, 3), sign (5,), lengths and skin (5, 3), angles (..., 19) ->
    (..., 5, 4, 3): per finger the three joint markers and the tip. Flexion axes of one
    finger are parallel, so link k points along the summed flexion angle.
    """
    pad = np.zeros(angles.shape[:-1] + (20,))
    pad[..., _PAD_ANGLE] = angles
    pad = pad.reshape(angles.shape[:-1] + (5, 4))
    a = sign * pad[..., 0]
    ca, sa = np.cos(a)[..., None], np.sin(a)[..., None]
    r0, r1, r2 = rot[..., 0], rot[..., 1], rot[..., 2]
    a1 = ca * r0 + sa * r1  # along the finger after the side swing
    a3 = np.broadcast_to(r2, a1.shape)
    theta = np.cumsum(pad[..., 1:], axis=-1)[..., None]  # (..., 5, 3, 1)
    x = np.cos(theta) * a1[..., None, :] + np.sin(theta) * a3[..., None, :]
    z = -np.sin(theta) * a1[..., None, :] + np.cos(theta) * a3[..., None, :]
    steps = lengths[..., None] * x
    origins = base[..., :, None, :] + np.cumsum(steps, axis=-2) - steps
    joints = origins + skin[..., None] * z
    tip = joints[..., 2, :] + steps[..., 2, :]
    return np.concatenate([joints, tip[..., None, :]], axis=-2)


def _padded(lengths: np.ndarray, skin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if len(lengths) == 3:
        return lengths, skin
    return np.r_[lengths, 0.0], np.r_[skin, skin[-1]]


@dataclass
class FingerSkeleton:
    """One finger of the subject, in the palm frame (m, rotation matrix)."""

    base: np.ndarray  # (3,) the first joint's centre
    rot: np.ndarray  # (3, 3) columns: along the finger, side, palm normal of the finger
    lengths: np.ndarray  # (n_links,) joint centre to joint centre; last: to the tip point
    skin: np.ndarray  # (n_links,) marker offset along each link's z (< 0: the back)
    abd_sign: float  # +1/-1: abduction is about abd_sign * z

    def to_dict(self) -> dict:
        return {"base": self.base.tolist(), "rot": self.rot.tolist(),
                "lengths": self.lengths.tolist(), "skin": self.skin.tolist(),
                "abd_sign": float(self.abd_sign)}

    @classmethod
    def from_dict(cls, d: dict) -> FingerSkeleton:
        return cls(np.array(d["base"], float), np.array(d["rot"], float),
                   np.array(d["lengths"], float), np.array(d["skin"], float),
                   float(d["abd_sign"]))


@dataclass
class HandSkeleton:
    """The subject: wrist markers and five fingers in the palm frame."""

    wrist: np.ndarray  # (3, 3) the wrist markers, palm frame
    fingers: dict[str, FingerSkeleton]
    reference_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    # camera-frame palm rotation in the flat reference pose: the wrist's neutral

    def packed(self) -> tuple[np.ndarray, ...]:
        """(base, rot, sign, lengths, skin) padded for `chain_markers`."""
        if getattr(self, "_packed", None) is None:
            pads = [_padded(self.fingers[f].lengths, self.fingers[f].skin) for f in FINGERS]
            self._packed = (np.array([self.fingers[f].base for f in FINGERS]),
                            np.array([self.fingers[f].rot for f in FINGERS]),
                            np.array([self.fingers[f].abd_sign for f in FINGERS]),
                            np.array([p[0] for p in pads]), np.array([p[1] for p in pads]))
        return self._packed

    def palm_points(self, angles: np.ndarray) -> np.ndarray:
        """The 22 points in the palm frame: angles (..., 19) -> (..., 22, 3)."""
        angles = np.asarray(angles, dtype=float)
        return assemble(self.wrist, chain_markers(*self.packed(), angles))

    def points(self, state: np.ndarray) -> np.ndarray:
        """The 22 points in the camera frame: state (..., 25) -> (..., 22, 3)."""
        state = np.asarray(state, dtype=float)
        rot = rotvec_to_matrix(state[..., :3])
        local = self.palm_points(state[..., 6:])
        return local @ np.swapaxes(rot, -1, -2) + state[..., None, 3:6]

    def segment_lengths(self, finger: str) -> np.ndarray:
        return self.fingers[finger].lengths.copy()

    def wrist_angles(self, palm_rotvec: np.ndarray) -> np.ndarray:
        """forearm_roll, wrist_yaw, wrist_pitch, rad, of the palm relative to the reference.

        The wrist gimbal of the human model: R = Rx(roll) Rz(yaw) R_-y(pitch), intrinsic.
        """
        rel = self.reference_rotation.T @ rotvec_to_matrix(palm_rotvec)
        roll, yaw, y = Rotation.from_matrix(rel).as_euler("XZY")
        return np.array([roll, yaw, -y])

    def to_yaml(self, path: str | Path) -> None:
        doc = {"wrist": self.wrist.tolist(), "reference_rotation": self.reference_rotation.tolist(),
               "fingers": {f: s.to_dict() for f, s in self.fingers.items()}}
        Path(path).write_text(yaml.safe_dump(doc, sort_keys=False))

    @classmethod
    def from_yaml(cls, path: str | Path) -> HandSkeleton:
        doc = yaml.safe_load(Path(path).read_text())
        try:
            return cls(np.array(doc["wrist"], float).reshape(3, 3),
                       {f: FingerSkeleton.from_dict(doc["fingers"][f]) for f in FINGERS},
                       np.array(doc.get("reference_rotation", np.eye(3)), float).reshape(3, 3))
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise ValueError(f"{path}: not a hand skeleton file (missing or bad {exc})") from exc


def assemble(wrist: np.ndarray, padded: np.ndarray) -> np.ndarray:
    """The 22 points from the wrist markers (3, 3) and padded finger markers (..., 5, 4, 3)."""
    flat = padded.reshape(padded.shape[:-3] + (20, 3))
    out = flat[..., _PAD_MARKER, :].copy()
    out[..., _WRIST_IDX, :] = wrist
    return out


def _frame_from_flat(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Palm frame (rotation, origin) from a flat hand: origin the wrist centre marker,
    y toward the ulnar wrist marker, x toward the knuckles of the four fingers."""
    radial, centre, ulnar = points[_WRIST_IDX]
    y = ulnar - radial
    y /= np.linalg.norm(y)
    knuckles = np.mean([points[_CHAIN_IDX[f][0]] for f in FINGERS[1:]], axis=0)
    x = knuckles - centre
    x -= y * (x @ y)
    x /= np.linalg.norm(x)
    return np.column_stack([x, y, np.cross(x, y)]), centre


def _initial_finger(f: str, local: np.ndarray) -> FingerSkeleton:
    """First guess of a finger from the flat pose (palm-frame chain markers)."""
    x = local[-1] - local[0]
    x /= np.linalg.norm(x)
    z0 = np.array([0.0, 0, 1])
    z0 = z0 - x * (z0 @ x)
    z0 /= np.linalg.norm(z0)
    if f == "thumb":  # rolled about its axis so that its swing leaves the palm plane
        z0 = np.cos(_THUMB_ROLL0) * z0 - np.sin(_THUMB_ROLL0) * np.cross(x, z0)
    y = np.cross(z0, x)
    rot = np.column_stack([x, y, z0])
    n = len(local) - 1
    lengths = np.linalg.norm(np.diff(local, axis=0), axis=1)
    skin = _skin0(f, n)
    if f == "thumb":
        sign = 1.0 if y[2] > 0 else -1.0  # positive swing toward the palm normal
    else:
        radial = y[1] < 0
        sign = 1.0 if radial == _RADIAL_POSITIVE[f] else -1.0
    return FingerSkeleton(local[0] - skin[0] * z0, rot, lengths, skin, sign)


def calibrate(flat: np.ndarray, motion: np.ndarray, flat_confidence: np.ndarray | None = None,
              motion_confidence: np.ndarray | None = None,
              motion_states: np.ndarray | None = None, max_nfev: int = 60) -> HandSkeleton:
    """Estimate the subject's skeleton.

    flat: (n_flat, 22, 3) camera-frame points with the hand held flat and still (joint
    angles zero, wrist neutral); motion: (n, 22, 3) frames where the fingers flex and spread
    (the more range, the better the skin offsets). Confidences (same leading shape, 22) of
    0 mark a missing marker. `motion_states` (n, 25): first guesses of the motion frames'
    states (e.g. fits with a flat-pose-only skeleton), which speed the adjustment up.
    With no motion frames the skin offsets stay at their first guess.
    Returns the skeleton in the palm frame of the flat pose.
    """
    flat = np.asarray(flat, dtype=float).reshape(-1, N_MARKERS, 3)
    motion = np.asarray(motion, dtype=float).reshape(-1, N_MARKERS, 3)
    fw = np.ones(flat.shape[:2]) if flat_confidence is None else np.asarray(flat_confidence, float)
    mw = (np.ones(motion.shape[:2]) if motion_confidence is None
          else np.asarray(motion_confidence, float))
    fw = np.where(np.isfinite(flat).all(axis=2), np.nan_to_num(fw), 0.0)
    mw = np.where(np.isfinite(motion).all(axis=2), np.nan_to_num(mw), 0.0)
    flat, motion = np.nan_to_num(flat), np.nan_to_num(motion)
    ok = fw > 0
    if not ok.any(axis=0).all():
        missing = [MARKERS[i] for i in np.flatnonzero(~ok.any(axis=0))]
        raise ValueError(f"calibration: markers never seen in the flat pose: {missing}")
    ref = np.array([np.median(flat[ok[:, i], i], axis=0) for i in range(N_MARKERS)])
    rot0, origin0 = _frame_from_flat(ref)
    local = (ref - origin0) @ rot0
    init = {f: _initial_finger(f, local[_CHAIN_IDX[f]]) for f in FINGERS}
    wrist = local[_WRIST_IDX]

    # subject parameters: per finger base (3), rotation correction (3), lengths, skins
    sizes = {f: 6 + 2 * len(init[f].lengths) for f in FINGERS}
    n_sub = sum(sizes.values())
    n = len(motion)
    motion_local = motion  # camera frame; per-frame palm poses are unknowns

    signs = np.array([init[f].abd_sign for f in FINGERS])

    def unpack(p: np.ndarray) -> dict[str, tuple]:
        """Subject parameters (..., n_sub) -> per finger (base, rot, lengths, skin)."""
        out, k = {}, 0
        for f in FINGERS:
            s0 = init[f]
            m = len(s0.lengths)
            base = s0.base + p[..., k:k + 3]
            rot = rotvec_to_matrix(p[..., k + 3:k + 6]) @ s0.rot
            lengths = s0.lengths + p[..., k + 6:k + 6 + m]
            skin = s0.skin + p[..., k + 6 + m:k + 6 + 2 * m]
            out[f] = (base, rot, lengths, skin)
            k += sizes[f]
        return out

    def chain_points(params: dict, angles: np.ndarray, frames_axis: bool = False) -> np.ndarray:
        def pad(a: np.ndarray, last: np.ndarray) -> np.ndarray:
            return a if a.shape[-1] == 3 else np.concatenate([a, last], axis=-1)
        lengths = [pad(params[f][2], np.zeros_like(params[f][2][..., -1:])) for f in FINGERS]
        skins = [pad(params[f][3], params[f][3][..., -1:]) for f in FINGERS]
        packed = [np.stack([params[f][0] for f in FINGERS], axis=-2),
                  np.stack([params[f][1] for f in FINGERS], axis=-3), signs,
                  np.stack(lengths, axis=-2), np.stack(skins, axis=-2)]
        if frames_axis:  # subject batch (B, ...) against frames (B, n, 19)
            packed = [packed[0][..., None, :, :], packed[1][..., None, :, :, :], signs,
                      packed[3][..., None, :, :], packed[4][..., None, :, :]]
        return assemble(wrist, chain_markers(*packed, angles))

    # initial per-frame states: palm by Kabsch on the wrist and knuckle markers, angles 0
    states0 = np.zeros((n, N_STATE))
    rest = chain_points(unpack(np.zeros(n_sub)), np.zeros(N_ANGLES))
    for i in range(n):
        if motion_states is not None:
            states0[i] = motion_states[i]
        else:
            states0[i, :6] = _kabsch_state(rest, motion[i], mw[i])
    lo_a, hi_a = angle_bounds()
    x0 = np.concatenate([np.zeros(n_sub), states0.ravel()])
    lo = np.concatenate([np.full(n_sub, -np.inf), np.tile(np.r_[np.full(6, -np.inf), lo_a], n)])
    hi = np.concatenate([np.full(n_sub, np.inf), np.tile(np.r_[np.full(6, np.inf), hi_a], n)])
    x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
    ref_w = np.sqrt(fw.mean(axis=0))
    mot_w = np.sqrt(mw)
    root_n = np.sqrt(max(n, 1))

    skin0 = np.concatenate([_skin0(f, len(init[f].skin)) for f in FINGERS])

    def residuals(x: np.ndarray) -> np.ndarray:
        """Batched: x (..., n_sub + n * 25) -> (..., n_residuals)."""
        lead = x.shape[:-1]
        params = unpack(x[..., :n_sub])
        st = x[..., n_sub:].reshape(lead + (n, N_STATE))
        r_ref = (chain_points(params, np.zeros(N_ANGLES)) - local) * ref_w[:, None]
        rot = rotvec_to_matrix(st[..., :3])
        pts = (chain_points(params, st[..., 6:], frames_axis=True) @ np.swapaxes(rot, -1, -2)
               + st[..., None, 3:6])
        r_mot = (pts - motion) * mot_w[..., None]
        # a faint pull of every angle to 0 keeps joints whose markers were never seen in a
        # frame determined (0.1 mm of residual per rad: no measurable bias); skin offsets
        # are seen only through small marker shifts on flexion: a prior at a typical finger
        # radius (1 mm off costs 0.3 mm per frame) keeps them sane
        skins = np.concatenate([params[f][3] for f in FINGERS], axis=-1) - skin0
        return np.concatenate([r_ref.reshape(lead + (-1,)) * root_n, r_mot.reshape(lead + (-1,)),
                               1e-4 * st[..., 6:].reshape(lead + (-1,)), 0.3 * root_n * skins],
                              axis=-1)

    rows_ref = N_MARKERS * 3
    rows_all = rows_ref * (n + 1)
    n_rows = rows_all + n * N_ANGLES + sum(len(init[f].skin) for f in FINGERS)
    n_cols = n_sub + n * N_STATE
    # sparse structure of the frame columns: frame i's state touches its own marker rows
    # and its own angle-prior rows; all frames' column j are perturbed together
    frame_rows, frame_cols, frame_group = [], [], []
    for i in range(n):
        for j in range(N_STATE):
            rows = list(range(rows_ref * (i + 1), rows_ref * (i + 2)))
            if j >= 6:
                rows.append(rows_all + i * N_ANGLES + j - 6)
            frame_rows += rows
            frame_cols += [n_sub + i * N_STATE + j] * len(rows)
            frame_group += [j] * len(rows)
    frame_rows_a, frame_cols_a = np.array(frame_rows, int), np.array(frame_cols, int)
    frame_group_a = np.array(frame_group, int)
    step = 1e-6
    perturb = np.zeros((n_sub + N_STATE, n_cols))
    perturb[np.arange(n_sub), np.arange(n_sub)] = step
    for j in range(N_STATE):
        perturb[n_sub + j, n_sub + j::N_STATE] = step

    def jacobian(x: np.ndarray) -> csr_matrix:
        r0 = residuals(x)
        diff = (residuals(x + perturb) - r0) / step  # (n_sub + 25, n_rows), one batch
        sub = diff[:n_sub].T
        sub_rows, sub_cols = np.nonzero(sub)
        data = np.r_[sub[sub_rows, sub_cols], diff[n_sub + frame_group_a, frame_rows_a]]
        rows = np.r_[sub_rows, frame_rows_a]
        cols = np.r_[sub_cols, frame_cols_a]
        return csr_matrix((data, (rows, cols)), shape=(n_rows, n_cols))

    t_start = time.perf_counter()
    sol = least_squares(residuals, x0, jac=jacobian, bounds=(lo, hi), x_scale="jac",
                        loss="soft_l1", f_scale=0.005, max_nfev=max_nfev, tr_solver="lsmr")
    log.debug("calibration: %d frames, %d evaluations, %.1f s", n, sol.nfev,
              time.perf_counter() - t_start)
    params = unpack(sol.x[:n_sub])
    fingers = {f: FingerSkeleton(params[f][0], params[f][1], params[f][2], params[f][3],
                                 init[f].abd_sign) for f in FINGERS}
    return HandSkeleton(wrist, fingers, rot0)


def _kabsch_state(model: np.ndarray, observed: np.ndarray, weight: np.ndarray,
                  indices: np.ndarray | None = None) -> np.ndarray:
    """Palm rotation vector and position that best move the wrist and knuckle markers of
    `model` (palm frame) onto `observed` (camera frame)."""
    if indices is None:
        indices = np.r_[_WRIST_IDX, [_CHAIN_IDX[f][0] for f in FINGERS[1:]]]
    w = np.asarray(weight, float)[indices]
    if np.count_nonzero(w > 0) < 3:
        raise ValueError("fewer than 3 palm markers seen")
    a, b = model[indices], observed[indices]
    ca, cb = (w @ a) / w.sum(), (w @ b) / w.sum()
    h = ((a - ca) * w[:, None]).T @ (b - cb)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rot = vt.T @ np.diag([1, 1, d]) @ u.T
    return np.r_[Rotation.from_matrix(rot).as_rotvec(), cb - rot @ ca]


# Priors for joints the camera does not see (weights: m of residual per rad, against the
# ~25 mm per rad a seen phalanx gives, so they decide only what the markers leave open;
# each is scaled by how unseen its joint is, so seen joints are not biased):
# - intra-finger coupling: theta_DIP = 2/3 theta_PIP (J. Lin, Y. Wu, T. S. Huang,
#   "Modeling the constraints of human hand motion", IEEE Workshop on Human Motion 2000,
#   after Rijpkema and Girard 1991), the standard constraint of hand tracking, and PIP
#   with MCP (a finger closing freely flexes its joints together); the ratios start
#   there and are then the subject's own, learned while the finger is seen
#   (`CouplingRatios`): a grasp's posture sets them (a precision grasp flexes the MCP
#   alone), and the hidden finger keeps the posture it was closing with;
# - neighbour synergy: adjacent fingers flex together (M. Santello, M. Flanders,
#   J. F. Soechting, "Postural hand synergies for tool use", J. Neurosci. 18, 1998: one
#   synergy, all fingers closing together, explains most of grasp postures), so a hidden
#   finger's joint is pulled to its seen neighbour's, fingers chained index to little.
# - side swing of a flexed finger: the MCP collateral ligaments tighten in flexion and
#   all but lock the side swing at 90 deg (I. A. Kapandji, "The Physiology of the Joints",
#   vol. 1, the metacarpophalangeal joints), and there a side swing only rolls the
#   proximal phalanx about itself, which markers on its back barely show: a flexed
#   finger's side swing is pulled toward straight, by sin^2 of its MCP flexion.
DIP_PIP_RATIO = 2.0 / 3.0
PIP_MCP_RATIO = 1.0
FLEXED_ABD_WEIGHT = 0.030
COUPLING_WEIGHT = 0.010
SYNERGY_WEIGHT = 0.0015
_NEIGHBOURS = (("index", "middle"), ("middle", "ring"), ("ring", "little"))


def _angle_index(name: str) -> int:
    return FINGER_JOINTS.index(name)


class CouplingRatios:
    """Per finger (not the thumb) the PIP/MCP and DIP/PIP ratios of the subject's current
    motion: start at the standard ones, follow what is seen (an exponential average over
    frames where both joints of a pair are seen and flexed), hold while hidden."""

    def __init__(self, rate: float = 0.2, min_flexion: float = 0.35,
                 seen_threshold: float = 0.3) -> None:
        self.rate, self.min_flexion, self.seen_threshold = rate, min_flexion, seen_threshold
        self.ratios = {f: np.array([PIP_MCP_RATIO, DIP_PIP_RATIO]) for f in FINGERS[1:]}

    def update(self, angles: np.ndarray, joint_confidence: np.ndarray) -> None:
        for f, r in self.ratios.items():
            idx = [_angle_index(f"{f}_{j}") for j in ("mcp", "pip", "dip")]
            q, c = np.asarray(angles)[idx], np.asarray(joint_confidence)[idx]
            for k, (lo, hi) in enumerate(((0.1, 1.6), (0.2, 1.2))):
                if min(c[k], c[k + 1]) >= self.seen_threshold and q[k] > self.min_flexion:
                    r[k] += self.rate * (np.clip(q[k + 1] / q[k], lo, hi) - r[k])


def hidden_joint_prior(joint_confidence: np.ndarray, angles: np.ndarray | None = None,
                       ratios: CouplingRatios | None = None
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Linear prior rows A (k, 19) with weights w (k,): the residuals w * (A @ angles)
    pull hidden joints to their coupled and neighbouring joints (zero weight where both
    ends are seen), and, given the current `angles` (19,), a flexed finger's side swing
    toward straight. joint_confidence: the 19 finger joints' in [0, 1]."""
    hidden = 1.0 - np.clip(np.asarray(joint_confidence, float)[:N_ANGLES], 0.0, 1.0)
    rows, weights = [], []
    if angles is not None:
        for f in FINGERS[1:]:
            row = np.zeros(N_ANGLES)
            row[_angle_index(f"{f}_abd")] = 1.0
            rows.append(row)
            weights.append(FLEXED_ABD_WEIGHT * np.sin(np.clip(
                angles[_angle_index(f"{f}_mcp")], 0.0, np.pi / 2)) ** 2)
    for f in FINGERS[1:]:
        mcp, pip, dip = (_angle_index(f"{f}_{j}") for j in ("mcp", "pip", "dip"))
        pip_mcp, dip_pip = (ratios.ratios[f] if ratios is not None
                            else (PIP_MCP_RATIO, DIP_PIP_RATIO))
        row = np.zeros(N_ANGLES)
        row[dip], row[pip] = 1.0, -dip_pip
        rows.append(row)
        weights.append(COUPLING_WEIGHT * max(hidden[dip], 0.25 * hidden[pip]))
        row = np.zeros(N_ANGLES)
        row[pip], row[mcp] = 1.0, -pip_mcp
        rows.append(row)
        weights.append(COUPLING_WEIGHT * hidden[pip])
    for a, b in _NEIGHBOURS:
        for j in ("mcp", "pip", "dip"):
            ia, ib = _angle_index(f"{a}_{j}"), _angle_index(f"{b}_{j}")
            row = np.zeros(N_ANGLES)
            row[ia], row[ib] = 1.0, -1.0
            rows.append(row)
            # pull as far as either of the pair is hidden: a seen finger's markers outweigh
            # it, and two hidden neighbours (ring and little) stay together, chained to
            # the nearest seen one
            weights.append(SYNERGY_WEIGHT * max(hidden[ia], hidden[ib]))
    return np.array(rows), np.array(weights)


@dataclass
class SkeletonFit:
    """One fitted frame."""

    state: np.ndarray  # (25,) palm rotation vector, palm position (camera frame), angles
    points: np.ndarray  # (22, 3) the skeleton's markers, camera frame, m
    residual: np.ndarray  # (22,) distance of each observed marker to the skeleton, m
    wrist: np.ndarray  # (3,) forearm_roll, wrist_yaw, wrist_pitch relative to the reference

    @property
    def angles(self) -> np.ndarray:
        """The 19 finger angles in FINGER_JOINTS order, rad."""
        return self.state[6:]

    def joint_dict(self) -> dict[str, float]:
        out = dict(zip(FINGER_JOINTS, self.angles.tolist()))
        out.update(zip(WRIST_JOINTS, self.wrist.tolist()))
        return out


class SkeletonFitter:
    """Fits a calibrated skeleton to one frame of labelled points.

    Robust (soft-L1) least squares over the palm pose and the 19 angles within the human
    ranges (Levenberg-Marquardt, projected onto the ranges); a missing marker (confidence
    0) drops out, and a weak prior toward `prior`
    (the filter's prediction) keeps the unobserved joints where they were predicted.
    """

    def __init__(self, skeleton: HandSkeleton, prior_weight: float = 0.002,
                 outlier_scale: float = 0.006, max_iterations: int = 12) -> None:
        self.skeleton = skeleton
        self.max_iterations = max_iterations
        self.prior_weight = prior_weight  # m of residual per rad of departure from the prior
        self.outlier_scale = outlier_scale  # m: beyond this a marker residual counts as L1
        self._lo = np.r_[np.full(6, -np.inf), angle_bounds()[0]]
        self._hi = np.r_[np.full(6, np.inf), angle_bounds()[1]]
        self._step = np.r_[np.full(3, 1e-6), np.full(3, 1e-7), np.full(N_ANGLES, 1e-6)]

    def initial_state(self, points: np.ndarray, confidence: np.ndarray) -> np.ndarray:
        """A starting state from the palm markers alone, fingers straight."""
        rest = self.skeleton.palm_points(np.zeros(N_ANGLES))
        return np.r_[_kabsch_state(rest, points, confidence), np.zeros(N_ANGLES)]

    def fit(self, points: np.ndarray, confidence: np.ndarray, x0: np.ndarray | None = None,
            prior: np.ndarray | None = None,
            joint_confidence: np.ndarray | None = None,
            ratios: CouplingRatios | None = None) -> SkeletonFit:
        """joint_confidence (19 or 22,): how well each finger joint is seen; hidden ones
        follow the hand's DIP-PIP coupling and neighbour synergy (`hidden_joint_prior`)."""
        points = np.asarray(points, dtype=float)
        conf = np.clip(np.nan_to_num(np.asarray(confidence, dtype=float)), 0.0, 1.0)
        conf[~np.isfinite(points).all(axis=1)] = 0.0
        points = np.nan_to_num(points)
        if x0 is None:
            x0 = self.initial_state(points, conf)
        prior = x0 if prior is None else prior
        skel, pw, sc = self.skeleton, self.prior_weight, self.outlier_scale
        lo, hi = self._lo, self._hi
        steps = np.diag(self._step)
        x = np.clip(np.asarray(x0, float), lo, hi)
        if joint_confidence is None:
            syn_a, syn_w = np.zeros((0, N_ANGLES)), np.zeros(0)
        else:
            syn_a, syn_w = hidden_joint_prior(joint_confidence, prior[6:], ratios)
        syn_h = (syn_a * syn_w[:, None] ** 2).T @ syn_a  # its normal matrix, (19, 19)

        def cost(x: np.ndarray, res: np.ndarray | None = None) -> tuple[float, np.ndarray]:
            res = skel.points(x) - points if res is None else res
            d2 = np.sum(res**2, axis=1)
            # soft-L1 on each marker's distance (robust to a mislabelled point)
            c = np.sum(conf * 2 * sc**2 * (np.sqrt(1 + d2 / sc**2) - 1))
            return (c + np.sum((pw * (x[6:] - prior[6:])) ** 2)
                    + np.sum((syn_w * (syn_a @ x[6:])) ** 2)), res

        # Levenberg-Marquardt with iteratively reweighted residuals inside the joint
        # ranges (a projected step): the batched forward kinematics gives the whole
        # finite-difference Jacobian in one evaluation, so an iteration costs ~two FKs
        c0, res = cost(x)
        lam = 1e-3
        for _ in range(self.max_iterations):
            w = conf / np.sqrt(1 + np.sum(res**2, axis=1) / sc**2)  # IRLS weights
            jac = (skel.points(x + steps) - (res + points)) / self._step[:, None, None]
            jm = jac.reshape(N_STATE, -1).T * np.repeat(np.sqrt(w), 3)[:, None]
            rm = (res * np.sqrt(w)[:, None]).ravel()
            a = jm.T @ jm
            a[6:, 6:] += pw**2 * np.eye(N_ANGLES) + syn_h
            g = jm.T @ rm
            g[6:] += pw**2 * (x[6:] - prior[6:]) + syn_h @ x[6:]
            improved = False
            for _ in range(6):
                try:
                    dx = -np.linalg.solve(a + lam * np.diag(np.diag(a) + 1e-12), g)
                except np.linalg.LinAlgError:
                    lam *= 10
                    continue
                xn = np.clip(x + dx, lo, hi)
                cn, rn = cost(xn)
                if cn < c0:
                    improved = True
                    step = np.max(np.abs(xn - x))
                    x, c0, res = xn, cn, rn
                    lam = max(lam * 0.3, 1e-7)
                    break
                lam *= 10
            if not improved or step < 1e-5:
                break

        fitted = skel.points(x)
        residual = np.linalg.norm(fitted - points, axis=1)
        return SkeletonFit(x, fitted, residual, skel.wrist_angles(x[:3]))
