# noqa: D212, D415
"""
# Faulty Ant (Gymnasium, one agent)

| Creation          | `gymnasium.make("faultyrobots/FaultyAnt-v0")` (after `import pz_faultyrobots`), or `gymnasium.make("pz_faultyrobots:faultyrobots/FaultyAnt-v0")` |
|-------------------|------------------------------------------------------------------------------|
| Actions           | `Box(-1, 1, (8,), float32)`, in `Ant-v5`'s order (`data.ctrl`: hip_4, ankle_4, hip_1, ankle_1, hip_2, ankle_2, hip_3, ankle_3) |
| Observation Shape | (105,) float64: the `Ant-v5` observation (27 without contact forces; + 8 health values with `fault_observation=True`) |

The whole faulty ant as one single-agent Gymnasium env, for fault-tolerant control as it is
mostly studied (one controller, e.g. realworldrl_suite): the multi-agent faulty ant
(`pz_faultyrobots.faulty_ant_v0`) with one agent holding all eight actuators, seen through
Gymnasium's `Env` API. Without faults every observation, reward, termination, truncation and
`info` value is bit-identical to Gymnasium's `Ant-v5` made with the same keyword arguments and
seed (the tests step both side by side, across episode boundaries); actions are clipped to
[-1, 1] first (Ant-v5 charges its control cost on unclipped actions; MuJoCo clamps them to the
same range).

Every keyword of the faulty ant applies except the multi-agent ones (`partition`, `obsk`,
`local_categories`, `global_categories`, `agent_conditioned`): the `Ant-v5` ones (reward weights,
`healthy_z_range`, `include_cfrc_ext_in_observation`, ...), `max_cycles` (1000, Ant-v5's limit:
episodes end truncated there), `faults` (the full fault model: targets `leg_1`…`leg_4`,
`hip_1`, `ankle_3`, ..., `all`; schedules from an episode, a step, or at random),
`fault_observation` (the observation ends with one health value per actuator, in action order),
`render_mode` (`"rgb_array"`, `"human"`). `env.unwrapped.set_faults([...])` replaces the
schedule between episodes (a trainer fault); `env.unwrapped.ant` is the multi-agent env inside.

```python
import gymnasium
import pz_faultyrobots  # registers faultyrobots/FaultyAnt-v0

env = gymnasium.make("faultyrobots/FaultyAnt-v0", faults=["dead(leg_1, start_step=200)"])
observation, info = env.reset(seed=0)
observation, reward, terminated, truncated, info = env.step(env.action_space.sample())
```

### Version History

* v0: first release.
"""

from __future__ import annotations

import gymnasium
import numpy as np

from pz_faultyrobots.ant.faulty_ant import FaultyAntEnv

__all__ = ["FaultyAntGymEnv", "CTRL_ORDER"]

#: The actuators in Ant-v5's ``data.ctrl`` order (the MJCF's actuator order): one agent holds
#: them all, so its action is Ant-v5's.
CTRL_ORDER = ("hip_4", "ankle_4", "hip_1", "ankle_1", "hip_2", "ankle_2", "hip_3", "ankle_3")
_MULTI_AGENT = ("partition", "obsk", "local_categories", "global_categories", "agent_conditioned")
_AGENT = "agent_0"


class FaultyAntGymEnv(gymnasium.Env):
    """The faulty ant as one Gymnasium agent; the module docstring is its documentation."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 20}

    def __init__(self, **kwargs):
        given = [k for k in _MULTI_AGENT if k in kwargs]
        if given:
            raise TypeError(f"FaultyAnt-v0 is one agent holding every actuator: {', '.join(given)} do not apply "
                            "(use pz_faultyrobots.make('faulty_ant-v0', ...) for agents)")
        self.ant = FaultyAntEnv(partition=[list(CTRL_ORDER)], **kwargs)
        layout = self.ant.layout
        if [layout.actuator_of_joint[name] for name in CTRL_ORDER] != list(range(len(CTRL_ORDER))):
            raise RuntimeError("the ant model's actuator order changed: CTRL_ORDER no longer matches data.ctrl")
        self.render_mode = self.ant.render_mode
        self.metadata = {**self.metadata, "render_fps": self.ant.metadata["render_fps"]}
        self.action_space = self.ant.action_space(_AGENT)
        n = self.ant.state_space.shape[0] + (len(CTRL_ORDER) if self.ant.fault_observation else 0)
        self.observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (n,), dtype=self.ant.observation_dtype)

    def _observe(self, observations: dict) -> np.ndarray:
        state = self.ant.state()
        if not self.ant.fault_observation:
            return state
        return np.concatenate((state, observations[_AGENT][-len(CTRL_ORDER):]))

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        observations, infos = self.ant.reset(seed=seed, options=options)
        return self._observe(observations), infos[_AGENT]

    def step(self, action):
        observations, rewards, terminations, truncations, infos = self.ant.step({_AGENT: action})
        return (self._observe(observations), rewards[_AGENT], terminations[_AGENT], truncations[_AGENT],
                infos[_AGENT])

    def render(self):
        return self.ant.render()

    def close(self) -> None:
        self.ant.close()

    def set_faults(self, faults) -> None:
        """Replace the fault schedule (see ``FaultyParallelEnv.set_faults``)."""
        self.ant.set_faults(faults)

    @property
    def faults(self):
        return self.ant.faults
