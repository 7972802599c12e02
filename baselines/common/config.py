"""Typed run configurations: dataclasses whose fields document themselves and parse from a CLI.

Every field carries its help text in ``metadata["help"]`` and its valid values (``low``,
``high``, ``choices``), checked by :func:`validate` when a config is built; the CLI
(:mod:`baselines.__main__`) turns the fields into options (``--n-steps``, ``--no-progress``...),
so one definition serves the code, the command line and the ``config.json`` saved with every run.
This module imports no torch, and the env package only when a config is built: the command line
reads the configs defined here (env, run, self-play, and the learners' that need nothing heavier)
without importing a learner.

What needs the env is checked when the configs meet it, before anything is built
(:func:`~baselines.common.training.check_run`): an algorithm config's ``memory(dims)`` lists what
its sizes allocate at least (networks, replay buffer, batches, rollouts; :class:`EnvDims` from a
probe of the env), and :func:`check_memory` refuses what exceeds this machine's memory, naming
the option and the limit. Paths a command writes to are checked the same way, before any work
(:func:`check_output_dir`, :func:`check_output_file`).
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import typing
from typing import Any


def option(default, help: str, *, low=None, high=None, low_open: bool = False, choices=None, **kwargs):
    """A dataclass field with its documentation (``help``) and valid values attached.

    ``low``/``high`` bound a number (``low_open``: ``low`` itself is not allowed), ``choices``
    lists the valid values; :func:`validate` checks them when the config is built.
    """
    rules = {k: v for k, v in dict(low=low, high=high, choices=choices).items() if v is not None}
    if low_open:
        rules["low_open"] = True
    metadata = {"help": help, **rules, **kwargs}
    if isinstance(default, (list, dict, tuple)):
        return dataclasses.field(default_factory=lambda: type(default)(default), metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def _rules(config_cls, name: str) -> dict:
    """The validation rules of field ``name``: the nearest class in the MRO that states any."""
    for cls in config_cls.__mro__:
        field = getattr(cls, "__dataclass_fields__", {}).get(name)
        if field is not None and any(k in field.metadata for k in ("low", "high", "choices")):
            return field.metadata
    return {}


def _range_text(rules: dict) -> str:
    low, high = rules.get("low"), rules.get("high")
    if low is not None and high is not None:
        return f"in {'(' if rules.get('low_open') else '['}{low}, {high}]"
    if low is not None:
        return f"{'>' if rules.get('low_open') else '>='} {low}"
    return f"<= {high}"


def validate(config) -> None:
    """Check every field of ``config`` against its type and the rules given to :func:`option`.

    Raises ``ValueError``/``TypeError`` naming the field and its valid values. Config dataclasses
    call it from ``__post_init__``, so an invalid config is never built.
    """
    hints = typing.get_type_hints(type(config))
    for field in dataclasses.fields(config):
        value, kind = getattr(config, field.name), hints[field.name]
        origin = typing.get_origin(kind) or kind
        if origin is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
            object.__setattr__(config, field.name, value)
        if origin in (int, float, bool, str) and (not isinstance(value, origin) or
                                                  (origin is int and isinstance(value, bool))):
            raise TypeError(f"{field.name} must be {origin.__name__}, got {value!r}")
        if origin is float and not math.isfinite(value):
            raise ValueError(f"{field.name} must be a finite number, got {value!r}")
        rules = _rules(type(config), field.name)
        choices = rules.get("choices")
        if choices is not None and value not in choices:
            raise ValueError(f"Unknown {field.name} {value!r}; valid: {', '.join(map(str, choices))}")
        low, high = rules.get("low"), rules.get("high")
        bad = (low is not None and (value < low or (rules.get("low_open") and value == low))) or (
            high is not None and value > high)
        if bad:
            raise ValueError(f"{field.name} must be {_range_text(rules)}, got {value!r}")


def parse_sizes(name: str, text: str) -> tuple[int, ...]:
    """``"64,64"`` -> ``(64, 64)``: hidden layer sizes, or a clear error."""
    try:
        sizes = tuple(int(s) for s in str(text).split(",") if s.strip())
    except ValueError:
        raise ValueError(f"{name} must be comma-separated layer sizes like '64,64', got {text!r}") from None
    if not sizes or min(sizes) < 1:
        raise ValueError(f"{name} needs at least one positive layer size, got {text!r}")
    return sizes


PRESETS = ("PAPER_R1", "PAPER_R2")
#: The most env copies one run steps (each copy is a MuJoCo model and data, built one after another).
MAX_COPIES = 1024
#: The most MuJoCo Warp copies one run steps on a device (``pz_faultyrobots.batched.MAX_COPIES``).
MAX_DEVICE_COPIES = 65536
#: The largest seed: numpy's legacy seeding (which SB3 uses) takes 32-bit seeds, and runs add
#: offsets to theirs (evaluation, per-agent models).
MAX_SEED = 2**31 - 1
#: The most torch threads a run asks for (more than the cores only slow a run down; torch fails
#: to start a pool of 100,000).
MAX_THREADS = 1024
MODES = ("shared", "independent")


@dataclasses.dataclass
class EnvConfig:
    """Which env to train on, and how it is built."""

    env_id: str = option("faulty_ant-v0", "registered env id (faulty_ant-v0, soccer_twos-v0)")
    env_kwargs: dict = option({}, "keyword arguments of the env, as JSON (e.g. '{\"partition\": \"4x2\"}')")
    preset: str = option("", "faulty ant reward preset applied before env_kwargs: '', 'PAPER_R1' or 'PAPER_R2'")
    faults: list = option([], "faults of the env from the start, one-line form, e.g. 'dead(leg_1)'")
    n_envs: int = option(4, f"env copies (each contributes one slot per agent; at most {MAX_COPIES} on C MuJoCo, "
                         f"{MAX_DEVICE_COPIES} with --backend warp)", low=1, high=MAX_DEVICE_COPIES)
    processes: bool = option(False, "run each env copy in its own worker process")
    batched: bool = option(True, "step the copies in one batched env (pz_faultyrobots.make_batched: the same numbers, "
                           "one call) when the env has one and every agent is a slot; --no-batched: one env per copy")
    env_threads: int = option(1, "threads stepping the batched copies' physics (MuJoCo releases the GIL: up to one "
                              "per core)", low=1, high=256)
    agent_indicator: bool = option(False, "append a one-hot agent id to every observation")
    backend: str = option("mujoco", "physics of the training copies: mujoco (C MuJoCo on the CPU) or warp (MuJoCo "
                          "Warp on --device, everything on it: the faulty ant with mappo, happo or hatrpo; "
                          "evaluations run on C MuJoCo)")

    def __post_init__(self):
        from pz_faultyrobots.faults import Fault

        validate(self)
        if self.backend not in ("mujoco", "warp"):
            raise ValueError(f"Unknown backend {self.backend!r}; valid: mujoco, warp")
        if self.backend == "mujoco" and self.n_envs > MAX_COPIES:
            raise ValueError(f"n_envs must be at most {MAX_COPIES} on C MuJoCo (its copies are built one after "
                             f"another), got {self.n_envs}; --backend warp steps up to {MAX_DEVICE_COPIES}")
        if not isinstance(self.env_kwargs, dict):
            raise TypeError(f"env_kwargs must be a dict, got {self.env_kwargs!r}")
        if self.preset:
            if self.preset not in PRESETS:
                raise ValueError(f"Unknown preset {self.preset!r}; valid: {', '.join(PRESETS)} (or '' for none)")
            if "faulty_ant" not in self.env_id:
                raise ValueError(f"preset {self.preset!r} is a faulty ant reward setting; {self.env_id} has none "
                                 "(leave --preset out)")
        for fault in self.faults:
            Fault.parse(fault) if isinstance(fault, str) else fault

    def make_kwargs(self) -> dict:
        """The env's keyword arguments: the preset, then ``env_kwargs``, then ``faults``."""
        from pz_faultyrobots.faults import Fault

        kwargs: dict[str, Any] = {}
        if self.preset:
            from pz_faultyrobots.ant import faulty_ant

            kwargs.update(getattr(faulty_ant, self.preset))
        kwargs.update(self.env_kwargs)
        if self.faults:
            kwargs["faults"] = [str(Fault.parse(f)) if isinstance(f, str) else str(f) for f in self.faults]
        return kwargs


