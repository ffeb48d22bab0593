#!/usr/bin/env python3
"""Build the ROS 2 interface packages the PyPI wheels lack (tf2_msgs, control_msgs) into
the running venv, from the upstream ROS 2 Jazzy definitions next to this script.

Why this is hand-written: PyPI's ROS 2 Jazzy wheels bring rclpy and the common_interfaces
message packages, but no registry package ships tf2_msgs or control_msgs as wheels (nor
does any other index pip can use). The wheels do ship the rosidl generators and ament_cmake,
so the packages are generated here the way colcon builds them under a system ROS 2: plain
CMake + Ninja per package, installed into the venv, which the wheels lay out as a ROS
install prefix (share/<pkg>/cmake, share/ament_index, lib/, include/, site-packages).
Under a system ROS 2 nothing here is used (ros2_ws/interfaces/COLCON_IGNORE; Jazzy's own
ros-jazzy-tf2-msgs and ros-jazzy-control-msgs are apt packages).

`make setup` runs it as `.venv/bin/python ros2_ws/interfaces/build_interfaces.py`:

1. It skips (one line) when `tf2_msgs` and `control_msgs` import in this interpreter and the
   stamp it left in the venv (<venv>/.hand_interfaces/stamp.json) holds the digest of each
   package folder as it is now (and of requirements.txt); otherwise it rebuilds the
   packages that changed or do not import. A package importable from outside the venv (a
   sourced system ROS 2) or installed by pip (a future wheel of it) is not built.
2. It pip-installs ros2_ws/interfaces/requirements.txt (the build-time wheels) when one of
   them is missing or off its pin.
3. It rewrites the wheels' exported `*__rosidl_generator_pyExport.cmake` files, which name
   the wheel build container's Python and numpy include folders (CMake refuses a target
   whose include folder does not exist), to this interpreter's include folder and
   numpy.get_include() (on the skip path too: pip may have reinstalled a wheel since).
4. It removes what an earlier build installed (pip does not track CMake installs: the
   install manifests are kept in <venv>/.hand_interfaces/), then configures, builds and
   installs each package with Ninja into sys.prefix from a temporary build folder, with
   AMENT_PREFIX_PATH/CMAKE_PREFIX_PATH=sys.prefix and LD_LIBRARY_PATH=sys.prefix/lib for the
   build only. A failure prints one paragraph (what failed, a hint, the log's last lines)
   and exits 1.
5. It checks in a fresh interpreter (which the wheels' ros_wheels_bootstrapper .pth re-runs
   with LD_LIBRARY_PATH set, as for any user) that every interface imports, loads its type
   support and survives an rclpy serialization round trip; only then it writes the stamp.

Options: --force (rebuild), --jobs N (default: the CPU count, at most 4; or
$HAND_BUILD_JOBS), --verbose (show the CMake output), --keep-build (keep the build folder).
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import hashlib
import importlib
import importlib.metadata
import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time
from pathlib import Path
from typing import Iterator, NoReturn

HERE = Path(__file__).resolve().parent
REQUIREMENTS = HERE / "requirements.txt"
# Build order: control_msgs needs nothing from tf2_msgs, but a failure in the smaller
# package shows sooner.
PACKAGES = ("tf2_msgs", "control_msgs")
KINDS = ("msg", "srv", "action")
# Bump when the build recipe changes in a way that must rebuild what is installed.
RECIPE = 1
PREFIX = Path(sys.prefix)
STATE = PREFIX / ".hand_interfaces"
STAMP = STATE / "stamp.json"
TAG = "build_interfaces:"
LOG_TAIL = 25
# Python puts this script's folder first on sys.path, where the package folders would pass
# for (namespace) packages of the same names.
sys.path[:] = [p for p in sys.path if Path(p or os.curdir).resolve() != HERE]


class BuildError(Exception):
    """A step failed; `text` is the paragraph to print."""

    def __init__(self, text: str) -> None:
        super().__init__(text)
        self.text = text


def plural(count: int, noun: str) -> str:
    return f"{count} {noun}{'' if count == 1 else 's'}"


def say(message: str) -> None:
    print(f"{TAG} {message}", flush=True)


# -- what there is to build -----------------------------------------------------------------
def interfaces(pkg: str) -> list[tuple[str, str]]:
    """(kind, Name) of every interface file in the package folder, e.g. ("msg", "TFMessage")."""
    found = []
    for kind in KINDS:
        folder = HERE / pkg / kind
        if folder.is_dir():
            found += [(kind, p.stem) for p in sorted(folder.glob(f"*.{kind}"))]
    return found


def digest(pkg: str) -> str:
    """sha256 over the recipe, the Python version, requirements.txt and every file of the
    package folder: a change to any of them means a rebuild of `pkg`."""
    h = hashlib.sha256(f"recipe {RECIPE} python {sys.version_info[0]}.{sys.version_info[1]}\n"
                       .encode())
    h.update(REQUIREMENTS.read_bytes())
    for path in sorted((HERE / pkg).rglob("*")):
        rel = path.relative_to(HERE)
        if path.is_file() and "__pycache__" not in rel.parts:
            h.update(f"\0{rel.as_posix()}\0".encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def depends_on(pkg: str, other: str) -> bool:
    """`pkg`'s package.xml names `other` as a dependency (of any kind)."""
    xml = (HERE / pkg / "package.xml").read_text()
    return re.search(rf"<(\w+_)?depend>\s*{re.escape(other)}\s*</", xml) is not None


