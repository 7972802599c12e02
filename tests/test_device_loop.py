"""On-policy learners on a device env (``baselines.common.device_loop``): the rollout kept as
tensors gives the same updates as the NumPy rollout, and MAPPO, HAPPO and HATRPO train end to end
on the faulty ant's MuJoCo Warp backend (on Warp's CPU kernels here)."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from baselines import happo, hatrpo, mappo  # noqa: E402
from baselines.common.config import HAPPOConfig, HATRPOConfig, MAPPOConfig  # noqa: E402
from baselines.common.learner import LearnerSpec  # noqa: E402

SPEC = LearnerSpec(3, 5, 2, state_dim=7, action_low=(-2.0, 0.0), action_high=(2.0, 1.0))
CASES = [(mappo.MAPPO, MAPPOConfig), (happo.HAPPO, HAPPOConfig), (hatrpo.HATRPO, HATRPOConfig)]


def fill(learner, steps, copies, seed, as_tensors):
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        step = dict(obs=rng.normal(size=(copies, 3, 5)), actions=rng.uniform(-1, 1, (copies, 3, 2)),
                    rewards=rng.normal(size=(copies, 3)), next_obs=rng.normal(size=(copies, 3, 5)),
                    terminated=(rng.random(copies) < 0.1).astype(float), state=rng.normal(size=(copies, 7)),
                    next_state=rng.normal(size=(copies, 7)), ended=(rng.random(copies) < 0.2).astype(float))
        if as_tensors:
            step = {k: torch.as_tensor(v, dtype=torch.float32) for k, v in step.items()}
        learner.observe(step["obs"], step["actions"], step["rewards"], step["next_obs"], step["terminated"],
                        step["state"], step["next_state"], ended=step["ended"])


@pytest.mark.parametrize("cls, config", CASES, ids=["mappo", "happo", "hatrpo"])
def test_a_rollout_kept_as_tensors_gives_the_numpy_rollouts_update(cls, config):
    """The same transitions through the NumPy rollout and through one kept as tensors: the same
    losses and, after the update, the same parameters, bit for bit."""
    cfg = config(n_steps=6, hidden="16,16", reward_scale=0.5)
    plain, on_device = cls(cfg, SPEC, seed=3), cls(cfg, SPEC, seed=3)
    on_device.keep_rollout_on("cpu")
    assert isinstance(on_device.buffer.arrays, type(None)) and on_device.buffer.device == torch.device("cpu")
    fill(plain, 6, 4, seed=1, as_tensors=False)
    fill(on_device, 6, 4, seed=1, as_tensors=True)
    assert isinstance(on_device.buffer.arrays["obs"], torch.Tensor)
    for key, array in plain.buffer.arrays.items():  # rewards scaled alike
        np.testing.assert_array_equal(on_device.buffer.arrays[key].numpy(), array, err_msg=key)
    assert plain.update() == on_device.update()
    for a, b in zip(plain.actor.parameters(), on_device.actor.parameters()):
        assert torch.equal(a, b)
    for a, b in zip(plain.critic.parameters(), on_device.critic.parameters()):
        assert torch.equal(a, b)
    state = on_device.buffer.state_dict()  # checkpoints keep NumPy arrays
    assert state["size"] == 0


def test_a_rollout_on_a_device_saves_and_loads_as_numpy():
    learner = happo.HAPPO(HAPPOConfig(n_steps=5, hidden="8"), SPEC, seed=0)
    learner.keep_rollout_on("cpu")
    fill(learner, 3, 2, seed=2, as_tensors=True)
    state = learner.buffer.state_dict()
    assert state["size"] == 3 and isinstance(state["obs"], np.ndarray)
    other = happo.HAPPO(HAPPOConfig(n_steps=5, hidden="8"), SPEC, seed=0)
    other.keep_rollout_on("cpu")
    other.buffer.load_state_dict(state)
    assert torch.equal(other.buffer.arrays["obs"][:3], learner.buffer.arrays["obs"][:3])
    plain = happo.HAPPO(HAPPOConfig(n_steps=5, hidden="8"), SPEC, seed=0)  # a resumed run's NumPy rollout moves
    plain.buffer.load_state_dict(state)
    plain.keep_rollout_on("cpu")
    assert plain.buffer.size == 3 and torch.equal(plain.buffer.arrays["obs"][:3], learner.buffer.arrays["obs"][:3])


@pytest.mark.parametrize("cls, config", CASES[:1], ids=["mappo"])
def test_actions_for_the_env_as_tensors_equal_the_numpy_ones(cls, config):
    learner = cls(config(hidden="8"), SPEC, seed=0)
    actions = np.random.default_rng(0).uniform(-1.5, 1.5, (4, 3, 2)).astype(np.float32)
    np.testing.assert_allclose(learner.env_actions_tensor(torch.as_tensor(actions)).numpy(),
                               learner.env_actions(actions), atol=1e-6)
    obs = np.random.default_rng(1).normal(size=(4, 3, 5)).astype(np.float32)
    np.testing.assert_array_equal(learner.act(obs, 0.0), learner.act_tensor(torch.as_tensor(obs), 0.0).numpy())


@pytest.mark.xdist_group("warp")
@pytest.mark.parametrize("module, config", [(mappo, MAPPOConfig), (happo, HAPPOConfig), (hatrpo, HATRPOConfig)],
                         ids=["mappo", "happo", "hatrpo"])
def test_on_policy_learners_train_on_the_warp_backend(module, config):
    pytest.importorskip("mujoco_warp", reason="MuJoCo Warp is not installed (pip install -e '.[warp]')")
    import pz_faultyrobots
    from baselines.common.device_loop import run_on_device, spec_of
    from pz_faultyrobots.faulty_ant_v0 import PAPER_R2

    envs = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=4, backend="warp", device="cpu",
                                        partition="4x2", **{**PAPER_R2, "max_cycles": 10},
                                        faults=["dead(leg_1, start_episode=1)"])
    cls = {mappo: mappo.MAPPO, happo: happo.HAPPO, hatrpo: hatrpo.HATRPO}[module]
    learner = cls(config(n_steps=10, hidden="16,16"), spec_of(envs), seed=0, device="cpu")
    before = [p.detach().clone() for p in learner.actor.parameters()]
    result = run_on_device(learner, envs, total_steps=20, seed=0)
    assert result["updates"] == 2 and learner.updates == 2 and result["env_steps"] == 80
    assert len(result["returns"]) == 8 and all(np.isfinite(result["returns"]))  # 2 episodes of 10 steps x 4
    assert any(not torch.equal(a, b) for a, b in zip(before, learner.actor.parameters()))
    assert isinstance(learner.buffer.arrays["obs"], torch.Tensor) and learner.buffer.size == 0
    assert envs.episodes.tolist() == [2, 2, 2, 2]


class TorchFace:
    """The C batched env with the Warp backend's face (torch tensors in and out), seeded as
    ``BatchedVecEnv.seed`` seeds it: the device loop and the NumPy loop then see the same env."""

    def __init__(self, batched, seed):
        self.batched, self.seed, self.device = batched, seed, torch.device("cpu")
        for name in ("num_envs", "obs_size", "act_size", "state_space", "possible_agents", "action_space"):
            setattr(self, name, getattr(batched, name))

    def reset(self, seed=None):
        n, agents = self.num_envs, len(self.possible_agents)
        obs, infos = self.batched.reset(seed=[self.seed + c * agents for c in range(n)])
        return torch.as_tensor(obs, dtype=torch.float32), infos

    def state(self):
        return torch.as_tensor(self.batched.state(), dtype=torch.float32)

    def step(self, actions):
        obs, rewards, terminations, truncations, infos = self.batched.step(actions.numpy())
        out = {"_final": torch.as_tensor(infos["_final"])}
        final = infos.get("final_obs", obs)
        out["final_obs"] = torch.as_tensor(final, dtype=torch.float32)
        final_info = infos.get("final_info", {"state": self.batched.state(), "fault_mask": infos["fault_mask"]})
        out["final_info"] = {key: torch.as_tensor(final_info[key], dtype=torch.float32) for key in ("state", "fault_mask")}
        return (torch.as_tensor(obs, dtype=torch.float32), torch.as_tensor(rewards, dtype=torch.float32),
                torch.as_tensor(terminations), torch.as_tensor(truncations), out)


def test_the_device_loop_stores_what_the_numpy_loop_stores():
    """The same env (the C batched env, episodes of 5 steps ending inside the rollout, a fault from
    the second episode) through the NumPy loop (``run_learner`` over ``BatchedVecEnv``) and through
    the device loop: the same rollout, transition by transition (true last observations and
    states of ended copies, terminations, episode ends), and the same episode returns."""
    import pz_faultyrobots
    from baselines.common.device_loop import run_on_device, spec_of
    from baselines.common.loop import run_learner
    from pz_faultyrobots.faulty_ant_v0 import PAPER_R2
    from pz_faultyrobots.wrappers.sb3 import BatchedVecEnv

    kw = dict(partition="4x2", **{**PAPER_R2, "max_cycles": 5}, faults=["dead(leg_1, start_episode=1)"],
              observation_dtype="float32")
    cfg = HAPPOConfig(n_steps=12, hidden="8")
    venv = BatchedVecEnv(pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=3, **kw), state=True)
    face = TorchFace(pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=3, **kw), seed=0)
    numpy_learner = happo.HAPPO(cfg, happo.spec_of(venv), seed=1)
    device_learner = happo.HAPPO(cfg, spec_of(face), seed=1)
    assert happo.spec_of(venv) == spec_of(face)
    numpy_returns = run_learner(numpy_learner, venv, total_steps=11, seed=0)
    result = run_on_device(device_learner, face, total_steps=11, seed=0)
    assert numpy_learner.buffer.size == device_learner.buffer.size == 11
    for key, array in numpy_learner.buffer.arrays.items():
        np.testing.assert_allclose(device_learner.buffer.arrays[key][:11].numpy(), array[:11], atol=1e-6, err_msg=key)
    assert numpy_learner.buffer.arrays["ended"][:11].sum() == 6  # every copy's episodes ended at steps 5 and 10
    np.testing.assert_allclose(result["returns"], numpy_returns, rtol=1e-5)


@pytest.mark.xdist_group("warp")
def test_train_with_the_warp_backend_writes_a_run_that_evaluates(tmp_path, capsys):
    """``train --backend warp``: the run directory of every run (episodes, evaluations under the
    fault conditions, a checkpoint that ``evaluate`` loads), the episodes the env counted."""
    pytest.importorskip("mujoco_warp", reason="MuJoCo Warp is not installed (pip install -e '.[warp]')")
    import csv
    import os

    from baselines.__main__ import main as cli

    assert cli(["train", "--algo", "happo", "--backend", "warp", "--device", "cpu", "--preset", "PAPER_R2",
                "--env-kwargs", '{"partition": "4x2", "max_cycles": 20}', "--n-envs", "3", "--total-timesteps", "300",
                "--algo-n-steps", "25", "--algo-hidden", "16,16", "--eval-episodes", "1", "--eval-faults",
                "dead(leg_1)", "--eval-every", "150", "--faults", "dead(leg_3, start_episode=2)",
                "--trainer-faults", "step=150:weak(leg_2)", "--trainer-faults", "episode=9:dead(leg_4)",
                "--runs-dir", str(tmp_path), "--no-progress"]) == 0
    out = capsys.readouterr().out
    run = out.split("run: ")[1].split("\n")[0]
    assert "gradient updates: 4" in out and "backend: MuJoCo Warp on cpu (3 copies" in out
    with open(os.path.join(run, "episodes.csv"), newline="") as f:
        episodes = list(csv.DictReader(f))
    assert len(episodes) == 15 and {e["length"] for e in episodes} == {"20"}  # 300 steps / 3 copies / 20
    assert [int(e["env_step"]) for e in episodes][:3] == [60, 60, 60]
    assert [int(e["episode"]) for e in episodes] == list(range(1, 16))
    assert sum(int(e["fault_active"]) for e in episodes) == 9  # each copy's episodes 2, 3 and 4
    # step=150 fires at its env step (loop step 50); episode=9 at the read-back of the rollout in
    # which the 9th episode ended (loop steps 51-75: the episodes ending at loop step 60)
    with open(os.path.join(run, "trainer_faults.csv"), newline="") as f:
        fired = [(int(r["env_step"]), r["fault"]) for r in csv.DictReader(f)]
    assert fired == [(150, "step=150:weak(leg_2, magnitude=0.5)"), (225, "episode=9:dead(leg_4)")]
    tagged = {int(e["env_step"]): e["trainer_faults"] for e in episodes}
    assert tagged[120] == "" and tagged[180] == "step=150:weak(leg_2, magnitude=0.5)"
    assert tagged[240] == "step=150:weak(leg_2, magnitude=0.5)|episode=9:dead(leg_4)"
    assert "trainer faults fired: step=150:weak(leg_2, magnitude=0.5) (env step 150, episode 3)" in out  # episodes counted per rollout
    with open(os.path.join(run, "evaluations.csv"), newline="") as f:
        evaluations = list(csv.DictReader(f))
    assert {e["condition"] for e in evaluations} == {"current", "dead(leg_1)"}
    # every 150 env steps (rollouts of 75), and the final one (which repeats the last, as in a C run)
    assert [int(e["env_step"]) for e in evaluations] == [150, 150, 300, 300, 300, 300]
    assert cli(["evaluate", os.path.join(run, "checkpoints", "final.zip"), "--faults", "none", "--episodes", "1"]) == 0
    assert "[none] mean return" in capsys.readouterr().out


@pytest.mark.parametrize("options, refused", [
    (["--algo", "maddpg"], "--algo maddpg"),
    (["--algo", "happo", "--agent-indicator"], "--agent-indicator"),
    (["--algo", "mappo", "--fault-pool", "standard:train"], "--fault-pool"),
    (["--algo", "happo", "--env-id", "soccer_twos-v0"], "only the faulty ant"),
])
def test_what_the_warp_backend_does_not_do_yet_is_one_clear_line(options, refused, capsys):
    from baselines.__main__ import main as cli

    assert cli(["train", "--backend", "warp", "--device", "cpu", "--total-timesteps", "100", *options]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and refused in err[0] and "--backend warp does not take" in err[0]


@pytest.mark.xdist_group("warp")
def test_a_device_run_resumes_its_learner_counters_and_streams(tmp_path, capsys):
    """``--resume`` of a device run: the learner as saved, the counters going on, the copies'
    episode counts and the device generator restored, so two resumptions of one checkpoint are the
    same run."""
    pytest.importorskip("mujoco_warp", reason="MuJoCo Warp is not installed (pip install -e '.[warp]')")
    import csv
    import os

    from baselines.__main__ import main as cli

    common = ["--backend", "warp", "--device", "cpu", "--no-progress", "--eval-episodes", "1",
              "--runs-dir", str(tmp_path)]
    assert cli(["train", "--algo", "mappo", "--preset", "PAPER_R2", "--env-kwargs", '{"partition": "4x2", "max_cycles": 10}',
                "--n-envs", "2", "--total-timesteps", "60", "--algo-n-steps", "10", "--algo-hidden", "8", *common]) == 0
    first = capsys.readouterr().out.split("run: ")[1].split("\n")[0]
    checkpoint = os.path.join(first, "checkpoints", "final.zip")
    runs = []
    for name in ("again_a", "again_b"):
        assert cli(["train", "--algo", "mappo", "--resume", checkpoint, "--total-timesteps", "40",
                    "--run-name", name, *common]) == 0
        out = capsys.readouterr().out
        assert "env steps: 100 (this run: 40" in out and "random streams start" not in out
        with open(os.path.join(tmp_path, name, "episodes.csv"), newline="") as f:
            runs.append([(r["env_step"], r["episode"], r["copy"], r["return"]) for r in csv.DictReader(f)])
    assert runs[0] == runs[1] and runs[0][0][:2] == ("80", "7")  # episodes 7 and 8 (6 before), at env step 80
    from baselines import mappo as module

    saved = module.load_learner(checkpoint)
    resumed = module.load_learner(os.path.join(tmp_path, "again_a", "checkpoints", "final.zip"))
    assert saved.updates == 3 and resumed.updates == 5
