"""Synthetic recordings written as the two CSV files ``thomas selfdetect`` reads, for CLI tests."""

from __future__ import annotations

from pathlib import Path

from thomas.selfdetect.synthetic import synthetic_recording


def write_recording(folder: Path, seed: int, **options):
    """``synthetic_recording(seed, **options)`` written to ``folder/commands.csv`` and
    ``folder/tracks.csv`` (full precision, no index); returns the recording."""
    recording = synthetic_recording(seed, **options)
    recording.commands.to_csv(folder / "commands.csv", index=False)
    recording.tracks.to_csv(folder / "tracks.csv", index=False)
    return recording
