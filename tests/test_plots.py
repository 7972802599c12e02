"""Learning curves over several runs: binning, grouping, fault lines, labels, metrics, old runs."""

import csv
import json
import os

import numpy as np
import pytest

from baselines.common.plots import ENV_STEPS, SLOT_STEPS, curve_data, default_metric, draw, learning_curve

ANT_COLUMNS = ["env_step", "slot_step", "episode", "copy", "return", "length", "fault_active", "trainer_faults", "time"]
SOCCER_COLUMNS = ANT_COLUMNS + ["return_striker", "return_goalie", "goals_for", "goals_against", "result"]


def write_csv(path, columns, rows):
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, restval="")
        writer.writeheader()
        writer.writerows(rows)


def make_run(tmp_path, name, episodes, algo="ppo", mode="shared", env_id="faulty_ant-v0", partition="4x2",
             preset="PAPER_R2", faults=None, columns=ANT_COLUMNS):
    """A run directory by hand: ``episodes`` are dicts of the columns that matter to the test."""
    run_dir = tmp_path / name
    run_dir.mkdir()
    env_kwargs = {"partition": partition} if partition else {}
    config = {"algo": algo, "EnvConfig": {"env_id": env_id, "env_kwargs": env_kwargs, "preset": preset},
              "RunConfig": {"seed": 0, "mode": mode}}
    (run_dir / "config.json").write_text(json.dumps(config))
    rows = [{"episode": i, "copy": 0, "length": 100, "fault_active": 0, "trainer_faults": "", "time": i, **e}
            for i, e in enumerate(episodes)]
    write_csv(run_dir / "episodes.csv", columns, rows)
    if faults is not None:
        write_csv(run_dir / "trainer_faults.csv", ["env_step", "episode", "fault"],
                  [{"env_step": step, "episode": 0, "fault": fault} for step, fault in faults])
    return str(run_dir)


def episodes(*step_returns):
    return [{"env_step": step, "slot_step": 4 * step, "return": ret} for step, ret in step_returns]


def test_curve_is_the_mean_of_the_runs_binned_returns_with_a_min_max_band(tmp_path):
    # Two bins of 50 env steps: run a averages 2 then 5, run b 4 then 7.
    a = make_run(tmp_path, "a", episodes((10, 1.0), (20, 3.0), (100, 5.0)))
    b = make_run(tmp_path, "b", episodes((30, 4.0), (90, 7.0)))
    (curve,) = curve_data([a, b], bins=2).curves
    np.testing.assert_allclose(curve.x, [25.0, 75.0])
    np.testing.assert_allclose(curve.mean, [3.0, 6.0])
    np.testing.assert_allclose(curve.low, [2.0, 5.0])
    np.testing.assert_allclose(curve.high, [4.0, 7.0])


def test_empty_bins_are_left_out_and_nan_returns_ignored(tmp_path):
    a = make_run(tmp_path, "a", episodes((10, 1.0), (15, float("nan")), (100, 5.0)))
    (curve,) = curve_data([a], bins=4).curves
    np.testing.assert_allclose(curve.x, [12.5, 87.5])
    np.testing.assert_allclose(curve.mean, [1.0, 5.0])


def test_runs_are_grouped_by_algo_and_mode(tmp_path):
    ppo = [make_run(tmp_path, f"ppo{s}", episodes((10, s), (100, s))) for s in range(3)]
    a2c = make_run(tmp_path, "a2c", episodes((10, 9.0), (100, 9.0)), algo="a2c")
    ind = make_run(tmp_path, "ind", episodes((10, 5.0), (100, 5.0)), mode="independent")
    data = curve_data([*ppo, a2c, ind], bins=2)
    assert [c.legend for c in data.curves] == ["ppo (3 runs)", "a2c (1 run)", "ppo independent (1 run)"]
    np.testing.assert_allclose(data.curves[0].mean, [1.0, 1.0])
    np.testing.assert_allclose(data.curves[1].mean, [9.0, 9.0])
    fig = draw(data)
    assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()] == [c.legend for c in data.curves]
    # A band for the group of three, none for single runs.
    assert len(fig.axes[0].collections) == 1


def test_default_title_names_the_metric_env_and_partition(tmp_path):
    run = make_run(tmp_path, "a", episodes((10, 1.0)), preset="")
    data = curve_data([run])
    assert data.title == "faulty_ant-v0 4x2 — episode return (mean over agents)"
    assert data.xlabel == ENV_STEPS
    ax = draw(data).axes[0]
    assert (ax.get_title(), ax.get_xlabel(), ax.get_ylabel()) == (data.title, ENV_STEPS, data.ylabel)
    assert curve_data([run], title="mine").title == "mine"


def test_runs_of_different_settings_name_theirs_in_the_label(tmp_path):
    r1 = make_run(tmp_path, "r1", episodes((10, 1.0)), preset="PAPER_R1")
    r2 = make_run(tmp_path, "r2", episodes((10, 2.0)), preset="PAPER_R2")
    data = curve_data([r1, r2])
    assert [c.label for c in data.curves] == ["ppo, faulty_ant-v0 4x2 PAPER_R1", "ppo, faulty_ant-v0 4x2 PAPER_R2"]
    assert data.title == "episode return (mean over agents)"


