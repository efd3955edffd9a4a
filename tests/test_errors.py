"""Every input file of every subcommand, missing, empty or corrupt: exit code 2 and one line naming it.

In-process (``binpick.cli.main``), so that the whole matrix costs seconds; ``tests/test_cli.py``
runs the real executable for the same contract on a few of them.
"""

import errno
import json
import os

import cv2
import numpy as np
import pytest

from binpick import config
from binpick.camera import Intrinsics
from binpick.cli import main
from binpick.pretrained import model_path

KINDS = ("missing", "empty", "corrupt")


@pytest.fixture(scope="module")
def frame(tmp_path_factory):
    """A valid small frame on disk: depth (mm PNG), colour, intrinsics; a camera 0.5 m above the floor."""
    folder = tmp_path_factory.mktemp("frame")
    depth = np.full((48, 64), 500, np.uint16)
    cv2.imwrite(str(folder / "depth.png"), depth)
    cv2.imwrite(str(folder / "color.png"), np.zeros((48, 64, 3), np.uint8))
    config.save(Intrinsics(64, 48, 50.0, 50.0, 32.0, 24.0), folder / "intrinsics.json")
    return folder


def bad_file(folder, name: str, kind: str):
    """A path to a file ``name`` that is missing, empty, or holds bytes of no format at all."""
    path = folder / kind / name
    path.parent.mkdir(parents=True, exist_ok=True)
    if kind == "empty":
        path.write_bytes(b"")
    elif kind == "corrupt":
        path.write_bytes(b"\x89\x00{not: [valid\xff\xfe" * 7)
    return path


def bad_model_folder(folder, kind: str):
    """A checkpoint folder that is missing, empty, or has a corrupt model card."""
    path = folder / kind / "model"
    if kind != "missing":
        path.mkdir(parents=True, exist_ok=True)
    if kind == "corrupt":
        (path / "model.json").write_text("{not json")
    return path


def frame_args(frame, **replace):
    files = {"--depth": frame / "depth.png", "--intrinsics": frame / "intrinsics.json", **replace}
    return [part for option, path in files.items() for part in (option, str(path))] + ["--depth-unit", "mm"]


FILE_CASES = {
    # case id: (file name, argv given the bad path, the frame folder and an output folder)
    "ortho --depth": ("depth.png", lambda p, f, o: ["ortho", *frame_args(f, **{"--depth": p}), "--out", o]),
    "ortho --intrinsics": (
        "intrinsics.json",
        lambda p, f, o: ["ortho", *frame_args(f, **{"--intrinsics": p}), "--out", o],
    ),
    "ortho --color": ("color.png", lambda p, f, o: ["ortho", *frame_args(f), "--color", p, "--out", o]),
    "ortho --pose": ("pose.json", lambda p, f, o: ["ortho", *frame_args(f), "--pose", p, "--out", o]),
    "ortho --bin": ("bin.json", lambda p, f, o: ["ortho", *frame_args(f), "--bin", p, "--out", o]),
    "plan --gripper": ("gripper.json", lambda p, f, o: ["plan", *frame_args(f), "--gripper", p]),
    "plan --intrinsics (3x3 text)": ("K.txt", lambda p, f, o: ["plan", *frame_args(f, **{"--intrinsics": p})]),
    "learn --config": ("learn.json", lambda p, f, o: ["learn", "--out", o, "--config", p]),
    "train --store": ("attempts.sqlite", lambda p, f, o: ["train", "--store", p, "--out", o]),
    "validate": ("attempts.sqlite", lambda p, f, o: ["validate", p]),
    "bench --gripper": ("gripper.json", lambda p, f, o: ["bench", "1-of-1", "--gripper", p]),
    "bench --bin": ("bin.json", lambda p, f, o: ["bench", "1-of-1", "--bin", p]),
    "report --store": ("attempts.sqlite", lambda p, f, o: ["report", "--results", o, "--store", p]),
    "report --aux-store": ("attempts.sqlite", lambda p, f, o: ["report", "--results", o, "--aux-store", p]),
    "sim --gripper": ("gripper.json", lambda p, f, o: ["sim", "--gripper", p, "--out", o]),
    "sim --bin": ("bin.json", lambda p, f, o: ["sim", "--bin", p, "--out", o]),
}

MODEL_CASES = {
    "plan --model": lambda p, f, o: ["plan", *frame_args(f), "--color", str(f / "color.png"), "--model", p],
    "timing --model": lambda p, f, o: ["timing", "--repeats", "1", "--model", p],
    "bench --model": lambda p, f, o: ["bench", "1-of-1", "--attempts", "1", "--model", p],
    "export CHECKPOINT": lambda p, f, o: ["export", p],
    "compare --model": lambda p, f, o: ["compare", "base", "--scenario", "1-of-1", "--episodes", "1", "--model", p],
}


