"""thomas.io's writers and table renderer: each file is complete or absent; tables render one way."""

import json
import struct
import zlib

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from thomas.io.atomic import (
    FIGURE_DPI,
    METADATA_KEY,
    save_figure,
    write_csv_atomic,
    write_json_atomic,
    write_parquet_atomic,
)
from thomas.io.markdown import markdown_table

FRAME = pd.DataFrame({"run": ["a", "b|c"], "value": [0.123456789, np.nan], "flag": [True, False],
                      "ci": [[1.0, 2.5], None], "n": [3, 4]})


def _png_chunks(data: bytes) -> dict[bytes, bytes]:
    """The chunks of a PNG file by type (the file format, read by hand)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    chunks, at = {}, 8
    while at < len(data):
        (length,), kind = struct.unpack(">I", data[at:at + 4]), data[at + 4:at + 8]
        body = data[at + 8:at + 8 + length]
        assert struct.unpack(">I", data[at + 8 + length:at + 12 + length])[0] == zlib.crc32(kind + body)
        chunks[kind] = body
        at += 12 + length
    return chunks


def test_markdown_table_renders_every_kind_of_cell():
    expected = "\n".join([
        "| run | value | flag | ci | n |",
        "|---|---|---|---|---|",
        "| a | 0.1235 | yes | [1, 2.5] | 3 |",
        "| b\\|c | - | no | - | 4 |",
    ])
    assert markdown_table(FRAME) == expected
    assert markdown_table(pd.DataFrame({"x": [np.inf, -np.inf, np.float32(np.nan)]})) == \
        "| x |\n|---|\n| inf |\n| -inf |\n| - |"
    assert markdown_table(FRAME, ["n", "missing", "run"]) == "| n | run |\n|---|---|\n| 3 | a |\n| 4 | b\\|c |"


def test_csv_json_and_parquet_round_trip(tmp_path):
    frame = FRAME[["run", "value", "n"]]
    back = pd.read_csv(write_csv_atomic(frame, tmp_path / "out" / "t.csv", float_format="%.6f"))
    assert list(back["run"]) == ["a", "b|c"] and back["value"][0] == 0.123457 and np.isnan(back["value"][1])
    document = {"b": np.float64(0.5), "a": [1, 2]}
    path = write_json_atomic(document, tmp_path / "d.json", default=float)
    assert path.read_text() == '{\n  "a": [\n    1,\n    2\n  ],\n  "b": 0.5\n}\n'
    path = write_parquet_atomic(frame, tmp_path / "t.parquet", metadata={"seed": 3})
    table = pq.read_table(path)
    assert json.loads(table.schema.metadata[METADATA_KEY]) == {"seed": 3}
    pd.testing.assert_frame_equal(table.to_pandas(), frame.reset_index(drop=True))


def test_a_failed_write_leaves_the_old_file_and_nothing_else(tmp_path):
    from matplotlib.figure import Figure

    target = write_json_atomic({"version": 1}, tmp_path / "d.json")
    with pytest.raises(TypeError, match="not JSON serializable"):
        write_json_atomic({"version": object()}, target)
    assert json.loads(target.read_text()) == {"version": 1}
    with pytest.raises(ValueError, match="not supported"):  # fails inside the atomic block
        save_figure(Figure(), tmp_path / "f.nosuchformat")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.json"]


def test_save_figure_writes_a_png_at_the_one_dpi(tmp_path):
    from matplotlib.figure import Figure

    figure = Figure(figsize=(2.0, 1.5))
    figure.add_subplot().plot([0, 1], [1, 0])
    chunks = _png_chunks(save_figure(figure, tmp_path / "f.png").read_bytes())
    width, height = struct.unpack(">II", chunks[b"IHDR"][:8])
    assert (width, height) == (round(2.0 * FIGURE_DPI), round(1.5 * FIGURE_DPI))
    per_metre = struct.unpack(">IIB", chunks[b"pHYs"])
    assert per_metre[0] == round(FIGURE_DPI / 0.0254) and per_metre[2] == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.png"]
