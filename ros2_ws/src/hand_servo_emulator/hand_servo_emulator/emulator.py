"""The hardware emulator: 23 Futaba servos with their memory map, on RS-485 segments, and
the hand behind them simulated by hand_sim's MuJoCo plant (so the servos feel the tendons).

No middleware and no CAN here: `Segment.run` takes the raw packets of one line and gives
back what the line would carry, with its timing; `gateway_emulator` and `serial_emulator`
put that behind a CAN gateway or a pseudo-terminal.

Servo model (chosen, stated): current = |drum torque| / TORQUE_PER_AMP (the bridge's
calibrated constant is its own parameter); temperature: first-order, heated by the
copper loss R I^2, dT/dt = (R_th R I^2 - (T - T_ambient)) / tau; past the temperature
limit the torque is cut (reply flag 80h) until torque enable is written again.
"""

from __future__ import annotations

import random
import threading
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from hand_description import HandModel
from hand_servo_bridge import protocol as p
from hand_servo_bridge.servo_map import SERVO_RANGE, ServoMap, ServoMount
from hand_sim.simulation import HandSimulation

TORQUE_PER_AMP = 0.74       # N*m/A: 0.89 N*m stall at 1.2 A (a typical 7.4 V servo)
WINDING_RESISTANCE = 5.0    # ohm
THERMAL_RESISTANCE = 8.0    # K/W: about 58 K above ambient at stall
SUPPLY_VOLTAGE = 7.4        # V
SUPPLY_RESISTANCE = 0.05    # ohm per servo's share of the harness
BRAKE_DAMPING_GAIN = 20.0   # brake: the shorted winding multiplies the drum's damping
ALARM_MARGIN = 5.0          # degC below the limit where the alarm flag comes on


def _default_memory(servo_id: int) -> bytearray:
    mem = bytearray(p.MEMORY_SIZE)
    mem[0:2] = (0x3010).to_bytes(2, "little")  # RS301CR
    mem[2] = 0x10
    mem[4] = servo_id
    mem[6] = 7  # 115200
    mem[8:10] = (1500).to_bytes(2, "little", signed=True)
    mem[10:12] = (-1500).to_bytes(2, "little", signed=True)
    mem[14:16] = (75).to_bytes(2, "little")
    mem[0x18] = mem[0x19] = 1
    mem[0x1A] = mem[0x1B] = 8
    mem[0x1C:0x1E] = (8).to_bytes(2, "little")
    mem[0x23] = 100
    return mem


@dataclass
class Faults:
    """What to break, and how often (thread-safe enough: plain attribute writes)."""
    drop_rate: float = 0.0          # probability a reply is not sent
    corrupt_rate: float = 0.0       # probability one byte of a reply is changed
    mute: set[str] = field(default_factory=set)  # servos that never answer
    gateway_down: bool = False      # the gateway answers nothing on CAN
    answer_delay: float = 0.0       # s each gateway answer is late (a starved gateway)
    echo: bool = False              # single-wire TTL: the host's bytes come back too
    noise: bool = False             # a few random bytes before each reply

    def clear(self) -> None:
        self.drop_rate = self.corrupt_rate = self.answer_delay = 0.0
        self.mute.clear()
        self.gateway_down = self.echo = self.noise = False


