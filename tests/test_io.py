"""Atomic writes (ttt_mc._io): a write that fails half way leaves the previous file whole and no temporary behind."""

from __future__ import annotations

import pytest
import torch

from ttt_mc import _io


def test_a_torn_checkpoint_write_leaves_the_previous_checkpoint_loadable(tmp_path, monkeypatch, torn_fdopen):
    path = tmp_path / "checkpoint.pt"
    _io.atomic_torch_save({"iteration": 1, "weights": torch.arange(4.0)}, path)
    monkeypatch.setattr(_io.os, "fdopen", torn_fdopen)
    with pytest.raises(OSError, match="disk full"):
        _io.atomic_torch_save({"iteration": 2, "weights": torch.zeros(10_000)}, path)
    monkeypatch.undo()
    state = torch.load(path, weights_only=True)
    assert state["iteration"] == 1 and torch.equal(state["weights"], torch.arange(4.0))
    assert [p.name for p in tmp_path.iterdir()] == ["checkpoint.pt"], "the torn temporary file is removed"


def test_a_write_interrupted_before_the_rename_changes_nothing(tmp_path, monkeypatch):
    path = tmp_path / "metrics.csv"
    _io.atomic_write_bytes(path, b"iteration\n1\n")

    def interrupted(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(_io.os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        _io.atomic_write_bytes(path, b"iteration\n1\n2\n")
    assert path.read_bytes() == b"iteration\n1\n"
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.csv"]
