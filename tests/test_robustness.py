"""The robustness benchmark (``pz_faultyrobots.suite``, ``baselines.robustness``) against references
built here: the suite's rule written out, returns from a plain loop over single envs, IQMs by
hand, SB3's own ``predict``, and a replay of the worst case."""

from __future__ import annotations

import hashlib
import json
import math
import os
import textwrap

import numpy as np
import pytest

import pz_faultyrobots
from baselines import robustness
from pz_faultyrobots.faults import Fault
from pz_faultyrobots.suite import KINDS, LEGS, SEVERITIES, severity, suite

def test_standard_v1_holds_every_kind_on_every_leg_and_the_pairs():
    conditions = suite("standard")
    singles = [c for c in conditions if len(c.targets) == 1]
    pairs = [c for c in conditions if len(c.targets) == 2]
    assert len(singles) == 4 * (5 * 1 + 7 * 3) == 104 and len(pairs) == 12 and len(conditions) == 116
    for kind in KINDS:
        for leg in LEGS:
            levels = sorted(c.level for c in singles if c.kind == kind and c.targets == (leg,))
            assert levels == ([1, 2, 3] if kind in SEVERITIES else [3]), (kind, leg)
    # the split rule: kind k (KINDS order) held out on leg k mod 4, every level; diagonal pairs held out
    for c in singles:
        assert (c.split == "test") == (c.targets[0] == LEGS[KINDS.index(c.kind) % 4]), c.name
    assert {c.targets for c in pairs if c.split == "test"} == {("leg_1", "leg_3"), ("leg_2", "leg_4")}
    assert len(suite(split="test")) == 26 + 4 and len(suite(split="train")) == 86
    env = pz_faultyrobots.make("faulty_ant-v0", partition="8x1")
    for c in conditions:  # every condition parses and every env partition takes it
        env.set_faults(list(c.faults))
        assert [str(Fault.parse(f)) for f in c.faults] == list(c.faults)


def test_standard_v1_is_frozen():
    """Its conditions, splits and levels hash to the published value: a change is a new version."""
    text = "\n".join(f"{c.name}|{c.split}|{c.level}" for c in suite("standard", "1"))
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    assert digest == "5df817e290577959", f"suite standard v1 changed (now {digest}): publish a new version instead"


@pytest.mark.parametrize("text, expected", [
    ("dead(leg_1)", 1.0), ("sensor_stuck(leg_2)", 1.0),
    ("weak(leg_1, magnitude=0.5)", 0.5 / 0.75), ("weak(leg_1, magnitude=0.25)", 1.0), ("weak(leg_1, magnitude=0.1)", 1.0),
    ("noisy(leg_1, magnitude=0.3)", 0.3), ("delay(leg_1, magnitude=5)", 0.5),
    ("sensor_noise(leg_1, magnitude=0.05)", 0.1),
    ("mass(leg_1, magnitude=2.5)", math.log(2.5) / math.log(5)), ("mass(leg_1, magnitude=0.2)", 1.0),
    ("friction(leg_1, magnitude=0.25)", math.log(4) / math.log(10)), ("damping(leg_1, magnitude=2)", math.log(2) / math.log(10)),
])
def test_severity_scores_by_hand(text, expected):
    assert severity(Fault.parse(text)) == pytest.approx(expected)


@pytest.mark.parametrize("kind", list(SEVERITIES))
def test_magnitude_at_inverts_severity(kind):
    for s in (0.2, 0.5, 1.0):
        m = robustness.magnitude_at(kind, s)
        got = severity(Fault("leg_1", kind, m))
        assert got == pytest.approx(s, abs=0.06 if kind == "delay" else 1e-9)


# -- playing: against a plain loop over single envs ------------------------------------------------
W = np.random.default_rng(5).normal(0, 0.3, (4, 2, 200))


def linear_policy(observations: dict) -> dict:
    """A deterministic policy of the observations (each agent its own weights), row by row the
    same numbers whatever the batch (a matmul's kernel may change with the batch size)."""
    return {a: np.tanh((obs[:, None, :] * W[i, :, :obs.shape[1]][None]).sum(axis=-1))
            for i, (a, obs) in enumerate(observations.items())}


def small_policy(observations: dict) -> dict:
    """Small actions: under Ant-v5's default reward (1 a step alive) a positive healthy return."""
    return {a: 0.1 * v for a, v in linear_policy(observations).items()}


POLICY = linear_policy


