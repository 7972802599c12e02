"""BenchMARL tasks for the package's envs: faulty ant (every partition, faults) and soccer twos.

BenchMARL (Bettini et al. 2024) runs its algorithms (MAPPO, IPPO, MADDPG, QMIX, ...) on *tasks*:
a ``Task`` enum whose members a ``TaskClass`` turns into TorchRL envs. BenchMARL's own
PettingZoo tasks cannot reach this package's envs, so this module ships them::

    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models import MlpConfig
    from pz_faultyrobots.contrib.benchmarl import FaultyRobotsTask

    task = FaultyRobotsTask.FAULTY_ANT_4X2.get_task(
        {"faults": ["dead(leg_1, start_episode=300)"]})  # a config overrides the defaults
    Experiment(task=task, algorithm_config=MappoConfig.get_from_yaml(), model_config=MlpConfig.get_from_yaml(),
               critic_model_config=MlpConfig.get_from_yaml(), seed=0, config=ExperimentConfig.get_from_yaml()).run()

What each task sets so that BenchMARL works with nothing more from the user:

* float32 observations (``observation_dtype="float32"``: BenchMARL's torch models are float32);
* the env's ``agent_groups`` as the group map (8x1: the hips and the ankles, whose observations
  differ in size; soccer: the ``blue`` and ``purple`` teams);
* ``max_cycles`` in the config (BenchMARL needs the episode length);
* soccer with ``action_type="discrete_flat"`` (one ``Discrete(27)`` per player: BenchMARL's
  discrete algorithms take one categorical action);
* the global ``state()`` for centralised critics and mixers (``"state"``).

A task's config is the env's keyword arguments plus ``env_id``; ``get_from_yaml()`` (and
``get_task()``) give :data:`DEFAULT_CONFIGS`, faulty ant under report 001's ``PAPER_R2``.
Training with a fault: a schedule in ``faults`` (episodes are counted per env copy).
"""

from __future__ import annotations

import copy
from typing import Callable, Dict, List, Optional

from benchmarl.environments.common import Task, TaskClass
from torchrl.data import Composite
from torchrl.envs import EnvBase, PettingZooWrapper

import pz_faultyrobots
from pz_faultyrobots.faulty_ant_v0 import PAPER_R2

__all__ = ["DEFAULT_CONFIGS", "FaultyRobotsClass", "FaultyRobotsTask"]

#: each task's default config: ``env_id`` and the env's keyword arguments
DEFAULT_CONFIGS = {
    **{f"FAULTY_ANT_{p.upper()}": {"env_id": "faulty_ant-v0", "partition": p, "faults": [], **PAPER_R2}
       for p in ("2x4", "2x4d", "4x2", "8x1")},
    "SOCCER_TWOS": {"env_id": "soccer_twos-v0", "obs_type": "vector", "reward_mode": "team", "max_cycles": 400},
}
#: what every task's env gets, whatever its config says
_FORCED = {"observation_dtype": "float32"}
_SOCCER_FORCED = {"action_type": "discrete_flat"}


def _env_kwargs(config: dict) -> tuple[str, dict]:
    config = copy.deepcopy(dict(config))
    env_id = config.pop("env_id")
    if env_id not in ("faulty_ant-v0", "soccer_twos-v0"):
        raise ValueError(f"env_id {env_id!r}: valid ids are 'faulty_ant-v0' and 'soccer_twos-v0'")
    config.update(_FORCED)
    if env_id == "soccer_twos-v0":
        config.update(_SOCCER_FORCED)
    return env_id, config


class FaultyRobotsClass(TaskClass):
    """How BenchMARL builds and reads one of this package's envs (see the module)."""

    def __init__(self, name: str, config: dict):
        env_id, kwargs = _env_kwargs(config)  # validates before BenchMARL builds anything
        pz_faultyrobots.make(env_id, **kwargs).close()
        super().__init__(name=name, config=config)

    def get_env_fun(self, num_envs: int, continuous_actions: bool, seed: Optional[int],
                    device) -> Callable[[], EnvBase]:
        env_id, kwargs = _env_kwargs(self.config)

        def make() -> EnvBase:
            env = pz_faultyrobots.make(env_id, **kwargs)
            return PettingZooWrapper(env, group_map=env.agent_groups, return_state=True, use_mask=False,
                                     categorical_actions=True, done_on_any=True, seed=seed, device=device)

        return make

    def _is_soccer(self) -> bool:
        return self.config["env_id"] == "soccer_twos-v0"

    def supports_continuous_actions(self) -> bool:
        return not self._is_soccer()

    def supports_discrete_actions(self) -> bool:
        return self._is_soccer()

    def has_render(self, env: EnvBase) -> bool:
        return False  # rendering needs a GL context; use the package's `watch` command instead

    def max_steps(self, env: EnvBase) -> int:
        return int(self.config.get("max_cycles", 1000))

    def group_map(self, env: EnvBase) -> Dict[str, List[str]]:
        return env.group_map

    def _group_entries(self, env: EnvBase, keep: str) -> Optional[Composite]:
        """The observation spec reduced to each group's ``keep`` entry (None when none has it)."""
        spec = env.observation_spec.clone()
        for group in self.group_map(env):
            for key in list(spec[group].keys()):
                if key != keep:
                    del spec[group][key]
            if spec[group].is_empty():
                del spec[group]
        if "state" in spec.keys():
            del spec["state"]
        return None if spec.is_empty() else spec

    def observation_spec(self, env: EnvBase) -> Composite:
        return self._group_entries(env, "observation")

    def info_spec(self, env: EnvBase) -> Optional[Composite]:
        return self._group_entries(env, "info")

    def action_mask_spec(self, env: EnvBase) -> Optional[Composite]:
        return None  # every action is always available

    def state_spec(self, env: EnvBase) -> Optional[Composite]:
        return Composite({"state": env.observation_spec["state"].clone()})

    def action_spec(self, env: EnvBase) -> Composite:
        return env.full_action_spec

    @staticmethod
    def env_name() -> str:
        return "faultyrobots"


class FaultyRobotsTask(Task):
    """The package's envs as BenchMARL tasks (defaults: :data:`DEFAULT_CONFIGS`)."""

    FAULTY_ANT_2X4 = None
    FAULTY_ANT_2X4D = None
    FAULTY_ANT_4X2 = None
    FAULTY_ANT_8X1 = None
    SOCCER_TWOS = None

    @staticmethod
    def associated_class():
        return FaultyRobotsClass

    def get_task(self, config: Optional[dict] = None) -> FaultyRobotsClass:
        """The task with :data:`DEFAULT_CONFIGS` updated by ``config`` (env keyword arguments)."""
        merged = {**copy.deepcopy(DEFAULT_CONFIGS[self.name]), **(config or {})}
        return self.associated_class()(name=self.name, config=merged)

    def get_from_yaml(self, path: Optional[str] = None) -> FaultyRobotsClass:
        """The default task, or the config of the YAML file at ``path`` over the defaults (these
        tasks have no file in BenchMARL's own ``conf/task``)."""
        if path is None:
            return self.get_task()
        from benchmarl.utils import _read_yaml_config

        return self.get_task(_read_yaml_config(path))