@dataclasses.dataclass
class RunConfig:
    """What every training run has, whatever the algorithm."""

    total_timesteps: int = option(100_000, "env steps to train for in this run, all copies together (one per copy "
                                  "per step, in which every agent acts)", low=1)
    mode: str = option("shared", "'shared': one policy for every agent; 'independent': one model per agent "
                       "(SB3 learners; with --self-play one per role, striker and goalie)", choices=MODES)
    seed: int = option(0, "seed of the networks, the env copies and the fault draws", low=0, high=MAX_SEED)
    runs_dir: str = option("runs", "parent folder of the run directory")
    run_name: str = option("", "run directory name (default: <env>__<algo>__<seed>__<time>)")
    trainer_faults: list = option(
        [], "faults applied to every copy during training: 'episode=N:FAULT;FAULT' or 'step=N:FAULT' (env steps)"
    )
    fault_pool: str = option("", "fault-aware training: each episode of every copy draws one condition of a robustness "
                             "suite split, e.g. 'standard:train' (SUITE[@VERSION]:SPLIT; '' none)")
    eval_every: int = option(0, "evaluate every this many env steps (0: only at the end)", low=0)
    eval_episodes: int = option(5, "episodes per evaluation and condition", low=1)
    eval_faults: list = option([], "extra evaluation conditions, each a ';'-separated fault list ('none' for healthy)")
    checkpoint_every: int = option(0, "save a checkpoint every this many env steps (0: only at the end)", low=0)
    resume: str = option("", "checkpoint (.zip) to continue from: counters, random states, fired trainer faults, "
                         "replay buffer; options not given take the resumed run's values")
    trust_checkpoint: bool = option(False, "on resume of an SB3 run (PPO, A2C) whose zip holds pickled entries "
                                    "the package does not rebuild as data (a custom policy, say): let SB3 unpickle "
                                    "them, which can run code from the file; only for files you trust")
    keep_fired_faults: bool = option(True, "on resume, the trainer faults the resumed run fired stay in force "
                                     "(--no-keep-fired-faults: they are repaired)")
    save_buffer: bool = option(True, "off-policy learners: save the replay buffer with every checkpoint "
                               "(--no-save-buffer: smaller files; a resumed run first refills it with random steps)")
    progress: bool = option(True, "show a progress bar")
    device: str = option("cpu", "torch device: cpu, cuda (or cuda:N), or auto (cuda when available)")
    torch_threads: int = option(1, "torch's CPU threads in this process (0: torch's default, one per core); small "
                                "networks run fastest on one, and several on few cores slow each other down", low=0,
                                high=MAX_THREADS)

    def __post_init__(self):
        from baselines.common.faultspec import TrainerFault, parse_conditions

        validate(self)
        check_device(self.device)
        check_output_dir("runs_dir", self.runs_dir)
        for text in self.trainer_faults:
            TrainerFault.parse(text)
        if self.fault_pool:
            from baselines.common.faultspec import FaultPool

            FaultPool(self.fault_pool, self.seed)
        parse_conditions(self.eval_faults)
        if self.run_name and not _RUN_NAME.fullmatch(self.run_name):
            raise ValueError(f"run_name must be one plain directory name (letters, digits, '.', '_', '-'; not "
                             f"starting with '.'), inside runs_dir; got {self.run_name!r}")
        if self.resume:
            from baselines.common.checkpoint import read_checkpoint

            read_checkpoint(self.resume)  # missing, a directory, empty, truncated: one line now, not later



