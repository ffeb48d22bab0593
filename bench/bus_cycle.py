"""Full-hand servo-bus update rate: achieved by the bridge vs what the RS-485 lines allow.

One full-hand update = every servo's goal written (one long packet per segment) and every
servo's status (memory 42-59) read. The allowed rate is computed from first principles:
per segment, the long packet's bytes plus, per servo, the 8-byte request, the return
delay and the 26-byte reply, at 10 bits a byte; segments run in parallel, so the slowest
segment sets the rate. The achieved rate is measured on the bridge core (this process)
driving the emulator (`emulator_node`, another process: gateway, servos at the baud
rate's timing, MuJoCo hand) through python-can's socketcand interface on 127.0.0.1; with
--in-process, emulator and bridge share this process over python-can's virtual bus
(optionally CAN-FD). The bridge runs as its node does, with its default pipeline (how
many batches it keeps queued at the gateway, chosen from the line time). Each baud rate
runs --trials times; the verdict is on the median. The goal (issue 13) is ratio >= 0.8.

Also printed, for the record: what a classic 1 Mbit/s CAN bus would allow for the same
ISO-TP traffic (all segments share one CAN bus), which the virtual bus does not model.

    python bench/bus_cycle.py [--trials 3] [--seconds 4] [--bauds 115200 460800]
                              [--in-process [--fd]]
"""

import os

from hand_runtime.loopback import apply_loopback_default

os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
# The emulator process's DDS stays on loopback (its node applies the workspace's Fast DDS
# profile too; set here so the whole run is covered, unless the user chose a profile).
apply_loopback_default()
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

import argparse
import dataclasses
import math
import socket
import sys
import tempfile
import time
from pathlib import Path

import can
import numpy as np
import yaml

from hand_description import load_hand
from hand_servo_bridge import protocol as p
from hand_servo_bridge.bridge import BridgeCore
from hand_servo_bridge.bus import full_update_line_time_s
from hand_servo_bridge.can_bus import CanServoBus
from hand_servo_bridge.servo_map import default_servo_map_path, load_servo_map
from hand_servo_emulator.emulator import HandEmulator
from hand_servo_emulator.gateway_emulator import GatewayEmulator
from hand_runtime.testing import NodeProcess

STATUS = p.REPLY_SECTIONS[p.ReplyRequest.MEMORY_42_59][1]


def allowed_rate(servo_map):
    return 1.0 / full_update_line_time_s(servo_map)


def can_classic_rate(servo_map, bitrate=1_000_000):
    """ISO-TP frames per cycle on one shared classic CAN bus; ~ (47 + 8*8) * 1.2 bits a
    frame (11-bit ID, 8 data bytes, bit stuffing)."""
    frames = 0
    for segment in servo_map.segments:
        n = len(servo_map.on_segment(segment))
        request = 1 + p.FIXED_BYTES + n * 3 + n * p.FIXED_BYTES
        response = 1 + n * (2 + p.FIXED_BYTES + STATUS)
        for size in (request, response):
            frames += 1 + math.ceil(max(size - 6, 0) / 7) + 1  # FF/SF + CFs + one FC
    return bitrate / (frames * 111 * 1.2)


def run_core(core, hand, seconds):
    """(full-hand updates a second, CPU s a cycle, pipeline depth) over `seconds`."""
    n = len(hand.servo_names)
    targets = np.zeros(n)
    targets[:20] = 0.3
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:  # enable (goal = present, torque on), goals flowing
        core.command(np.arange(n), targets)
        core.cycle()
        if all(s.torque == p.TorqueMode.ON and s.read_cycle > s.enabled_cycle + core.pipeline
               for s in core.states):
            break
    else:
        raise SystemExit("the bridge did not get every servo enabled and read within 10 s")
    full = cycles = 0
    start, cpu = time.perf_counter(), time.process_time()
    while time.perf_counter() - start < seconds:
        core.command(np.arange(n), targets)
        core.cycle()
        cycles += 1
        full += all(s.read_at > 0 and s.consecutive_failures == 0 for s in core.states)
    elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
    return full / elapsed, cpu / max(cycles, 1), core.pipeline


