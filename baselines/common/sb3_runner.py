"""One training run of an SB3 algorithm (PPO, A2C) on one of the package's envs, through the run driver.

The env copies become one :class:`~pz_faultyrobots.wrappers.sb3.PettingZooVecEnv` (a slot per
(copy, agent)). In ``shared`` mode one SB3 model, on the whole VecEnv, is the policy of every
agent; in ``independent`` mode each agent has its own model, trained side by side on its own
slots (:mod:`baselines.common.independent`). With self-play (soccer) the blue team's players are
the slots and the purple team acts through the opponent pool, all opponent slots of all copies
in one batched forward per step; ``independent`` then means **per-role** policies: a striker model
and a goalie model, each on its role's slots, and a snapshot's striker plays purple's striker, its
goalie purple's goalie. A kickoff curriculum (``curriculum_advance``) follows the driver's env
step. The run directory, counters, trainer faults, evaluation, checkpoints and logs are the
:class:`~baselines.common.driver.RunDriver`'s.
"""

from __future__ import annotations

import dataclasses
import re

import pz_faultyrobots
from baselines.common.checkpoint import check_spaces, resume
from baselines.common.config import EnvConfig, RunConfig, configure_torch
from baselines.common.driver import Checkpointer, RunDriver, sb3_callback, sb3_logger
from baselines.common.venvs import make_venv  # noqa: F401 (the runs' VecEnv, as callers have imported it from here)


