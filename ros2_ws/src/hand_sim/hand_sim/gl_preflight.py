"""Fail in one line, before `import mujoco`, when MUJOCO_GL names a GL library that is not
installed: MuJoCo picks its GL module at import and fails there with a long, unrelated
traceback (e.g. MUJOCO_GL=osmesa without libOSMesa). Standard library only."""

from __future__ import annotations

import ctypes.util
import os
import sys

# MUJOCO_GL value -> (shared library, Debian package that provides it)
_LIBRARIES = {"egl": ("EGL", "libegl1 and libegl-mesa0"), "osmesa": ("OSMesa", "libosmesa6")}


def missing_gl_library() -> str | None:
    """A one-line explanation if MUJOCO_GL's library cannot be found, else None."""
    backend = os.environ.get("MUJOCO_GL", "") or "egl"
    if backend not in _LIBRARIES:
        return None  # glfw or anything else: MuJoCo and the renderer report it
    library, package = _LIBRARIES[backend]
    if ctypes.util.find_library(library) is not None:
        return None
    return (f"MUJOCO_GL={backend} needs lib{library}, which is not installed: install "
            f"{package}, or set MUJOCO_GL to another backend (egl, osmesa)")


def require_gl_library(executable: str) -> None:
    """Exit with code 2 and one line on stderr if the GL library is missing."""
    problem = missing_gl_library()
    if problem:
        print(f"{executable}: error: {problem}", file=sys.stderr)
        raise SystemExit(2)
