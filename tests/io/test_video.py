"""Frame sources: video files (imageio-ffmpeg), MCAP image topics (JSON and ROS 2), ROS 2 bags; errors named."""

import base64
import io
import json

import numpy as np
import pytest

from thomas.errors import InputError
from thomas.io.video import BagImages, McapImages, VideoFile, block_mean, open_frames, to_grey

FPS = 25.0


def pattern(k: int, height: int = 48, width: int = 64) -> np.ndarray:
    """A smooth grey gradient with a bright square that moves 2 px per frame (H.264 keeps it nearly exact)."""
    y, x = np.mgrid[:height, :width]
    frame = (60 + 100 * x / width + 40 * y / height).astype(np.uint8)
    frame[10:26, 2 * k % (width - 16) : 2 * k % (width - 16) + 16] = 220
    return frame


def write_video(path, frames, fps=FPS):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    lossless = ["-crf", "0", "-pix_fmt", "yuv444p"]
    writer = imageio_ffmpeg.write_frames(str(path), (frames[0].shape[1], frames[0].shape[0]), fps=fps,
                                         pix_fmt_in="gray", quality=None, macro_block_size=1,
                                         output_params=lossless if str(path).endswith(".mkv") else ["-crf", "12"],
                                         ffmpeg_log_level="error")
    writer.send(None)
    for frame in frames:
        writer.send(np.ascontiguousarray(frame))
    writer.close()


@pytest.fixture(scope="module")
def video_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("video") / "clip.mkv"
    write_video(path, [pattern(k) for k in range(50)])
    return path


def test_video_round_trip_times_and_pixels(video_path):
    source = VideoFile(video_path)
    assert (source.info.width, source.info.height, source.info.fps) == (64, 48, FPS)
    frames = list(source)
    assert len(frames) == 50
    assert [t for t, _ in frames] == pytest.approx([k / FPS for k in range(50)])
    for k, (_, frame) in enumerate(frames):
        # lossless x264 of grey through YUV and back: off by the limited-range rounding only
        assert np.abs(frame.astype(int) - pattern(k)).max() <= 2


def test_video_downscale_is_the_block_mean(video_path):
    full = [frame for _, frame in VideoFile(video_path)]
    half = [frame for _, frame in VideoFile(video_path, downscale=2)]
    assert half[0].shape == (24, 32)
    for a, b in zip(full, half):
        assert np.abs(block_mean(a, 2).astype(int) - b).max() <= 2


def test_truncated_junk_and_missing_videos_are_input_errors(video_path, tmp_path):
    data = video_path.read_bytes()
    truncated = tmp_path / "truncated.mkv"
    truncated.write_bytes(data[: len(data) * 2 // 3])
    with pytest.raises(InputError, match="truncated|corrupt|cannot read|ffmpeg"):
        list(VideoFile(truncated))
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"not a video" * 100)
    with pytest.raises(InputError, match="not a video file"):
        VideoFile(junk)
    with pytest.raises(InputError, match="no such video file"):
        VideoFile(tmp_path / "missing.mp4")
    with pytest.raises(InputError, match="downscale"):
        VideoFile(video_path, downscale=0)


def test_corrupt_packets_stop_with_an_input_error(tmp_path):
    path = tmp_path / "clip.mp4"
    write_video(path, [pattern(k, 96, 128) for k in range(120)])
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 3000] = bytes(3000)
    broken = tmp_path / "broken.mp4"
    broken.write_bytes(bytes(data))
    with pytest.raises(InputError, match="broken.mp4"):
        list(VideoFile(broken))


def test_grey_conversion_and_block_mean():
    rgb = np.zeros((2, 4, 3), np.uint8)
    rgb[..., 0] = 200
    rgb[..., 2] = 100
    assert (to_grey(rgb) == round(0.299 * 200 + 0.114 * 100)).all()
    frame = np.arange(16, dtype=np.uint8).reshape(4, 4)
    np.testing.assert_array_equal(block_mean(frame, 2), [[2, 4], [10, 12]])  # means 2.5 -> 2, 4.5 -> 4 (even)


# --- MCAP ----------------------------------------------------------------------------------------

def _jpeg(frame) -> bytes:
    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(frame).save(buffer, format="PNG")  # lossless, any format PIL reads
    return buffer.getvalue()


def write_json_mcap(path, n=20, topic="/cam"):
    pytest.importorskip("mcap")
    from mcap.writer import Writer

    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start()
        compressed = writer.register_schema("foxglove.CompressedImage", "jsonschema", b"{}")
        raw = writer.register_schema("foxglove.RawImage", "jsonschema", b"{}")
        channel = writer.register_channel(topic, "json", compressed)
        raw_channel = writer.register_channel("/raw", "json", raw)
        command_schema = writer.register_schema("thomas.MotorCommand", "jsonschema", b"{}")
        other = writer.register_channel("/thomas/commands", "json", command_schema)
        for k in range(n):
            t_ns = int(1_700_000_000e9) + int(k * 1e9 / FPS)
            frame = pattern(k)
            writer.add_message(channel, log_time=t_ns, publish_time=t_ns, data=json.dumps(
                {"format": "png", "data": base64.b64encode(_jpeg(frame)).decode()}).encode())
            rgb = np.repeat(frame[..., None], 3, axis=2)
            writer.add_message(raw_channel, log_time=t_ns, publish_time=t_ns, data=json.dumps(
                {"width": 64, "height": 48, "step": 192, "encoding": "rgb8",
                 "data": base64.b64encode(rgb.tobytes()).decode()}).encode())
        writer.add_message(other, log_time=0, publish_time=0, data=b'{"t": 0, "joint": "a", "target": 0}')
        writer.finish()


