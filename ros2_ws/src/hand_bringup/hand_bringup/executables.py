"""Find ROS packages and their executables, the way `ros2 run` and `ros2 launch` do.

Two places are searched, in this order:

1. The ament index of every prefix in ``AMENT_PREFIX_PATH`` (what a sourced ``colcon build``
   install provides): a package is ``<prefix>/share/ament_index/resource_index/packages/<pkg>``,
   its executables are the files in ``<prefix>/lib/<pkg>/``, its share directory is
   ``<prefix>/share/<pkg>``.
2. The Python distributions installed in this interpreter (what ``make setup`` provides): a
   package is the distribution of that name, its executables are its ``console_scripts``
   entry points, its share directory is the source directory holding ``package.xml`` for
   editable installs, or ``<sys.prefix>/share/<pkg>`` for ordinary ones.
"""

from __future__ import annotations

import importlib.metadata as metadata
import importlib.util
import json
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import unquote, urlparse

from hand_bringup.cli import UsageError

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


def _ament_prefixes() -> list[Path]:
    raw = os.environ.get("AMENT_PREFIX_PATH", "")
    return [Path(p) for p in raw.split(os.pathsep) if p]


def _ament_prefix(package: str) -> Path | None:
    """The first AMENT_PREFIX_PATH prefix whose ament index registers ``package``."""
    for prefix in _ament_prefixes():
        if (prefix / "share/ament_index/resource_index/packages" / package).is_file():
            return prefix
    return None


def _ament_packages() -> set[str]:
    names: set[str] = set()
    for prefix in _ament_prefixes():
        index = prefix / "share/ament_index/resource_index/packages"
        if index.is_dir():
            names.update(p.name for p in index.iterdir() if p.is_file())
    return names


def _distribution(package: str) -> metadata.Distribution | None:
    try:
        return metadata.distribution(package)
    except metadata.PackageNotFoundError:
        return None


def _editable_source_dir(dist: metadata.Distribution) -> Path | None:
    """Where an editable install (PEP 660) points, from its direct_url.json (PEP 610)."""
    text = dist.read_text("direct_url.json")
    if not text:
        return None
    try:
        info = json.loads(text)
    except ValueError:
        return None
    url = urlparse(info.get("url", ""))
    if not info.get("dir_info", {}).get("editable") or url.scheme != "file":
        return None
    return Path(unquote(url.path))


def _python_share_dir(package: str) -> Path | None:
    dist = _distribution(package)
    if dist is not None:
        source = _editable_source_dir(dist)
        if source is not None and (source / "package.xml").is_file():
            return source
    # An editable install without direct_url.json (e.g. `setup.py develop`): the directory
    # above the Python package is the ament package when it holds package.xml.
    try:
        spec = importlib.util.find_spec(package)
    except (ImportError, ValueError):
        spec = None
    if spec is not None and spec.origin:
        source = Path(spec.origin).resolve().parent.parent
        if (source / "package.xml").is_file():
            return source
    # An ordinary install: setup.py's data_files put package.xml under <prefix>/share/<pkg>.
    if dist is not None:
        installed = Path(sys.prefix) / "share" / package
        if (installed / "package.xml").is_file():
            return installed
    return None


def package_share_directory(package: str) -> Path:
    """``$(find-pkg-share package)``: the package's share directory.

    Raises UsageError naming the known packages when ``package`` is not found.
    """
    prefix = _ament_prefix(package)
    if prefix is not None:
        return prefix / "share" / package
    share = _python_share_dir(package)
    if share is None:
        known = ", ".join(sorted(_ament_packages() | _python_packages())) or "none"
        raise UsageError(f"package '{package}' not found (known packages: {known})")
    return share


def _python_packages() -> set[str]:
    """Installed distributions that are ROS packages (a package.xml can be found)."""
    names: set[str] = set()
    for dist in metadata.distributions():
        name = (dist.metadata["Name"] or "").replace("-", "_")
        if name and name not in names and _python_share_dir(name) is not None:
            names.add(name)
    return names


def _find_all(package: str) -> dict[str, Executable] | None:
    """Every executable of ``package`` by name, or None when the package is unknown."""
    prefix = _ament_prefix(package)
    if prefix is not None:
        # Like `ros2 run`: a package found in the ament index is looked up there only.
        lib = prefix / "lib" / package
        files = sorted(lib.iterdir()) if lib.is_dir() else []
        return {f.name: Executable(package, f.name, path=f)
                for f in files if f.is_file() and os.access(f, os.X_OK)}
    dist = _distribution(package)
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
    for name in sorted(_ament_packages() | _python_packages()):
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
