"""The robot a run leaves behind: its learned models, saved with the run and carried into another.

Format (version :data:`ROBOT_FORMAT_VERSION`), two files in the run folder:

``robot.json``
    ``{"format": "thomas-buttons-robot", "version": 1, "payload": "robot.pkl",
    "payload_sha256": ..., "image_shape": [H, W], "n_patches": R * C, "behaviour_dim": d,
    "free_components": [...], "n_forward_samples": n, "n_memory_presses": m, "smoothing": alpha}``
``robot.pkl``
    A pickle of a dict: ``forward_model`` (:class:`thomas.learning.lwpr.LWPR`), ``n_forward_samples``,
    ``visual_model`` (:class:`thomas.learning.visual_model.VisualModel`), ``memory_counts``
    ((R * C, 2) int64) and ``memory_appearance`` ((R * C, 17) float64 or None).

A folder from another format version, a payload whose checksum does not match, or one that does
not unpickle is refused with an :class:`~thomas.errors.InputError` (``--robot-from``). Pickle runs
code when loaded: load only robots you saved yourself.
"""

from __future__ import annotations

import hashlib
import json
import pickle
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from thomas.errors import InputError
from thomas.io.atomic import atomic_path, write_json_atomic

__all__ = ["SavedRobot", "save_robot", "load_robot", "ROBOT_FILE", "ROBOT_PAYLOAD_FILE",
           "ROBOT_FORMAT", "ROBOT_FORMAT_VERSION"]

ROBOT_FILE = "robot.json"
ROBOT_PAYLOAD_FILE = "robot.pkl"
ROBOT_FORMAT = "thomas-buttons-robot"
ROBOT_FORMAT_VERSION = 1


@dataclass
class SavedRobot:
    """A robot's learned state (module docstring), to carry into :func:`thomas.buttons.run_buttons`.

    Attributes
    ----------
    forward_model, visual_model
    n_forward_samples : int
    memory_counts : ndarray of shape (R * C, 2), int64
    memory_appearance : ndarray of shape (R * C, F) or None
    image_shape : (int, int)
    free_components : tuple of bool
        Which behaviour components the forward model takes (the fixed depth is not one).
    """

    forward_model: object
    visual_model: object
    n_forward_samples: int
    memory_counts: np.ndarray
    memory_appearance: np.ndarray | None
    image_shape: tuple[int, int]
    free_components: tuple[bool, ...]

    @classmethod
    def of(cls, learner) -> "SavedRobot":
        """The learned state of a :class:`~thomas.buttons.learner.ButtonLearner` (copies)."""
        import copy

        memory = learner.memory
        return cls(copy.deepcopy(learner.forward_model), copy.deepcopy(learner.visual_model),
                   int(learner.n_forward_samples), memory.counts_.copy(),
                   None if memory.appearance_ is None else memory.appearance_.copy(),
                   (learner.height, learner.width), tuple(bool(f) for f in learner.free))

    def install(self, learner, *, source: str = "--robot-from") -> None:
        """Give ``learner`` these models (through its public setters: no stale predictions)."""
        import copy

        from thomas.learning.memory import VisuospatialMemory

        if tuple(self.image_shape) != (learner.height, learner.width):
            raise InputError(f"{source}: the robot saw {self.image_shape[0]}x{self.image_shape[1]} images; "
                             f"this run's are {learner.height}x{learner.width}")
        if tuple(self.free_components) != tuple(bool(f) for f in learner.free):
            raise InputError(f"{source}: the robot's forward model takes behaviour components "
                             f"{list(self.free_components)}; this run's are {list(map(bool, learner.free))} "
                             "(--random-depth must match)")
        memory = VisuospatialMemory(learner.n_patches, n_outcomes=self.memory_counts.shape[1],
                                    smoothing=learner.config.smoothing)
        memory.counts_ = np.asarray(self.memory_counts, dtype=np.int64).copy()
        memory.appearance_ = None if self.memory_appearance is None else self.memory_appearance.copy()
        learner.memory = memory
        learner.visual_model = copy.deepcopy(self.visual_model)
        learner.forward_model = copy.deepcopy(self.forward_model)
        learner.n_forward_samples = int(self.n_forward_samples)


def save_robot(robot: SavedRobot, folder) -> dict[str, Path]:
    """Write ``robot.pkl`` then ``robot.json`` (atomically) into ``folder``; returns their paths."""
    folder = Path(folder)
    payload = pickle.dumps({
        "forward_model": robot.forward_model, "visual_model": robot.visual_model,
        "n_forward_samples": robot.n_forward_samples, "memory_counts": robot.memory_counts,
        "memory_appearance": robot.memory_appearance,
    }, protocol=pickle.HIGHEST_PROTOCOL)
    paths = {"robot_payload": folder / ROBOT_PAYLOAD_FILE, "robot": folder / ROBOT_FILE}
    with atomic_path(paths["robot_payload"]) as temporary, open(temporary, "wb") as handle:
        handle.write(payload)
    write_json_atomic({
        "format": ROBOT_FORMAT, "version": ROBOT_FORMAT_VERSION, "payload": ROBOT_PAYLOAD_FILE,
        "payload_sha256": hashlib.sha256(payload).hexdigest(),
        "image_shape": list(robot.image_shape), "n_patches": int(robot.memory_counts.shape[0]),
        "behaviour_dim": len(robot.free_components), "free_components": list(robot.free_components),
        "n_forward_samples": int(robot.n_forward_samples),
        "n_memory_presses": int(robot.memory_counts.sum()),
    }, paths["robot"])
    return paths


def load_robot(folder, *, option: str = "--robot-from") -> SavedRobot:
    """Read a robot saved by :func:`save_robot`; anything wrong raises InputError naming ``option``."""
    folder = Path(folder)
    header_path = folder / ROBOT_FILE
    if not header_path.is_file():
        raise InputError(f"{option}: {header_path} not found (not a folder written by `thomas buttons`)")
    try:
        header = json.loads(header_path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise InputError(f"{option}: {header_path} is not valid JSON ({error})") from None
    if not isinstance(header, dict) or header.get("format") != ROBOT_FORMAT:
        raise InputError(f"{option}: {header_path} is not a {ROBOT_FORMAT} file")
    if header.get("version") != ROBOT_FORMAT_VERSION:
        raise InputError(f"{option}: {header_path} has format version {header.get('version')!r}; this "
                         f"version of thomas reads version {ROBOT_FORMAT_VERSION} only")
    payload_path = folder / str(header.get("payload", ROBOT_PAYLOAD_FILE))
    try:
        payload = payload_path.read_bytes()
    except OSError as error:
        raise InputError(f"{option}: cannot read {payload_path} ({error.strerror or error})") from None
    if hashlib.sha256(payload).hexdigest() != header.get("payload_sha256"):
        raise InputError(f"{option}: {payload_path} is corrupt (its checksum does not match {ROBOT_FILE})")
    try:
        data = pickle.loads(payload)  # noqa: S301  (our own file, checksum verified)
        robot = SavedRobot(data["forward_model"], data["visual_model"], int(data["n_forward_samples"]),
                           np.asarray(data["memory_counts"], dtype=np.int64), data["memory_appearance"],
                           tuple(int(v) for v in header["image_shape"]),
                           tuple(bool(v) for v in header["free_components"]))
    except Exception as error:  # an unreadable payload is a bad input, whatever the reason
        raise InputError(f"{option}: {payload_path} cannot be read ({type(error).__name__}: {error})") from None
    return robot
