"""The emulated servos on their own: firmware rules, timing, heat and torque limit."""

import numpy as np
import pytest

from hand_description import load_hand
from hand_servo_bridge import protocol as p
from hand_servo_bridge.servo_map import load_servo_map
from hand_servo_emulator.emulator import HandEmulator, Segment

HAND = load_hand("pupin")
MAP = load_servo_map()


@pytest.fixture
def emu():
    return HandEmulator(HAND, MAP, thermal_time_constant=1.0, real_time=False)


def servo_on(emu, name):
    s = emu.servo(name)
    return s, Segment(emu, s.mount.segment)


def send(segment, packet):
    raw, line = segment.execute(packet)
    return raw, line


def test_status_read_takes_its_wire_time_at_the_baud_rate(emu):
    s, seg = servo_on(emu, "index_mcp_servo")
    raw, line = send(seg, p.read_packet(s.servo_id))
    assert len(raw) == 26
    # 8-byte request + 100 us return delay + 26-byte reply, 10 bits a byte at 115200
    assert line == pytest.approx((8 + 26) * 10 / 115200 + 100e-6)
    assert p.decode_reply(raw).servo_id == s.servo_id


def test_unknown_id_and_bad_checksum_get_no_reply(emu):
    _, seg = servo_on(emu, "index_mcp_servo")
    raw, _ = send(seg, p.read_packet(99))
    assert raw is None
    bad = bytearray(p.read_packet(6))
    bad[-1] ^= 1
    assert send(seg, bytes(bad))[0] is None


def test_heat_rises_with_load_and_cuts_torque_past_the_limit(emu):
    s, seg = servo_on(emu, "index_mcp_servo")
    idle, _ = servo_on(emu, "middle_mcp_servo")
    for servo in (s, idle):
        send(Segment(emu, servo.mount.segment), p.short_packet(servo.servo_id, 0x24, b"\x01"))
    goal = s.mount.to_servo(4.5)  # far into the tendon: high tension, high current
    send(seg, p.short_packet(s.servo_id, 0x1E, p.encode_field("goal_position", goal)))
    emu.advance(2.0)
    assert s.temperature > idle.temperature + 1.0
    assert emu.truth()["tensions"][HAND.tendon_names.index("index_mcp_tendon")] > 20
    emu.overheat("index_mcp_servo", 100.0)
    emu.advance(0.01)
    assert s.torque_mode == p.TorqueMode.OFF
    reply = p.decode_reply(send(seg, p.read_packet(s.servo_id))[0])
    assert reply.temperature_error


def test_max_torque_limits_the_tension(emu):
    tendon = HAND.tendon_names.index("index_mcp_tendon")
    s, seg = servo_on(emu, "index_mcp_servo")
    send(seg, p.short_packet(s.servo_id, 0x23, bytes([20])))  # 20 %
    send(seg, p.short_packet(s.servo_id, 0x24, b"\x01"))
    send(seg, p.short_packet(s.servo_id, 0x1E, p.encode_field("goal_position",
                                                            s.mount.to_servo(4.9))))
    emu.advance(3.0)
    limit = 0.2 * HAND.servo_torque / HAND.drum_radius  # 17.8 N
    # stalled at the limit; the capstan friction of the tendon holds some of it
    assert 0.5 * limit < emu.truth()["tensions"][tendon] <= 1.05 * limit


def test_id_write_needs_torque_off_and_reboot_restores_flash(emu):
    s, seg = servo_on(emu, "thumb_abd_servo")
    ack = p.ReplyRequest.ACK
    assert send(seg, p.short_packet(s.servo_id, 0x24, b"\x01", reply=ack))[0] == bytes([p.ACK])
    assert send(seg, p.short_packet(s.servo_id, 0x04, b"\x50", reply=ack))[0] == bytes([p.NACK])
    send(seg, p.short_packet(s.servo_id, 0x24, b"\x00"))
    send(seg, p.short_packet(s.servo_id, 0x07, b"\x04"))  # return delay 4: not flashed
    assert send(seg, p.reboot_packet(s.servo_id))[0] is None
    assert s.memory[0x07] == 0
    send(seg, p.short_packet(s.servo_id, 0x07, b"\x04"))
    raw, line = send(seg, p.flash_write_packet(s.servo_id))
    assert line > 1.0  # about a second of flash writing
    send(seg, p.reboot_packet(s.servo_id))
    assert s.memory[0x07] == 4


