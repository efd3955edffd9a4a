"""The layering contract at run time: the core never needs the simulator or torch (the package map in
``binpick/__init__.py``; tests/test_architecture.py checks the imports in the source)."""

import json
import os
import subprocess
import sys
import textwrap

import pytest

CORE_MODULES = [
    "binpick",
    "binpick.geometry",
    "binpick.camera",
    "binpick.frame",
    "binpick.workspace",
    "binpick.ortho",
    "binpick.window",
    "binpick.view.draw",
    "binpick.synthetic",
    "binpick.config",
    "binpick.lateral",
    "binpick.gripper",
    "binpick.cli",
    "binpick.eval.demo",
    "binpick.info",
]


def _run_with_blocked(blocked: list[str], code: str) -> subprocess.CompletedProcess:
    script = textwrap.dedent(f"""
        import sys
        class Block:
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in {blocked!r}:
                    raise ImportError(f"blocked for this test: {{name}}")
        sys.meta_path.insert(0, Block())
    """) + textwrap.dedent(code)
    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)


def test_core_imports_and_runs_without_mujoco_or_torch():
    code = (
        "import importlib\n"
        + "".join(f"importlib.import_module({m!r})\n" for m in CORE_MODULES)
        + textwrap.dedent("""
        import numpy as np
        from binpick import Bin, OrthoSpec, render_points
        image = render_points(np.array([[0.0, 0.0, 0.01]]), OrthoSpec.for_bin(Bin()))
        assert image.known.sum() == 1
        assert not any(name.split(".")[0] in ("mujoco", "torch", "onnxruntime") for name in sys.modules)
        print("ok")
    """)
    )
    result = _run_with_blocked(["mujoco", "torch", "onnxruntime"], code)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "ok"


def test_info_works_without_optional_packages():
    result = _run_with_blocked(
        ["mujoco", "torch", "onnxruntime"], "from binpick.cli import main; sys.exit(main(['info', '--json']))"
    )
    assert result.returncode == 0, result.stderr


def test_simulator_never_imports_torch():
    code = textwrap.dedent("""
        import os
        os.environ.setdefault("MUJOCO_GL", "egl")
        from binpick.sim.world import SimCell
        cell = SimCell(None, "train", count=2, seed=0)
        cell.observe()
        assert "torch" not in sys.modules
        print("ok")
    """)
    result = _run_with_blocked(["torch"], code)
    if "No module named 'mujoco'" in result.stderr:
        import pytest

        pytest.skip("mujoco is not installed")
    assert result.returncode == 0, result.stderr


@pytest.mark.slow  # a subprocess that loads the shipped model: the slow tier
def test_planning_with_the_shipped_model_needs_no_torch():
    import importlib.util

    import pytest

    if importlib.util.find_spec("onnxruntime") is None:
        pytest.skip("onnxruntime is not installed")
    code = textwrap.dedent("""
        import numpy as np
        from binpick.camera import D435_640x480, Camera, look_at
        from binpick.gripper import Gripper
        from binpick.model.backend import load_model
        from binpick.pretrained import model_path
        from binpick.planner import Planner
        from binpick.synthetic import SyntheticScene
        scene = SyntheticScene.random(np.random.default_rng(0), 8)
        frame = scene.render(Camera(D435_640x480, look_at((0, 0, 0.45), (0, 0, 0))))
        model = load_model(model_path("sim-6dof-v8"))
        result = Planner(model, Gripper(), scene.bin).plan(frame)
        assert result.grasps and type(model.backend).__name__ == "OnnxBackend"
        assert "torch" not in sys.modules and "mujoco" not in sys.modules
        print("ok")
    """)
    result = _run_with_blocked(["torch", "mujoco"], code)
    assert result.returncode == 0, result.stderr


@pytest.mark.slow
def test_timing_runs_the_shipped_model_without_torch():
    code = """
        import json, io, contextlib
        from binpick.cli import main
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            assert main(["timing", "--repeats", "1", "--backend", "onnx", "--json"]) == 0
        report = json.loads(out.getvalue())
        assert "small/shipped/6dof" in report["configurations"] and "large/shipped/6dof" in report["configurations"]
        assert not any(key.split("/")[1] == "paper" for key in report["configurations"])  # built in torch
        assert "torch" not in sys.modules
    """
    result = _run_with_blocked(["torch"], code)
    assert result.returncode == 0, result.stderr


def test_importing_the_package_and_the_cli_leaves_numba_and_opencv_to_planning():
    code = textwrap.dedent("""
        import binpick, binpick.cli, binpick.lateral
        assert not any(name.split(".")[0] in ("numba", "cv2") for name in sys.modules), "imported too early"
        assert {"Pose", "OrthoSpec"} <= set(dir(binpick)) and "LateralController" in dir(binpick.lateral)
        assert binpick.lateral.LateralController.__module__ == "binpick.lateral.controller"
        assert binpick.render_points is binpick.ortho.render_points and "numba" not in sys.modules
        import numpy as np
        binpick.render_points(np.zeros((1, 3)), binpick.OrthoSpec.for_bin(binpick.Bin()))
        assert "numba" in sys.modules  # the first kernel called starts it
        try:
            binpick.no_such_name
        except AttributeError as error:
            print(error)
    """)
    result = _run_with_blocked([], code)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "module 'binpick' has no attribute 'no_such_name'"


def test_info_names_the_version_and_the_commit_of_this_checkout():
    import json
    import re
    import shutil

    import binpick
    from binpick.info import provenance

    result = _run_with_blocked(["mujoco", "torch"], "from binpick.cli import main; sys.exit(main(['info', '--json']))")
    source = json.loads(result.stdout)["binpick"]
    assert source["version"] == binpick.__version__ == provenance()["version"]
    if shutil.which("git") is None:
        pytest.skip("no git to compare with")
    here = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=binpick.__path__[0])
    if here.returncode != 0:
        assert source["commit"] is None and source["dirty"] is None  # an installed package: no commit to name
    else:
        assert re.fullmatch(r"[0-9a-f]{40}", source["commit"]) and source["commit"] == here.stdout.strip()
        assert isinstance(source["dirty"], bool)


@pytest.mark.slow  # two plan processes; in a fresh clone the compiled one fills numba's cache
def test_one_plan_without_numba_gives_the_compiled_plans_grasps(frame_files):
    """``binpick plan`` interprets the kernels and never starts numba (binpick.jit: its start costs
    more than one plan); compiled in another process, the grasps are the same to the last bit."""
    names = {"depth": "depth.png", "color": "color.png", "intrinsics": "intrinsics.json", "pose": "pose.json"}
    options = ["--depth-unit", "mm", "--bin", str(frame_files / "bin.json")]
    options += [item for key, name in names.items() for item in (f"--{key}", str(frame_files / name))]
    code = f"""
        from binpick.cli import main
        main(["plan", "--json", *{options!r}])
        assert "numba" not in sys.modules
    """
    interpreted = _run_with_blocked([], code)
    compiled = subprocess.run(
        [sys.executable, "-m", "binpick", "plan", "--json", *options],
        capture_output=True, text=True, timeout=300, env={**os.environ, "BINPICK_JIT": "compile"},
    )  # fmt: skip
    assert interpreted.returncode == 0 and compiled.returncode == 0, interpreted.stderr + compiled.stderr
    grasps = [json.loads(result.stdout)["grasps"] for result in (interpreted, compiled)]
    assert grasps[0] == grasps[1] and len(grasps[0]) > 0
