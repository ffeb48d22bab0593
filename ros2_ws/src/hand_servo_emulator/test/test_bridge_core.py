"""The bridge core against the emulated hand over python-can's virtual bus (in process)."""

import time

import numpy as np
import pytest

from hand_description import load_hand
from hand_runtime.testing import wait_for
from hand_servo_bridge import protocol as p
from hand_servo_bridge.bridge import Level
from hand_servo_bridge.bus import full_update_line_time_s
from hand_servo_bridge.servo_map import load_servo_map

HAND = load_hand("pupin")
SERVO_MAP = load_servo_map()

N = len(HAND.servo_names)
INDEX_MCP = HAND.servo_names.index("index_mcp_servo")


def pretensioned(index_mcp=1.2):
    targets = np.zeros(N)
    targets[:20] = 0.3  # every finger drum a little past slack
    targets[INDEX_MCP] = index_mcp
    return targets


def drive(rig, targets, cycles, until=lambda: False):
    """Command `targets` every bus cycle, for `cycles` cycles or until until() holds (True):
    counted in cycles, so a slow machine runs the same bus traffic, only slower."""
    for _ in range(cycles):
        rig.core.command(np.arange(N), targets)
        rig.core.cycle()
        if until():
            return True
    return False


def at_rest(rig, speed=0.02):
    """Every drum of the emulated hand slower than `speed` rad/s."""
    with rig.emulator.lock:
        return np.abs(rig.emulator.sim.actuator_velocities()).max() < speed


def limp_hand_settled(rig):
    """The limp hand has stopped falling: the wrist, which drops onto its limit in the
    plant's first ~1.2 s, is down (the limp forearm and wrist yaw still creep, < 0.1 rad/s).
    Before that, "present" depends on how long this machine took to get to the enable."""
    def settled():
        with rig.emulator.lock:
            plant_time = rig.emulator.sim.data.time
        return plant_time > 0.5 and at_rest(rig, 0.1)
    return wait_for(settled, 30)


def on_truth(rig, seen):
    """The index finger moved and the estimates match the MuJoCo truth: joints within
    0.05 rad, taut tendons' tensions within 15 %; what was seen goes into `seen`."""
    truth = rig.emulator.truth()
    taut = truth["tensions"] > 1.0
    seen.update(moved=truth["joints"][HAND.joint_names.index("index_mcp")], taut=taut.sum(),
                joints=np.abs(rig.core.q - truth["joints"]).max(),
                tensions=(np.abs(rig.core.tensions[taut] - truth["tensions"][taut])
                          / truth["tensions"][taut]).max() if taut.any() else np.inf)
    return seen["moved"] > 0.5 and seen["taut"] >= 15 and seen["joints"] < 0.05 \
        and seen["tensions"] < 0.15


def run_until(rig, predicate, cycles):
    """Cycle until predicate() holds (True) or `cycles` have run (False)."""
    for _ in range(cycles):
        rig.core.cycle()
        if predicate():
            return True
    return False


def levels(core):
    now = time.monotonic()
    return [core.servo_level(i, now)[0] for i in range(N)]


def test_enable_holds_present_position_then_estimates_match_truth(rig):
    """Enabling moves no drum; driven, the estimates come within 0.05 rad and 15 % of the truth."""
    r = rig()
    assert limp_hand_settled(r)
    # read, then goal = present and torque on (pipelined: one batch behind)
    assert run_until(r, lambda: set(r.emulator.torque_modes().values()) == {p.TorqueMode.ON}, 5)
    before = r.emulator.truth()["drums"]
    r.run(10)  # no command yet: hold
    assert np.abs(r.emulator.truth()["drums"] - before).max() < 0.02  # no jump on enable
    seen = {}
    assert drive(r, pretensioned(), 2000, lambda: on_truth(r, seen)), seen
    assert all(level == Level.OK for level in levels(r.core))


