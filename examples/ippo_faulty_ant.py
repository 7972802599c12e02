"""Independent PPO (IPPO) on faulty ant, in one file, CleanRL style: read it top to bottom.

Every agent (a leg of the 4x2 ant) has its own actor and critic on its own observation; all
agents learn at once from the same env steps with PPO's clipped surrogate (Schulman et al. 2017)
and GAE (Schulman et al. 2016), as IPPO (de Witt et al. 2020). Halfway through, the front-left
leg dies in every env copy (``env.set_faults(["dead(leg_1)"])``): watch the return drop and
recover. Hyperparameters follow CleanRL's ``ppo_continuous_action.py`` (Huang et al. 2022),
with fewer steps per rollout.

Usage::

    python examples/ippo_faulty_ant.py [--total-steps 100000] [--copies 4] [--seed 0]

Prints the mean episode return every few updates; nothing is written.
"""

from __future__ import annotations

import argparse
import sys

from _tiny import add_tiny, parse  # --tiny: the example's run of seconds (examples/_tiny.py)


def build_parser() -> argparse.ArgumentParser:
    """The command line (argparse only: ``--help`` answers before the heavy imports)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--total-steps", type=int, default=100_000, help="env steps, all copies together")
    parser.add_argument("--copies", type=int, default=4, help="env copies stepped side by side")
    parser.add_argument("--rollout", type=int, default=256, help="steps per copy between updates")
    parser.add_argument("--epochs", type=int, default=10, help="epochs per update")
    parser.add_argument("--minibatches", type=int, default=4, help="minibatches per epoch")
    parser.add_argument("--lr", type=float, default=3e-4, help="learning rate")
    parser.add_argument("--gamma", type=float, default=0.99, help="discount")
    parser.add_argument("--gae-lambda", type=float, default=0.95, help="GAE's lambda")
    parser.add_argument("--clip", type=float, default=0.2, help="PPO's clip range")
    parser.add_argument("--seed", type=int, default=0, help="seed of the networks, the envs and the faults")
    parser.add_argument("--fault-at", type=float, default=0.5, help="fraction of training after which leg_1 dies")
    add_tiny(parser, total_steps=2048, copies=2, rollout=128, epochs=1)
    return parser


if __name__ == "__main__" and {"-h", "--help"} & set(sys.argv[1:]):
    build_parser().print_help()  # before importing the libraries: seconds saved
    sys.exit(0)

import time

import numpy as np
import torch
from torch import nn

import pz_faultyrobots
from pz_faultyrobots.faulty_ant_v0 import PAPER_R2


def parse_args(argv=None):
    return parse(build_parser(), argv)


def layer(n_in, n_out, std=np.sqrt(2)):
    linear = nn.Linear(n_in, n_out)
    nn.init.orthogonal_(linear.weight, std)
    nn.init.zeros_(linear.bias)
    return linear


class Agent(nn.Module):
    """One agent's Gaussian actor and value critic."""

    def __init__(self, obs_dim: int, act_dim: int):
        super().__init__()
        self.critic = nn.Sequential(layer(obs_dim, 64), nn.Tanh(), layer(64, 64), nn.Tanh(), layer(64, 1, 1.0))
        self.actor = nn.Sequential(layer(obs_dim, 64), nn.Tanh(), layer(64, 64), nn.Tanh(), layer(64, act_dim, 0.01))
        self.log_std = nn.Parameter(torch.zeros(act_dim))

    def value(self, obs):
        return self.critic(obs).squeeze(-1)

    def act(self, obs, action=None):
        dist = torch.distributions.Normal(self.actor(obs), self.log_std.exp())
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action).sum(-1), dist.entropy().sum(-1), self.value(obs)


def gae(rewards, values, next_values, terminated, ends, gamma, lam):
    """Advantages of one rollout, shape ``(steps, ...)``. ``next_values[t]`` is the value of the
    state after step ``t`` (of the episode's last state when the step ended it by truncation);
    ``terminated[t]``: no bootstrap after step ``t``; ``ends[t]``: an episode ended at ``t`` (either
    way), so the advantage does not run on into the next episode."""
    advantages = np.zeros_like(rewards)
    running = np.zeros_like(rewards[0])
    for t in reversed(range(len(rewards))):
        delta = rewards[t] + gamma * next_values[t] * (1.0 - terminated[t]) - values[t]
        running = delta + gamma * lam * (1.0 - ends[t]) * running
        advantages[t] = running
    return advantages


