"""Futaba command-type servo protocol (RS301CR / RS303MR / RS405CB family): a pure codec.

No I/O here. Packets are `bytes`; the streaming parser takes whatever a port or a gateway
hands it (noise, the host's own echo on a single-wire TTL line, partial reads) and returns
the packets it finds. Layout and flags follow Futaba's RS301CR/RS302CD manual (pp. 11-29)
and the RS204MD manual (pp. 23-30); the package README restates them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Iterable, Mapping, Union

COMMAND_HEADER = b"\xFA\xAF"
REPLY_HEADER = b"\xFD\xDF"
ACK = 0x07
NACK = 0x08
BROADCAST_ID = 255
LONG_PACKET_ID = 0
MAX_SERVO_ID = 127
MEMORY_SIZE = 60
FIXED_BYTES = 8  # header 2 + ID, Flags, Address, Length, Count + Sum


class ProtocolError(ValueError):
    """A packet that cannot be built or does not decode."""


class Flag(IntEnum):
    """Host-to-servo flag bits (upper nibble) ..."""
    FLASH_WRITE = 0x40   # write 4-29 to flash (Address FF, Length 0, Count 0), about 1 s
    REBOOT = 0x20
    FACTORY_RESET = 0x10  # 4-29 back to factory values, ID becomes 1


class ReplyRequest(IntEnum):
    """... and the reply wanted (lower nibble)."""
    NONE = 0x00
    ACK = 0x01
    MEMORY_0_29 = 0x03
    MEMORY_30_59 = 0x05
    MEMORY_20_29 = 0x07
    MEMORY_42_59 = 0x09
    MEMORY_30_41 = 0x0B
    RANGE = 0x0F  # `Length` bytes from `Address` (Count 0)


# The fixed memory sections a reply flag asks for: (first address, byte count).
REPLY_SECTIONS: dict[ReplyRequest, tuple[int, int]] = {
    ReplyRequest.MEMORY_0_29: (0, 30),
    ReplyRequest.MEMORY_30_59: (30, 30),
    ReplyRequest.MEMORY_20_29: (20, 10),
    ReplyRequest.MEMORY_42_59: (42, 18),
    ReplyRequest.MEMORY_30_41: (30, 12),
}


class ReplyFlag(IntEnum):
    """Reply flag bits (RS301CR)."""
    TEMPERATURE_ERROR = 0x80  # past the temperature limit: torque cut
    TEMPERATURE_ALARM = 0x20
    PACKET_ERROR = 0x02       # the servo could not use the packet it received


def checksum(body: bytes | bytearray | memoryview) -> int:
    """XOR of every byte from ID to the end of Data."""
    out = 0
    for b in body:
        out ^= b
    return out


def _check_id(servo_id: int, allow_broadcast: bool = True) -> None:
    ok = 1 <= servo_id <= MAX_SERVO_ID or (allow_broadcast and servo_id == BROADCAST_ID)
    if not ok:
        raise ProtocolError(f"servo ID must be 1-{MAX_SERVO_ID}"
                            f"{' or 255 (broadcast)' if allow_broadcast else ''}, got {servo_id}")


def _byte(name: str, value: int) -> int:
    if not 0 <= value <= 0xFF:
        raise ProtocolError(f"{name} must fit one byte (0-255), got {value}")
    return value


# -- host to servo ------------------------------------------------------------------------
@dataclass(frozen=True)
class Command:
    """A host-to-servo packet. `servo_id` 0 means a long packet: `entries` then hold
    (VID, data) per servo, every data the same length."""
    servo_id: int
    flags: int
    address: int
    length: int
    count: int
    data: bytes = b""
    entries: tuple[tuple[int, bytes], ...] = ()

    @property
    def is_long(self) -> bool:
        return self.servo_id == LONG_PACKET_ID

    @property
    def reply_request(self) -> int:
        return self.flags & 0x0F

    def wants_reply(self) -> bool:
        """A servo answers only a short packet to its own ID that asks for a reply."""
        return (not self.is_long and self.servo_id != BROADCAST_ID
                and self.reply_request != ReplyRequest.NONE)

    def expected_reply(self) -> tuple[int, int] | None:
        """(address, length) of the memory reply this asks for; None for none or ACK."""
        request = self.reply_request
        if not self.wants_reply() or request == ReplyRequest.ACK:
            return None
        if request == ReplyRequest.RANGE:
            return self.address, self.length
        try:
            return REPLY_SECTIONS[ReplyRequest(request)]
        except ValueError:
            return None

    def encode(self) -> bytes:
        if self.is_long:
            body = bytearray([0, self.flags, self.address, self.length, self.count])
            for vid, data in self.entries:
                body.append(vid)
                body += data
        else:
            body = bytearray([self.servo_id, self.flags, self.address, self.length,
                              self.count]) + self.data
        return COMMAND_HEADER + bytes(body) + bytes([checksum(body)])


def short_packet(servo_id: int, address: int, data: bytes = b"",
                 reply: int = ReplyRequest.NONE, flags: int = 0) -> bytes:
    """Write `data` at `address` of one servo (Count 1), asking for `reply`."""
    _check_id(servo_id)
    _byte("address", address)
    _byte("reply/flags", reply | flags)
    if len(data) > 0xFF:
        raise ProtocolError(f"at most 255 data bytes, got {len(data)}")
    count = 1 if data else 0
    return Command(servo_id, flags | reply, address, len(data), count, bytes(data)).encode()


def read_packet(servo_id: int, reply: int = ReplyRequest.MEMORY_42_59,
                address: int = 0, length: int = 0) -> bytes:
    """Ask one servo for a memory section; for ReplyRequest.RANGE give address and length."""
    _check_id(servo_id, allow_broadcast=False)
    if reply == ReplyRequest.RANGE:
        if not (0 <= address < MEMORY_SIZE and 1 <= length and address + length <= MEMORY_SIZE):
            raise ProtocolError(f"range {address}+{length} is outside memory 0-{MEMORY_SIZE - 1}")
        return Command(servo_id, int(reply), address, length, 0).encode()
    if reply not in REPLY_SECTIONS and reply != ReplyRequest.ACK:
        raise ProtocolError(f"unknown reply request 0x{int(reply):02X}")
    return Command(servo_id, int(reply), 0, 0, 0).encode()


def long_packet(address: int, entries: Mapping[int, bytes] | Iterable[tuple[int, bytes]]) -> bytes:
    """One write to many servos: the same `address`, each servo its own data (no reply)."""
    items = list(entries.items() if isinstance(entries, Mapping) else entries)
    if not items:
        raise ProtocolError("a long packet needs at least one servo")
    if len(items) > 0xFF:
        raise ProtocolError(f"at most 255 servos in a long packet, got {len(items)}")
    sizes = {len(d) for _, d in items}
    if len(sizes) != 1:
        raise ProtocolError(f"every servo in a long packet takes the same data length, got {sizes}")
    for vid, _ in items:
        _check_id(vid, allow_broadcast=False)
    _byte("address", address)
    size = sizes.pop()
    return Command(LONG_PACKET_ID, 0, address, size + 1, len(items),
                   entries=tuple((v, bytes(d)) for v, d in items)).encode()


def flash_write_packet(servo_id: int, reply: int = ReplyRequest.NONE) -> bytes:
    """Store addresses 4-29 in flash (about 1 s; never power off meanwhile)."""
    _check_id(servo_id)
    return Command(servo_id, Flag.FLASH_WRITE | reply, 0xFF, 0, 0).encode()


def reboot_packet(servo_id: int) -> bytes:
    _check_id(servo_id)
    return Command(servo_id, Flag.REBOOT, 0xFF, 0, 0).encode()


def factory_reset_packet(servo_id: int) -> bytes:
    _check_id(servo_id)
    return Command(servo_id, Flag.FACTORY_RESET, 0xFF, 0, 0).encode()


def decode_command(packet: bytes) -> Command:
    """A complete host-to-servo packet back into a Command (checksum checked)."""
    p = bytes(packet)
    if len(p) < FIXED_BYTES or p[:2] != COMMAND_HEADER:
        raise ProtocolError("not a command packet (needs FA AF and 8 bytes or more)")
    servo_id, flags, address, length, count = p[2:7]
    size = length * count
    if len(p) != FIXED_BYTES + size:
        raise ProtocolError(f"command length {len(p)} does not match Length x Count = {size}")
    if checksum(p[2:-1]) != p[-1]:
        raise ProtocolError("command checksum mismatch")
    data = p[7:-1]
    if servo_id == LONG_PACKET_ID:
        if length < 1:
            raise ProtocolError("long packet with Length 0")
        entries = tuple((data[i], data[i + 1:i + length]) for i in range(0, size, length))
        return Command(servo_id, flags, address, length, count, entries=entries)
    return Command(servo_id, flags, address, length, count, data)


# -- servo to host ------------------------------------------------------------------------
@dataclass(frozen=True)
class Reply:
    """A servo's memory reply: `data` is memory from `address` on."""
    servo_id: int
    flags: int
    address: int
    data: bytes

    @property
    def temperature_error(self) -> bool:
        return bool(self.flags & ReplyFlag.TEMPERATURE_ERROR)

    @property
    def temperature_alarm(self) -> bool:
        return bool(self.flags & ReplyFlag.TEMPERATURE_ALARM)

    @property
    def packet_error(self) -> bool:
        return bool(self.flags & ReplyFlag.PACKET_ERROR)

    def encode(self) -> bytes:
        body = bytes([self.servo_id, self.flags, self.address, len(self.data), 1]) + self.data
        return REPLY_HEADER + body + bytes([checksum(body)])

    def values(self) -> dict[str, float]:
        """The memory-map fields this reply holds, in SI units (see MEMORY_MAP)."""
        return decode_memory(self.address, self.data)