def single_env_returns(faults, episodes, seed, max_cycles, preset="PAPER_R2", policy=None):
    global POLICY
    POLICY = policy or linear_policy
    out = []
    for i in range(episodes):
        env = pz_faultyrobots.make("faulty_ant-v0", partition="4x2", max_cycles=max_cycles, faults=list(faults),
                                   **(_paper_r2() if preset else {}))
        obs, _ = env.reset(seed=seed + i)
        total = 0.0
        while env.agents:
            batch = {a: o[None] for a, o in obs.items()}
            actions = {a: v[0].astype(np.float32) for a, v in POLICY(batch).items()}  # the callable's contract
            obs, rewards, _, _, _ = env.step(actions)
            total += float(np.mean(list(rewards.values())))
        out.append(total)
    return out


def _paper_r2():
    from pz_faultyrobots.ant.faulty_ant import PAPER_R2

    return {k: v for k, v in PAPER_R2.items() if k != "max_cycles"}


def scored_callable(max_cycles=30, preset="PAPER_R2", policy="linear_policy"):
    cfg = robustness.env_config("4x2", preset, max_cycles)
    return robustness.load(f"{__file__}:{policy}", cfg)


def test_play_equals_single_envs_with_common_seeds_across_chunks():
    scored = scored_callable()
    conditions = [(), ("dead(leg_1)",), ("mass(leg_2, magnitude=5)", "sensor_noise(leg_3)"), ("delay(leg_4, magnitude=3)",)]
    played = robustness.play(scored, conditions, episodes=3, seed=11, max_copies=5)  # chunks cut conditions apart
    for faults, returns in zip(conditions, played):
        expected = single_env_returns(faults, 3, 11, 30)
        np.testing.assert_allclose(returns, expected, rtol=1e-6, err_msg=str(faults))  # rewards summed as float32
    assert played[1] != played[0]


def test_play_counts_each_copys_first_episode_only():
    """Episodes that end at different steps (unhealthy terminations): each copy's return is its
    first episode's, whatever the copies still running do after it."""
    from baselines.common.config import EnvConfig

    kwargs = {"partition": "4x2", "max_cycles": 60, "healthy_z_range": (0.45, 1.0)}
    cfg = EnvConfig(env_id="faulty_ant-v0", env_kwargs=kwargs)
    scored = robustness.load(linear_policy, cfg)
    conditions = [(), ("inverted(leg_2)",)]
    played = robustness.play(scored, conditions, episodes=4, seed=2)
    lengths = set()
    for faults, returns in zip(conditions, played):
        for i in range(4):
            env = pz_faultyrobots.make("faulty_ant-v0", faults=list(faults), **kwargs)
            obs, _ = env.reset(seed=2 + i)
            total, steps = 0.0, 0
            while env.agents:
                actions = {a: v[0].astype(np.float32) for a, v in linear_policy({a: o[None] for a, o in obs.items()}).items()}
                obs, rewards, _, _, _ = env.step(actions)
                total, steps = total + rewards["agent_0"], steps + 1
            lengths.add(steps)
            assert returns[i] == pytest.approx(total, rel=1e-6)
    assert len(lengths) > 1  # the episodes did end at different steps


def test_score_is_the_iqm_of_the_test_split_by_hand(tmp_path):
    scored = scored_callable(max_cycles=20, preset="", policy="small_policy")
    conditions = list(suite(split="test"))[:9] + list(suite(split="train"))[:3]
    record = robustness.score_policy(scored, conditions, episodes=2, seed=0, worst_budget=None, worst_episodes=2,
                                     log=lambda *_: None)
    healthy = np.mean(single_env_returns((), 2, 0, 20, preset="", policy=small_policy))
    assert healthy > 0
    assert record["healthy"]["mean_return"] == pytest.approx(healthy, rel=1e-5)
    test = sorted(c["mean_return"] / healthy for c in record["conditions"] if c["split"] == "test")
    assert len(test) == 9
    k = int(0.25 * 9)  # rliable's IQM: scipy's trim_mean(0.25) cuts int(0.25 n) from each end
    assert record["score"] == pytest.approx(np.mean(test[k:len(test) - k]), rel=1e-5)
    for c in record["conditions"]:
        assert c["normalised"] == pytest.approx(np.mean(c["returns"]) / healthy, rel=1e-5)


def test_learners_interval_is_rliable_over_policies():
    rng = np.random.default_rng(0)
    records = []
    for p in range(4):
        values = rng.uniform(0.2, 1.0, 6)
        records.append({"policy": f"p{p}", "learner": "x", "score": 0.5, "conditions": [
            {"name": f"c{j}", "split": "test", "normalised": float(v)} for j, v in enumerate(values)]})
    out = robustness.learners(records, reps=500)["x"]
    matrix = np.array([[c["normalised"] for c in r["conditions"]] for r in records])
    flat = np.sort(matrix.reshape(-1))
    assert out["iqm"] == pytest.approx(flat[6:18].mean())  # 24 values: the middle 12
    assert out["low"] < out["iqm"] < out["high"]


