"""Bag recording and replay throughput: hand_bag against a raw mcap Writer.

1. Live: a publisher process sends the demo's topic mix (sim state topics at 250 Hz,
   /clock at 1 kHz, /tf at 50 Hz, /diagnostics) plus a 30 Hz 640x480 RGB-D camera
   (rgb8 + 16UC1 depth + camera_info) for --seconds; `recorder_node` records everything
   over real DDS on loopback. Every published message must be in the bag.
2. Writer: the recorded messages, as bytes, are fed to our BagWriter and to a raw
   mcap Writer (same compression and chunk size) in this process: MB/s, msgs/s, ratio.
   Goal (issue 12): ours >= 0.7x raw. Ours also syncs to disk and rewrites
   metadata.yaml on every flush (power-cut safety), so the live recorder's cost is in
   part 1.
3. Reading: our BagReader (the mcap library's indexed, time-ordered reader) against the
   raw mcap reader, msgs/s and ratio; then `player_node --rate 0` plays the bag (as fast
   as possible): msgs/s.
4. Replay timing: a bag with the sim's schedule (250 Hz, 2 ms apart) played by
   player_node and recorded again by recorder_node: the worst publish time and the p99
   log time off schedule, against a 5 ms budget (a loaded machine shows in them).

Both ends run on rclpy (the PyPI wheels, Fast DDS on the loopback profile).

    python bench/bag_throughput.py [--seconds 8] [--compression zstd]
"""

from __future__ import annotations

import argparse
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# A domain of its own: other processes on this machine must not add to what is counted.
os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 99)))
from hand_runtime.loopback import apply_loopback_default  # noqa: E402

apply_loopback_default()  # this process's children (publisher, recorder, player) too

GOAL = 0.7