@dataclass(frozen=True)
class Acknowledge:
    ok: bool  # True for ACK (07h), False for NACK (08h)


Packet = Union[Command, Reply, Acknowledge]


def decode_reply(packet: bytes) -> Reply:
    p = bytes(packet)
    if len(p) < FIXED_BYTES or p[:2] != REPLY_HEADER:
        raise ProtocolError("not a reply packet (needs FD DF and 8 bytes or more)")
    servo_id, flags, address, length, count = p[2:7]
    if count != 1:
        raise ProtocolError(f"reply Count must be 1, got {count}")
    if len(p) != FIXED_BYTES + length:
        raise ProtocolError(f"reply length {len(p)} does not match Length {length}")
    if checksum(p[2:-1]) != p[-1]:
        raise ProtocolError("reply checksum mismatch")
    return Reply(servo_id, flags, address, p[7:-1])


def matches(command: Command, reply: Packet | None) -> bool:
    """True when `reply` is the answer `command` asked for: same ID, same section."""
    if reply is None or not command.wants_reply():
        return False
    if command.reply_request == ReplyRequest.ACK:
        return isinstance(reply, Acknowledge)
    want = command.expected_reply()
    return (isinstance(reply, Reply) and want is not None and reply.servo_id == command.servo_id
            and (reply.address, len(reply.data)) == want)


