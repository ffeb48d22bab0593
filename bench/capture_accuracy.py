"""Skill capture accuracy against the simulated demonstrator's ground truth (issue 11),
every seed grasp at 0.75 m: joint RMS, mean 3-D error of the 22 points, and seed 003's
Table 1 for the index finger ("Measured lengths of the index finger segments") computed
from the TRACKED markers (the labeller's raw 3-D points, before the skeleton fit), frames
where both markers of a segment were seen, each row's ratio against the paper's average
deviation (goal: every ratio < 1).

Columns: average measured length; the paper's own definition, max / average deviation
from that average (mm, %); against the ground truth, max / average |measured - true| (mm,
% of the true length), the ratio scored; the true marker distances' own spread (markers
on the back of the fingers move apart as a joint flexes). Last: the same against the
FITTED skeleton's points, whose segment lengths the fit holds fixed (a calibration check,
not a tracking check).

    python bench/capture_accuracy.py [--grasps cylindrical,top] [--tip-noise-mm 5]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "ros2_ws/src/hand_skill_capture/test"))
import demonstrator_capture as dc  # noqa: E402

from hand_skill_capture import skeleton as sk  # noqa: E402
from hand_skill_capture.capture_pipeline import HandCapture  # noqa: E402

GRASPS = ("cylindrical", "top", "power", "pinch", "precision", "lateral")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--grasps", default=",".join(GRASPS), help="comma-separated grasps")
    parser.add_argument("--tip-noise-mm", type=float, default=0.0,
                        help="inject Gaussian noise (per axis, mm) on the raw index-nail "
                             "marker, to see the distal row catch a tracking error")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    tip = sk.MARKERS.index("marker_index_tip")

    def noisy_tip(points: np.ndarray, conf: np.ndarray) -> np.ndarray:
        points = points.copy()
        points[tip] += rng.normal(0.0, args.tip_noise_mm / 1000.0, 3)
        return points

    with dc.Demonstrator("open_close") as demo:
        skeleton = dc.calibrate_on_images(demo).skeleton
    worst = 0.0
    for grasp in args.grasps.split(","):
        with dc.Demonstrator(grasp, loop=False) as demo:
            run = dc.run_grasp(demo, HandCapture(skeleton),
                               perturb=noisy_tip if args.tip_noise_mm > 0 else None)
        print(f"{grasp}: joint RMS {run.joint_rms_deg():.2f} deg, mean 3-D error "
              f"{1000 * run.mean_point_error(visible_only=True):.1f} mm seen / "
              f"{1000 * run.mean_point_error():.1f} mm all 22")
        print("  segment                 frames  avg cm | paper's: max mm avg mm  avg % | "
              "vs truth: max mm avg mm  avg %  ratio | true spread mm")
        for row, paper in zip(run.index_table1(), dc.TABLE1_AVG_DEV_PCT):
            ratio = row["avg_err_pct"] / paper
            worst = max(worst, ratio)
            print(f"  {row['segment']:24s} {row['frames']:4d} {row['average_cm']:7.2f} | "
                  f"{row['max_dev_mm']:15.2f} {row['avg_dev_mm']:5.2f} {row['avg_dev_pct']:6.2f} | "
                  f"{row['max_err_mm']:16.2f} {row['avg_err_mm']:5.2f} {row['avg_err_pct']:6.2f} "
                  f"{ratio:6.2f} | {row['true_avg_dev_mm']:.2f}")
        print("  fitted skeleton, avg % vs truth:",
              " ".join(f"{r['avg_err_pct']:.2f}" for r in run.fitted_index_segments()))
    print(f"worst Table 1 row / paper: {worst:.2f} (goal < 1)")
    return 0 if worst < 1.0 else 1


if __name__ == "__main__":
    sys.exit(main())
