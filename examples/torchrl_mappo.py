"""TorchRL's multi-agent PPO on faulty ant through ``PettingZooWrapper``, a leg dying halfway.

The recipe of TorchRL's multi-agent PPO tutorial ("Multi-Agent Reinforcement Learning (PPO) with
TorchRL"), on faulty ant ``PAPER_R2``: ``PettingZooWrapper`` stacks the agents of each *group*
into one tensor, a ``MultiAgentMLP`` actor (shared parameters, ``TanhNormal`` actions in the
motors' range) and a centralised ``MultiAgentMLP`` critic (MAPPO: the value of each agent reads
every observation of its group) per group, ``ClipPPOLoss`` with GAE, a ``Collector`` (TorchRL 0.10's ``SyncDataCollector``).

The groups are the env's ``agent_groups``: one group of four legs in 4x2 (the same spaces), and
in 8x1 the hips and the ankles (their observations differ in size, so TorchRL's default of one
group per name prefix cannot stack them). The front-left leg's motors die halfway through
training by a schedule of the env (``dead(leg_1, start_episode=N)``), and the policy is then
evaluated deterministically on the healthy ant and with the leg dead.

With ``--robustness DIR`` the trained policy is then scored on the robustness benchmark's
held-out split (:mod:`baselines.robustness`: a TorchRL policy as a callable of the copies'
observations), written to ``DIR/robustness.json`` and ``DIR/robustness.md``.

Usage::

    python examples/torchrl_mappo.py [--partition 4x2] [--frames 100000] [--episodes 3] [--seed 0] [--robustness DIR]
"""

from __future__ import annotations

import argparse
import sys

from _tiny import add_tiny, parse  # --tiny: the example's run of seconds (examples/_tiny.py)


def build_parser() -> argparse.ArgumentParser:
    """The command line (argparse only: ``--help`` answers before the heavy imports)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--partition", default="4x2", choices=["2x4", "2x4d", "4x2", "8x1"], help="the ant's agent partition")
    parser.add_argument("--frames", type=int, default=100_000, help="env steps of training")
    parser.add_argument("--episodes", type=int, default=3, help="evaluation episodes per condition")
    parser.add_argument("--seed", type=int, default=0, help="seed of the networks, the envs and the faults")
    parser.add_argument("--robustness", default=None, metavar="DIR",
                        help="score the trained policy on the robustness suite's test split, into DIR")
    add_tiny(parser, frames=2000, episodes=1)
    return parser


if __name__ == "__main__" and {"-h", "--help"} & set(sys.argv[1:]):
    build_parser().print_help()  # before importing the libraries: seconds saved
    sys.exit(0)


import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule, TensorDictSequential
from torch import nn
try:  # TorchRL 0.11 renamed SyncDataCollector (deprecated, to go in 0.13) to Collector
    from torchrl.collectors import Collector
except ImportError:  # TorchRL 0.10
    from torchrl.collectors import SyncDataCollector as Collector
from torchrl.data.replay_buffers import ReplayBuffer
from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
from torchrl.data.replay_buffers.storages import LazyTensorStorage
from torchrl.envs import PettingZooWrapper, RewardSum, TransformedEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import MultiAgentMLP, ProbabilisticActor, TanhNormal
from torchrl.objectives import ClipPPOLoss, ValueEstimators

import pz_faultyrobots
from pz_faultyrobots.faulty_ant_v0 import PAPER_R2

LEG = "leg_1"  # front left
EPISODE_STEPS = PAPER_R2["max_cycles"]
# PPO settings of TorchRL's multi-agent PPO tutorial, with a rollout of 10 whole episodes
FRAMES_PER_BATCH = 10 * EPISODE_STEPS
EPOCHS, MINIBATCH, LR, CLIP, GAMMA, LAMBDA, ENTROPY, MAX_GRAD_NORM = 10, 400, 3e-4, 0.2, 0.99, 0.9, 1e-4, 1.0


def make_env(partition: str, faults=(), seed: int = 0) -> TransformedEnv:
    """Faulty ant under ``PAPER_R2`` with ``faults``, float32 observations, grouped by
    ``agent_groups``, each group's episode return summed (``episode_reward``)."""
    pz_env = pz_faultyrobots.make("faulty_ant-v0", partition=partition, faults=list(faults),
                                  observation_dtype="float32", **PAPER_R2)
    base = PettingZooWrapper(pz_env, group_map=pz_env.agent_groups, use_mask=False, done_on_any=True, seed=seed)
    return TransformedEnv(base, RewardSum(in_keys=base.reward_keys,
                                          out_keys=[(group, "episode_reward") for group in base.group_map]))


