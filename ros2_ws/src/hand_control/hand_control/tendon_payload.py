"""Design study of seed 003_9124894946db046b Fig. 10: a Pupin finger bent along an imposed
joint trajectory while a payload on its distal phalanx pushes along the phalanx's axis
(toward the palm, as when the fingertip presses end-on); the joint torques, the tendon
tensions and the tendon drag lengths over time, then the check against the servo.

Per time step (inverse statics plus dynamics, MuJoCo terms from HandDynamics):

    tau = M q'' + C q' + G - tau_c (return springs, damping) + tau_mu - J^T F
    f   = allocation of tau over the finger's tendons (eq. (2), TendonAllocator)
    f_m = f e^(mu alpha) at the drum, the cable pulled in against the load (eq. (4),
          mu = 0.14, alpha the wrap where the cable slides: HandModel.sliding_wrap)
    drag = delta_h(q) + f_m / k: cable the drum winds (excursion plus series-spring
          stretch, k = 3.30 kg/cm)

The servo check: the largest drum-side tension against the rated 89 N (0.89 N m on a
10 mm-diameter drum, seed 003 Table 1); the seed's 30 N check as the seed states it (of
the 89 N, what is left at the finger after the friction loss, per tendon: 89 e^(-mu alpha)
>= 30 N); and, stricter, whether the finger resists 30 N at the fingertip at the final
posture, along the phalanx axis and normal to the pad: the largest force whose torques
the tendons give with every drum tension <= 89 N (bisection on the allocation residual).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from hand_control.actuation import ActuatorMap
from hand_control.allocation import FingerProblem, TendonAllocator
from hand_control.dynamics import HandDynamics
from hand_description import load_hand

SEED_RATED_TENSION = 89.0  # N, seed 003 Table 1 torque 0.89 N m over a 10 mm drum
SEED_FINGER_FORCE = 30.0   # N per finger, the seed's design goal
SEED_MU = 0.14             # tendon friction over the joint pulleys, seed 003
SEED_SPRING = 3.30 * 9.80665 * 100  # N/m: 3.30 kg/cm, seed 003
JOINTS = ("mcp", "pip", "dip")


@dataclass
class PayloadResult:
    t: np.ndarray             # (T,) s
    q: np.ndarray             # (T, 3) rad, mcp pip dip
    payload: np.ndarray       # (T,) N along the distal axis
    torque: np.ndarray        # (T, 3) N m
    tension: np.ndarray       # (T, 4) N joint side (abd, mcp, pip, dip tendons)
    drum_tension: np.ndarray  # (T, 4) N at the drum
    drag: np.ndarray          # (T, 4) m of cable wound by each drum (from t = 0)
    residual: np.ndarray      # (T,) N m, largest torque the tendons could not give
    rated: float
    capacity_axial: float     # N along the axis at the final posture
    capacity_normal: float    # N normal to the pad at the final posture
    tendon_names: list[str]
    after_friction: np.ndarray | None = None  # (4,) N of the rated 89 N left at the joint


def run(out: Path, preset: str = "pupin", finger: str = "index",
        bend: tuple[float, float, float] = (1.2, 0.9, 0.3), payload: float = 10.0,
        duration: float = 2.0, step: float = 0.01,
        progress: Callable[[str], None] = print) -> PayloadResult:
    hand = load_hand(preset)
    J = hand.joint_names
    if finger not in hand.finger_names or any(f"{finger}_{j}" not in J for j in JOINTS):
        raise ValueError(f"unknown finger {finger!r}: one of {', '.join(hand.finger_names)}")
    if not (np.all(np.isfinite(bend)) and np.isfinite(payload) and payload >= 0):
        raise ValueError("bend must be finite angles and payload a force >= 0 N")
    joints = [J.index(f"{finger}_{j}") for j in JOINTS]
    lo, hi = hand.joint_limits[joints].T
    if np.any(np.asarray(bend) < lo) or np.any(np.asarray(bend) > hi):
        raise ValueError(f"bend {tuple(bend)} rad is outside the joint limits "
                         f"{[(round(a, 2), round(b, 2)) for a, b in zip(lo, hi)]}")
    dyn = HandDynamics(hand)
    act = ActuatorMap(hand)
    tendons = [i for i, name in enumerate(hand.tendon_names) if name.startswith(finger + "_")]
    tip = hand.finger_names.index(finger)
    rated = float(hand.rated_tension)
    n = hand.n_joints
    all_joints = [i for i, name in enumerate(J) if name.startswith(finger + "_")]
    # the tensions the motion needs, not bounded by the servo (the check comes after):
    # an upper bound far above the rating, eq. (15) weighted by the rating
    allocator = TendonAllocator([FingerProblem(all_joints, tendons)], n, hand.n_tendons,
                                0.0, 100.0 * rated, capacity=rated)
    t = np.arange(0.0, duration + step / 2, step)
    s = t / duration
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5  # minimum jerk, extended -> bent
    dshape = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    ddshape = (60 * s - 180 * s**2 + 120 * s**3) / duration**2
    goal = np.asarray(bend, dtype=float)
    load = payload * np.clip(2 * s, 0.0, 1.0)  # ramped in over the first half
    T = len(t)
    res = PayloadResult(t, np.zeros((T, 3)), load, np.zeros((T, 3)),
                        np.zeros((T, len(tendons))), np.zeros((T, len(tendons))),
                        np.zeros((T, len(tendons))), np.zeros(T), rated, 0.0, 0.0,
                        [hand.tendon_names[i] for i in tendons])
    dh0 = hand.delta_h(np.zeros(n))[tendons]
    for k in range(T):
        q, qd, qdd = np.zeros(n), np.zeros(n), np.zeros(n)
        q[joints], qd[joints], qdd[joints] = goal * shape[k], goal * dshape[k], goal * ddshape[k]
        dyn.update(q, qd)
        tau = (dyn.mass_matrix() @ qdd + dyn.bias() - dyn.passive() + dyn.friction(qd)
               - dyn.external_torque(_axial_wrench(hand, dyn, tip, load[k])))
        P = hand.P(q)
        alloc = allocator.solve(P, tau)
        # the drum pulls in against the payload (the worst case for the servo, also while
        # the finger is still at the end: friction may hold or oppose, so take it opposing)
        motor = act.motor_tension(alloc.tensions, np.ones(hand.n_tendons), q)
        res.q[k], res.torque[k] = q[joints], tau[joints]
        res.tension[k], res.drum_tension[k] = alloc.tensions[tendons], motor[tendons]
        stretch = motor[tendons] / hand.tendon_stiffness[tendons]
        res.drag[k] = hand.delta_h(q)[tendons] - dh0 + stretch
        res.residual[k] = float(np.max(np.abs(alloc.residual[all_joints])))
        if k % 50 == 0:
            progress(f"  t = {t[k]:.2f} s of {duration:.2f} s")
    q_end = np.zeros(n)
    q_end[joints] = goal
    progress("  fingertip force capacity at the final posture")
    res.capacity_axial = capacity(hand, dyn, act, allocator, q_end, tip, tendons, "axial")
    res.capacity_normal = capacity(hand, dyn, act, allocator, q_end, tip, tendons, "normal")
    res.after_friction = rated * np.exp(-act.mu * act.wrap_angles(q_end)[tendons])
    out.mkdir(parents=True, exist_ok=True)
    _write(out, res)
    return res


def _axial_wrench(hand, dyn: HandDynamics, tip: int, force: float,
                  direction: str = "axial") -> np.ndarray:
    """Tip-frame wrenches (n_fingers, 6): `force` N on finger `tip`'s distal phalanx,
    along its axis toward the base (dip joint -> tip reversed), or normal to the pad."""
    w = np.zeros((len(hand.finger_names), 6))
    rot = dyn.tip_rotations()[tip]
    site = dyn.tip_sites[tip]
    d = dyn.data
    finger = hand.finger_names[tip]
    dip = dyn.model.jnt_bodyid[_joint_id(dyn, f"{finger}_dip")]
    axis = d.site_xpos[site] - d.xpos[dip]
    axis /= np.linalg.norm(axis)
    if direction == "axial":
        world = -force * axis  # pushes the tip back toward the palm
        w[tip, :3] = rot.T @ world
    else:
        w[tip, 2] = -force  # normal to the pad, pushing the finger open (seed 001 study)
    return w


def _joint_id(dyn: HandDynamics, name: str) -> int:
    import mujoco

    return mujoco.mj_name2id(dyn.model, mujoco.mjtObj.mjOBJ_JOINT, name)


def capacity(hand, dyn: HandDynamics, act: ActuatorMap, allocator: TendonAllocator,
             q: np.ndarray, tip: int, tendons: list[int], direction: str,
             limit: float = 200.0) -> float:
    """Largest fingertip force, N, the finger resists at rest at q with every drum
    tension <= the rated tension (joint side <= rated e^(-mu alpha): the cable is pulled
    in against the load), by bisection on whether the allocation leaves a residual."""
    rated = float(hand.rated_tension)
    bounded = TendonAllocator([FingerProblem(g.joints[0].tolist(), g.tendons[0].tolist())
                               for g in allocator.groups], hand.n_joints, hand.n_tendons,
                              0.0, rated * np.exp(-act.mu * act.wrap_angles(q)),
                              capacity=rated)
    dyn.update(q, np.zeros_like(q))
    P = hand.P(q)
    base = dyn.bias() - dyn.passive()

    def feasible(force: float) -> bool:
        tau = base - dyn.external_torque(_axial_wrench(hand, dyn, tip, force, direction))
        return float(np.max(np.abs(bounded.solve(P, tau).residual))) < 1e-4

    if not feasible(0.0):
        return 0.0
    lo, hi = 0.0, limit
    if feasible(hi):
        return hi
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if feasible(mid) else (lo, mid)
    return lo


def _write(out: Path, r: PayloadResult) -> None:
    import csv

    import matplotlib

    matplotlib.use("Agg")  # files only
    import matplotlib.pyplot as plt

    names = [n.removesuffix("_tendon") for n in r.tendon_names]
    with (out / "tendon_payload.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t_s", *(f"q_{j}_rad" for j in JOINTS), "payload_N",
                    *(f"tau_{j}_Nmm" for j in JOINTS), *(f"f_{n}_N" for n in names),
                    *(f"f_drum_{n}_N" for n in names), *(f"drag_{n}_mm" for n in names),
                    "residual_Nmm"])
        for k in range(len(r.t)):
            w.writerow([f"{r.t[k]:.2f}", *(f"{v:.4f}" for v in r.q[k]), f"{r.payload[k]:.3f}",
                        *(f"{1000 * v:.3f}" for v in r.torque[k]),
                        *(f"{v:.3f}" for v in r.tension[k]),
                        *(f"{v:.3f}" for v in r.drum_tension[k]),
                        *(f"{1000 * v:.3f}" for v in r.drag[k]), f"{1000 * r.residual[k]:.4f}"])
    fig, ax = plt.subplots(2, 2, sharex=True, figsize=(10, 6.5))
    for i, j in enumerate(JOINTS):
        ax[0, 0].plot(r.t, r.q[:, i], label=j)
        ax[1, 1].plot(r.t, 1000 * r.torque[:, i], label=j)
    for i, n in enumerate(names):
        ax[0, 1].plot(r.t, 1000 * r.drag[:, i], label=n)
        ax[1, 0].plot(r.t, r.drum_tension[:, i], label=n)
    ax[1, 0].axhline(r.rated, color="red", linestyle="--", label="rated 89 N")
    ax[1, 0].plot(r.t, r.payload, color="black", linestyle=":", label="payload (N)")
    titles = [("joint angles (rad)", "tendon drag lengths (mm)"),
              ("drum-side tension (N), payload (N)", "joint torques (N mm)")]
    for a, row in zip(ax, titles):
        for axis, title in zip(a, row):
            axis.set_title(title, fontsize=10)
            axis.legend(fontsize=7)
    for axis in ax[1]:
        axis.set_xlabel("time (s)")
    fig.suptitle("Pupin finger: imposed bending and axial payload on the distal phalanx "
                 "(seed 003 Fig. 10)", fontsize=11)
    fig.tight_layout()
    fig.savefig(out / "tendon_payload.png", dpi=100)
    plt.close(fig)


def table(r: PayloadResult) -> str:
    names = [n.removesuffix("_tendon") for n in r.tendon_names]
    lines = [f"{'quantity':34s} {'min':>8s} {'max':>8s}"]
    for i, j in enumerate(JOINTS):
        v = 1000 * r.torque[:, i]
        lines.append(f"{'torque ' + j + ' (N mm)':34s} {v.min():8.1f} {v.max():8.1f}")
    for i, n in enumerate(names):
        lines.append(f"{'drag ' + n + ' (mm)':34s} {1000 * r.drag[:, i].min():8.2f} "
                     f"{1000 * r.drag[:, i].max():8.2f}")
    for i, n in enumerate(names):
        lines.append(f"{'drum tension ' + n + ' (N)':34s} {r.drum_tension[:, i].min():8.2f} "
                     f"{r.drum_tension[:, i].max():8.2f}")
    peak = float(r.drum_tension.max())
    lines.append(f"largest torque the tendons cannot give: {1000 * r.residual.max():.2f} N mm")
    lines.append(f"servo check: peak drum tension {peak:.1f} N of {r.rated:.0f} N rated "
                 f"({100 * peak / r.rated:.0f} %): {'within' if peak <= r.rated else 'OVER'} "
                 "the servo (seed 003: within)")
    if r.after_friction is not None:
        flex = r.after_friction[1:]  # the flexion tendons (mcp, pip, dip)
        lines.append(f"rated {r.rated:.0f} N at the drum arrives at the finger as "
                     f"{flex.min():.1f}..{flex.max():.1f} N after capstan friction (eq. (4)) at "
                     f"the final posture: {SEED_FINGER_FORCE:.0f} N per finger "
                     f"{'ensured' if flex.min() >= SEED_FINGER_FORCE else 'NOT ensured'} "
                     "(seed 003's reading of the 30 N check)")
    for label, value in (("along the distal axis", r.capacity_axial),
                         ("normal to the pad", r.capacity_normal)):
        verdict = "reached" if value >= SEED_FINGER_FORCE else "NOT reached"
        lines.append(f"fingertip force the tendons resist {label} at the final posture: "
                     f"{value:.1f} N: {SEED_FINGER_FORCE:.0f} N {verdict} "
                     "(seed 003: 30 N ensured)")
    return "\n".join(lines)
