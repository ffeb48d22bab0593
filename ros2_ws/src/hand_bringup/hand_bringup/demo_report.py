"""The demo's summary: every phase's bag read back, tabulated, plotted and rendered."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from hand_bringup.demo_analysis import RELEASE_WINDOW_S, PhaseReport, analyse
from hand_bringup.demo_scenes import scene_for

OBJECT_FRAMES = {"sphere": "sphere", "cylinder": "cylinder", "box": "box"}  # hand_sim scenes
# The capture stops sending targets below its min_confidence; when it sends fewer than this
# share of its frames the robot mostly holds an old target, and the demo says so.
TARGET_SHARE_NOTE = 0.5


def _fmt(value: float | None, spec: str, missing: str = "n/a") -> str:
    return missing if value is None else format(value, spec)


def table(reports: list[PhaseReport]) -> list[str]:
    head = (f"{'grasp':<12} {'scene':<9} {'capture joints':>15} {'capture markers':>16} "
            f"{'targets':>8} {'tracking RMS':>13} {'peak tension':>19} {'held':>5} "
            f"{'moved':>8}")
    units = (f"{'':<12} {'':<9} {'RMS, deg':>15} {'mean error, mm':>16} {'(msgs)':>8} "
             f"{'rad':>13} {'N (rated)':>19} {'':>5} {'mm':>8}")
    lines = [head, units, "-" * len(head)]
    for r in reports:
        held = "n/a" if r.grasp_result is None else ("YES" if r.grasp_result.holds else
                                                     "cut" if _cut_short(r) else "no")
        # the object's largest displacement relative to the palm after the release
        moved = (None if r.grasp_result is None or r.grasp_result.first_contact is None
                 else 1000.0 * r.grasp_result.moved)
        tension = ("n/a" if r.peak_tension is None else
                   f"{r.peak_tension:.1f} ({r.rated_tension:.0f})")
        lines.append(f"{r.grasp:<12} {r.scene:<9} {_fmt(r.capture_joint_rms_deg, '.1f'):>15} "
                     f"{_fmt(r.capture_marker_mm, '.1f'):>16} {r.targets:>8} "
                     f"{_fmt(r.tracking_rms_rad, '.3f'):>13} {tension:>19} {held:>5} "
                     f"{_fmt(moved, '.1f'):>8}")
    return lines


def _cut_short(r: PhaseReport) -> bool:
    """The phase ended before its hold window did (a machine too slow for the phase's
    wall-time limit) while the object had not yet moved too far: the hold was not judged,
    rather than judged failed. (Moved too far in part of the window is a drop.)"""
    g = r.grasp_result
    return (g is not None and g.first_contact is not None and not g.watched
            and g.moved < g.motion_limit)


def details(r: PhaseReport, contacts: dict[str, float] | None) -> list[str]:
    out = [f"{r.grasp} ({r.bag}):",
           f"  capture: {r.capture_frames} of {r.truth_frames} demonstrator frames estimated; "
           f"{r.targets} joint targets sent to the controller"]
    if r.tracking_worst:
        out.append(f"  tracking: worst joint {r.tracking_worst[0]} "
                   f"{r.tracking_worst[1]:.3f} rad RMS")
    if r.peak_tension is not None:
        out.append(f"  peak tendon tension {r.peak_tension:.1f} N on {r.peak_tendon}: "
                   f"{100 * r.peak_tension / r.rated_tension:.0f} % of the "
                   f"{r.rated_tension:.0f} N rating")
    if r.release_time is not None:
        out.append(f"  presenter released the {r.scene} at sim t = {r.release_time:.3f} s "
                   "(/hand/sim/release_object); held = it stays in the hand for the "
                   f"{RELEASE_WINDOW_S:g} s after")
    if r.grasp_result is not None:
        out += [f"  {line}" for line in r.grasp_result.lines()]
    if contacts is not None and r.hold is not None and r.scene != "empty":
        touching = ", ".join(f"{b} {f:.1f} N" for b, f in sorted(contacts.items())) or "none"
        out.append(f"  MuJoCo contacts with the {r.scene} in the recorded state at sim "
                   f"t = {r.hold.time:.2f} s: {touching}")
    return out


def missing(reports: list[PhaseReport]) -> list[str]:
    """What did not work in this run, in words, from the numbers."""
    out = []
    for r in reports:
        out += [f"{r.grasp}: {n}" for n in r.notes]
        if r.capture_frames and r.targets < TARGET_SHARE_NOTE * r.capture_frames:
            out.append(f"{r.grasp}: the capture sent joint targets for only {r.targets} of its "
                       f"{r.capture_frames} frames (it withholds them while it sees the hand "
                       "too poorly): the robot held the last target it got")
        if r.grasp_result is not None and _cut_short(r):
            out.append(f"{r.grasp}: the hold was not judged: the phase ended "
                       f"{r.grasp_result.covered:.1f} s into the {r.grasp_result.window:g} s "
                       "window after the release (the machine ran the sim too slowly for "
                       "the wall-time limit; --max-wall gives it more)")
        elif r.grasp_result is not None and not r.grasp_result.holds:
            out.append(f"{r.grasp}: the robot did not hold the {r.scene} once it was "
                       "released")
    return out


def report(hand: Any, bags: list[tuple[str, Path, float | None]], out: Path, started: float,
           limit_s: float, notes: list[str] = ()) -> int:
    from hand_bag.bag_plot import plot

    from hand_bringup.demo_render import RecordedScene

    reports, plots = [], []
    for grasp, bag, released in bags:
        scene = scene_for(grasp)
        reports.append(analyse(bag, grasp, scene, OBJECT_FRAMES.get(scene), hand, released))
        png = out / f"{bag.name}_plot.png"
        plot(bag, png)
        plots.append(png)
    # The render and MuJoCo's contact check: the last phase with the sphere (else the last
    # with any object, else the last), in its recorded state at the end of the hold window.
    recorded = [r for r in reports if r.hold is not None]
    with_object = [r for r in recorded if r.scene != "empty"]
    pick = ([r for r in with_object if r.scene == "sphere"] or with_object or recorded
            or [None])[-1]
    contacts, picture = {}, None
    for r in reports:
        if r is pick:
            posed = RecordedScene(hand, r.scene, r.hold)
            contacts[r.grasp] = posed.contacts()
            picture = posed.render(out / "hold.png")
    lines = ["", "demo summary (every number measured in this run, from its bags)", ""]
    lines += table(reports) + [""]
    for r in reports:
        lines += details(r, contacts.get(r.grasp)) + [""]
    lines += ["bags:"] + [f"  {r.bag}" for r in reports]
    lines += ["plots (joints vs targets, tendon tensions):"] + [f"  {p}" for p in plots]
    if picture is not None:
        lines.append(f"rendered: {picture} (the robot hand, scene '{pick.scene}', at sim "
                     f"t = {pick.hold.time:.2f} s of the '{pick.grasp}' grasp)")
    gaps = list(notes) + missing(reports)
    if gaps:
        lines += ["", "not working yet in this run:"] + [f"  - {g}" for g in gaps]
    elapsed = time.monotonic() - started
    lines += ["", f"demo wall time: {elapsed:.0f} s ({'within' if elapsed < limit_s else 'OVER'}"
              f" the {limit_s:.0f} s limit)"]
    text = "\n".join(lines)
    print(text, flush=True)
    (out / "summary.txt").write_text(text.lstrip("\n") + "\n")
    return 0