def test_long_packet_moves_every_named_servo(emu):
    seg = Segment(emu, 1)  # the index finger
    ids = sorted(seg.servos)
    send(seg, p.long_packet(0x24, [(i, b"\x01") for i in ids]))
    goals = {i: seg.servos[i].mount.to_servo(0.5) for i in ids}
    send(seg, p.long_packet(0x1E, [(i, p.encode_field("goal_position", g))
                                   for i, g in goals.items()]))
    emu.advance(1.5)
    drums = emu.truth()["drums"]
    for i in ids:
        assert drums[seg.servos[i].index] == pytest.approx(0.5, abs=0.05)
    assert all(np.isfinite(drums))


def _segment_line(baud):
    import dataclasses

    from hand_servo_emulator.gateway_emulator import SegmentLine

    emu = HandEmulator(HAND, dataclasses.replace(MAP, baud=baud), real_time=False)
    reads = [p.read_packet(emu.servos[i].servo_id) for i in emu.map.on_segment(0)]
    # per servo: 8-byte request, 100 us return delay, 26-byte reply, 10 bits a byte
    return SegmentLine(Segment(emu, 0)), reads, len(reads) * ((8 + 26) * 10 / baud + 100e-6)


def test_gateway_line_keeps_its_own_clock():
    """A batch queued behind another starts the moment the line frees, however late the
    emulator's thread gets to it: Python's delays postpone an answer, never the line."""
    from hand_servo_bridge import gateway_frames as gf

    line, reads, one = _segment_line(460800)
    line.add(0.0, gf.encode_request(1, reads))
    line.add(0.0, gf.encode_request(2, reads))
    assert line.run(0.0) == []                    # batch 1 goes on the line
    assert line.due() == pytest.approx(one)
    assert line.run(0.99 * one) == []             # its replies are not all in yet
    late = one + 0.003                            # the thread came 3 ms late
    (answer, urgent), = line.run(late)            # batch 2 started at `one`, not at `late`
    seq, records = gf.decode_response(answer)
    assert seq == 1 and not urgent and [len(r.raw) for r in records] == [26] * len(reads)
    assert line.due() == pytest.approx(2 * one)
    (answer, _), = line.run(2 * one)
    seq, records = gf.decode_response(answer)
    assert seq == 2 and all(r.status == gf.RecordStatus.REPLY for r in records)
    assert line.run(3 * one) == [] and line.due() == float("inf")  # nothing left


def test_a_late_gateway_delays_answers_not_the_servos():
    """`late`: each answer leaves late, but the line (and so every servo) keeps its time."""
    from hand_servo_bridge import gateway_frames as gf

    line, reads, one = _segment_line(460800)
    line.segment.emulator.faults.answer_delay = 0.3
    for seq in (1, 2, 3):
        line.add(0.0, gf.encode_request(seq, reads))
    before = sum(s.packets for s in line.segment.emulator.servos)
    assert line.run(3 * one) == []                # all three ran on the line by now
    assert sum(s.packets for s in line.segment.emulator.servos) - before == 3 * len(reads)
    assert [gf.decode_response(a)[0] for a, _ in line.run(0.3 + 3 * one)] == [1, 2, 3]


def test_urgent_request_drops_the_queue_and_goes_next():
    """The estop path: what waits is dropped (never answered), the batch on the line ends,
    then the urgent one runs; a full queue drops what comes."""
    from hand_servo_bridge import gateway_frames as gf

    line, reads, one = _segment_line(460800)
    for seq in range(1, 6):                       # one on the line, four waiting
        line.add(0.0, gf.encode_request(seq, reads))
    line.run(0.0)
    line.add(0.0, gf.encode_request(6, reads))    # the queue is full: dropped
    assert line.dropped == 1 and len(line.queue) == 4
    line.add(0.5 * one, gf.encode_request(7, reads), urgent=True)
    assert line.dropped == 5 and len(line.queue) == 1
    answers = line.run(one) + line.run(2 * one)
    assert [(gf.decode_response(a)[0], u) for a, u in answers] == [(1, False), (7, True)]
    assert line.run(10 * one) == []
