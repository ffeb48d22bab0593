"""make test-stress: the suite N times in a row with a CPU hog on one core, each run's
failures printed, exit 1 unless every run is green (issue 26: a flaky test blocks a
landing as surely as a real failure, and CI's 2 cores are never quiet).

    python tests/stress.py --runs 5 [-- PYTEST_ARGS...]

The hog is a busy loop in a child process pinned to the last core; it stops by itself
after --hog-limit seconds (a bound, should this script die) and is killed when the runs
end. Each run writes a JUnit report, read back for the failing test ids.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

HOG = """
import os, sys, time
os.sched_setaffinity(0, {int(sys.argv[1])})
end = time.monotonic() + float(sys.argv[2])
while time.monotonic() < end:
    pass
"""


def start_hog(limit_s: float) -> subprocess.Popen:
    core = max(os.sched_getaffinity(0))
    return subprocess.Popen([sys.executable, "-c", HOG, str(core), str(limit_s)],
                            start_new_session=True)


def failures(report: Path) -> list[str]:
    if not report.exists():
        return ["(no report: pytest did not finish)"]
    out = []
    for case in ET.parse(report).iter("testcase"):
        for child in case:
            if child.tag in ("failure", "error"):  # the id, and what the assertion said
                said = (child.get("message") or "").strip().splitlines()[:1]
                out.append(f"{case.get('classname')}::{case.get('name')}"
                           + (f"\n      {said[0][:300]}" if said else ""))
                break
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=5, help="how many runs (default 5)")
    parser.add_argument("--hog-limit", type=float, default=3 * 3600.0,
                        help="the hog stops by itself after this many s (default 3 h)")
    parser.add_argument("pytest_args", nargs=argparse.REMAINDER,
                        help="after --: arguments for pytest (default: every test)")
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error("--runs must be >= 1")
    extra = [a for a in args.pytest_args if a != "--"]
    results = []
    # SIGTERM (a CI timeout, kill) unwinds like Ctrl-C, so the finally below stops the hog
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    hog = start_hog(args.hog_limit)
    try:
        with tempfile.TemporaryDirectory(prefix="hand-stress-") as tmp:
            for run in range(1, args.runs + 1):
                report = Path(tmp) / f"run{run}.xml"
                began = time.monotonic()
                print(f"test-stress: run {run}/{args.runs} (hog on core "
                      f"{max(os.sched_getaffinity(0))}) ...", flush=True)
                done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p",
                                       "no:cacheprovider", f"--junitxml={report}", *extra],
                                      cwd=ROOT, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL)
                failed = failures(report) if done.returncode else []
                if done.returncode and not failed:
                    failed = [f"(pytest exit {done.returncode})"]
                results.append(failed)
                print(f"test-stress: run {run}: {'green' if not failed else 'FAILED'} in "
                      f"{time.monotonic() - began:.0f} s", flush=True)
                for name in failed:
                    print(f"  {name}", flush=True)
    finally:
        os.killpg(hog.pid, signal.SIGKILL)
        hog.wait()
    green = sum(1 for f in results if not f)
    print(f"test-stress: {green} of {len(results)} runs green")
    return 0 if green == len(results) else 1


if __name__ == "__main__":
    sys.exit(main())
