"""MCAP recording of robot runs (Foxglove-compatible JSON channels) and reading them back.

:class:`McapRecorder` writes an MCAP file whose channels all use JSON message encoding with
JSON-Schema schemas, which Foxglove opens directly:

* ``/thomas/commands`` (``thomas.MotorCommand``): ``{t, joint, target}`` (s, name, rad)
* ``/thomas/tracks`` (``thomas.MarkerTrack``): ``{t, feature, x, y}`` (s, name, pixels)
* ``/thomas/joint_states`` (``thomas.JointState``): ``{t, name: [...], position: [...]}`` (rad)
* ``/thomas/audio_events`` (``thomas.AudioEvent``): ``{t, events: [{onset_s, offset_s,
  peak_hz}], detected, buzzer_true, pressed_button}``
* ``/thomas/camera/eye`` (``foxglove.CompressedImage``): ``{timestamp, frame_id, format, data}``

Log times are the message's ``t`` in nanoseconds.  The file is written to a temporary file
beside the target and renamed into place when the recorder closes without error.
:func:`read_commands_tracks` reads the command and track channels back into the DataFrames
of the CSV formats (``t, joint, target`` and ``t, feature, x, y``).
"""

from __future__ import annotations

import base64
import io
import json
import os
from pathlib import Path

import numpy as np
import pandas as pd

from thomas.errors import InputError, MissingExtraError
from thomas.io.tables import validate_commands, validate_tracks
from thomas.io.atomic import atomic_path

COMMANDS_TOPIC = "/thomas/commands"
TRACKS_TOPIC = "/thomas/tracks"
JOINT_STATES_TOPIC = "/thomas/joint_states"
AUDIO_EVENTS_TOPIC = "/thomas/audio_events"
CAMERA_TOPIC = "/thomas/camera/eye"
#: JPEG quality of recorded camera frames.
JPEG_QUALITY = 85
_NS_PER_S = 1_000_000_000

SCHEMAS = {
    "thomas.MotorCommand": {
        "type": "object",
        "title": "thomas.MotorCommand",
        "properties": {
            "t": {"type": "number", "description": "time (s)"},
            "joint": {"type": "string"},
            "target": {"type": "number", "description": "joint target (rad)"},
        },
        "required": ["t", "joint", "target"],
    },
    "thomas.MarkerTrack": {
        "type": "object",
        "title": "thomas.MarkerTrack",
        "properties": {
            "t": {"type": "number", "description": "time (s)"},
            "feature": {"type": "string"},
            "x": {"type": "number", "description": "pixels, right"},
            "y": {"type": "number", "description": "pixels, down"},
        },
        "required": ["t", "feature", "x", "y"],
    },
    "thomas.JointState": {
        "type": "object",
        "title": "thomas.JointState",
        "properties": {
            "t": {"type": "number"},
            "name": {"type": "array", "items": {"type": "string"}},
            "position": {"type": "array", "items": {"type": "number"}},
        },
        "required": ["t", "name", "position"],
    },
    "thomas.AudioEvent": {
        "type": "object",
        "title": "thomas.AudioEvent",
        "properties": {
            "t": {"type": "number", "description": "end of the listening window (s)"},
            "push_start_s": {"type": "number"},
            "events": {
                "type": "array",
                "items": {
                    "type": "object",
                    "properties": {
                        "onset_s": {"type": "number"},
                        "offset_s": {"type": "number"},
                        "peak_hz": {"type": "number"},
                    },
                },
            },
            "detected": {"type": "boolean", "description": "the acoustic detector's verdict"},
            "buzzer_true": {"type": "boolean", "description": "physics ground truth"},
            "pressed_button": {"type": "integer"},
        },
        "required": ["t"],
    },
    "foxglove.CompressedImage": {
        "type": "object",
        "title": "foxglove.CompressedImage",
        "properties": {
            "timestamp": {
                "type": "object",
                "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}},
            },
            "frame_id": {"type": "string"},
            "data": {"type": "string", "contentEncoding": "base64"},
            "format": {"type": "string"},
        },
    },
}
_TOPIC_SCHEMAS = {
    COMMANDS_TOPIC: "thomas.MotorCommand",
    TRACKS_TOPIC: "thomas.MarkerTrack",
    JOINT_STATES_TOPIC: "thomas.JointState",
    AUDIO_EVENTS_TOPIC: "thomas.AudioEvent",
    CAMERA_TOPIC: "foxglove.CompressedImage",
}


