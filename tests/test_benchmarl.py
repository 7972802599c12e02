"""The BenchMARL task class (``pz_faultyrobots.contrib.benchmarl``) and its MAPPO example."""

import os
import sys

import pytest

pytest.importorskip("benchmarl", reason="BenchMARL is not installed (pip install -e '.[test]')")
import torch  # noqa: E402
from benchmarl.algorithms import MappoConfig  # noqa: E402
from benchmarl.experiment import Experiment, ExperimentConfig  # noqa: E402
from benchmarl.models import MlpConfig  # noqa: E402

import pz_faultyrobots  # noqa: E402
from pz_faultyrobots.contrib.benchmarl import DEFAULT_CONFIGS, FaultyRobotsTask  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "examples"))
import benchmarl_mappo  # noqa: E402


def _env(task):
    return task.get_env_fun(num_envs=1, continuous_actions=True, seed=0, device="cpu")()


@pytest.mark.parametrize("name", list(DEFAULT_CONFIGS))
def test_every_task_gives_float32_groups_the_state_and_its_episode_length(name):
    task = FaultyRobotsTask[name].get_from_yaml()
    env = _env(task)
    config = dict(DEFAULT_CONFIGS[name])
    probe = pz_faultyrobots.make(config.pop("env_id"), **config)
    assert task.group_map(env) == probe.agent_groups
    for group, agents in probe.agent_groups.items():
        spec = task.observation_spec(env)[group, "observation"]
        assert spec.dtype == torch.float32
        assert spec.shape == (len(agents), probe.observation_space(agents[0]).shape[0])
    assert task.state_spec(env)["state"].dtype == torch.float32
    assert task.state_spec(env)["state"].shape == probe.state_space.shape
    assert task.max_steps(env) == DEFAULT_CONFIGS[name]["max_cycles"]
    soccer = name == "SOCCER_TWOS"
    assert (task.supports_discrete_actions(), task.supports_continuous_actions()) == (soccer, not soccer)
    if soccer:  # one categorical action of 27 per player: BenchMARL's discrete algorithms need it
        assert task.action_spec(env)["blue", "action"].space.n == 27
    rollout = env.rollout(3)
    assert rollout["next", "state"].dtype == torch.float32 and rollout.batch_size == (3,)


def test_a_config_overrides_the_defaults_and_faults_act():
    task = FaultyRobotsTask.FAULTY_ANT_4X2.get_task({"faults": ["dead(leg_1)"]})
    assert task.config["partition"] == "4x2" and task.config["faults"] == ["dead(leg_1)"]
    rollout = _env(task).rollout(5)
    mask = rollout["next", "hip_ankle", "info", "fault_mask"]
    assert mask[:, 0].all() and not mask[:, 1:].any()  # agent_0 is leg_1
    with pytest.raises(ValueError, match="Unknown fault kind"):
        FaultyRobotsTask.FAULTY_ANT_4X2.get_task({"faults": ["broken(leg_1)"]})
    with pytest.raises(ValueError, match="valid ids"):
        FaultyRobotsTask.FAULTY_ANT_4X2.get_task({"env_id": "ant"})


@pytest.mark.parametrize("name", ["FAULTY_ANT_8X1", "SOCCER_TWOS"])
def test_mappo_trains_on_two_groups_and_on_discrete_actions(name, tmp_path):
    """8x1: two groups of different observation sizes; soccer: Discrete(27) players, two teams."""
    config = ExperimentConfig.get_from_yaml()
    episode = DEFAULT_CONFIGS[name]["max_cycles"]
    config.max_n_frames = config.on_policy_collected_frames_per_batch = 2 * episode
    config.on_policy_n_envs_per_worker, config.on_policy_minibatch_size, config.on_policy_n_minibatch_iters = 2, 100, 2
    config.evaluation, config.render, config.loggers, config.save_folder = False, False, [], str(tmp_path)
    experiment = Experiment(task=FaultyRobotsTask[name].get_from_yaml(), algorithm_config=MappoConfig.get_from_yaml(),
                            model_config=MlpConfig.get_from_yaml(), critic_model_config=MlpConfig.get_from_yaml(),
                            seed=0, config=config)
    experiment.run()
    assert experiment.total_frames == 2 * episode and experiment.n_iters_performed == 1


def test_the_example_trains_mappo_with_a_leg_dying_halfway(tmp_path, capsys):
    # one batch of 4 copies x 5 episodes: leg_1 dies from each copy's episode 3 on
    result = benchmarl_mappo.main(["--tiny", "--out", str(tmp_path),  # 2000 frames, 1 episode
                                   "--robustness", str(tmp_path / "robustness")])
    assert result["fault"] == "dead(leg_1, start_episode=3)"
    assert result["frames"] == 2000 and result["iterations"] == 1
    assert result["groups"] == {"hip_ankle": ["agent_0", "agent_1", "agent_2", "agent_3"]}
    assert result["eval_healthy"] != result["eval_faulty"]
    assert os.path.isdir(result["folder"]) and "deterministic evaluation" in capsys.readouterr().out
    import json

    record = json.loads((tmp_path / "robustness" / "robustness.json").read_text())["policies"][0]
    assert record["policy"] == "benchmarl_mappo" and len(record["conditions"]) == 30  # the test split
    assert result["robustness_score"] == record["score"]