def measure_in_process(hand, servo_map, seconds, fd):
    channel = f"bench-{time.monotonic_ns()}"

    def open_bus():
        return can.Bus(interface="virtual", channel=channel)

    emulator = HandEmulator(hand, servo_map)
    emulator.start()
    gateway = GatewayEmulator(emulator, open_bus, fd=fd).start()
    bus = CanServoBus(servo_map.segments, open_bus, fd=fd)
    try:
        return run_core(BridgeCore(hand, servo_map, bus), hand, seconds)
    finally:
        bus.close()
        gateway.stop()
        emulator.stop()


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def measure_two_processes(hand, servo_map, seconds):
    data = yaml.safe_load(default_servo_map_path().read_text())
    data["baud"] = servo_map.baud
    folder = Path(tempfile.mkdtemp(prefix="bus_cycle_"))
    map_file = folder / "servo_map.yaml"
    map_file.write_text(yaml.safe_dump(data))
    port = free_port()
    emulator = NodeProcess([sys.executable, "-m", "hand_servo_emulator.emulator_node",
                            "--ros-args", "-p", "serve:=socketcand", "-p", f"port:={port}",
                            "-p", f"servo_map:={map_file}"])
    with emulator:
        deadline = time.monotonic() + 60
        while "emulating" not in emulator.output:
            if time.monotonic() > deadline:
                raise SystemExit(f"emulator did not start:\n{emulator.output}")
            time.sleep(0.1)
        bus = CanServoBus.from_config(servo_map.segments, "socketcand", "can0", options=dict(
            host="127.0.0.1", port=port, tcp_tune=True))
        try:
            return run_core(BridgeCore(hand, servo_map, bus), hand, seconds)
        finally:
            bus.close()


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=4.0, help="per trial")
    parser.add_argument("--trials", type=int, default=3,
                        help="runs per baud rate; the verdict is on their median (a shared "
                             "machine's speed drifts from run to run)")
    parser.add_argument("--bauds", type=int, nargs="+", default=[115200, 460800])
    parser.add_argument("--in-process", action="store_true",
                        help="emulator in this process, python-can virtual bus")
    parser.add_argument("--fd", action="store_true",
                        help="with --in-process: CAN-FD frames (64 bytes)")
    args = parser.parse_args()
    if args.trials < 1 or args.seconds <= 0:
        parser.error("--trials must be >= 1 and --seconds > 0")
    futaba = set(p.BAUD_RATES) | {460800, 1000000}
    if not set(args.bauds) <= futaba:
        parser.error(f"--bauds must be Futaba rates: {sorted(futaba)}")
    if args.fd and not args.in_process:
        parser.error("--fd needs --in-process: socketcand carries classic CAN only")
    hand = load_hand("pupin")
    base = load_servo_map()
    link = ("python-can virtual bus, one process" if args.in_process else
            "python-can socketcand on 127.0.0.1, emulator in another process")
    print(f"{len(base.servos)} servos on {len(base.segments)} segments, return delay index "
          f"{base.return_delay_index}, {'CAN-FD' if args.fd else 'classic CAN'} ISO-TP, {link}; "
          f"{args.trials} trial(s) of {args.seconds:g} s per baud rate", flush=True)
    failed = False
    for baud in args.bauds:
        servo_map = dataclasses.replace(base, baud=baud)
        limit = allowed_rate(servo_map)
        ratios = []
        for trial in range(args.trials):
            achieved, cpu, depth = (
                measure_in_process(hand, servo_map, args.seconds, args.fd) if args.in_process
                else measure_two_processes(hand, servo_map, args.seconds))
            ratios.append(achieved / limit)
            print(f"  baud {baud:>7} trial {trial + 1}: {achieved:6.1f} Hz full-hand updates, "
                  f"ratio {ratios[-1]:.2f}; bridge CPU {cpu * 1e3:.1f} ms a cycle, "
                  f"{depth} batch(es) queued ahead", flush=True)
        ratio = float(np.median(ratios))
        failed |= ratio < 0.8
        print(f"baud {baud:>7}: RS-485 allows {limit:6.1f} Hz; achieved {ratio * limit:6.1f} Hz "
              f"(median of {len(ratios)}), ratio {ratio:.2f} (goal >= 0.80, trials "
              f"{min(ratios):.2f}-{max(ratios):.2f}) {'OK' if ratio >= 0.8 else 'BELOW GOAL'}",
              flush=True)
    print(f"for the record: one classic 1 Mbit/s CAN bus carries about "
          f"{can_classic_rate(base):.0f} full-hand cycles/s of this ISO-TP traffic")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