def _ns(t_s: float) -> int:
    if not np.isfinite(t_s) or t_s < 0:
        raise ValueError(f"message time must be finite and >= 0 s, got {t_s}")
    return int(round(float(t_s) * _NS_PER_S))


class McapRecorder:
    """Context manager writing one run to an MCAP file (atomically).

    Parameters
    ----------
    path : str or Path
        Output file; written as a temporary file and renamed on a clean close.

    Examples
    --------
    >>> with McapRecorder("run.mcap") as rec:            # doctest: +SKIP
    ...     rec.command(0.8, "waist", 0.3)
    ...     rec.track(0.8333, "fingertip", 312.5, 201.0)
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self._writer = None
        self._file = None
        self._temp = None
        self._atomic = None
        self._channels: dict[str, int] = {}

    def __enter__(self) -> "McapRecorder":
        from mcap.writer import Writer

        self._atomic = atomic_path(self.path)
        self._temp = self._atomic.__enter__()
        self._file = open(self._temp, "wb")
        self._writer = Writer(self._file)
        self._writer.start(profile="", library="thomas")
        schema_ids = {name: self._writer.register_schema(name=name, encoding="jsonschema",
                                                          data=json.dumps(schema).encode())
                      for name, schema in SCHEMAS.items()}
        for topic, schema in _TOPIC_SCHEMAS.items():
            self._channels[topic] = self._writer.register_channel(topic=topic, message_encoding="json",
                                                                  schema_id=schema_ids[schema])
        return self

    def __exit__(self, exc_type, exc, traceback) -> None:
        atomic, self._atomic = self._atomic, None
        try:
            if self._writer is not None:
                self._writer.finish()
            self._file.close()
        except BaseException as error:
            atomic.__exit__(type(error), error, error.__traceback__)  # removes the temporary file
            raise
        finally:
            self._writer = self._file = None
        if exc_type is None:
            atomic.__exit__(None, None, None)  # fsync, rename over the target
        else:
            atomic.__exit__(exc_type, exc if exc is not None else exc_type(), traceback)  # remove it

    def _write(self, topic: str, t_s: float, message: dict) -> None:
        if self._writer is None:
            raise RuntimeError("McapRecorder is not open: use it as a context manager")
        ns = _ns(t_s)
        self._writer.add_message(self._channels[topic], log_time=ns, publish_time=ns,
                                 data=json.dumps(message).encode())

    def command(self, t_s: float, joint: str, target: float) -> None:
        """A motor command: joint ``joint`` to ``target`` (rad) at ``t_s`` (s)."""
        self._write(COMMANDS_TOPIC, t_s, {"t": float(t_s), "joint": str(joint), "target": float(target)})

    def track(self, t_s: float, feature: str, x: float, y: float) -> None:
        """A marker detection at pixel (x, y)."""
        self._write(TRACKS_TOPIC, t_s, {"t": float(t_s), "feature": str(feature), "x": float(x), "y": float(y)})

    def joint_state(self, t_s: float, names, positions) -> None:
        """Joint positions (rad) at ``t_s``."""
        self._write(JOINT_STATES_TOPIC, t_s, {"t": float(t_s), "name": [str(n) for n in names],
                                              "position": [float(p) for p in positions]})

    def audio_event(self, t_s: float, **fields) -> None:
        """An acoustic event (onset, offset, peak frequency, detected flag, ...)."""
        message = {"t": float(t_s)}
        message.update({k: (v.item() if isinstance(v, np.generic) else v) for k, v in fields.items()})
        self._write(AUDIO_EVENTS_TOPIC, t_s, message)

    def image(self, t_s: float, rgb: np.ndarray, frame_id: str = "eye") -> None:
        """A camera frame, (H, W, 3) uint8 RGB, stored as a JPEG foxglove.CompressedImage."""
        from PIL import Image

        buffer = io.BytesIO()
        Image.fromarray(np.asarray(rgb, dtype=np.uint8)).save(buffer, format="JPEG", quality=JPEG_QUALITY)
        ns = _ns(t_s)
        self._write(CAMERA_TOPIC, t_s, {
            "timestamp": {"sec": ns // _NS_PER_S, "nsec": ns % _NS_PER_S},
            "frame_id": frame_id,
            "format": "jpeg",
            "data": base64.b64encode(buffer.getvalue()).decode("ascii"),
        })


def read_commands_tracks(path: str | os.PathLike, commands_topic: str = COMMANDS_TOPIC,
                         tracks_topic: str = TRACKS_TOPIC) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Read motor commands and marker tracks from an MCAP file.

    Parameters
    ----------
    path : str or Path
        The MCAP file.
    commands_topic, tracks_topic : str
        Channels holding JSON ``{t, joint, target}`` and ``{t, feature, x, y}`` messages.

    Returns
    -------
    commands : DataFrame
        Columns ``t`` (s), ``joint`` (str), ``target``, validated and sorted as
        :func:`thomas.io.tables.validate_commands` does.
    tracks : DataFrame
        Columns ``t`` (s), ``feature`` (str), ``x``, ``y`` (pixels), validated as
        :func:`thomas.io.tables.validate_tracks` does.

    Raises
    ------
    InputError
        If the file is not MCAP (empty, truncated, corrupt), a topic is missing, a message is
        not a JSON object with the fields, or a value is null, non-numeric, non-finite or a
        negative time (names the topic and the message number as the row).
    MissingExtraError
        If the ``io`` extra (``mcap``) is not installed.
    """
    path = Path(path)
    columns = {commands_topic: _COMMAND_FIELDS, tracks_topic: ("t", "feature", "x", "y")}
    rows = _read_topics(path, columns)
    # Object columns: the validators of thomas.io.tables type them and name bad cells (nulls,
    # strings where numbers belong, NaN, negative times) by message number ("row").
    commands = pd.DataFrame(rows[commands_topic], columns=list(columns[commands_topic]), dtype=object)
    tracks = pd.DataFrame(rows[tracks_topic], columns=list(columns[tracks_topic]), dtype=object)
    return (validate_commands(commands, path=f"{path} (topic {commands_topic})"),
            validate_tracks(tracks, path=f"{path} (topic {tracks_topic})"))


