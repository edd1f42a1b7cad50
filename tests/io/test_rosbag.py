"""ROS 2 bag reading (rosbags): JointState commands, PointStamped tracks, errors named."""

import numpy as np
import pytest

pytest.importorskip("rosbags")

from rosbags.rosbag2 import Writer  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from thomas.errors import InputError  # noqa: E402
from thomas.io.rosbag import read_bag  # noqa: E402
from thomas.selfdetect.recording import load_recording  # noqa: E402


def write_bag(path, n_frames=30):
    store = get_typestore(Stores.ROS2_HUMBLE)
    types = store.types
    Time, Header = types["builtin_interfaces/msg/Time"], types["std_msgs/msg/Header"]
    JointState = types["sensor_msgs/msg/JointState"]
    Point, PointStamped = types["geometry_msgs/msg/Point"], types["geometry_msgs/msg/PointStamped"]

    def header(t, frame=""):
        return Header(stamp=Time(sec=int(t), nanosec=int(round((t % 1) * 1e9))), frame_id=frame)

    with Writer(path, version=8) as writer:
        commands = writer.add_connection("/thomas/commands", JointState.__msgtype__, typestore=store)
        tracks = writer.add_connection("/thomas/tracks", PointStamped.__msgtype__, typestore=store)
        for t in (0.2, 0.7):
            message = JointState(header=header(t), name=["j0", "j1"], position=np.array([0.1, -0.2]),
                                 velocity=np.zeros(0), effort=np.zeros(0))
            writer.write(commands, int(t * 1e9), store.serialize_cdr(message, JointState.__msgtype__))
        for i in range(n_frames):
            t = i / 30
            for name in ("a", "b"):
                message = PointStamped(header=header(t, name), point=Point(x=float(i), y=2.0, z=0.0))
                writer.write(tracks, int(t * 1e9) + 1, store.serialize_cdr(message, PointStamped.__msgtype__))


def test_reads_joint_states_and_points(tmp_path):
    bag = tmp_path / "bag"
    write_bag(bag)
    commands, tracks = read_bag(bag, commands_topic="/thomas/commands", tracks_topic="/thomas/tracks")
    assert commands["joint"].tolist() == ["j0", "j1", "j0", "j1"]
    assert commands["t"].tolist() == pytest.approx([0.2, 0.2, 0.7, 0.7])
    assert len(tracks) == 60 and set(tracks["feature"]) == {"a", "b"}
    again = load_recording(bag)
    assert len(again.tracks) == 60


def test_missing_topic_is_named(tmp_path):
    bag = tmp_path / "bag"
    write_bag(bag)
    with pytest.raises(InputError, match="no topic '/cmd'"):
        read_bag(bag, commands_topic="/cmd", tracks_topic="/thomas/tracks")
