"""The colours of the 22 tracked markers (seed 003 section 5: coloured markers on the hand).

One hue per finger, tips and joints alike, so a tracker tells fingers apart by colour and
the points along a finger by the chain; the wrist markers are red. Linear RGB, as painted
on the simulated demonstrator and as a real glove's markers would be chosen: six
well-separated hues. Skin (orange, hue ~25 deg) sits between red and yellow on purpose.
"""

from __future__ import annotations

MARKER_COLOURS: dict[str, tuple[float, float, float]] = {
    "thumb": (0.95, 0.10, 0.85),   # magenta
    "index": (1.00, 0.90, 0.05),   # yellow
    "middle": (0.10, 0.80, 0.15),  # green
    "ring": (0.05, 0.75, 0.95),    # cyan
    "little": (0.15, 0.25, 1.00),  # blue
    "wrist": (0.95, 0.05, 0.05),   # red
}
