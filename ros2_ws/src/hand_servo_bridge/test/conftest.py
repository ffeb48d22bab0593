"""An emulated hand behind an emulated gateway on python-can's real virtual bus."""

import dataclasses
import itertools

import can
import pytest

from hand_description import load_hand
from hand_servo_bridge.bridge import BridgeConfig, BridgeCore
from hand_servo_bridge.can_bus import CanServoBus
from hand_servo_bridge.emulator import HandEmulator
from hand_servo_bridge.gateway_emulator import GatewayEmulator
from hand_servo_bridge.servo_map import load_servo_map

HAND = load_hand("pupin")
SERVO_MAP = load_servo_map()
_channels = itertools.count()


class Rig:
    def __init__(self, fd=False, thermal_time_constant=60.0, baud=None, **config):
        self.channel = f"bridge-test-{next(_channels)}"
        servo_map = SERVO_MAP if baud is None else dataclasses.replace(SERVO_MAP, baud=baud)
        self.emulator = HandEmulator(HAND, servo_map, thermal_time_constant=thermal_time_constant)
        self.emulator.start()
        self.gateway = GatewayEmulator(self.emulator, self.open_bus, fd=fd).start()
        self.bus = CanServoBus(servo_map.segments, self.open_bus, fd=fd)
        self.core = BridgeCore(HAND, servo_map, self.bus, BridgeConfig(**config))

    def open_bus(self):
        return can.Bus(interface="virtual", channel=self.channel)

    def run(self, cycles):
        for _ in range(cycles):
            self.core.cycle()

    def close(self):
        self.bus.close()
        self.gateway.stop()
        self.emulator.stop()


@pytest.fixture
def rig():
    made = []

    def make(**kwargs):
        made.append(Rig(**kwargs))
        return made[-1]

    yield make
    for r in made:
        r.close()
