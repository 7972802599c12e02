"""One training run of one of the package's own learners (MADDPG, MQF, MAAC, and the on-policy
MAPPO, HAPPO and HATRPO) through the run driver.

The learner steps every env copy of one :class:`~pz_faultyrobots.wrappers.sb3.PettingZooVecEnv`
in :func:`~baselines.common.loop.run_learner`, which hands every step to the
:class:`~baselines.common.driver.RunDriver` (run directory, counters, trainer faults,
evaluation, checkpoints, logs). A checkpoint is the learner's file (networks, optimisers, config,
random streams and, unless ``--no-save-buffer``, the replay buffer) plus the driver's resume
state, so a resumed run continues where the run stopped; without the buffer it first refills it
with ``learning_starts`` steps of random actions, as a new run does.
"""

from __future__ import annotations

import contextlib

import numpy as np

from baselines.common.checkpoint import check_spaces, resume
from baselines.common.config import EnvConfig, RunConfig, configure_torch
from baselines.common.driver import Checkpointer, RunDriver
from baselines.common.loop import run_learner

#: the learners here whose actors ``SelfPlayConfig.demo_games`` clones (their ``demo_log_prob``)
DEMO_LEARNERS = ("maddpg", "maac")


class LearnerPolicy:
    """An off-policy learner acting on slot observations ``(copies * agents, obs_dim)`` — what
    evaluation calls — with the same action conversion as training (``env_actions``)."""

    def __init__(self, learner):
        self.learner = learner

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        learner = self.learner
        obs = np.asarray(observation).reshape(-1, learner.n_agents, np.shape(observation)[-1])
        actions = learner.env_actions(learner.act(obs, noise=0.0 if deterministic else learner.noise(0)))
        return actions.reshape(len(observation), *actions.shape[2:]), None

    @contextlib.contextmanager
    def evaluation(self, seed: int):
        """Draw the learner's randomness (MQF's sampled actions) from ``seed`` inside, and leave
        its training streams as they were afterwards."""
        saved = self.learner.get_state()
        self.learner.rng = np.random.default_rng(seed)
        self.learner.generator.manual_seed(seed)
        try:
            yield
        finally:
            self.learner.set_state(saved)


class LearnerCheckpointer(Checkpointer):
    """Saves an off-policy learner (with its buffer unless ``save_buffer`` is false); with
    self-play, the opponent pool goes in the resume state."""

    def __init__(self, learner, save_buffer: bool, pool=None):
        self.learner, self.save_buffer, self.pool = learner, save_buffer, pool

    def save(self, path: str) -> None:
        self.learner.save(path, buffer=self.save_buffer)

    def rng_state(self) -> dict:
        return {} if self.pool is None else {"pool": self.pool.state_dict()}

    def set_rng_state(self, state: dict) -> None:
        if self.pool is not None and state.get("pool") is not None:
            self.pool.load_state_dict(state["pool"])

    @property
    def policy(self):
        return LearnerPolicy(self.learner)


