"""The robustness benchmark: ``python -m baselines robustness POLICY... --suite standard``.

Scores any policy of the faulty ant against a fixed, versioned fault suite
(:mod:`pz_faultyrobots.suite`): its deterministic return under each condition, on the same
episode seeds as its healthy return (episode ``i`` of every condition starts from the state seed
``seed + i``: common random numbers, so a condition's cost is not the luck of its starts). A
POLICY is

* a checkpoint ``.zip`` of any learner of the package (ours or SB3's, from a run directory), or
  ``pretrained:<name>`` — read as data, as :func:`baselines.policies.load_policy` reads it;
* a plain stable-baselines3 ``.zip`` saved with ``model.save`` after training on the package's
  SB3 adapter or SuperSuit (one shared policy; only its ``policy.pth`` is read, by weights; its
  layers are read off the weights; observations padded to the widest agent, with a one-hot
  agent id when the weights take one): needs the env options;
* ``module:function`` or ``path/to/file.py:function``: a Python callable from observations to
  actions, batched over copies — ``{agent: (copies, obs_size)}`` arrays in, ``{agent: (copies,
  act_size)}`` out, the PettingZoo parallel API's dicts with a leading axis — so that RLlib,
  TorchRL and BenchMARL policies can be scored (``examples/robustness_*.py``): needs the env options.

The env options (``--partition``, ``--preset``, ``--max-cycles``) name the task for the last two;
a checkpoint names its own. Results go to ``<out>/robustness.json``: per policy its healthy
return, every condition's returns and normalised return (mean return / healthy mean return, for a
policy whose healthy return is positive), the **robustness score** — the IQM over the ``test``
split of the normalised returns, with rliable's stratified-bootstrap 95% interval over the
policies of one learner (its training seeds) — and, with ``--worst-case``, the worst fault or
pair of faults within a severity budget (:func:`worst_case`). ``--condition "f1; f2"`` scores
given conditions instead of the suite: a worst case replays from its string with the same numbers.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import itertools
import json
import math
import os
import sys
import time

import numpy as np

from pz_faultyrobots.faults import MAX_FACTOR, MIN_FACTOR
from pz_faultyrobots.suite import LEGS, SEVERITIES, Condition, severity, suite

#: episodes per condition (each on its own state seed) and copies stepped in one batched env
DEFAULT_EPISODES = 10
MAX_COPIES = 128
#: the worst-case search: a pair's faults each at half the budget on the grid, then CMA-ES on
#: the worst grid pair's two severities (popsize, generations)
WORST_POPSIZE, WORST_GENERATIONS = 8, 6


class PolicyError(ValueError):
    """A POLICY the command cannot load (one line)."""


# -- policies ----------------------------------------------------------------------------------
@dataclasses.dataclass
class Scored:
    """A policy to score: its name, learner label, how it acts and the env it acts in."""

    name: str
    learner: str
    source: str
    env_cfg: object
    policy: object  # .predict(slot_obs, deterministic=True) on the BatchedVecEnv's slots


class CallablePolicy:
    """A callable ``{agent: (copies, obs)} -> {agent: (copies, act)}`` acting on slot rows."""

    def __init__(self, fn, agents, obs_sizes, act_sizes):
        self.fn, self.agents, self.obs_sizes, self.act_sizes = fn, list(agents), list(obs_sizes), list(act_sizes)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        n = len(self.agents)
        rows = np.asarray(observation).reshape(-1, n, np.shape(observation)[-1])
        obs = {a: rows[:, i, :size] for i, (a, size) in enumerate(zip(self.agents, self.obs_sizes))}
        acted = self.fn(obs)
        if not isinstance(acted, dict) or set(acted) != set(self.agents):
            raise PolicyError(f"the policy callable must return a dict of every agent's actions "
                              f"({', '.join(self.agents)}), got {type(acted).__name__}")
        out = np.zeros((len(rows), n, max(self.act_sizes)), dtype=np.float32)
        for i, (a, size) in enumerate(zip(self.agents, self.act_sizes)):
            action = np.asarray(acted[a], dtype=np.float32)
            if action.shape != (len(rows), size):
                raise PolicyError(f"the policy callable's action for {a} must have shape ({len(rows)}, {size}) "
                                  f"(copies, actuators), got {action.shape}")
            out[:, i, :size] = action
        return out.reshape(len(rows) * n, -1), None


class PaddedPolicy:
    """A plain SB3 policy trained on padded observations (SuperSuit's ``pad_observations``, an
    optional one-hot agent id): slot rows cut or padded to what its weights take."""

    def __init__(self, policy, n_agents: int, obs_size: int, indicator: bool, act_size: int):
        self.policy, self.n, self.obs_size, self.indicator, self.act_size = policy, n_agents, obs_size, indicator, act_size

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        rows = np.asarray(observation, dtype=np.float32)
        width = self.obs_size - (self.n if self.indicator else 0)
        body = np.zeros((len(rows), width), dtype=np.float32)
        k = min(width, rows.shape[1])
        body[:, :k] = rows[:, :k]
        if self.indicator:
            body = np.concatenate([body, np.tile(np.eye(self.n, dtype=np.float32), (len(rows) // self.n, 1))], axis=1)
        actions, _ = self.policy.predict(body, deterministic=True)
        return actions, None


def env_config(partition: str = "4x2", preset: str = "PAPER_R2", max_cycles: int | None = None, threads: int = 1):
    """The :class:`~baselines.common.config.EnvConfig` of the env options (for the policies that
    name no env: callables and plain SB3 files)."""
    import pz_faultyrobots
    from baselines.common.config import EnvConfig

    kwargs = {"partition": partition}
    if max_cycles is not None:
        kwargs["max_cycles"] = max_cycles
    cfg = EnvConfig(env_id="faulty_ant-v0", env_kwargs=kwargs, preset=preset, env_threads=threads)
    pz_faultyrobots.make(cfg.env_id, **cfg.make_kwargs()).close()  # a bad partition: one line naming the choices
    return cfg


def _callable(spec: str):
    target, _, attr = spec.rpartition(":")
    try:
        if target.endswith(".py"):
            if not os.path.isfile(target):
                raise PolicyError(f"policy {spec!r}: no file {target}")
            module_spec = importlib.util.spec_from_file_location(f"_robustness_policy_{abs(hash(target))}", target)
            module = importlib.util.module_from_spec(module_spec)
            module_spec.loader.exec_module(module)
        else:
            module = importlib.import_module(target)
    except ImportError as error:
        raise PolicyError(f"policy {spec!r}: cannot import {target} ({error})") from None
    fn = getattr(module, attr, None)
    if not callable(fn):
        raise PolicyError(f"policy {spec!r}: {target} has no callable {attr!r}")
    return fn


def _plain_sb3(path: str, env_cfg, device: str):
    """A SB3 ``model.save`` zip: only ``policy.pth``, by weights; layers read off the weights."""
    import io
    import zipfile

    import pz_faultyrobots
    from baselines.common.checkpoint import load_data

    with zipfile.ZipFile(path) as archive:
        if "policy.pth" not in archive.namelist():
            raise PolicyError(f"policy {path}: neither a checkpoint of the package nor an SB3 model (no policy.pth)")
        state = load_data(io.BytesIO(archive.read("policy.pth")), f"{path}'s policy.pth", map_location="cpu")
    layers = sorted(((int(k.split(".")[2]), v.shape) for k, v in state.items()
                     if k.startswith("mlp_extractor.policy_net.") and k.endswith(".weight")))
    values = sorted(((int(k.split(".")[2]), v.shape) for k, v in state.items()
                     if k.startswith("mlp_extractor.value_net.") and k.endswith(".weight")))
    if not layers or "action_net.weight" not in state:
        raise PolicyError(f"policy {path}: its policy.pth is not an SB3 MLP actor-critic (no mlp_extractor / action_net)")
    obs_size = layers[0][1][1]
    env = pz_faultyrobots.make(env_cfg.env_id, **env_cfg.make_kwargs())
    agents = env.possible_agents
    widest = max(env.observation_space(a).shape[0] for a in agents)
    act_sizes = [env.action_space(a).shape[0] for a in agents]
    env.close()
    if obs_size not in (widest, widest + len(agents)) or state["action_net.weight"].shape[0] != max(act_sizes):
        raise PolicyError(f"policy {path} takes {obs_size} observations and gives {state['action_net.weight'].shape[0]} "
                          f"actions; this env's agents see {widest} (padded; {widest + len(agents)} with an agent id) "
                          f"and act with {max(act_sizes)}: give the env options it was trained on")
    import gymnasium
    from stable_baselines3.common.policies import ActorCriticPolicy

    net_arch = {"pi": [shape[0] for _, shape in layers], "vf": [shape[0] for _, shape in values]}
    policy = ActorCriticPolicy(gymnasium.spaces.Box(-np.inf, np.inf, (obs_size,), np.float32),
                               gymnasium.spaces.Box(-1.0, 1.0, (max(act_sizes),), np.float32), lambda _: 0.0,
                               net_arch=net_arch)
    try:
        policy.load_state_dict(state)
    except (RuntimeError, KeyError) as error:
        raise PolicyError(f"policy {path}: its policy.pth does not fit an SB3 MLP of {net_arch} "
                          f"({str(error).splitlines()[0][:160]})") from None
    policy.set_training_mode(False)
    return PaddedPolicy(policy.to(device), len(agents), obs_size, obs_size == widest + len(agents), max(act_sizes))


def _is_plain_sb3(path: str) -> bool:
    """A zip with SB3's ``policy.pth`` and ``data`` and none of the package's checkpoint record."""
    import zipfile

    try:
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
    except (zipfile.BadZipFile, OSError):
        return False
    return {"policy.pth", "data"} <= names and not any(n.startswith("pz_faultyrobots/") for n in names)


def _callable_policy(fn, env_cfg) -> CallablePolicy:
    """``fn`` acting on the slots of ``env_cfg``'s env (its agents' observation and action sizes)."""
    import pz_faultyrobots

    env = pz_faultyrobots.make(env_cfg.env_id, **env_cfg.make_kwargs())
    agents = env.possible_agents
    policy = CallablePolicy(fn, agents, [env.observation_space(a).shape[0] for a in agents],
                            [env.action_space(a).shape[0] for a in agents])
    env.close()
    return policy


def load(spec: str, env_cfg=None, threads: int = 1, device: str = "cpu") -> Scored:
    """The policy ``spec`` names (module docstring), and the env it acts in: a checkpoint's own,
    else ``env_cfg`` (the env options). Raises :class:`PolicyError` in one line."""
    import pz_faultyrobots
    from baselines.common.checkpoint import CheckpointError

    if callable(spec):  # a Python callable handed to run() directly (the examples)
        if env_cfg is None:
            raise PolicyError("a policy callable names no env: give env_cfg (robustness.env_config)")
        name = getattr(spec, "__name__", type(spec).__name__)
        return Scored(name, name, f"{name} (a Python callable)", env_cfg, _callable_policy(spec, env_cfg))
    if spec.startswith("pretrained:") or (spec.endswith(".zip") and ":" not in spec):
        from baselines.common.config import EnvConfig, from_dict
        from baselines.policies import load_policy

        if not spec.startswith("pretrained:"):
            if not os.path.isfile(spec):
                raise PolicyError(f"policy {spec!r}: no such file")
            if _is_plain_sb3(spec):
                if env_cfg is None:
                    raise PolicyError(f"policy {spec} is a plain SB3 model, which names no env: give --partition/"
                                      "--preset (and --max-cycles) of the env it was trained on")
                return Scored(os.path.basename(spec), "sb3 (plain)", spec, env_cfg, _plain_sb3(spec, env_cfg, device))
        try:
            policy, meta = load_policy(spec)
        except CheckpointError as error:
            raise PolicyError(f"policy {spec!r}: {error}") from None
        cfg = from_dict(EnvConfig, meta["configs"]["EnvConfig"])
        if cfg.env_id != "faulty_ant-v0":
            raise PolicyError(f"policy {spec!r} acts in {cfg.env_id}; the robustness suites are the faulty ant's")
        if meta.get("agents") and len(meta["agents"]) < len(pz_faultyrobots.make(cfg.env_id, **cfg.make_kwargs()).possible_agents):
            raise PolicyError(f"policy {spec!r} controls only some of its env's agents")
        cfg = dataclasses.replace(cfg, faults=[], batched=True, env_threads=threads, processes=False)
        name = spec if spec.startswith("pretrained:") else os.path.relpath(spec)
        return Scored(name, meta["algo"], spec, cfg, policy)
    if ":" in spec:
        if env_cfg is None:
            raise PolicyError(f"policy {spec} is a callable, which names no env: give --partition/--preset")
        return Scored(spec, spec.rpartition(":")[2], spec, env_cfg, _callable_policy(_callable(spec), env_cfg))
    raise PolicyError(f"policy {spec!r}: give a checkpoint .zip, pretrained:<name>, an SB3 .zip, or "
                      "module:function / file.py:function")


def tensordict_policy(policy, group_map: dict, name: str = "tensordict_policy", obs_key: str = "observation",
                      action_key: str = "action"):
    """A TorchRL or BenchMARL policy (a ``TensorDictModule`` reading ``(group, obs_key)`` and
    writing ``(group, action_key)``, as ``PettingZooWrapper`` lays out groups) as a robustness
    callable: the copies are its batch, each group's agents stacked in ``group_map``'s order, and
    it acts in TorchRL's deterministic exploration mode."""
    import torch
    from tensordict import TensorDict
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    def act(observations: dict) -> dict:
        copies = len(next(iter(observations.values())))
        data = TensorDict({group: TensorDict({obs_key: torch.as_tensor(
            np.stack([observations[a] for a in agents], axis=1), dtype=torch.float32)}, batch_size=[copies, len(agents)])
            for group, agents in group_map.items()}, batch_size=[copies])
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            out = policy(data)
        return {a: out[group, action_key][:, i].numpy() for group, agents in group_map.items()
                for i, a in enumerate(agents)}

    act.__name__ = name
    return act