class EmulatedServo:
    """One servo's memory and firmware behaviour; physics comes from HandEmulator."""

    def __init__(self, mount: ServoMount, index: int) -> None:
        self.mount = mount
        self.index = index  # actuator index in the hand's servo order
        self.memory = _default_memory(mount.servo_id)
        self.flash = bytes(self.memory)
        self.temperature = 25.0
        self.temperature_error = False
        self.torque_mode = p.TorqueMode.OFF
        self.mode_changed = True
        self.goal_changed = False
        self.packets = 0
        self.on_read: Callable[[EmulatedServo], None] | None = None  # set by HandEmulator

    @property
    def servo_id(self) -> int:
        return self.memory[4]

    def _get(self, name: str) -> float:
        f = p.FIELDS[name]
        return p.decode_field(name, self.memory[f.address:])

    def _set(self, name: str, value: float) -> None:
        f = p.FIELDS[name]
        self.memory[f.address:f.address + f.size] = p.encode_field(name, value)

    def goal_angle(self) -> float:
        """Goal as a REP 103 servo angle, rad, within the angle limits (reverse applied)."""
        angle = self._get("goal_position")
        if self.memory[5]:
            angle = -angle
        low, high = self._get("cw_angle_limit"), self._get("ccw_angle_limit")  # CW is -
        return float(np.clip(angle, min(low, high), max(low, high)))

    def flags(self) -> int:
        flags = 0
        limit = self._get("temperature_limit")
        if self.temperature_error:
            flags |= p.ReplyFlag.TEMPERATURE_ERROR
        if self.temperature >= limit - ALARM_MARGIN:
            flags |= p.ReplyFlag.TEMPERATURE_ALARM
        return flags

    def write(self, address: int, data: bytes) -> bool:
        """A RAM write; False (packet error) for read-only or out-of-range bytes."""
        end = address + len(data)
        if end > p.MEMORY_SIZE or address < 4 or (address <= 0x04 < end and
                                                   self.torque_mode != p.TorqueMode.OFF):
            return False
        self.memory[address:end] = data
        if address <= 0x24 < end:
            mode = data[0x24 - address]
            self.torque_mode = p.TorqueMode(mode) if mode in (0, 1, 2) else p.TorqueMode.OFF
            self.temperature_error = False  # writing torque enable clears the cut-off
            self.mode_changed = True
        if address <= 0x1E < end or address <= 0x1F < end:
            self.goal_changed = True
        if address <= 0x23 < end:
            self.mode_changed = True
        return True

    def handle(self, command: p.Command, data: bytes | None) -> bytes | None:
        """Apply a command addressed to this servo (data: this servo's share of a long
        packet); the reply bytes, or None when none is due."""
        self.packets += 1
        ok = True
        flags = command.flags
        if flags & p.Flag.FLASH_WRITE:
            self.flash = bytes(self.memory)
        elif flags & p.Flag.REBOOT:
            self.memory[4:30] = self.flash[4:30]
            self.torque_mode, self.mode_changed = p.TorqueMode.OFF, True
            self.memory[0x24] = 0
        elif flags & p.Flag.FACTORY_RESET:
            self.memory[4:30] = _default_memory(1)[4:30]
        elif data is not None and command.count:
            ok = self.write(command.address, data)
        if not command.wants_reply():
            return None
        request = command.reply_request
        if request == p.ReplyRequest.ACK:
            return bytes([p.ACK if ok else p.NACK])
        section = command.expected_reply()
        if section is None:
            return None
        start, length = section
        if start + length > p.MEMORY_SIZE:
            return None
        if self.on_read is not None:
            self.on_read(self)  # present values as of the plant's last step
        reply_flags = self.flags() | (0 if ok else p.ReplyFlag.PACKET_ERROR)
        return p.Reply(self.servo_id, reply_flags, start,
                       bytes(self.memory[start:start + length])).encode()