def test_fault_line_is_at_the_env_step_the_fault_fired(tmp_path):
    fault = "step=20000:dead(leg_1)"
    rows = episodes((10_000, 1.0), (20_800, 0.5), (30_000, 0.7))
    for row in rows[1:]:
        row["trainer_faults"] = fault
    runs = [make_run(tmp_path, f"s{s}", rows, faults=[(20_000, fault)]) for s in range(2)]
    data = curve_data(runs)
    assert data.faults == [(20_000.0, fault)]  # once, however many seeds fired it
    ax = draw(data).axes[0]
    assert [line.get_xdata()[0] for line in ax.get_lines() if line.get_color() == "red"] == [20_000.0]
    assert [t.get_text().strip() for t in ax.texts] == [fault]


def test_old_runs_are_plotted_against_slot_steps(tmp_path):
    fault = "episode=2:dead(leg_1)"
    rows = [{"global_step": step, "return": ret, "trainer_faults": fault if step >= 300 else ""}
            for step, ret in ((100, 1.0), (150, 2.0), (300, 3.0), (400, 4.0))]
    old_columns = ["global_step", "episode", "copy", "return", "length", "fault_active", "trainer_faults", "time"]
    old = make_run(tmp_path, "old", rows, columns=old_columns)
    data = curve_data([old], bins=2)
    assert data.xlabel == SLOT_STEPS
    np.testing.assert_allclose(data.curves[0].mean, [1.5, 3.5])
    assert data.faults == [(300.0, fault)]  # the first episode logged with it: all an old run knows
    path = learning_curve([old], str(tmp_path / "old.png"))
    assert os.path.getsize(path) > 0


def soccer_episodes(*goals):
    return [{"env_step": 50 + 100 * i, "return": 0.0, "goals_for": gf, "goals_against": ga,
             "result": int(np.sign(gf - ga))} for i, (gf, ga) in enumerate(goals)]


def test_soccer_metrics_and_default(tmp_path):
    soccer = make_run(tmp_path, "soccer", soccer_episodes((2, 0), (0, 1), (1, 1), (3, 1)),
                      env_id="soccer_twos-v0", partition="", preset="", columns=SOCCER_COLUMNS)
    ant = make_run(tmp_path, "ant", episodes((10, 1.0)))
    assert default_metric([soccer]) == "goal_difference"
    assert default_metric([ant]) == "return"
    # One bin per two episodes: goal differences (2, -1) then (0, 2); wins (1, 0) then (0, 1).
    np.testing.assert_allclose(curve_data([soccer], metric="goal_difference", bins=2).curves[0].mean, [0.5, 1.0])
    np.testing.assert_allclose(curve_data([soccer], metric="win_rate", bins=2).curves[0].mean, [0.5, 0.5])
    np.testing.assert_allclose(curve_data([soccer], metric="length", bins=2).curves[0].mean, [100.0, 100.0])
    assert curve_data([soccer], metric="win_rate").title == "soccer_twos-v0 — win rate (share of episodes won)"


def test_a_metric_a_run_lacks_names_the_valid_ones(tmp_path):
    soccer = make_run(tmp_path, "soccer", soccer_episodes((1, 0)), env_id="soccer_twos-v0", columns=SOCCER_COLUMNS)
    ant = make_run(tmp_path, "ant", episodes((10, 1.0)))
    with pytest.raises(ValueError, match="'win_rate'.*valid for these runs: return, length$"):
        curve_data([soccer, ant], metric="win_rate")
    with pytest.raises(ValueError, match="'reward'.*valid for these runs: return, goal_difference, win_rate, length"):
        curve_data([soccer], metric="reward")


def test_no_finished_episodes_is_a_clear_error(tmp_path):
    empty = make_run(tmp_path, "empty", [])
    with pytest.raises(ValueError, match="no finished episodes"):
        learning_curve([empty], str(tmp_path / "x.png"))


def test_a_fault_line_beside_other_groups_names_the_runs_that_fired_it(tmp_path):
    """Issue 35: one run's fault drawn across another algorithm's curve said nothing of whose it was."""
    faulty = make_run(tmp_path, "a", episodes(*[(s, 1.0) for s in range(0, 1000, 100)]), algo="ppo",
                      faults=[(500, "dead(leg_1)")])
    healthy = make_run(tmp_path, "b", episodes(*[(s, 2.0) for s in range(0, 1000, 100)]), algo="mappo")
    data = curve_data([faulty, healthy])
    assert data.fired_by == {(500.0, "dead(leg_1)"): ["ppo"]}
    fig = draw(data)
    texts = [t.get_text() for t in fig.axes[0].texts]
    assert texts == [" dead(leg_1) (ppo)"]
    ppo_line = next(line for line in fig.axes[0].get_lines() if line.get_label().startswith("ppo"))
    fault_line = [line for line in fig.axes[0].get_lines() if line.get_linestyle() == "--"][0]
    assert fault_line.get_color() == ppo_line.get_color()
