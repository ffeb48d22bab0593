"""The codec against the manual's worked examples, the memory map's signs, and properties."""

import math

import pytest
from hypothesis import given, settings, strategies as st

from hand_servo_bridge import protocol as p


def hexbytes(text: str) -> bytes:
    return bytes.fromhex(text)


# -- Futaba's worked examples (RS301CR manual; checksums recomputed by hand) --------------
def test_short_packet_move_to_zero_matches_manual():
    assert p.short_packet(1, 0x1E, b"\x00\x00") == hexbytes("FA AF 01 00 1E 02 01 00 00 1C")


def test_long_packet_matches_manual():
    # servos 1 and 2 to 10.0 deg, servo 5 to 50.0 deg
    packet = p.long_packet(0x1E, {1: (100).to_bytes(2, "little"), 2: (100).to_bytes(2, "little"),
                                  5: (500).to_bytes(2, "little")})
    assert packet == hexbytes("FA AF 00 00 1E 03 03 01 64 00 02 64 00 05 F4 01 ED")


def test_flash_write_and_reboot_match_manual():
    assert p.flash_write_packet(1) == hexbytes("FA AF 01 40 FF 00 00 BE")
    assert p.reboot_packet(1) == hexbytes("FA AF 01 20 FF 00 00 DE")


def test_range_read_matches_manual():
    packet = p.read_packet(1, p.ReplyRequest.RANGE, address=0x2A, length=2)
    assert packet == hexbytes("FA AF 01 0F 2A 02 00 26")
    cmd = p.decode_command(packet)
    assert cmd.expected_reply() == (0x2A, 2)


def test_write_and_read_share_a_packet_matches_manual():
    # torque on, reply with memory 42-59
    packet = p.short_packet(1, 0x24, b"\x01", reply=p.ReplyRequest.MEMORY_42_59)
    assert packet == hexbytes("FA AF 01 09 24 01 01 01 2D")
    assert p.decode_command(packet).expected_reply() == (42, 18)


@pytest.mark.parametrize("request_flag, section", [
    (p.ReplyRequest.MEMORY_0_29, (0, 30)), (p.ReplyRequest.MEMORY_30_59, (30, 30)),
    (p.ReplyRequest.MEMORY_20_29, (20, 10)), (p.ReplyRequest.MEMORY_42_59, (42, 18)),
    (p.ReplyRequest.MEMORY_30_41, (30, 12))])
def test_every_reply_section(request_flag, section):
    cmd = p.decode_command(p.read_packet(7, request_flag))
    assert cmd.wants_reply() and cmd.expected_reply() == section
    reply = p.Reply(7, 0, section[0], bytes(range(section[1])))
    raw = reply.encode()
    assert len(raw) == 8 + section[1]
    assert p.matches(cmd, p.decode_reply(raw))
    assert not p.matches(cmd, p.Reply(8, 0, section[0], bytes(section[1])))  # other servo


def test_status_reply_is_26_bytes():
    assert len(p.Reply(1, 0, 42, bytes(18)).encode()) == 26


def test_ack_and_nack():
    cmd = p.decode_command(p.short_packet(3, 0x24, b"\x01", reply=p.ReplyRequest.ACK))
    parser = p.StreamParser(expect_ack=True)
    got = parser.feed(bytes([p.ACK, p.NACK]))
    assert got == [p.Acknowledge(True), p.Acknowledge(False)]
    assert p.matches(cmd, got[0])
    # Without an ACK expected, a stray 07h is noise.
    assert p.StreamParser().feed(bytes([p.ACK])) == []


def test_broadcast_and_long_packets_get_no_reply():
    assert not p.decode_command(p.short_packet(255, 0x24, b"\x00", reply=1)).wants_reply()
    assert not p.decode_command(p.long_packet(0x24, {1: b"\x00", 2: b"\x00"})).wants_reply()


def test_reply_flags():
    r = p.Reply(1, 0x80 | 0x20 | 0x02, 42, bytes(18))
    assert r.temperature_error and r.temperature_alarm and r.packet_error
    assert not p.Reply(1, 0, 42, bytes(18)).temperature_error


def test_bad_arguments_are_clear_errors():
    with pytest.raises(p.ProtocolError, match="servo ID"):
        p.short_packet(0, 0x1E, b"\x00\x00")
    with pytest.raises(p.ProtocolError, match="servo ID"):
        p.read_packet(255)
    with pytest.raises(p.ProtocolError, match="same data length"):
        p.long_packet(0x1E, {1: b"\x00", 2: b"\x00\x00"})
    with pytest.raises(p.ProtocolError, match="outside memory"):
        p.read_packet(1, p.ReplyRequest.RANGE, address=50, length=20)
    with pytest.raises(p.ProtocolError, match="checksum"):
        p.decode_reply(hexbytes("FD DF 01 00 2A 02 01 00 00 00"))


# -- memory map: units and the one sign convention -----------------------------------------
def test_goal_position_sign_is_rep103():
    # Futaba +10.0 deg is clockwise seen from the label side; REP 103 (counter-clockwise
    # positive about the axis out of the label side) calls that -10 deg.
    raw = p.encode_field("goal_position", math.radians(-10.0))
    assert raw == (100).to_bytes(2, "little")
    assert p.decode_field("goal_position", b"\x9c\xff") == pytest.approx(math.radians(10.0))