# -- streaming ----------------------------------------------------------------------------
@dataclass
class StreamParser:
    """Finds packets in a byte stream: feed() any chunk, get the complete packets found.

    Command packets (FA AF ...) are returned too, so a host on a single-wire TTL line can
    recognise and drop its own echo. Bytes that belong to no packet, and packets whose
    checksum or Count is wrong, are skipped and counted; the search resumes one byte after
    the bad header, so a header inside noise cannot hide the real packet behind it.
    `expect_ack` makes a lone 07h / 08h outside a packet an Acknowledge. `commands` and
    `replies` say which packets to look for (a servo looks for commands, a host for
    replies and, on a TTL line, its echo); the other header is noise.
    """
    expect_ack: bool = False
    commands: bool = True
    replies: bool = True
    max_reply_data: int = MEMORY_SIZE   # longest reply Data that is believed
    max_command_data: int = 255         # longest command Data (Length x Count) believed
    buffer: bytearray = field(default_factory=bytearray)
    skipped_bytes: int = 0
    bad_packets: int = 0

    def feed(self, chunk: bytes) -> list[Packet]:
        self.buffer += chunk
        out: list[Packet] = []
        buf = self.buffer
        while buf:
            head = buf[:2]
            if self.expect_ack and buf[0] in (ACK, NACK):
                out.append(Acknowledge(buf[0] == ACK))
                del buf[:1]
                continue
            if len(buf) == 1:
                if not ((buf[0] == REPLY_HEADER[0] and self.replies)
                        or (buf[0] == COMMAND_HEADER[0] and self.commands)):
                    self._skip(1)
                break
            is_reply = head == REPLY_HEADER
            if not ((is_reply and self.replies) or (head == COMMAND_HEADER and self.commands)):
                self._skip(1)
                continue
            if len(buf) < 7:
                break
            length, count = buf[5], buf[6]
            if (count != 1 or length > self.max_reply_data) if is_reply else (
                    length * count > self.max_command_data):
                self._bad()
                continue
            size = FIXED_BYTES + length * count
            if len(buf) < size:
                break
            raw = bytes(buf[:size])
            try:
                out.append(decode_reply(raw) if is_reply else decode_command(raw))
            except ProtocolError:
                self._bad()
                continue
            del buf[:size]
        return out

    def _skip(self, n: int) -> None:
        del self.buffer[:n]
        self.skipped_bytes += n

    def _bad(self) -> None:
        self.bad_packets += 1
        self._skip(1)

    def give_up_partial(self) -> list[Packet]:
        """The rest of a packet never came (a timeout): treat the header that is waiting
        as noise and look again for packets behind it."""
        out: list[Packet] = []
        while self.buffer:
            self._bad()
            out += self.feed(b"")
        return out

    def pending(self) -> int:
        """Bytes held back waiting for the rest of a packet."""
        return len(self.buffer)

    def clear(self) -> None:
        self.buffer.clear()