# -- playing -----------------------------------------------------------------------------------
def play(scored: Scored, conditions, episodes: int, seed: int, max_copies: int = MAX_COPIES) -> list[list[float]]:
    """Each condition's ``episodes`` deterministic returns (a condition: a list of fault strings;
    ``[]`` healthy). Episode ``i`` of every condition starts from state seed ``seed + i``; the
    copies of many conditions step together in one batched env (``max_copies`` at a time)."""
    import contextlib

    import pz_faultyrobots
    from pz_faultyrobots.wrappers.sb3 import BatchedVecEnv

    cfg = scored.env_cfg
    kwargs = {k: v for k, v in cfg.make_kwargs().items() if k != "faults"}
    rows = [(j, i) for j in range(len(conditions)) for i in range(episodes)]
    returns = [[0.0] * episodes for _ in conditions]
    policy = scored.policy
    for start in range(0, len(rows), max_copies):
        chunk = rows[start:start + max_copies]
        batched = pz_faultyrobots.make_batched(cfg.env_id, num_envs=len(chunk), threads=cfg.env_threads, **kwargs)
        venv = BatchedVecEnv(batched, agent_indicator=cfg.agent_indicator)
        n = venv.n_agents
        for j in sorted({j for j, _ in chunk}):
            copies = [c for c, (jj, _) in enumerate(chunk) if jj == j]
            batched.set_faults(list(conditions[j]), copies=copies)
        venv._seeds = [seed + i for _, i in chunk for _ in range(n)]
        obs = venv.reset()
        total = np.zeros(len(chunk))
        live = np.ones(len(chunk), dtype=bool)
        context = policy.evaluation(seed) if hasattr(policy, "evaluation") else contextlib.nullcontext()
        with context:
            while live.any():
                actions, _ = policy.predict(obs, deterministic=True)
                obs, rewards, dones, _ = venv.step(actions)
                total += np.where(live, np.asarray(rewards).reshape(len(chunk), n).mean(axis=1), 0.0)
                live &= ~np.asarray(dones).reshape(len(chunk), n).all(axis=1)
        venv.close()
        for (j, i), value in zip(chunk, total.tolist()):
            returns[j][i] = value
    return returns