def test_enable_writes_goal_present_before_torque_on(rig):
    """The batch that turns a servo on writes goal = its present position first (packets sent)."""
    # The bridge's own packets, not the servo's firmware rule (which holds present anyway).
    r = rig()
    assert limp_hand_settled(r)
    sent = []
    submit = r.bus.submit

    def record(batches):  # each batch with the servos' true positions as it goes out
        drums = r.emulator.truth()["drums"]
        sent.append((batches, {s.servo_id: s.mount.to_servo(drums[s.index])
                               for s in r.emulator.servos}))
        return submit(batches)

    r.bus.submit = record
    assert run_until(r, lambda: set(r.emulator.torque_modes().values()) == {p.TorqueMode.ON}, 5)
    checked = set()
    for batches, present in sent:
        for packets in batches.values():
            commands = [p.decode_command(x) for x in packets]
            for k, cmd in enumerate(commands):
                if not (cmd.is_long and cmd.address == 0x24):
                    continue
                on = {vid for vid, data in cmd.entries if data == bytes([p.TorqueMode.ON])}
                goals = {vid: p.decode_field("goal_position", data)
                         for c in commands[:k] if c.is_long and c.address == 0x1E
                         for vid, data in c.entries}
                for vid in on:
                    assert vid in goals, f"servo {vid} enabled without a goal first"
                    assert abs(goals[vid] - present[vid]) < 0.1
                    checked.add(vid)
    assert len(checked) == N


def test_commands_are_clamped_to_rated_tension_and_range(rig):
    """A target past range and rated tension stops at the rated tension, every cycle checked."""
    r = rig()
    r.run(3)
    targets = pretensioned(index_mcp=100.0)  # far past range and rated tension
    tendon = HAND.tendon_names.index("index_mcp_tendon")
    worst = {"drum": -np.inf, "tension": -np.inf}

    def tension():  # of the commanded tendon; the worst of every tendon and drum kept
        truth = r.emulator.truth()
        worst["drum"] = max(worst["drum"], truth["drums"].max())
        worst["tension"] = max(worst["tension"], truth["tensions"].max())
        return truth["tensions"][tendon]

    assert drive(r, targets, 2000, lambda: tension() > 0.95 * HAND.rated_tension), worst
    for _ in range(50):  # pushed on: the clamp is what holds it now, every cycle checked
        drive(r, targets, 1)
        tension()
    assert worst["drum"] <= 5.0 + 1e-3, worst
    assert worst["tension"] <= HAND.rated_tension * 1.05, worst


@pytest.mark.parametrize("baud, config, pipeline", [
    (115200, {}, 1), (460800, {}, 4),
    # a 163 ms line: four batches stay queued however slow the host (on a 14 ms line a
    # loaded host cycles slower than the line, which then drains the queue itself)
    (9600, {"pipeline": 4}, 4)])
def test_estop_reaches_every_servo_within_one_cycle(rig, baud, config, pipeline):
    """The estop is on every servo after one cycle, jumping queued batches (lines' own clock)."""
    # It waits on each line's clock at most for the batch already on it; the batches dropped
    # for it are not taken for failures.
    # Waits long enough that a slow host only delays answers: what is tested is counted in
    # cycles and in the lines' own clock, not in this machine's speed.
    r = rig(baud=baud, link_timeout_s=10.0, link_lost_after_s=60.0, **config)
    assert r.core.pipeline == pipeline
    r.run(3)
    jumped_a_queue = False
    for _ in range(5):  # until an estop finds batches queued (a stalled host may drain them)
        for _ in range(2 * pipeline + 5):  # the pipeline full of goal batches
            r.core.command(np.arange(N), pretensioned())
            r.core.cycle()
        dropped = sum(line.dropped for line in r.gateway.lines.values())
        for line in r.gateway.lines.values():
            line.urgent_wait = float("inf")  # until an urgent batch starts on the line
        r.core.set_estop(True)
        r.core.cycle()
        assert set(r.emulator.torque_modes().values()) == {p.TorqueMode.OFF}
        jumped_a_queue |= sum(line.dropped for line in r.gateway.lines.values()) > dropped
        waits = [line.urgent_wait for line in r.gateway.lines.values()]
        assert max(waits) <= full_update_line_time_s(r.core.map) * 1.01, waits
        assert not any(level == Level.ERROR for level in levels(r.core))
        r.core.set_estop(False)
        assert run_until(r, lambda: set(r.emulator.torque_modes().values())
                         == {p.TorqueMode.ON}, 50)
        assert not any(level == Level.ERROR for level in levels(r.core))
        if not config or jumped_a_queue:
            break
    if config:
        assert jumped_a_queue, "no estop in 5 found batches queued at the gateway"


