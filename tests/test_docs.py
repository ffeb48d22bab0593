"""The front page and docs/ stay true to the code (issue 24).

- README.md is a front page: under 150 lines, and it links every page in docs/.
- Every relative link in README.md and docs/*.md resolves, and so does its #anchor.
- Every command in README.md's code blocks runs, cheaply and for real, or is listed in
  NEEDS with the reason it cannot run here. A command this test does not know fails it, so
  a new README command forces a check or an entry.
- docs/teleoperation.md's grasp table is what `hand grasp --yaml` sends.

No middleware and nothing started: the checks are `--help`, `make -n`, `hand launch -p`
(prints the commands a launch file would run), `hand grasp --yaml` (prints the message),
the real `hand` argument parser, and the workspace's setup.py and launch/ folders.
"""

from __future__ import annotations

import argparse
import ast
import re
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))
WORKSPACE = ROOT / "ros2_ws" / "src"
# The environment running this test holds the console scripts (`hand`, `hand-study`, ...).
BIN = Path(sys.executable).parent
MAX_README_LINES = 150  # issue 24: a front page, not the manual

# README commands that cannot run on a machine without hardware or a ROS 2 install:
# the exact command (as shlex.join prints it) -> why. An entry the README no longer has
# fails the test too, so this table never grows stale.
# README commands that cannot run here, with the reason (none at present: the Jazzy
# commands are in docs/running.md), e.g.
#   "colcon build --symlink-install": "needs a sourced ROS 2 Jazzy (colcon, ament)"
NEEDS: dict[str, str] = {}

SHELL_BLOCKS = {"sh", "bash", "console", "shell", "shell-session", "zsh"}
# In a block without a shell tag (output, a table) only lines starting so are commands.
COMMAND_START = re.compile(r"^(make|hand|hand-[a-z]+|ros2|colcon|\.venv/bin/\S+)(\s|$)")
FENCE = re.compile(r"^(```|~~~)([^\n]*)\n(.*?)^\1[ \t]*$", re.S | re.M)
TIMEOUT_S = 60


# -- reading markdown ------------------------------------------------------------------

def fenced_blocks(text: str) -> list[tuple[str, str]]:
    """(info string's first word, body) of every fenced code block."""
    return [((m.group(2).split() or [""])[0].lower(), m.group(3)) for m in FENCE.finditer(text)]


def prose(text: str) -> str:
    """The text outside fenced blocks and inline code: where links live."""
    text = FENCE.sub("", text)
    return re.sub(r"(`+)(?:(?!\1).)+?\1", "", text, flags=re.S)


def shell_commands(text: str) -> list[list[list[str]]]:
    """The commands of each fenced block, in order: per block a list of argv lists.
    Continuation lines are joined, comments dropped, `a && b` and `a ; b` split."""
    blocks = []
    for info, body in fenced_blocks(text):
        shell = info in SHELL_BLOCKS
        commands: list[list[str]] = []
        for line in body.replace("\\\n", " ").splitlines():
            line = line.strip()
            if info == "console":
                if not line.startswith("$ "):
                    continue  # output
                line = line[2:]
            if not line or line.startswith("#"):
                continue
            if not shell and not COMMAND_START.match(line):
                continue
            words = shlex.split(line, comments=True)
            current: list[str] = []
            for word in words + ["&&"]:
                if word in ("&&", ";", "||"):
                    if current:
                        commands.append(current)
                    current = []
                else:
                    current.append(word)
        if commands:
            blocks.append(commands)
    return blocks


def github_slug(heading: str) -> str:
    """The anchor GitHub gives a heading: lower case, punctuation dropped, spaces to -."""
    heading = re.sub(r"`([^`]*)`", r"\1", heading.strip().lower())
    heading = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)
    return re.sub(r"[^\w\- ]", "", heading).replace(" ", "-")


def anchors(path: Path) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for line in FENCE.sub("", path.read_text()).splitlines():
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        slug = github_slug(m.group(1))
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")


def relative_links(path: Path) -> list[str]:
    return [t for t in LINK.findall(prose(path.read_text()))
            if not re.match(r"^[a-z][a-z0-9+.-]*:", t)]  # http:, https:, mailto:


# -- what each command is checked with ----------------------------------------------------

@dataclass
class Run:
    """A subprocess that must exit 0 and print `expect`."""

    argv: list[str]
    expect: str = ""
    cwd: Path = ROOT

    def key(self) -> tuple:
        return (tuple(self.argv), str(self.cwd))


@dataclass
class Plan:
    runs: list[Run] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)  # found without running anything


