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

The default width is the official MADDPG code's (two hidden layers of 64). MADDPG's critics read
the global state by default (``--critic-input state``; ``obs``: all observations, whose size grows
with the number of agents, so ``n`` critics then cost about ``n²``). Either way MADDPG evaluates
``n`` critics per update, so once the layers are wide enough for arithmetic to dominate, its cost
grows about linearly with ``n``.

Usage: ``python benchmarks/offpolicy_throughput.py [--updates 100] [--rounds 5] [--batch 256] [--hidden 64,64]
[--critic-input state|obs]``
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

import pz_faultyrobots
from baselines import maddpg, mqf
from baselines.common.offpolicy import run_off_policy
from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv

PARTITIONS = ("2x4", "4x2", "8x1")


def learner_for(algo: str, partition: str, args):
    if algo == "maddpg":
        module, config = maddpg, maddpg.MADDPGConfig(critic_input=args.critic_input)
    else:
        module, config = mqf, mqf.MQFConfig()
    config = dataclasses.replace(config, batch_size=args.batch, hidden=args.hidden, buffer_size=20_000)
    state = module.venv_state(config)
    venv = PettingZooVecEnv([lambda: pz_faultyrobots.make("faulty_ant-v0", partition=partition,
                                                          terminate_when_unhealthy=False)] * args.copies, state=state)
    return module.make_learner(config, venv), venv


def prepare_learner(algo, partition, args):
    """Fill the learner's buffer with random actions and time acting (no updates); returns the
    env steps/s and a function that times ``n`` updates (seconds)."""
    learner, venv = learner_for(algo, partition, args)
    run_off_policy(learner, venv, args.fill, seed=0, learn_from=args.fill)  # random actions, no updates
    venv = learner_for(algo, partition, args)[1]
    updates_per_step = learner.config.updates_per_step
    learner.config.updates_per_step = 0  # acting only: time the env steps and the actors
    start = time.perf_counter()
    run_off_policy(learner, venv, args.act_steps, seed=1, learn_from=0)
    learner.config.updates_per_step = updates_per_step
    env_rate = args.act_steps * args.copies / (time.perf_counter() - start)
    learner.update()  # warm-up

    def updates(n):
        start = time.perf_counter()
        for _ in range(n):
            learner.update()
        return time.perf_counter() - start

    return env_rate, updates


def prepare_td3(args):
    """SB3 TD3 with a full buffer; returns a function that times ``n`` updates (seconds)."""
    import gymnasium
    from stable_baselines3 import TD3

    env = gymnasium.make("Ant-v5")
    hidden = [int(h) for h in args.hidden.split(",")]
    model = TD3("MlpPolicy", env, batch_size=args.batch, learning_starts=args.fill, train_freq=1, gradient_steps=0,
                policy_delay=1, policy_kwargs={"net_arch": hidden}, device="cpu", seed=0, verbose=0)
    model.learn(args.fill + 1)  # fills the replay buffer with random actions, no updates
    model.train(gradient_steps=1, batch_size=args.batch)  # warm-up

    def updates(n):
        start = time.perf_counter()
        model.train(gradient_steps=n, batch_size=args.batch)
        return time.perf_counter() - start

    return updates


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--updates", type=int, default=100, help="updates per contender and round")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--hidden", default="64,64")
    parser.add_argument("--copies", type=int, default=4)
    parser.add_argument("--fill", type=int, default=1000, help="env steps of random actions first")
    parser.add_argument("--act-steps", type=int, default=300)
    parser.add_argument("--critic-input", default="state", choices=maddpg.CRITIC_INPUTS,
                        help="what MADDPG's critics read besides the joint action")
    args = parser.parse_args(argv)
    env_rates, timers = {}, {}
    for algo in ("maddpg", "mqf"):
        for partition in PARTITIONS:
            env_rates[(algo, partition)], timers[(algo, partition)] = prepare_learner(algo, partition, args)
    timers["td3"] = prepare_td3(args)
    # Every round times each contender once, back to back: ratios pair rates measured close in
    # time (the machine's speed drifts), and each contender's cost is its median over rounds.
    rounds = [{name: timer(args.updates) / args.updates for name, timer in timers.items()}
              for _ in range(args.rounds)]
    cost = {name: float(np.median([r[name] for r in rounds])) for name in timers}

    def ratio(a, b):
        return float(np.median([r[a] / r[b] for r in rounds]))

    print(f"batch {args.batch}, hidden {args.hidden}, {args.copies} env copies, 1 update per step, "
          f"MADDPG critics on {args.critic_input}; {args.rounds} rounds of {args.updates} updates")
    print(f"{'learner':<18} {'env steps/s':>12} {'updates/s':>10} {'ms/update':>10}   (medians over rounds)")
    for key, env_rate in env_rates.items():
        print(f"{key[0] + ' ' + key[1]:<18} {env_rate:12.0f} {1 / cost[key]:10.1f} {1000 * cost[key]:10.2f}")
    print(f"{'SB3 TD3 Ant-v5':<18} {'':>12} {1 / cost['td3']:10.1f} {1000 * cost['td3']:10.2f}")
    print()
    for algo in ("maddpg", "mqf"):
        print(f"{algo}: per-update cost 8 agents / 2 agents = {ratio((algo, '8x1'), (algo, '2x4')):.2f}x  "
              "(target <= 2.5x)")
    print(f"maddpg 4x2 per-update cost / SB3 TD3 = {ratio(('maddpg', '4x2'), 'td3'):.2f}x  (target <= 2x)")
    print("(ratios: median over rounds of the costs measured in the same round)")
    return cost, rounds


if __name__ == "__main__":
    main()