def under_prefix(path: str | Path) -> bool:
    try:
        Path(path).resolve().relative_to(PREFIX.resolve())
        return True
    except ValueError:
        return False


def origin_outside_venv(pkg: str) -> str | None:
    """Where `pkg` imports from when that is outside this venv (a sourced ROS 2), else None."""
    try:
        spec = importlib.util.find_spec(pkg)
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.origin or spec.origin in ("namespace", "built-in"):
        return None  # not there, or a bare folder of that name (no ROS package)
    return None if under_prefix(spec.origin) else str(Path(spec.origin).parent)


def pip_owner(pkg: str) -> str | None:
    """The distribution an installer (pip, uv, ...) installed the top-level package `pkg`
    with, if any: a future wheel of it, which wins over a build of ours. The egg-info that
    our own CMake install writes (ament_cmake_python) has no INSTALLER record: not counted."""
    for name in importlib.metadata.packages_distributions().get(pkg, []):
        try:
            if (importlib.metadata.distribution(name).read_text("INSTALLER") or "").strip():
                return name
        except importlib.metadata.PackageNotFoundError:
            continue
    return None


def importable_here(pkg: str) -> bool:
    """Every interface module of `pkg` imports in this interpreter."""
    try:
        for kind in sorted({k for k, _ in interfaces(pkg)}):
            if not getattr(importlib.import_module(f"{pkg}.{kind}"), "__file__", None):
                return False  # a namespace package: a folder, not generated code
    except Exception:  # noqa: BLE001 - a broken install is as good as none
        return False
    return True


def load_stamp() -> dict:
    """{"packages": {pkg: digest of what was built}, ...} as the last build left it."""
    try:
        stamp = json.loads(STAMP.read_text())
        return stamp if isinstance(stamp.get("packages"), dict) else {}
    except (OSError, ValueError, AttributeError):
        return {}


def stale(packages: list[str]) -> list[str]:
    """The packages to (re)build: the stamp holds another digest for them (or none), or
    they do not import; and after a rebuilt one, those that depend on it."""
    built = load_stamp().get("packages", {})
    todo: list[str] = []
    for pkg in packages:
        if (built.get(pkg) != digest(pkg) or not importable_here(pkg)
                or any(depends_on(pkg, other) for other in todo)):
            todo.append(pkg)
    return todo


