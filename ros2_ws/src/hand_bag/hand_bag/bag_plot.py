"""`hand bag plot`: PNG plots of a bag, for people who would rather look than read.

Default panels: joint positions (solid) against joint targets (dashed), and tendon
tensions. `--field /topic.path[i]` adds any numeric field, e.g.
`/hand/joint_states.position[3]`, `/hand/index/tip_wrench.wrench.force.z` or, for
messages with a `name` list, `/hand/joint_states.position[index_mcp]`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hand_bag.bag_reader import BagReader

_STEP = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[([^\]]+)\]")


@dataclass
class FieldPath:
    topic: str
    steps: list[tuple[str, str]]  # ("attr", name) or ("index", text)

    @classmethod
    def parse(cls, text: str, topics: list[str]) -> "FieldPath":
        """Split `/topic.a.b[3]` at the longest topic of the bag that prefixes it."""
        for topic in sorted(topics, key=len, reverse=True):
            if text.startswith(topic) and text[len(topic):len(topic) + 1] in (".", "["):
                return cls(topic, _steps(text[len(topic):].lstrip(".")))
        raise ValueError(f"field '{text}' names no topic of the bag (topics: "
                         f"{', '.join(sorted(topics))})")

    def value(self, msg: Any) -> float:
        obj = msg
        for kind, step in self.steps:
            if kind == "attr":
                obj = getattr(obj, step)
            elif step.lstrip("-").isdigit():
                obj = obj[int(step)]
            else:
                names = list(getattr(msg, "name", None) or getattr(msg, "joint_names", []))
                obj = obj[names.index(step)]
        return float(obj)


def _steps(text: str) -> list[tuple[str, str]]:
    steps, pos = [], 0
    for m in _STEP.finditer(text):
        if text[pos:m.start()].strip("."):
            break
        steps.append(("attr", m.group(1)) if m.group(1) else ("index", m.group(2)))
        pos = m.end()
    if not steps or text[pos:].strip("."):
        raise ValueError(f"cannot read field path '{text}' (use a.b[3] or a[name])")
    return steps


class BagSeries:
    """Decoded messages of a bag's topics (the generated rclpy classes), with times in
    seconds from the bag start."""

    def __init__(self, path: str | Path) -> None:
        self.reader = BagReader(path)
        self.reader.scan_topics()
        self.start, _ = self.reader.time_range()

    def messages(self, topic: str) -> tuple[np.ndarray, list[Any]]:
        from rclpy.serialization import deserialize_message

        from hand_bag.ros_types import MessageError, message_class

        info = self.reader.topics.get(topic)
        if info is None:
            return np.asarray([]), []
        try:
            cls = message_class(info.type)
        except MessageError as exc:
            raise ValueError(f"cannot decode {topic}: {exc}") from None
        times, msgs = [], []
        for m in self.reader.messages({topic}):
            times.append((m.log_time - self.start) / 1e9)
            msgs.append(deserialize_message(m.data, cls))
        return np.asarray(times), msgs


def plot(path: str | Path, out: str | Path, fields: list[str] = (),
         joints: list[str] | None = None, namespace: str = "/hand") -> list[str]:
    """Write the PNG; returns the panel titles drawn. Raises ValueError when there is
    nothing to plot."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = BagSeries(path)
    topics = list(series.reader.topics)
    panels: list[tuple[str, Any]] = []
    js, targets, tendons = (f"{namespace}/joint_states", f"{namespace}/joint_targets",
                            f"{namespace}/tendon_forces")
    if js in topics:
        panels.append(("joint positions (solid) vs targets (dashed), rad",
                       lambda ax: _joints(ax, series, js, targets if targets in topics
                                          else None, joints)))
    if tendons in topics:
        panels.append(("tendon tensions, N", lambda ax: _named(ax, series, tendons, "effort")))
    parsed = [FieldPath.parse(f, topics) for f in fields]
    if parsed:
        panels.append(("fields", lambda ax: _fields(ax, series, fields, parsed)))
    if not panels:
        raise ValueError(f"nothing to plot: the bag has no {js} or {tendons}; name fields "
                         "with --field /topic.path[i]")
    fig, axes = plt.subplots(len(panels), 1, figsize=(11, 3.6 * len(panels)), squeeze=False,
                             sharex=True)
    for ax, (title, draw) in zip(axes[:, 0], panels):
        draw(ax)
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=6, ncol=4, loc="upper right")
    axes[-1, 0].set_xlabel("time since bag start, s")
    fig.suptitle(str(Path(path).name))
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return [title for title, _ in panels]


def _joints(ax: Any, series: BagSeries, js: str, targets: str | None,
            joints: list[str] | None) -> None:
    t, msgs = series.messages(js)
    if not msgs:
        return
    names = list(msgs[0].name)
    chosen = joints or [n for n in names if n.endswith(("_mcp", "_pip"))] or names
    colors = {}
    for name in chosen:
        if name not in names:
            raise ValueError(f"joint '{name}' is not in {js}")
        i = names.index(name)
        (line,) = ax.plot(t, [m.position[i] for m in msgs], label=name, lw=1)
        colors[name] = line.get_color()
    if targets is None:
        return
    tt, goals = series.messages(targets)
    for name in chosen:
        pts = [(ti, g.points[0].positions[list(g.joint_names).index(name)])
               for ti, g in zip(tt, goals) if g.points and name in list(g.joint_names)]
        if pts:
            x, y = zip(*pts)
            ax.step(x, y, where="post", ls="--", lw=1, color=colors[name])


def _named(ax: Any, series: BagSeries, topic: str, field: str) -> None:
    t, msgs = series.messages(topic)
    if not msgs:
        return
    values = np.asarray([getattr(m, field) for m in msgs])
    for i, name in enumerate(msgs[0].name):
        ax.plot(t, values[:, i], label=name, lw=1)


def _fields(ax: Any, series: BagSeries, texts: list[str], paths: list[FieldPath]) -> None:
    for text, path in zip(texts, paths):
        t, msgs = series.messages(path.topic)
        try:
            ax.plot(t, [path.value(m) for m in msgs], label=text, lw=1)
        except (AttributeError, IndexError, ValueError, TypeError) as exc:
            raise ValueError(f"field '{text}': {exc}") from None
