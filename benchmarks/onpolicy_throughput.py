"""Training throughput of MAPPO, HAPPO and HATRPO beside SB3 PPO (one shared policy), in one process.

Every contender trains on faulty ant 4x2 ``PAPER_R2`` with the same 4 env copies (our adapter,
``PettingZooVecEnv``; the on-policy learners with ``state=True`` for their critic), for
``--steps`` env steps (all copies together) per round, updates included; a rate is env steps/s
of that training, the median over ``--rounds`` rounds that time every contender back to back,
and a ratio the median of the ratios within a round.

Each contender at its own defaults: the on-policy learners at HARL's MaMuJoCo configs (rollouts
of 200 steps of each copy, 5 epochs of one minibatch per agent and for the critic, networks
128-128-128 with LayerNorm; MAPPO with one actor per agent, HATRPO one trust-region step per
agent); SB3 PPO as the learning benchmark runs it (``n_steps`` 256 per slot, minibatches of
512, 10 epochs, 64-64). Targets (issue 12): HAPPO ≥ 0.6× and MAPPO ≥ 0.8× SB3 PPO's env steps/s.

Writes ``benchmarks/results/onpolicy_throughput.json`` (through ``results.write_result``), which
``render_results.py`` renders into the README and ``docs/results.md``.

Usage: ``python benchmarks/onpolicy_throughput.py [--steps 16000] [--rounds 3]``
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import numpy as np
import torch

import pz_faultyrobots
from baselines import happo, hatrpo, mappo
from baselines.common.loop import run_learner
from pz_faultyrobots.faulty_ant_v0 import PAPER_R2
from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv
from results import paired_ratio, write_result

PPO = "SB3 PPO shared"
LEARNERS = {"mappo": (mappo, mappo.MAPPOConfig), "happo": (happo, happo.HAPPOConfig),
            "hatrpo": (hatrpo, hatrpo.HATRPOConfig)}
PPO_KWARGS = {"n_steps": 256, "batch_size": 512, "n_epochs": 10}  # as benchmarks/learning.py


def env_fns(copies: int):
    return [lambda: pz_faultyrobots.make("faulty_ant-v0", partition="4x2", **PAPER_R2)] * copies


def ours(name: str, copies: int, seed: int = 0):
    module, config_cls = LEARNERS[name]
    venv = PettingZooVecEnv(env_fns(copies), state=True)
    learner = module.make_learner(config_cls(), venv, seed=seed)

    def run(steps: int) -> float:
        start = time.perf_counter()
        run_learner(learner, venv, steps // copies, seed)
        return steps / (time.perf_counter() - start)

    return run, venv


def sb3_ppo(copies: int, seed: int = 0):
    from stable_baselines3 import PPO as SB3PPO
    from stable_baselines3.common.vec_env import VecMonitor

    venv = VecMonitor(PettingZooVecEnv(env_fns(copies)))
    model = SB3PPO("MlpPolicy", venv, seed=seed, device="cpu", **PPO_KWARGS)
    agents = venv.unwrapped.n_agents

    def run(steps: int) -> float:
        start = time.perf_counter()
        model.learn(steps * agents, reset_num_timesteps=False)  # SB3 counts slot steps
        return steps / (time.perf_counter() - start)

    return run, venv


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=16_000, help="env steps (all copies) per contender and round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--copies", type=int, default=4)
    parser.add_argument("--warmup", type=int, default=2048, help="env steps of each contender before timing")
    parser.add_argument("--results-dir", default=None, help="where onpolicy_throughput.json goes ('' to skip writing it)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    load_before = os.getloadavg()[0]
    contenders = {PPO: sb3_ppo(args.copies)}
    contenders.update({name: ours(name, args.copies) for name in LEARNERS})
    try:
        for run, _ in contenders.values():  # warm-up: a rollout and an update of each
            run(args.warmup)
        rounds = []
        for _ in range(args.rounds):
            rounds.append({name: run(args.steps) for name, (run, _) in contenders.items()})
            print("  round (env steps/s):", ", ".join(f"{k} {v:.0f}" for k, v in rounds[-1].items()), flush=True)
    finally:
        for _, venv in contenders.values():
            venv.close()
    rates = {name: float(np.median([r[name] for r in rounds])) for name in contenders}
    ratios = {name: paired_ratio(rounds, name, PPO) for name in LEARNERS}
    for name, rate in rates.items():
        print(f"{name:<16} {rate:8.0f} env steps/s")
    for name, ratio in ratios.items():
        print(f"{name} / {PPO} = {ratio['median']:.2f}x ({ratio['min']:.2f}-{ratio['max']:.2f})")
    print("(targets: happo >= 0.6x, mappo >= 0.8x)")
    if args.results_dir != "":
        kwargs = {} if args.results_dir is None else {"results_dir": args.results_dir}
        path = write_result("onpolicy_throughput", {
            "settings": {"env": "faulty_ant-v0", "partition": "4x2", "preset": "PAPER_R2", "copies": args.copies,
                         "steps": args.steps, "rounds": args.rounds, "torch_threads": 1, "ppo": PPO_KWARGS,
                         "configs": {name: dataclasses.asdict(cls()) for name, (_, cls) in LEARNERS.items()},
                         "versions": {"torch": torch.__version__}},
            "load_average_1min_before_after": [load_before, os.getloadavg()[0]],
            "rates": rates, "ratios": ratios, "rounds": rounds, "reference": PPO,
            "targets": {"happo": 0.6, "mappo": 0.8},
        }, **kwargs)
        print(f"wrote {path}")
    return ratios


if __name__ == "__main__":
    main()