PUBLISHER = r'''
import struct, sys, time
import rclpy
from rclpy.duration import Duration
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TransformStamped, WrenchStamped
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState
from tf2_msgs.msg import TFMessage
import numpy as np

seconds = float(sys.argv[1])
rclpy.init(args=[])
node = rclpy.create_node("bag_bench_source")
def js(names):
    zeros = [0.0] * len(names)
    return JointState(name=names, position=zeros, velocity=zeros, effort=zeros)
joints = [f"{f}_{j}" for f in ("thumb", "index", "middle", "ring", "little")
          for j in ("abd", "mcp", "pip", "dip")] + ["forearm_roll", "wrist_yaw", "wrist_pitch"]
tf = TFMessage(transforms=[TransformStamped(child_frame_id=f"link{i}") for i in range(20)])
diag = DiagnosticArray(status=[DiagnosticStatus(name="hand_sim", message="ok")])
yy, xx = np.mgrid[0:480, 0:640]
def rgb(k):  # a smooth scene with a moving blob and sensor noise: compresses like a camera
    blob = np.exp(-(((xx - 200 - 8 * k) / 60.0) ** 2 + ((yy - 240) / 60.0) ** 2))
    base = np.stack([xx * 0.3, yy * 0.4, 120 + 100 * blob], -1)
    noise = np.random.default_rng(k).integers(0, 6, (480, 640, 3))
    return (base + noise).clip(0, 255).astype(np.uint8)
def depth(k):
    d = 900 + 0.5 * xx + 300 * np.exp(-(((xx - 200 - 8 * k) / 60.0) ** 2))
    return (d + np.random.default_rng(k).integers(0, 4, d.shape)).astype(np.uint16)
frames = [serialize_message(Image(height=480, width=640, encoding="rgb8", step=1920,
          data=rgb(k).tobytes())) for k in range(4)]
depths = [serialize_message(Image(height=480, width=640, encoding="16UC1", step=1280,
          data=depth(k).tobytes())) for k in range(4)]
info = serialize_message(CameraInfo(width=640, height=480))
state = {"/hand/joint_states": serialize_message(js(joints)),
         "/hand/actuator_states": serialize_message(js([n + "_servo" for n in joints])),
         "/hand/tendon_forces": serialize_message(js([n + "_tendon" for n in joints[:20]]))}
for f in ("thumb", "index", "middle", "ring", "little"):
    state[f"/hand/{f}/tip_wrench"] = serialize_message(WrenchStamped())
def pub(topic, cls, depth):
    return node.create_publisher(cls, topic, QoSProfile(depth=depth))
pubs = {t: pub(t, WrenchStamped if "wrench" in t else JointState, 1000) for t in state}
clock_pub = pub("/clock", Clock, 1000)
tf_pub = pub("/tf", TFMessage, 1000)
diag_pub = pub("/diagnostics", DiagnosticArray, 100)
cam = {"/camera/rgb/image_raw": pub("/camera/rgb/image_raw", Image, 100),
       "/camera/depth_registered/image_raw": pub("/camera/depth_registered/image_raw",
                                                 Image, 100),
       "/camera/rgb/camera_info": pub("/camera/rgb/camera_info", CameraInfo, 100)}
every = [*pubs.values(), clock_pub, tf_pub, diag_pub, *cam.values()]
deadline = time.monotonic() + 60
while time.monotonic() < deadline and not all(p.get_subscription_count() for p in every):
    rclpy.spin_once(node, timeout_sec=0.05)
print("READY", flush=True)
time.sleep(1.0)
tf_bytes, diag_bytes = serialize_message(tf), serialize_message(diag)
def stamped(data, ns):  # every message distinct: its header stamp (bytes 4..12) moves
    b = bytearray(data)
    b[4:12] = struct.pack("<iI", *divmod(ns, 1_000_000_000))
    return bytes(b)
counts = {}
def send(topic, p, data):
    p.publish(data)
    counts[topic] = counts.get(topic, 0) + 1
start = time.monotonic_ns()
tick, frame, next_frame = 0, 0, 0.0
clock_tpl = serialize_message(Clock())
while True:
    due = start + tick * 1_000_000
    now = time.monotonic_ns()
    if due > now:
        time.sleep((due - now) / 1e9)
    if due - start >= seconds * 1e9:
        break
    send("/clock", clock_pub, stamped(clock_tpl, tick * 1_000_000))
    if tick % 4 == 0:
        for t, p in pubs.items():
            send(t, p, stamped(state[t], tick * 1_000_000))
    if tick % 20 == 0:
        send("/tf", tf_pub, tf_bytes)
    if tick % 1000 == 0:
        send("/diagnostics", diag_pub, diag_bytes)
    if tick >= next_frame:  # 30 Hz
        next_frame += 1000 / 30
        k = frame % 4
        frame += 1
        send("/camera/rgb/image_raw", cam["/camera/rgb/image_raw"], stamped(frames[k], tick * 1_000_000))
        send("/camera/depth_registered/image_raw", cam["/camera/depth_registered/image_raw"],
             stamped(depths[k], tick * 1_000_000))
        send("/camera/rgb/camera_info", cam["/camera/rgb/camera_info"], stamped(info, tick * 1_000_000))
    tick += 1
elapsed = (time.monotonic_ns() - start) / 1e9
for p in every:  # reliable delivery finishes before the writers go
    p.wait_for_all_acked(Duration(seconds=10))
print("COUNTS", repr(counts), elapsed, flush=True)
node.destroy_node()
rclpy.shutdown()
'''


def write_ours(path: Path, msgs: list, topics: dict, compression: str) -> float:
    from hand_bag.bag_writer import BagWriter
    t0 = time.perf_counter()
    w = BagWriter(path, compression=compression)
    for name, t in topics.items():
        w.add_topic(name, t.type, t.qos, type_hash=t.type_hash,
                    message_definition=t.schema_text, schema_encoding=t.schema_encoding)
    for m in msgs:
        w.write(m.topic, m.data, m.log_time, m.publish_time)
    w.close()
    return time.perf_counter() - t0


def write_raw(path: Path, msgs: list, topics: dict, compression: str) -> float:
    from mcap.writer import CompressionType, Writer
    kind = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
            "none": CompressionType.NONE}[compression]
    t0 = time.perf_counter()
    with open(path, "wb") as f:
        w = Writer(f, compression=kind)
        w.start(profile="ros2", library="raw")
        ids = {}
        for name, t in topics.items():
            ids[name] = w.register_channel(name, "cdr", w.register_schema(
                t.type, t.schema_encoding, t.schema_text.encode()))
        for i, m in enumerate(msgs):
            w.add_message(ids[m.topic], m.log_time, m.data, m.publish_time, i)
        w.finish()
    return time.perf_counter() - t0


