"""Self-play training throughput: SB3 PPO on soccer twos, with and without opponents.

Five contenders, each an SB3 ``PPO("MlpPolicy")`` (n_steps 256, batch 256, n_epochs 10, the
rest SB3's defaults) on ``soccer_twos-v0`` (``obs_type="vector"``), its copies in this process
(``processes=False``), ``VecMonitor``-wrapped as in training, one torch thread:

* ``every agent a slot``: all 4 agents of each of ``--copies`` (4) copies are slots (16 slots);
  the reference.
* ``self-play, batched``: the blue agents are slots and purple is played by the opponent pool
  (:mod:`baselines.common.selfplay`) through ``PettingZooVecEnv(opponents=...,
  opponent_policy=opponent_policy(pool))``: one forward per step for all opponents of all copies.
  Twice the copies, so it is the same training as the reference: 16 learner slots, the same
  rollout of 16 x 256 samples, the same updates; only half of the simulated agents learn.
* ``self-play, per agent``: the same through ``others={agent: OpponentPlayer(pool)}``: one
  ``policy.predict`` per opponent and copy per step (the path before the batched one).

Two diagnostics (not targets) say where the time goes:

* ``self-play, random opponents``: the batched path with an opponent policy that costs almost
  nothing (uniform random actions from numpy, so the players move and collide as under a policy):
  the ceiling of any opponent inference.
* ``self-play, batched, 4 copies``: as many copies as the reference, so half its learner slots:
  a smaller rollout (8 x 256) per update, and twice the physics and rollout forwards per learner
  sample. Its ratio to the reference is bounded by how much of a slot step PPO's update takes
  (the same in both): a free opponent would not bring it to 0.8x on this machine.

The self-play contenders run ``SelfPlayCallback`` with the default settings (snapshots and
opponent draws). Rates are the learner's slot steps per second of ``model.learn`` (rollouts and
updates; SB3's ``num_timesteps``); ``agent steps/s`` also counts the opponents' steps, i.e. all
agents simulated. Every round times each contender once, back to back, for the same number of
slot steps; a ratio is the median over rounds of the two rates measured in the same round (the
machine's speed drifts between rounds). Target (issue 9): self-play (batched) >= 0.8x every agent
a slot, for the same training (as many learner slots).

Usage: ``python benchmarks/selfplay_throughput.py [--slot-steps 8192] [--rounds 5]``; writes
``benchmarks/results/selfplay_throughput.json`` (through ``results.write_result``), which
``render_results.py`` renders into the README and ``docs/results.md``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import numpy as np
import stable_baselines3
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecMonitor

import pz_faultyrobots
from baselines.common.selfplay import (
    OpponentPlayer,
    OpponentPool,
    SelfPlayCallback,
    SelfPlayConfig,
    opponent_policy,
    split_teams,
)
from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv
from results import RESULTS_DIR, paired_ratio, write_result

PPO_KWARGS = {"n_steps": 256, "batch_size": 256, "n_epochs": 10, "device": "cpu", "seed": 0}
REFERENCE, BATCHED, PER_AGENT = "every agent a slot", "self-play, batched", "self-play, per agent"
RANDOM, BATCHED_NARROW = "self-play, random opponents", "self-play, batched, 4 copies"
#: contender -> (how purple plays, copies relative to --copies)
CONTENDERS = {REFERENCE: ("slots", 1), BATCHED: ("batched", 2), PER_AGENT: ("per agent", 2),
              RANDOM: ("random", 2), BATCHED_NARROW: ("batched", 1)}


def make_soccer():
    return pz_faultyrobots.make("soccer_twos-v0", obs_type="vector")


class RandomOpponents:
    """Uniform random soccer actions for every opponent row: an almost free opponent policy."""

    def __init__(self, seed: int = 0):
        self.rng = np.random.default_rng(seed)

    def __call__(self, observations: np.ndarray) -> np.ndarray:
        return self.rng.integers(0, 3, (len(observations), 3))


def contender(purple: str, copies: int):
    """``(learn(slot_steps), learner slots)`` of one contender, warmed up."""
    learners, opponents = split_teams(make_soccer().possible_agents)
    pool = OpponentPool(SelfPlayConfig(self_play=True), seed=0)
    envs = [make_soccer] * copies
    if purple == "slots":
        venv = PettingZooVecEnv(envs)
    elif purple == "per agent":
        venv = PettingZooVecEnv(envs, agents=learners, others={a: OpponentPlayer(pool) for a in opponents})
    else:
        policy = opponent_policy(pool) if purple == "batched" else RandomOpponents()
        venv = PettingZooVecEnv(envs, agents=learners, opponents=opponents, opponent_policy=policy)
    model = PPO("MlpPolicy", VecMonitor(venv), **PPO_KWARGS)
    callback = None
    if purple != "slots":
        pool.attach(model)
        callback = SelfPlayCallback(pool)

    def learn(slot_steps: int) -> int:
        """Train for ``slot_steps`` more learner slot steps (whole rollouts); the steps taken."""
        before = model.num_timesteps
        model.learn(slot_steps, callback=callback, reset_num_timesteps=False)
        return model.num_timesteps - before

    learn(PPO_KWARGS["n_steps"] * venv.num_envs)  # warm-up: one rollout and update
    return learn, venv.num_envs


def main(argv=None):
    parser = argparse.ArgumentParser(description="Self-play PPO throughput on soccer twos.")
    parser.add_argument("--slot-steps", type=int, default=8192,
                        help="learner slot steps per round and contender (a multiple of 256 x 4 x --copies)")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--copies", type=int, default=4)
    parser.add_argument("--results-dir", default=RESULTS_DIR,
                        help="where selfplay_throughput.json goes ('' to skip writing it)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    load_before = os.getloadavg()
    contenders, slots = {}, {}
    for kind, (purple, factor) in CONTENDERS.items():
        contenders[kind], slots[kind] = contender(purple, factor * args.copies)
    rounds = []  # per round, every contender's slot-steps/s
    for _ in range(args.rounds):
        rates = {}
        for kind, learn in contenders.items():
            start = time.perf_counter()
            steps = learn(args.slot_steps)
            rates[kind] = steps / (time.perf_counter() - start)
        rounds.append(rates)
        print("  round:", ", ".join(f"{k} {v:.0f}" for k, v in rates.items()), flush=True)

    def paired(name, reference):
        return float(np.median([r[name] / r[reference] for r in rounds]))

    median = {k: float(np.median([r[k] for r in rounds])) for k in contenders}
    best = {k: float(max(r[k] for r in rounds)) for k in contenders}
    agents_per_slot = {k: 1.0 if CONTENDERS[k][0] == "slots" else 2.0 for k in contenders}
    print()
    print(f"{'contender':<30} {'slots':>5} {'slot steps/s':>13} {'slot steps/s':>13} {'agent steps/s':>14}"
          f" {'x every slot':>13}")
    print(f"{'':<30} {'':>5} {'(median)':>13} {'(best)':>13} {'(median)':>14} {'(median)':>13}")
    for kind in contenders:
        print(f"{kind:<30} {slots[kind]:5d} {median[kind]:13.0f} {best[kind]:13.0f}"
              f" {median[kind] * agents_per_slot[kind]:14.0f} {paired(kind, REFERENCE):12.2f}x")
    ratios = {
        "batched / every agent a slot": paired(BATCHED, REFERENCE),
        "batched / per agent": paired(BATCHED, PER_AGENT),
        "per agent / every agent a slot": paired(PER_AGENT, REFERENCE),
        "batched / random opponents": paired(BATCHED, RANDOM),
        "random opponents / every agent a slot": paired(RANDOM, REFERENCE),
        "batched 4 copies / every agent a slot": paired(BATCHED_NARROW, REFERENCE),
    }
    print()
    for name, value in ratios.items():
        print(f"{name:<38} = {value:.2f}x")
    print(f"(target: batched / every agent a slot >= 0.8x; median over {args.rounds} rounds of same-round ratios)")
    if args.results_dir:
        pairs = {
            "batched / every agent a slot": (BATCHED, REFERENCE),
            "batched / per agent": (BATCHED, PER_AGENT),
            "per agent / every agent a slot": (PER_AGENT, REFERENCE),
            "batched / random opponents": (BATCHED, RANDOM),
            "random opponents / every agent a slot": (RANDOM, REFERENCE),
            "batched 4 copies / every agent a slot": (BATCHED_NARROW, REFERENCE),
        }
        path = write_result("selfplay_throughput", {
            "settings": {
                "env": "soccer_twos-v0", "obs_type": "vector", "copies": args.copies,
                "processes": False, "torch_threads": 1, "algo": "PPO", "policy": "MlpPolicy",
                "ppo": {k: v for k, v in PPO_KWARGS.items() if k != "device"}, "monitor": "VecMonitor",
                "selfplay": dataclasses.asdict(SelfPlayConfig(self_play=True)),
                "slot_steps_per_round": args.slot_steps, "rounds": args.rounds,
            },
            "versions": {"torch": torch.__version__, "stable_baselines3": stable_baselines3.__version__},
            "load_average_1min_before_after": [load_before[0], os.getloadavg()[0]],
            "unit": "learner slot steps/s",
            "reference": REFERENCE, "ours": BATCHED,
            "contenders": {k: {"purple": p, "copies": f * args.copies, "learner_slots": slots[k],
                               "agents_per_slot": agents_per_slot[k], "median": median[k], "best": best[k],
                               "x_reference": paired_ratio(rounds, k, REFERENCE)}
                           for k, (p, f) in CONTENDERS.items()},
            "ratios": {name: paired_ratio(rounds, a, b) for name, (a, b) in pairs.items()},
            "targets": {"batched / every agent a slot": 0.8},
            "rounds": rounds,
        }, results_dir=args.results_dir)
        print(f"wrote {path}")
    return ratios


if __name__ == "__main__":
    main()