def train_off_policy(algo_name: str, module, algo_cfg, env_cfg: EnvConfig, run_cfg: RunConfig,
                     given: set[str] | None = None, selfplay=None) -> str:
    """Train ``module``'s learner (``venv_state``, ``make_learner``, ``load_learner``); return the
    run directory. ``selfplay`` (soccer twos): the learner trains the blue team against snapshots
    of its own actors, drawn from the opponent pool the SB3 learners use, played in one batch."""
    import pz_faultyrobots
    from baselines.common.curriculum import from_config as curriculum_from_config
    from baselines.common.selfplay import OpponentPool, SelfPlayConfig, opponent_policy, scripted_opponents, split_teams
    from baselines.common.venvs import make_venv

    selfplay = selfplay or SelfPlayConfig()
    meta = None
    if run_cfg.resume:
        (algo_cfg, env_cfg, run_cfg, selfplay), meta = resume(algo_name, [algo_cfg, env_cfg, run_cfg, selfplay], given)
    if run_cfg.mode != "shared":
        raise ValueError(f"{algo_name} trains all agents jointly; --mode {run_cfg.mode!r} does not apply")
    if selfplay.self_play and not getattr(module, "HAS_ACTOR", False):
        raise ValueError(f"self-play plays snapshots of the learner's actors: {algo_name} has none (ppo, a2c, maddpg, "
                         "maac, mappo, happo and hatrpo have)")
    if selfplay.demo_games and selfplay.demo_value:
        raise ValueError(f"demo_value fits an SB3 policy's value network (PPO, A2C); {algo_name}'s critics are not "
                         "fitted to the demonstrations: set demo_value false")
    if selfplay.demo_games and algo_name not in DEMO_LEARNERS:
        raise ValueError(f"demo_games (behaviour cloning of the scripted team) warm-starts PPO, A2C, "
                         f"{' and '.join(a.upper() for a in DEMO_LEARNERS)}; {algo_name}'s actors are not cloned: "
                         "set demo_games 0")
    curriculum = curriculum_from_config(selfplay, env_cfg.env_id)
    configure_torch(run_cfg.torch_threads)
    pool = None
    if selfplay.self_play:
        probe = pz_faultyrobots.make(env_cfg.env_id, **env_cfg.make_kwargs())
        learners, opponents = split_teams(probe.possible_agents)
        pool = OpponentPool(selfplay, run_cfg.seed, action_space=probe.action_space(opponents[0]))
        venv = make_venv(env_cfg, state=module.venv_state(algo_cfg), monitor=False, agents=learners,
                         opponents=opponents, opponent_policy=opponent_policy(pool),
                         scripted_opponents=scripted_opponents(pool, opponents))
    else:
        venv = make_venv(env_cfg, state=module.venv_state(algo_cfg), monitor=False)
    try:
        if run_cfg.resume:
            check_spaces(meta, venv)
            learner = module.load_learner(run_cfg.resume, device=run_cfg.device)
            learner.apply_config(algo_cfg)
        else:
            learner = module.make_learner(algo_cfg, venv, seed=run_cfg.seed, device=run_cfg.device)
        demo_note = None
        if selfplay.demo_games and (not run_cfg.resume or selfplay.demo_bc_weight):
            from baselines.common.demonstrations import warm_start_run

            # before the pool's first snapshot: it is the clone; a resumed run collects the same
            # demonstrations again for its actors' loss (they are not in the checkpoint)
            demo_note = warm_start_run(learner, False, env_cfg, run_cfg, selfplay, venv.layout,
                                       clone_actors=not run_cfg.resume)
        if pool is not None:
            pool.attach(learner)
        loop_steps = -(-run_cfg.total_timesteps // venv.n_copies)
        configs = [algo_cfg, env_cfg, run_cfg] + ([selfplay] if selfplay.saved else [])
        driver = RunDriver(algo_name, configs, env_cfg, run_cfg, venv, loop_steps * venv.n_copies,
                           resumed=run_cfg.resume)
        if demo_note:
            driver.notes.append(demo_note)
    except BaseException:
        venv.close()
        raise
    try:
        driver.start(LearnerCheckpointer(learner, run_cfg.save_buffer, pool))
        if pool is not None:  # snapshots and draws on the learner's slot steps, as SB3's callback
            driver.step_hooks.append(lambda: pool.step(driver.slot_step))
            driver.track_elo(pool)
        if curriculum is not None:
            curriculum.attach(driver)
        start_step = driver.env_step // venv.n_copies
        learn_from = algo_cfg.learning_starts
        if run_cfg.resume and len(learner.buffer) == 0:
            learn_from = start_step + algo_cfg.learning_starts
            driver.notes.append(f"replay buffer: not in the checkpoint; refilled with {algo_cfg.learning_starts} steps of "
                         "random actions")
        elif run_cfg.resume:
            driver.notes.append(f"replay buffer: {len(learner.buffer)} transitions restored from the checkpoint")
        random_until, actors_from = None, 0
        if selfplay.demo_games:  # the clone (or its continuation) acts from the first step
            random_until = 0
            actors_from = -(-selfplay.demo_critic_steps // venv.n_copies)
            if actors_from > start_step:
                driver.notes.append(f"demonstrations: the cloned actors acted from the first step; the critics learned "
                                    f"alone for the first {actors_from * venv.n_copies} env steps")
        run_learner(learner, venv, loop_steps, run_cfg.seed, driver=driver, start_step=start_step,
                    learn_from=learn_from, random_until=random_until, actors_from=actors_from)
        if pool is not None:
            driver.notes.append(f"self-play: pool of {len(pool.snapshots)} snapshot(s) (window {selfplay.window}), "
                                f"{pool.draws} opponent draw(s), Elo {pool.elo:.1f}")
        return driver.finish(updates=learner.updates)
    except BaseException as error:
        driver.fail(error)
        raise
    finally:
        venv.close()