def compare_writers(work: Path, label: str, msgs: list, topics: dict,
                    compression: str) -> float:
    """Median of 3 interleaved runs each (so load changes hit both alike); ours/raw."""
    writers = {"raw mcap Writer": write_raw, "hand_bag BagWriter": write_ours}
    times: dict[str, list[float]] = {name: [] for name in writers}
    for i in range(3):
        for name, fn in writers.items():
            out = work / f"{name.split()[0]}_{i}"
            times[name].append(fn(out, msgs, topics, compression))
            shutil.rmtree(out) if out.is_dir() else out.unlink()
    results = {name: sorted(t)[1] for name, t in times.items()}
    mb = sum(len(m.data) for m in msgs) / 1e6
    print(f"  {label}: {len(msgs)} messages, {mb:.1f} MB")
    for name, t in results.items():
        print(f"    {name:<20} {mb / t:8.1f} MB/s  {len(msgs) / t:9.0f} msgs/s")
    ratio = results["raw mcap Writer"] / results["hand_bag BagWriter"]
    print(f"    ratio ours/raw = {ratio:.2f} (goal >= {GOAL}): "
          f"{'OK' if ratio >= GOAL else 'BELOW GOAL'}")
    return ratio


def compare_readers(bag: Path, files: list[Path]) -> float:
    """Median of 3 interleaved passes: every message of the bag through our BagReader and
    through the mcap library's own reader (per file, log-time order); ours/raw."""
    from mcap.reader import make_reader

    from hand_bag.bag_reader import BagReader

    def ours() -> int:
        return sum(1 for _ in BagReader(bag).messages())

    def raw() -> int:
        n = 0
        for file in files:
            with open(file, "rb") as f:
                n += sum(1 for _ in make_reader(f).iter_messages(log_time_order=True))
        return n
    times: dict[str, list[float]] = {"raw mcap reader": [], "hand_bag BagReader": []}
    counts = {}
    for _ in range(3):
        for name, fn in (("raw mcap reader", raw), ("hand_bag BagReader", ours)):
            t0 = time.perf_counter()
            counts[name] = fn()
            times[name].append(time.perf_counter() - t0)
    results = {name: sorted(t)[1] for name, t in times.items()}
    for name, t in results.items():
        print(f"    {name:<20} {counts[name] / t:9.0f} msgs/s ({counts[name]} messages)")
    return results["raw mcap reader"] / results["hand_bag BagReader"]


TIMING_BUDGET_MS = 5.0