@contextlib.contextmanager
def locked() -> Iterator[None]:
    """One build per venv at a time (two `make setup` runs would clobber each other)."""
    STATE.mkdir(exist_ok=True)
    with open(STATE / "lock", "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


# -- 2. build-time wheels -------------------------------------------------------------------
def missing_requirements() -> list[str]:
    """The lines of requirements.txt that the venv does not satisfy (all of them when the
    `packaging` module is not there to tell)."""
    try:
        from packaging.requirements import Requirement
    except ImportError:
        return ["(packaging is not installed, so pip checks)"]
    missing = []
    for line in REQUIREMENTS.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        req = Requirement(line)
        try:
            have = importlib.metadata.version(req.name)
        except importlib.metadata.PackageNotFoundError:
            missing.append(line)
            continue
        if not req.specifier.contains(have, prereleases=True):
            missing.append(f"{line} (have {have})")
    return missing


def ensure_requirements() -> None:
    missing = missing_requirements()
    if not missing:
        return
    say(f"installing the build-time wheels of {REQUIREMENTS.name}: {', '.join(missing)}")
    done = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "-r", str(REQUIREMENTS)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise BuildError(
            f"pip could not install the build-time wheels of {REQUIREMENTS} into {PREFIX} "
            f"(exit {done.returncode}); without them tf2_msgs and control_msgs cannot be "
            f"built. pip said:\n{indent(tail(done.stdout + done.stderr))}")


# -- 3. the wheels' one defect ----------------------------------------------------------------
def python_include() -> Path:
    return Path(sysconfig.get_paths()["include"])


def numpy_include() -> Path:
    import numpy

    return Path(numpy.get_include())


def fix_py_exports() -> int:
    """Point the include folders of the wheels' *__rosidl_generator_pyExport.cmake files that
    do not exist here (the wheel build container's /opt/python/cp3XX-... paths) at this
    interpreter's Python and numpy headers. Idempotent; the number of files rewritten."""
    rewritten = 0
    for path in sorted(PREFIX.glob("share/*/cmake/*__rosidl_generator_pyExport.cmake")):
        text = path.read_text()

        def fix(match: re.Match[str]) -> str:
            entries = []
            for entry in match.group(2).split(";"):
                if entry and "${" not in entry and not Path(entry).exists():
                    if "numpy" in entry and entry.rstrip("/").endswith("include"):
                        entry = str(numpy_include())
                    elif re.search(r"/include/python3\.\d+t?/?$", entry):
                        entry = str(python_include())
                entries.append(entry)
            return f'{match.group(1)}"{";".join(entries)}"'

        new = re.sub(r'(INTERFACE_INCLUDE_DIRECTORIES\s+)"([^"]*)"', fix, text)
        if new != text:
            tmp = path.with_name(path.name + ".tmp")
            tmp.write_text(new)
            os.replace(tmp, path)
            rewritten += 1
    return rewritten


# -- checks before a long build --------------------------------------------------------------
def tool(name: str) -> str:
    found = shutil.which(name, path=os.pathsep.join([str(PREFIX / "bin"),
                                                      os.environ.get("PATH", "")]))
    if not found:
        raise BuildError(f"{name} is not installed (neither in {PREFIX / 'bin'} nor on PATH); "
                         f"it comes with the build-time wheels of {REQUIREMENTS}.")
    return found


def check_toolchain() -> None:
    headers = python_include() / "Python.h"
    if not headers.is_file():
        version = f"{sys.version_info[0]}.{sys.version_info[1]}"
        raise BuildError(
            f"the Python development headers are missing ({headers} does not exist), and the "
            f"rosidl Python generator compiles a C extension against them. Install them "
            f"(Debian/Ubuntu: sudo apt install python{version}-dev; Fedora: python3-devel) "
            f"and run make setup again.")
    if not (shutil.which("cc") or shutil.which("gcc")) or not (shutil.which("c++")
                                                                 or shutil.which("g++")):
        raise BuildError("no C/C++ compiler on PATH (cc, c++); the generated type support is "
                         "C and C++. Install one (Debian/Ubuntu: sudo apt install "
                         "build-essential) and run make setup again.")


# -- 4. clean, configure, build, install ------------------------------------------------------
def manifest_path(pkg: str) -> Path:
    return STATE / f"{pkg}.install_manifest.txt"


def known_paths(pkg: str) -> list[Path]:
    """What a CMake install of interface package `pkg` puts into the prefix, by name."""
    site = Path(sysconfig.get_path("purelib", vars={"base": str(PREFIX)}))
    paths = [PREFIX / "share" / pkg, PREFIX / "include" / pkg, site / pkg]
    paths += site.glob(f"{pkg}-*.egg-info")
    paths += (PREFIX / "lib").glob(f"lib{pkg}__*.so")
    paths += (PREFIX / "share" / "ament_index" / "resource_index").glob(f"*/{pkg}")
    return paths


def remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        path.unlink()


def clean(pkg: str, by_name: bool) -> int:
    """Remove what an earlier build of `pkg` installed: the files of its install manifest,
    then (with `by_name`) whatever is left under its own names (byte code written at import,
    a build made by hand without a manifest). The number of paths removed."""
    removed = 0
    manifest = manifest_path(pkg)
    if manifest.is_file():
        for line in manifest.read_text().splitlines():
            path = Path(line.strip())
            if line.strip() and under_prefix(path) and (path.exists() or path.is_symlink()):
                remove(path)
                removed += 1
                parent = path.parent
                while parent != PREFIX and under_prefix(parent) and parent.is_dir() \
                        and not any(parent.iterdir()):
                    parent.rmdir()
                    parent = parent.parent
        manifest.unlink()
    for path in known_paths(pkg) if by_name else []:
        if path.exists() or path.is_symlink():
            remove(path)
            removed += 1
    return removed


def build_env(jobs: int) -> dict[str, str]:
    env = dict(os.environ)
    for name in ("PYTHONPATH", "COLCON_PREFIX_PATH", "MAKEFLAGS", "MFLAGS"):
        env.pop(name, None)  # nothing of a sourced ROS 2 or of make's jobserver leaks in
    prefix = str(PREFIX)
    env.update(AMENT_PREFIX_PATH=prefix, CMAKE_PREFIX_PATH=prefix,
               CMAKE_BUILD_PARALLEL_LEVEL=str(jobs),
               LD_LIBRARY_PATH=os.pathsep.join(filter(None, [
                   str(PREFIX / "lib"), os.environ.get("LD_LIBRARY_PATH", "")])),
               PATH=os.pathsep.join([str(PREFIX / "bin"), os.environ.get("PATH", "")]))
    return env


HINTS = [
    (r"Python\.h: No such file|Could NOT find Python3.*(Development|INCLUDE_DIR)",
     "the Python development headers are missing: install python{v}-dev (Debian/Ubuntu)"),
    (r"includes non-existent path",
     "an exported CMake file of the wheels names a folder that does not exist here (the "
     "*__rosidl_generator_pyExport.cmake rewrite did not cover it)"),
    (r'provided by "([A-Za-z0-9_]+)"',
     "CMake cannot find the package {0}: a build-time wheel is missing (see {req})"),
    (r"No CMAKE_(C|CXX)_COMPILER could be found",
     "no C/C++ compiler: install one (Debian/Ubuntu: build-essential)"),
    (r"No space left on device", "the disk is full"),
]


def hint(log: str) -> str:
    for pattern, text in HINTS:
        match = re.search(pattern, log)
        if match:
            groups = [g for g in match.groups() if g] or [""]
            return "; " + text.format(*groups, v=f"{sys.version_info[0]}.{sys.version_info[1]}",
                                      req=REQUIREMENTS)
    return ""


def tail(text: str, lines: int = LOG_TAIL) -> str:
    return "\n".join(text.rstrip().splitlines()[-lines:])


def indent(text: str) -> str:
    return "\n".join("    " + line for line in text.splitlines())


def run_step(pkg: str, step: str, cmd: list[str], env: dict[str, str], log: Path,
             verbose: bool) -> float:
    """Run one CMake step of `pkg`, its output appended to `log`; its duration in s."""
    start = time.monotonic()
    with open(log, "a") as out:
        out.write(f"\n$ {' '.join(cmd)}\n")
        out.flush()
        if verbose:
            proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE,
                                    stderr=subprocess.STDOUT, text=True)
            assert proc.stdout is not None
            for line in proc.stdout:
                out.write(line)
                sys.stdout.write(line)
            rc = proc.wait()
        else:
            rc = subprocess.run(cmd, env=env, stdout=out, stderr=subprocess.STDOUT).returncode
    if rc != 0:
        STATE.mkdir(exist_ok=True)
        kept = STATE / f"{pkg}.build.log"
        shutil.copyfile(log, kept)
        text = kept.read_text(errors="replace")
        state = (f"what it installed of {pkg} before failing is removed by the next run"
                 if step == "install" else f"nothing of {pkg} is installed in {PREFIX}")
        raise BuildError(
            f"building {pkg} failed in the CMake {step} step (exit {rc}) after "
            f"{time.monotonic() - start:.0f} s{hint(text)}. {state[0].upper()}{state[1:]}; "
            f"fix the cause and run make setup again. Last lines of the log (all of it: "
            f"{kept}):\n{indent(tail(text))}")
    return time.monotonic() - start