def hand_parser() -> argparse.ArgumentParser:
    from hand_bringup.cli import build_parser

    return build_parser()


def subcommand_path(parser: argparse.ArgumentParser, args: list[str]) -> list[str]:
    """The leading words of `args` that name (sub)subcommands of `parser`."""
    path: list[str] = []
    while args:
        actions = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not actions or args[0] not in actions[0].choices:
            break
        parser = actions[0].choices[args[0]]
        path.append(args[0])
        args = args[1:]
    return path


def console_scripts(package: str) -> set[str]:
    """The console_scripts names a workspace package's setup.py declares."""
    tree = ast.parse((WORKSPACE / package / "setup.py").read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                and re.match(r"^[\w-]+\s*=\s*[\w.]+:\w+$", node.value):
            names.add(node.value.split("=")[0].strip())
    return names


def launch_file(package: str, name: str) -> Path | None:
    path = WORKSPACE / package / "launch" / name
    return path if path.is_file() else None


def plan_command(argv: list[str], cwd: Path, parser: argparse.ArgumentParser, plan: Plan) -> Path:
    """Add the checks for one command to `plan`; returns the working directory after it."""
    text = shlex.join(argv)
    head, args = argv[0], argv[1:]
    if text in NEEDS:
        return cwd
    if head == "cd" and len(args) == 1:
        target = (cwd / args[0]).resolve()
        if not target.is_dir():
            plan.problems.append(f"{text}: no directory {target}")
        return target
    if head in ("source", ".") and len(args) == 1:
        if not (cwd / args[0]).is_file():
            plan.problems.append(f"{text}: no file {cwd / args[0]}")
        return cwd
    if head == "make":
        # -n proves each target exists and its prerequisites resolve, running nothing
        plan.runs.append(Run(["make", "-n", "-C", str(ROOT), *args]))
        demo_args = [a.split("=", 1)[1] for a in args if a.startswith("ARGS=")]
        if "demo" in args and demo_args:  # the options parse: argparse checks them first
            plan.runs.append(Run([sys.executable, "-m", "hand_bringup.demo",
                                  *shlex.split(demo_args[0]), "--help"], "usage:"))
        return cwd
    if head == "hand":
        try:
            parser.parse_args(args)  # the real parser: every option and choice as written
        except SystemExit as exc:  # --help in the README line itself
            if exc.code:
                plan.problems.append(f"{text}: argparse exit {exc.code}")
        except Exception as exc:  # noqa: BLE001 (UsageError: what hand would print)
            plan.problems.append(f"{text}: {exc}")
        path = subcommand_path(parser, args)
        if not path:
            plan.problems.append(f"{text}: not a hand subcommand")
            return cwd
        hand = str(BIN / "hand")
        rest = args[len(path):]
        if path == ["launch"]:
            plan.runs.append(Run([hand, "launch", "-p", *[a for a in rest if a != "-p"]],
                                 cwd=cwd))
        elif path == ["run"] and len(rest) >= 2:
            if rest[1] not in console_scripts(rest[0]):
                plan.problems.append(f"{text}: {rest[0]} has no executable {rest[1]}")
            plan.runs.append(Run([hand, "run", rest[0], rest[1], "--help"], "usage:"))
        elif path == ["grasp"] and rest and not rest[0].startswith("-"):
            plan.runs.append(Run([hand, *args, "--yaml"], "joint_names:"))
        else:
            plan.runs.append(Run([hand, *path, "--help"], f"usage: hand {' '.join(path)}"))
        return cwd
    if head.startswith("hand-"):
        sub = [args[0]] if args and not args[0].startswith("-") else []
        plan.runs.append(Run([str(BIN / head), *sub, "--help"], "usage:"))
        return cwd
    if head.startswith(".venv/bin/"):
        plan.runs.append(Run([str(cwd / head), "--help"], "usage:"))
        return cwd
    if head == "ros2" and args[:1] in (["launch"], ["run"]) and len(args) >= 3:
        package, target = args[1], args[2]
        if not (WORKSPACE / package / "package.xml").is_file():
            plan.problems.append(f"{text}: no package {package} in ros2_ws/src")
        elif args[0] == "launch":
            if launch_file(package, target) is None:
                plan.problems.append(f"{text}: no {package}/launch/{target}")
            else:  # the same file and arguments, read by hand launch: arguments declared
                plan.runs.append(Run([str(BIN / "hand"), "launch", "-p", *args[1:]]))
        elif target not in console_scripts(package):
            plan.problems.append(f"{text}: {package}/setup.py declares no {target}")
        return cwd
    plan.problems.append(f"{text}: unknown command: give it a check in tests/test_docs.py "
                         f"or an entry in NEEDS saying what it needs")
    return cwd


def plan_readme(text: str) -> Plan:
    parser, plan = hand_parser(), Plan()
    for block in shell_commands(text):
        cwd = ROOT  # each block is pasted into a shell at the repository root
        for argv in block:
            cwd = plan_command(argv, cwd, parser, plan)
    return plan


def run_all(runs: list[Run]) -> list[str]:
    unique = {r.key(): r for r in runs}.values()

    def one(r: Run) -> str | None:
        try:
            done = subprocess.run(r.argv, cwd=r.cwd, capture_output=True, text=True,
                                  timeout=TIMEOUT_S, stdin=subprocess.DEVNULL)
        except (OSError, subprocess.TimeoutExpired) as exc:
            return f"{shlex.join(r.argv)}: {exc}"
        if done.returncode != 0 or r.expect not in done.stdout:
            return (f"{shlex.join(r.argv)}: exit {done.returncode}, expected {r.expect!r}\n"
                    f"{(done.stdout + done.stderr)[-1500:]}")
        return None

    with ThreadPoolExecutor(max_workers=4) as pool:
        return [p for p in pool.map(one, unique) if p]


# -- the tests --------------------------------------------------------------------------

def test_readme_is_a_front_page():
    lines = README.read_text().splitlines()
    assert len(lines) < MAX_README_LINES, f"README.md has {len(lines)} lines"
    linked = {(README.parent / t.split("#")[0]).resolve() for t in relative_links(README)}
    unlinked = [d.name for d in DOCS if d.resolve() not in linked]
    assert not unlinked, f"docs/ pages the README does not link: {unlinked}"


@pytest.mark.parametrize("page", [README, *DOCS], ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_resolve(page):
    broken = []
    for target in relative_links(page):
        file, _, anchor = target.partition("#")
        path = (page.parent / file).resolve() if file else page
        if not path.exists():
            broken.append(f"{target}: no such file")
        elif anchor and path.suffix == ".md" and anchor not in anchors(path):
            broken.append(f"{target}: no heading #{anchor} in {path.relative_to(ROOT)}")
    assert not broken, f"{page.name}: " + "; ".join(broken)


@pytest.mark.parametrize("page", [README, *DOCS], ids=lambda p: p.relative_to(ROOT).as_posix())
def test_docs_stand_alone(page):
    """The repository stands alone: no doc points outside it."""
    text = page.read_text()
    assert not re.search(r"\bshared/", text), "a doc points at shared/, outside the repository"
    outside = [t for t in relative_links(page)
               if ROOT not in (page.parent / t.split("#")[0]).resolve().parents
               and (page.parent / t.split("#")[0]).resolve() != ROOT]
    assert not outside, f"links out of the repository: {outside}"


def test_every_readme_command_runs_or_says_what_it_needs():
    text = README.read_text()
    plan = plan_readme(text)
    written = {shlex.join(argv) for block in shell_commands(text) for argv in block}
    stale = sorted(set(NEEDS) - written)
    failures = plan.problems + run_all(plan.runs)
    assert not stale, f"NEEDS entries the README no longer has: {stale}"
    assert plan.runs, "no README command was checked"
    assert not failures, "\n\n".join(failures)


def test_teleoperation_tables_are_what_hand_grasp_sends():
    from hand_bringup.grasp_library import GRASPS, grasp_setpoint, max_grip, posture
    from hand_bringup.teleop_state import GRASP_KEYS
    from hand_description import load_hand

    hand = load_hand("pupin")
    text = (ROOT / "docs" / "teleoperation.md").read_text()

    def numbers(values) -> str:  # as hand grasp --yaml prints them
        return "[" + ", ".join(f"{v:.4g}" for v in values) + "]"

    rows = {m.group(1): m.groups() for m in re.finditer(
        r"^\| `(\w+)` \| `(\w)` \| `(\[[^`]*\])` \| ([\d.]+) \|", text, re.M)}
    assert set(rows) == set(GRASPS), "the table lists other grasps than hand grasp --list"
    keys = {name: key for key, name in GRASP_KEYS.items()}
    for name, (_, key, positions, grip) in rows.items():
        assert key == keys[name], f"{name}: key {key}, teleop has {keys[name]}"
        assert positions == numbers(posture(hand, GRASPS[name])), name
        assert grip == f"{max_grip(hand, name):.3f}", name
    assert f'J="[{", ".join(hand.joint_names)}]"' in text
    effort = re.search(r'^E="(\[[^"]*\])"', text, re.M)
    assert effort and effort.group(1) == numbers(grasp_setpoint(hand, "power", 0.1).efforts)
