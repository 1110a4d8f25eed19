"""USD export's bad input: a clear error and no file left behind (unwritable paths, a failed write,
mismatched shapes, overflow and no frames)."""

import os

import numpy as np
import pytest

from test_usd import FPS, THIRD_PARTY, one_frame, recorder_with_frames
from warp_regail import InputError, load_character
from warp_regail.io.usd import Recorder, export_clip


@pytest.fixture(scope="module")
def character():
    return load_character(THIRD_PARTY)


@pytest.mark.parametrize("target, error, words", [
    ("missing_dir/out.usd", FileNotFoundError, "does not exist"),
    ("a_directory.usd", IsADirectoryError, "is a directory"),
    ("out.abc", InputError, "must end in"),
])
def test_unwritable_paths_fail_clearly_and_write_nothing(character, tmp_path, target, error, words):
    (tmp_path / "a_directory.usd").mkdir()
    before = sorted(os.listdir(tmp_path))
    with pytest.raises(error, match=words):
        recorder_with_frames(character).save(str(tmp_path / target))
    assert sorted(os.listdir(tmp_path)) == before


def test_failed_write_leaves_no_partial_file_and_keeps_the_old_one(character, tmp_path, monkeypatch):
    path = str(tmp_path / "out.usd")
    recorder_with_frames(character).save(path)
    with open(path, "rb") as f:
        old = f.read()

    def fail(*args):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        recorder_with_frames(character, 3).save(path)
    assert os.listdir(tmp_path) == ["out.usd"]
    with open(path, "rb") as f:
        assert f.read() == old


def test_mismatched_shapes_fail_clearly(character, tmp_path):
    frame = one_frame(character)
    with pytest.raises(InputError, match=rf"expected \(num_envs, {character.num_links}\)"):
        Recorder(character, 4, FPS).record(frame[:, :-1])
    recorder = Recorder(character, 4, FPS)
    recorder.record(frame, stiffness=np.zeros((1, character.num_dofs)))
    with pytest.raises(InputError, match="same channels"):
        recorder.record(frame)
    with pytest.raises(InputError, match="has shape"):
        recorder.record(frame, stiffness=np.zeros((1, character.num_dofs + 1)))
    with pytest.raises(InputError, match="records env 1"):
        Recorder(character, 4, FPS, envs=(0, 1)).record(frame)
    with pytest.raises(InputError, match=rf"expected \(num_frames, {character.nq}\)"):
        export_clip(character, np.zeros((5, character.nq - 1)), FPS, str(tmp_path / "clip.usd"))
    with pytest.raises(InputError, match="env_offsets"):
        recorder.save(str(tmp_path / "offsets.usd"), env_offsets=np.zeros((2, 3)))
    assert os.listdir(tmp_path) == []


def test_overflow_and_zero_frames_fail_clearly(character, tmp_path):
    recorder = recorder_with_frames(character, 2)
    with pytest.raises(InputError, match="capacity is 2 frames"):
        recorder.record(one_frame(character))
    with pytest.raises(InputError, match="no frames"):
        Recorder(character, 3, FPS).save(str(tmp_path / "empty.usd"))
    with pytest.raises(InputError, match="no frames"):
        export_clip(character, np.zeros((0, character.nq)), FPS, str(tmp_path / "empty_clip.usd"))
    assert os.listdir(tmp_path) == []
