#!/usr/bin/env python3
"""Writes the ROS 2 test bags of planecal's bag reader with independent writers: the `mcap`
package (MCAP storage, zstd and lz4 chunks) and `rosbags` (CDR serialization; the sqlite3
storage with its metadata.yaml). Run in a venv with `pip install mcap rosbags`:

    python tests/data/rosbag/make_bags.py

The recorded touch program replays the SCARA touches of tests/data/cli/touches.csv (simulated
touches on three known planes, see tests/data/cli/make_fixtures.py): for each touch the robot
approaches from a pose beside it, stops on contact, dwells, retracts and moves on; joint states
at 500 Hz with Gaussian encoder noise, one contact signal per touch. `truth.csv` holds, per
bag and event, the event time and the noise-free joints at it (and at the stop pose).
"""
import csv
import math
import random
import shutil
from pathlib import Path

from mcap.writer import CompressionType, Writer as McapWriter
from rosbags.rosbag2 import StoragePlugin, Writer as BagWriter
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

HERE = Path(__file__).resolve().parent
TOUCHES = HERE.parent / "cli" / "touches.csv"
JOINTS = ["link1", "link2", "link3"]  # the model's order; the log's columns are link3,link1,link2
RATE = 500.0
NOISE = 2e-6  # rad or m, one sigma
RESOLUTION = 1e-6  # encoder resolution (rad or m): readings are multiples of it
APPROACH, DWELL, RETRACT, MOVE = 0.15, 0.3, 0.1, 0.15
PLANE_PAUSE = 0.8  # extra pause between planes: `gap:1.0` separates them
CONTACT_LAG = 0.004  # the contact signal fires this long after the robot stops
T0 = 1_700_000_000_000_000_000  # ns since the epoch
IOSTATES = """
Digital[] digital_in_states
Digital[] digital_out_states
Digital[] flag_states
Analog[] analog_in_states
Analog[] analog_out_states
"""
DIGITAL = "uint8 pin\nbool state\n"
ANALOG = "uint8 pin\nfloat32 domain\nfloat32 state\n"

ts = get_typestore(Stores.ROS2_HUMBLE)
ts.register(get_types_from_msg(DIGITAL, "ur_msgs/msg/Digital"))
ts.register(get_types_from_msg(ANALOG, "ur_msgs/msg/Analog"))
ts.register(get_types_from_msg(IOSTATES, "ur_msgs/msg/IOStates"))
M = ts.types
Time = M["builtin_interfaces/msg/Time"]
Header = M["std_msgs/msg/Header"]


def load_touches():
    rows = []
    with open(TOUCHES) as f:
        lines = [l for l in f if not l.startswith("#")]
    for r in csv.DictReader(lines):
        q = [math.radians(float(r["link1"])), math.radians(float(r["link2"])), float(r["link3"]) * 1e-3]
        rows.append((r["plane"], q))
    return rows


def program(touches):
    """Key frames (t in s, q) of the touch program and the (stop time, plane, q) of each touch."""
    keys, stops = [], []
    t = 0.5
    side = lambda q: [q[0] + 0.03, q[1] - 0.03, q[2] - 0.01]
    keys.append((0.0, side(touches[0][1])))
    last_plane = touches[0][0]
    for plane, q in touches:
        if plane != last_plane:
            t += PLANE_PAUSE
            last_plane = plane
        keys.append((t, side(q)))
        t += APPROACH
        keys.append((t, q))
        stops.append((t, plane, q))
        t += DWELL
        keys.append((t, q))
        t += RETRACT
        keys.append((t, side(q)))
        t += MOVE
    keys.append((t, keys[-1][1]))
    return keys, stops, t


def at(keys, t):
    for (t0, q0), (t1, q1) in zip(keys, keys[1:]):
        if t0 <= t <= t1:
            w = 0.0 if t1 == t0 else (t - t0) / (t1 - t0)
            return [a + w * (b - a) for a, b in zip(q0, q1)]
    return list(keys[-1][1])


