"""An emulated hand behind an emulated gateway on python-can's real virtual bus."""

import dataclasses
import itertools

import can
import pytest

from hand_description import load_hand
from hand_servo_bridge.bridge import BridgeConfig, BridgeCore
from hand_servo_bridge.can_bus import CanServoBus
from hand_servo_bridge.servo_map import load_servo_map
from hand_servo_emulator.emulator import HandEmulator
from hand_servo_emulator.gateway_emulator import GatewayEmulator

HAND = load_hand("pupin")
SERVO_MAP = load_servo_map()
_channels = itertools.count()


class EmulatedHardware:
    """The emulator (servos and MuJoCo hand) and its gateway, on a virtual CAN channel of
    their own (`channel`): what a bridge core or node in this process connects to."""

    def __init__(self, servo_map=SERVO_MAP, fd=False, thermal_time_constant=60.0):
        self.channel = f"bridge-test-{next(_channels)}"
        self.emulator = HandEmulator(HAND, servo_map, thermal_time_constant=thermal_time_constant)
        self.emulator.start()
        self.gateway = GatewayEmulator(self.emulator, self.open_bus, fd=fd).start()

    def open_bus(self):
        return can.Bus(interface="virtual", channel=self.channel)

    def close(self):
        self.gateway.stop()
        self.emulator.stop()


class Rig(EmulatedHardware):
    """The hardware and a bridge core (no node) connected to it."""

    def __init__(self, fd=False, thermal_time_constant=60.0, baud=None, **config):
        servo_map = SERVO_MAP if baud is None else dataclasses.replace(SERVO_MAP, baud=baud)
        super().__init__(servo_map, fd, thermal_time_constant)
        self.bus = CanServoBus(servo_map.segments, self.open_bus, fd=fd)
        self.core = BridgeCore(HAND, servo_map, self.bus, BridgeConfig(**config))

    def run(self, cycles):
        for _ in range(cycles):
            self.core.cycle()

    def close(self):
        self.bus.close()
        super().close()


@pytest.fixture
def rig():
    made = []

    def make(**kwargs):
        made.append(Rig(**kwargs))
        return made[-1]

    yield make
    for r in made:
        r.close()


@pytest.fixture
def virtual_hardware():
    """Emulated hardware for a node in this process (can_interface virtual, its channel)."""
    made = EmulatedHardware()
    yield made
    made.close()
