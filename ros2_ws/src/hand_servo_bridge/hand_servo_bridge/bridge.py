"""The bridge's core: one bus cycle writes every goal and polls servos; the servo readings
become drum angles, tensions, tendon excursions and joint angles. No middleware here.

Pipelined: each cycle submits its batch, then collects the oldest batch in flight, so the
gateway always has the next batches queued and its lines never wait for CAN or for this
process. How many are kept queued (`pipeline`) is chosen from the line time by default:
enough to cover PIPELINE_AHEAD_S, so fast lines (460800 bit/s: 3.8 ms a batch) get four,
115200 bit/s (14 ms) one; each batch queued adds its line time to a command's latency.
An estop batch jumps the gateway's queue (its urgent ID pair) and is not left in the
pipeline: cycle() returns once the gateway confirms it on every servo.

Per cycle and segment, in this order on the line: the goal long packet (address 1Eh, one
entry per powered servo), a torque long packet when something must change (enable after
goal = present, estop off/brake), then one status read (memory 42-59) per servo due.

Estimation (seed 003_9124894946db046b eq. (3)): the servo current gives the motor torque
K_t I; less what turns the drum itself (J theta'' + b theta') it is the tendon's pull
r_w f. The series spring f = k (r_w theta - delta_h(q)), each finger joint's torque
balance (tendons against return spring, damping and gravity) and the last posture then
give the joint angles by Gauss-Newton on hand_description's delta_h with its Jacobian
d delta_h / dq = P(q)^T (see `_estimate`).
"""

from __future__ import annotations

import collections
import math
import time
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from hand_description import HandModel
from hand_servo_bridge import protocol as p
from hand_servo_bridge.bus import (
    BusUnavailable, Outcome, Result, ServoBus, full_update_line_time_s,
)
from hand_servo_bridge.servo_map import SERVO_RANGE, ServoMap


# Estimator scales (chosen, measured against the emulator's MuJoCo truth; see README):
DRUM_MODEL_ERROR = 0.5      # relative uncertainty of the drum's own torque (J theta'' + ...)
SPEED_RESOLUTION = np.radians(1.0)  # rad/s: one step of present speed (2Eh)
TENSION_RESOLUTION = 0.3    # N: current (1 mA = 0.07 N) and calibration, drum at rest
PROCESS_SIGMA = 0.015       # rad: how far a joint may drift in a cycle with its drums still
SPRING_TENSION_SIGMA = 0.3  # N: the spring's tension at the estimated posture (~0.02 rad
                            # of posture on a 5 mm arm through k = 3236 N/m)
BALANCE_SIGMA = 0.008       # N*m: a finger joint's torque balance, 4x its 2 mN*m friction
# Line time to keep queued at the gateway (pipeline=None): what the host and the link need
# to turn answers into the next request; an ISO-TP message on classic CAN takes a flow
# control round trip each way, 1-2 ms between two busy Python processes (measured over
# socketcand on a 2-core machine, 460800 bit/s, single runs: one batch queued gave 0.66
# of the line rate, two 0.82-0.90, three 0.86, four 0.91-0.93).
PIPELINE_AHEAD_S = 0.012


class Level(IntEnum):  # diagnostic_msgs/DiagnosticStatus levels
    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