def train_sb3(algo_cls, algo_name: str, algo_cfg, env_cfg: EnvConfig, run_cfg: RunConfig, policy_kwargs: dict,
              selfplay=None, given: set[str] | None = None) -> str:
    """Train, evaluate, checkpoint and plot; return the run directory.

    ``given``: on resume, the options set on the command line (see
    :func:`~baselines.common.checkpoint.resume_configs`); ``None`` takes the configs as passed.
    """
    from stable_baselines3.common.utils import set_random_seed

    from baselines.common.curriculum import from_config as curriculum_from_config
    from baselines.common.selfplay import (
        OpponentPool,
        SelfPlayCallback,
        SelfPlayConfig,
        opponent_policy,
        scripted_opponents,
        split_teams,
    )

    selfplay = selfplay or SelfPlayConfig()
    meta = None
    if run_cfg.resume:
        (algo_cfg, env_cfg, run_cfg, selfplay), meta = resume(algo_name, [algo_cfg, env_cfg, run_cfg, selfplay], given)
    curriculum = curriculum_from_config(selfplay, env_cfg.env_id)
    hyper = _algo_kwargs(algo_cfg)
    configure_torch(run_cfg.torch_threads)
    set_random_seed(run_cfg.seed)

    pool = None
    teams = {}
    if selfplay.self_play:
        probe = pz_faultyrobots.make(env_cfg.env_id, **env_cfg.make_kwargs())
        learners, opponents = split_teams(probe.possible_agents)
        pool = OpponentPool(selfplay, run_cfg.seed, action_space=probe.action_space(opponents[0]))
        teams = dict(agents=learners, opponents=opponents, opponent_policy=opponent_policy(pool),
                     scripted_opponents=scripted_opponents(pool, opponents))
    if run_cfg.mode == "shared":
        venv = make_venv(env_cfg, **teams)
        base = venv.venv
        if run_cfg.resume:
            _check_spaces(meta, base, venv)
            entries = sb3_entries(run_cfg.resume)
            model = algo_cls.load(run_cfg.resume, env=venv, device=run_cfg.device, **hyper, custom_objects=
                                  sb3_custom_objects(algo_cls, entries.get("data", b"{}"), venv,
                                                     f"checkpoint {run_cfg.resume}", run_cfg.trust_checkpoint,
                                                     entries, (policy_kwargs, hyper)))
        else:
            model = algo_cls("MlpPolicy", venv, seed=run_cfg.seed, device=run_cfg.device,
                             policy_kwargs=policy_kwargs, verbose=0, **hyper)
        joint_result = None
    else:
        from stable_baselines3.common.vec_env import VecMonitor

        from baselines.common.independent import AgentView, Lockstep, Team

        base = make_venv(env_cfg, monitor=False, **teams)
        venv = base
        lockstep = Lockstep(base)
        views = [VecMonitor(AgentView(lockstep, i)) for i in range(base.n_agents)]
        if run_cfg.resume:
            _check_spaces(meta, base, venv)
            def custom_objects(blob, env, where):
                entries = sb3_entries(blob)
                return sb3_custom_objects(algo_cls, entries.get("data", b"{}"), env, where, run_cfg.trust_checkpoint,
                                          entries, (policy_kwargs, hyper))

            model = Team.load(algo_cls, run_cfg.resume, envs=views, device=run_cfg.device,
                              custom_objects=custom_objects, **hyper)
        else:
            model = Team([algo_cls("MlpPolicy", views[i], seed=run_cfg.seed + 1000 * i, device=run_cfg.device,
                                   policy_kwargs=policy_kwargs, verbose=0, **hyper) for i in range(base.n_agents)])
        joint_result = lambda: lockstep.result  # noqa: E731  (model 0's callback reads the joint step)
    demo_note = None
    # before the pool's first snapshot: it is the clone; a resumed run only keeps the demonstrations
    # in its loss again (they are not in the checkpoint)
    if selfplay.demo_games and (not run_cfg.resume or selfplay.demo_bc_weight):
        from baselines.common.demonstrations import warm_start_run

        try:
            models = [model] if run_cfg.mode == "shared" else model.models
            demo_note = warm_start_run(models, run_cfg.mode == "shared", env_cfg, run_cfg, selfplay, base.layout,
                                       clone_actors=not run_cfg.resume)
        except BaseException:
            venv.close()
            raise
    rollout = hyper.get("n_steps", 1) * base.n_copies  # SB3 collects whole rollouts
    planned = -(-run_cfg.total_timesteps // rollout) * rollout
    configs = [algo_cfg, env_cfg, run_cfg] + ([selfplay] if selfplay.saved else [])
    try:
        driver = RunDriver(algo_name, configs, env_cfg, run_cfg, base, planned, resumed=run_cfg.resume)
    except BaseException:
        venv.close()
        raise
    checkpointer = _SB3Checkpointer(model, pool)
    if demo_note:
        driver.notes.append(demo_note)
    try:
        driver.start(checkpointer)
        if pool is not None:
            pool.attach(model)
            if run_cfg.resume:
                checkpointer.restore_pool()
            driver.track_elo(pool)
            if run_cfg.mode != "shared":  # snapshots and draws on the team's slot steps (the callback's count)
                driver.step_hooks.append(lambda: pool.step(driver.slot_step))
        if curriculum is not None:
            curriculum.attach(driver)
        callback = sb3_callback(driver, joint_result)
        if run_cfg.mode == "shared":
            from stable_baselines3.common.callbacks import CallbackList

            model.set_logger(sb3_logger(driver))
            callbacks = callback if pool is None else CallbackList([callback, SelfPlayCallback(pool)])
            # SB3 counts slot steps: n_agents slots per copy step.
            model.learn(total_timesteps=run_cfg.total_timesteps * base.n_agents, callback=callbacks,
                        reset_num_timesteps=not run_cfg.resume)
        else:
            from baselines.common.independent import learn_side_by_side

            for i, m in enumerate(model.models):
                m.set_logger(sb3_logger(driver, agent=i))  # every agent's train/ scalars, in one file
            callbacks = [callback] + [None] * (base.n_agents - 1)
            learn_side_by_side(model.models, lockstep, run_cfg.total_timesteps, callbacks,
                               reset_num_timesteps=not run_cfg.resume)
        if pool is not None:
            driver.notes.append(f"self-play: pool of {len(pool.snapshots)} snapshot(s) (window {selfplay.window}), "
                                f"{pool.draws} opponent draw(s), Elo {pool.elo:.1f}")
        return driver.finish()
    except BaseException as error:
        driver.fail(error)
        raise
    finally:
        venv.close()


def _check_spaces(meta, base, venv) -> None:
    try:
        check_spaces(meta, base)
    except BaseException:
        venv.close()
        raise


class _SB3Checkpointer(Checkpointer):
    """An SB3 model (or a :class:`~baselines.common.independent.Team`) as the driver sees it; the
    global random states (which SB3 draws from) are the driver's. With self-play, the opponent
    pool (snapshots, the drawn opponent, its stream) goes in the resume state too."""

    def __init__(self, model, pool=None):
        self.model = model
        self.pool = pool
        self._pool_state = None

    def save(self, path: str) -> None:
        self.model.save(path)

    @property
    def policy(self):
        return self.model

    def _models(self) -> list:
        return list(getattr(self.model, "models", [self.model]))

    def rng_state(self) -> dict:
        # SB3's recent episodes (its rollout/ep_rew_mean) as numbers: SB3 pickles them, and a
        # resume reads none of its pickled entries (sb3_custom_objects)
        episodes = [[[float(e["r"]), int(e["l"]), float(e["t"])] for e in (m.ep_info_buffer or [])]
                    for m in self._models()]
        return {"sb3_episodes": episodes, **({} if self.pool is None else {"pool": self.pool.state_dict()})}

    def set_rng_state(self, state: dict) -> None:
        import collections

        self._pool_state = state.get("pool")
        for model, episodes in zip(self._models(), state.get("sb3_episodes", [])):
            model.ep_info_buffer = collections.deque(
                ({"r": float(r), "l": int(n), "t": float(t)} for r, n, t in episodes), maxlen=model._stats_window_size)

    def restore_pool(self) -> None:
        if self._pool_state is not None:
            self.pool.load_state_dict(self._pool_state)


def _algo_kwargs(algo_cfg) -> dict:
    data = dataclasses.asdict(algo_cfg)
    data.pop("net_arch", None)
    return data



# -- reading SB3 checkpoints as data ---------------------------------------------------------------
#: Entries of an SB3 zip's ``data`` that SB3 pickles (``:serialized:``) and what a resumed model
#: takes instead, so that SB3's loader unpickles nothing: the policy class, the spaces and the
#: rollout buffer class are the package's own (from the algorithm and the env); the last
#: observations and episode buffers start afresh (SB3 resets the env on load); the schedules come
#: from the hyperparameters in force (``load``'s keyword arguments, which SB3 applies after these).
DATA_REPLACED = ("policy_class", "observation_space", "action_space", "rollout_buffer_class", "lr_schedule",
                 "clip_range", "clip_range_vf", "action_noise", "_last_obs", "_last_episode_starts",
                 "_last_original_obs", "ep_info_buffer", "ep_success_buffer")


def sb3_entries(source) -> dict:
    """The entries of one SB3 model's zip (a path or bytes), read as bytes."""
    import io
    import zipfile

    from baselines.common.checkpoint import CheckpointError

    try:
        with zipfile.ZipFile(io.BytesIO(source) if isinstance(source, bytes) else source) as archive:
            return {n: archive.read(n) for n in archive.namelist()
                    if n in ("data", "policy.pth", "policy.optimizer.pth", "pytorch_variables.pth")}
    except (zipfile.BadZipFile, OSError, EOFError) as error:
        raise CheckpointError(f"an SB3 model in {source if isinstance(source, str) else 'a team zip'} is not a whole "
                              f"zip ({error})") from None


def sb3_custom_objects(algo_cls, data_json: bytes, venv, where: str, trust: bool = False,
                       entries: dict | None = None, build: tuple[dict, dict] | None = None) -> dict | None:
    """``custom_objects`` for ``algo_cls.load`` that replace every pickled entry of ``data_json``
    (see :data:`DATA_REPLACED`), so that loading runs no code from the file; ``None`` when
    ``trust`` (SB3 then unpickles them itself: ``--trust-checkpoint``). A pickled entry the package
    cannot replace is refused in one line. ``entries``: the model's other entries (:func:`sb3_entries`),
    whose weights are checked to be data first. ``build``: ``(policy_kwargs, hyperparameters)`` the
    run builds its models with; a pickled ``policy_kwargs`` (A2C's RMSprop optimiser class) is
    replaced by the ones SB3 makes of them for a fresh model."""
    import collections
    import io
    import json

    from stable_baselines3.common.buffers import RolloutBuffer

    from baselines.common.checkpoint import CheckpointError

    if trust:
        return None
    if entries is not None:  # SB3 reads its .pth entries by weights only; checked first, to refuse in one line
        from baselines.common.checkpoint import load_data

        for name in ("policy.pth", "policy.optimizer.pth", "pytorch_variables.pth"):
            if name in entries:
                load_data(io.BytesIO(entries[name]), f"{where}'s {name}")
    try:
        data = json.loads(data_json)
    except (ValueError, UnicodeDecodeError) as error:
        raise CheckpointError(f"{where}: SB3's data entry is not JSON ({error})") from None
    if not isinstance(data, dict):
        raise CheckpointError(f"{where}: SB3's data entry is not a JSON object")
    pickled = sorted(k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v)
    unknown = [k for k in pickled if k not in DATA_REPLACED + (("policy_kwargs",) if build is not None else ())]
    if unknown:
        raise CheckpointError(f"{where} holds pickled SB3 entries this package does not rebuild as data "
                              f"({', '.join(unknown)}); load it with --trust-checkpoint only if you trust its source")
    window = data.get("_stats_window_size", 100)
    if not isinstance(window, int) or isinstance(window, bool) or not 1 <= window <= 1_000_000:
        raise CheckpointError(f"{where}: SB3's _stats_window_size {window!r} is not a count in [1, 1000000]")
    replaced = {"policy_class": algo_cls.policy_aliases["MlpPolicy"], "observation_space": venv.observation_space,
                "action_space": venv.action_space, "rollout_buffer_class": RolloutBuffer, "lr_schedule": None,
                "clip_range": None, "clip_range_vf": None, "action_noise": None, "_last_obs": None,
                "_last_episode_starts": None, "_last_original_obs": None,
                "ep_info_buffer": collections.deque(maxlen=window), "ep_success_buffer": collections.deque(maxlen=window)}
    if "policy_kwargs" in pickled and build is not None:
        policy_kwargs, hyper = build
        fresh = algo_cls("MlpPolicy", venv, policy_kwargs=dict(policy_kwargs), verbose=0, _init_setup_model=False,
                         **hyper)
        replaced["policy_kwargs"] = fresh.policy_kwargs
    return {k: replaced[k] for k in pickled}


def slot_spaces(meta: dict):
    """``(observation space, action space)`` of the slots a checkpoint's SB3 models act on, rebuilt
    from its own metadata: its env (id and kwargs), the learner team under self-play, the agent
    indicator."""
    from baselines.common.config import from_dict
    from pz_faultyrobots.wrappers.sb3 import SlotLayout

    configs = meta.get("configs", {})
    env_cfg = from_dict(EnvConfig, configs["EnvConfig"])
    env = pz_faultyrobots.make(env_cfg.env_id, **env_cfg.make_kwargs())
    try:
        agents = None
        if configs.get("SelfPlayConfig", {}).get("self_play"):
            from baselines.common.selfplay import split_teams

            agents = split_teams(env.possible_agents)[0]
        layout = SlotLayout(env, agents, env_cfg.agent_indicator)
    finally:
        env.close()
    return layout.observation_space, layout.action_space


def load_sb3_policy(algo: str, path: str, meta: dict, device: str = "cpu"):
    """The acting policy of SB3 checkpoint ``path`` (PPO or A2C; one model, or a per-agent
    :class:`~baselines.common.independent.Team`), built from the package's metadata (the env's
    slot spaces, the algorithm's ``net_arch``) with each model's ``policy.pth`` read by weights
    only: SB3's pickled ``data`` is never read. ``policy.predict(obs, deterministic=True)`` acts."""
    import io
    import zipfile

    from stable_baselines3.common.policies import ActorCriticPolicy

    from baselines.common.checkpoint import CheckpointError, load_data
    from baselines.common.config import parse_sizes
    from baselines.common.independent import Team

    hyper = meta.get("configs", {}).get(f"{algo.upper()}Config", {})
    net_arch = list(parse_sizes("net_arch", hyper.get("net_arch", "64,64")))
    obs_space, act_space = slot_spaces(meta)
    with zipfile.ZipFile(path) as archive:
        names = archive.namelist()
        team = sorted((n for n in names if re.fullmatch(r"agent_\d{1,4}\.zip", n)), key=lambda n: int(n[6:-4]))
        models = [(n, sb3_entries(archive.read(n))) for n in team] if team else [
            ("", {n: archive.read(n) for n in names if n == "policy.pth"})]
    policies = []
    for name, entries in models:
        where = f"checkpoint {path}" + (f" ({name})" if name else "")
        if "policy.pth" not in entries:
            raise CheckpointError(f"{where} holds no policy.pth: not an SB3 model")
        policy = ActorCriticPolicy(obs_space, act_space, lambda _: 0.0, net_arch=net_arch)
        state = load_data(io.BytesIO(entries["policy.pth"]), f"{where}'s policy.pth", map_location="cpu")
        try:
            policy.load_state_dict(state)
        except (RuntimeError, TypeError, AttributeError, KeyError) as error:
            raise CheckpointError(f"{where}'s policy.pth does not fit a {algo.upper()} policy of net_arch "
                                  f"{net_arch} on {obs_space.shape[0]} observations "
                                  f"({str(error).splitlines()[0][:200]})") from None
        policy.set_training_mode(False)
        policies.append(policy.to(device))
    return Team(policies) if team else policies[0]
