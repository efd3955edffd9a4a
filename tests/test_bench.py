"""binpick bench / report at toy size: the real CLI, the real simulator, few attempts."""

import json
import subprocess
import sys

import numpy as np
import pytest

from binpick.geometry import transform_points
from binpick.workspace import Bin


def test_bin_facing_camera_puts_the_whole_floor_above_a_plane_square_to_the_camera():
    from binpick.camera import look_at

    bin = Bin()
    T_world_cam = look_at(
        (0.0, -0.45 * np.sin(0.4), 0.45 * np.cos(0.4)), (0.0, 0.0, 0.0), image_up_world=(0.0, 1.0, 0.0)
    )
    facing = bin.facing_camera(T_world_cam, clearance=0.005)
    R = facing.T_world_bin[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(R[:, 2], -T_world_cam[:3, 2], atol=1e-12)  # plane normal towards the camera
    assert facing.wall_height == 0.0 and facing.inner_size == bin.inner_size
    hx, hy = bin.half_extents
    corners = np.array([[sx * hx, sy * hy, 0.0] for sx in (-1, 1) for sy in (-1, 1)])
    heights = transform_points(np.linalg.inv(facing.T_world_bin), corners)[:, 2]
    assert heights.min() == pytest.approx(0.005, abs=1e-9)
    # Tilted by 0.4 rad about x: the floor rises across the image's y by tan(0.4) per metre.
    assert heights.max() - heights.min() == pytest.approx(2 * hy * np.sin(0.4), abs=1e-9)
    # floor_plane: the real floor seen from the tilted plane, at every point of the floor
    rng = np.random.default_rng(0)
    floor_points = np.column_stack([rng.uniform(-0.3, 0.3, 20), rng.uniform(-0.3, 0.3, 20), np.zeros(20)])
    local = transform_points(np.linalg.inv(facing.T_world_bin), floor_points)
    np.testing.assert_allclose(facing.floor_height(local[:, 0], local[:, 1]), local[:, 2], atol=1e-12)
    assert bin.floor_height(0.1, -0.2) == 0.0  # a bin on its own floor
    with pytest.raises(ValueError, match="looks along"):
        bin.facing_camera(look_at((0.5, 0.0, 0.0), (0.0, 0.0, 0.0), image_up_world=(0.0, 0.0, 1.0)))


def test_lateral_histogram_by_hand():
    from binpick.eval.report import lateral_histogram

    rows = lateral_histogram(
        np.array([0.0, 0.01, 0.3, 2.0]),
        np.array([0.0, 0.0, 0.0, -0.02]),
        np.array([1, 0, 1, 1]),
        edges=np.array([-0.5, 0.0, 0.25, 0.5]),
    )
    assert [r["count_b"] for r in rows] == [0, 2, 2]  # 2.0 rad is counted in the last bin
    assert [r["count_c"] for r in rows] == [1, 3, 0]
    assert rows[1]["success_b"] == 0.5 and rows[2]["success_b"] == 1.0 and np.isnan(rows[2]["success_c"])


def _bench(*args, timeout=600):
    return subprocess.run(
        [sys.executable, "-m", "binpick", "bench", *args], capture_output=True, text=True, timeout=timeout
    )


@pytest.mark.slow
def test_bench_runs_a_scenario_and_report_puts_it_in_table_one(tmp_path):
    mujoco = pytest.importorskip("mujoco")
    out = tmp_path / "results"
    done = _bench(
        "1-of-1", "--policy", "heuristic", "random", "--attempts", "3", "--out", str(out / "bench"), "--json", "-"
    )
    assert done.returncode == 0, done.stderr
    payload = json.loads(done.stdout)
    assert [r["policy"] for r in payload["results"]] == ["heuristic", "random"]
    for result in payload["results"]:
        assert result["attempts"] >= 3 and result["attempts"] == sum(e["attempts"] for e in result["episodes"])
        assert result["successes"] == sum(e["successes"] for e in result["episodes"])
        assert result["grasp_rate"] == pytest.approx(result["successes"] / result["attempts"])
        p = result["grasp_rate"]
        assert result["standard_error"] == pytest.approx(np.sqrt(p * (1 - p) / result["attempts"]))
        assert result["paper"]["grasp_rate"] == 1.0
        assert result["config"]["sim"]["gripper"]["finger_length"] > 0  # the resolved defaults are written out
        assert result["config"]["packages"]["mujoco"] == mujoco.__version__  # chaotic physics: say which build
        assert result["config"]["provenance"]["version"] == result["config"]["binpick"]  # and which code
        assert [e["seed"] for e in result["episodes"]] == list(range(len(result["episodes"])))
    assert sorted(p.name for p in (out / "bench").iterdir()) == ["1-of-1.heuristic.json", "1-of-1.random.json"]
    report = subprocess.run(
        [sys.executable, "-m", "binpick", "report", "--results", str(out)], capture_output=True, text=True, timeout=300
    )
    assert report.returncode == 0, report.stderr
    text = (out / "REPORT.md").read_text()
    heuristic = payload["results"][0]
    row = next(line for line in text.splitlines() if line.startswith("| 1-of-1 |"))
    assert f"{100 * heuristic['grasp_rate']:.1f} ± {100 * heuristic['standard_error']:.1f} %" in row
    assert "not run" in row  # no model row was measured: said so, not invented
    assert "Not measured yet" in text  # no timing.json


def test_bench_refuses_bad_input_with_a_message():
    unknown = _bench("7-of-3")
    assert unknown.returncode == 2 and "unknown scenario" in unknown.stderr
    training_seed = _bench("1-of-1", "--policy", "heuristic", "--seed", "10000000")
    assert training_seed.returncode == 2 and "benchmark seeds" in training_seed.stderr


def test_table_one_counts_the_episodes_that_reached_their_target():
    from binpick.eval.report import _episodes_done

    episodes = [
        {"stopped_because": reason}
        for reason in ("target reached", "attempt cap", "target reached", "no grasp proposed")
    ]
    assert _episodes_done({"episodes": episodes}) == "2/4 (1 without a grasp)"
    assert _episodes_done({"episodes": episodes[:3]}) == "2/3"
    lost = episodes + [{"stopped_because": "bin empty"}]
    assert _episodes_done({"episodes": lost}) == "2/5 (1 without a grasp, 1 lost the last object)"


@pytest.mark.slow  # a benchmark run
def test_report_states_the_share_of_near_planar_and_limit_angles(tmp_path):
    import csv

    from binpick.eval.report import lateral_histogram, write_report

    # 4 attempts: b = 0 (planar), 0.5 (at the limit) and twice 0.2; c planar in all but one.
    rows = lateral_histogram(np.array([0.0, 0.5, 0.2, 0.2]), np.array([0.0, 0.0, 0.0, -0.3]), np.array([1, 0, 1, 0]))
    with open(tmp_path / "lateral.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    text = write_report(tmp_path, log=lambda *_: None).read_text()
    assert (
        "4 training attempts. Near planar (|angle| < 0.1 rad): b 25 %, c 75 %; "
        "at the controller's limit (|angle| > 0.45 rad): b 25 %, c 0 %."
    ) in text


def test_table_one_gets_a_column_per_other_model_when_its_results_are_there(tmp_path):
    from binpick.eval.report import write_report

    def result(scenario, rate, attempts):
        return {
            "scenario": scenario,
            "policy": "model",
            "model": "m",
            "grasp_rate": rate,
            "attempts": attempts,
            "standard_error": 0.01,
            "episodes": [{"stopped_because": "target reached"}],
            "config": {},
            "declutter_rate": 0.9,
            "episodes_run": 1,
        }

    for folder, rate in (("bench", 0.5), ("bench-anycell", 0.75), ("bench-lateral", 0.25)):
        (tmp_path / folder).mkdir()
        for scenario in ("5-of-20", "held-out-clutter"):
            (tmp_path / folder / f"{scenario}.model.json").write_text(json.dumps(result(scenario, rate, 40)))
    text = write_report(tmp_path, log=lambda *_: None).read_text()
    header = "| ours (model) | attempts | episodes done | double picks | ours (any-cell model) | attempts |"
    assert header in text
    row = next(line for line in text.splitlines() if line.startswith("| 5-of-20 |"))
    assert "| 50.0 ± 1.0 % | 40 | 1/1 | not counted | 75.0 ± 1.0 % | 40 | 25.0 ± 1.0 % | 40 |" in row
    assert "held-out-clutter protocol (learned lateral): grasp success 25.0 ± 1.0 %" in text
    assert "held-out-clutter protocol (any-cell model): grasp success 75.0 ± 1.0 %, declutter rate 90.0 %" in text


def test_table_one_names_the_release_each_column_was_measured_with(tmp_path):
    from binpick.eval.report import write_report

    for folder, release in (("bench", "0.4.0"), ("bench-lateral", "0.3.0")):
        (tmp_path / folder).mkdir()
        for scenario, policy in (("5-of-20", "model"), ("1-of-1", "model")):
            row = {"scenario": scenario, "policy": policy, "model": "m", "grasp_rate": 0.5, "attempts": 4,
                   "standard_error": 0.1, "episodes": [], "config": {"binpick": release}}  # fmt: skip
            (tmp_path / folder / f"{scenario}.{policy}.json").write_text(json.dumps(row))
    text = write_report(tmp_path, log=lambda *_: None).read_text()
    assert "binpick release per column: learned lateral 0.3.0; model 0.4.0." in text


def test_the_second_simulators_rows_go_into_the_report(tmp_path):
    from binpick.eval.report import write_report

    (tmp_path / "bullet").mkdir()
    row = {"model": "m", "lateral": "model-based", "scene": "pile", "grasp_rate": 0.8, "standard_error": 0.04,
           "declutter_rate": 0.75, "double_picks": 1, "attempts": 90}  # fmt: skip
    (tmp_path / "bullet" / "m-model-based-pile.json").write_text(json.dumps(row))
    text = write_report(tmp_path, log=lambda *_: None).read_text()
    assert "## A second simulator written by others: PyBullet clutter removal" in text
    assert "| `m` | model-based | pile | 80.0 ± 4.0 % | 75.0 % | 1 | 90 |" in text


def test_the_arm_in_the_loop_rows_go_into_the_report(tmp_path):
    from binpick.eval.report import write_report

    phases = {"approach": 0.78, "lift": 0.82, "to_place": 0.7}
    summary = {"successes": 98, "attempts": 114, "picks_per_hour_serial": 712.4, "picks_per_hour_overlapped": 741.0,
               "median_phase_s": phases, "rejections": {"unreachable": 16}}  # fmt: skip
    run = {"args": {"scenario": "20-of-30", "limits": "panda", "base_distance": 0.75}, "summary": summary}
    (tmp_path / "arm_cycle_20-of-30.json").write_text(json.dumps(run))
    text = write_report(tmp_path, log=lambda *_: None).read_text()
    assert "## An arm in the loop: reach and picks per hour" in text
    assert "| 20-of-30 | panda | 0.75 m | 98/114 | 712 / 741 | 0.78, 0.82, 0.70 | unreachable 16 |" in text


def test_the_arm_in_the_physics_rows_go_into_the_report(tmp_path):
    from binpick.eval.report import write_report

    phases = {"to_pre_grasp": 0.69, "approach": 0.2, "close": 0.3, "lift": 0.4, "to_place": 0.7}
    physics = {"executed": 104, "refused": 1, "executed_with_contact": 2, "picks_per_hour": 1270.4,
               "median_phase_s": phases}  # fmt: skip
    base = [[1, 0, 0, 0.75], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    run = {"scenario": "20-of-30", "successes": 90, "attempts": 105, "arm": {"physics": physics},
           "config": {"bench": {"arm_limits": "panda", "T_base_world": base}}}  # fmt: skip
    (tmp_path / "arm_physics").mkdir()
    (tmp_path / "arm_physics" / "20-of-30_far.json").write_text(json.dumps(run))
    text = write_report(tmp_path, log=lambda *_: None).read_text()
    assert "## The arm in the physics: link contacts and picks per hour in simulated time" in text
    assert "| 20-of-30 | panda | 0.75 m | 90/105 | 2 of 104 | 1 | 1270 | 0.69, 0.20, 0.30, 0.40, 0.70 |" in text


@pytest.mark.slow
def test_bench_with_an_arm_executes_only_what_it_reaches_and_times_the_picks(tmp_path):
    pytest.importorskip("mujoco")
    pytest.importorskip("mink")
    pytest.importorskip("franky_sim")
    near, far = tmp_path / "near.json", tmp_path / "far.json"
    for path, x in ((near, 0.5), (far, 1.6)):  # the bin's centre 0.5 m, then 1.6 m (out of reach) from the base
        path.write_text(json.dumps({"T_base_world": [[1, 0, 0, x], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}))
    near_run = ("1-of-1", "--attempts", "2", "--robot", "fr3", "--base-pose", str(near))
    done = _bench(*near_run, "--arm-physics", "--json", "-")
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    arm = result["arm"]
    assert arm["robot"] == "fr3" and arm["picks_per_hour_serial"] > 0 and arm["arm_s"] > 0
    assert set(arm["median_phase_s"]) == {"to_pre_grasp", "approach", "close", "lift", "retreat", "to_place", "open"}
    physics = arm["physics"]  # the arm moved in the physics: every executed grasp timed and checked
    assert physics["executed"] == result["attempts"] and physics["arm_s"] > 0 and physics["picks_per_hour"] > 0
    assert set(physics["median_phase_s"]) == {"to_pre_grasp", "approach", "close", "lift", "to_place"}
    done = _bench("1-of-1", "--attempts", "2", "--robot", "fr3", "--base-pose", str(far), "--json", "-")
    result = json.loads(done.stdout)
    assert result["attempts"] == 0 and result["arm"]["rejections"]["unreachable"] >= 5  # nothing executed
    missing = _bench("1-of-1", "--robot", "fr3")
    assert missing.returncode == 2 and "--robot needs --base-pose" in missing.stderr
    no_arm = _bench("1-of-1", "--arm-physics")
    assert no_arm.returncode == 2 and "arm_physics needs a robot" in no_arm.stderr
