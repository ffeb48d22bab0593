"""Write (or render in memory) the generated files of a hand: hand.xml, scene.xml, hand.urdf."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from .mjcf import hand_xml, scene_xml
from .parameters import HandParameters, load_parameters, preset_path, PRESETS
from .urdf import urdf_xml

GENERATED_DIR = Path(__file__).resolve().parent / "generated"
FILES = ("hand.xml", "scene.xml", "hand.urdf")


def render(p: HandParameters) -> dict[str, str]:
    """File name -> text, exactly what ``write`` puts on disk."""
    return {"hand.xml": hand_xml(p), "scene.xml": scene_xml(p, "hand.xml"),
            "hand.urdf": urdf_xml(p)}


def write(p: HandParameters, out_dir: Path) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in render(p).items():
        path = out_dir / name
        path.write_text(text, encoding="utf-8")
        paths.append(path)
    return paths


def output_dir(preset: str | Path) -> Path:
    """Committed folder for a preset; a per-content cache folder for a custom YAML file."""
    if str(preset) in PRESETS:
        return GENERATED_DIR / str(preset)
    digest = hashlib.sha1(preset_path(preset).read_bytes()).hexdigest()[:12]
    # Not a bare "hand_description" folder in /tmp: scripts run from /tmp would import it
    # as a namespace package in place of this one.
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return cache / "hand-description" / digest


def ensure_generated(preset: str | Path) -> tuple[HandParameters, Path]:
    """Parameters and the folder holding their generated files (written if missing)."""
    params = load_parameters(preset)
    out = output_dir(preset)
    if not all((out / f).exists() for f in FILES):
        write(params, out)
    return params, out