def normalised(mean: float, healthy: float) -> float | None:
    """``mean / healthy`` for a positive healthy return (else ``None``: no scale to read it on)."""
    return mean / healthy if healthy > 0 else None


def iqm(values) -> float:
    """The interquartile mean (rliable's: the mean of the middle 50%, scipy's trimmed mean)."""
    from scipy.stats import trim_mean

    return float(trim_mean(np.asarray(values, dtype=float).reshape(-1), 0.25))


# -- the worst case ----------------------------------------------------------------------------
def magnitude_at(kind: str, s: float):
    """The magnitude of ``kind`` whose severity score is ``s`` (the inverse of :func:`severity`)."""
    severe = SEVERITIES[kind][-1]
    s = min(1.0, max(0.0, s))
    if kind == "weak":
        return 1.0 - s * (1.0 - severe)
    if kind == "delay":
        return max(1, int(math.floor(s * severe + 1e-9)))
    if kind in ("noisy", "sensor_noise"):
        return max(1e-3, s * severe)
    return float(min(MAX_FACTOR, max(MIN_FACTOR, math.exp(s * math.log(severe)))))


def _fault(kind: str, leg: str, s: float) -> str:
    """The fault string of ``kind`` on ``leg`` at severity at most ``s``: the magnitude rounded to
    4 decimals toward the milder side, so that a budget is never overspent by rounding."""
    from pz_faultyrobots.faults import Fault

    m = magnitude_at(kind, s)
    if isinstance(m, float):
        milder_up = kind in ("weak", "friction")  # a larger gain or friction is milder
        m = (math.ceil if milder_up else math.floor)(m * 1e4) / 1e4
        m = min(MAX_FACTOR, max(MIN_FACTOR, m)) if kind in ("mass", "friction", "damping") else m
    return str(Fault(leg, kind, m))


