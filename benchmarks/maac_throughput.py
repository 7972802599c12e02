"""Per-update cost of MAAC beside MADDPG, and how MAAC's grows with the number of agents.

Contenders, each from a replay buffer filled with ``--fill`` env steps of random actions on faulty
ant (4 env copies), at the same batch (``--batch``, 1024: MAAC's default) and width (``--width``,
128: MAAC's official width; MADDPG's actors and critics get two hidden layers of it, MAAC's actors
two and its critic encoders, attention (4 heads) and heads that width):

* ``maac 2x4``, ``maac 4x2``, ``maac 8x1``: MAAC (continuous), 2, 4 and 8 agents;
* ``maddpg 4x2``: MADDPG with critics on the global state (its default on this env).

A round times every contender for ``--updates`` updates, back to back; a cost is the median over
``--rounds`` rounds, a ratio the median of the two costs measured in the same round. Targets
(issue 11): MAAC 4x2 ≤ 1.5× MADDPG 4x2, and MAAC 8x1 ≤ 3× MAAC 2x4 (the attention's logits
grow with n², its encoders and heads with n).

Beside the times, the arithmetic: the floating-point operations of one update of each contender,
counted by ``torch.utils.flop_counter.FlopCounterMode`` (matrix products, forward and backward),
so that a cost ratio can be read against the work ratio: a MAAC update has to evaluate its whole
critic three times (target, loss, the policy step's values), the policy step's baseline once
more per sample of the agent's own action, and every agent's critic reads every agent.

Writes ``benchmarks/results/maac_throughput.json`` (through ``results.write_result``), which
``render_results.py`` renders into the README and ``docs/results.md``.

Usage: ``python benchmarks/maac_throughput.py [--updates 30] [--rounds 5] [--batch 1024] [--width 128]``
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import numpy as np
import torch

import pz_faultyrobots
from baselines import maac, maddpg
from results import paired_ratio, write_result

CONTENDERS = {"maac 2x4": ("maac", "2x4"), "maac 4x2": ("maac", "4x2"), "maac 8x1": ("maac", "8x1"),
              "maddpg 4x2": ("maddpg", "4x2")}


def prepared(algo: str, partition: str, args):
    """A learner with a buffer of ``args.fill`` random joint transitions (no env stepping timed)."""
    from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv

    width = f"{args.width},{args.width}"
    if algo == "maac":
        module = maac
        config = maac.MAACConfig(batch_size=args.batch, hidden=width, critic_hidden=args.width, buffer_size=args.fill)
    else:
        module = maddpg
        config = maddpg.MADDPGConfig(batch_size=args.batch, hidden=width, critic_input="state", buffer_size=args.fill)
    env_fn = lambda: pz_faultyrobots.make("faulty_ant-v0", partition=partition)  # noqa: E731
    venv = PettingZooVecEnv([env_fn] * 4, state=module.venv_state(config))
    learner = module.make_learner(config, venv, seed=0)
    rng = np.random.default_rng(0)
    n, obs_dim, act_dim = learner.n_agents, learner.obs_dim, learner.act_dim
    for _ in range(args.fill // 100):
        obs = rng.normal(size=(100, n, obs_dim)).astype(np.float32)
        actions = learner.random_actions((100, n))
        state = rng.normal(size=(100, learner.state_dim)) if learner.state_dim else None
        learner.observe(obs, actions, rng.normal(size=(100, n)), obs, np.zeros(100), state, state)
    venv.close()

    def run(updates: int) -> float:
        start = time.perf_counter()
        for _ in range(updates):
            learner.update()
        return (time.perf_counter() - start) / updates * 1e3

    run(3)  # warm-up
    from torch.utils.flop_counter import FlopCounterMode

    with FlopCounterMode(display=False) as counter:
        learner.update()
    return run, {"agents": n, "obs_dim": obs_dim, "act_dim": act_dim, "state_dim": learner.state_dim,
                 "gflop_per_update": counter.get_total_flops() / 1e9}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--updates", type=int, default=30)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--batch", type=int, default=1024)
    parser.add_argument("--width", type=int, default=128)
    parser.add_argument("--fill", type=int, default=20_000)
    parser.add_argument("--results-dir", default=None, help="where maac_throughput.json goes ('' to skip writing it)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    load_before = os.getloadavg()[0]
    runs, sizes = {}, {}
    for name, (algo, partition) in CONTENDERS.items():
        runs[name], sizes[name] = prepared(algo, partition, args)
    rounds = []
    for _ in range(args.rounds):
        rounds.append({name: run(args.updates) for name, run in runs.items()})
        print("  round (ms/update):", ", ".join(f"{k} {v:.1f}" for k, v in rounds[-1].items()), flush=True)
    # a cost ratio a/b: the reciprocal of the rate ratio, paired within rounds
    ratios = {
        "maac 4x2 / maddpg 4x2": paired_ratio(rounds, "maac 4x2", "maddpg 4x2"),
        "maac 8x1 / maac 2x4": paired_ratio(rounds, "maac 8x1", "maac 2x4"),
        "maac 4x2 / maac 2x4": paired_ratio(rounds, "maac 4x2", "maac 2x4"),
    }
    costs = {name: float(np.median([r[name] for r in rounds])) for name in runs}
    work = {f"{a} / {b}": sizes[a]["gflop_per_update"] / sizes[b]["gflop_per_update"]
            for a, b in (name.split(" / ") for name in ratios)}
    for name, cost in costs.items():
        print(f"{name:<12} {cost:8.2f} ms/update  {sizes[name]}")
    for name, ratio in ratios.items():
        print(f"{name:<24} = {ratio['median']:.2f}x ({ratio['min']:.2f}-{ratio['max']:.2f}); "
              f"floating-point work {work[name]:.2f}x")
    print("(targets: maac 4x2 / maddpg 4x2 <= 1.5x; maac 8x1 / maac 2x4 <= 3x)")
    if args.results_dir != "":
        kwargs = {} if args.results_dir is None else {"results_dir": args.results_dir}
        path = write_result("maac_throughput", {
            "settings": {"batch": args.batch, "width": args.width, "updates": args.updates, "rounds": args.rounds,
                         "fill": args.fill, "copies": 4, "torch_threads": 1, "attend_heads": 4,
                         "maac": dataclasses.asdict(maac.MAACConfig(batch_size=args.batch,
                                                                    hidden=f"{args.width},{args.width}",
                                                                    critic_hidden=args.width)),
                         "maddpg_critic_input": "state", "versions": {"torch": torch.__version__}},
            "load_average_1min_before_after": [load_before, os.getloadavg()[0]],
            "contenders": {name: {"ms_per_update": costs[name], **sizes[name]} for name in runs},
            "ratios": ratios, "work_ratios": work, "rounds": rounds, "round_digits": 2,
            "targets": {"maac 4x2 / maddpg 4x2": 1.5, "maac 8x1 / maac 2x4": 3.0},
        }, **kwargs)
        print(f"wrote {path}")
    return ratios


if __name__ == "__main__":
    main()