@dataclass
class BridgeConfig:
    torque_per_amp: float = 0.74        # N*m/A, calibrated per servo type (see README)
    # The drum's own dynamics, which the motor current also pays for (calibrated per servo
    # type with no tendon on the drum, see README). Defaults: hand_description's pupin servo,
    # rotor inertia 0.005 kg*m^2 at the output and its torque-speed line 0.89 N*m / 5 rad/s
    # (seed 003_9124894946db046b Table 1) as the drum's viscous drag.
    drum_inertia: float = 0.005         # kg*m^2 (N*m*s^2/rad) at the drum
    drum_damping: float = 0.178         # N*m*s/rad
    drum_friction: float = 0.0          # N*m Coulomb drag of the gearbox
    estop_mode: str = "off"             # "off" (limp) or "brake"
    watchdog_s: float = 0.5             # commands older than this are stale
    watchdog_mode: str = "hold"         # "hold" present position, or "brake"
    error_window: int = 20              # outcomes remembered per servo
    max_consecutive_failures: int = 3   # then the servo is in error (reported, polled slowly)
    error_poll_every: int = 10          # cycles between polls of a servo in error
    link_timeout_s: float = 0.1         # wait for a segment's answer to one batch, beyond
                                        # two full-hand line times (the batch on the line
                                        # ahead of it, then its own)
    link_lost_after_s: float = 0.5      # a segment silent this long has lost its link (a
                                        # batch answered late, e.g. on a loaded host, has not)
    reopen_period_s: float = 0.5        # between attempts to reopen a failed bus
    slack_tension: float = 0.3          # N: below it a tendon tells nothing about q
    temperature_resume: float = 60.0    # degC: re-enable a cut-off servo below this
    enable_on_start: bool = True
    estimator_iterations: int = 3
    estimate_period_s: float = 0.01     # at most this often (the bus may cycle faster:
                                        # polling is not held back by estimating)
    pipeline: int | None = None         # batches queued behind the one on the line (0: no
                                        # pipelining; None: cover PIPELINE_AHEAD_S)

    def __post_init__(self) -> None:
        if self.estop_mode not in ("off", "brake") or self.watchdog_mode not in ("hold", "brake"):
            raise ValueError("estop_mode must be off|brake, watchdog_mode hold|brake")
        if self.torque_per_amp <= 0 or self.watchdog_s <= 0 or self.link_lost_after_s <= 0:
            raise ValueError("torque_per_amp, watchdog_s and link_lost_after_s must be > 0")
        if min(self.drum_inertia, self.drum_damping, self.drum_friction) < 0:
            raise ValueError("drum_inertia, drum_damping and drum_friction must be >= 0")
        if self.pipeline is not None and self.pipeline < 0:
            raise ValueError("pipeline must be >= 0 (or None: chosen from the line time)")


@dataclass
class ServoState:
    angle: float = float("nan")       # REP 103 servo angle, rad
    speed: float = 0.0
    accel: float = 0.0                # from the last two speed readings, rad/s^2
    accel_resolution: float = 0.0     # rad/s^2, what one speed step is worth in accel
    current: float = 0.0
    temperature: float = float("nan")
    voltage: float = float("nan")
    flags: int = 0
    read_at: float = -1.0             # monotonic time of the last good reply
    read_cycle: int = -1              # the cycle whose batch gave that reply
    enabled_cycle: int = 10**9        # the cycle whose batch turned the torque on
    stopped_cycle: int = -1           # the last cycle whose batch stopped it (estop, brake)
    cut_out: bool = False             # cut its torque for heat; until read below resume
    polled_cycle: int = -10**9
    torque: p.TorqueMode | None = None  # what we last made it, None: unknown
    outcomes: collections.deque = field(default_factory=lambda: collections.deque(maxlen=20))
    consecutive_failures: int = 0
    timeouts: int = 0
    corrupt: int = 0
    link_lost: int = 0
    in_error: bool = False
    error_reason: str = ""
    error_since: float = 0.0          # monotonic time of the first failure of this spell


@dataclass
class SegmentLink:
    """Whether the gateway answers on one segment. A batch whose answer misses
    link_timeout_s is only late while anything is heard from the segment; silence for
    link_lost_after_s is a lost link (counted once, logged once when it comes back)."""
    last_answer: float | None = None  # monotonic time the segment last answered
    lost: bool = False
    lost_since: float = 0.0