def stamp(ns):
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def joint_state(ns, names, pos, zero_stamp=False):
    st = Time(sec=0, nanosec=0) if zero_stamp else stamp(ns)
    import numpy as np

    return M["sensor_msgs/msg/JointState"](
        header=Header(stamp=st, frame_id=""),
        name=names,
        position=np.array(pos, dtype=np.float64),
        velocity=np.array([], dtype=np.float64),
        effort=np.array([], dtype=np.float64),
    )


def record(name, touches, rng, *, subsets=False, zero_stamps=False, extra_joint=False, flying=False, events=()):
    """The messages (topic, type, log time ns, message) of one recording, in time order."""
    keys, stops, end = program(touches)
    msgs, truth = [], []
    n = int(end * RATE)
    for k in range(n):
        t = k / RATE
        ns = T0 + round(t * 1e9)
        q = [round((v + rng.gauss(0.0, NOISE)) / RESOLUTION) * RESOLUTION for v in at(keys, t)]
        if subsets:
            msgs.append(("/joint_states", "sensor_msgs/msg/JointState", ns + 300_000, joint_state(ns, ["link2", "link1"], [q[1], q[0]])))
            msgs.append(("/joint_states", "sensor_msgs/msg/JointState", ns + 400_000, joint_state(ns + 100_000, ["link3"], [q[2]])))
        else:
            names, pos = list(JOINTS), list(q)
            if extra_joint:
                names.append("gripper")
                pos.append(0.0)
            msgs.append(("/joint_states", "sensor_msgs/msg/JointState", ns + 300_000, joint_state(ns, names, pos, zero_stamps)))
    contact_times = [(s + CONTACT_LAG, plane, q) for s, plane, q in stops]
    if flying:
        # One contact signal while the robot moves fast from the first touch to the next (on
        # the same plane): refused as moving, or interpolated under a loose tolerance.
        s, plane, _ = stops[0]
        te = s + DWELL + RETRACT + MOVE / 5
        contact_times.append((te, plane, at(keys, te)))
        contact_times.sort(key=lambda c: c[0])
    for te, plane, q in contact_times:
        ns = T0 + round(te * 1e9)
        truth.append((name, ns, plane, at(keys, te), q))
        for kind in events:
            msgs.extend(kind(ns, plane))
    msgs.sort(key=lambda m: m[2])
    return msgs, truth


def string_event(ns, plane):
    return [("/planecal/touch", "std_msgs/msg/String", ns + 200_000, M["std_msgs/msg/String"](data=plane))]


def bool_event(ns, plane):
    B = M["std_msgs/msg/Bool"]
    return [("/planecal/contact", "std_msgs/msg/Bool", ns + 200_000, B(data=True)),
            ("/planecal/contact", "std_msgs/msg/Bool", ns + 100_000_000, B(data=False))]


def empty_event(ns, plane):
    return [("/planecal/bump", "std_msgs/msg/Empty", ns + 200_000, M["std_msgs/msg/Empty"]())]


def plane_topic(ns, plane):
    return [("/planecal/plane", "std_msgs/msg/String", ns - 100_000_000, M["std_msgs/msg/String"](data=plane))]


def io_event(ns, plane):
    D, A = M["ur_msgs/msg/Digital"], M["ur_msgs/msg/Analog"]
    def io(state, t):
        msg = M["ur_msgs/msg/IOStates"](
            digital_in_states=[D(pin=p, state=(state and p == 4)) for p in range(8)],
            digital_out_states=[D(pin=0, state=False)], flag_states=[],
            analog_in_states=[A(pin=0, domain=1, state=0.5)], analog_out_states=[])
        return ("/io_states", "ur_msgs/msg/IOStates", t, msg)
    return [io(False, ns - 50_000_000), io(True, ns), io(True, ns + 50_000_000), io(False, ns + 150_000_000)]


def wrench_event(ns, plane):
    W, Wr, V = M["geometry_msgs/msg/WrenchStamped"], M["geometry_msgs/msg/Wrench"], M["geometry_msgs/msg/Vector3"]
    out = []
    # A 100 Hz force signal around the contact: rises to 25 N, with a chatter below 15 N.
    for k, fz in enumerate([0.5, 1.0, 25.0, 14.0, 24.0, 26.0, 25.0, 3.0, 0.5]):
        t = ns + (k - 2) * 10_000_000
        w = W(header=Header(stamp=stamp(t), frame_id="ft"), wrench=Wr(force=V(x=0.1, y=-0.2, z=fz), torque=V(x=0.0, y=0.0, z=0.0)))
        out.append(("/ft_sensor/wrench", "geometry_msgs/msg/WrenchStamped", t + 150_000, w))
    return out