def group_modules(env: TransformedEnv, group: str, hidden: int = 64):
    """The actor and the centralised critic of one group."""
    agents = len(env.group_map[group])
    observations = env.observation_spec[group, "observation"].shape[-1]
    action_spec = env.full_action_spec_unbatched[group, "action"]
    actions = action_spec.shape[-1]
    actor_net = nn.Sequential(
        MultiAgentMLP(n_agent_inputs=observations, n_agent_outputs=2 * actions, n_agents=agents, centralised=False,
                      share_params=True, depth=2, num_cells=hidden, activation_class=nn.Tanh),
        NormalParamExtractor(),  # the last dimension -> (loc, positive scale)
    )
    actor = ProbabilisticActor(
        TensorDictModule(actor_net, in_keys=[(group, "observation")], out_keys=[(group, "loc"), (group, "scale")]),
        spec=action_spec, in_keys=[(group, "loc"), (group, "scale")], out_keys=[(group, "action")],
        distribution_class=TanhNormal,
        distribution_kwargs={"low": action_spec.space.low, "high": action_spec.space.high},
        return_log_prob=True, log_prob_key=(group, "sample_log_prob"),
    )
    critic = TensorDictModule(
        MultiAgentMLP(n_agent_inputs=observations, n_agent_outputs=1, n_agents=agents, centralised=True,
                      share_params=True, depth=2, num_cells=hidden, activation_class=nn.Tanh),
        in_keys=[(group, "observation")], out_keys=[(group, "state_value")],
    )
    return actor, critic


def evaluate(policy, partition: str, faults, episodes: int, seed: int) -> float:
    """Mean return (shared by the agents) of deterministic episodes under ``faults``."""
    env = make_env(partition, faults, seed=seed)
    returns = []
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for _ in range(episodes):
            rollout = env.rollout(EPISODE_STEPS, policy=policy)
            group = next(iter(env.group_map))
            returns.append(float(rollout["next", group, "reward"][..., 0, 0].sum()))  # agents share it
    return sum(returns) / len(returns)


