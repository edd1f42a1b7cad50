"""Camera frames from the files robots leave: video files, MCAP image topics, ROS 2 bag image topics.

Every source is a :class:`FrameSource`: :attr:`~FrameSource.info` (frame rate, frame size) and
iteration over ``(t_s, frame)`` pairs in time order, ``frame`` a (height, width) uint8 grey image,
one frame at a time (nothing is kept), so a video of any length streams in constant memory.
``downscale = k`` averages k x k pixel blocks (the frames are k times smaller each way).

* :class:`VideoFile` (the ``video`` extra: imageio-ffmpeg and its packaged ffmpeg): mp4, mkv,
  avi, ... decoded by ffmpeg to grey.  Frame k is at ``k / fps`` s, fps the stream's frame rate,
  the clock of a ``commands.csv`` written against the video (its first frame at t = 0): constant
  frame rate is assumed.  Decoding stops at the first corrupt packet (``-xerror``); a video that
  ends more than :data:`MISSING_FRAMES_TOLERANCE` frames before its stated duration is an
  :class:`~thomas.errors.InputError` (truncated or corrupt), as is a file ffmpeg cannot open.
* :class:`McapImages` (the ``io`` extra): an MCAP topic of ``foxglove.CompressedImage`` or
  ``foxglove.RawImage`` (JSON, as :class:`thomas.io.mcap.McapRecorder` writes them, or
  protobuf / ROS 2 where the decoders are installed), ``sensor_msgs/msg/Image`` or
  ``sensor_msgs/msg/CompressedImage`` (ROS 2 CDR).  Frame times are the messages' log times
  (s); the frame rate is the median interval of the first :data:`RATE_PROBE_FRAMES` frames.
* :class:`BagImages` (the ``io`` extra, rosbags): a ROS 2 bag topic of ``sensor_msgs/msg/Image``
  or ``sensor_msgs/msg/CompressedImage``; frame times are the header stamps.

:func:`open_frames` picks the source from the path (a folder is a ROS 2 bag, ``.mcap`` an MCAP
file, anything else a video file).
"""

from __future__ import annotations

import base64
import io
import json
import logging
from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

from thomas.errors import InputError, MissingExtraError

#: Video file suffixes the CLI treats as video.
VIDEO_SUFFIXES = (".mp4", ".mkv", ".avi", ".mov", ".webm")
#: A video may end this many frames before its stated duration without being called truncated.
MISSING_FRAMES_TOLERANCE = 2
#: Bytes the decoder may write ahead of the reader (Linux's default limit for a pipe, 1 MiB).
PIPE_BYTES = 1 << 20
#: Frames whose intervals give an MCAP / bag topic's frame rate.
RATE_PROBE_FRAMES = 50
#: Image message types read from MCAP and bags.
IMAGE_SCHEMAS = ("foxglove.CompressedImage", "foxglove.RawImage", "sensor_msgs/msg/Image",
                 "sensor_msgs/msg/CompressedImage")
#: Grey weights of R, G, B (ITU-R BT.601, ffmpeg's grey conversion).
GREY_WEIGHTS = np.array([0.299, 0.587, 0.114])
_NS_PER_S = 1e9


@dataclass(frozen=True)
class FrameInfo:
    """What a source knows before its frames are read.

    Attributes
    ----------
    fps : float
        Frame rate (Hz).
    width, height : int
        Size of the frames it yields (pixels, after ``downscale``).
    downscale : int
        Each yielded pixel averages ``downscale x downscale`` pixels of the source.
    source : str
        Where the frames come from (file, and topic).
    """

    fps: float
    width: int
    height: int
    downscale: int
    source: str


class FrameSource(ABC):
    """Grey camera frames in time order, one at a time."""

    info: FrameInfo
    #: Time of the first frame (s), and of the last where known before decoding (else None).
    first_time_s: float = 0.0
    last_time_s: float | None = None

    @abstractmethod
    def __iter__(self) -> Iterator[tuple[float, np.ndarray]]:
        """Yield ``(t_s, frame)``: time (s) and a (height, width) uint8 grey image."""


