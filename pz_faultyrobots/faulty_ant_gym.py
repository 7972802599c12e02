# noqa: D212, D415
"""
# Faulty Ant (Gymnasium, one agent)

| Creation          | `gymnasium.make("faultyrobots/FaultyAnt-v0")` (after `import pz_faultyrobots`), or `gymnasium.make("pz_faultyrobots:faultyrobots/FaultyAnt-v0")` |
|-------------------|------------------------------------------------------------------------------|
| Actions           | `Box(-1, 1, (8,), float32)`, in `Ant-v5`'s order (`data.ctrl`: hip_4, ankle_4, hip_1, ankle_1, hip_2, ankle_2, hip_3, ankle_3) |
| Observation Shape | (105,) float64: the `Ant-v5` observation as the sensors read it (sensor faults applied; 27 without contact forces; + 8 health values with `fault_observation=True`) |
| Vectorized        | `gymnasium.make_vec("faultyrobots/FaultyAnt-v0", num_envs=N, vectorization_mode="vector_entry_point", threads=2)`: N copies in one process (`pz_faultyrobots.make_batched`), same-step autoreset |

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

`gymnasium.make_vec(..., vectorization_mode="vector_entry_point")` gives
:class:`FaultyAntVectorEnv`: the copies of a batched env (``pz_faultyrobots.make_batched``, its
physics stepped by ``threads`` threads) behind Gymnasium's ``VectorEnv`` API, every copy giving
exactly what one ``FaultyAnt-v0`` made with the same keywords and seed ``seed + i`` gives. Copies
reset themselves within the step that ends them (``metadata["autoreset_mode"]`` is
``AutoresetMode.SAME_STEP``; Gymnasium 1.0 has no such key, and its wrappers assume the next-step
reset of its own vector envs): ``infos["final_obs"]`` and ``infos["final_info"]`` hold what they
ended with, masked by ``infos["_final_obs"]``; every other ``info`` key is an array over copies
with its ``_key`` mask, as Gymnasium's ``SyncVectorEnv`` lays them out (``final_obs`` an object
array holding ``None`` for the copies that did not end).

### Version History

* v0: first release.
"""

from __future__ import annotations

import gymnasium
import numpy as np

from pz_faultyrobots.ant.faulty_ant import FaultyAntEnv

__all__ = ["FaultyAntGymEnv", "FaultyAntVectorEnv", "CTRL_ORDER"]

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
        readings = self.ant._readings.astype(self.ant.observation_dtype)  # sensor faults applied
        if not self.ant.fault_observation:
            return readings
        return np.concatenate((readings, observations[_AGENT][-len(CTRL_ORDER):]))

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


_AUTORESET = getattr(gymnasium.vector, "AutoresetMode", None)


class FaultyAntVectorEnv(gymnasium.vector.VectorEnv):
    """``num_envs`` one-agent faulty ants in one process (the module docstring).

    :param num_envs: copies, an int in [1, 65536].
    :param threads: threads stepping the copies' physics (``make_batched``).
    :param kwargs: the keywords of ``FaultyAnt-v0`` (``max_episode_steps``, which Gymnasium's
        registry passes, is ``max_cycles``)."""

    metadata = {"render_modes": []}
    if _AUTORESET is not None:  # Gymnasium >= 1.1 names the mode; 1.0 has no key for it
        metadata["autoreset_mode"] = _AUTORESET.SAME_STEP

    def __init__(self, num_envs: int = 1, threads: int = 1, **kwargs):
        from pz_faultyrobots.ant.batched import BatchedFaultyAnt

        given = [k for k in _MULTI_AGENT if k in kwargs]
        if given:
            raise TypeError(f"FaultyAnt-v0 is one agent holding every actuator: {', '.join(given)} do not apply")
        steps = kwargs.pop("max_episode_steps", None)
        if steps is not None and "max_cycles" not in kwargs:
            kwargs["max_cycles"] = steps
        self.batched = BatchedFaultyAnt(num_envs=num_envs, threads=threads, partition=[list(CTRL_ORDER)], **kwargs)
        self.batched._observe_readings()
        ant = self.batched.envs[0]
        self.num_envs = self.batched.num_envs
        self.single_action_space = ant.action_space(_AGENT)
        self.single_observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (self.batched.obs_size,),
                                                             dtype=ant.observation_dtype)
        self.action_space = gymnasium.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self.observation_space = gymnasium.vector.utils.batch_space(self.single_observation_space, self.num_envs)

    def reset(self, *, seed=None, options=None):
        """Reset every copy: ``seed`` an int (copy ``i`` gets ``seed + i``), a list, or ``None``."""
        if seed is not None:
            self._np_random, self._np_random_seed = gymnasium.utils.seeding.np_random(
                seed if isinstance(seed, int) else None)
        observations, infos = self.batched.reset(seed=seed, options=options)
        return observations[:, 0], self._infos(infos)

    def step(self, actions):
        observations, rewards, terminations, truncations, infos = self.batched.step(
            np.asarray(actions).reshape(self.num_envs, 1, -1))
        out = self._infos(infos)
        final = infos["_final"]
        if final.any():
            last = np.full(self.num_envs, None, dtype=object)  # as SyncVectorEnv: None where none ended
            for i in np.flatnonzero(final).tolist():
                last[i] = infos["final_obs"][i, 0]
            out["final_obs"] = last
            out["_final_obs"] = final.copy()
            out["final_info"] = self._infos(infos["final_info"], final)
            out["_final_info"] = final.copy()
        return observations[:, 0], rewards[:, 0], terminations[:, 0], truncations[:, 0], out

    def _infos(self, infos: dict, present=None) -> dict:
        """Gymnasium's vector layout: each key an array over copies, beside its ``_key`` mask."""
        present = np.ones(self.num_envs, dtype=bool) if present is None else present
        out = {}
        for key, value in infos.items():
            if key.startswith("_") or key in ("final_obs", "final_info", "state"):
                continue
            value = value[:, 0]
            out[key] = np.where(present.reshape(-1, *[1] * (value.ndim - 1)), value, 0) if not present.all() else value
            out["_" + key] = present.copy()
        return out

    def set_faults(self, faults, copies=None) -> None:
        """Replace the fault schedule of ``copies`` (default: all), as ``env.set_faults``."""
        self.batched.set_faults(faults, copies=copies)

    def close_extras(self, **kwargs) -> None:
        self.batched.close()