def worst_case(scored: Scored, budget: float, healthy_mean: float, episodes: int, seed: int,
               singles: dict | None = None, generations: int = WORST_GENERATIONS, popsize: int = WORST_POPSIZE,
               log=print) -> dict:
    """The fault or pair of faults of severity score at most ``budget`` that costs the most
    return: a grid — every single fault of the suite within the budget (``singles``: their mean
    returns, already played) and every pair of kinds with a magnitude on two legs, each at half
    the budget — then CMA-ES (the ``cma`` package) on the worst grid pair's two severities
    (their sum held within the budget). Returns the worst found, its cost and how it was found."""
    candidates = []  # (mean return, faults, how)
    for name, mean in (singles or {}).items():
        faults = name.split("; ")
        if sum(severity_of(f) for f in faults) <= budget + 1e-9:
            candidates.append((mean, faults, "grid (suite)"))
    kinds = list(SEVERITIES)
    pairs = []
    for a, b in itertools.combinations(LEGS, 2):
        for ka, kb in itertools.product(kinds, repeat=2):
            if ka > kb:
                continue  # unordered kind pairs; both leg orders below
            pairs.append((_fault(ka, a, budget / 2), _fault(kb, b, budget / 2)))
            if ka != kb:
                pairs.append((_fault(kb, a, budget / 2), _fault(ka, b, budget / 2)))
    log(f"worst case: {len(candidates)} single faults from the suite, {len(pairs)} pairs on the grid "
        f"(budget {budget:g}, {episodes} episodes each)")
    means = [float(np.mean(r)) for r in play(scored, pairs, episodes, seed)]
    grid_pairs = sorted(zip(means, pairs))
    candidates += [(m, list(p), "grid (pairs)") for m, p in grid_pairs]
    evaluations = len(pairs)
    best_pair = grid_pairs[0][1] if grid_pairs else None
    if best_pair is not None and generations > 0:
        import cma

        kinds_legs = [(f.split("(")[0], f.split("(")[1].split(",")[0]) for f in best_pair]

        def faults_of(x):
            s = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
            if s.sum() > budget:
                s = s * (budget / s.sum())
            return [_fault(k, leg, float(v)) for (k, leg), v in zip(kinds_legs, s)]

        es = cma.CMAEvolutionStrategy([budget / 2, budget / 2], budget / 4,
                                      {"bounds": [0.0, 1.0], "popsize": popsize, "seed": seed + 1, "verbose": -9})
        for _ in range(generations):
            xs = es.ask()
            tried = [faults_of(x) for x in xs]
            values = [float(np.mean(r)) for r in play(scored, tried, episodes, seed)]
            evaluations += len(tried)
            es.tell(xs, values)  # CMA-ES minimises: the lowest return is the worst case
            candidates += [(v, f, "cma-es") for v, f in zip(values, tried)]
    mean, faults, how = min(candidates, key=lambda c: c[0])
    returns = play(scored, [faults], episodes, seed)[0]  # replayed: the number a --condition run gives
    mean = float(np.mean(returns))
    return {"faults": faults, "name": "; ".join(faults), "severity": round(sum(severity_of(f) for f in faults), 6),
            "budget": budget, "mean_return": mean, "returns": returns, "cost": healthy_mean - mean,
            "normalised": normalised(mean, healthy_mean), "found_by": how, "evaluations": evaluations,
            "episodes": episodes}