def test_estop_brake_mode(rig):
    r = rig(estop_mode="brake")
    r.run(3)
    r.core.set_estop(True)
    r.core.cycle()
    assert set(r.emulator.torque_modes().values()) == {p.TorqueMode.BRAKE}


def test_watchdog_holds_when_commands_stop(rig):
    """Commands older than the watchdog: every drum holds where it is."""
    r = rig(watchdog_s=0.2)
    r.run(3)
    def arrived():  # the index drum at its target, the hand at rest
        return abs(r.emulator.truth()["drums"][INDEX_MCP] - 1.2) < 0.05 and at_rest(r)

    assert drive(r, pretensioned(), 2000, arrived)
    r.run(1)
    time.sleep(0.3)  # the commands go stale (the watchdog is wall time by design)
    r.run(5)  # stale: hold where it is
    held = r.emulator.truth()["drums"].copy()
    r.run(10)
    assert np.abs(r.emulator.truth()["drums"] - held).max() < 0.05


def test_dropped_and_corrupt_replies_are_survived_and_reported(rig):
    r = rig()
    r.run(3)
    r.emulator.faults.drop_rate = 0.2
    r.emulator.faults.corrupt_rate = 0.2
    r.emulator.faults.noise = True
    r.emulator.faults.echo = True
    r.run(30)
    assert any(level == Level.WARN for level in levels(r.core))
    assert sum(s.corrupt for s in r.core.states) > 0
    assert sum(s.timeouts for s in r.core.states) > 0
    r.emulator.faults.clear()
    for _ in range(80):  # servos in error are polled every 10 cycles; the window is 20
        r.run(1)
        if all(level == Level.OK for level in levels(r.core)):
            break
    assert all(level == Level.OK for level in levels(r.core))


def test_mute_servo_goes_to_error_and_recovers(rig):
    r = rig()
    r.run(3)
    r.emulator.faults.mute.add("index_pip_servo")
    r.run(6)
    i = HAND.servo_names.index("index_pip_servo")
    level, message = r.core.servo_level(i, time.monotonic())
    assert level == Level.ERROR and "in a row" in message
    assert sum(lv == Level.ERROR for lv in levels(r.core)) == 1
    r.emulator.faults.mute.clear()
    # polled every error_poll_every (10) cycles while in error
    assert run_until(r, lambda: r.core.servo_level(i, time.monotonic())[0] != Level.ERROR, 25)


def test_over_temperature_cut_off_reported_and_recovered(rig):
    """An overheated servo cuts out and is reported ERROR; it is re-enabled once cool."""
    r = rig(thermal_time_constant=0.5)
    r.run(3)
    r.emulator.overheat("middle_mcp_servo", 100.0)
    i = HAND.servo_names.index("middle_mcp_servo")
    # the cut-out comes with the plant's next step, the report with the next reading
    assert run_until(r, lambda: r.core.servo_level(i, time.monotonic())[0] == Level.ERROR, 50)
    level, message = r.core.servo_level(i, time.monotonic())
    assert level == Level.ERROR and "temperature" in message
    assert r.emulator.torque_modes()["middle_mcp_servo"] == p.TorqueMode.OFF
    assert run_until(r, lambda: r.emulator.torque_modes()["middle_mcp_servo"] == p.TorqueMode.ON
                     and r.core.servo_level(i, time.monotonic())[0] == Level.OK, 300)


