"""hand-study: the offline design studies of the seed papers.

  hand-study finger-torques [--out DIR]   seed 001's index-finger torque table (dexterous17):
                                          flexion in 2 s against 5 N at the tip, with and
                                          without joint friction 0.1; CSV + PNG under --out

(`tendon-payload`, seed 003 Fig. 10, is not written yet.)
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="hand-study", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="study", required=True)
    ft = sub.add_parser("finger-torques", help="seed 001 index-finger torque study")
    ft.add_argument("--out", type=Path, default=Path("out/study"), help="output folder")
    ft.add_argument("--force", type=float, default=5.0, help="fingertip normal force, N")
    args = parser.parse_args(argv)
    start = time.monotonic()
    from hand_control import finger_torques

    print("finger-torques: index finger of dexterous17, 2 s flexion, 5 N at the tip")
    results = finger_torques.run(args.out, force=args.force,
                                 progress=lambda m: print(m, file=sys.stderr))
    print(finger_torques.table(results))
    print(f"wrote {args.out / 'finger_torques.csv'} and {args.out / 'finger_torques.png'} "
          f"in {time.monotonic() - start:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
