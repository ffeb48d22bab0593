"""A package's share directory, found as ros2 run finds it and for the venv's editable
installs: the ament index first, then the Python distribution."""

from pathlib import Path

import pytest

from hand_runtime import package_share
from hand_runtime.package_share import PackageNotFoundError, package_share_directory

# This package is installed editable by `make setup`: its share directory is the source.
SOURCE = Path(__file__).resolve().parents[1]


def _ament_prefix(root: Path, package: str) -> Path:
    """A minimal install prefix with ``package`` registered in its ament index."""
    index = root / "share" / "ament_index" / "resource_index" / "packages"
    index.mkdir(parents=True)
    (index / package).write_text("")
    (root / "share" / package).mkdir()
    return root


def test_an_editable_install_is_its_source_directory(monkeypatch):
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    assert package_share_directory("hand_runtime") == SOURCE
    assert (package_share_directory("hand_runtime") / "package.xml").is_file()


def test_the_ament_index_comes_first(monkeypatch, tmp_path):
    # A colcon install sourced over the venv wins, as it does for ros2 run.
    prefix = _ament_prefix(tmp_path / "install", "hand_runtime")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(prefix))
    assert package_share_directory("hand_runtime") == prefix / "share" / "hand_runtime"
    assert package_share.ament_prefix("hand_runtime") == prefix
    assert "hand_runtime" in package_share.ament_packages()


def test_an_unknown_package_names_the_known_ones(monkeypatch, tmp_path):
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(_ament_prefix(tmp_path, "fakepkg")))
    with pytest.raises(PackageNotFoundError, match=r"'no_such_pkg' not found \(known "
                                                   r"packages: .*fakepkg.*hand_runtime"):
        package_share_directory("no_such_pkg")
    with pytest.raises(PackageNotFoundError):
        package_share_directory("not/a/name")  # invalid for the ament index: not found