def test_gateway_disappears_and_returns(rig):
    """A gateway that goes silent is one lost link per segment, however many batches it
    misses; every servo is in error meanwhile; when it answers again the bridge says so
    once per segment, with how long it was silent."""
    r = rig(link_timeout_s=0.05, link_lost_after_s=0.3)
    r.run(3)
    r.emulator.faults.gateway_down = True
    silent = time.monotonic()
    assert run_until(r, lambda: all(level == Level.ERROR for level in levels(r.core)), 60)
    r.run(5)
    assert r.core.links_lost == len(SERVO_MAP.segments)
    assert all("no answer from the gateway" in r.core.servo_level(i, time.monotonic())[1]
               for i in range(N))
    r.core.events.clear()
    r.emulator.faults.gateway_down = False
    back = time.monotonic()
    assert run_until(r, lambda: all(level in (Level.OK, Level.WARN) for level in levels(r.core))
                     and set(r.emulator.torque_modes().values()) == {p.TorqueMode.ON}, 40)
    r.run(5)
    messages = [m for _, m in r.core.events]
    recovered = [m for m in messages if "answers again" in m]
    assert len(recovered) == len(SERVO_MAP.segments), messages
    for m in recovered:  # "... after X s silent": at least the outage, at most until now
        seconds = float(m.split("after ")[1].split(" s")[0])
        assert back - silent - 0.1 <= seconds <= time.monotonic() - silent + 0.1, m
    assert not any("answering again" in m for m in messages), messages  # not per servo too
    assert r.core.links_lost == len(SERVO_MAP.segments)


def test_late_answers_on_a_loaded_host_are_not_lost_links(rig):
    """Answers that miss link_timeout_s (a host too busy to collect them in time) but keep
    coming are a healthy, slow link: no lost link counted, no servo in error."""
    r = rig()
    assert run_until(r, lambda: all(level == Level.OK for level in levels(r.core)), 20)
    # Each batch's answer now comes after the bridge gave up on it, and is found (stale)
    # by a later cycle: the gateway answers every batch, only late. link_timeout_s is 0.1
    # and the batch is collected a cycle after it was sent: 0.25 s late misses both.
    r.emulator.faults.answer_delay = 0.25
    stale = r.bus.stale_responses
    r.run(30)
    assert r.bus.stale_responses - stale > 10  # the answers did come, late
    assert r.core.links_lost == 0
    assert not any(level == Level.ERROR for level in levels(r.core)), [
        r.core.servo_level(i, time.monotonic()) for i in range(N)]
    assert not r.core.events


def test_can_fd_link(rig):
    """Over CAN-FD frames the finger moves and the estimates match the truth."""
    r = rig(fd=True)
    seen = {}
    assert drive(r, pretensioned(), 2000, lambda: on_truth(r, seen)), seen


def test_bus_off_reopens_the_bus(rig):
    """A controller reporting bus-off (BusState.ERROR) makes the bridge report the bus down and reopen it."""
    # As pcan, kvaser and others report it.
    import can
    from can.interfaces.virtual import VirtualBus

    class BusOffOnce(VirtualBus):
        fail = True

        @property
        def state(self):
            return can.BusState.ERROR if BusOffOnce.fail else can.BusState.ACTIVE

    r = rig()
    run_until(r, lambda: set(r.emulator.torque_modes().values()) == {p.TorqueMode.ON}, 5)
    reopens = r.core.bus_reopens
    r.bus._open_bus = lambda: BusOffOnce(channel=r.channel)
    r.bus.reopen()  # now on a controller that is bus-off
    r.core.cycle()
    r.core.cycle()
    assert r.core.bus_state == "down" and "bus-off" in r.core.bus_error
    assert r.core.servo_level(0, time.monotonic())[0] == Level.ERROR
    BusOffOnce.fail = False
    end = time.monotonic() + 30.0  # reopened every reopen_period_s (0.5 s): a wait on that
    while time.monotonic() < end and not (r.core.bus_state == "open" and r.core.bus_reopens
                                          > reopens and all(lv == Level.OK for lv in levels(r.core))):
        if not r.core.cycle():
            time.sleep(0.02)
    assert r.core.bus_state == "open" and r.core.bus_reopens > reopens
    assert all(lv == Level.OK for lv in levels(r.core))


