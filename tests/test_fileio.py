"""quadwarp.fileio: atomic writes keep the old file on an error; emit_json writes what it prints."""

from __future__ import annotations

import json
import math

import pytest

from quadwarp.fileio import atomic_write, emit_json, finite_or_none, write_bytes_atomic


def test_an_interrupted_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = write_bytes_atomic(tmp_path / "a.json", b"old")
    with pytest.raises(RuntimeError):
        with atomic_write(path) as f:
            f.write(b"half")
            raise RuntimeError("interrupted")
    assert path.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]


def test_emit_json_prints_and_writes_the_same_text(tmp_path, capsys):
    out = tmp_path / "sub" / "r.json"
    text = emit_json({"a": [1, 2]}, out, indent=1)
    assert capsys.readouterr().out == text + "\n" and out.read_text() == text + "\n"
    assert json.loads(text) == {"a": [1, 2]}
    emit_json({"b": 1})  # no file: printed only
    assert capsys.readouterr().out == '{"b": 1}\n' and sorted(p.name for p in (tmp_path / "sub").iterdir()) == ["r.json"]


def test_finite_or_none_makes_strict_json():
    assert finite_or_none({"x": [1.0, math.nan, (math.inf, 2)], "y": "s"}) == {"x": [1.0, None, [None, 2]], "y": "s"}
