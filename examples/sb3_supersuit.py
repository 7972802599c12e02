"""SB3 + SuperSuit, the PettingZoo tutorial's recipe, on faulty ant with a leg dying mid-training.

PettingZoo's Stable-Baselines3 tutorial ("SB3: PPO for Waterworld") trains one shared PPO policy
on a parallel env turned into a vector env by SuperSuit: ``pettingzoo_env_to_vec_env_v1`` makes
every agent a slot, ``concat_vec_envs_v1`` stacks copies of it. Here the env is faulty ant 4x2
(one agent per leg, report 001's ``PAPER_R2``), and the front-left leg's motors die halfway
through training: the fault is a schedule *of the env* (``dead(leg_1, start_episode=N)``), so
it needs nothing from the learner and fires in every copy at its own episode ``N`` (episodes are
counted per env instance). After training the policy is evaluated deterministically on the
healthy ant and with the leg dead, and the training return is compared before and after the
fault (``VecMonitor``'s episodes).

The shared policy sees no agent indicator (as in the tutorial), and SuperSuit 3.11 does not mark
truncations for SB3 (no ``info["TimeLimit.truncated"]``), so SB3 takes the 100-step time limit
for a termination and does not bootstrap the last value. The package's own adapter
(``examples/sb3_adapter.py``, ``pz_faultyrobots.wrappers.sb3``) marks them, and adds an agent
indicator, fixed opponents and the global state.

Usage::

    python examples/sb3_supersuit.py [--steps 200000] [--copies 4] [--episodes 5] [--seed 0]
"""

from __future__ import annotations

import argparse
import sys

from _tiny import add_tiny, parse  # --tiny: the example's run of seconds (examples/_tiny.py)


