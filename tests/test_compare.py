"""The paired comparison: variants parsed, every variant tried on the same scenes, the sign test."""

import json
import math

import pytest

from binpick.cell.protocol import COLLISION_KINDS
from binpick.errors import ConfigError
from binpick.eval.compare import CompareConfig, planner_variant, sign_test, summarize
from binpick.eval.scenarios import DEVELOPMENT_SEEDS
from binpick.gripper import Gripper
from binpick.workspace import Bin


def test_sign_test_is_the_exact_two_sided_binomial():
    assert sign_test(0, 0) == 1.0
    assert sign_test(5, 5) == 1.0
    assert sign_test(8, 0) == pytest.approx(2 / 2**8)
    assert sign_test(13, 7) == pytest.approx(2 * sum(math.comb(20, k) for k in range(8)) / 2**20)
    assert sign_test(3, 9) == sign_test(9, 3)


def test_summary_counts_only_scenes_every_variant_attempted():
    rows = [
        {"a": 1, "b": 0},
        {"a": 0, "b": 1},
        {"a": 0, "b": 1},
        {"a": 1, "b": None},  # b found no grasp: not a paired scene
    ]
    summary = summarize(rows, ["a", "b"])
    assert summary["scenes"] == 3 and summary["attempts"] == 4
    b = summary["variants"][1]
    assert (b["successes"], b["wins"], b["losses"]) == (2, 2, 1)
    assert b["sign_test_p"] == pytest.approx(sign_test(2, 1))


def test_variants_set_planner_and_controller_fields_and_refuse_unknown_keys():
    text = "cautious:lateral_margin=0.05,b_gain=0,refine=2,widest_penalty=0.1,shallow_depth=0.005"
    label, planner = planner_variant(text, "sim-6dof-v8", Gripper(), Bin())
    assert label == "cautious"
    assert planner.config.lateral_margin == 0.05 and planner.config.refine == 2
    assert planner.config.widest_penalty == 0.1 and planner.config.shallow_depth == 0.005
    assert planner.config.lateral.b_gain == 0
    with pytest.raises(ConfigError, match="lateral_margin"):  # the error lists the planner keys
        planner_variant("x:no_such_key=1", "sim-6dof-v8", Gripper(), Bin())
    low, high = DEVELOPMENT_SEEDS
    with pytest.raises(ConfigError, match="development scene seeds"):
        CompareConfig(("base",), first_seed=low - 1)
    with pytest.raises(ConfigError, match="labels must differ"):
        CompareConfig(("a", "a:refine=1"), first_seed=low)


def test_compare_runs_every_variant_on_the_drivers_scenes(tmp_path):
    pytest.importorskip("mujoco")
    from binpick.cli import main

    out = tmp_path / "compare.json"
    first = DEVELOPMENT_SEEDS[0] + 123
    code = main(
        ["compare", "base", "upright:b_gain=0,c_gain=0", "--scenario", "1-of-1", "--episodes", "2"]
        + ["--first-seed", str(first), "--out", str(out)]
    )
    assert code == 0
    result = json.loads(out.read_text())
    rows = result["rows"]
    assert rows and {row["seed"] for row in rows} <= {first, first + 1}
    assert all(row["base"] in (0, 1, None) and row["upright"] in (0, 1, None) for row in rows)
    upright_angles = [row["upright_bc"] for row in rows if "upright_bc" in row]
    assert upright_angles and all(b == 0 and c == 0 for b, c in upright_angles)  # the variant really planned upright
    touched = [row[f"{label}_touched"] for row in rows for label in ("base", "upright") if f"{label}_touched" in row]
    assert len(touched) >= len(rows) and all(set(kinds) <= set(COLLISION_KINDS) for kinds in touched)
    assert result["config"]["planners"]["upright"]["lateral"]["b_gain"] == 0
    assert result["summary"]["variants"][0]["variant"] == "base"


def test_the_sign_test_holds_for_thousands_of_differing_cases():
    assert sign_test(1100, 1100) == 1.0 and sign_test(1300, 900) < 1e-15 and sign_test(3000, 0) == 0.0
