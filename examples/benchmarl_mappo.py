"""BenchMARL's MAPPO on faulty ant, through the task class the package ships, a leg dying halfway.

``pz_faultyrobots.contrib.benchmarl.FaultyRobotsTask`` makes the package's envs BenchMARL tasks
(float32 observations, the env's agent groups, the global state for the critic, soccer's
``Discrete(27)`` actions). Here BenchMARL's MAPPO, at its default hyperparameters except the
budget, trains on faulty ant 4x2 (``PAPER_R2``) whose front-left leg dies halfway: a schedule of
the env, ``dead(leg_1, start_episode=N)``, in every collecting copy. The trained policy
(``experiment.policy``) is then evaluated deterministically on the healthy ant and with the leg
dead, on envs of the same task class; BenchMARL logs its CSVs under ``--out``. With
``--robustness DIR`` it is also scored on the robustness benchmark's held-out split
(:mod:`baselines.robustness`; the policy as a callable of the copies' observations).

Usage::

    python examples/benchmarl_mappo.py [--task FAULTY_ANT_4X2] [--frames 120000] [--out runs/benchmarl] [--seed 0]
        [--robustness DIR]
"""

from __future__ import annotations

import argparse
import sys

from _tiny import add_tiny, parse  # --tiny: the example's run of seconds (examples/_tiny.py)


COPIES = 4  # env copies collecting each batch (--copies)
BATCH_EPISODES = 5  # episodes of every copy per batch (--batch-episodes)
#: the package's BenchMARL ant tasks (``DEFAULT_CONFIGS``; checked in :func:`main`)
ANT_TASKS = ("FAULTY_ANT_2X4", "FAULTY_ANT_2X4D", "FAULTY_ANT_4X2", "FAULTY_ANT_8X1")


def build_parser() -> argparse.ArgumentParser:
    """The command line (argparse only: ``--help`` answers before the heavy imports)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--task", default="FAULTY_ANT_4X2", choices=ANT_TASKS, help="the BenchMARL task")
    parser.add_argument("--frames", type=int, default=120_000, help="env steps of training (all copies)")
    parser.add_argument("--out", default="runs/benchmarl", help="parent folder of the outputs")
    parser.add_argument("--episodes", type=int, default=3, help="evaluation episodes per condition")
    parser.add_argument("--seed", type=int, default=0, help="seed of the networks, the envs and the faults")
    parser.add_argument("--copies", type=int, default=COPIES, help="env copies collecting each batch")
    parser.add_argument("--batch-episodes", type=int, default=BATCH_EPISODES,
                        help="episodes of every copy per batch (a batch: copies x episodes x 100 frames; "
                             "--copies 1 --batch-episodes 2 --frames 400 is a run of seconds)")
    parser.add_argument("--robustness", default=None, metavar="DIR",
                        help="score the trained policy on the robustness suite's test split, into DIR")
    add_tiny(parser, frames=2000, episodes=1)
    return parser


if __name__ == "__main__" and {"-h", "--help"} & set(sys.argv[1:]):
    build_parser().print_help()  # before importing the libraries: seconds saved
    sys.exit(0)

import os

import torch
from benchmarl.algorithms import MappoConfig
from benchmarl.experiment import Experiment, ExperimentConfig
from benchmarl.models import MlpConfig
from torchrl.envs.utils import ExplorationType, set_exploration_type

from pz_faultyrobots.contrib.benchmarl import DEFAULT_CONFIGS, FaultyRobotsTask

LEG = "leg_1"  # front left


def evaluate(policy, task_name: str, faults, episodes: int, seed: int) -> float:
    """Mean return (shared by the agents) of deterministic episodes under ``faults``."""
    task = FaultyRobotsTask[task_name].get_task({"faults": list(faults)})
    env = task.get_env_fun(num_envs=1, continuous_actions=True, seed=seed, device="cpu")()
    group = next(iter(task.group_map(env)))
    returns = []
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for _ in range(episodes):
            rollout = env.rollout(task.max_steps(env), policy=policy)
            returns.append(float(rollout["next", group, "reward"][:, 0].sum()))
    return sum(returns) / len(returns)


def main(argv=None) -> dict:
    args = parse(build_parser(), argv)
    assert set(ANT_TASKS) == {t for t in DEFAULT_CONFIGS if "ANT" in t}, "ANT_TASKS is out of date"
    episode_steps = DEFAULT_CONFIGS[args.task]["max_cycles"]
    if args.copies < 1 or args.batch_episodes < 1:
        build_parser().error("--copies and --batch-episodes must be at least 1")
    batch = args.copies * args.batch_episodes * episode_steps
    batches = -(-args.frames // batch)
    if args.frames < 1:
        build_parser().error("--frames must be positive")
    # each copy resets once before collecting (its episode 0)
    fault = f"dead({LEG}, start_episode={batches * args.batch_episodes // 2 + 1})"
    task = FaultyRobotsTask[args.task].get_task({"faults": [fault]})
    torch.set_num_threads(1)  # small networks: one thread is faster, and leaves cores to the env

    config = ExperimentConfig.get_from_yaml()
    config.max_n_frames = batches * batch
    config.on_policy_collected_frames_per_batch = batch
    config.on_policy_n_envs_per_worker = args.copies
    config.on_policy_minibatch_size = min(config.on_policy_minibatch_size, batch)
    config.on_policy_n_minibatch_iters = 10
    config.evaluation = False  # evaluated below, healthy and faulty
    config.loggers = ["csv"]
    config.render = False
    config.checkpoint_at_end = False
    os.makedirs(args.out, exist_ok=True)
    config.save_folder = args.out
    experiment = Experiment(task=task, algorithm_config=MappoConfig.get_from_yaml(), model_config=MlpConfig.get_from_yaml(),
                            critic_model_config=MlpConfig.get_from_yaml(), seed=args.seed, config=config)
    print(f"BenchMARL MAPPO on {args.task}: groups {experiment.group_map}; {fault}; {config.max_n_frames} frames")
    experiment.run()
    result = {"fault": fault, "groups": experiment.group_map, "frames": experiment.total_frames,
              "iterations": experiment.n_iters_performed, "train_return": float(experiment.mean_return),
              "eval_healthy": evaluate(experiment.policy, args.task, [], args.episodes, args.seed + 1000),
              "eval_faulty": evaluate(experiment.policy, args.task, [f"dead({LEG})"], args.episodes, args.seed + 1000),
              "folder": str(experiment.folder_name)}
    print(f"after {result['frames']} frames ({result['iterations']} iterations): last batch's return "
          f"{result['train_return']:.2f}; deterministic evaluation over {args.episodes} episodes: healthy "
          f"{result['eval_healthy']:.2f}, {LEG} dead {result['eval_faulty']:.2f}; logs in {result['folder']}")
    if args.robustness:
        from baselines import robustness

        scored = robustness.tensordict_policy(experiment.policy, experiment.group_map, name="benchmarl_mappo")
        cfg = robustness.env_config(DEFAULT_CONFIGS[args.task]["partition"], "PAPER_R2")
        cfg.env_kwargs["observation_dtype"] = "float32"  # as the task gives it
        record = robustness.run([scored], split="test", episodes=args.episodes, seed=args.seed + 2000, env_cfg=cfg,
                                out=args.robustness)["policies"][0]
        result["robustness_score"] = record["score"]
    return result


if __name__ == "__main__":
    main()