def test_mcap_json_compressed_and_raw_images(tmp_path):
    path = tmp_path / "run.mcap"
    write_json_mcap(path)
    for topic in ("/cam", "/raw"):
        source = McapImages(path, topic)
        assert source.info.fps == pytest.approx(FPS, rel=1e-6)
        assert (source.info.width, source.info.height) == (64, 48)
        frames = list(source)
        assert len(frames) == 20 and source.first_time_s == pytest.approx(1.7e9)
        for k, (t, frame) in enumerate(frames):
            assert t == pytest.approx(1.7e9 + k / FPS, abs=1e-6)
            np.testing.assert_array_equal(frame, pattern(k))


def test_mcap_missing_topic_and_wrong_schema_are_named(tmp_path):
    path = tmp_path / "run.mcap"
    write_json_mcap(path)
    with pytest.raises(InputError, match="no topic '/nope'; topics: /cam, /raw, /thomas/commands"):
        McapImages(path, "/nope")
    with pytest.raises(InputError, match="not an image"):
        McapImages(path, "/thomas/commands")
    with pytest.raises(InputError, match="--image-topic"):
        open_frames(path)


def test_mcap_corrupt_image_names_the_message(tmp_path):
    pytest.importorskip("mcap")
    from mcap.writer import Writer

    path = tmp_path / "bad.mcap"
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start()
        channel = writer.register_channel("/cam", "json", writer.register_schema("foxglove.CompressedImage",
                                                                                 "jsonschema", b"{}"))
        for k in range(3):
            data = _jpeg(pattern(k)) if k != 2 else b"\x89PNG broken"
            writer.add_message(channel, log_time=k * 40_000_000, publish_time=0, data=json.dumps(
                {"format": "png", "data": base64.b64encode(data).decode()}).encode())
        writer.finish()
    with pytest.raises(InputError, match="message 3: corrupt compressed image"):
        list(McapImages(path, "/cam"))


def test_mcap_ros2_image_messages(tmp_path):
    pytest.importorskip("mcap_ros2")
    from mcap_ros2.writer import Writer

    separator = "=" * 80 + "\n"
    msgdef = ("std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\n"
              "uint32 step\nuint8[] data\n" + separator + "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\n"
              "string frame_id\n" + separator + "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n")
    path = tmp_path / "ros.mcap"
    with open(path, "wb") as stream:
        writer = Writer(stream)
        schema = writer.register_msgdef("sensor_msgs/msg/Image", msgdef)
        for k in range(10):
            frame = pattern(k)
            t_ns = int(k * 1e9 / FPS)
            writer.write_message("/camera/image", schema, {
                "header": {"stamp": {"sec": t_ns // 10**9, "nanosec": t_ns % 10**9}, "frame_id": "cam"},
                "height": 48, "width": 64, "encoding": "bgr8", "is_bigendian": 0, "step": 64 * 3,
                "data": np.repeat(frame[..., None], 3, axis=2).tobytes()}, log_time=t_ns, publish_time=t_ns)
        writer.finish()
    frames = list(McapImages(path, "/camera/image"))
    assert len(frames) == 10
    for k, (_, frame) in enumerate(frames):
        np.testing.assert_array_equal(frame, pattern(k))


# --- ROS 2 bags -----------------------------------------------------------------------------------

def write_image_bag(path, n=12, compressed=False):
    pytest.importorskip("rosbags")
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    types = store.types
    Time, Header = types["builtin_interfaces/msg/Time"], types["std_msgs/msg/Header"]
    kind = "sensor_msgs/msg/CompressedImage" if compressed else "sensor_msgs/msg/Image"
    Message = types[kind]
    with Writer(path, version=8) as writer:
        connection = writer.add_connection("/camera", kind, typestore=store)
        for k in range(n):
            t = 3.0 + k / FPS
            header = Header(stamp=Time(sec=int(t), nanosec=int(round((t % 1) * 1e9))), frame_id="cam")
            frame = pattern(k)
            if compressed:
                message = Message(header=header, format="png", data=np.frombuffer(_jpeg(frame), np.uint8))
            else:
                message = Message(header=header, height=48, width=64, encoding="mono8", is_bigendian=0, step=64,
                                  data=frame.ravel())
            writer.write(connection, int(t * 1e9), store.serialize_cdr(message, kind))


@pytest.mark.parametrize("compressed", [False, True])
def test_bag_images(tmp_path, compressed):
    bag = tmp_path / "bag"
    write_image_bag(bag, compressed=compressed)
    source = open_frames(bag, "/camera", downscale=2)
    assert isinstance(source, BagImages) and source.info.fps == pytest.approx(FPS, rel=1e-6)
    frames = list(source)
    assert len(frames) == 12 and frames[0][0] == pytest.approx(3.0)
    for k, (_, frame) in enumerate(frames):
        np.testing.assert_array_equal(frame, block_mean(pattern(k), 2))
    with pytest.raises(InputError, match="no topic '/other'"):
        BagImages(bag, "/other")
