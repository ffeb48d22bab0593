"""Design study of seed 001_9aa6dd060c2e06e4: joint torques of the index finger (preset
dexterous17) flexing from extended to clenched in 2 s (step 0.01 s) against a 5 N normal
force on the fingertip, without and with Coulomb joint friction (coefficient 0.1, as the
model's frictionloss), and each joint's share of the mechanical work (integral tau dq).

Inverse dynamics with hand_control's HandDynamics (MuJoCo on hand_description's MJCF):
tau = M q'' + C q' + G - tau_c (return springs, damping) [+ tau_mu] - J^T F.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hand_control.dynamics import HandDynamics
from hand_description import load_hand

SEED_TABLE = {"mcp": (401, 433, 417), "pip": (110, 265, 188), "dip": (30, 130, 80)}  # N mm
SEED_MCP_WORK_SHARE = 0.65


def run(out: Path, preset: str = "dexterous17", finger: str = "index",
        duration: float = 2.0, step: float = 0.01, force: float = 5.0,
        progress=print) -> dict:
    hand = load_hand(preset)
    dyn = HandDynamics(hand)
    joints = [hand.joint_names.index(f"{finger}_{j}") for j in ("mcp", "pip", "dip")]
    tip = hand.finger_names.index(finger)
    n = hand.n_joints
    t = np.arange(0.0, duration + step / 2, step)
    s = t / duration
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5  # minimum jerk, extended -> clenched
    dshape = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    ddshape = (60 * s - 180 * s**2 + 120 * s**3) / duration**2
    goal = hand.joint_limits[joints, 1]
    results = {}
    for label, friction in (("no friction", False), ("friction 0.1", True)):
        tau = np.zeros((len(t), 3))
        for k in range(len(t)):
            q, qd, qdd = np.zeros(n), np.zeros(n), np.zeros(n)
            q[joints], qd[joints], qdd[joints] = goal * shape[k], goal * dshape[k], goal * ddshape[k]
            dyn.update(q, qd)
            wrench = np.zeros((len(hand.finger_names), 6))
            wrench[tip, 2] = -force  # normal force on the pad, pushing the tip open
            full = (dyn.mass_matrix() @ qdd + dyn.bias() - dyn.passive()
                    - dyn.external_torque(wrench))
            if friction:
                full = full + dyn.friction(qd)
            tau[k] = full[joints]
            if k % 50 == 0:
                progress(f"  {label}: t = {t[k]:.2f} s")
        power = tau * (goal[None] * dshape[:, None])
        work = np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t)[:, None], axis=0)
        results[label] = (tau, work)
    out.mkdir(parents=True, exist_ok=True)
    _write(out, t, results)
    return results


def _write(out: Path, t: np.ndarray, results: dict) -> None:
    import csv

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with (out / "finger_torques.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t_s"] + [f"{j}_{lab.replace(' ', '_')}_Nmm" for lab in results
                              for j in ("mcp", "pip", "dip")])
        for k in range(len(t)):
            w.writerow([f"{t[k]:.2f}"] + [f"{1000 * results[lab][0][k, i]:.2f}"
                                         for lab in results for i in range(3)])
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for lab, style in zip(results, ("-", "--")):
        for i, j in enumerate(("mcp", "pip", "dip")):
            ax.plot(t, 1000 * results[lab][0][:, i], style, label=f"{j} ({lab})")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("joint torque (N mm)")
    ax.set_title("Index finger flexing against 5 N at the tip (seed 001 study)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "finger_torques.png", dpi=100)
    plt.close(fig)


def table(results: dict) -> str:
    lines = [f"{'joint':5s} {'case':13s} {'min':>7s} {'max':>7s} {'avg':>7s} {'work %':>7s}   "
             "seed 001 min/max/avg (N mm)"]
    for lab, (tau, work) in results.items():
        share = work / np.sum(work) if np.sum(work) else work
        for i, j in enumerate(("mcp", "pip", "dip")):
            v = 1000 * tau[:, i]
            seed = "/".join(str(x) for x in SEED_TABLE[j])
            lines.append(f"{j:5s} {lab:13s} {v.min():7.1f} {v.max():7.1f} {v.mean():7.1f} "
                         f"{100 * share[i]:7.1f}   {seed}")
    lines.append(f"seed 001: MCP does ~{100 * SEED_MCP_WORK_SHARE:.0f} % of the work; "
                 "friction raises torques by 5-10 %")
    return "\n".join(lines)