def test_status_section_decodes_to_si():
    data = bytearray(18)
    data[0:2] = (-900).to_bytes(2, "little", signed=True)  # present position -90.0 deg (CCW)
    data[4:6] = (30).to_bytes(2, "little", signed=True)    # 30 deg/s clockwise
    data[6:8] = (450).to_bytes(2, "little")                # 450 mA
    data[8:10] = (41).to_bytes(2, "little")                # 41 degC
    data[10:12] = (740).to_bytes(2, "little")              # 7.40 V
    values = p.Reply(1, 0, 42, bytes(data)).values()
    assert values["present_position"] == pytest.approx(math.pi / 2)
    assert values["present_speed"] == pytest.approx(-math.radians(30))
    assert values["present_current"] == pytest.approx(0.45)
    assert values["present_temperature"] == 41
    assert values["present_voltage"] == pytest.approx(7.40)


def test_baud_and_return_delay_tables():
    assert p.BAUD_RATES[7] == 115200
    assert p.return_delay_s(0) == pytest.approx(100e-6)
    assert p.return_delay_s(4) == pytest.approx(300e-6)


# -- streaming ----------------------------------------------------------------------------
def test_stream_with_noise_echo_and_partial_reads():
    request = p.read_packet(5, p.ReplyRequest.MEMORY_42_59)
    reply = p.Reply(5, 0x20, 42, bytes(range(18))).encode()
    fake_header = b"\xFD\xDF\x05\x00\x2A\x30\x01"  # a reply header inside noise, Length 48
    stream = b"\x00\x13\xFD" + request + fake_header + reply + b"\xFA"
    parser = p.StreamParser()
    found = []
    for i in range(0, len(stream), 3):  # three bytes a read
        found += parser.feed(stream[i:i + 3])
    found += parser.give_up_partial()  # the fake header waits for 48 bytes that never come
    assert p.decode_command(request) in found  # the echo, for the host to drop
    assert p.decode_reply(reply) in found
    assert parser.bad_packets >= 1


def test_host_parser_ignores_commands_when_told():
    parser = p.StreamParser(commands=False)
    reply = p.Reply(2, 0, 42, bytes(18)).encode()
    assert parser.feed(p.long_packet(0x1E, {1: b"\x00\x00"}) + reply) == [p.decode_reply(reply)]


# -- properties ---------------------------------------------------------------------------
ids = st.integers(1, 127)
addresses = st.integers(0, 59)


@st.composite
def commands(draw):
    kind = draw(st.sampled_from(["short", "long", "read", "range", "flash"]))
    if kind == "short":
        return p.short_packet(draw(ids), draw(addresses), draw(st.binary(min_size=1, max_size=30)),
                              reply=draw(st.sampled_from(list(p.ReplyRequest))))
    if kind == "long":
        size = draw(st.integers(1, 6))
        vids = draw(st.lists(ids, min_size=1, max_size=23, unique=True))
        return p.long_packet(draw(addresses), [(v, draw(st.binary(min_size=size, max_size=size)))
                                               for v in vids])
    if kind == "read":
        return p.read_packet(draw(ids), draw(st.sampled_from(list(p.REPLY_SECTIONS))))
    if kind == "range":
        a = draw(st.integers(0, 59))
        return p.read_packet(draw(ids), p.ReplyRequest.RANGE, a, draw(st.integers(1, 60 - a)))
    return p.flash_write_packet(draw(ids))


replies = st.builds(lambda i, f, a, n, blob: p.Reply(i, f, a, blob[:n]), ids,
                    st.integers(0, 255), addresses, st.integers(1, 60),
                    st.binary(min_size=60, max_size=60))


@settings(max_examples=300, deadline=None)
@given(commands(), st.integers(1, 9))
def test_commands_round_trip_through_the_stream(packet, chunk):
    cmd = p.decode_command(packet)
    assert cmd.encode() == packet
    parser = p.StreamParser()
    got = [x for i in range(0, len(packet), chunk) for x in parser.feed(packet[i:i + chunk])]
    assert got == [cmd]


@settings(max_examples=300, deadline=None)
@given(replies, st.binary(max_size=20), st.integers(1, 9))
def test_replies_round_trip_after_noise(reply, noise, chunk):
    raw = reply.encode()
    assert p.decode_reply(raw) == reply
    parser = p.StreamParser(commands=False)
    stream = noise + raw
    got = [x for i in range(0, len(stream), chunk) for x in parser.feed(stream[i:i + chunk])]
    got += parser.give_up_partial()
    assert reply in got


@settings(max_examples=500, deadline=None)
@given(st.integers(1, 127), st.sampled_from(list(p.REPLY_SECTIONS)), st.data())
def test_any_single_byte_corruption_is_detected(servo_id, section, data):
    """Change any one byte of a reply (to any other value): the host never accepts it as
    the answer to its request. XOR catches Data and Sum; ID, Address and Length are
    checked against the request; a broken header leaves no packet at all."""
    cmd = p.decode_command(p.read_packet(servo_id, section))
    address, length = p.REPLY_SECTIONS[section]
    good = p.Reply(servo_id, 0, address, data.draw(st.binary(min_size=length, max_size=length)))
    raw = bytearray(good.encode())
    pos = data.draw(st.integers(0, len(raw) - 1))
    raw[pos] ^= data.draw(st.integers(1, 255))
    parser = p.StreamParser(commands=False)
    found = parser.feed(bytes(raw)) + parser.give_up_partial()
    accepted = [r for r in found if p.matches(cmd, r)]
    # Flags (byte 3) are not checked by the request, but XOR over the body still is.
    assert accepted == []


def test_xor_cannot_see_two_flips_in_one_bit_column():
    """The checksum's known blind spot, stated rather than hidden: the same bit flipped in
    two Data bytes keeps the XOR. The bridge's range checks on decoded values are the
    second line of defence."""
    raw = bytearray(p.Reply(1, 0, 42, bytes(18)).encode())
    raw[7] ^= 0x04
    raw[9] ^= 0x04
    assert p.decode_reply(bytes(raw)).data != bytes(18)