def build(pkg: str, build_root: Path, env: dict[str, str], jobs: int,
          verbose: bool) -> dict[str, float]:
    """Configure, build and install `pkg` into the prefix; the seconds of each step."""
    build_dir = build_root / pkg
    log = build_root / f"{pkg}.log"
    count = len(interfaces(pkg))
    say(f"building {pkg} ({count} interfaces) into {PREFIX} with Ninja -j{jobs} ...")
    cmake = tool("cmake")
    times = {
        "configure": run_step(pkg, "configure", [
            cmake, "-S", str(HERE / pkg), "-B", str(build_dir), "-G", "Ninja",
            f"-DCMAKE_MAKE_PROGRAM={tool('ninja')}",
            f"-DCMAKE_INSTALL_PREFIX={PREFIX}",
            f"-DPython3_EXECUTABLE={sys.executable}",
            "-DBUILD_TESTING=OFF",
        ], env, log, verbose),
        "build": run_step(pkg, "build", [cmake, "--build", str(build_dir), "--parallel",
                                         str(jobs)], env, log, verbose),
        "install": run_step(pkg, "install", [cmake, "--install", str(build_dir)], env, log,
                            verbose),
    }
    shutil.copyfile(build_dir / "install_manifest.txt", manifest_path(pkg))
    (STATE / f"{pkg}.build.log").unlink(missing_ok=True)  # the log of an earlier failure
    total = sum(times.values())
    say(f"{pkg}: configure {times['configure']:.1f} s, build {times['build']:.1f} s, "
        f"install {times['install']:.1f} s ({total:.1f} s)")
    return times


