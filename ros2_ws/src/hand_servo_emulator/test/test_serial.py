"""The serial (RS-485) transport against the emulated lines on pseudo-terminals."""

import time

import numpy as np

from hand_description import load_hand
from hand_servo_bridge import protocol as p
from hand_servo_bridge.bridge import BridgeCore, Level
from hand_servo_bridge.bus import Outcome
from hand_servo_bridge.serial_bus import SerialServoBus
from hand_servo_bridge.servo_map import load_servo_map
from hand_servo_emulator.emulator import HandEmulator
from hand_servo_emulator.serial_emulator import SerialLineEmulator

HAND = load_hand("pupin")
MAP = load_servo_map()


def answered(bus, batches):
    """bus.transact, asked again (a few times) while it times out: a reply deadline missed
    by a host too busy to read in time is not a misread, which is what is checked."""
    for _ in range(5):
        got = bus.transact(batches, 0.1)
        if all(r.outcome != Outcome.TIMEOUT for results in got.values() for r in results):
            break
    return got


def cycle_until(core, predicate, cycles):
    """Bus cycles until predicate() holds (True) or `cycles` have run (False)."""
    for _ in range(cycles):
        core.cycle()
        if predicate():
            return True
    return False


def test_serial_lines_with_echo_noise_and_unplug(tmp_path):
    """RS-485 ptys: replies read through echo and noise; an unplug reported and reopened, no restart."""
    # Counted in bus cycles: the estimates on the truth once the finger moved, and after the
    # replug every servo read again, none in error.
    folder = tmp_path
    emulator = HandEmulator(HAND, MAP)
    emulator.start()
    lines = [SerialLineEmulator(emulator, s, folder / f"seg{s}").start() for s in MAP.segments]
    bus = SerialServoBus({s: str(folder / f"seg{s}") for s in MAP.segments}, MAP.baud)
    core = BridgeCore(HAND, MAP, bus)
    try:
        # A TTL line echoes the host's own bytes and adds noise: still read right.
        emulator.faults.echo = emulator.faults.noise = True
        got = answered(bus, {1: [p.read_packet(5, p.ReplyRequest.MEMORY_42_59)]})
        assert [r.outcome for r in got[1]] == [Outcome.OK]
        # (noise before a one-byte ACK could itself read as 07h/08h: echo only here)
        emulator.faults.noise = False
        got = answered(bus, {1: [p.short_packet(5, 0x23, b"\x64", reply=p.ReplyRequest.ACK)]})
        assert [r.outcome for r in got[1]] == [Outcome.OK]
        assert isinstance(got[1][0].reply, p.Acknowledge) and got[1][0].reply.ok
        emulator.faults.clear()
        assert cycle_until(core, lambda: set(emulator.torque_modes().values())
                           == {p.TorqueMode.ON}, 10)
        target = np.zeros(23)
        target[:20] = 0.3
        target[HAND.servo_names.index("index_mcp_servo")] = 0.9
        mcp = HAND.joint_names.index("index_mcp")

        def on_truth():
            core.command(np.arange(23), target)
            truth = emulator.truth()["joints"]
            return truth[mcp] > 1.0 and np.abs(core.q - truth).max() < 0.05  # ~1.13 settled

        assert cycle_until(core, on_truth, 2000), np.abs(core.q - emulator.truth()["joints"])
        # Unplug every adapter: the bus is reported down, then reopened without restart.
        for line in lines:
            line.port.unplug()
        assert cycle_until(core, lambda: core.bus_state == "down", 5)
        assert core.servo_level(0, time.monotonic())[0] == Level.ERROR
        for line in lines:
            line.port.plug()
        # reopened every reopen_period_s of wall time: a wait on the condition
        end = time.monotonic() + 30.0
        while time.monotonic() < end and core.bus_state != "open":
            core.cycle()
            time.sleep(0.01)
        assert core.bus_state == "open" and core.bus_reopens == 1
        reopened = core.cycles
        assert cycle_until(core, lambda: all(s.read_cycle >= reopened for s in core.states)
                           and not any(core.servo_level(i, time.monotonic())[0] == Level.ERROR
                                       for i in range(23)), 50), \
            [core.servo_level(i, time.monotonic()) for i in range(23)]
    finally:
        bus.close()
        for line in lines:
            line.stop()
        emulator.stop()