def main(argv=None) -> list[float]:
    args = parse_args(argv)
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)
    envs = [pz_faultyrobots.make("faulty_ant-v0", partition="4x2", **PAPER_R2) for _ in range(args.copies)]
    names = envs[0].possible_agents
    agents = {a: Agent(envs[0].observation_space(a).shape[0], envs[0].action_space(a).shape[0]) for a in names}
    optimizers = {a: torch.optim.Adam(agents[a].parameters(), lr=args.lr, eps=1e-5) for a in names}
    obs = [env.reset(seed=args.seed + c)[0] for c, env in enumerate(envs)]
    returns, running = [], np.zeros(args.copies)
    updates = max(1, args.total_steps // (args.rollout * args.copies))
    fault_update = int(updates * args.fault_at)
    start = time.time()

    for update in range(updates):
        if update == fault_update:
            for env in envs:
                env.set_faults(["dead(leg_1)"])  # the front-left leg dies, from the next step on
            print(f"update {update}: leg_1 dead from now on", flush=True)
        # -- collect a rollout: arrays (steps, copies[, ...]) per agent -----------------------
        T, C = args.rollout, args.copies
        space = envs[0].observation_space, envs[0].action_space
        roll = {a: {"obs": np.zeros((T, C, *space[0](a).shape)), "act": np.zeros((T, C, *space[1](a).shape)),
                    "logp": np.zeros((T, C)), "val": np.zeros((T, C)), "rew": np.zeros((T, C)),
                    "next_val": np.zeros((T, C)), "term": np.zeros((T, C)), "end": np.zeros((T, C))} for a in names}
        for t in range(T):
            actions = {}
            with torch.no_grad():
                for a in names:
                    o = torch.as_tensor(np.stack([obs[c][a] for c in range(C)]), dtype=torch.float32)
                    act, logp, _, val = agents[a].act(o)
                    actions[a] = act.numpy()
                    r = roll[a]
                    r["obs"][t], r["act"][t], r["logp"][t], r["val"][t] = o.numpy(), act.numpy(), logp.numpy(), val.numpy()
            after = [None] * C  # each copy's observations right after the step (before a reset)
            for c, env in enumerate(envs):
                after[c], rewards, terms, _, _ = env.step({a: actions[a][c] for a in names})
                running[c] += np.mean(list(rewards.values()))
                done = not env.agents
                for a in names:
                    roll[a]["rew"][t, c], roll[a]["term"][t, c], roll[a]["end"][t, c] = rewards[a], terms[a], done
                obs[c] = after[c]
                if done:
                    returns.append(running[c])
                    running[c] = 0.0
                    obs[c], _ = env.reset()
            with torch.no_grad():  # the value after the step: a truncated episode bootstraps from it
                for a in names:
                    o = torch.as_tensor(np.stack([after[c][a] for c in range(C)]), dtype=torch.float32)
                    roll[a]["next_val"][t] = agents[a].value(o).numpy()
        # -- update every agent with PPO on its own samples ----------------------------------
        for a in names:
            r = roll[a]
            adv = gae(r["rew"], r["val"], r["next_val"], r["term"], r["end"], args.gamma, args.gae_lambda)
            batch = {"obs": r["obs"].reshape(T * C, -1), "act": r["act"].reshape(T * C, -1),
                     "logp": r["logp"].reshape(-1), "adv": adv.reshape(-1), "ret": (adv + r["val"]).reshape(-1)}
            batch = {k: torch.as_tensor(v, dtype=torch.float32) for k, v in batch.items()}
            n = T * C
            for _ in range(args.epochs):
                for idx in torch.randperm(n).split(n // args.minibatches):
                    _, logp, _, value = agents[a].act(batch["obs"][idx], batch["act"][idx])
                    ratio = (logp - batch["logp"][idx]).exp()
                    mb_adv = batch["adv"][idx]
                    mb_adv = (mb_adv - mb_adv.mean()) / (mb_adv.std() + 1e-8)
                    policy_loss = torch.max(-mb_adv * ratio, -mb_adv * ratio.clamp(1 - args.clip, 1 + args.clip)).mean()
                    value_loss = 0.5 * (value - batch["ret"][idx]).pow(2).mean()
                    optimizers[a].zero_grad()
                    (policy_loss + 0.5 * value_loss).backward()
                    nn.utils.clip_grad_norm_(agents[a].parameters(), 0.5)
                    optimizers[a].step()
        if update % 5 == 0 or update == updates - 1:
            recent = np.mean(returns[-20:]) if returns else float("nan")
            steps = (update + 1) * args.rollout * args.copies
            print(f"update {update + 1}/{updates}: {steps} env steps, mean return of the last 20 episodes "
                  f"{recent:.2f}, {steps / (time.time() - start):.0f} env steps/s", flush=True)
    return returns


if __name__ == "__main__":
    main()