def severity_of(text: str) -> float:
    from pz_faultyrobots.faults import Fault

    return severity(Fault.parse(text))


# -- the command -------------------------------------------------------------------------------
def score_policy(scored: Scored, conditions: list[Condition], episodes: int, seed: int, worst_budget: float | None,
                 worst_episodes: int, log=print) -> dict:
    """One policy's record of ``robustness.json``."""
    started = time.perf_counter()
    played = play(scored, [()] + [c.faults for c in conditions], episodes, seed)
    healthy = played[0]
    healthy_mean = float(np.mean(healthy))
    rows = []
    for c, returns in zip(conditions, played[1:]):
        mean = float(np.mean(returns))
        rows.append({**c.to_dict(), "returns": returns, "mean_return": mean,
                     "normalised": normalised(mean, healthy_mean)})
    test = [r["normalised"] for r in rows if r["split"] == "test" and r["normalised"] is not None]
    record = {"policy": scored.name, "learner": scored.learner, "source": scored.source,
              "env": {"env_id": scored.env_cfg.env_id, **{k: v for k, v in scored.env_cfg.make_kwargs().items()
                                                          if k in ("partition", "max_cycles")},
                      "preset": scored.env_cfg.preset},
              "healthy": {"returns": healthy, "mean_return": healthy_mean}, "conditions": rows,
              "score": iqm(test) if test else None, "score_split": "test", "score_conditions": len(test)}
    if worst_budget is not None:
        singles = {r["name"]: r["mean_return"] for r in rows if len(r["faults"]) == 1}
        record["worst_case"] = worst_case(scored, worst_budget, healthy_mean, worst_episodes, seed, singles, log=log)
    record["seconds"] = round(time.perf_counter() - started, 1)
    return record


