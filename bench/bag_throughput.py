"""Bag recording and replay throughput: hand_bag against a raw mcap Writer.

1. Live: a publisher process sends the demo's topic mix (sim state topics at 250 Hz,
   /clock at 1 kHz, /tf at 50 Hz, /diagnostics) plus a 30 Hz 640x480 RGB-D camera
   (rgb8 + 16UC1 depth + camera_info) for --seconds; `recorder_node` records everything
   over real DDS on loopback. Every published message must be in the bag.
2. Writer: the recorded messages, as bytes, are fed to our BagWriter and to a raw
   mcap Writer (same compression and chunk size) in this process: MB/s, msgs/s, ratio.
   Goal (issue 12): ours >= 0.7x raw.
3. Replay: `player_node --rate 0` plays the bag (as fast as possible): msgs/s.

    python bench/bag_throughput.py [--seconds 8] [--compression zstd]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

GOAL = 0.7

PUBLISHER = r'''
import struct, sys, time
import numpy as np
import hand_runtime as rt
from hand_runtime import messages

seconds = float(sys.argv[1])
rt.init(args=[])
node = rt.Node("bag_bench_source")
def js(names):
    m = rt.msg_type("sensor_msgs/msg/JointState")(name=names, position=np.zeros(len(names)),
        velocity=np.zeros(len(names)), effort=np.zeros(len(names)))
    return m
joints = [f"{f}_{j}" for f in ("thumb", "index", "middle", "ring", "little")
          for j in ("abd", "mcp", "pip", "dip")] + ["forearm_roll", "wrist_yaw", "wrist_pitch"]
w = rt.msg_type("geometry_msgs/msg/WrenchStamped")()
tf = rt.msg_type("tf2_msgs/msg/TFMessage")(transforms=[
    rt.msg_type("geometry_msgs/msg/TransformStamped")(child_frame_id=f"link{i}")
    for i in range(20)])
diag = rt.msg_type("diagnostic_msgs/msg/DiagnosticArray")(status=[
    rt.msg_type("diagnostic_msgs/msg/DiagnosticStatus")(name="hand_sim", message="ok")])
yy, xx = np.mgrid[0:480, 0:640]
def rgb(k):  # a smooth scene with a moving blob and sensor noise: compresses like a camera
    blob = np.exp(-(((xx - 200 - 8 * k) / 60.0) ** 2 + ((yy - 240) / 60.0) ** 2))
    base = np.stack([xx * 0.3, yy * 0.4, 120 + 100 * blob], -1)
    noise = np.random.default_rng(k).integers(0, 6, (480, 640, 3))
    return (base + noise).clip(0, 255).astype(np.uint8)
def depth(k):
    d = 900 + 0.5 * xx + 300 * np.exp(-(((xx - 200 - 8 * k) / 60.0) ** 2))
    return (d + np.random.default_rng(k).integers(0, 4, d.shape)).astype(np.uint16)
Image = rt.msg_type("sensor_msgs/msg/Image")
frames = [messages.serialize(Image(height=480, width=640, encoding="rgb8", step=1920,
          data=rgb(k).tobytes())) for k in range(4)]
depths = [messages.serialize(Image(height=480, width=640, encoding="16UC1", step=1280,
          data=depth(k).tobytes())) for k in range(4)]
info = messages.serialize(rt.msg_type("sensor_msgs/msg/CameraInfo")(width=640, height=480))
state = {"/hand/joint_states": messages.serialize(js(joints)),
         "/hand/actuator_states": messages.serialize(js([n + "_servo" for n in joints])),
         "/hand/tendon_forces": messages.serialize(js([n + "_tendon" for n in joints[:20]]))}
for f in ("thumb", "index", "middle", "ring", "little"):
    state[f"/hand/{f}/tip_wrench"] = messages.serialize(w)
types = {t: ("geometry_msgs/msg/WrenchStamped" if "wrench" in t else "sensor_msgs/msg/JointState")
         for t in state}
def pub(topic, type_name, depth):
    return node.create_publisher(rt.msg_type(type_name), topic, rt.QoSProfile(depth=depth))
pubs = {t: pub(t, types[t], 1000) for t in state}
clock_pub = pub("/clock", "rosgraph_msgs/msg/Clock", 1000)
tf_pub = pub("/tf", "tf2_msgs/msg/TFMessage", 1000)
diag_pub = pub("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", 100)
cam = {"/camera/rgb/image_raw": pub("/camera/rgb/image_raw", "sensor_msgs/msg/Image", 100),
       "/camera/depth_registered/image_raw": pub("/camera/depth_registered/image_raw",
                                                 "sensor_msgs/msg/Image", 100),
       "/camera/rgb/camera_info": pub("/camera/rgb/camera_info", "sensor_msgs/msg/CameraInfo", 100)}
every = [*pubs.values(), clock_pub, tf_pub, diag_pub, *cam.values()]
deadline = time.monotonic() + 60
while time.monotonic() < deadline and not all(p.get_subscription_count() for p in every):
    rt.spin_once(node, timeout_sec=0.05)
print("READY", flush=True)
time.sleep(1.0)
tf_bytes, diag_bytes = messages.serialize(tf), messages.serialize(diag)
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
clock_tpl = messages.serialize(rt.msg_type("rosgraph_msgs/msg/Clock")())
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
time.sleep(1.0)  # let reliable delivery finish before the writers go
print("COUNTS", repr(counts), elapsed, flush=True)
node.destroy_node()
rt.shutdown()
'''


def write_ours(path: Path, msgs: list, topics: dict, compression: str) -> float:
    from hand_bag.bag_writer import BagWriter
    t0 = time.perf_counter()
    w = BagWriter(path, compression=compression)
    for name, t in topics.items():
        w.add_topic(name, t.type, t.qos, type_hash=t.type_hash,
                    message_definition=t.schema_text)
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
                t.type, "ros2msg", t.schema_text.encode()))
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

        print("== replay: player_node --rate 0 (no subscriber), and BagReader alone")
        t0 = time.perf_counter()
        n = sum(1 for _ in BagReader(bag).messages())
        dt = time.perf_counter() - t0
        print(f"  BagReader            {n / dt:9.0f} msgs/s ({n} messages)")
        play = subprocess.run([sys.executable, "-m", "hand_bag.player_node", str(bag),
                               "--rate", "0"], capture_output=True, text=True, timeout=300)
        played = [ln for ln in (play.stdout + play.stderr).splitlines() if "played" in ln]
        print(f"  player_node          {played[-1].split(']: ')[-1] if played else play.stderr}")
        ok = not lost and ratio >= GOAL
        if not ok:
            print(rec_out[-1500:])
        return 0 if ok else 1
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
