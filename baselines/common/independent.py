"""Independent learners: one SB3 model per agent, trained side by side on the same env copies.

Each model runs SB3's own ``learn`` loop (rollout collection, updates, logging) in a thread of
its own, on an :class:`AgentView` — a ``VecEnv`` whose slots are that agent's slots of every
copy. The views meet on every ``reset`` and ``step``: once every model has chosen its actions,
one joint step of the underlying :class:`~pz_faultyrobots.wrappers.sb3.PettingZooVecEnv` is taken
and each view gets its agent's share. All models must use the same rollout length, so they reach
each step together.

The threads take turns (:class:`Lockstep` passes a baton): model 0 computes until it reaches the
env, then model 1, ..., and the last one takes the joint step; only the baton holder runs.
SB3 samples actions and shuffles minibatches from torch's and NumPy's global generators, so
threads running at once would draw from them in an order set by thread timing; taking turns
makes a run reproducible, and a resumed run continue exactly as the uninterrupted one (the GIL
left no parallelism to lose).

:class:`Team` bundles the models for evaluation (``predict`` on all slots), checkpoints (one zip
holding every model) and loading.
"""

from __future__ import annotations

import io
import re
import threading
import zipfile

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv


class Lockstep:
    """The shared env, where the agents' views meet, and the baton their threads pass on."""

    def __init__(self, venv):
        self.venv = venv
        self.n_agents = venv.n_agents
        self.n_copies = venv.n_copies
        self.actions: list = [None] * self.n_agents
        self.pending = None
        self.result = None
        self.turn = 0  # the agent whose thread may run now
        self.steps = 0  # joint resets and steps taken
        self.aborted = False
        self._cond = threading.Condition()

    def _run(self) -> None:
        # The last agent's thread runs this, once every agent has given its actions.
        if self.pending == "reset":
            self.result = self.venv.reset()
        else:
            sample = np.asarray(self.actions[0])
            joint = np.empty((self.n_copies * self.n_agents, *sample.shape[1:]), dtype=sample.dtype)
            for i, actions in enumerate(self.actions):
                joint[i::self.n_agents] = actions  # slot c * n_agents + i is agent i of copy c
            self.result = self.venv.step(joint)

    def wait_turn(self, agent: int, after: int = -1) -> None:
        """Block until ``agent`` holds the baton (and more than ``after`` joint steps were taken)."""
        with self._cond:
            self._cond.wait_for(lambda: self.aborted or (self.turn == agent and self.steps > after))
            if self.aborted:
                raise RuntimeError("another agent's training thread failed")

    def pass_turn(self, agent: int) -> None:
        """Hand the baton from ``agent`` to the next one."""
        with self._cond:
            self.turn = (agent + 1) % self.n_agents
            self._cond.notify_all()

    def meet(self, kind: str, agent: int, actions=None):
        """``agent`` (holding the baton) gives its actions and waits for the joint result and its
        next turn; the last agent takes the joint step."""
        self.pending = kind
        if actions is not None:
            self.actions[agent] = actions
        taken = self.steps
        if agent == self.n_agents - 1:
            self._run()
            with self._cond:
                self.steps += 1
        self.pass_turn(agent)
        self.wait_turn(agent, after=taken)
        return self.result

    def abort(self) -> None:
        with self._cond:
            self.aborted = True
            self._cond.notify_all()


class AgentView(VecEnv):
    """One agent's slots of every copy of the shared env, as a ``VecEnv`` of ``n_copies`` envs."""

    def __init__(self, lockstep: Lockstep, agent: int):
        self.lockstep = lockstep
        self.agent = agent
        venv = lockstep.venv
        self._actions = None
        super().__init__(lockstep.n_copies, venv.observation_space, venv.action_space)

    def _mine(self, array):
        return array[self.agent::self.lockstep.n_agents]

    def reset(self):
        self._reset_seeds()
        self._reset_options()
        return self._mine(self.lockstep.meet("reset", self.agent)).copy()

    def step_async(self, actions) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, rewards, dones, infos = self.lockstep.meet("step", self.agent, self._actions)
        return self._mine(obs).copy(), self._mine(rewards).copy(), self._mine(dones).copy(), list(self._mine(infos))

    def close(self) -> None:
        """The shared env is closed by its owner."""

    def get_attr(self, attr_name, indices=None):
        return [self.lockstep.venv.get_attr(attr_name, [c * self.lockstep.n_agents])[0]
                for c in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None):
        for c in self._get_indices(indices):
            self.lockstep.venv.set_attr(attr_name, value, [c * self.lockstep.n_agents])

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        return [self.lockstep.venv.env_method(method_name, *method_args, indices=[c * self.lockstep.n_agents],
                                              **method_kwargs)[0]
                for c in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._get_indices(indices))


