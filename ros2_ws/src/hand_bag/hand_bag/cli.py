"""`hand bag record | play | info | plot`, mirroring `ros2 bag`."""

from __future__ import annotations

import argparse
from typing import Any

from hand_runtime.cli_errors import UsageError

EPILOG = """examples:
  hand bag record -o grasp1                       every topic until Ctrl-C
  hand bag record -o grasp1 /hand/joint_states /hand/tendon_forces
  hand bag play grasp1 --rate 0.5 --loop
  hand bag info grasp1
  hand bag reindex grasp1                         after a crash: summaries, metadata.yaml
  hand bag plot grasp1 -o grasp1.png --field /hand/joint_states.position[index_mcp]
Each verb has its own --help. Bags are rosbag2 directories of MCAP files: ros2 bag,
Foxglove, rosbags and the mcap tools open them.
"""


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "bag", help="record, play and inspect MCAP bags (like ros2 bag)", epilog=EPILOG,
        description="Record topics to MCAP bags and play them back.",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    verbs = parser.add_subparsers(dest="verb", metavar="VERB", required=True)
    for verb, helptext in (("record", "record topics to a bag (hand bag record --help)"),
                           ("play", "play a bag onto its topics (hand bag play --help)")):
        p = verbs.add_parser(verb, help=helptext, add_help=False, prefix_chars="\0")
        p.add_argument("rest", nargs=argparse.REMAINDER)
        p.set_defaults(func=lambda args, verb=verb: _forward(verb, args.rest))
    info = verbs.add_parser("info", help="what a bag holds (like ros2 bag info)")
    info.add_argument("bag", help="bag directory or .mcap file")
    info.set_defaults(func=_info)
    reindex = verbs.add_parser(
        "reindex", help="make a crashed recording whole: summaries and metadata.yaml "
        "(like ros2 bag reindex)")
    reindex.add_argument("bag", help="bag directory")
    reindex.set_defaults(func=_reindex)
    plot = verbs.add_parser(
        "plot", help="PNG of joint positions vs targets, tendon tensions, any field",
        epilog="example: hand bag plot run1 -o run1.png --field /hand/joint_states."
               "position[3] --field /hand/index/tip_wrench.wrench.force.z")
    plot.add_argument("bag", help="bag directory or .mcap file")
    plot.add_argument("-o", "--output", help="PNG to write (default: <bag>.png)")
    plot.add_argument("--field", action="append", default=[], metavar="/TOPIC.PATH[I]",
                      help="a numeric field to plot; repeat for more")
    plot.add_argument("--joints", nargs="+", help="joints to draw (default: the _mcp and "
                      "_pip flexion joints)")
    plot.add_argument("--namespace", default="/hand", help="hand namespace (default /hand)")
    plot.set_defaults(func=_plot)


def _forward(verb: str, rest: list[str]) -> int:
    if verb == "record":
        from hand_bag.recorder_node import main
        return main(rest, prog="hand bag record")
    from hand_bag.player_node import main
    return main(rest, prog="hand bag play")


def _info(args: argparse.Namespace) -> int:
    from hand_bag.bag_info import describe
    try:
        print(describe(args.bag))
    except (FileNotFoundError, ValueError) as exc:
        raise UsageError(str(exc)) from None
    return 0


def _reindex(args: argparse.Namespace) -> int:
    from hand_bag.bag_repair import reindex
    try:
        for line in reindex(args.bag):
            print(line)
    except (FileNotFoundError, ValueError) as exc:
        raise UsageError(str(exc)) from None
    return 0


def _plot(args: argparse.Namespace) -> int:
    from pathlib import Path

    from hand_bag.bag_plot import plot
    out = args.output or str(Path(args.bag.rstrip("/")).with_suffix(".png"))
    try:
        panels = plot(args.bag, out, args.field, args.joints, args.namespace)
    except (FileNotFoundError, ValueError) as exc:
        raise UsageError(str(exc)) from None
    print(f"wrote {out}: {'; '.join(panels)}")
    return 0
