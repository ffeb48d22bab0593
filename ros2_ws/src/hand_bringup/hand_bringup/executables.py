"""Find ROS packages and their executables, the way `ros2 run` and `ros2 launch` do.

Packages are found as hand_runtime.package_share finds them, in this order:

1. The ament index of every prefix in ``AMENT_PREFIX_PATH`` (what a sourced ``colcon build``
   install provides): a package's executables are the files in ``<prefix>/lib/<pkg>/``.
2. The Python distributions installed in this interpreter (what ``make setup`` provides): a
   package's executables are its ``console_scripts`` entry points.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from hand_runtime import package_share
from hand_runtime.cli_errors import UsageError

# The child runs the entry point exactly like the console-script wrapper pip writes would,
# but with this interpreter, so it works without the venv's bin/ on PATH.
_ENTRY_POINT_BOOTSTRAP = (
    "import sys\n"
    "from importlib.metadata import EntryPoint\n"
    "name, value = sys.argv[1:3]\n"
    "sys.argv = [name, *sys.argv[3:]]\n"
    "sys.exit(EntryPoint(name, value, 'console_scripts').load()())\n"
)


@dataclass(frozen=True)
class Executable:
    """One runnable executable of a package: a file in an ament prefix or an entry point."""

    package: str
    name: str
    path: Path | None = None  # <prefix>/lib/<package>/<name>
    entry_point: str | None = None  # "module:function"

    def command(self, argv: Sequence[str] = ()) -> list[str]:
        """The full command line that runs this executable with ``argv``, unchanged."""
        if self.path is not None:
            return [str(self.path), *argv]
        # -P: do not put the current directory first on sys.path; a console script does
        # not either, and a stray module in the user's cwd must not shadow the node's.
        return [sys.executable, "-P", "-c", _ENTRY_POINT_BOOTSTRAP,
                self.name, str(self.entry_point), *argv]


def package_share_directory(package: str) -> Path:
    """``$(find-pkg-share package)``: the package's share directory.

    Raises UsageError naming the known packages when ``package`` is not found.
    """
    try:
        return package_share.package_share_directory(package)
    except package_share.PackageNotFoundError as exc:
        raise UsageError(str(exc)) from None


def _find_all(package: str) -> dict[str, Executable] | None:
    """Every executable of ``package`` by name, or None when the package is unknown."""
    prefix = package_share.ament_prefix(package)
    if prefix is not None:
        # Like `ros2 run`: a package found in the ament index is looked up there only.
        lib = prefix / "lib" / package
        files = sorted(lib.iterdir()) if lib.is_dir() else []
        return {f.name: Executable(package, f.name, path=f)
                for f in files if f.is_file() and os.access(f, os.X_OK)}
    dist = package_share.python_distribution(package)
    if dist is None:
        return None
    return {ep.name: Executable(package, ep.name, entry_point=ep.value)
            for ep in sorted(dist.entry_points, key=lambda e: e.name)
            if ep.group == "console_scripts"}


def _require(package: str) -> dict[str, Executable]:
    found = _find_all(package)
    if found is None:
        raise UsageError(f"package '{package}' not found (packages with executables: "
                         f"{', '.join(sorted(list_executables())) or 'none'})")
    return found


def list_executables(package: str | None = None) -> dict[str, list[str]]:
    """Executable names by package: of ``package`` only, or of every ROS package found.

    Raises UsageError when ``package`` is given and not found.
    """
    if package is not None:
        return {package: sorted(_require(package))}
    listing: dict[str, list[str]] = {}
    for name in sorted(package_share.ament_packages() | package_share.python_packages()):
        found = _find_all(name) or {}
        if found:
            listing[name] = sorted(found)
    return listing


def find_executable(package: str, executable: str) -> Executable:
    """The executable ``executable`` of ``package``, as ``ros2 run`` would find it.

    Raises UsageError listing what is available when either is unknown.
    """
    found = _require(package)
    if executable not in found:
        available = ", ".join(sorted(found)) or "none"
        raise UsageError(f"no executable '{executable}' in package '{package}' "
                         f"(available: {available})")
    return found[executable]
