"""rosbag2's `metadata.yaml` (version 9, as Jazzy writes it), written beside the MCAP files
so that `ros2 bag info` / `ros2 bag play` / rosbags accept the directory."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from hand_bag import qos_profiles

METADATA_FILE = "metadata.yaml"
_Dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # libyaml when present: ~20x faster


@dataclass
class TopicRecord:
    """One recorded topic: what rosbag2 calls topic metadata, plus its message count."""

    name: str
    type: str
    qos: list[dict[str, Any]] = field(default_factory=list)
    type_hash: str = ""
    serialization_format: str = "cdr"
    message_count: int = 0


@dataclass
class FileRecord:
    path: str
    start_ns: int = 0
    end_ns: int = 0
    message_count: int = 0


def write(directory: Path, topics: list[TopicRecord], files: list[FileRecord]) -> None:
    """Write metadata.yaml atomically (a crash or power cut leaves the old one or the new
    one, never a torn file)."""
    counted = [f for f in files if f.message_count]
    start = min((f.start_ns for f in counted), default=0)
    end = max((f.end_ns for f in counted), default=0)
    info = {
        "version": 9,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": end - start},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f.message_count for f in files),
        "topics_with_message_count": [{
            "topic_metadata": {
                "name": t.name, "type": t.type, "serialization_format": t.serialization_format,
                "offered_qos_profiles": qos_profiles.to_rosbag2(t.qos),
                "type_description_hash": t.type_hash,
            },
            "message_count": t.message_count,
        } for t in topics],
        # MCAP compresses inside its chunks; rosbag2's file/message compression is off.
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.path for f in files],
        "files": [{
            "path": f.path,
            "starting_time": {"nanoseconds_since_epoch": f.start_ns},
            "duration": {"nanoseconds": f.end_ns - f.start_ns if f.message_count else 0},
            "message_count": f.message_count,
        } for f in files],
        "custom_data": None,
        "ros_distro": "jazzy",
    }
    text = yaml.dump({"rosbag2_bagfile_information": info}, Dumper=_Dumper, sort_keys=False)
    write_atomically(directory / METADATA_FILE, text.encode())


def write_atomically(path: Path, data: bytes) -> None:
    """Replace `path` so that a crash or a power cut leaves the old file or the new one,
    whole: the data goes to a temporary file, is synced to disk, renamed over `path`,
    and the directory (which holds the rename) is synced too."""
    tmp = path.with_name(path.name + ".tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, path)
    sync_directory(path.parent)


def sync_directory(directory: Path) -> None:
    """fsync a directory: new names and renames in it survive a power cut."""
    fd = os.open(directory, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def read(directory: Path) -> dict[str, Any] | None:
    """The `rosbag2_bagfile_information` mapping of a bag directory, or None if absent."""
    path = Path(directory) / METADATA_FILE
    if not path.is_file():
        return None
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"{path} is not valid YAML: {exc}") from None
    info = (data or {}).get("rosbag2_bagfile_information")
    if not isinstance(info, dict):
        raise ValueError(f"{path} has no rosbag2_bagfile_information")
    return info


def recorded_qos(info: dict[str, Any] | None) -> dict[str, list[dict[str, Any]]]:
    """Topic name -> offered QoS profiles, from a parsed metadata.yaml."""
    out: dict[str, list[dict[str, Any]]] = {}
    for entry in (info or {}).get("topics_with_message_count") or []:
        meta = entry.get("topic_metadata") or {}
        if "name" in meta:
            out[meta["name"]] = qos_profiles.parse(meta.get("offered_qos_profiles", ""))
    return out