def _last_fifth_mean(values: list) -> float:
    if not values:
        raise RuntimeError("a phase of training finished no episode")
    tail = values[-max(1, len(values) // 5):]
    return sum(tail) / len(tail)


def main(argv=None) -> dict:
    args = parse(build_parser(), argv)
    batches = -(-args.frames // FRAMES_PER_BATCH)  # whole rollouts
    if args.frames < 1:
        build_parser().error("--frames must be positive")
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)  # small networks: one thread is faster, and leaves cores to the env
    # the env resets once before collecting (its episode 0, no steps), then every 100 steps
    fault_episode = batches * FRAMES_PER_BATCH // EPISODE_STEPS // 2 + 1
    fault = f"dead({LEG}, start_episode={fault_episode})"
    env = make_env(args.partition, [fault], seed=args.seed)
    groups = list(env.group_map)
    print(f"faulty ant {args.partition}: groups {', '.join(f'{g} ({len(a)} agents)' for g, a in env.group_map.items())};"
          f" {fault}")

    modules = {group: group_modules(env, group) for group in groups}
    policy = TensorDictSequential(*(actor for actor, _ in modules.values()))
    losses = {}
    for group, (actor, critic) in modules.items():
        loss = ClipPPOLoss(actor_network=actor, critic_network=critic, clip_epsilon=CLIP, entropy_coeff=ENTROPY,
                           normalize_advantage=False)
        loss.set_keys(reward=(group, "reward"), action=(group, "action"), sample_log_prob=(group, "sample_log_prob"),
                      value=(group, "state_value"), done=(group, "done"), terminated=(group, "terminated"))
        loss.make_value_estimator(ValueEstimators.GAE, gamma=GAMMA, lmbda=LAMBDA)
        losses[group] = loss
    optimisers = {group: torch.optim.Adam(loss.parameters(), LR) for group, loss in losses.items()}
    collector = Collector(env, policy, frames_per_batch=FRAMES_PER_BATCH,
                                  total_frames=batches * FRAMES_PER_BATCH)
    buffer = ReplayBuffer(storage=LazyTensorStorage(FRAMES_PER_BATCH), sampler=SamplerWithoutReplacement(),
                          batch_size=MINIBATCH)

    returns, faulty = [], []
    frames = 0
    for data in collector:
        frames += data.numel()
        for group in groups:
            # the env's done (all agents end together) as every agent's, in the shape of its reward
            shape = data.get_item_shape(("next", group, "reward"))
            data.set(("next", group, "done"), data.get(("next", "done")).unsqueeze(-1).expand(shape))
            data.set(("next", group, "terminated"), data.get(("next", "terminated")).unsqueeze(-1).expand(shape))
        # each finished episode: its return and whether the fault acted at its last step
        ended = data["next", "done"].squeeze(-1)
        returns += data["next", groups[0], "episode_reward"][ended][:, 0, 0].tolist()  # agents share it
        faulty += torch.stack([data["next", g, "info", "fault_mask"][ended].flatten(1).any(1) for g in groups]
                              ).any(0).tolist()
        for group in groups:
            with torch.no_grad():
                losses[group].value_estimator(data, params=losses[group].critic_network_params,
                                              target_params=losses[group].target_critic_network_params)
        buffer.extend(data.reshape(-1))
        for _ in range(EPOCHS):
            for _ in range(FRAMES_PER_BATCH // MINIBATCH):
                sample = buffer.sample()
                for group in groups:
                    terms = losses[group](sample)
                    loss = terms["loss_objective"] + terms["loss_critic"] + terms["loss_entropy"]
                    loss.backward()
                    torch.nn.utils.clip_grad_norm_(losses[group].parameters(), MAX_GRAD_NORM)
                    optimisers[group].step()
                    optimisers[group].zero_grad()
        collector.update_policy_weights_()
    collector.shutdown()

    before = [r for r, f in zip(returns, faulty) if not f]
    after = [r for r, f in zip(returns, faulty) if f]
    result = {
        "fault": fault, "groups": {g: list(a) for g, a in env.group_map.items()}, "frames": frames,
        "train_episodes": {"healthy": len(before), "faulty": len(after)},
        "train_before_fault": _last_fifth_mean(before), "train_after_fault": _last_fifth_mean(after),
        "eval_healthy": evaluate(policy, args.partition, [], args.episodes, args.seed + 1000),
        "eval_faulty": evaluate(policy, args.partition, [f"dead({LEG})"], args.episodes, args.seed + 1000),
    }
    print(f"training return (last fifth of each phase): before the fault {result['train_before_fault']:.2f}, "
          f"with {LEG} dead {result['train_after_fault']:.2f}")
    print(f"evaluation over {args.episodes} episodes: healthy {result['eval_healthy']:.2f}, "
          f"{LEG} dead {result['eval_faulty']:.2f}")
    if args.robustness:
        from baselines import robustness

        scored = robustness.tensordict_policy(policy, env.group_map, name="torchrl_mappo")
        cfg = robustness.env_config(args.partition, "PAPER_R2")
        cfg.env_kwargs["observation_dtype"] = "float32"  # as the policy was trained
        record = robustness.run([scored], split="test", episodes=args.episodes, seed=args.seed + 2000, env_cfg=cfg,
                                out=args.robustness)["policies"][0]
        result["robustness_score"] = record["score"]
    return result


if __name__ == "__main__":
    main()