# -- 5. a fresh interpreter -------------------------------------------------------------------
VERIFY = r"""
import importlib, json, sys
try:
    from rclpy.serialization import deserialize_message, serialize_message
except ImportError:
    serialize_message = None
for pkg, kind, name in json.loads(sys.argv[1]):
    cls = getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    type(cls).__import_type_support__()
    parts = {"msg": ["_"], "srv": ["Request", "Response"],
             "action": ["Goal", "Result", "Feedback"]}[kind]
    for part in parts:
        sub = cls if part == "_" else getattr(cls, part)
        if serialize_message is not None:
            assert deserialize_message(serialize_message(sub()), sub) == sub(), sub
print("ok", sys.prefix)
"""


def verify(packages: list[str]) -> float:
    """Every interface imports, loads its type support and round-trips, in a new process
    started the way a user starts one (the wheels' bootstrapper sets LD_LIBRARY_PATH)."""
    start = time.monotonic()
    names = [[pkg, kind, name] for pkg in packages for kind, name in interfaces(pkg)]
    env = {k: v for k, v in os.environ.items()
           if k not in ("_ROS_WHEELS_BOOTSTRAP_COMPLETE", "LD_LIBRARY_PATH", "PYTHONPATH")}
    done = subprocess.run([sys.executable, "-c", VERIFY, json.dumps(names)], env=env,
                          capture_output=True, text=True, timeout=300, cwd=tempfile.gettempdir())
    if done.returncode != 0 or not done.stdout.startswith("ok"):
        raise BuildError(
            f"{', '.join(packages)} built and installed into {PREFIX}, but a fresh "
            f"interpreter cannot use them (exit {done.returncode}); the stamp is not written, "
            f"so the next make setup builds again. It said:\n"
            f"{indent(tail(done.stdout + done.stderr))}")
    return time.monotonic() - start


# -- main -------------------------------------------------------------------------------------
def write_stamp(packages: dict[str, str], seconds: dict[str, dict[str, float]]) -> None:
    STATE.mkdir(exist_ok=True)
    tmp = STAMP.with_name(STAMP.name + ".tmp")
    tmp.write_text(json.dumps({
        "packages": packages, "recipe": RECIPE, "prefix": str(PREFIX),
        "python": sys.version.split()[0], "built": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "seconds": {p: {k: round(v, 1) for k, v in t.items()} for p, t in seconds.items()},
    }, indent=2) + "\n")
    os.replace(tmp, STAMP)


def fail(text: str) -> NoReturn:
    print(f"{TAG} ERROR: {text}", file=sys.stderr, flush=True)
    sys.exit(1)