class HandEmulator:
    """The servos and the simulated hand. `advance()` steps physics up to wall time; the
    segments call it before they answer, and `start()` runs it in a thread as well."""

    def __init__(self, hand: HandModel, servo_map: ServoMap, thermal_time_constant: float = 60.0,
                 ambient: float = 25.0, seed: int = 0, real_time: bool = True) -> None:
        self.hand = hand
        self.map = servo_map.ordered_as(hand.servo_names)
        self.sim = HandSimulation(hand, scene=False)
        self.servos = [EmulatedServo(m, i) for i, m in enumerate(self.map.servos)]
        for servo in self.servos:
            servo.on_read = self.refresh
        self.faults = Faults()
        self.thermal_time_constant = thermal_time_constant
        self.ambient = ambient
        self.rng = random.Random(seed)
        self.lock = threading.RLock()
        self.real_time = real_time
        m = self.sim.model
        self._force_limit = m.actuator_forcerange[self.sim.actuator_ids].copy()
        trn = m.actuator_trnid[self.sim.actuator_ids, 0]
        self._act_dof = m.jnt_dofadr[trn]
        self._damping = m.dof_damping[self._act_dof].copy()
        self._wall0 = time.monotonic()
        self._sim0 = self.sim.time
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        # (positions, velocities, currents, servo indices refreshed) since the last step
        self._readings: tuple[np.ndarray, np.ndarray, np.ndarray, set[int]] | None = None
        with self.lock:
            self._apply_modes()
            self._refresh_memory()

    # -- physics --------------------------------------------------------------------------
    def advance(self, seconds: float | None = None) -> None:
        """Step the plant: to the wall clock (real time) or by `seconds` of sim time."""
        with self.lock:
            if seconds is None:
                target = self._sim0 + (time.monotonic() - self._wall0)
                steps = int((target - self.sim.time) / self.sim.timestep)
                if steps > 200:  # fell far behind (a loaded machine): do not burst
                    self._wall0, self._sim0 = time.monotonic(), self.sim.time
                    steps = 200
            else:
                steps = int(round(seconds / self.sim.timestep))
            if steps <= 0:
                return
            self._apply_commands()
            self.sim.step(steps)
            self._heat(steps * self.sim.timestep)
            self._readings = None  # the servos' present values are refreshed when read

    def start(self, period: float = 0.002) -> None:
        """Keep the plant in step with the wall clock from a thread."""
        self._stop.clear()

        def loop() -> None:
            while not self._stop.wait(period):
                self.advance()

        self._thread = threading.Thread(target=loop, name="hand-emulator", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread:
            self._thread.join(timeout=2.0)

    def _apply_modes(self) -> None:
        m = self.sim.model
        for s in self.servos:
            if not s.mode_changed:
                continue
            s.mode_changed = False
            i, act = s.index, self.sim.actuator_ids[s.index]
            fraction = s.memory[0x23] / 100.0 if s.torque_mode == p.TorqueMode.ON else 0.0
            m.actuator_forcerange[act] = self._force_limit[i] * min(fraction, 1.0)
            gain = BRAKE_DAMPING_GAIN if s.torque_mode == p.TorqueMode.BRAKE else 1.0
            m.dof_damping[self._act_dof[i]] = self._damping[i] * gain
            if s.torque_mode == p.TorqueMode.ON:
                # off -> on holds the present position (the servo's own rule)
                present = float(self.sim.actuator_positions()[i])
                s._set("goal_position", s.mount.to_servo(present) * (-1 if s.memory[5] else 1))
                s.goal_changed = True

    def _apply_commands(self) -> None:
        self._apply_modes()
        idx, val, limp = [], [], []
        for s in self.servos:
            if s.torque_mode != p.TorqueMode.ON:
                limp.append(s.index)
            elif s.goal_changed:
                idx.append(s.index)
                val.append(s.mount.to_output(s.goal_angle()))
                s.goal_changed = False
        if limp:
            # A servo without torque follows its drum: the plant's slewed set point must
            # too, or torque on would first pull back to a set point left behind while the
            # drum moved limp (a wrist that fell), not hold the present position.
            self.sim.set_targets(np.array(limp), self.sim.actuator_positions()[limp])
        if idx:
            self.sim.set_targets(np.array(idx), np.array(val))

    def _currents(self) -> np.ndarray:
        return np.abs(self.sim.actuator_efforts()) / TORQUE_PER_AMP

    def _heat(self, dt: float) -> None:
        current = self._currents()
        tau = max(self.thermal_time_constant, 1e-3)
        for s in self.servos:
            rise = THERMAL_RESISTANCE * WINDING_RESISTANCE * current[s.index] ** 2
            s.temperature += (rise - (s.temperature - self.ambient)) * min(dt / tau, 1.0)
            if s.temperature > s._get("temperature_limit") and s.torque_mode != p.TorqueMode.OFF:
                s.temperature_error = True
                s.torque_mode, s.mode_changed = p.TorqueMode.OFF, True
                s.memory[0x24] = 0
        self._apply_modes()

    def refresh(self, servo: EmulatedServo) -> None:
        """Bring one servo's present values (42h-59h) up to the plant's last step. Done
        when a packet is about to read them, not after every step: encoding 23 servos'
        fields 500 times a second was most of the emulator's idle load."""
        if self._readings is None:
            self._readings = (self.sim.actuator_positions(), self.sim.actuator_velocities(),
                              self._currents(), set())
        pos, vel, current, fresh = self._readings
        if servo.index in fresh:
            return
        fresh.add(servo.index)
        s, i = servo, servo.index
        flip = -1.0 if s.memory[5] else 1.0
        angle = min(max(s.mount.to_servo(float(pos[i])), -SERVO_RANGE), SERVO_RANGE)
        s._set("present_position", flip * angle)
        s._set("present_speed", flip * s.mount.sign * float(vel[i]))
        s._set("present_current", float(current[i]))
        s._set("present_temperature", s.temperature)
        s._set("present_voltage", SUPPLY_VOLTAGE - SUPPLY_RESISTANCE * float(current.sum()))

    def _refresh_memory(self) -> None:
        self._readings = None
        for s in self.servos:
            self.refresh(s)

    # -- faults and truth -----------------------------------------------------------------
    def servo(self, name: str) -> EmulatedServo:
        for s in self.servos:
            if s.mount.name == name:
                return s
        raise KeyError(f"no servo named {name!r}; servos: {', '.join(self.map.names)}")

    def overheat(self, name: str, degrees: float = 80.0) -> None:
        """Add heat to one servo (as a blocked finger would): past its limit it cuts out."""
        with self.lock:
            self.servo(name).temperature += degrees

    def torque_modes(self) -> dict[str, p.TorqueMode]:
        with self.lock:
            return {s.mount.name: s.torque_mode for s in self.servos}

    def truth(self) -> dict[str, np.ndarray]:
        with self.lock:
            return {"joints": self.sim.joint_positions(), "tensions": self.sim.tendon_tensions(),
                    "excursions": self.sim.tendon_excursions(),
                    "drums": self.sim.actuator_positions(),
                    "temperatures": np.array([s.temperature for s in self.servos])}


class Segment:
    """One RS-485 line of the gateway with its servos: packets in, line bytes out, timed
    at the baud rate and the servos' return delay."""

    def __init__(self, emulator: HandEmulator, segment: int) -> None:
        self.emulator = emulator
        self.segment = segment
        self.servos = {emulator.servos[i].servo_id: emulator.servos[i]
                       for i in emulator.map.on_segment(segment)}
        self.baud = emulator.map.baud
        self.return_delay = p.return_delay_s(emulator.map.return_delay_index)
        self.line_busy_s = 0.0

    def reply_wait_s(self, command: p.Command) -> float:
        """How long a master waits for this command's reply before calling it lost."""
        section = command.expected_reply()
        size = 1 if section is None else p.FIXED_BYTES + section[1]
        return self.return_delay + p.wire_time_s(size, self.baud) + 0.001

    def execute(self, packet: bytes,
                command: p.Command | None = None) -> tuple[bytes | None, float]:
        """(bytes the line carries back or None for none, line time in s) for one packet
        (`command`: the packet already decoded). A packet that does not decode is ignored
        by every servo (None)."""
        emu, faults = self.emulator, self.emulator.faults
        line = p.wire_time_s(len(packet), self.baud)
        if command is None:
            try:
                command = p.decode_command(packet)
            except p.ProtocolError:
                return None, line
        reply: bytes | None = None
        with emu.lock:
            if command.is_long:
                for vid, data in command.entries:
                    servo = self.servos.get(vid)
                    if servo is not None and servo.mount.name not in faults.mute:
                        servo.handle(command, data)
            elif command.servo_id == p.BROADCAST_ID:
                for servo in self.servos.values():
                    if servo.mount.name not in faults.mute:
                        servo.handle(command, command.data)
            else:
                servo = self.servos.get(command.servo_id)
                if servo is not None and servo.mount.name not in faults.mute:
                    reply = servo.handle(command, command.data)
            if command.is_long or command.data or command.flags & 0xF0 or \
                    not command.wants_reply():
                emu._apply_commands()  # a plain read changes nothing
        echo = packet if faults.echo else b""
        if command.flags & p.Flag.FLASH_WRITE:
            line += 1.0  # the servo writes flash for about 1 s and hears nothing meanwhile
        if not command.wants_reply():
            return (echo or None), line
        if reply is None or emu.rng.random() < faults.drop_rate:
            return (echo or None), line + self.reply_wait_s(command)
        if emu.rng.random() < faults.corrupt_rate:
            broken = bytearray(reply)
            broken[emu.rng.randrange(len(broken))] ^= emu.rng.randrange(1, 256)
            reply = bytes(broken)
        noise = bytes(emu.rng.randrange(256) for _ in range(3)) if faults.noise else b""
        line += self.return_delay + p.wire_time_s(len(noise) + len(reply), self.baud)
        return echo + noise + reply, line
