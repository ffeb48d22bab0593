"""Start a node and stop it with SIGINT or SIGTERM, many times: every exit code, and the
native stack of any crash (issue 26: a rare SIGSEGV at shutdown of the recorder and the
sim). Runs each child with faulthandler on, so a crash in C code prints every thread's
Python stack instead of a bare "exit -11".

    python tests/shutdown_repeat.py --runs 50 -- -m hand_sim.sim_node
    python tests/shutdown_repeat.py --runs 50 -- -m hand_bag.recorder_node --ros-args -p ...

Each run waits until the child has printed `--ready` (default: its first log line), then a
random 0-0.5 s, then sends the signal (SIGINT and SIGTERM alternate). Exit 1 if any run
did not exit 0. The children get a DDS domain of their own (ROS_DOMAIN_ID from this
process, default a random one in 100-230) and the loopback profile wherever the node's
own entry point applies it.
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time


def one_run(cmd: list[str], ready: str, delay: float, sig: int, env: dict[str, str],
            cwd: str) -> tuple[int | None, str]:
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env, cwd=cwd, start_new_session=True)
    lines: list[str] = []
    seen = threading.Event()

    def read() -> None:
        for line in proc.stdout:
            lines.append(line)
            if ready in line:
                seen.set()
        seen.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    seen.wait(60)
    time.sleep(delay)
    proc.send_signal(sig)
    try:
        code: int | None = proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        code = None
    reader.join(5)
    return code, "".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--ready", default="[INFO]",
                        help="text in the child's output that says it is up (default [INFO])")
    parser.add_argument("--seed", type=int, default=26)
    parser.add_argument("--python", default=sys.executable, help="interpreter of the child")
    parser.add_argument("child", nargs=argparse.REMAINDER, help="after --: the child's "
                        "arguments to python (e.g. -m hand_sim.sim_node)")
    args = parser.parse_args(argv)
    child = [a for a in args.child if a != "--"] if args.child[:1] == ["--"] else args.child
    if not child:
        parser.error("give the child after --, e.g. -- -m hand_sim.sim_node")
    rng = random.Random(args.seed)
    env = dict(os.environ, PYTHONFAULTHANDLER="1", PYTHONUNBUFFERED="1")
    env.setdefault("ROS_DOMAIN_ID", str(rng.randint(100, 230)))
    codes: list[int | None] = []
    with tempfile.TemporaryDirectory(prefix="shutdown-repeat-") as cwd:
        for run in range(1, args.runs + 1):
            sig = signal.SIGINT if run % 2 else signal.SIGTERM
            here = os.path.join(cwd, f"run{run}")  # a folder each: a recorder's bag name
            os.mkdir(here)                          # has only a 1 s resolution
            code, output = one_run([args.python, *child], args.ready, rng.uniform(0, 0.5), sig,
                                   env, here)
            codes.append(code)
            crashed = code != 0 or "Fatal Python error" in output
            print(f"run {run}/{args.runs}: {signal.Signals(sig).name} -> exit {code}"
                  f"{'  <-- ' + ('crash' if code and code < 0 else 'not clean') if crashed else ''}",
                  flush=True)
            if crashed:
                print("    " + output[-4000:].replace("\n", "\n    "), flush=True)
    bad = [c for c in codes if c != 0]
    counts = {c: codes.count(c) for c in sorted(set(codes), key=str)}
    print(f"shutdown-repeat: {len(codes) - len(bad)}/{len(codes)} clean exits; exit codes "
          f"{counts}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