def read_commands(path: str | os.PathLike, commands_topic: str = COMMANDS_TOPIC) -> pd.DataFrame:
    """Read the motor commands alone (e.g. beside an image topic), validated as in :func:`read_commands_tracks`.

    Raises
    ------
    InputError
        As :func:`read_commands_tracks`, for the commands topic.
    MissingExtraError
        If the ``io`` extra (``mcap``) is not installed.
    """
    path = Path(path)
    rows = _read_topics(path, {commands_topic: _COMMAND_FIELDS})[commands_topic]
    table = pd.DataFrame(rows, columns=list(_COMMAND_FIELDS), dtype=object)
    return validate_commands(table, path=f"{path} (topic {commands_topic})")


_COMMAND_FIELDS = ("t", "joint", "target")
"""Fields of a JSON message on the commands topic."""


def _read_topics(path: Path, columns: dict[str, tuple[str, ...]]) -> dict[str, list[tuple]]:
    """The named fields of every JSON message on each topic, in order; InputError if a topic is empty."""
    try:
        from mcap.reader import make_reader
    except ImportError:
        raise MissingExtraError("io", "reading MCAP files", "mcap") from None

    if path.is_dir():
        raise InputError("is a directory, expected an .mcap file", path=path)
    rows: dict[str, list] = {topic: [] for topic in columns}
    with open(path, "rb") as stream:
        try:
            for _schema, channel, message in make_reader(stream).iter_messages(topics=list(columns)):
                topic = channel.topic
                rows[topic].append(_fields(message.data, columns[topic], path=path, topic=topic,
                                           number=len(rows[topic]) + 1))
        except InputError:
            raise
        except Exception as error:  # noqa: BLE001 - mcap raises many types on damaged files
            raise InputError(f"not a readable MCAP file: truncated or corrupt ({type(error).__name__}: "
                             f"{error})", path=path) from None
    for topic in columns:
        if not rows[topic]:
            raise InputError(f"no messages on topic {topic!r}", path=path)
    return rows


def _fields(data: bytes, names: tuple[str, ...], *, path: Path, topic: str, number: int) -> tuple:
    """The named fields of one JSON message, or an InputError naming topic and message number."""
    where = f"topic {topic}, message {number}"
    try:
        payload = json.loads(data)
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise InputError(f"{where}: not JSON ({error})", path=path) from None
    if not isinstance(payload, dict):
        raise InputError(f"{where}: expected a JSON object, got {type(payload).__name__}",
                         path=path)
    missing = [name for name in names if name not in payload]
    if missing:
        raise InputError(f"{where}: missing field(s) {', '.join(missing)}", path=path)
    return tuple(payload[name] for name in names)