def test_estimates_follow_the_emulators_truth_while_the_drums_move():
    """The emulated servo's current pays for the drum's inertia and drag as well as the
    tendon (MuJoCo actuator force), as a real motor's does. Polled every 15 ms of plant
    time through the emulated servos' own replies (no wall clock, deterministic) while the
    index drums sweep at up to ~1.6 rad/s, tensions and joint angles stay near the
    emulator's MuJoCo truth. Measured: 0.5-0.8 N and 0.04-0.06 rad rms; taking the current
    for tension was 5-8 N and 0.3-0.6 rad (a DIP at its limit), subtracting only the drum's
    own torque 2-3 N and 0.15-0.27 rad. At rest both agree within 0.1 N and 0.01 rad."""
    from hand_servo_bridge.bridge import BridgeCore
    from hand_servo_bridge.bus import Outcome, Result
    from hand_servo_bridge.servo_map import load_servo_map
    from hand_servo_emulator.emulator import HandEmulator

    servo_map = load_servo_map()
    emu = HandEmulator(HAND, servo_map, real_time=False)
    core = BridgeCore(HAND, servo_map, None)
    for servo in emu.servos:
        servo.write(0x24, bytes([p.TorqueMode.ON]))
    drums = [HAND.servo_names.index(f"index_{j}_servo") for j in ("mcp", "pip", "dip")]
    tendons = [HAND.tendon_names.index(f"index_{j}_tendon") for j in ("mcp", "pip", "dip")]
    joints = [HAND.joint_names.index(f"index_{j}") for j in ("mcp", "pip", "dip")]
    goals = pretensioned(0.3)
    goals[HAND.servo_names.index("index_abd_servo")] = 0.35
    moving, resting = [], []
    for k in range(400):
        t = 0.015 * k
        phase = np.pi * t + np.array([0.0, 1.0, 2.0])
        goals[drums] = np.array([0.9, 0.8, 0.7]) + np.array([0.5, 0.4, 0.3]) * np.sin(phase)
        if t > 4.5:
            goals[drums] = [1.0, 0.9, 0.8]
        with emu.lock:
            for i, servo in enumerate(emu.servos):
                servo.write(0x1E, p.encode_field("goal_position", servo.mount.to_servo(goals[i])))
        emu.advance(0.015)
        for i, servo in enumerate(emu.servos):
            command = p.decode_command(p.read_packet(servo.servo_id, p.ReplyRequest.MEMORY_42_59))
            reply = p.decode_reply(servo.handle(command, None))
            core._record(i, Result(command, Outcome.OK, reply), t, k)
        core._goal_sent[:] = goals  # what the bridge's cycle records of the goals it sent
        core._estimate(t)
        truth = emu.truth()
        error = np.concatenate([core.tensions[tendons] - truth["tensions"][tendons],
                                core.q[joints] - truth["joints"][joints]])
        if 0.5 < t < 4.5:
            moving.append(error)
        elif t > 5.5:
            resting.append(error)
    rms = np.sqrt(np.mean(np.square(moving), axis=0))
    assert rms[:3].max() < 1.5 and rms[3:].max() < 0.1, rms.round(3)
    rest = np.abs(resting).max(axis=0)
    assert rest[:3].max() < 0.1 and rest[3:].max() < 0.01, rest.round(3)


@pytest.mark.parametrize("baud", [115200, 460800])
def test_no_goal_before_a_reading_taken_after_the_enable(rig, baud):
    """After an enable (goal = present) the next goal waits for a reading sent after it (packets)."""
    # However many batches are queued: checked on the packets sent.
    r = rig(baud=baud)
    sent = []
    submit = r.bus.submit

    def record(batches, urgent=False):
        sent.append({s: [p.decode_command(x) for x in packets] for s, packets in batches.items()})
        return submit(batches, urgent)

    r.bus.submit = record
    drive(r, pretensioned(), 40)
    mount = r.core.map.servos[INDEX_MCP]

    def writes(batch, address):
        return any(c.is_long and c.address == address and
                   any(vid == mount.servo_id for vid, _ in c.entries)
                   for c in batch.get(mount.segment, []))

    enable = next(k for k, batch in enumerate(sent) if writes(batch, 0x24))
    goals = [k for k, batch in enumerate(sent) if writes(batch, 0x1E)]
    assert goals[0] == enable  # goal = present in the enabling batch
    # its reads (after the torque packet on the line) are collected `pipeline` cycles
    # later, after that cycle's plan: the next goal comes no earlier than the cycle after
    assert goals[1] >= enable + 1 + r.core.pipeline, (enable, goals[:3], r.core.pipeline)


