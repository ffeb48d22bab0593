"""hand-study: the offline design studies of the seed papers.

  hand-study finger-torques [--out DIR]   seed 001's index-finger torque table (dexterous17):
                                          flexion in 2 s against 5 N at the tip, with and
                                          without joint friction 0.1; CSV + PNG under --out

  hand-study tendon-payload [--out DIR]  seed 003 Fig. 10 (pupin index finger): imposed
                                          bending with an axial payload on the distal
                                          phalanx; joint torques, tensions and tendon
                                          drag lengths, the check against the 89 N servo
                                          and the 30 N fingertip goal; CSV + PNG under --out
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
    tp = sub.add_parser("tendon-payload", help="seed 003 Fig. 10 finger payload study")
    tp.add_argument("--out", type=Path, default=Path("out/study"), help="output folder")
    tp.add_argument("--payload", type=float, default=10.0,
                    help="largest axial force on the distal phalanx, N (ramped in)")
    tp.add_argument("--finger", default="index", help="finger of the pupin preset")
    tp.add_argument("--bend", type=float, nargs=3, default=(1.2, 0.9, 0.3),
                    metavar=("MCP", "PIP", "DIP"), help="final joint angles, rad")
    args = parser.parse_args(argv)
    start = time.monotonic()
    if args.study == "tendon-payload":
        from hand_control import tendon_payload

        print(f"tendon-payload: {args.finger} finger of pupin bends to {tuple(args.bend)} rad "
              f"in 2 s, {args.payload:g} N along its distal phalanx")
        try:
            result = tendon_payload.run(args.out, finger=args.finger, bend=tuple(args.bend),
                                        payload=args.payload,
                                        progress=lambda m: print(m, file=sys.stderr))
        except ValueError as exc:
            parser.error(str(exc))
        print(tendon_payload.table(result))
        print(f"wrote {args.out / 'tendon_payload.csv'} and {args.out / 'tendon_payload.png'}"
              f" in {time.monotonic() - start:.1f} s")
        return 0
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
