"""The workspace is a house read from the ground up: each package imports only packages
below it, and says so in its package.xml (issue 24).

No middleware here: every Python file of every package under ros2_ws/src is parsed with
`ast` (imports at module level and inside functions alike), each imported top-level module
is mapped to the workspace package that provides it, and that graph is checked against
the package.xml files. colcon orders packages by every dependency kind (test_depend
included), so a cycle through a test dependency breaks `colcon build` as surely as one
through exec_depend.
"""

from __future__ import annotations

import ast
import xml.etree.ElementTree as ET
from collections import defaultdict
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import pytest

WORKSPACE = Path(__file__).resolve().parents[1] / "ros2_ws" / "src"
TOP_FLOOR = "hand_bringup"  # launch files, configuration and the hand command
RUNTIME_DEPENDS = ("depend", "exec_depend")
TEST_DEPENDS = RUNTIME_DEPENDS + ("test_depend",)
ALL_DEPENDS = ("depend", "build_depend", "build_export_depend", "exec_depend", "test_depend")
# The hardware driver's own code imports neither the simulator nor MuJoCo: the emulator
# (hand_servo_emulator) is the package that puts the simulated hand behind the bus. (It
# still installs MuJoCo through hand_description, whose model and tendon kinematics are
# MuJoCo's: the README says so under what does not work yet.)
DRIVER, DRIVER_FORBIDDEN = "hand_servo_bridge", ("hand_sim", "mujoco")


@dataclass(frozen=True)
class Import:
    """One import statement: what it names, where it is, whether it is test code."""

    module: str  # absolute dotted name
    names: tuple[str, ...]  # for `from module import a, b`; () for `import module`
    path: Path
    line: int
    test: bool

    @property
    def top(self) -> str:
        return self.module.split(".")[0]

    def where(self) -> str:
        return f"{self.path.relative_to(WORKSPACE)}:{self.line}"


@dataclass
class Package:
    name: str
    root: Path
    depends: dict[str, set[str]] = field(default_factory=dict)  # tag -> names
    modules: dict[str, Path] = field(default_factory=dict)  # dotted name -> file (non-test)
    imports: list[Import] = field(default_factory=list)

    def declared(self, tags: Iterable[str]) -> set[str]:
        return set().union(*(self.depends.get(tag, set()) for tag in tags))


def _is_test(path: Path, root: Path) -> bool:
    return "test" in path.relative_to(root).parts[:-1]