def learners(records: list[dict], reps: int = 2000, seed: int = 0) -> dict:
    """Per learner label: its policies' robustness scores and the IQM over (policies × test
    conditions) with rliable's stratified-bootstrap 95% interval over the policies."""
    out = {}
    for label in dict.fromkeys(r["learner"] for r in records):
        mine = [r for r in records if r["learner"] == label and r["score"] is not None]
        if not mine:
            continue
        names = [c["name"] for c in mine[0]["conditions"] if c["split"] == "test"]
        matrix = np.array([[{c["name"]: c["normalised"] for c in r["conditions"]}.get(n) for n in names]
                           for r in mine], dtype=float)
        entry = {"policies": [r["policy"] for r in mine], "iqm": iqm(matrix[~np.isnan(matrix)]), "low": None, "high": None}
        if len(mine) > 1 and not np.isnan(matrix).any() and importlib.util.find_spec("rliable") is not None:
            from rliable import library as rly
            from rliable import metrics

            np.random.seed(seed)  # rliable draws from NumPy's global stream
            points, intervals = rly.get_interval_estimates({label: matrix}, lambda x: np.array([metrics.aggregate_iqm(x)]),
                                                           reps=reps)
            entry["iqm"], (entry["low"], entry["high"]) = float(points[label][0]), map(float, intervals[label][:, 0])
        out[label] = entry
    return out


