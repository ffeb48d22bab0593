"""hand-description: generate the MJCF/URDF of a hand preset, or print its table."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

from .parameters import PRESETS, HandParameterError

PRESET_HELP = """presets:
  pupin        the Pupin hand (seed 003): 5 identical 4-DoF tendon-driven finger modules,
               wrist yaw/pitch, forearm twist = 23 joints; 20 tendons through series springs
               (k = 3.30 kg/cm) from Futaba S3305 servos; 23 servos.
  dexterous17  the 17-DoF dexterous hand (seed 001): thumb 4 DoF, fingers 3 flexion joints,
               wrist pitch; phalanges 44.8/30.2/22.4 mm (thumb) and 34.8/23.5/17.4 mm;
               aluminium alloy; a position servo on every joint.
  human22      the 22-DoF human hand (seed 000): wrist 3, MCP 2, PIP/DIP 1, thumb with two
               phalanges; natural joint ranges; carries the 22 tracked marker points of
               seed 003 (5 tips, 3 wrist, 14 joints); the demonstrator seen by the camera.
Any other value of --preset is read as a path to a YAML parameter file."""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hand-description", description="The hand as data: parameters, MJCF, URDF.",
        epilog=PRESET_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    gen = sub.add_parser("generate", help="write hand.xml, scene.xml and hand.urdf",
                         epilog=PRESET_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    gen.add_argument("--preset", default=None,
                     help="preset name or YAML path (default: every preset)")
    gen.add_argument("--out", type=Path, default=None,
                     help="output folder (default: the package's generated/<preset>/)")
    info = sub.add_parser("info", help="print joints, limits, tendons, servos and mass",
                          epilog=PRESET_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    info.add_argument("--preset", default="pupin", help="preset name or YAML path")
    return parser


def _generate(preset: str | None, out: Path | None) -> int:
    from .generate import output_dir, write
    from .parameters import load_parameters

    for name in [preset] if preset else list(PRESETS):
        params = load_parameters(name)
        target = out if out is not None else output_dir(name)
        if out is not None and preset is None:
            target = out / params.name
        for path in write(params, target):
            print(path)
    return 0


def _info(preset: str) -> int:
    from . import load_hand

    hand = load_hand(preset)
    deg = np.degrees(hand.joint_limits)
    print(f"hand {hand.name}: {hand.n_joints} joints, {hand.n_tendons} tendons, "
          f"{len(hand.servo_names)} servos, total mass {hand.mass:.3f} kg")
    print(f"files: {hand.mjcf_path}\n       {hand.scene_path}\n       {hand.urdf_path}")
    print(f"\n{'joint':<16}{'lower rad':>10}{'upper rad':>10}{'lower deg':>10}{'upper deg':>10}")
    for name, (lo, hi), (dlo, dhi) in zip(hand.joint_names, hand.joint_limits, deg):
        print(f"{name:<16}{lo:>10.3f}{hi:>10.3f}{dlo:>10.1f}{dhi:>10.1f}")
    if hand.n_tendons:
        print(f"\n{'tendon':<22}{'slack L m':>11}{'drum joint':>20}")
        for name, length, drum in zip(hand.tendon_names, hand.tendon_slack_length,
                                      hand.drum_joint_names):
            print(f"{name:<22}{length:>11.5f}{drum:>20}")
        print(f"\nseries spring k = {hand.spring_stiffness:.1f} N/m, drum radius "
              f"{hand.drum_radius * 1e3:.1f} mm, rated tension (the tendon "
              f"limit, f_max) {hand.rated_tension:.0f} N, pulley mu {hand.pulley_friction}")
    print(f"\n{'servo':<22}{'ctrl lower':>11}{'ctrl upper':>11}")
    for name, (lo, hi) in zip(hand.servo_names, hand.ctrl_range):
        print(f"{name:<22}{lo:>11.3f}{hi:>11.3f}")
    print(f"\nservo speed {hand.servo_speed} rad/s, torque {hand.servo_torque} N*m")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "generate":
            return _generate(args.preset, args.out)
        return _info(args.preset)
    except HandParameterError as exc:
        print(f"hand-description: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `hand-description info | head`: the reader left
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - quiet the final flush
        return 0


if __name__ == "__main__":
    sys.exit(main())