class Team:
    """Several per-agent models acting as one policy over (copy, agent) slots."""

    def __init__(self, models: list):
        self.models = list(models)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = False):
        n = len(self.models)
        parts = [m.predict(observation[i::n], deterministic=deterministic)[0] for i, m in enumerate(self.models)]
        actions = np.empty((len(observation), *np.shape(parts[0])[1:]), dtype=np.asarray(parts[0]).dtype)
        for i, part in enumerate(parts):
            actions[i::n] = part
        return actions, None

    def save(self, path: str) -> None:
        """One zip holding ``agent_<i>.zip`` for every model."""
        with zipfile.ZipFile(path, "w") as archive:
            for i, model in enumerate(self.models):
                buffer = io.BytesIO()
                model.save(buffer)
                archive.writestr(f"agent_{i}.zip", buffer.getvalue())

    @classmethod
    def load(cls, algo_cls, path: str, envs=None, device: str = "cpu", custom_objects=None, **kwargs) -> Team:
        """Load a :meth:`save`\\ d team for training on (``envs``: one env per model; ``kwargs``:
        hyperparameters to change, as SB3's ``load`` takes them). ``custom_objects(blob, env,
        where)`` gives each model's SB3 ``custom_objects`` from its zip's bytes
        (:func:`~baselines.common.sb3_runner.sb3_custom_objects`: nothing unpickled). For acting,
        :func:`~baselines.common.sb3_runner.load_sb3_policy` reads the weights alone."""
        with zipfile.ZipFile(path) as archive:
            names = sorted((n for n in archive.namelist() if re.fullmatch(r"agent_\d{1,4}\.zip", n)),
                           key=lambda n: int(n[6:-4]))
            if envs is not None and len(names) != len(envs):
                from baselines.common.checkpoint import CheckpointError

                raise CheckpointError(f"checkpoint {path} holds {len(names)} agent model(s), this run has "
                                      f"{len(envs)} agents")
            models = []
            for k, name in enumerate(names):
                env = None if envs is None else envs[k]
                blob = archive.read(name)
                objects = None if custom_objects is None else custom_objects(blob, env, f"checkpoint {path} ({name})")
                models.append(algo_cls.load(io.BytesIO(blob), env=env, device=device, custom_objects=objects,
                                            **kwargs))
        return cls(models)


def is_team_checkpoint(path: str) -> bool:
    """Whether ``path`` is a :class:`Team` zip (rather than one SB3 model's)."""
    with zipfile.ZipFile(path) as archive:
        return any(n.startswith("agent_") and n.endswith(".zip") for n in archive.namelist())


def learn_side_by_side(models: list, lockstep: Lockstep, total_timesteps: int, callbacks: list,
                       reset_num_timesteps: bool) -> None:
    """Run every model's ``learn`` in its own thread until each has ``total_timesteps``."""
    errors: list[BaseException] = []

    def work(agent, model, callback):
        try:
            lockstep.wait_turn(agent)  # the threads take turns from the start (see the module docstring)
            model.learn(total_timesteps=total_timesteps, callback=callback, reset_num_timesteps=reset_num_timesteps)
            lockstep.pass_turn(agent)
        except BaseException as error:  # noqa: BLE001  (re-raised in the caller)
            errors.append(error)
            lockstep.abort()

    threads = [threading.Thread(target=work, args=(i, m, c), daemon=True)
               for i, (m, c) in enumerate(zip(models, callbacks))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    if errors:
        real = [e for e in errors if not (isinstance(e, RuntimeError) and "another agent" in str(e))]
        raise (real or errors)[0]
