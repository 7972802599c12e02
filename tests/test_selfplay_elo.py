"""Self-play's Elo rating, ML-Agents' way: by hand, through a training run, and across a resume."""

import os

import pytest

from baselines.common.selfplay import OpponentPool, SelfPlayConfig


class _Frozen:
    def load_state_dict(self, state):
        pass


def _pool(**kwargs):
    """A pool of two (empty) snapshots rated 1200 and 1300: rating needs no model."""
    pool = OpponentPool(SelfPlayConfig(**kwargs), seed=0)
    pool.snapshots.extend([{}, {}])
    pool.snapshot_elos.extend([1200.0, 1300.0])
    pool.frozen = _Frozen()
    return pool


def test_a_win_against_a_snapshot_moves_both_ratings_by_the_surprise():
    pool = _pool()
    pool.current = 1  # the 1300 snapshot
    expected = 1 / (1 + 10 ** ((1300 - 1200) / 400))  # 0.3599
    assert pool.record(+1) == pytest.approx(1200 + (1 - expected))
    assert pool.snapshot_elos[1] == pytest.approx(1300 - (1 - expected))
    mine, theirs = pool.elo, pool.snapshot_elos[1]
    expected = 1 / (1 + 10 ** ((theirs - mine) / 400))
    assert pool.record(0) == pytest.approx(mine + (0.5 - expected))  # a draw with the higher-rated: a gain
    assert pool.snapshot_elos[1] == pytest.approx(theirs - (0.5 - expected))
    k = _pool(elo_k=16.0)
    k.current = 0  # equal ratings: a loss costs k / 2
    assert k.record(-1) == pytest.approx(1200 - 8) and k.snapshot_elos[0] == pytest.approx(1208)


def test_games_against_the_current_policy_and_state_round_trip():
    pool = _pool()
    pool.current = None
    assert pool.record(+1) == 1200.0 and list(pool.snapshot_elos) == [1200.0, 1300.0]
    pool.current = 0
    pool.record(+1)
    state = pool.state_dict()
    other = OpponentPool(SelfPlayConfig(), seed=1)
    other.frozen = _Frozen()
    other.load_state_dict(state)
    assert other.elo == pool.elo and list(other.snapshot_elos) == list(pool.snapshot_elos)
    del state["elo"], state["snapshot_elos"]  # a checkpoint from before the ratings
    other.load_state_dict(state)
    assert other.elo == 1200.0 and list(other.snapshot_elos) == [1200.0, 1200.0]
    with pytest.raises(ValueError, match="elo_k"):
        SelfPlayConfig(elo_k=0.0)


def test_a_self_play_run_logs_its_elo(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from baselines import ppo
    from baselines.common.config import EnvConfig, RunConfig

    env = EnvConfig(env_id="soccer_twos-v0", env_kwargs={"max_cycles": 20, "obs_type": "vector"}, n_envs=2)
    run_cfg = RunConfig(total_timesteps=400, runs_dir=str(tmp_path), progress=False, eval_episodes=1)
    selfplay = SelfPlayConfig(self_play=True, save_steps=40, swap_steps=20, play_latest_ratio=0.0, elo_k=16.0)
    run_dir = ppo.train(ppo.PPOConfig(n_steps=16, batch_size=32, n_epochs=1), env, run_cfg, selfplay)
    summary = open(os.path.join(run_dir, "summary.txt")).read()
    assert "Elo " in summary
    events = EventAccumulator(run_dir)
    events.Reload()
    elo = [e.value for e in events.Scalars("self_play/elo")]
    games = open(os.path.join(run_dir, "episodes.csv")).read().strip().splitlines()[1:]
    assert len(elo) == len(games) >= 400 // 20  # one rating per finished game (20 steps at most, 2 copies)
    # games of 20 steps end in draws (no goal): each moves the rating towards its opponent's
    assert float(summary.split("Elo ")[1].split()[0].rstrip(",")) == pytest.approx(elo[-1], abs=0.05)