def test_no_enable_after_estop_without_a_fresh_reading(rig):
    """Released while the gateway is too late to read, the bridge does not enable from old readings."""
    # A limp finger moves during an estop: the readings from before it are stale, recent as
    # they are (the release comes right after).
    r = rig(baud=460800)
    drive(r, pretensioned(), 40)
    r.emulator.faults.answer_delay = 1.0  # from now on no answer makes the bridge's wait
    r.core.set_estop(True)
    r.core.cycle()
    r.core.set_estop(False)
    r.run(3)
    assert set(r.emulator.torque_modes().values()) == {p.TorqueMode.OFF}
    r.emulator.faults.clear()
    assert run_until(r, lambda: set(r.emulator.torque_modes().values()) == {p.TorqueMode.ON}, 60)


def record_batches(r):
    """Every batch the bridge submits, decoded: [{segment: [Command, ...]}, ...]."""
    sent, submit = [], r.bus.submit

    def record(batches, urgent=False):
        sent.append({s: [p.decode_command(x) for x in packets] for s, packets in batches.items()})
        return submit(batches, urgent)

    r.bus.submit = record
    return sent


def torque_on_written(batch, mount):
    return any(c.is_long and c.address == 0x24 and (mount.servo_id, bytes([p.TorqueMode.ON]))
               in c.entries for c in batch.get(mount.segment, []))


def test_release_enables_only_from_readings_after_the_stop(rig):
    """A release does not enable from the estop batch's own reads, only from later ones."""
    # Those reads come right after the torque-off packet, before a limp finger has moved.
    r = rig()
    drive(r, pretensioned(), 40)
    sent = record_batches(r)
    r.core.set_estop(True)
    r.core.cycle()                     # estop (collected at once, reads included)
    r.core.set_estop(False)
    r.core.cycle()                     # planned from the estop batch's readings only
    assert not any(torque_on_written(sent[-1], m) for m in r.core.map.servos)
    assert run_until(r, lambda: set(r.emulator.torque_modes().values()) == {p.TorqueMode.ON}, 10)


def test_a_slow_cycle_rate_still_enables(rig):
    """Cycling at 20 Hz (`rate`, or a slow host) makes every reading older than the line
    time alone would: the servos are enabled all the same."""
    r = rig(baud=460800)
    for _ in range(30):
        r.core.cycle()
        time.sleep(0.05)
    assert set(r.emulator.torque_modes().values()) == {p.TorqueMode.ON}


def test_estop_does_not_re_enable_a_servo_that_cut_out_for_heat(rig):
    """An estop's torque write does not re-enable a heat cut-out: only a reading below resume does."""
    # Any torque write clears a servo's over-temperature flag, the estop's too: the bridge
    # remembers the cut-out.
    r = rig(thermal_time_constant=1000.0)  # it stays hot for the test
    drive(r, pretensioned(), 40)
    name = "index_mcp_servo"
    r.emulator.overheat(name, 90.0)
    i = HAND.servo_names.index(name)
    assert run_until(r, lambda: r.core.states[i].cut_out, 40)
    r.core.set_estop(True)
    r.run(5)
    sent = record_batches(r)
    r.core.set_estop(False)
    assert run_until(r, lambda: r.emulator.torque_modes()["middle_mcp_servo"] == p.TorqueMode.ON, 40)
    r.run(20)
    assert not any(torque_on_written(batch, r.core.map.servos[i]) for batch in sent)
    assert r.core.servo_level(i, time.monotonic())[0] == Level.ERROR


def test_slow_line_is_read_not_timed_out(rig):
    """At 9600 bit/s a full-hand batch takes 163 ms on the line, more than link_timeout:
    the wait counts from the batch's own line time, so every servo is read and the
    gateway's queue stays within the pipeline."""
    r = rig(baud=9600)
    assert run_until(r, lambda: all(s.read_at > 0 for s in r.core.states), 12)
    r.run(3)
    assert r.bus.stale_responses == 0
    assert max(len(line.queue) for line in r.gateway.lines.values()) <= r.core.pipeline
    assert not any(level == Level.ERROR for level in levels(r.core))