def _check_downscale(downscale) -> int:
    if isinstance(downscale, bool) or int(downscale) != downscale or downscale < 1:
        raise InputError(f"downscale must be a positive integer, got {downscale!r}", option="--downscale")
    return int(downscale)


def block_mean(frame: np.ndarray, downscale: int) -> np.ndarray:
    """(H, W) grey -> (H // k, W // k) uint8, each pixel the mean of a k x k block (rounded)."""
    if downscale == 1:
        return frame
    k = downscale
    rows, cols = frame.shape[0] // k, frame.shape[1] // k
    blocks = frame[: rows * k, : cols * k].reshape(rows, k, cols, k)
    return np.rint(blocks.mean(axis=(1, 3))).astype(np.uint8)


def to_grey(image: np.ndarray) -> np.ndarray:
    """(H, W) or (H, W, 3|4) uint8 -> (H, W) uint8 grey (BT.601 weights)."""
    if image.ndim == 2:
        return image.astype(np.uint8, copy=False)
    return np.rint(image[..., :3] @ GREY_WEIGHTS).astype(np.uint8)


class VideoFile(FrameSource):
    """Frames of a video file, decoded by ffmpeg (see the module docstring).

    Parameters
    ----------
    path : path
        mp4, mkv, avi, ... file.
    downscale : int
        Block averaging factor (done by ffmpeg, area filter).

    Raises
    ------
    InputError
        Missing file, not a video ffmpeg can read, no frame rate; while iterating: corrupt or
        truncated data.
    MissingExtraError
        Without the ``video`` extra.
    """

    def __init__(self, path, downscale: int = 1) -> None:
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise MissingExtraError("video", "reading video files", "imageio_ffmpeg") from None
        self.path = Path(path)
        self.downscale = _check_downscale(downscale)
        if not self.path.is_file():
            raise InputError("no such video file", path=self.path)
        generator, meta = self._open()
        generator.close()
        fps = float(meta.get("fps") or 0.0)
        if not fps > 0:
            raise InputError("the video states no frame rate", path=self.path)
        width, height = meta["size"]
        self.duration_s = float(meta.get("duration") or 0.0)
        self.last_time_s = self.duration_s if self.duration_s > 0 else None
        self.info = FrameInfo(fps, int(width), int(height), self.downscale, str(self.path))

    def _open(self):
        import imageio_ffmpeg

        output = []
        if self.downscale > 1:
            output = ["-vf", f"scale=iw/{self.downscale}:ih/{self.downscale}:flags=area"]
        logger = logging.getLogger("imageio_ffmpeg")
        level = logger.level
        logger.setLevel(logging.ERROR)  # it warns that the output size differs from the source's
        try:
            generator = imageio_ffmpeg.read_frames(str(self.path), pix_fmt="gray", bits_per_pixel=8,
                                                   input_params=["-xerror", "-err_detect", "explode"],
                                                   output_params=output)
            meta = next(generator)
        except (OSError, RuntimeError, StopIteration) as error:
            lines = [line for line in str(error).splitlines() if line.strip()]
            reason = lines[-1].strip() if lines else type(error).__name__
            raise InputError(f"not a video file ffmpeg can read ({reason})", path=self.path) from None
        finally:
            logger.setLevel(level)
        return generator, meta

    @property
    def expected_frames(self) -> int:
        """Frames the stated duration implies (0 if the container states none)."""
        return int(round(self.duration_s * self.info.fps))

    def _decode_command(self) -> list[str]:
        """The ffmpeg command that writes the frames as raw grey bytes to stdout."""
        import imageio_ffmpeg

        command = [imageio_ffmpeg.get_ffmpeg_exe(), "-nostdin", "-loglevel", "error", "-xerror",
                   "-err_detect", "explode", "-i", str(self.path)]
        if self.downscale > 1:
            command += ["-vf", f"scale=iw/{self.downscale}:ih/{self.downscale}:flags=area"]
        return command + ["-pix_fmt", "gray", "-f", "rawvideo", "-"]

    def __iter__(self) -> Iterator[tuple[float, np.ndarray]]:
        """Decode in an ffmpeg process that writes up to :data:`PIPE_BYTES` ahead of the reader.

        With the pipe's default 64 KiB, ffmpeg could run less than a frame ahead, and decoding and
        analysis would take turns; with a larger pipe they overlap on two cores.
        """
        import subprocess
        import tempfile

        shape = (self.info.height, self.info.width)
        size = shape[0] * shape[1]
        count = 0
        with tempfile.TemporaryFile() as errors:
            process = subprocess.Popen(self._decode_command(), stdin=subprocess.DEVNULL,
                                       stdout=subprocess.PIPE, stderr=errors)
            _enlarge_pipe(process.stdout)
            try:
                while True:
                    data = process.stdout.read(size)
                    if not data:
                        break
                    if len(data) != size:
                        raise InputError(f"frame {count}: {len(data)} bytes, expected {size} (corrupt data)",
                                         path=self.path)
                    yield count / self.info.fps, np.frombuffer(data, dtype=np.uint8).reshape(shape)
                    count += 1
            finally:
                process.stdout.close()
                if process.poll() is None:
                    process.kill()
                process.wait()
            errors.seek(0)
            reason = [line.strip() for line in errors.read().decode(errors="replace").splitlines() if line.strip()]
        why = f": {reason[-1]}" if reason else ""
        if count == 0:
            raise InputError(f"the video has no decodable frame{why}", path=self.path)
        if self.expected_frames and count < self.expected_frames - MISSING_FRAMES_TOLERANCE:
            raise InputError(f"decoding stopped at frame {count} of {self.expected_frames} (corrupt or "
                             f"truncated video{why})", path=self.path)