def run(argv, capsys) -> tuple[int, str]:
    code = main([str(part) for part in argv])
    return code, capsys.readouterr().err.strip()


def assert_one_line_naming(code: int, message: str, command: str, name: str) -> None:
    assert code == 2, message
    assert "\n" not in message and message.startswith(f"binpick {command}: error: "), message
    assert name in message, message


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("case", FILE_CASES)
def test_a_missing_empty_or_corrupt_input_file_is_one_line_and_exit_2(case, kind, frame, tmp_path, capsys):
    name, argv = FILE_CASES[case]
    path = bad_file(tmp_path, name, kind)
    code, message = run(argv(path, frame, tmp_path / "out"), capsys)
    assert_one_line_naming(code, message, case.split()[0], name)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("case", MODEL_CASES)
def test_a_missing_empty_or_corrupt_model_folder_is_one_line_and_exit_2(case, kind, frame, tmp_path, capsys):
    path = bad_model_folder(tmp_path, kind)
    code, message = run(MODEL_CASES[case](path, frame, tmp_path / "out"), capsys)
    assert_one_line_naming(code, message, case.split()[0], "model")


@pytest.mark.parametrize("damaged", ["weights.safetensors", "model.onnx"])
def test_corrupt_weights_are_one_line_naming_the_file(damaged, frame, tmp_path, capsys):
    shipped = model_path("sim-6dof-v8")
    folder = tmp_path / "model"
    folder.mkdir()
    for part in shipped.iterdir():
        (folder / part.name).write_bytes(b"\x00garbage" if part.name == damaged else part.read_bytes())
    backend = "onnx" if damaged.endswith("onnx") else "torch"
    argv = ["plan", *frame_args(frame), "--color", frame / "color.png", "--model", folder, "--backend", backend]
    code, message = run(argv, capsys)
    assert_one_line_naming(code, message, "plan", damaged)


def test_null_focal_length_is_one_line(frame, tmp_path, capsys):
    intrinsics = json.loads((frame / "intrinsics.json").read_text())
    path = tmp_path / "intrinsics.json"
    path.write_text(json.dumps({**intrinsics, "fx": None}))
    code, message = run(["ortho", *frame_args(frame, **{"--intrinsics": path}), "--out", tmp_path / "out"], capsys)
    assert_one_line_naming(code, message, "ortho", "intrinsics.json")


def test_an_output_path_that_is_a_file_or_read_only_is_one_line(frame, tmp_path, capsys):
    in_the_way = tmp_path / "taken"
    in_the_way.write_text("a file where the output folder should go")
    code, message = run(["ortho", *frame_args(frame), "--out", in_the_way], capsys)
    assert_one_line_naming(code, message, "ortho", "taken")
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    if _cannot_write(locked):  # root writes anyway: then the next test covers it
        code, message = run(["ortho", *frame_args(frame), "--out", locked / "out"], capsys)
        assert_one_line_naming(code, message, "ortho", "locked")


def _cannot_write(folder) -> bool:
    """Whether this process really cannot write into ``folder`` (root can, whatever the mode says)."""
    try:
        (folder / "probe").write_text("")
    except PermissionError:
        return True
    (folder / "probe").unlink()
    return False


def test_a_bug_keeps_its_traceback(frame, tmp_path, monkeypatch):
    """A ValueError that is not a BinpickError is a bug: it propagates (exit 1 with a traceback)."""
    import binpick.cli.frames as frames

    def broken(*args, **kwargs):
        raise ValueError("an internal invariant broke")

    monkeypatch.setattr(frames, "load_frame_and_bin", broken)
    with pytest.raises(ValueError, match="internal invariant"):
        main(["ortho", *map(str, frame_args(frame)), "--out", str(tmp_path / "out")])


@pytest.mark.parametrize("number", [errno.ENOSPC, errno.EROFS, errno.EACCES])
def test_a_full_disk_or_read_only_output_is_one_line_and_exit_2(number, frame, tmp_path, monkeypatch, capsys):
    import binpick.cli.frames as frames

    def write_fails(path, *args, **kwargs):
        raise OSError(number, os.strerror(number), str(path))

    monkeypatch.setattr(frames, "write_png", write_fails, raising=False)
    import binpick.view.draw as draw

    monkeypatch.setattr(draw, "write_png", write_fails)
    code, message = run(["ortho", *frame_args(frame), "--out", tmp_path / "out"], capsys)
    assert_one_line_naming(code, message, "ortho", "ortho.png")
    assert os.strerror(number) in message
