"""`hand bag info`: what a bag holds, laid out like `ros2 bag info`."""

from __future__ import annotations

import time
from pathlib import Path

from hand_bag.bag_reader import BagReader


def _size(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.1f} GiB"


def _stamp(ns: int) -> str:
    secs, frac = divmod(ns, 1_000_000_000)
    return f"{time.strftime('%b %d %Y %H:%M:%S', time.gmtime(secs))}.{frac:09d} ({secs}.{frac:09d})"


def describe(path: str | Path) -> str:
    """A text report: files, size, duration, start/end, compression, and per topic its type,
    count, rate, QoS and serialization format; damage, if any, with its offset. A bag of
    another storage (sqlite3) raises BagFormatError (a ValueError)."""
    reader = BagReader(path)
    reader.scan_topics()
    start, end = reader.time_range()
    duration = (end - start) / 1e9
    compressions = set()
    for summary in reader.summaries.values():
        compressions |= {c.compression or "none" for c in summary.chunk_indexes}
    total = sum(t.message_count for t in reader.topics.values())
    lines = [
        f"Files:             {', '.join(f.name for f in reader.files)}",
        f"Bag size:          {_size(sum(f.stat().st_size for f in reader.files))}",
        "Storage id:        mcap",
        f"Duration:          {duration:.9f}s",
        f"Start:             {_stamp(start)}",
        f"End:               {_stamp(end)}",
        f"Messages:          {total}",
        f"Compression:       {', '.join(sorted(compressions)) or 'unknown (no summary)'}",
        "Summary:           " + ("yes" if reader.complete else "missing in some files (read "
                                 "by scanning; hand bag reindex makes them whole)"),
        "Topic information:",
    ]
    width = max((len(t) for t in reader.topics), default=0)
    foreign = []
    for name in sorted(reader.topics):
        t = reader.topics[name]
        rate = f"{t.message_count / duration:.1f} Hz" if duration > 0 and t.message_count > 1 \
            else "-"
        qos = ", ".join(sorted({f"{q['reliability']}/{q['durability']}" for q in t.qos})) or "?"
        lines.append(f"  {name:<{width}}  {t.type}  count {t.message_count}  rate {rate}  "
                     f"qos {qos}  format {t.message_encoding}  schema "
                     f"{t.schema_encoding or 'none'}")
        if t.message_encoding != "cdr":
            foreign.append(f"{name} ({t.message_encoding})")
    if foreign:
        lines.append(f"Not CDR:           {', '.join(foreign)}: serialized in a foreign "
                     "format; hand bag play skips them")
    for err in reader.errors:
        lines.append(f"Damage:            {err}")
    return "\n".join(lines)