def _python_files(root: Path) -> list[Path]:
    # Build output (egg-info, colcon's build/ and install/ if someone built in place) is
    # not the package's source.
    return sorted(p for p in root.rglob("*.py")
                  if not any(part.endswith(".egg-info") or part in ("build", "install", "log")
                             for part in p.relative_to(root).parts))


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports_of(path: Path, root: Path) -> list[Import]:
    tree = ast.parse(path.read_text(), str(path))
    test = _is_test(path, root)
    own = _module_name(path, root).split(".")
    # The package a relative import is relative to: the module's own for __init__.py.
    base = own if path.name == "__init__.py" else own[:-1]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [Import(alias.name, (), path, node.lineno, test) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                anchor = base[:len(base) - (node.level - 1)]
                module = ".".join(anchor + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            names = tuple(alias.name for alias in node.names)
            found.append(Import(module, names, path, node.lineno, test))
    return found


def _read_package(xml: Path) -> Package:
    root = ET.parse(xml).getroot()
    package = Package(root.findtext("name", "").strip(), xml.parent)
    for tag in ALL_DEPENDS:
        package.depends[tag] = {e.text.strip() for e in root.findall(tag) if e.text}
    for path in _python_files(package.root):
        package.imports += _imports_of(path, package.root)
        if not _is_test(path, package.root):
            package.modules[_module_name(path, package.root)] = path
    return package


@pytest.fixture(scope="module")
def packages() -> dict[str, Package]:
    found = {p.name: p for p in map(_read_package, sorted(WORKSPACE.glob("*/package.xml")))}
    assert len(found) >= 8, f"expected the workspace's packages under {WORKSPACE}"
    return found


def _providers(packages: Mapping[str, Package]) -> dict[str, str]:
    """Top-level Python module -> the workspace package whose (non-test) code defines it."""
    return {module.split(".")[0]: pkg.name for pkg in packages.values() for module in pkg.modules}


def find_cycle(graph: Mapping[str, Iterable[str]]) -> list[str] | None:
    """One cycle of a directed graph as [a, b, ..., a], or None: depth-first search, the
    nodes on the current path being the grey ones."""
    WHITE, GREY, BLACK = 0, 1, 2
    colour = dict.fromkeys(graph, WHITE)
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        colour[node] = GREY
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if colour.get(nxt, WHITE) == GREY:
                return path[path.index(nxt):] + [nxt]
            if colour.get(nxt, WHITE) == WHITE:
                cycle = visit(nxt)
                if cycle:
                    return cycle
        path.pop()
        colour[node] = BLACK
        return None

    for start in sorted(graph):
        if colour[start] == WHITE:
            cycle = visit(start)
            if cycle:
                return cycle
    return None


def test_find_cycle_reports_the_cycle():
    """The checker itself: a cycle is found and named in order, a DAG has none."""
    assert find_cycle({"a": ["b"], "b": ["c"], "c": ["a"], "d": ["a"]}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": ["b", "c"], "b": ["c"], "c": []}) is None
    assert find_cycle({"a": ["a"]}) == ["a", "a"]


def test_every_workspace_import_is_declared_in_package_xml(packages):
    """Code imports only workspace packages its package.xml names as <depend> or
    <exec_depend>; test code may also use <test_depend>."""
    providers = _providers(packages)
    missing = []
    for pkg in packages.values():
        for imp in pkg.imports:
            used = providers.get(imp.top)
            if used is None or used == pkg.name:
                continue
            allowed = pkg.declared(TEST_DEPENDS if imp.test else RUNTIME_DEPENDS)
            if used not in allowed:
                kind = "test_depend (or exec_depend)" if imp.test else "exec_depend"
                missing.append(f"{imp.where()}: imports {imp.module} but {pkg.name}'s "
                               f"package.xml has no {kind} on {used}")
    assert not missing, "\n".join(missing)


def test_package_xml_dependencies_form_no_cycle(packages):
    """Among the workspace packages, package.xml dependencies (any kind) are acyclic."""
    graph = {name: pkg.declared(ALL_DEPENDS) & packages.keys() for name, pkg in packages.items()}
    cycle = find_cycle(graph)
    assert cycle is None, f"package.xml dependency cycle: {' -> '.join(cycle)}"


def test_nothing_below_the_top_floor_imports_it(packages):
    """Only hand_bringup imports hand_bringup: it is the top floor (its tests included)."""
    upward = [f"{imp.where()}: {pkg.name} imports {imp.module}"
              for pkg in packages.values() if pkg.name != TOP_FLOOR
              for imp in pkg.imports if imp.top == TOP_FLOOR]
    assert not upward, "\n".join(upward)


def _module_graph(pkg: Package) -> dict[str, set[str]]:
    """Module -> the modules of the same package it imports (non-test code). `import a.b`
    is an edge to a.b; `from a import b` to a.b when b is a module, else to a."""
    graph: dict[str, set[str]] = defaultdict(set)
    for name, path in pkg.modules.items():
        graph[name]
        for imp in _imports_of(path, pkg.root):
            targets = [f"{imp.module}.{n}" for n in imp.names
                       if f"{imp.module}.{n}" in pkg.modules] or [imp.module]
            for target in targets:
                # the longest prefix that is one of the package's modules
                parts = target.split(".")
                while parts and ".".join(parts) not in pkg.modules:
                    parts.pop()
                if parts and ".".join(parts) != name:
                    graph[name].add(".".join(parts))
    return graph


@pytest.mark.parametrize("name", sorted(p.parent.name for p in WORKSPACE.glob("*/package.xml")))
def test_no_import_cycle_between_modules_of_a_package(packages, name):
    """Inside a package, modules import each other without a cycle (function-level imports
    count: a cycle hidden in a function is still a cycle in the design)."""
    cycle = find_cycle(_module_graph(packages[name]))
    assert cycle is None, f"{name}: module import cycle: {' -> '.join(cycle)}"


def test_the_servo_driver_does_not_pull_the_simulator(packages):
    """hand_servo_bridge's own code imports neither hand_sim nor mujoco."""
    found = [f"{imp.where()}: imports {imp.module}" for imp in packages[DRIVER].imports
             if not imp.test and imp.top in DRIVER_FORBIDDEN]
    assert not found, "\n".join(found)
