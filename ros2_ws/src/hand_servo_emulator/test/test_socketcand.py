"""The bridge over python-can's real socketcand client to our socketcand server (TCP on
127.0.0.1), the gateway and the emulated hand behind it: the frames of one ISO-TP pass
go out in one TCP write each way, and every servo still answers every cycle."""

import time

import can
import numpy as np

from hand_description import load_hand
from hand_servo_bridge.bridge import BridgeCore
from hand_servo_bridge.can_bus import CanServoBus
from hand_servo_bridge.can_link import frame_writer
from hand_servo_bridge.servo_map import load_servo_map
from hand_servo_emulator.emulator import HandEmulator
from hand_servo_emulator.gateway_emulator import GatewayEmulator
from hand_servo_emulator.socketcand_server import SocketcandServer

HAND = load_hand("pupin")
SERVO_MAP = load_servo_map()


def _wait(predicate, seconds):
    end = time.monotonic() + seconds
    while not predicate() and time.monotonic() < end:
        time.sleep(0.01)
    return predicate()


def test_batched_frames_arrive_whole_and_in_order_both_ways():
    server = SocketcandServer()
    client = can.Bus(interface="socketcand", channel="can0", host="127.0.0.1", port=server.port)
    try:
        assert _wait(lambda: server.client is not None, 5)
        gateway_side = server.bus()
        frames = [can.Message(arbitration_id=0x600 + k, data=bytes(range(k, k + 8)),
                              is_extended_id=False) for k in range(5)]
        frames.append(can.Message(arbitration_id=0x1ABCDE, data=b"\x01\x02", is_extended_id=True))
        frame_writer(client)(frames, 0.2)  # client -> server, one write
        got = [gateway_side.recv(1.0) for _ in frames]
        frame_writer(gateway_side)(frames, 0.2)  # server -> client, one write
        back = [client.recv(1.0) for _ in frames]
        for sent, a, b in zip(frames, got, back):
            for m in (a, b):
                assert m is not None
                assert (m.arbitration_id, bytes(m.data), m.is_extended_id) == \
                    (sent.arbitration_id, bytes(sent.data), sent.is_extended_id)
    finally:
        client.shutdown()
        server.close()


def test_bridge_over_socketcand_reads_every_servo_with_few_writes():
    emulator = HandEmulator(HAND, SERVO_MAP)
    emulator.start()
    server = SocketcandServer()
    gateway = GatewayEmulator(emulator, server.bus).start()
    bus = CanServoBus.from_config(SERVO_MAP.segments, "socketcand", "can0",
                                  options=dict(host="127.0.0.1", port=server.port))
    try:
        core = BridgeCore(HAND, SERVO_MAP, bus)
        assert _wait(lambda: server.client is not None, 5)
        for _ in range(60):
            core.cycle()
            if all(s.read_at > 0 for s in core.states):
                break
        assert all(s.read_at > 0 for s in core.states), [s.read_at for s in core.states]
        link = bus.link
        writes, frames = link.writes, link.frames_out
        for _ in range(10):
            core.cycle()
        assert all(s.consecutive_failures == 0 for s in core.states)
        # Per cycle ~50 request and flow-control frames from the bridge; batched, a few
        # writes (one write a frame would make writes == frames).
        assert link.frames_out - frames > 3 * (link.writes - writes) > 0
        # Estimates stamped with when the servos were read: before the estimate was made.
        assert np.isfinite(core.sampled_at) and core.sampled_at <= time.monotonic()
    finally:
        bus.close()
        gateway.stop()
        emulator.stop()
        server.close()