def default_jobs() -> int:
    env = os.environ.get("HAND_BUILD_JOBS", "").strip()
    if env.isdigit() and int(env) > 0:
        return int(env)
    return max(1, min(os.cpu_count() or 1, 4))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description="Build tf2_msgs and control_msgs (ROS 2 Jazzy interfaces that PyPI has no "
                    "wheels of) into the running venv; skips when they are up to date.")
    parser.add_argument("--force", action="store_true", help="rebuild even when up to date")
    parser.add_argument("--jobs", "-j", type=int, default=default_jobs(),
                        help="parallel compile jobs (default: %(default)s; $HAND_BUILD_JOBS)")
    parser.add_argument("--verbose", "-v", action="store_true", help="show the CMake output")
    parser.add_argument("--keep-build", action="store_true",
                        help="keep the temporary build folder (its path is printed)")
    args = parser.parse_args(argv)
    if sys.prefix == sys.base_prefix:
        fail(f"{sys.executable} is not a venv's interpreter: run this script with the "
             f"project venv's Python (make setup runs .venv/bin/python {__file__})")

    ours = []
    for pkg in PACKAGES:
        where = origin_outside_venv(pkg)
        if where:
            say(f"{pkg} comes from {where} (outside {PREFIX}): not built")
        else:
            ours.append(pkg)
    if not ours:
        return 0
    if not args.force and not stale(ours):
        # A wheel pip (re)installed since brings its broken export file back: mend it here
        # too, so that any CMake build against the venv keeps configuring.
        fixed = fix_py_exports()
        mended = f"; mended {plural(fixed, 'exported CMake file')} of wheels" if fixed else ""
        say(f"{', '.join(ours)} up to date in {PREFIX} (skipped{mended})")
        return 0

    start = time.monotonic()
    try:
        with locked():
            owned = {pkg: pip_owner(pkg) for pkg in ours}
            for pkg, owner in owned.items():
                if owner:
                    say(f"{pkg} is installed by the pip distribution {owner}: not built")
            ours = [pkg for pkg in ours if not owned[pkg]]
            todo = list(ours) if args.force else stale(ours)  # another run may have built
            if not todo:
                say(f"{', '.join(ours)} up to date in {PREFIX} (built by another run)"
                    if ours else "nothing to build")
                return 0
            ensure_requirements()
            check_toolchain()
            fixed = fix_py_exports()
            if fixed:
                say(f"rewrote {plural(fixed, '*__rosidl_generator_pyExport.cmake file')} of "
                    f"the wheels to {python_include()} and {numpy_include()}")
            stamp = load_stamp()
            built: dict[str, str] = {p: d for p, d in stamp.get("packages", {}).items()
                                     if p in ours and p not in todo}
            # What earlier builds left: the packages to build now (by manifest and by name),
            # and any other package of ours with a manifest (one no longer built here) unless
            # something else owns it now.
            earlier = set(stamp.get("packages", {})) | {
                p.name.split(".")[0] for p in STATE.glob("*.install_manifest.txt")}
            # An interrupted build must not look finished.
            write_stamp(built, {})
            for pkg in todo + sorted(earlier - set(ours)):
                if pkg not in todo and (owned.get(pkg) or pip_owner(pkg)
                                        or origin_outside_venv(pkg)):
                    continue
                removed = clean(pkg, by_name=pkg in todo)
                if removed:
                    say(f"removed {plural(removed, 'path')} an earlier build of {pkg} "
                        "installed")
            build_root = Path(tempfile.mkdtemp(prefix="hand-interfaces-"))
            env = build_env(args.jobs)
            seconds: dict[str, dict[str, float]] = {}
            try:
                for pkg in todo:
                    seconds[pkg] = build(pkg, build_root, env, args.jobs, args.verbose)
            finally:
                if args.keep_build:
                    say(f"build folder kept: {build_root}")
                else:
                    shutil.rmtree(build_root, ignore_errors=True)
            checked = verify(ours)
            write_stamp({**built, **{pkg: digest(pkg) for pkg in todo}}, seconds)
    except BuildError as error:
        fail(error.text)
    except KeyboardInterrupt:
        fail("interrupted; what was half installed is removed by the next run")
    say(f"built {', '.join(todo)} in {time.monotonic() - start:.0f} s; a fresh interpreter "
        f"imports and serializes {', '.join(ours)} ({checked:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