def test_worst_case_is_the_lowest_candidate_and_replays(monkeypatch):
    scored = scored_callable(max_cycles=15)
    monkeypatch.setattr(robustness, "LEGS", ("leg_1", "leg_2"))  # a small grid: one pair of legs
    result = robustness.worst_case(scored, 1.0, healthy_mean=10.0, episodes=2, seed=3,
                                   singles={"dead(leg_1)": 5.0, "dead(leg_2)": 7.0, "dead(leg_1); dead(leg_2)": -99.0},
                                   generations=1, popsize=4, log=lambda *_: None)
    assert result["severity"] <= 1.0 + 1e-9
    assert "dead(leg_1); dead(leg_2)" != result["name"]  # over the budget: not a candidate
    replay = robustness.play(scored, [result["faults"]], 2, 3)[0]
    assert result["returns"] == replay and result["cost"] == pytest.approx(10.0 - np.mean(replay))
    assert result["evaluations"] == 49 + 4
    grid = [(robustness._fault(a, "leg_1", 0.5), robustness._fault(b, "leg_2", 0.5))
            for a in SEVERITIES for b in SEVERITIES]
    assert result["mean_return"] <= min(5.0, *[np.mean(r) for r in robustness.play(scored, grid, 2, 3)]) + 1e-9


def test_a_plain_sb3_model_acts_as_sb3_predicts(tmp_path):
    pytest.importorskip("stable_baselines3")
    import gymnasium
    from stable_baselines3 import PPO

    cfg = robustness.env_config("8x1", "PAPER_R2", 20)
    env = pz_faultyrobots.make(cfg.env_id, **cfg.make_kwargs())
    widest = max(env.observation_space(a).shape[0] for a in env.possible_agents)
    n = len(env.possible_agents)

    class Slot(gymnasium.Env):  # what SuperSuit's padded, agent-indicated slots look like
        observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (widest + n,), np.float32)
        action_space = gymnasium.spaces.Box(-1.0, 1.0, (1,), np.float32)

    model = PPO("MlpPolicy", Slot(), policy_kwargs={"net_arch": {"pi": [16, 8], "vf": [12]}}, seed=0)
    path = str(tmp_path / "plain.zip")
    model.save(path)
    scored = robustness.load(path, cfg)
    assert scored.learner == "sb3 (plain)"
    rows = np.random.default_rng(1).normal(size=(3 * n, widest)).astype(np.float32)
    ours, _ = scored.policy.predict(rows)
    with_id = np.concatenate([rows, np.tile(np.eye(n, dtype=np.float32), (3, 1))], axis=1)
    theirs, _ = model.predict(with_id, deterministic=True)
    np.testing.assert_array_equal(ours, theirs)
    robustness.play(scored, [("dead(leg_1)",)], 1, 0)
    with pytest.raises(robustness.PolicyError, match="give the env options it was trained on"):
        robustness.load(path, robustness.env_config("4x2", "PAPER_R2", 20))


def test_cli_scores_a_callable_file_and_writes_the_page(tmp_path, capsys):
    from baselines.__main__ import main

    module = tmp_path / "mypolicy.py"
    module.write_text(textwrap.dedent("""
        import numpy as np
        def act(observations):
            return {a: np.zeros((len(o), 2), dtype=np.float32) for a, o in observations.items()}
    """))
    out = tmp_path / "out"
    code = main(["robustness", f"{module}:act", "--split", "test", "--episodes", "1", "--max-cycles", "10",
                 "--out", str(out)])
    assert code == 0
    result = json.loads((out / "robustness.json").read_text())
    record = result["policies"][0]
    assert result["suite"] == {"name": "standard", "version": "1", "split": "test"}
    assert len(record["conditions"]) == 30 and record["learner"] == "act"
    assert "mujoco" in result["versions"]
    page = (out / "robustness.md").read_text()
    assert "| act | 1 |" in page and os.path.isfile(out / "severity_curves.png")
    for argv, message in [
        (["robustness", f"{module}:nothing", "--out", str(tmp_path / "o2")], "has no callable 'nothing'"),
        (["robustness", f"{module}:act", "--suite", "big", "--out", str(tmp_path / "o3")], "Unknown suite 'big'"),
        (["robustness", f"{module}:act", "--worst-case", "3", "--out", str(tmp_path / "o4")], "--worst-case BUDGET"),
        (["robustness", "missing.zip", "--out", str(tmp_path / "o5")], "no such file"),
    ]:
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, err