# -- memory map ---------------------------------------------------------------------------
DEG = 3.141592653589793 / 180.0


@dataclass(frozen=True)
class Field:
    """One memory-map entry. value_SI = raw * scale (raw signed if `signed`)."""
    name: str
    address: int
    size: int
    signed: bool = False
    scale: float = 1.0
    unit: str = ""
    writable: bool = True


# Angles: Futaba counts 0.1 deg, positive clockwise seen from the label (output) side.
# Here every angle is REP 103: positive counter-clockwise about the axis that points out of
# the label side, in rad. So value_rad = -raw * 0.1 deg (the one place the sign flips).
ANGLE_SCALE = -0.1 * DEG
MEMORY_MAP: tuple[Field, ...] = (
    Field("model_number", 0x00, 2, writable=False),
    Field("firmware_version", 0x02, 1, writable=False),
    Field("servo_id", 0x04, 1),
    Field("reverse", 0x05, 1),
    Field("baud_rate_index", 0x06, 1),
    Field("return_delay_index", 0x07, 1),
    Field("cw_angle_limit", 0x08, 2, True, ANGLE_SCALE, "rad"),    # 0 .. +150.0 deg CW
    Field("ccw_angle_limit", 0x0A, 2, True, ANGLE_SCALE, "rad"),   # 0 .. -150.0 deg
    Field("temperature_limit", 0x0E, 2, False, 1.0, "degC"),
    Field("torque_in_silence", 0x16, 1),
    Field("cw_compliance_margin", 0x18, 1),
    Field("ccw_compliance_margin", 0x19, 1),
    Field("cw_compliance_slope", 0x1A, 1),
    Field("ccw_compliance_slope", 0x1B, 1),
    Field("punch", 0x1C, 2),
    Field("goal_position", 0x1E, 2, True, ANGLE_SCALE, "rad"),
    Field("goal_time", 0x20, 2, False, 0.01, "s"),
    Field("max_torque", 0x23, 1, False, 0.01, "fraction"),
    Field("torque_enable", 0x24, 1),
    Field("present_position", 0x2A, 2, True, ANGLE_SCALE, "rad", False),
    Field("present_time", 0x2C, 2, False, 0.01, "s", False),
    Field("present_speed", 0x2E, 2, True, -DEG, "rad/s", False),
    Field("present_current", 0x30, 2, False, 0.001, "A", False),
    Field("present_temperature", 0x32, 2, True, 1.0, "degC", False),
    Field("present_voltage", 0x34, 2, False, 0.01, "V", False),
)
FIELDS: dict[str, Field] = {f.name: f for f in MEMORY_MAP}


class TorqueMode(IntEnum):
    OFF = 0
    ON = 1
    BRAKE = 2


BAUD_RATES = (9600, 14400, 19200, 28800, 38400, 57600, 76800, 115200, 153600, 230400)


def return_delay_s(index: int) -> float:
    """Time from the end of a request to the start of the reply: 100 us + n x 50 us."""
    return 100e-6 + index * 50e-6


def to_raw(name: str, value: float) -> int:
    """SI value -> the integer the servo stores (rounded, clipped to the field's range)."""
    f = FIELDS[name]
    raw = round(value / f.scale)
    lo, hi = (-(1 << (8 * f.size - 1)), (1 << (8 * f.size - 1)) - 1) if f.signed else (
        0, (1 << (8 * f.size)) - 1)
    return max(lo, min(hi, raw))


def encode_field(name: str, value: float) -> bytes:
    f = FIELDS[name]
    return to_raw(name, value).to_bytes(f.size, "little", signed=f.signed)


def decode_field(name: str, data: bytes) -> float:
    f = FIELDS[name]
    return int.from_bytes(data[:f.size], "little", signed=f.signed) * f.scale


def decode_memory(address: int, data: bytes) -> dict[str, float]:
    """Every field wholly inside memory[address : address + len(data)], SI units."""
    end = address + len(data)
    return {f.name: decode_field(f.name, data[f.address - address:])
            for f in MEMORY_MAP if address <= f.address and f.address + f.size <= end}


def wire_time_s(n_bytes: int, baud: int) -> float:
    """Time n bytes take on the line: 8N1 is 10 bits a byte."""
    return n_bytes * 10.0 / baud