def versions() -> dict:
    import importlib.metadata as metadata

    out = {"python": sys.version.split()[0]}
    for package in ("pz_faultyrobots", "mujoco", "numpy", "torch", "stable-baselines3", "cma", "rliable"):
        try:
            out[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            pass
    return out


def run(specs, suite_name="standard", version=None, split="all", conditions_text=None, episodes=DEFAULT_EPISODES,
        seed=0, env_cfg=None, threads=1, worst_budget=None, worst_episodes=5, out="robustness", log=print,
        labels=None, names=None) -> dict:
    """Score every policy of ``specs`` and write ``<out>/robustness.json`` (module docstring).
    ``labels``: each policy's learner label (default: its algorithm), what the leaderboard groups;
    ``names``: each policy's name (default: as given)."""
    from pz_faultyrobots.suite import LATEST

    loaded = [load(s, env_cfg, threads) for s in specs]  # every policy checked before any plays
    for scored, label in zip(loaded, labels or []):
        scored.learner = label
    for scored, name in zip(loaded, names or []):
        scored.name = name
    if conditions_text:
        from pz_faultyrobots.faults import parse_faults

        conditions = []
        for text in conditions_text:
            faults = tuple(str(f) for f in parse_faults([t.strip() for t in text.split(";") if t.strip()]))
            conditions.append(Condition(faults, "+".join(f.split("(")[0] for f in faults), (), 0, "given"))
        suite_info = {"name": None, "version": None, "split": "given"}
    else:
        conditions = list(suite(suite_name, version, split))
        suite_info = {"name": suite_name, "version": version or LATEST[suite_name], "split": split}
    records = []
    for scored in loaded:
        log(f"{scored.name}: {len(conditions)} conditions + healthy, {episodes} episodes each")
        record = score_policy(scored, conditions, episodes, seed, worst_budget, worst_episodes, log=log)
        shown = "n/a" if record["score"] is None else f"{record['score']:.3f}"
        log(f"{scored.name}: healthy {record['healthy']['mean_return']:.1f}, robustness score {shown} "
            f"({record['score_conditions']} test conditions), {record['seconds']} s")
        records.append(record)
    result = {"benchmark": "robustness", "suite": suite_info, "episodes": episodes, "seed": seed,
              "date": time.strftime("%Y-%m-%d"), "versions": versions(), "policies": records,
              "learners": learners(records)}
    os.makedirs(out, exist_ok=True)
    path = os.path.join(out, "robustness.json")
    with open(path + ".tmp", "w") as f:
        json.dump(result, f, indent=1)
    os.replace(path + ".tmp", path)
    log(f"wrote {path}")
    return result