@dataclasses.dataclass
class SelfPlayConfig:
    """Soccer twos training settings: self-play, and the kickoff curriculum
    (:class:`~baselines.common.curriculum.KickoffCurriculum`)."""

    self_play: bool = option(False, "soccer: train the blue team against a pool of its own snapshots")
    save_steps: int = option(20_000, "learner steps (all its slots) between snapshots added to the pool")
    swap_steps: int = option(5_000, "learner steps between opponent draws")
    window: int = option(10, "how many of the latest snapshots the pool keeps")
    play_latest_ratio: float = option(0.5, "chance that a draw makes the current policy the opponent")
    random_ratio: float = option(0.0, "chance that a draw makes the random team the opponent (uniform actions; before "
                                 "play_latest_ratio's draw): easy games that reach goals early in training",
                                 low=0.0, high=1.0)
    scripted_ratio: float = option(0.0, "chance that a draw makes the scripted team the opponent (the tournament's "
                                   "heuristic striker and goalkeeper, acting in each env copy; after random_ratio's "
                                   "draw, before play_latest_ratio's): a fixed, stronger opponent to learn to beat",
                                   low=0.0, high=1.0)
    initial_elo: float = option(1200.0, "the learner's Elo rating at the start (ML-Agents' default)")
    elo_k: float = option(1.0, "Elo change per game: elo_k x (result - expected); ML-Agents moves it by the "
                          "bare difference, 1", low=0.0, low_open=True)
    curriculum_advance: float = option(0.0, "kickoff curriculum: the ball starts this many metres towards the opponent "
                                       "goal (0: off; at most 13), moving back to the centre", low=0.0, high=13.0)
    curriculum_steps: int = option(1_000_000, "env steps over which the curriculum's kickoff ball moves back to the "
                                   "centre", low=1)
    curriculum_stages: int = option(8, "steps of the curriculum's staircase (the ball moves back in this many stages)",
                                    low=1)
    curriculum_striker: bool = option(False, "kickoff curriculum: the learner's striker moves forward with the ball "
                                      "(the attack starts near the goal, not only the ball)")
    demo_games: int = option(0, "soccer (PPO, A2C, MADDPG, MAAC): before training, behaviour-clone the scripted team from this many "
                             "games of it (0: off; a warm start, see baselines.common.demonstrations)", low=0)
    demo_noise: float = option(0.2, "demonstrations: chance that a scripted player's executed action is random (its "
                               "label stays its own; DART's noise injection)", low=0.0, high=1.0)
    demo_epochs: int = option(30, "demonstrations: passes of behaviour cloning over them", low=1)
    demo_critic_steps: int = option(50_000, "demonstrations, MADDPG/MAAC: env steps from the start in which the cloned "
                                    "actors act and only the critics learn (an untrained critic's gradient would "
                                    "undo the clone before it knows the clone's values)", low=0)
    demo_bc_weight: float = option(1.0, "demonstrations: weight of the demonstrations' negative log-likelihood in "
                                   "the policies' (PPO, A2C: every gradient step) or actors' (MADDPG, MAAC) loss "
                                   "throughout training (DAPG, TD3+BC; keeps them near the clone while the learner's "
                                   "own gradient improves them; 0: off)", low=0.0)
    demo_value: bool = option(False, "demonstrations, PPO/A2C: also fit the value network to their discounted "
                              "returns (the run's rewards and gamma), so the critic starts knowing the clone's games")

    @property
    def saved(self) -> bool:
        """Whether a run's configs record these settings (self-play or a curriculum is on)."""
        return bool(self.self_play or self.curriculum_advance or self.demo_games)

    def __post_init__(self):
        validate(self)
        if min(self.save_steps, self.swap_steps, self.window) < 1:
            raise ValueError("save_steps, swap_steps and window must be >= 1")
        if not 0.0 <= self.play_latest_ratio <= 1.0:
            raise ValueError(f"play_latest_ratio must be in [0, 1], got {self.play_latest_ratio}")
        if self.random_ratio + self.scripted_ratio > 1.0:
            raise ValueError(f"random_ratio + scripted_ratio must be at most 1, got {self.random_ratio} + "
                             f"{self.scripted_ratio}")


#: A run name is one path component: no separators, no '..', nothing hidden.
_RUN_NAME = re.compile(r"[A-Za-z0-9_\-][A-Za-z0-9._\-]*")
_DEVICE = re.compile(r"cpu|cuda(:[0-9]+)?|auto")


DEVICES = ("cpu", "cuda", "auto")


def resolve_device(name):
    """``"cpu"``, ``"cuda"`` (``"cuda:1"``...) or ``"auto"`` (CUDA when available) as a torch device."""
    import torch

    if isinstance(name, torch.device):
        return name
    text = str(name)
    if text == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if text.split(":")[0] not in ("cpu", "cuda"):
        raise ValueError(f"Unknown device {text!r}; valid: {', '.join(DEVICES)} (or cuda:N)")
    if text.startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"device {text!r}: no CUDA device is available here; use cpu or auto")
    return torch.device(text)


def check_device(device: str, name: str = "device") -> None:
    """A torch device as the CLI takes it (``cpu``, ``cuda``, ``cuda:N``, ``auto``), and one this
    machine has: ``ValueError`` otherwise (SB3 would fall back to the CPU without a word)."""
    if not isinstance(device, str) or not _DEVICE.fullmatch(device):
        raise ValueError(f"Unknown {name} {device!r}; valid: cpu, cuda, cuda:N, auto")
    if device.startswith("cuda"):
        resolve_device(device)
        import torch

        index = int(device.partition(":")[2] or 0)
        if index >= torch.cuda.device_count():
            raise ValueError(f"{name} {device!r}: this machine has {torch.cuda.device_count()} CUDA device(s) "
                             f"(cuda:0 to cuda:{torch.cuda.device_count() - 1})")