def build_parser() -> argparse.ArgumentParser:
    """The command line (argparse only: ``--help`` answers before the heavy imports)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--steps", type=int, default=200_000, help="env steps of training (all copies)")
    parser.add_argument("--copies", type=int, default=4, help="env copies stepped side by side")
    parser.add_argument("--episodes", type=int, default=5, help="evaluation episodes per condition")
    parser.add_argument("--seed", type=int, default=0, help="seed of the networks, the envs and the faults")
    add_tiny(parser, steps=1600, copies=2, episodes=1)
    return parser


if __name__ == "__main__" and {"-h", "--help"} & set(sys.argv[1:]):
    build_parser().print_help()  # before importing the libraries: seconds saved
    sys.exit(0)


import numpy as np
import supersuit as ss
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.utils import set_random_seed
from stable_baselines3.common.vec_env import VecMonitor

import pz_faultyrobots
from pz_faultyrobots.faulty_ant_v0 import PAPER_R2

LEG = "leg_1"  # front left
N_STEPS = 200  # PPO's rollout length per slot: two 100-step episodes


def make_env(faults=()):
    """Faulty ant 4x2 under ``PAPER_R2`` (100-step episodes) with ``faults``; float32 observations
    for the torch policy."""
    return pz_faultyrobots.make("faulty_ant-v0", partition="4x2", faults=list(faults), observation_dtype="float32",
                                **PAPER_R2)


class EpisodeLog(BaseCallback):
    """Each finished training episode's return and whether the fault acted in it.

    A slot's info ``fault_mask`` flags its own agent's faulty actuators, so a copy's episode is
    faulty when any of its slots (they are consecutive, ``agents`` per copy) flags one.
    ``VecMonitor`` marks a finished episode in the slot's info, but SuperSuit has reset the env
    by then and the info is the next episode's: an episode's fault state is the one its copy
    showed on the step before its end."""

    def __init__(self, agents: int):
        super().__init__()
        self.agents = agents
        self.returns, self.faulty = [], []
        self._copy_faulty = None

    def _on_step(self) -> bool:
        infos = self.locals["infos"]
        for slot, info in enumerate(infos):
            if "episode" in info and self._copy_faulty is not None:
                self.returns.append(float(info["episode"]["r"]))
                self.faulty.append(bool(self._copy_faulty[slot // self.agents]))
        masks = np.array([np.any(info.get("fault_mask", 0)) for info in infos])
        self._copy_faulty = masks.reshape(-1, self.agents).any(axis=1)
        return True


def evaluate(model, faults, episodes: int, seed: int) -> float:
    """Mean return (shared by the agents) of ``episodes`` deterministic episodes under ``faults``."""
    env = make_env(faults)
    returns = []
    for episode in range(episodes):
        observations, _ = env.reset(seed=seed + episode)
        total = 0.0
        while env.agents:
            agents = list(observations)
            actions, _ = model.predict(np.stack([observations[a] for a in agents]), deterministic=True)
            observations, rewards, *_ = env.step(dict(zip(agents, actions)))
            total += float(np.mean(list(rewards.values())))
        returns.append(total)
    return float(np.mean(returns))


def main(argv=None) -> dict:
    args = parse(build_parser(), argv)
    episode_steps = PAPER_R2["max_cycles"]
    # PPO collects N_STEPS steps of every slot per rollout (two whole episodes) and trains whole
    # rollouts: round the budget up to whole rollouts so the fault lands exactly halfway
    rollouts = -(-args.steps // (args.copies * N_STEPS))
    episodes_per_copy = rollouts * N_STEPS // episode_steps
    if args.steps < 1 or rollouts < 1:
        build_parser().error("--steps must be positive")
    # +1: the seeding reset below is each copy's episode 0, and SB3 resets again before training
    fault_episode = episodes_per_copy // 2 + 1
    fault = f"dead({LEG}, start_episode={fault_episode})"

    # The tutorial's recipe: parallel env -> one slot per agent -> copies, for SB3.
    env = make_env([fault])
    agents = len(env.possible_agents)
    venv = ss.pettingzoo_env_to_vec_env_v1(env)
    venv = ss.concat_vec_envs_v1(venv, args.copies, num_cpus=0, base_class="stable_baselines3")
    # SuperSuit 3.11's SB3 wrapper cannot seed (its seed() calls a method ConcatVecEnv lacks), and
    # PPO(seed=...) would call it: seed the copies through the inner vector env (copy i gets
    # seed + i; a copy's episode count starts at this reset) and torch/NumPy through SB3.
    venv.venv.reset(seed=args.seed)
    set_random_seed(args.seed)
    venv = VecMonitor(venv)
    print(f"{venv.num_envs} slots ({args.copies} copies x {agents} legs); {fault} in each copy, "
          f"of {episodes_per_copy} episodes")
    model = PPO("MlpPolicy", venv, n_steps=N_STEPS, batch_size=400, n_epochs=5, verbose=0)
    log = EpisodeLog(agents)
    # SB3 counts slot steps: agents per env step
    model.learn(rollouts * N_STEPS * args.copies * agents, callback=log)
    venv.close()

    returns, faulty = np.array(log.returns), np.array(log.faulty, dtype=bool)
    if not faulty.any():
        raise RuntimeError(f"{fault} never acted in training: the schedule's episode was not reached")
    result = {
        "fault": fault,
        "train_episodes": {"healthy": int((~faulty).sum()) // agents, "faulty": int(faulty.sum()) // agents},
        "train_before_fault": float(returns[~faulty][-max(1, (~faulty).sum() // 5):].mean()),
        "train_after_fault": float(returns[faulty][-max(1, faulty.sum() // 5):].mean()),
        "eval_healthy": evaluate(model, [], args.episodes, args.seed + 1000),
        "eval_faulty": evaluate(model, [f"dead({LEG})"], args.episodes, args.seed + 1000),
    }
    print(f"training return (last fifth of each phase): before the fault {result['train_before_fault']:.2f}, "
          f"with {LEG} dead {result['train_after_fault']:.2f}")
    print(f"evaluation over {args.episodes} episodes: healthy {result['eval_healthy']:.2f}, "
          f"{LEG} dead {result['eval_faulty']:.2f}")
    return result


if __name__ == "__main__":
    main()
