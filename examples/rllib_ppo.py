"""RLlib's multi-agent PPO on faulty ant (or soccer twos), a leg dying halfway.

RLlib (Ray 2.4x+, its new API stack) reads a PettingZoo ``ParallelEnv`` through
``ParallelPettingZooEnv``. Its agents map to *modules* (policies): one module shared by every
agent (``--policies shared``) or one per agent (``--policies per-agent``). A shared module needs
one observation space for all its agents: 8x1's hips and ankles see 29 and 32 values, so the env
is made with ``pad_observations=True`` (zero-padded to 32, as SuperSuit's ``pad_observations_v0``).
Observations are float32 (``observation_dtype``) for the torch modules.

The front-left leg's motors die halfway through training by a schedule of the env
(``dead(leg_1, start_episode=N)``; each env copy counts its own episodes); each iteration's
return is printed: RLlib's ``episode_return_mean`` sums every agent's reward, so it is divided by
the agents (they share faulty ant's reward) to read as the env's return. On soccer (``--env soccer``) the team rewards of the two sides cancel in
RLlib's ``episode_return_mean`` (it sums every agent's reward), so the per-module returns are
printed instead.

RLlib pins ``gymnasium==1.2.2``: install it in an environment of its own (``make test-rllib``
builds ``.venv-rllib``)::

    python examples/rllib_ppo.py [--env ant] [--partition 4x2] [--policies shared] [--iterations 10]
"""

from __future__ import annotations

import argparse

from _tiny import add_tiny, parse  # --tiny: the example's run of seconds (examples/_tiny.py)

import pz_faultyrobots
from pz_faultyrobots.faulty_ant_v0 import PAPER_R2

LEG = "leg_1"  # front left
ENV_STEPS = {"ant": PAPER_R2["max_cycles"], "soccer": 400}  # episode lengths
BATCH_EPISODES = 8  # episodes per training batch


def env_kwargs(env: str, partition: str, faults=()) -> tuple[str, dict]:
    """The env id and keyword arguments of ``--env``."""
    if env == "soccer":
        return "soccer_twos-v0", dict(obs_type="vector", reward_mode="team", max_cycles=ENV_STEPS["soccer"],
                                      shaping=("ball_to_goal", "approach_ball"), faults=list(faults))
    return "faulty_ant-v0", dict(partition=partition, faults=list(faults), observation_dtype="float32",
                                 pad_observations=True, **PAPER_R2)


def build(env: str, partition: str, policies: str, faults, seed: int):
    """The RLlib PPO algorithm on the env (its config built into an ``Algorithm``), its module
    ids and the env's agents."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
    from ray.tune.registry import register_env

    env_id, kwargs = env_kwargs(env, partition, faults)
    register_env("faultyrobots", lambda config: ParallelPettingZooEnv(pz_faultyrobots.make(env_id, **config)))
    agents = pz_faultyrobots.make(env_id, **kwargs).possible_agents
    modules = ["shared"] if policies == "shared" else list(agents)
    batch = BATCH_EPISODES * ENV_STEPS[env]
    config = (
        PPOConfig()
        .environment("faultyrobots", env_config=kwargs)
        .env_runners(num_env_runners=0, num_envs_per_env_runner=1)
        .multi_agent(
            policies=set(modules),
            policy_mapping_fn=(lambda agent_id, episode, **kw: "shared") if policies == "shared"
            else (lambda agent_id, episode, **kw: agent_id),
        )
        .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={m: RLModuleSpec() for m in modules}))
        .training(train_batch_size_per_learner=batch, minibatch_size=min(batch, 256), num_epochs=5, lr=3e-4)
        .debugging(seed=seed)
    )
    return config.build_algo(), modules, agents


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--env", default="ant", choices=["ant", "soccer"], help="the env")
    parser.add_argument("--partition", default="4x2", choices=["2x4", "2x4d", "4x2", "8x1"], help="the ant's agent partition")
    parser.add_argument("--policies", default="shared", choices=["shared", "per-agent"], help="one policy for all agents or one per agent")
    parser.add_argument("--iterations", type=int, default=10, help="training iterations (batches)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the networks, the envs and the faults")
    add_tiny(parser, iterations=2)
    args = parse(parser, argv)
    if args.iterations < 1:
        parser.error("--iterations must be at least 1")
    import ray

    # the leg dies halfway through the batches' episodes (episode 0 is the runner's first reset)
    fault = f"dead({LEG}, start_episode={args.iterations * BATCH_EPISODES // 2 + 1})" if args.env == "ant" else None
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False, ignore_reinit_error=True)
    try:
        algo, modules, agents = build(args.env, args.partition, args.policies, [fault] if fault else [], args.seed)
        print(f"RLlib PPO on {args.env} {args.partition if args.env == 'ant' else ''}: modules {modules}"
              + (f"; {fault}" if fault else ""))
        history = []
        for iteration in range(args.iterations):
            runners = algo.train()["env_runners"]
            per_module = {m: float(r) for m, r in runners.get("module_episode_returns_mean", {}).items()}
            history.append({"return": float(runners.get("episode_return_mean", float("nan"))) / len(agents),
                            "module_returns": per_module,
                            "env_steps": int(runners.get("num_env_steps_sampled_lifetime", 0))})
            shown = f"{history[-1]['return']:.2f}" if args.env == "ant" else \
                ", ".join(f"{m} {r:.3f}" for m, r in per_module.items())
            print(f"iteration {iteration + 1}: {history[-1]['env_steps']} env steps, return {shown}")
        algo.stop()
    finally:
        ray.shutdown()
    return {"fault": fault, "modules": modules, "history": history}


if __name__ == "__main__":
    main()
