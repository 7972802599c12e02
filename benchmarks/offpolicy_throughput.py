"""Training throughput of the off-policy learners, side by side with SB3's TD3, in one process.

For MADDPG and MQF on faulty ant 2x4, 4x2 and 8x1 (4 env copies), and SB3 TD3 on single-agent
Gymnasium Ant-v5, with the same batch size, hidden layers and one gradient update per step:

* env steps/s while acting with the policy (no updates), summed over the env copies;
* gradient updates/s and the cost of one update (milliseconds), from a full replay buffer: the
  median over ``--rounds`` rounds, each timing every contender once, back to back; ratios are the
  median of the ratios within a round.

TD3 runs with ``policy_delay=1`` so that, like MADDPG, it updates its actor at every step (it still
has its twin critics). Targets (issue 5): per-update cost for 8 agents <= 2.5x that for 2 agents
(the batching works), and MADDPG 4x2 per-update cost <= 2x SB3 TD3's.

By default it times two widths, one after the other: the official MADDPG code's (two hidden
layers of 64) and 256-256, and MADDPG with both critic inputs: on the global state
(``state``) and on all observations (``obs``, whose size grows with the number of agents, so
``n`` critics then cost about ``n²``). Either way MADDPG evaluates ``n`` critics per update, so
once the layers are wide enough for arithmetic to dominate, its cost grows about linearly with ``n``.

Writes ``benchmarks/results/offpolicy_throughput.json`` (through ``results.write_result``), which
``render_results.py`` renders into the README and ``docs/results.md``.

Usage: ``python benchmarks/offpolicy_throughput.py [--updates 100] [--rounds 5] [--batch 256]
[--hidden 64,64 256,256] [--critic-input state obs]``
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import numpy as np

import pz_faultyrobots
from baselines import maddpg, mqf
from baselines.common.loop import run_learner
from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv
from results import paired_ratio, write_result

PARTITIONS = ("2x4", "4x2", "8x1")
TD3 = "SB3 TD3 Ant-v5"


def learner_for(algo: str, critic_input: str, partition: str, hidden: str, args):
    if algo == "maddpg":
        module, config = maddpg, maddpg.MADDPGConfig(critic_input=critic_input)
    else:
        module, config = mqf, mqf.MQFConfig()
    config = dataclasses.replace(config, batch_size=args.batch, hidden=hidden, buffer_size=20_000)
    state = module.venv_state(config)
    venv = PettingZooVecEnv([lambda: pz_faultyrobots.make("faulty_ant-v0", partition=partition,
                                                          terminate_when_unhealthy=False)] * args.copies, state=state)
    return module.make_learner(config, venv), venv


def prepare_learner(algo, critic_input, partition, hidden, args):
    """Fill the learner's buffer with random actions and time acting (no updates); returns the
    env steps/s and a function that times ``n`` updates (seconds)."""
    learner, venv = learner_for(algo, critic_input, partition, hidden, args)
    run_learner(learner, venv, args.fill, seed=0, learn_from=args.fill)  # random actions, no updates
    venv = learner_for(algo, critic_input, partition, hidden, args)[1]
    updates_per_step = learner.config.updates_per_step
    learner.config.updates_per_step = 0  # acting only: time the env steps and the actors
    start = time.perf_counter()
    run_learner(learner, venv, args.act_steps, seed=1, learn_from=0)
    learner.config.updates_per_step = updates_per_step
    env_rate = args.act_steps * args.copies / (time.perf_counter() - start)
    learner.update()  # warm-up

    def updates(n):
        start = time.perf_counter()
        for _ in range(n):
            learner.update()
        return time.perf_counter() - start

    return env_rate, updates


def prepare_td3(hidden: str, args):
    """SB3 TD3 with a full buffer; returns a function that times ``n`` updates (seconds)."""
    import gymnasium
    from stable_baselines3 import TD3

    env = gymnasium.make("Ant-v5")
    hidden = [int(h) for h in hidden.split(",")]
    model = TD3("MlpPolicy", env, batch_size=args.batch, learning_starts=args.fill, train_freq=1, gradient_steps=0,
                policy_delay=1, policy_kwargs={"net_arch": hidden}, device="cpu", seed=0, verbose=0)
    model.learn(args.fill + 1)  # fills the replay buffer with random actions, no updates
    model.train(gradient_steps=1, batch_size=args.batch)  # warm-up

    def updates(n):
        start = time.perf_counter()
        model.train(gradient_steps=n, batch_size=args.batch)
        return time.perf_counter() - start

    return updates


def learners(args) -> list[tuple[str, str, str]]:
    """``(name, algo, critic input)`` of every learner timed."""
    return [(f"maddpg {c}", "maddpg", c) for c in args.critic_input] + [("mqf", "mqf", "")]


def time_width(hidden: str, args) -> dict:
    """Every contender at one width: env steps/s, ms per update, and the rounds (ms per update)."""
    env_rates, timers = {}, {}
    for name, algo, critic_input in learners(args):
        for partition in PARTITIONS:
            env_rates[f"{name} {partition}"], timers[f"{name} {partition}"] = prepare_learner(
                algo, critic_input, partition, hidden, args)
    timers[TD3] = prepare_td3(hidden, args)
    # Every round times each contender once, back to back: ratios pair costs measured close in
    # time (the machine's speed drifts), and each contender's cost is its median over rounds.
    rounds = [{name: 1000 * timer(args.updates) / args.updates for name, timer in timers.items()}
              for _ in range(args.rounds)]
    contenders = {name: {"ms_per_update": float(np.median([r[name] for r in rounds])),
                         "env_steps_per_s": env_rates.get(name)} for name in timers}
    scaling = {name: paired_ratio(rounds, f"{name} 8x1", f"{name} 2x4") for name, _, _ in learners(args)}
    x_td3 = {name: paired_ratio(rounds, f"{name} 4x2", TD3) for name, algo, _ in learners(args) if algo == "maddpg"}
    return {"contenders": contenders, "scaling_8_over_2": scaling, "maddpg_4x2_over_td3": x_td3, "rounds": rounds}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--updates", type=int, default=100, help="updates per contender and round")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--hidden", nargs="+", default=["64,64", "256,256"],
                        help="hidden layer widths to time, one after the other")
    parser.add_argument("--copies", type=int, default=4)
    parser.add_argument("--fill", type=int, default=1000, help="env steps of random actions first")
    parser.add_argument("--act-steps", type=int, default=300)
    parser.add_argument("--critic-input", nargs="+", default=["state", "obs"], choices=maddpg.CRITIC_INPUTS,
                        help="what MADDPG's critics read besides the joint action (one MADDPG per value)")
    args = parser.parse_args(argv)
    load_before = os.getloadavg()[0]
    widths = {}
    for hidden in args.hidden:
        widths[hidden] = w = time_width(hidden, args)
        print(f"batch {args.batch}, hidden {hidden}, {args.copies} env copies, 1 update per step; "
              f"{args.rounds} rounds of {args.updates} updates")
        print(f"{'learner':<22} {'env steps/s':>12} {'updates/s':>10} {'ms/update':>10}   (medians over rounds)")
        for name, row in w["contenders"].items():
            rate = f"{row['env_steps_per_s']:12.0f}" if row["env_steps_per_s"] else f"{'':>12}"
            print(f"{name:<22} {rate} {1000 / row['ms_per_update']:10.1f} {row['ms_per_update']:10.2f}")
        for name, r in w["scaling_8_over_2"].items():
            print(f"{name}: per-update cost 8 agents / 2 agents = {r['median']:.2f}x  (target <= 2.5x)")
        for name, r in w["maddpg_4x2_over_td3"].items():
            print(f"{name} 4x2 per-update cost / SB3 TD3 = {r['median']:.2f}x  (target <= 2x)")
        print("(ratios: median over rounds of the costs measured in the same round)\n", flush=True)
    path = write_result("offpolicy_throughput", {
        "settings": {"updates": args.updates, "rounds": args.rounds, "batch": args.batch, "hidden": args.hidden,
                     "copies": args.copies, "fill": args.fill, "act_steps": args.act_steps,
                     "critic_input": args.critic_input, "updates_per_step": 1, "td3_policy_delay": 1},
        "load_average_1min_before_after": [load_before, os.getloadavg()[0]],
        "unit": "ms per update", "round_digits": 2,
        "targets": {"scaling_8_over_2": 2.5, "maddpg_4x2_over_td3": 2.0},
        "widths": {hidden: {k: v for k, v in w.items() if k != "rounds"} for hidden, w in widths.items()},
        # every round's cost per contender, the width in the name (docs/results.md lists them)
        "rounds": [{f"{hidden}: {name}": cost for hidden, w in widths.items() for name, cost in w["rounds"][i].items()}
                   for i in range(args.rounds)],
    })
    print(f"wrote {path}")
    return widths


if __name__ == "__main__":
    main()
