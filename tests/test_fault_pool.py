"""Fault-aware training (``--fault-pool standard:train``): every episode of every copy runs under
the condition its pure draw names, from its reset on, in the batched and the per-copy VecEnvs,
and a resumed run continues exactly."""

import dataclasses
import os

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from baselines.__main__ import main as cli  # noqa: E402
from baselines.common.driver import RunDriver  # noqa: E402
from baselines.common.faultspec import FaultPool  # noqa: E402
from baselines.common.run import read_csv  # noqa: E402
from pz_faultyrobots.faults import Fault  # noqa: E402
from pz_faultyrobots.suite import suite  # noqa: E402

ANT = ["--preset", "PAPER_R2", "--env-kwargs", '{"partition": "4x2", "max_cycles": 20}', "--n-envs", "3"]
MAPPO = ["--algo", "mappo", "--algo-n-steps", "20", "--algo-hidden", "16,16"]


def train(capsys, *args) -> str:
    assert cli(["train", "--no-progress", "--eval-episodes", "1", *args]) == 0
    return capsys.readouterr().out.split("run: ")[1].split("\n")[0]


def test_the_draw_is_a_pure_function_and_the_schedule_holds_two_episodes():
    pool = FaultPool("standard:train", seed=4)
    train_split = [c.faults for c in suite(split="train")]
    assert pool.conditions == train_split
    draws = [pool.condition(c, e) for c in range(3) for e in range(50)]
    assert draws == [FaultPool("standard@1:train", 4).condition(c, e) for c in range(3) for e in range(50)]
    assert len(set(draws)) > 30 and all(d in train_split for d in draws)
    assert draws[:50] != draws[50:100]  # each copy its own sequence
    assert draws != [FaultPool("standard:train", 5).condition(c, e) for c in range(3) for e in range(50)]
    schedule = [Fault.parse(f) for f in pool.schedule(1, 7)]
    now, later = pool.condition(1, 7), pool.condition(1, 8)
    assert [str(dataclasses.replace(f, start_episode=0, end_episode=None)) for f in schedule] == [*now, *later]
    assert [(f.start_episode, f.end_episode) for f in schedule] == [(7, 8)] * len(now) + [(8, 9)] * len(later)
    for text, match in [("standard", "SUITE"), ("big:train", "Unknown suite"), ("standard:holdout", "Unknown split"),
                        ("standard@9:train", "Unknown version")]:
        with pytest.raises(ValueError, match=match):
            FaultPool(text, 0)


@pytest.mark.parametrize("batched", ["--batched", "--no-batched"])
def test_every_episode_runs_under_its_drawn_condition_from_its_reset(tmp_path, capsys, monkeypatch, batched):
    seen = {}  # (copy, episode) -> the faults its env drew, read after each step
    original = RunDriver.on_step

    def recording(self, rewards, dones, infos, losses=None):
        n = self.n_agents
        indices = [c * n for c in range(self.n_copies)]
        for c, (episode, drawn) in enumerate(zip(self.venv.get_attr("episode", indices=indices),
                                                 self.venv.get_attr("episode_faults", indices=indices))):
            seen.setdefault((c, episode), set()).add(tuple(str(dataclasses.replace(f, start_episode=0, end_episode=None))
                                                           for f in drawn))
        return original(self, rewards, dones, infos, losses)

    monkeypatch.setattr(RunDriver, "on_step", recording)
    run = train(capsys, *MAPPO, *ANT, batched, "--fault-pool", "standard:train", "--seed", "3", "--total-timesteps",
                "300", "--runs-dir", str(tmp_path))
    pool = FaultPool("standard:train", 3)
    assert len(seen) >= 3 * 4
    for (c, episode), drawn in seen.items():
        assert drawn == {pool.condition(c, episode)}, (c, episode)  # from the reset on: one condition a whole episode
    rows = read_csv(os.path.join(run, "episodes.csv"))
    assert all(int(r["fault_active"]) == 1 for r in rows)  # every condition of the suite acts from the first step


def test_a_resumed_fault_aware_run_continues_exactly(tmp_path, capsys):
    common = [*MAPPO, *ANT, "--fault-pool", "standard:train", "--seed", "1"]
    whole = train(capsys, *common, "--total-timesteps", "360", "--runs-dir", str(tmp_path / "whole"))
    first = train(capsys, *common, "--total-timesteps", "180", "--runs-dir", str(tmp_path / "first"))
    second = train(capsys, *MAPPO, "--resume", os.path.join(first, "checkpoints", "final.zip"), "--total-timesteps",
                   "180", "--runs-dir", str(tmp_path / "second"))

    def returns(run):
        return [(r["copy"], float(r["return"])) for r in read_csv(os.path.join(run, "episodes.csv"))]

    np.testing.assert_array_equal([r for _, r in returns(whole)], [r for _, r in returns(first) + returns(second)])


def test_a_schedule_changing_only_later_episodes_keeps_this_episodes_draws():
    """What the pool's update after each reset relies on: the running episode is not redrawn."""
    import pz_faultyrobots

    env = pz_faultyrobots.make("faulty_ant-v0", faults=["sensor_stuck(leg_1)", "noisy(leg_2, probability=0.5)"])
    env.reset(seed=0)
    env.step({a: np.ones(2, dtype=np.float32) for a in env.agents})
    drawn, rng = env.injector._drawn, env.injector.rng.bit_generator.state
    frozen = [d.frozen.copy() if d.frozen is not None else None for d in drawn]
    env.set_faults([*map(str, env.faults), "dead(leg_3, start_episode=1)"])  # only the next episode changes
    assert env.injector._drawn is drawn and env.injector.rng.bit_generator.state == rng
    assert [d.frozen for d in env.injector._drawn][0] is not None and np.array_equal(drawn[0].frozen, frozen[0])
    env.set_faults(["dead(leg_3)"])  # this episode changes: redrawn
    assert env.injector._drawn is not drawn and [str(f) for f in env.episode_faults] == ["dead(leg_3)"]