def replay_timing(work: Path) -> tuple[float, float]:
    """Play a bag with the sim's timing (JointState and WrenchStamped at 250 Hz, 2 ms
    apart) while recorder_node records it again; how far the messages are off the bag's
    schedule, ms: (worst publish time, the player's DDS write stamp; p99 of log time,
    the recording's receive time). Each is measured against the typical (median) offset."""
    import numpy as np
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from hand_bag.bag_reader import BagReader
    from hand_bag.bag_writer import BagWriter

    source, again = work / "timing_source", work / "timing_again"
    qos = [{"history": "keep_last", "depth": 10, "reliability": "reliable",
            "durability": "volatile"}]
    writer = BagWriter(source)
    writer.add_topic("/hand/joint_states", "sensor_msgs/msg/JointState", qos)
    writer.add_topic("/hand/index/tip_wrench", "geometry_msgs/msg/WrenchStamped", qos)
    state = serialize_message(JointState(name=[f"j{i}" for i in range(23)],
                                         position=[0.0] * 23))
    wrench = serialize_message(WrenchStamped())
    t0, schedule = 1_700_000_000_000_000_000, []
    for i in range(500):
        for topic, data, t in (("/hand/joint_states", state, t0 + i * 4_000_000),
                               ("/hand/index/tip_wrench", wrench, t0 + i * 4_000_000 + 2_000_000)):
            writer.write(topic, data, t, t)
            schedule.append(t)
    writer.close()
    rec = subprocess.Popen([sys.executable, "-m", "hand_bag.recorder_node", "-o", str(again),
                            "/hand/joint_states", "/hand/index/tip_wrench",
                            "--progress-period", "0"],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        subprocess.run([sys.executable, "-m", "hand_bag.player_node", str(source),
                        "--wait-for-subscribers", "30"], capture_output=True, timeout=120)
        time.sleep(0.5)
    finally:
        rec.send_signal(2)
        rec.communicate(timeout=60)
    got = sorted(BagReader(again).messages(), key=lambda m: m.publish_time)
    if len(got) != len(schedule):
        print(f"  recorded {len(got)} of {len(schedule)} messages")
        return float("inf"), float("inf")
    orig = np.array(schedule, dtype=np.int64)

    def off_schedule(stamps: list[int]) -> np.ndarray:
        offset = np.array(stamps, dtype=np.int64) - orig
        return np.abs(offset - np.median(offset)) / 1e6
    sent = off_schedule([m.publish_time for m in got]).max()
    logged = float(np.percentile(off_schedule([m.log_time for m in got]), 99))
    for what, ms in (("publish time, worst", sent), ("log time, p99", logged)):
        print(f"    {what:<20} {ms:6.2f} ms off schedule (budget {TIMING_BUDGET_MS} ms): "
              f"{'OK' if ms < TIMING_BUDGET_MS else 'OVER BUDGET'}")
    return sent, logged


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=8.0, help="live recording length")
    ap.add_argument("--compression", default="zstd", choices=["zstd", "lz4", "none"])
    args = ap.parse_args()
    from hand_bag.bag_reader import BagReader

    work = Path(tempfile.mkdtemp(prefix="bag_bench_"))
    bag = work / "live"
    try:
        rec = subprocess.Popen([sys.executable, "-m", "hand_bag.recorder_node", "-o", str(bag),
                                "--compression", args.compression, "--progress-period", "2",
                                "-x", "^/rosout$"],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        src = subprocess.run([sys.executable, "-c", PUBLISHER, str(args.seconds)],
                             capture_output=True, text=True, timeout=args.seconds + 120)
        time.sleep(1.0)
        rec.send_signal(2)
        rec_out = rec.communicate(timeout=60)[0]
        line = [ln for ln in src.stdout.splitlines() if ln.startswith("COUNTS")]
        if src.returncode or not line:
            print("publisher failed:", src.stdout[-2000:], src.stderr[-2000:])
            return 1
        _, counts_text, elapsed = line[0].split(" ", 1)[0], *line[0].split(" ", 1)[1].rsplit(" ", 1)
        sent = eval(counts_text)  # noqa: S307 - our own child's repr of a dict of ints
        reader = BagReader(bag)
        msgs = list(reader.messages())
        got: dict[str, int] = {}
        for m in msgs:
            got[m.topic] = got.get(m.topic, 0) + 1
        lost = {t: n - got.get(t, 0) for t, n in sent.items() if got.get(t, 0) != n}
        total_bytes = sum(len(m.data) for m in msgs if m.topic in sent)
        total_msgs = sum(sent.values())
        span = float(elapsed)
        print("== live recording over DDS (publisher process -> recorder_node process)")
        for t in sorted(sent):
            print(f"  {t:<38} sent {sent[t]:>6}  recorded {got.get(t, 0):>6}")
        print(f"  offered {total_msgs / span:.0f} msg/s, {total_bytes / 1e6 / span:.1f} MB/s "
              f"for {span:.1f} s; lost messages: {sum(lost.values())} {lost or ''}")
        print(f"  bag: {sum(f.stat().st_size for f in reader.files) / 1e6:.1f} MB on disk "
              f"({args.compression})")

        print("== writer: the same bytes into hand_bag's BagWriter and a raw mcap Writer")
        topics = dict(reader.topics)
        small = [m for m in msgs if not m.topic.startswith("/camera/")]
        ratio = min(compare_writers(work, "demo mix + RGB-D", msgs, topics, args.compression),
                    compare_writers(work, "demo mix alone", small, topics, args.compression))

        print("== reading: BagReader (indexed, time-ordered) against the raw mcap reader")
        read_ratio = compare_readers(bag, reader.files)
        print("== replay: player_node --rate 0 (no subscriber)")
        play = subprocess.run([sys.executable, "-m", "hand_bag.player_node", str(bag),
                               "--rate", "0"], capture_output=True, text=True, timeout=300)
        played = [ln for ln in (play.stdout + play.stderr).splitlines() if "played" in ln]
        print(f"  player_node          {played[-1].split(']: ')[-1] if played else play.stderr}")
        print("== replay timing: player_node plays the sim's schedule, recorder_node records it")
        sent, logged = replay_timing(work)
        print(f"ratios: writer ours/raw {ratio:.2f} (goal >= {GOAL}), reader ours/raw "
              f"{read_ratio:.2f}, timing budget/worst publish {TIMING_BUDGET_MS / sent:.2f}, "
              f"budget/p99 log {TIMING_BUDGET_MS / logged:.2f} (goal >= 1)")
        ok = not lost and ratio >= GOAL
        if not ok:
            print(rec_out[-1500:])
        return 0 if ok else 1
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