def _first_existing(path: str) -> str:
    """``path`` or its nearest ancestor that exists."""
    path = os.path.abspath(path)
    while not os.path.exists(path) and os.path.dirname(path) != path:
        path = os.path.dirname(path)
    return path


def check_output_dir(name: str, path: str) -> None:
    """``path`` is a directory, or one that can be made (nothing on its way is a file, and the
    nearest existing folder is writable): ``ValueError`` naming the option ``name`` otherwise.
    Nothing is created."""
    if not isinstance(path, str) or not path.strip():
        raise ValueError(f"{name} must name a directory, got {path!r}")
    if os.path.isdir(path):
        existing = path
    else:
        existing = _first_existing(path)
        if not os.path.isdir(existing):
            raise ValueError(f"{name} {path!r} must be a directory (or a path to create one); {existing} is not a "
                             "directory")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ValueError(f"{name} {path!r}: cannot write in {existing} (permission denied)")


def check_output_file(name: str, path: str, suffixes: tuple[str, ...] = ()) -> None:
    """``path`` is a file that can be written: its folder exists and is writable, it is not a
    directory, and it ends with one of ``suffixes`` (if given). ``ValueError`` naming ``name``."""
    if not isinstance(path, str) or not path.strip():
        raise ValueError(f"{name} must name a file, got {path!r}")
    if os.path.isdir(path):
        raise ValueError(f"{name} {path!r} is a directory; give a file name, e.g. {os.path.join(path, 'out.png')}")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        existing = _first_existing(folder)
        if not os.path.isdir(existing):
            raise ValueError(f"{name} {path!r}: {existing} is not a directory (it is a file)")
        raise ValueError(f"{name} {path!r}: the folder {os.path.dirname(path)} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"{name} {path!r}: cannot write in {folder} (permission denied)")
    if suffixes and not path.lower().endswith(suffixes):
        raise ValueError(f"{name} {path!r}: unknown file type; valid: {', '.join(suffixes)}")


# -- memory: sizes the machine cannot hold are refused when the run's config meets its env ----------
#: bytes of one stored number (float32, as every buffer and network here)
FLOAT = 4


#: bytes a worker process (an env copy's with ``--processes``, a tournament's) takes at least: the
#: interpreter with numpy, MuJoCo and torch imported (measured: 325 MB resident)
WORKER_BYTES = 250_000_000


def memory_limit() -> int:
    """The bytes of memory this process can have: the machine's RAM, or its cgroup's limit or the
    process's address-space limit (``ulimit -v``) if lower."""
    import resource

    limit = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY and soft > 0:
        limit = min(limit, soft)
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            with open(path) as f:
                text = f.read().strip()
        except OSError:
            continue
        if text.isdigit():
            limit = min(limit, int(text))
    return int(limit)


def format_bytes(n: float) -> str:
    """``1.5 GB``, ``3.2e+04 TB``: for messages."""
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            value = n / size
            return f"{value:.3g} {unit}" if value < 1e5 else f"{value:.2e} {unit}"
    return f"{int(n)} bytes"


@dataclasses.dataclass(frozen=True)
class EnvDims:
    """What the memory a run needs depends on, read from a probe of its env: slots per copy (the
    agents the learner plays), each slot's observation size (with the agent indicator), action
    size (a discrete branch counts its choices), the global state's size, copies, and the models
    an SB3 learner trains (one per agent in ``independent`` mode)."""

    n_agents: int
    obs_dim: int
    act_dim: int
    state_dim: int
    copies: int
    models: int = 1
    #: the slots' action space, as it prints, and whether it is discrete (Discrete, MultiDiscrete)
    action_space: str = ""
    discrete: bool = False

    @classmethod
    def of(cls, env, env_cfg, run_cfg=None, agents=None) -> EnvDims:
        import gymnasium

        agents = list(agents or env.possible_agents)
        obs = max(int(math.prod(env.observation_space(a).shape)) for a in agents)
        acts = []
        discrete = False
        for a in agents:
            space = env.action_space(a)
            discrete = discrete or isinstance(space, (gymnasium.spaces.MultiDiscrete, gymnasium.spaces.Discrete))
            if isinstance(space, gymnasium.spaces.MultiDiscrete):
                acts.append(int(sum(int(n) for n in space.nvec)))
            elif isinstance(space, gymnasium.spaces.Discrete):
                acts.append(int(space.n))
            else:
                acts.append(int(math.prod(space.shape or (1,))))
        state = getattr(env, "state_space", None)
        state_dim = int(math.prod(state.shape)) if state is not None and state.shape else 0
        independent = run_cfg is not None and run_cfg.mode == "independent"
        return cls(len(agents), obs + (len(agents) if env_cfg.agent_indicator else 0), max(acts), state_dim,
                   env_cfg.n_envs, len(agents) if independent else 1, str(env.action_space(agents[0])), discrete)


def mlp_weights(n_in: int, hidden, n_out: int) -> int:
    """The weights and biases of an MLP ``n_in -> hidden... -> n_out``."""
    sizes = [int(n_in), *map(int, hidden), int(n_out)]
    return sum((a + 1) * b for a, b in zip(sizes, sizes[1:]))


def replay_bytes(config, dims: EnvDims) -> list[tuple[str, int]]:
    """An off-policy config's replay buffer, sampled batch and networks (at least: an actor or a
    coefficient net per agent, and its target, with gradients and Adam's two moments)."""
    n, obs, act = dims.n_agents, dims.obs_dim, dims.act_dim
    transition = n * (2 * obs + act + 1) + 1
    hidden = parse_sizes("hidden", config.hidden)
    return [
        (f"buffer_size {config.buffer_size} (the replay buffer: {config.buffer_size} joint transitions of "
         f"{transition} numbers)", config.buffer_size * transition * FLOAT),
        (f"batch_size {config.batch_size} (a sampled batch of {config.batch_size} joint transitions)",
         config.batch_size * (transition * FLOAT + 8)),
        (f"hidden {config.hidden} (the networks of {n} agents)", 5 * n * mlp_weights(obs, hidden, act) * FLOAT),
    ]


def rollout_bytes(n_steps: int, slots: int, dims: EnvDims, name: str = "n_steps") -> tuple[str, int]:
    """A rollout of ``n_steps`` steps of ``slots`` slots (observations, actions, rewards, values,
    log-probabilities, advantages, returns, episode starts)."""
    row = dims.obs_dim + dims.act_dim + 6
    return (f"{name} {n_steps} (a rollout of {n_steps} steps x {slots} slots)", n_steps * slots * row * FLOAT)


def sb3_memory(config, dims: EnvDims) -> list[tuple[str, int]]:
    """An SB3 learner's (PPO, A2C) rollout buffer and networks: per model a policy and a value
    network of ``net_arch``, with gradients and the optimiser's state."""
    hidden = parse_sizes("net_arch", config.net_arch)
    slots = dims.copies * dims.n_agents
    weights = mlp_weights(dims.obs_dim, hidden, dims.act_dim) + mlp_weights(dims.obs_dim, hidden, 1)
    return [rollout_bytes(config.n_steps, slots, dims),
            (f"net_arch {config.net_arch} (the policy and value networks of {dims.models} model(s))",
             4 * dims.models * weights * FLOAT)]


# The SB3 learners' hyperparameters are defined here, beside their memory estimate and without
# torch, so that the command line lists them without importing the learners (``baselines.ppo``
# and ``baselines.a2c`` export them).
@dataclasses.dataclass
class PPOConfig:
    """PPO hyperparameters (SB3 names and defaults)."""

    learning_rate: float = option(3e-4, "Adam step size", low=0.0, low_open=True)
    n_steps: int = option(2048, "env steps per slot between updates", low=1)
    batch_size: int = option(64, "minibatch size (SB3 needs at least 2)", low=2)
    n_epochs: int = option(10, "passes over each rollout", low=1)
    gamma: float = option(0.99, "discount factor", low=0.0, high=1.0)
    gae_lambda: float = option(0.95, "GAE lambda", low=0.0, high=1.0)
    clip_range: float = option(0.2, "policy ratio clipping", low=0.0, low_open=True)
    ent_coef: float = option(0.0, "entropy bonus weight", low=0.0)
    vf_coef: float = option(0.5, "value loss weight", low=0.0)
    max_grad_norm: float = option(0.5, "gradient clipping norm", low=0.0, low_open=True)
    net_arch: str = option("64,64", "hidden layer sizes of the policy and value networks")

    STRUCTURE = ("net_arch",)

    def __post_init__(self):
        validate(self)
        parse_sizes("net_arch", self.net_arch)

    def check(self, dims: EnvDims) -> None:
        """SB3's PPO normalises advantages over a rollout: each model's holds more than one step."""
        slots = dims.copies * dims.n_agents // dims.models
        if self.n_steps * slots < 2:
            raise ValueError(f"n_steps x n_envs must be more than 1 for each PPO model (it normalises advantages "
                             f"over its rollout): n_steps {self.n_steps} x n_envs {dims.copies} in "
                             f"{'independent' if dims.models > 1 else 'shared'} mode")

    def memory(self, dims: EnvDims) -> list[tuple[str, int]]:
        return sb3_memory(self, dims)


@dataclasses.dataclass
class A2CConfig:
    """A2C hyperparameters (SB3 names and defaults)."""

    learning_rate: float = option(7e-4, "RMSprop step size", low=0.0, low_open=True)
    n_steps: int = option(5, "env steps per slot between updates", low=1)
    gamma: float = option(0.99, "discount factor", low=0.0, high=1.0)
    gae_lambda: float = option(1.0, "GAE lambda (1: plain n-step returns)", low=0.0, high=1.0)
    ent_coef: float = option(0.0, "entropy bonus weight", low=0.0)
    vf_coef: float = option(0.5, "value loss weight", low=0.0)
    max_grad_norm: float = option(0.5, "gradient clipping norm", low=0.0, low_open=True)
    use_rms_prop: bool = option(True, "RMSprop (as the paper) instead of Adam")
    normalize_advantage: bool = option(False, "normalise advantages per update")
    net_arch: str = option("64,64", "hidden layer sizes of the policy and value networks")

    STRUCTURE = ("net_arch", "use_rms_prop")

    def __post_init__(self):
        validate(self)
        parse_sizes("net_arch", self.net_arch)

    def memory(self, dims: EnvDims) -> list[tuple[str, int]]:
        return sb3_memory(self, dims)


def onpolicy_memory(config, dims: EnvDims, actors: int | None = None) -> list[tuple[str, int]]:
    """An on-policy learner's (MAPPO, HAPPO, HATRPO) rollout storage and networks: ``actors``
    actors (default: one per agent) and a centralised critic of ``hidden``."""
    hidden = parse_sizes("hidden", config.hidden)
    actors = dims.n_agents if actors is None else actors
    weights = actors * mlp_weights(dims.obs_dim, hidden, dims.act_dim) + mlp_weights(
        max(dims.state_dim, dims.obs_dim), hidden, 1)
    return [rollout_bytes(config.n_steps, dims.copies * dims.n_agents, dims),
            (f"hidden {config.hidden} (the actors of {actors} agent(s) and the critic)", 4 * weights * FLOAT)]


# The package's own learners' hyperparameters, with their families' shared ones
# (``baselines.common.offpolicy`` and ``baselines.common.onpolicy`` export those, and each
# algorithm module its own config): defined here, without torch, for the command line.

#: MQF's action bases (:class:`~baselines.common.basis.ActionBasis`)
BASES = ("legendre", "polynomial", "fourier")


@dataclasses.dataclass
class OffPolicyBase:
    """Hyperparameters every off-policy learner has (each learner's config adds its own and may
    set other defaults)."""

    learning_starts: int = option(1_000, "env steps (of each copy) of uniformly random actions before learning", low=0)
    gamma: float = option(0.99, "discount factor", low=0.0, high=1.0)
    tau: float = option(0.005, "soft target update rate", low=0.0, high=1.0, low_open=True)
    batch_size: int = option(256, "joint transitions per update", low=1)
    buffer_size: int = option(1_000_000, "joint transitions kept", low=1)
    hidden: str = option("64,64", "hidden layer sizes of the networks")
    grad_clip: float = option(10.0, "gradient norm clipping", low=0.0, low_open=True)
    updates_per_step: int = option(1, "gradient updates per env step (of all copies together)", low=1)
    reward_scale: float = option(1.0, "rewards are multiplied by this before they are stored (logged returns are not)",
                                 low=0.0, low_open=True)

    #: Fields the networks' shapes depend on: a resumed run cannot change them.
    STRUCTURE = ("hidden", "buffer_size")

    def __post_init__(self):
        validate(self)
        parse_sizes("hidden", self.hidden)


@dataclasses.dataclass
class OffPolicyConfig(OffPolicyBase):
    """The off-policy hyperparameters of learners with deterministic greedy actions and Gaussian
    exploration noise (MADDPG, MQF)."""

    noise_start: float = option(0.2, "exploration noise std at the start (actions in [-1, 1])", low=0.0)
    noise_end: float = option(0.05, "exploration noise std after annealing", low=0.0)
    noise_anneal_steps: int = option(100_000, "env steps over which the noise std is annealed linearly", low=1)


#: what MADDPG's critics read besides the joint action
CRITIC_INPUTS = ("auto", "state", "obs")


@dataclasses.dataclass
class MADDPGConfig(OffPolicyConfig):
    """MADDPG hyperparameters (the shared off-policy ones, with FACMAC's defaults, and its own)."""

    actor_lr: float = option(1e-3, "Adam step size of the actors", low=0.0, low_open=True)
    critic_lr: float = option(1e-3, "Adam step size of the critics", low=0.0, low_open=True)
    tau: float = option(0.001, "soft target update rate", low=0.0, high=1.0, low_open=True)
    batch_size: int = option(100, "joint transitions per update", low=1)
    grad_clip: float = option(0.5, "gradient norm clipping", low=0.0, low_open=True)
    critic_input: str = option("auto", "what the critics see besides the joint action: state, obs, or auto "
                               "(state when the env has one)", choices=CRITIC_INPUTS)

    STRUCTURE = OffPolicyConfig.STRUCTURE + ("critic_input",)

    def memory(self, dims) -> list[tuple[str, int]]:
        """What the replay buffer, a batch and the networks need at least (refused if over the machine's)."""
        return replay_bytes(self, dims)


#: how MQF mixes the agents' Q-values into the team's
MIXERS = ("vdn", "qmix", "none")


@dataclasses.dataclass
class MQFConfig(OffPolicyConfig):
    """MQF / IQF hyperparameters (the shared off-policy ones and its own)."""

    basis: str = option("legendre", "action basis: legendre, polynomial or fourier", choices=BASES)
    rank: int = option(3, "total degree of the basis", low=0)
    n_samples: int = option(1000, "uniformly sampled actions scored for each greedy choice", low=1)
    precomputed: int = option(100_000, "uniform actions whose basis values are computed once; each greedy choice "
                              "scores n_samples of them drawn at random (0: fresh actions every time)", low=0)
    target_sample_sets: int = option(8, "independent draws of n_samples actions for the bootstrap targets of one "
                                     "batch, each shared by an equal share of its (state, agent) rows (acting "
                                     "draws per state); the official code draws per state, 40x slower here", low=1)
    coefficient_scaling: float = option(2.0, "the coefficient of basis term alpha is divided by |alpha|^this "
                                        "(0: no scaling)", low=0.0)
    mixer: str = option("vdn", "'vdn': sum the agents' Q into the team's; 'qmix': QMIX's monotonic mixing network on "
                               "the global state; 'none': independent (IQF)", choices=MIXERS)
    mixing_embed: int = option(32, "qmix: width of the mixing layer (PyMARL's mixing_embed_dim)", low=1)
    hypernet_embed: int = option(64, "qmix: hidden width of the hypernetworks (PyMARL's hypernet_embed)", low=1)
    lr: float = option(1e-3, "Adam step size", low=0.0, low_open=True)
    double_q: bool = option(True, "the bootstrap's next action chosen by the online Q-functionals, valued by the "
                                  "target's (PyMARL's double_q: True for QMIX, VDN and IQL alike)")

    STRUCTURE = OffPolicyConfig.STRUCTURE + ("basis", "rank", "mixer", "precomputed", "mixing_embed", "hypernet_embed")

    def __post_init__(self):
        super().__post_init__()
        if self.precomputed and self.precomputed < self.n_samples:
            raise ValueError(f"precomputed ({self.precomputed}) must be 0 or at least n_samples ({self.n_samples})")

    def check(self, dims) -> None:
        """MQF scores sampled actions of a box: an env with discrete actions is refused up front."""
        if dims.discrete:
            raise TypeError(f"MQF is for Box actions; the env's action space is {dims.action_space}")

    def memory(self, dims) -> list[tuple[str, int]]:
        """The replay buffer, a batch and the networks (:func:`replay_bytes`), and MQF's own: the
        coefficient nets' output of one coefficient per basis term (``rank``), the precomputed
        basis table, and the scores of ``n_samples`` actions per (state, agent) row."""
        terms = math.comb(dims.act_dim + self.rank, self.rank)  # multi-indices of total degree <= rank
        hidden = parse_sizes("hidden", self.hidden)
        rows = max(self.batch_size, dims.copies) * dims.n_agents
        fresh = 0 if self.precomputed else dims.copies * dims.n_agents * self.n_samples * (dims.act_dim + terms)
        qmix = 0
        if self.mixer == "qmix":  # QMIX's hypernetworks: state -> mixing weights of every agent
            e, m = self.hypernet_embed, self.mixing_embed
            qmix = (dims.state_dim + 1) * e * 2 + (e + 1) * (dims.n_agents * m + m) + (dims.state_dim + 1) * m * 2
        return replay_bytes(self, dims) + [
            (f"mixing_embed {self.mixing_embed} and hypernet_embed {self.hypernet_embed} (QMIX's mixer)",
             5 * qmix * FLOAT),
            (f"rank {self.rank} ({terms} basis terms of {dims.act_dim} action dimensions: each agent's "
             "coefficient network)", 5 * dims.n_agents * (hidden[-1] + 1) * terms * FLOAT + terms * dims.act_dim * 8),
            (f"precomputed {self.precomputed} (the basis table of {self.precomputed} actions x {terms} terms)",
             self.precomputed * (dims.act_dim + terms) * FLOAT),
            (f"n_samples {self.n_samples} (the scores of {self.n_samples} sampled actions for each of {rows} "
             "(state, agent) rows)", rows * self.n_samples * FLOAT + fresh * FLOAT),
        ]


@dataclasses.dataclass
class MAACConfig(OffPolicyBase):
    """MAAC hyperparameters (the official code's defaults; see the module docstring)."""

    learning_starts: int = option(256, "env steps (of each copy) of uniformly random actions before learning", low=0)
    tau: float = option(0.001, "soft target update rate", low=0.0, high=1.0, low_open=True)
    batch_size: int = option(1024, "joint transitions per update", low=1)
    hidden: str = option("128,128", "hidden layer sizes of the actors")
    grad_clip: float = option(0.5, "gradient norm clipping of each agent's actor", low=0.0, low_open=True)
    updates_per_step: int = option(4, "gradient updates per update round (every update_every env steps)", low=1)
    update_every: int = option(100, "env steps (all copies together) between two update rounds", low=1)
    actor_lr: float = option(1e-3, "Adam step size of the actors", low=0.0, low_open=True)
    critic_lr: float = option(1e-3, "Adam step size of the critics", low=0.0, low_open=True)
    critic_hidden: int = option(128, "width of the critics' encoders, attention and heads", low=1)
    attend_heads: int = option(4, "attention heads (critic_hidden must be a multiple)", low=1)
    alpha: float = option(0.01, "entropy temperature (the official 1 / reward_scale with its reward_scale 100)",
                          low=0.0)
    critic_weight_decay: float = option(1e-3, "Adam weight decay of the critics", low=0.0)
    critic_grad_clip: float = option(10.0, "the critics' gradient norm is clipped at this times the number of agents",
                                     low=0.0, low_open=True)
    attention_penalty: float = option(1e-3, "weight of the attention logits' mean square in the critic loss", low=0.0)
    logit_penalty: float = option(1e-3, "weight of the discrete actors' logits' mean square", low=0.0)
    baseline_samples: int = option(4, "continuous actions: samples of an agent's policy for its baseline", low=1)
    norm_inputs: bool = option(True, "normalise the networks' inputs as BatchNorm1d(affine=False)")

    STRUCTURE = OffPolicyBase.STRUCTURE + ("critic_hidden", "attend_heads", "norm_inputs")

    def __post_init__(self):
        super().__post_init__()
        if self.critic_hidden % self.attend_heads:
            raise ValueError(f"critic_hidden ({self.critic_hidden}) must be a multiple of attend_heads "
                             f"({self.attend_heads})")

    def memory(self, dims) -> list[tuple[str, int]]:
        """The replay buffer, a batch and the actors (:func:`replay_bytes`), and the attention
        critic's: each agent's encoders and head, the shared attention, the sampled baselines."""
        n, h = dims.n_agents, self.critic_hidden
        critic = n * (2 * dims.obs_dim + dims.act_dim + 3 * h) * h + 3 * h * h
        return replay_bytes(self, dims) + [
            (f"critic_hidden {h} (the attention critic of {n} agents)", 5 * critic * FLOAT),
            (f"baseline_samples {self.baseline_samples} (sampled actions of {self.batch_size} x {n} rows)",
             self.baseline_samples * self.batch_size * n * (dims.act_dim + h) * FLOAT),
        ]


@dataclasses.dataclass
class OnPolicyBase:
    """Hyperparameters every on-policy learner has (HARL's MaMuJoCo defaults; module docstring)."""

    n_steps: int = option(200, "env steps of each copy per rollout (HARL's episode_length)", low=1)
    gamma: float = option(0.99, "discount factor", low=0.0, high=1.0)
    gae_lambda: float = option(0.95, "GAE lambda", low=0.0, high=1.0)
    lr: float = option(5e-4, "Adam step size of the actors", low=0.0, low_open=True)
    critic_lr: float = option(5e-4, "Adam step size of the critic", low=0.0, low_open=True)
    opti_eps: float = option(1e-5, "Adam epsilon", low=0.0, low_open=True)
    hidden: str = option("128,128,128", "hidden layer sizes of the actors and the critic")
    critic_epochs: int = option(5, "passes over the rollout for the critic", low=1)
    critic_minibatches: int = option(1, "minibatches per critic pass", low=1)
    clip_param: float = option(0.2, "clip range of the policy ratio (PPO) and of the value change", low=0.0,
                               low_open=True)
    clip_value_loss: bool = option(True, "clip the value change around the rollout's values (HARL's default)")
    huber_delta: float = option(10.0, "Huber loss threshold of the value loss (0: squared error)", low=0.0)
    value_loss_coef: float = option(1.0, "weight of the value loss", low=0.0, low_open=True)
    max_grad_norm: float = option(10.0, "gradient norm clipping, each agent's actor and the critic", low=0.0,
                                  low_open=True)
    value_norm: bool = option(True, "normalise the critic's targets by running statistics (HARL's ValueNorm)")
    std_x_coef: float = option(1.0, "Gaussian std = sigmoid(param / std_x_coef) * std_y_coef (param starts at "
                                    "std_x_coef)", low=0.0, low_open=True)
    std_y_coef: float = option(0.5, "the largest Gaussian std", low=0.0, low_open=True)
    entropy_coef: float = option(0.0, "weight of the policies' entropy bonus", low=0.0)
    feature_norm: bool = option(True, "LayerNorm the networks' inputs (HARL's use_feature_normalization; it drops "
                                      "each input vector's mean and scale, which matters for inputs of a few numbers)")
    fixed_order: bool = option(False, "update the agents in a fixed order instead of a new random permutation")
    learning_starts: int = option(0, "env steps (of each copy) of uniformly random actions before the policies act",
                                  low=0)
    reward_scale: float = option(1.0, "rewards are multiplied by this before they are stored (logged returns are not)",
                                 low=0.0, low_open=True)

    #: Fields the networks' shapes depend on: a resumed run cannot change them.
    STRUCTURE = ("hidden", "n_steps", "feature_norm")

    def __post_init__(self):
        validate(self)
        parse_sizes("hidden", self.hidden)


@dataclasses.dataclass
class MAPPOConfig(OnPolicyBase):
    """MAPPO hyperparameters (HARL's MaMuJoCo defaults)."""

    clip_param: float = option(0.1, "clip range of the policy ratio and of the value change", low=0.0,
                               low_open=True)
    ppo_epochs: int = option(5, "passes over the rollout for the actors", low=1)
    actor_minibatches: int = option(1, "minibatches per actor pass", low=1)
    share_actor: bool = option(False, "one actor for all agents (HARL's MaMuJoCo MAPPO shares it)")

    STRUCTURE = OnPolicyBase.STRUCTURE + ("share_actor",)

    def memory(self, dims) -> list[tuple[str, int]]:
        """The rollout storage and the networks (refused if over the machine's memory)."""
        return onpolicy_memory(self, dims, actors=1 if self.share_actor else None)


@dataclasses.dataclass
class HAPPOConfig(OnPolicyBase):
    """HAPPO hyperparameters (HARL's MaMuJoCo defaults)."""

    clip_param: float = option(0.1, "clip range of the policy ratio and of the value change", low=0.0,
                               low_open=True)
    ppo_epochs: int = option(5, "passes over the rollout for each agent's actor", low=1)
    actor_minibatches: int = option(1, "minibatches per actor pass", low=1)

    def memory(self, dims) -> list[tuple[str, int]]:
        """The rollout storage and the networks (refused if over the machine's memory)."""
        return onpolicy_memory(self, dims)


@dataclasses.dataclass
class HATRPOConfig(OnPolicyBase):
    """HATRPO hyperparameters (HARL's MaMuJoCo defaults)."""

    kl_threshold: float = option(0.005, "trust region: the largest mean KL of a step (delta)", low=0.0, low_open=True)
    ls_steps: int = option(10, "line search: step fractions tried", low=1)
    backtrack_coeff: float = option(0.8, "line search: each try shrinks the step by this", low=0.0, high=1.0,
                                    low_open=True, high_open=True)
    accept_ratio: float = option(0.5, "line search: the least improvement, as a fraction of the expected one",
                                 low=0.0)
    cg_iterations: int = option(10, "conjugate-gradient iterations", low=1)
    cg_damping: float = option(0.1, "damping added to the Fisher matrix", low=0.0)

    def memory(self, dims) -> list[tuple[str, int]]:
        """The rollout storage and the networks (refused if over the machine's memory)."""
        return onpolicy_memory(self, dims)


def check_memory(items, limit: int | None = None) -> None:
    """``items``: ``(what, bytes)`` pairs, each naming the option it comes from; ``ValueError`` if
    one of them, or all of them together, cannot fit in this machine's memory."""
    limit = memory_limit() if limit is None else limit
    items = list(items)
    for what, size in items:
        if size > limit:
            raise ValueError(f"{what} needs at least {format_bytes(size)} of memory; this machine has "
                             f"{format_bytes(limit)}: choose a smaller value")
    total = sum(size for _, size in items)
    if total > limit:
        big = sorted(items, key=lambda item: -item[1])[:3]
        raise ValueError(f"{'; '.join(what for what, _ in big)} together need at least {format_bytes(total)} of "
                         f"memory; this machine has {format_bytes(limit)}: choose smaller values")


def configure_torch(threads: int) -> None:
    """Set up torch for a training process: ``threads`` CPU threads (0: leave torch's default),
    and denormal floats flushed to zero (``torch.set_flush_denormal``). Values below 1.2e-38
    (attention weights far out in a softmax's tail, say) are computed several times slower than
    normal ones on x86 CPUs: a MAAC run on faulty ant slowed from 280 to 25 env steps/s as they
    appeared (measured: 1233 ms per update against 183 ms with them flushed)."""
    import torch

    torch.set_flush_denormal(True)
    if threads:
        torch.set_num_threads(threads)


def to_dict(*configs) -> dict:
    """The configs as one JSON-ready dict keyed by class name."""
    return {type(c).__name__: dataclasses.asdict(c) for c in configs}


def from_dict(config_cls, data: dict):
    """Rebuild ``config_cls`` from :func:`to_dict`'s entry, ignoring unknown keys."""
    names = {f.name for f in dataclasses.fields(config_cls)}
    return config_cls(**{k: v for k, v in data.items() if k in names})