class BridgeCore:
    def __init__(self, hand: HandModel, servo_map: ServoMap, bus: ServoBus,
                 config: BridgeConfig | None = None) -> None:
        self.hand = hand
        self.map = servo_map.ordered_as(hand.servo_names)
        self.bus = bus
        self.config = config or BridgeConfig()
        n = len(self.map.servos)
        self.states = [ServoState(outcomes=collections.deque(maxlen=self.config.error_window))
                       for _ in range(n)]
        self.segments = {s: self.map.on_segment(s) for s in self.map.segments}
        lo, hi = hand.ctrl_range.T
        servo_lo = np.array([min(m.to_output(-SERVO_RANGE), m.to_output(SERVO_RANGE))
                             for m in self.map.servos])
        servo_hi = np.array([max(m.to_output(-SERVO_RANGE), m.to_output(SERVO_RANGE))
                             for m in self.map.servos])
        self.lower, self.upper = np.maximum(lo, servo_lo), np.minimum(hi, servo_hi)
        self.targets = np.full(n, np.nan)
        self.command_time = -np.inf
        self.estopped = False
        self.want_torque = self.config.enable_on_start
        self.cycles = 0
        self.bus_state = "open"
        self.bus_error = ""
        if getattr(bus, "open_error", ""):
            self.bus_state, self.bus_error = "down", bus.open_error
        self.bus_reopens = 0
        self._next_reopen = 0.0
        self.links_lost = 0               # outages: segments silent for link_lost_after_s
        self.links = {s: SegmentLink() for s in self.segments}
        self.events: list[tuple[str, str]] = []  # (level, message) for the shell to log
        self._down_since: float | None = None
        self.last_cycle_s = 0.0
        self._held = np.full(n, np.nan)
        self._goal_sent = np.full(n, np.nan)  # output angle of each servo's last goal
        # Submitted, not yet collected, oldest first: (token, plan, cycle, submitted at).
        self._inflight: collections.deque[tuple[object, dict[int, list[int | None]], int,
                                                float]] = collections.deque()
        self.pipeline = self._pipeline_depth()
        # A batch's answer cannot come before its own line time
        # (163 ms at 9600 bit/s), nor, for an estop, before the batch already on the line.
        self._line_time = line = full_update_line_time_s(self.map)
        self.link_timeout_s = self.config.link_timeout_s + 2 * line
        self.cycle_period = line  # s between cycle() calls, smoothed (rate, host, waits)
        self._last_start: float | None = None
        self._status_reads = [p.read_packet(m.servo_id, p.ReplyRequest.MEMORY_42_59)
                              for m in self.map.servos]  # the same bytes every cycle
        # When the readings behind the latest estimate were taken (the clock of cycle()'s
        # `now`): between their batch's submission and its collection, so the midpoint.
        # Pipelined, that is a few cycles before the estimate is made; stamping
        # the estimate with it (not with the publish time) lets a consumer compare or
        # extrapolate it correctly.
        self.sampled_at = float("nan")
        self._setup_estimator()

    # -- inputs ---------------------------------------------------------------------------
    def command(self, indices: np.ndarray, drum_angles: np.ndarray,
                now: float | None = None) -> None:
        """Servo targets (drum or joint angles, rad) for the given servo indices."""
        self.targets[indices] = drum_angles
        self.command_time = time.monotonic() if now is None else now

    def set_estop(self, active: bool) -> None:
        self.estopped = bool(active)
        if not active:
            self.targets[:] = np.nan  # resume by holding where the hand is
            self.command_time = -np.inf

    # -- one cycle ------------------------------------------------------------------------
    def cycle(self, now: float | None = None) -> bool:
        """One bus cycle; False when the bus is down (it is reopened in the background)."""
        start = time.monotonic()
        now = start if now is None else now
        if self._last_start is not None:
            self.cycle_period += 0.2 * (start - self._last_start - self.cycle_period)
        self._last_start = start
        if self.bus_state != "open" and not self._reopen(now):
            return False
        batches, plan = self._plan(now)
        try:
            if self.estopped:
                # Estop jumps the gateway's queue (the batches waiting there are dropped,
                # never answered: forget them) and is on every servo when cycle() returns.
                self._inflight.clear()
                self._inflight.append((self.bus.submit(batches, urgent=True), plan,
                                       self.cycles, now))
            else:
                self._inflight.append((self.bus.submit(batches), plan, self.cycles, now))
            depth = 0 if self.estopped else self.pipeline
            while len(self._inflight) > depth:  # the oldest batches: their results
                token, sent_plan, sent_cycle, submitted = self._inflight.popleft()
                self._apply(self.bus.collect(token, self.link_timeout_s), sent_plan,
                            now, sent_cycle, 0.5 * (submitted + now))
        except BusUnavailable as exc:
            self._inflight.clear()
            if self._down_since is None:
                self._down_since = now
            self.bus_state, self.bus_error = "down", str(exc)
            self._next_reopen = now + self.config.reopen_period_s
            for state in self.states:
                state.torque = None  # an adapter that comes back may find servos reset
            return False
        self.cycles += 1
        self.last_cycle_s = time.monotonic() - start
        return True

    def _pipeline_depth(self) -> int:
        wanted, most = self.config.pipeline, self.bus.max_pipeline if self.bus is not None else 0
        if wanted is None:
            wanted = math.ceil(PIPELINE_AHEAD_S / full_update_line_time_s(self.map))
        elif wanted > most:
            where = self.bus.description if self.bus is not None else "no bus"
            self.events.append(("warn", f"pipeline {wanted} is more than {where} can queue: "
                                        f"using {most}"))
        return min(wanted, most)

    def _reopen(self, now: float) -> bool:
        if now < self._next_reopen:
            return False
        try:
            self.bus.reopen()
        except BusUnavailable as exc:
            self.bus_error = str(exc)
            self._next_reopen = now + self.config.reopen_period_s
            return False
        if self._down_since is not None:
            self.events.append(("info", f"servo bus back after {now - self._down_since:.1f} s "
                                        f"down ({self.bus_error}): reopened"))
            self._down_since = None
        self.bus_state, self.bus_error = "open", ""
        self.bus_reopens += 1
        return True

    def _commanded(self, now: float) -> np.ndarray:
        """Goal per servo (output angle, rad): the command, clamped, or a hold."""
        present = self.output_angles()
        stale = now - self.command_time > self.config.watchdog_s
        goal = np.where(np.isnan(self.targets) | stale, np.nan, self.targets)
        # Hold: keep the position held when the command went stale (or never came).
        hold = np.isnan(goal)
        self._held = np.where(hold & np.isnan(self._held), present, self._held)
        self._held[~hold] = np.nan
        goal = np.where(hold, self._held, goal)
        return self.clamp(goal)

    def clamp(self, goal: np.ndarray) -> np.ndarray:
        """Within each servo's range, and no drum past the angle that gives a tendon its
        rated tension at the estimated posture: theta <= (f_rated / k + delta_h(q)) / r_w."""
        goal = np.clip(goal, self.lower, self.upper)
        limit = (self.hand.rated_tension / self.hand.spring_stiffness + self.excursion_at_q) \
            / self.hand.drum_radius
        d = self.drum_servos
        goal[d] = np.minimum(goal[d], limit)
        return goal

    def _plan(self, now: float) -> tuple[dict[int, list[bytes]], dict[int, list[int | None]]]:
        cfg = self.config
        batches: dict[int, list[bytes]] = {}
        plan: dict[int, list[int | None]] = {}  # servo index per packet (None: a long packet)
        brake = p.TorqueMode.BRAKE
        goal = self._commanded(now)
        stale = now - self.command_time > cfg.watchdog_s and not np.isnan(self.targets).all()
        stop_mode = None
        if self.estopped:
            stop_mode = brake if cfg.estop_mode == "brake" else p.TorqueMode.OFF
        elif stale and cfg.watchdog_mode == "brake":
            stop_mode = brake
        for segment, members in self.segments.items():
            packets: list[bytes] = []
            who: list[int | None] = []
            if stop_mode is not None:  # every servo of the segment, every cycle: idempotent
                packets.append(p.long_packet(0x24, [(self.map.servos[i].servo_id,
                                                     bytes([stop_mode])) for i in members]))
                who.append(None)
                for i in members:
                    self.states[i].torque = stop_mode
                    self.states[i].stopped_cycle = self.cycles
            else:
                powered, enable = [], []
                for i in members:
                    st = self.states[i]
                    if st.in_error or np.isnan(st.angle) or np.isnan(goal[i]):
                        continue
                    if st.torque == p.TorqueMode.ON:
                        # Goals only once a reading from after the enable is in (the
                        # enabling batch's own status reads follow its torque packet on
                        # the line): the servo holds where it was at enable.
                        if st.read_cycle >= st.enabled_cycle:
                            powered.append(i)
                    elif self.want_torque and self._may_enable(st, now):
                        enable.append(i)
                for i in members:
                    if i not in powered:
                        self._held[i] = np.nan  # re-taken from a reading once powered
                for i in powered:
                    self._goal_sent[i] = goal[i]
                entries = [(self.map.servos[i].servo_id, p.encode_field(
                    "goal_position", self.map.servos[i].to_servo(goal[i]))) for i in powered]
                # goal = present position before torque on: no jump on enable
                entries += [(self.map.servos[i].servo_id,
                             p.encode_field("goal_position", self.states[i].angle))
                            for i in enable]
                if entries:
                    packets.append(p.long_packet(0x1E, entries))
                    who.append(None)
                if enable:
                    packets.append(p.long_packet(0x24, [(self.map.servos[i].servo_id,
                                                         bytes([p.TorqueMode.ON])) for i in enable]))
                    who.append(None)
                    for i in enable:
                        self.states[i].torque = p.TorqueMode.ON
                        self.states[i].enabled_cycle = self.cycles
            for i in self._due(members):
                packets.append(self._status_reads[i])
                who.append(i)
                self.states[i].polled_cycle = self.cycles
            batches[segment], plan[segment] = packets, who
        return batches, plan

    def _may_enable(self, st: ServoState, now: float) -> bool:
        # goal = present needs a present position read since the last stop, and recently:
        # a limp finger moves, and a late gateway leaves only old readings
        max_age = self.link_timeout_s + (self.pipeline + 2) * max(self.cycle_period,
                                                                  self._line_time)
        if st.read_cycle <= st.stopped_cycle or now - st.read_at > max_age:
            return False
        return not st.cut_out

    def _due(self, members: list[int]) -> list[int]:
        out = []
        for i in members:
            st = self.states[i]
            if st.in_error and self.cycles - st.polled_cycle < self.config.error_poll_every:
                continue
            out.append(i)
        return out

    def _apply(self, results: dict[int, list[Result]], plan: dict[int, list[int | None]],
               now: float, cycle: int, sampled: float | None = None) -> None:
        sampled = now if sampled is None else sampled
        for segment, who in plan.items():
            got = results.get(segment, [])
            if not got:
                continue
            link = self.links[segment]
            if all(r.outcome == Outcome.LINK_LOST for r in got):
                for i in self.segments[segment]:
                    if self.states[i].enabled_cycle == cycle:
                        self.states[i].torque = None  # the enable may not have arrived
                heard = max(link.last_answer if link.last_answer is not None else now,
                            self.bus.last_heard(segment) if self.bus is not None else -np.inf)
                if link.last_answer is None:
                    link.last_answer = now  # silent from the start: count from here
                if not link.lost and now - heard >= self.config.link_lost_after_s:
                    link.lost, link.lost_since = True, heard
                    self.links_lost += 1
                    for i in self.segments[segment]:
                        self.states[i].torque = None  # an adapter back may find them reset
                    self.events.append(("warn", f"segment {segment}: no answer from the "
                                                f"gateway for {now - heard:.1f} s: link lost"))
                if not link.lost:
                    continue  # late, not lost: no reading this cycle, no failure either
            else:
                if link.lost:
                    self.events.append(("info", f"segment {segment}: the gateway answers again "
                                                f"after {now - link.lost_since:.1f} s silent"))
                link.lost, link.last_answer = False, now
            for k, index in enumerate(who):
                if index is None or k >= len(got):
                    continue
                self._record(index, got[k], now, cycle, sampled)
        if now - self._estimated_at >= self.config.estimate_period_s:
            self._estimate(now)
            self.sampled_at = sampled

    def _record(self, i: int, result: Result, now: float, cycle: int,
                sampled: float | None = None) -> None:
        sampled = now if sampled is None else sampled
        st, cfg = self.states[i], self.config
        ok = result.outcome == Outcome.OK and isinstance(result.reply, p.Reply)
        st.outcomes.append(ok)
        if not ok:
            st.consecutive_failures += 1
            if result.outcome == Outcome.TIMEOUT:
                st.timeouts += 1
            elif result.outcome == Outcome.LINK_LOST:
                st.link_lost += 1
            else:
                st.corrupt += 1
            if st.consecutive_failures == 1:
                st.error_since = now
            if st.consecutive_failures >= cfg.max_consecutive_failures and not st.in_error:
                st.in_error, st.error_reason = True, f"{st.consecutive_failures} polls failed " \
                    f"in a row (last: {result.outcome.value})"
            return
        values = result.reply.values()  # type: ignore[union-attr]
        angle = values["present_position"]
        if not abs(angle) <= SERVO_RANGE + 0.05 or not 0 <= values["present_voltage"] < 30:
            st.corrupt += 1  # passed XOR but not physics: the checksum's blind spot
            st.outcomes[-1] = False
            return
        was_error, reason = st.in_error, st.error_reason
        st.consecutive_failures = 0
        st.in_error, st.error_reason = False, ""
        if was_error:
            st.torque = None  # it may have power-cycled: run the enable sequence again
        if was_error and "link lost" not in reason:  # a lost link is logged per segment
            self.events.append(("info", f"{self.map.servos[i].name}: answering again after "
                                        f"{now - st.error_since:.1f} s ({reason})"))
        speed = values["present_speed"]
        dt = sampled - st.read_at
        # the drum's acceleration over the last poll interval (the motor pays for it)
        paired = st.read_at >= 0 and 1e-4 < dt < 0.1
        st.accel = (speed - st.speed) / dt if paired else 0.0
        # one speed step (1 deg/s) over the interval: how little that difference knows
        st.accel_resolution = SPEED_RESOLUTION / dt if paired and (st.accel or speed) else 0.0
        st.angle, st.speed = angle, speed
        st.current, st.temperature = values["present_current"], values["present_temperature"]
        st.voltage, st.flags, st.read_at = values["present_voltage"], result.reply.flags, sampled
        st.read_cycle = cycle
        if st.flags & p.ReplyFlag.TEMPERATURE_ERROR:
            st.torque = p.TorqueMode.OFF  # the servo cut its own torque
            st.cut_out = True  # any torque write (an estop's too) clears the servo's flag
        if st.cut_out and st.temperature < cfg.temperature_resume:
            st.cut_out = False

    # -- estimation -----------------------------------------------------------------------
    def _setup_estimator(self) -> None:
        hand = self.hand
        servo_index = {n: i for i, n in enumerate(hand.servo_names)}
        joint_index = {n: i for i, n in enumerate(hand.joint_names)}
        self.tendon_servo = np.array([servo_index[t.replace("_tendon", "_servo")]
                                      for t in hand.tendon_names])
        self.tendon_joint = np.array([joint_index[t.replace("_tendon", "")]
                                      for t in hand.tendon_names])
        self.drum_servos = self.tendon_servo
        direct = [i for i, m in enumerate(self.map.servos) if m.drum_radius == 0]
        self.direct_servos = np.array(direct, dtype=int)
        self.direct_joints = np.array([joint_index[self.map.servos[i].name.replace("_servo", "")]
                                       for i in direct], dtype=int)
        self.radius = np.array([m.drum_radius for m in self.map.servos])
        n = hand.n_joints
        self.q = np.zeros(n)
        self.qd = np.zeros(n)
        self._rest_lengths = hand.tendon_lengths(None)
        self.excursion_at_q = hand.delta_h(self.q)
        self.tensions = np.zeros(hand.n_tendons)
        self.excursions = np.zeros(hand.n_tendons)
        self.excursion_rates = np.zeros(hand.n_tendons)
        self.joint_efforts = np.zeros(n)
        fingers = sorted({t.split("_")[0] for t in hand.tendon_names})
        self._tendon_finger = np.array([fingers.index(t.split("_")[0])
                                        for t in hand.tendon_names])
        self._finger_tendons = [np.flatnonzero(self._tendon_finger == f)
                                for f in range(len(fingers))]
        arms = np.abs(np.diag(hand.P(np.zeros(n))[self.tendon_joint]))
        self._finger_arm = np.array([arms[self._finger_tendons[f]].min()
                                     for f in self._tendon_finger])
        self._pulled_before = np.full(hand.n_tendons, np.nan)
        self._estimated_at = 0.0
        self.estimates = 0  # how many estimates were made (the shell publishes new ones)

    def _delta_h(self, q: np.ndarray) -> np.ndarray:
        """hand_description's delta_h(q) with the q = 0 lengths computed once."""
        return self._rest_lengths - self.hand.tendon_lengths(q)

    def output_angles(self) -> np.ndarray:
        """Drum (or joint) angle of each servo from its last reading, rad (nan: none yet)."""
        return np.array([m.to_output(s.angle) for m, s in zip(self.map.servos, self.states)])

    def output_speeds(self) -> np.ndarray:
        return np.array([m.sign * s.speed for m, s in zip(self.map.servos, self.states)])

    def servo_torques(self) -> np.ndarray:
        """|tau| = K_t I, N*m (the current says nothing of its sign): pulling on a drum."""
        return np.array([s.current for s in self.states]) * self.config.torque_per_amp

    def tendon_torques(self) -> tuple[np.ndarray, np.ndarray]:
        """The torque the tendon puts on each servo's drum, N*m >= 0, and its uncertainty:
        the motor torque less what moves the drum itself. The motor turns rotor, gearbox
        and drum as well as pulling the cable: tau_m = J theta'' + b theta' + c sign(theta')
        + r_w f. The current is unsigned, so tau_m = +-K_t I. A cable only pulls
        (r_w f >= 0), which picks the sign; where both signs give a pull (the drum paying
        out fast), the servo drives toward its goal: braking when the goal is behind it.
        theta'' comes from two polls one cycle apart, so the model of the drum's own torque
        is trusted to DRUM_MODEL_ERROR of itself."""
        cfg = self.config
        magnitude = self.servo_torques()
        speed = self.output_speeds()
        accel = np.array([m.sign * s.accel for m, s in zip(self.map.servos, self.states)])
        moving = cfg.drum_inertia * accel + cfg.drum_damping * speed \
            + cfg.drum_friction * np.sign(speed)
        resolution = np.array([s.accel_resolution for s in self.states])
        spread = DRUM_MODEL_ERROR * (cfg.drum_inertia * np.abs(accel)
                                     + cfg.drum_damping * np.abs(speed) + cfg.drum_friction) \
            + cfg.drum_inertia * resolution + cfg.drum_damping * SPEED_RESOLUTION * (speed != 0)
        pull, brake = magnitude - moving, -magnitude - moving
        paying_out = self._goal_sent < self.output_angles()  # nan compares False: pull
        use_brake = (brake >= -spread) & ((pull < -spread) | paying_out)
        return np.clip(np.where(use_brake, brake, pull), 0.0, None), spread

    def _passive_torques(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """What a finger joint's tendons must hold at q, N*m: its return spring and damping
        and gravity, K (q - q_ref) + D q' + G(q), from hand_description's MuJoCo model."""
        hand = self.hand
        return hand.joint_stiffness * (q - hand.joint_springref) + hand.joint_damping * qd \
            + hand.gravity_torques(q)

    def _estimate(self, now: float | None = None) -> None:
        """Each finger's joint angles (and its tendons' tensions) from its drum angles and
        currents, by Gauss-Newton on two kinds of residual:

        - measurement, per tendon: the tension from the current against the series
          spring's tension at q, f_s(q) = k (r_w theta - delta_h(q)), scaled by how far
          the current is to be trusted (0.3 N at rest, plus half the drum's own torque
          while it moves: then the current mostly pays for the drum);
        - balance, per joint: a finger is light, so its tendons' pull P f_s(q) holds its
          return spring, damping and gravity (quasi-static; joint friction, 2 mN*m, is the
          scale), which pins q from the drum angles alone while the drums move. A joint
          held by its limit (or by a contact) is where this does not hold: at a limit the
          row is dropped; a grasp's contact torque shows as a balance residual that the
          measurement rows outweigh at rest.
        """
        hand = self.hand
        theta = self.output_angles()
        known = ~np.isnan(theta)
        if not known.any():
            return
        d = self.drum_servos
        k, r = hand.spring_stiffness, self.radius[d]
        torque, spread = self.tendon_torques()
        measured = np.clip(torque[d] / r, 0.0, hand.rated_tension)
        measured_sigma = TENSION_RESOLUTION + spread[d] / r
        pulled = r * theta[d]
        self.excursion_rates = np.where(known[d], self.radius[d] * self.output_speeds()[d], 0.0)
        q = self.q.copy()
        dj = self.direct_joints
        q[dj] = np.where(known[self.direct_servos], theta[self.direct_servos], q[dj])
        cols = self.tendon_joint
        lo, hi = hand.joint_limits[cols].T
        rows = known[d]  # tendons whose drum has been read
        w_meas = np.where(rows, 1.0 / measured_sigma, 0.0)
        w_bal = 1.0 / BALANCE_SIGMA
        stiffness = np.diag(hand.joint_stiffness[cols])
        # The last posture as a prior, as tight as the drums were still: a joint cannot
        # move further than its finger's drums pulled cable over its shortest moment arm.
        moved = np.where(known[d] & ~np.isnan(self._pulled_before),
                         np.abs(pulled - self._pulled_before), np.inf)
        finger_moved = np.array([moved[f].max() for f in self._finger_tendons])
        sigma_q = PROCESS_SIGMA + finger_moved[self._tendon_finger] / self._finger_arm
        w_prior = np.where(np.isfinite(sigma_q), 1.0 / sigma_q, 0.0)
        # moving on at the last rate (the finger's own motion between polls)
        now = time.monotonic() if now is None else now
        dt = float(np.clip(now - self._estimated_at, 0.0, 0.1)) if self._estimated_at else 0.0
        self._estimated_at = now
        self.estimates += 1
        q_before = np.clip(q[cols] + self.qd[cols] * dt, lo, hi)
        self._pulled_before = np.where(known[d], pulled, self._pulled_before)
        for _ in range(self.config.estimator_iterations):
            P = hand.P(q)[cols]                      # (joints, tendons): tau = P f
            spring = k * (pulled - self._delta_h(q))
            taut = spring > 0.0
            f_s = np.where(taut, spring, 0.0)
            balance = P @ f_s - self._passive_torques(q, np.clip(self.qd, -5.0, 5.0))[cols]
            # d f_s / dq = -k P^T on taut tendons (the measurement rows also where the
            # current says taut, so a posture estimated slack can be pulled back)
            df = -k * P.T
            r_meas = w_meas * (measured - f_s)
            j_meas = -(w_meas * (taut | (measured > self.config.slack_tension)))[:, None] * df
            j_bal = w_bal * (P @ (df * taut[:, None]) - stiffness)
            r_bal = w_bal * balance
            # a joint on a limit that the balance pushes into: the limit holds it
            at_lo = (q[cols] <= lo + 1e-9) & (balance < 0)
            at_hi = (q[cols] >= hi - 1e-9) & (balance > 0)
            free = ~(at_lo | at_hi)
            r_bal, j_bal = r_bal * free, j_bal * free[:, None]
            jac = np.vstack([j_meas, j_bal, np.diag(w_prior)])[:, free]
            res = np.concatenate([r_meas, r_bal, w_prior * (q[cols] - q_before)])
            normal = jac.T @ jac + 1e-6 * np.eye(int(free.sum()))
            step = np.zeros(len(cols))
            step[free] = -np.linalg.solve(normal, jac.T @ res)
            q[cols] = np.clip(q[cols] + step, lo, hi)
        # Published tension: the spring's at the estimated posture and the current's,
        # weighted by their uncertainties (at rest mostly the current, moving the spring).
        spring = np.clip(k * (pulled - self._delta_h(q)), 0.0, hand.rated_tension)
        w_spring, w_current = 1.0 / SPRING_TENSION_SIGMA ** 2, 1.0 / measured_sigma ** 2
        fused = (w_spring * spring + w_current * measured) / (w_spring + w_current)
        self.tensions = np.where(known[d], fused, self.tensions)
        self.excursions = np.where(known[d], pulled - self.tensions / k, self.excursions)
        self.excursion_at_q = self._delta_h(q)
        # Joint rates from the drums' measured speeds through the same least squares
        # (dq = -(J^T J)^-1 J^T d res / d(r theta) r dtheta): no differencing of estimates,
        # and exactly 0 while every drum is still.
        d_res = np.vstack([np.diag(-w_meas * k * taut),
                           w_bal * free[:, None] * P * (k * taut)[None, :],
                           np.zeros((len(cols), len(cols)))])
        rate = np.where(known[d], self.excursion_rates, 0.0)
        qd = np.zeros(hand.n_joints)
        qd[cols[free]] = -np.linalg.solve(normal, jac.T @ (d_res @ rate))
        qd[dj] = np.where(known[self.direct_servos], self.output_speeds()[self.direct_servos], 0.0)
        self.qd = qd
        self.q = q
        self.joint_efforts = hand.P(q) @ self.tensions

    # -- reporting ------------------------------------------------------------------------
    def servo_level(self, i: int, now: float) -> tuple[Level, str]:
        st = self.states[i]
        if self.bus_state != "open":
            return Level.ERROR, f"bus down: {self.bus_error}"
        link = self.links[self.map.servos[i].segment]
        if link.lost:
            return Level.ERROR, f"segment {self.map.servos[i].segment}: no answer from the " \
                f"gateway for {now - link.lost_since:.1f} s"
        if st.in_error:
            return Level.ERROR, st.error_reason
        if st.cut_out:
            return Level.ERROR, f"over temperature ({st.temperature:.0f} degC): torque cut " \
                f"until below {self.config.temperature_resume:.0f} degC"
        if st.read_at < 0:
            return Level.STALE, "no reply yet"
        if st.flags & p.ReplyFlag.TEMPERATURE_ALARM:
            return Level.WARN, f"temperature alarm ({st.temperature:.0f} degC)"
        failures = st.outcomes.count(False)
        if failures:
            return Level.WARN, f"{failures} of the last {len(st.outcomes)} polls failed"
        if self.estopped:
            return Level.WARN, "estop: torque off" if self.config.estop_mode == "off" else \
                "estop: brake"
        return Level.OK, "ok"
