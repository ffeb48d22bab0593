"""The serial (RS-485) transport against the emulated lines on pseudo-terminals."""

import time

import numpy as np

from hand_description import load_hand
from hand_servo_bridge import protocol as p
from hand_servo_bridge.bridge import BridgeCore, Level
from hand_servo_bridge.bus import Outcome
from hand_servo_bridge.emulator import HandEmulator
from hand_servo_bridge.serial_bus import SerialServoBus
from hand_servo_bridge.serial_emulator import SerialLineEmulator
from hand_servo_bridge.servo_map import load_servo_map

HAND = load_hand("pupin")
MAP = load_servo_map()


def test_serial_lines_with_echo_noise_and_unplug(tmp_path):
    folder = tmp_path
    emulator = HandEmulator(HAND, MAP)
    emulator.start()
    lines = [SerialLineEmulator(emulator, s, folder / f"seg{s}").start() for s in MAP.segments]
    bus = SerialServoBus({s: str(folder / f"seg{s}") for s in MAP.segments}, MAP.baud)
    core = BridgeCore(HAND, MAP, bus)
    try:
        # A TTL line echoes the host's own bytes and adds noise: still read right.
        emulator.faults.echo = emulator.faults.noise = True
        got = bus.transact({1: [p.read_packet(5, p.ReplyRequest.MEMORY_42_59)]}, 0.1)
        assert [r.outcome for r in got[1]] == [Outcome.OK]
        # (noise before a one-byte ACK could itself read as 07h/08h: echo only here)
        emulator.faults.noise = False
        got = bus.transact({1: [p.short_packet(5, 0x23, b"\x64", reply=p.ReplyRequest.ACK)]}, 0.1)
        assert [r.outcome for r in got[1]] == [Outcome.OK]
        assert isinstance(got[1][0].reply, p.Acknowledge) and got[1][0].reply.ok
        emulator.faults.clear()
        for _ in range(5):
            core.cycle()
        assert set(emulator.torque_modes().values()) == {p.TorqueMode.ON}
        target = np.zeros(23)
        target[:20] = 0.3
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            core.command(np.arange(23), target)
            core.cycle()
        assert np.abs(core.q - emulator.truth()["joints"]).max() < 0.05
        # Unplug every adapter: the bus is reported down, then reopened without restart.
        for line in lines:
            line.port.unplug()
        core.cycle()
        assert core.bus_state == "down"
        assert core.servo_level(0, time.monotonic())[0] == Level.ERROR
        for line in lines:
            line.port.plug()
        end = time.monotonic() + 5.0
        while time.monotonic() < end and not (core.bus_state == "open" and core.cycles > 10):
            core.cycle()
            time.sleep(0.01)
        assert core.bus_state == "open" and core.bus_reopens == 1
        for _ in range(5):
            core.cycle()
        assert core.servo_level(0, time.monotonic())[0] == Level.OK
    finally:
        bus.close()
        for line in lines:
            line.stop()
        emulator.stop()
