"""thomas.io: reading and writing files.

- :mod:`~thomas.io.atomic` -- every writer (text, CSV, JSON, Parquet, figures), atomically;
- :mod:`~thomas.io.markdown` -- the Markdown table renderer of the reports;
- :mod:`~thomas.io.tables` -- reading and validating ``commands.csv`` / ``tracks.csv``;
- :mod:`~thomas.io.mcap` -- MCAP recording and reading (needs the ``io`` extra when used);
- :mod:`~thomas.io.rosbag` -- reading ROS 2 bags (needs the ``io`` extra when used);
- :mod:`~thomas.io.video` -- camera frames from video files (``video`` extra), MCAP and bag image
  topics (``io`` extra), one at a time.

::

    from thomas.io import write_csv_atomic, save_figure, markdown_table, read_commands
"""

from thomas.io.atomic import (
    FIGURE_DPI,
    atomic_path,
    save_figure,
    write_csv_atomic,
    write_json_atomic,
    write_parquet_atomic,
    write_text_atomic,
)
from thomas.io.markdown import markdown_table
from thomas.io.mcap import McapRecorder, read_commands_tracks
from thomas.io.rosbag import read_bag
from thomas.io.tables import read_commands, read_tracks, validate_commands, validate_tracks
from thomas.io.video import BagImages, McapImages, VideoFile, open_frames

__all__ = [
    "FIGURE_DPI",
    "atomic_path",
    "save_figure",
    "write_csv_atomic",
    "write_json_atomic",
    "write_parquet_atomic",
    "write_text_atomic",
    "markdown_table",
    "read_commands",
    "read_tracks",
    "validate_commands",
    "validate_tracks",
    "McapRecorder",
    "read_commands_tracks",
    "read_bag",
    "BagImages",
    "McapImages",
    "VideoFile",
    "open_frames",
]