def write_mcap(path, msgs, compression):
    with open(path, "wb") as f:
        w = McapWriter(f, chunk_size=64 * 1024, compression=compression)
        w.start(profile="ros2", library="planecal-test-generator")
        schemas, channels = {}, {}
        for topic, typ, _, _ in msgs:
            if typ not in schemas:
                text = ts.generate_msgdef(typ, ros_version=2)[0]
                schemas[typ] = w.register_schema(name=typ, encoding="ros2msg", data=text.encode())
            if topic not in channels:
                channels[topic] = w.register_channel(topic=topic, message_encoding="cdr", schema_id=schemas[typ])
        for seq, (topic, typ, ns, msg) in enumerate(msgs):
            w.add_message(channel_id=channels[topic], log_time=ns, publish_time=ns, data=bytes(ts.serialize_cdr(msg, typ)), sequence=seq)
        w.finish()


def write_sqlite(path, msgs):
    if path.exists():
        shutil.rmtree(path)
    with BagWriter(path, version=8, storage_plugin=StoragePlugin.SQLITE3) as w:
        conns = {}
        for topic, typ, ns, msg in msgs:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, typ, typestore=ts)
            w.write(conns[topic], ns, bytes(ts.serialize_cdr(msg, typ)))


def main():
    rng = random.Random(30)
    touches = load_touches()
    by_plane = {}
    for plane, q in touches:
        by_plane.setdefault(plane, []).append((plane, q))
    six = [t for p in by_plane.values() for t in p[:2]]
    three = [p[0] for p in by_plane.values()]
    truth = []
    msgs, tr = record("string_zstd.mcap", six, rng, extra_joint=True, flying=True, events=(string_event, bool_event, empty_event))
    write_mcap(HERE / "string_zstd.mcap", msgs, CompressionType.ZSTD)
    truth += tr
    msgs, tr = record("io_lz4.mcap", three, rng, subsets=True, events=(io_event, plane_topic))
    write_mcap(HERE / "io_lz4.mcap", msgs, CompressionType.LZ4)
    truth += tr
    msgs, tr = record("wrench_sqlite", three[:2], rng, zero_stamps=True, events=(wrench_event,))
    write_sqlite(HERE / "wrench_sqlite", msgs)
    truth += tr
    # Bad recordings, one touch each: a joint state stamped before the one ahead of it, joint
    # stamps 1 s ahead of the recorder's clock, and a contact topic that never fires.
    one = three[:1]
    msgs, _ = record("bad", one, rng, events=(string_event,))
    js = [k for k, m in enumerate(msgs) if m[0] == "/joint_states"]
    a, b = js[200], js[201]
    msgs[a], msgs[b] = (msgs[a][0], msgs[a][1], msgs[a][2], msgs[b][3]), (msgs[b][0], msgs[b][1], msgs[b][2], msgs[a][3])
    write_mcap(HERE / "bad_backwards.mcap", msgs, CompressionType.ZSTD)
    msgs, _ = record("bad", one, rng, events=(string_event,))
    for m in msgs:
        if m[0] == "/joint_states":
            m[3].header.stamp = stamp(m[2] + 1_000_000_000)
    write_mcap(HERE / "bad_skew.mcap", msgs, CompressionType.ZSTD)
    msgs, _ = record("bad", one, rng, events=(lambda ns, plane: [("/planecal/contact", "std_msgs/msg/Bool", ns, M["std_msgs/msg/Bool"](data=False))],))
    write_mcap(HERE / "bad_no_events.mcap", msgs, CompressionType.ZSTD)
    with open(HERE / "truth.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["bag", "time_ns", "plane", "link1", "link2", "link3", "stop_link1", "stop_link2", "stop_link3"])
        for name, ns, plane, q, stop in truth:
            w.writerow([name, ns, plane] + [repr(v) for v in q] + [repr(v) for v in stop])


if __name__ == "__main__":
    main()
