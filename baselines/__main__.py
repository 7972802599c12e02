"""Command line: ``python -m baselines train|evaluate|plot ...`` (console script ``faultyrobots``).

Examples::

    python -m baselines train --algo ppo --env-id faulty_ant-v0 --preset PAPER_R2 \\
        --env-kwargs '{"partition": "4x2"}' --total-timesteps 200000 \\
        --trainer-faults "episode=300:dead(leg_1)" --eval-faults "dead(leg_1)" --eval-faults none
    python -m baselines evaluate runs/<run>/checkpoints/final.zip --episodes 10 --faults "dead(leg_1)"
    python -m baselines plot runs/<run seed 0> runs/<run seed 1> --out curve.png
    python -m baselines train --algo ppo --env-id soccer_twos-v0 --self-play --save-steps 20000
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from baselines.common.config import EnvConfig, RunConfig, add_arguments, from_dict, from_namespace
from baselines.common.selfplay import SelfPlayConfig

ALGOS = {
    "ppo": ("baselines.ppo", "PPOConfig"),
    "a2c": ("baselines.a2c", "A2CConfig"),
    "maddpg": ("baselines.maddpg", "MADDPGConfig"),
    "mqf": ("baselines.mqf", "MQFConfig"),
}
OFF_POLICY = ("maddpg", "mqf")


def _algo(name: str):
    import importlib

    if name not in ALGOS:
        raise SystemExit(f"Unknown --algo {name!r}; valid: {', '.join(ALGOS)}")
    module_name, config_name = ALGOS[name]
    module = importlib.import_module(module_name)
    return module, getattr(module, config_name)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(prog="python -m baselines", description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)

    algo_name = "ppo"
    if "--algo" in argv and argv.index("--algo") + 1 < len(argv):
        algo_name = argv[argv.index("--algo") + 1]
    train = commands.add_parser("train", help="train a baseline", formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    train.add_argument("--algo", default="ppo", choices=sorted(ALGOS), help="algorithm")
    module, config_cls = _algo(algo_name if algo_name in ALGOS else "ppo")
    add_arguments(train.add_argument_group(f"{algo_name} hyperparameters"), config_cls, prefix="algo_")
    add_arguments(train.add_argument_group("env"), EnvConfig, prefix="")
    add_arguments(train.add_argument_group("run"), RunConfig, prefix="")
    add_arguments(train.add_argument_group("self-play (soccer)"), SelfPlayConfig, prefix="")

    evaluate = commands.add_parser("evaluate", help="evaluate a checkpoint under fault conditions")
    evaluate.add_argument("checkpoint", help="a checkpoint .zip from a run's checkpoints/")
    evaluate.add_argument("--episodes", type=int, default=10)
    evaluate.add_argument("--faults", action="append", default=None,
                          help="a ';'-separated fault list per condition, 'none' for healthy (repeatable)")
    evaluate.add_argument("--seed", type=int, default=0)

    plot = commands.add_parser("plot", help="learning curve (mean and spread over runs, fault marked)")
    plot.add_argument("runs", nargs="+", help="run directories (e.g. one per seed)")
    plot.add_argument("--out", default="learning_curve.png")
    plot.add_argument("--title", default="")

    args = parser.parse_args(argv)
    if args.command == "train":
        algo_cfg = from_namespace(config_cls, args, prefix="algo_")
        env_cfg, run_cfg = from_namespace(EnvConfig, args), from_namespace(RunConfig, args)
        if args.algo in OFF_POLICY:
            from baselines.common.off_runner import train_off_policy

            if args.self_play:
                raise SystemExit(f"--self-play is for the SB3 baselines (ppo, a2c), not {args.algo}")
            run_dir = train_off_policy(args.algo, module, algo_cfg, env_cfg, run_cfg)
        else:
            run_dir = module.train(algo_cfg, env_cfg, run_cfg, from_namespace(SelfPlayConfig, args))
        print(open(os.path.join(run_dir, "summary.txt")).read(), end="")
        return 0
    if args.command == "evaluate":
        return _evaluate(args)
    from baselines.common.plots import learning_curve

    print(f"wrote {learning_curve(args.runs, args.out, args.title)}")
    return 0


def _evaluate(args) -> int:
    from baselines.common.sb3_runner import make_venv
    from baselines.common.training import evaluate, parse_conditions

    run_dir = os.path.dirname(os.path.dirname(os.path.abspath(args.checkpoint)))
    with open(os.path.join(run_dir, "config.json")) as f:
        config = json.load(f)
    env_cfg = from_dict(EnvConfig, config["EnvConfig"])
    if config["algo"] in OFF_POLICY:
        from baselines.common.offpolicy import OffPolicyModel

        module, _ = _algo(config["algo"])
        model = OffPolicyModel(module.load_learner(args.checkpoint), None)
    else:
        import stable_baselines3

        from baselines.common.independent import Team, is_team_checkpoint

        algo_cls = getattr(stable_baselines3, {"ppo": "PPO", "a2c": "A2C"}[config["algo"]])
        if is_team_checkpoint(args.checkpoint):
            model = Team.load(algo_cls, args.checkpoint, device="cpu")
        else:
            model = algo_cls.load(args.checkpoint, device="cpu")
    conditions = parse_conditions(args.faults or ["none"])
    results = evaluate(model, lambda f: make_venv(env_cfg, f, n_envs=1, processes=False, monitor=False),
                       conditions, args.episodes, args.seed)
    for r in results:
        print(f"[{r['condition']}] mean return {r['mean_return']:.3f} ± {r['std_return']:.3f} over {r['episodes']} episodes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
