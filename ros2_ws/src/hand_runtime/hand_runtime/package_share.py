"""Find a ROS package and its share directory, however it was installed.

A package owns its configuration and reads it from its own share directory
(``package_share_directory("hand_servo_bridge") / "config" / "servo_map.yaml"``), so no
package needs to know where another one keeps its files. Two kinds of install are
searched, in this order:

1. The ament index of every prefix in ``AMENT_PREFIX_PATH`` (a sourced ``colcon build``
   install or a system ROS 2), through ``ament_index_python`` as ``ros2 run`` does: a
   package is ``<prefix>/share/ament_index/resource_index/packages/<pkg>``, its share
   directory ``<prefix>/share/<pkg>``.
2. The Python distributions of this interpreter (what ``make setup`` installs, editable):
   an editable install's share directory is its source directory, the one holding
   ``package.xml`` (setup.py's data_files are not copied for those), an ordinary one's is
   ``<sys.prefix>/share/<pkg>``. The ament index alone cannot find these: pip registers
   nothing in it, and ``AMENT_PREFIX_PATH`` is usually unset in the venv.
"""

from __future__ import annotations

import importlib.metadata as metadata
import importlib.util
import json
import os
import sys
from pathlib import Path
from urllib.parse import unquote, urlparse

from ament_index_python.packages import (PackageNotFoundError as _AmentNotFound,
                                         get_package_prefix, get_packages_with_prefixes)


class PackageNotFoundError(LookupError):
    """No install of the package was found; the message names the packages that were."""


def _ament_index_set() -> bool:
    # ament_index_python raises EnvironmentError when the variable is unset or empty: that
    # only means there is no ament install to search (the usual case in the venv).
    return bool(os.environ.get("AMENT_PREFIX_PATH"))


def ament_prefix(package: str) -> Path | None:
    """The first AMENT_PREFIX_PATH prefix whose ament index registers ``package``."""
    if not _ament_index_set():
        return None
    try:
        return Path(get_package_prefix(package))
    except (_AmentNotFound, ValueError):  # ValueError: not a valid package name
        return None


def ament_packages() -> set[str]:
    """Every package the ament index of AMENT_PREFIX_PATH registers."""
    return set(get_packages_with_prefixes()) if _ament_index_set() else set()


def python_distribution(package: str) -> metadata.Distribution | None:
    """The Python distribution named ``package`` in this interpreter, or None."""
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


def python_share_directory(package: str) -> Path | None:
    """The share directory of a package installed as a Python distribution, or None."""
    dist = python_distribution(package)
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


def python_packages() -> set[str]:
    """Installed distributions that are ROS packages (a package.xml can be found)."""
    names: set[str] = set()
    for dist in metadata.distributions():
        name = (dist.metadata["Name"] or "").replace("-", "_")
        if name and name not in names and python_share_directory(name) is not None:
            names.add(name)
    return names


def package_share_directory(package: str) -> Path:
    """``$(find-pkg-share package)``: the package's share directory.

    Raises PackageNotFoundError naming the known packages when ``package`` is not found.
    """
    prefix = ament_prefix(package)
    if prefix is not None:
        return prefix / "share" / package
    share = python_share_directory(package)
    if share is None:
        known = ", ".join(sorted(ament_packages() | python_packages())) or "none"
        raise PackageNotFoundError(f"package '{package}' not found (known packages: {known})")
    return share