def _enlarge_pipe(pipe) -> None:
    """Give ``pipe`` :data:`PIPE_BYTES` of buffer where the system allows it (Linux); else leave it."""
    try:
        import fcntl

        fcntl.fcntl(pipe.fileno(), fcntl.F_SETPIPE_SZ, PIPE_BYTES)
    except (ImportError, AttributeError, OSError):
        pass


# --- image messages -----------------------------------------------------------------------------

def _decode_compressed(data: bytes, where: str, path) -> np.ndarray:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(io.BytesIO(data)) as image:
            return np.asarray(image.convert("L"))
    except (UnidentifiedImageError, OSError, ValueError) as error:
        raise InputError(f"{where}: corrupt compressed image ({error})", path=path) from None


_RAW_CHANNELS = {"mono8": 1, "8UC1": 1, "rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "8UC3": 3}


def _decode_raw(data: bytes, width: int, height: int, step: int, encoding: str, where: str, path) -> np.ndarray:
    channels = _RAW_CHANNELS.get(encoding)
    if channels is None:
        raise InputError(f"{where}: unsupported raw encoding {encoding!r} (supported: "
                         f"{', '.join(_RAW_CHANNELS)})", path=path)
    step = step or width * channels
    if width < 1 or height < 1 or step < width * channels or len(data) < step * height:
        raise InputError(f"{where}: {len(data)} bytes do not hold a {width} x {height} {encoding} image "
                         f"(step {step})", path=path)
    rows = np.frombuffer(data, dtype=np.uint8, count=step * height).reshape(height, step)
    image = rows[:, : width * channels].reshape(height, width, channels)
    if encoding.startswith("bgr"):
        image = image[..., [2, 1, 0]]
    return to_grey(image[..., 0] if channels == 1 else image)


def _image_from_message(schema: str, message, where: str, path) -> np.ndarray:
    """Grey (H, W) uint8 from a decoded image message (JSON dict or an object with attributes)."""
    def field(name, default=None):
        if isinstance(message, dict):
            return message.get(name, default)
        return getattr(message, name, default)

    data = field("data")
    if data is None:
        raise InputError(f"{where}: no data field", path=path)
    if isinstance(data, str):
        try:
            data = base64.b64decode(data, validate=True)
        except (ValueError, TypeError):
            raise InputError(f"{where}: data is not base64", path=path) from None
    data = bytes(data) if not isinstance(data, bytes) else data
    if schema.endswith("CompressedImage"):
        return _decode_compressed(data, where, path)
    try:
        width, height = int(field("width")), int(field("height"))
        step = int(field("step", 0) or 0)
    except (TypeError, ValueError):
        raise InputError(f"{where}: width, height and step must be integers", path=path) from None
    return _decode_raw(data, width, height, step, str(field("encoding", "")), where, path)


class _MessageImages(FrameSource):
    """Shared part of the MCAP and bag sources: rate probing, downscale, time order."""

    def _setup(self, path, topic: str, downscale: int) -> None:
        self.path = Path(path)
        self.topic = topic
        self.downscale = _check_downscale(downscale)
        times, first = [], None
        for t_s, image in self._images():
            if first is None:
                first = image
            times.append(t_s)
            if len(times) >= RATE_PROBE_FRAMES:
                break
        if first is None:
            raise InputError(f"no messages on image topic {topic!r}", path=self.path)
        intervals = np.diff(times)
        if intervals.size == 0 or not np.median(intervals) > 0:
            raise InputError(f"image topic {topic!r}: fewer than two frames at distinct times", path=self.path)
        self.first_time_s = float(times[0])
        scaled = block_mean(first, self.downscale)
        self.info = FrameInfo(float(1.0 / np.median(intervals)), scaled.shape[1], scaled.shape[0],
                              self.downscale, f"{self.path} (topic {topic})")

    @abstractmethod
    def _images(self) -> Iterator[tuple[float, np.ndarray]]:
        """(t_s, grey image at full size) in file order."""

    def __iter__(self) -> Iterator[tuple[float, np.ndarray]]:
        previous = -np.inf
        shape = None
        for number, (t_s, image) in enumerate(self._images(), start=1):
            where = f"topic {self.topic}, message {number}"
            if not t_s > previous:
                raise InputError(f"{where}: time {t_s:.9g} s is not after the previous frame's", path=self.path)
            frame = block_mean(image, self.downscale)
            if shape is None:
                shape = frame.shape
            elif frame.shape != shape:
                raise InputError(f"{where}: image size {frame.shape[::-1]} differs from the first "
                                 f"frame's {shape[::-1]}", path=self.path)
            previous = t_s
            yield t_s, frame


class McapImages(_MessageImages):
    """Frames of an MCAP image topic (see the module docstring).

    Parameters
    ----------
    path : path
        The .mcap file.
    topic : str
        Channel with image messages.
    downscale : int
        Block averaging factor.
    """

    def __init__(self, path, topic: str, downscale: int = 1) -> None:
        try:
            import mcap.reader  # noqa: F401
        except ImportError:
            raise MissingExtraError("io", "reading MCAP files", "mcap") from None
        self._setup(path, topic, downscale)

    def _decoders(self):
        factories = []
        try:
            from mcap_ros2.decoder import DecoderFactory as Ros2Decoder

            factories.append(Ros2Decoder())
        except ImportError:
            pass
        try:
            from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoder

            factories.append(ProtobufDecoder())
        except ImportError:
            pass
        return factories

    def _images(self) -> Iterator[tuple[float, np.ndarray]]:
        from mcap.reader import make_reader

        if self.path.is_dir() or not self.path.is_file():
            raise InputError("no such MCAP file", path=self.path)
        with open(self.path, "rb") as stream:
            try:
                reader = make_reader(stream, decoder_factories=self._decoders())
                summary = reader.get_summary()
                channels = summary.channels.values() if summary is not None else []
                schemas = summary.schemas if summary is not None else {}
                matching = [c for c in channels if c.topic == self.topic]
                if summary is not None and not matching:
                    topics = sorted({c.topic for c in channels})
                    raise InputError(f"no topic {self.topic!r}; topics: {', '.join(topics) or 'none'}",
                                     path=self.path)
                for channel in matching:
                    schema = schemas.get(channel.schema_id)
                    name = schema.name if schema is not None else ""
                    if name not in IMAGE_SCHEMAS:
                        raise InputError(f"topic {self.topic!r} has schema {name!r}, not an image "
                                         f"({', '.join(IMAGE_SCHEMAS)})", path=self.path)
                number = 0
                for schema, channel, message in reader.iter_messages(topics=[self.topic]):
                    number += 1
                    where = f"topic {self.topic}, message {number}"
                    name = schema.name if schema is not None else ""
                    if channel.message_encoding == "json":
                        try:
                            decoded = json.loads(message.data)
                        except (UnicodeDecodeError, json.JSONDecodeError) as error:
                            raise InputError(f"{where}: not JSON ({error})", path=self.path) from None
                    else:
                        decoded = self._decode(reader, schema, channel, message, where)
                    yield message.log_time / _NS_PER_S, _image_from_message(name, decoded, where, self.path)
            except InputError:
                raise
            except Exception as error:  # noqa: BLE001 - mcap raises many types on damaged files
                raise InputError(f"not a readable MCAP file: truncated or corrupt ({type(error).__name__}: "
                                 f"{error})", path=self.path) from None

    def _decode(self, reader, schema, channel, message, where: str):
        for factory in self._decoders():
            decoder = factory.decoder_for(channel.message_encoding, schema)
            if decoder is not None:
                return decoder(message.data)
        raise InputError(f"{where}: no decoder for message encoding {channel.message_encoding!r} "
                         "(install mcap-ros2-support or mcap-protobuf-support)", path=self.path)


class BagImages(_MessageImages):
    """Frames of a ROS 2 bag image topic (see the module docstring).

    Parameters
    ----------
    path : path
        The bag folder.
    topic : str
        Topic of ``sensor_msgs/msg/Image`` or ``sensor_msgs/msg/CompressedImage``.
    downscale : int
        Block averaging factor.
    """

    def __init__(self, path, topic: str, downscale: int = 1) -> None:
        try:
            import rosbags  # noqa: F401
        except ImportError:
            raise MissingExtraError("io", "reading ROS 2 bags", "rosbags") from None
        self._setup(path, topic, downscale)

    def _images(self) -> Iterator[tuple[float, np.ndarray]]:
        from rosbags.highlevel import AnyReader

        try:
            with AnyReader([self.path]) as reader:
                connections = [c for c in reader.connections if c.topic == self.topic]
                if not connections:
                    topics = sorted({c.topic for c in reader.connections})
                    raise InputError(f"no topic {self.topic!r}; topics: {', '.join(topics) or 'none'}",
                                     path=self.path)
                kind = connections[0].msgtype
                if kind not in IMAGE_SCHEMAS:
                    raise InputError(f"topic {self.topic!r} has type {kind!r}, not an image "
                                     f"({', '.join(IMAGE_SCHEMAS[2:])})", path=self.path)
                for number, (connection, _, raw) in enumerate(reader.messages(connections=connections), start=1):
                    where = f"topic {self.topic}, message {number}"
                    message = reader.deserialize(raw, connection.msgtype)
                    stamp = message.header.stamp
                    yield stamp.sec + stamp.nanosec / _NS_PER_S, _image_from_message(kind, message, where, self.path)
        except InputError:
            raise
        except Exception as error:  # noqa: BLE001 - rosbags raises many types on damaged bags
            raise InputError(f"not a readable ROS 2 bag ({type(error).__name__}: {error})", path=self.path) from None


def open_frames(path, image_topic: str | None = None, downscale: int = 1) -> FrameSource:
    """The frame source for ``path``: a ROS 2 bag folder, an ``.mcap`` file or a video file.

    Raises
    ------
    InputError
        An MCAP file or bag without ``image_topic``, or any error of the source.
    """
    path = Path(path)
    if path.is_dir() or path.suffix.lower() == ".mcap":
        if not image_topic:
            raise InputError("MCAP files and ROS 2 bags need --image-topic", path=path, option="--image-topic")
        return BagImages(path, image_topic, downscale) if path.is_dir() else McapImages(path, image_topic, downscale)
    if image_topic:
        raise InputError("--image-topic is for MCAP files and ROS 2 bags, not video files", path=path,
                         option="--image-topic")
    return VideoFile(path, downscale)
