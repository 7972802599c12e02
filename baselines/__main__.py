"""Command line: ``python -m baselines train|evaluate|watch|plot|experiment|report|tournament ...`` (console script
``faultyrobots``).

Examples::

    python -m baselines train --algo ppo --env-id faulty_ant-v0 --preset PAPER_R2 \\
        --env-kwargs '{"partition": "4x2"}' --total-timesteps 500000 \\
        --trainer-faults "episode=300:dead(leg_1)" --eval-faults "dead(leg_1)" --eval-faults none
    python -m baselines train --algo=mqf --algo-batch-size 128 --preset PAPER_R2
    python -m baselines train --algo mqf --help         # the options of one algorithm
    python -m baselines evaluate runs/<run>/checkpoints/final.zip --episodes 10 --faults "dead(leg_1)"
    python -m baselines watch runs/<run>/checkpoints/final.zip --faults none --faults "dead(leg_1)"
    python -m baselines plot runs/<run seed 0> runs/<run seed 1> --out curve.png
    python -m baselines train --algo ppo --env-id soccer_twos-v0 --self-play --save-steps 20000
    python -m baselines experiment malfunction --algos happo mqf --seeds 0 1 2 3 4   # on Ray Tune
    python -m baselines report experiments/malfunction
    python -m baselines tournament scripted random runs/<soccer run> --games 20

A mistake in the options prints one line saying what is valid; ``--debug`` shows the traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import json
import os
import sys
import typing

ALGOS = {
    "ppo": ("baselines.ppo", "PPOConfig"),
    "a2c": ("baselines.a2c", "A2CConfig"),
    "maddpg": ("baselines.maddpg", "MADDPGConfig"),
    "mqf": ("baselines.mqf", "MQFConfig"),
    "maac": ("baselines.maac", "MAACConfig"),
    "mappo": ("baselines.mappo", "MAPPOConfig"),
    "happo": ("baselines.happo", "HAPPOConfig"),
    "hatrpo": ("baselines.hatrpo", "HATRPOConfig"),
}
EXTRA = "pip install torch==2.13.0 && pip install 'pz_faultyrobots[baselines]'"


class UserError(Exception):
    """A mistake of the user's: printed as one line."""


class Parser(argparse.ArgumentParser):
    """argparse, with errors as one line (the message and where to look) instead of the usage."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _module(name: str):
    module_name, config_name = ALGOS[name]
    module = importlib.import_module(module_name)
    return module, getattr(module, config_name)


def _config(name: str):
    """The config dataclass of algorithm ``name``: from :mod:`baselines.common.config` where it is
    defined there (the parser then imports no learner, nor torch), else from its module."""
    from baselines.common import config

    return getattr(config, ALGOS[name][1], None) or _module(name)[1]


def _parse_value(kind, option: str):
    """The ``type=`` of an option: converts and names the option and the expected form on error."""
    origin = typing.get_origin(kind) or kind

    def parse(text: str):
        if origin is dict:
            try:
                value = json.loads(text)
            except json.JSONDecodeError as error:
                raise argparse.ArgumentTypeError(f"{option} expects a JSON object, got {text!r} ({error})") from None
            if not isinstance(value, dict):
                raise argparse.ArgumentTypeError(f"{option} expects a JSON object like '{{\"partition\": \"4x2\"}}', "
                                                 f"got {text!r}")
            return value
        try:
            return origin(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{option} expects {'a whole number' if origin is int else 'a number'}"
                                             f", got {text!r}") from None

    return parse


def _add_config(group, config_cls, prefix: str = "", also: dict | None = None, only=None, hidden=False) -> None:
    """One option per field of ``config_cls`` (``only``: those names), all defaulting to ``None``
    (so what was given on the command line is known); the help shows the default (``also``:
    the algorithms sharing the option and their defaults, instead)."""
    hints = typing.get_type_hints(config_cls)
    for field in dataclasses.fields(config_cls):
        if only is not None and field.name not in only:
            continue
        name = "--" + (prefix + field.name).replace("_", "-")
        kind = hints[field.name]
        default = field.default if field.default is not dataclasses.MISSING else field.default_factory()
        note = (also or {}).get(field.name)
        if note is None and not isinstance(default, (list, dict)):
            note = f"default: {default!r}"
        help_text = field.metadata.get("help", "") + (f" ({note})" if note else "")
        if hidden:
            help_text = argparse.SUPPRESS
        dest = prefix + field.name
        if kind is bool:
            group.add_argument(name, dest=dest, action=argparse.BooleanOptionalAction, default=None, help=help_text)
        elif typing.get_origin(kind) is list or kind is list:
            group.add_argument(name, dest=dest, action="append", default=None,
                               help=help_text if hidden else f"{help_text} (repeatable)")
        else:
            group.add_argument(name, dest=dest, default=None, type=_parse_value(kind, name), metavar=field.name.upper(),
                               help=help_text)


def _build(config_cls, namespace, prefix: str = "", given: set | None = None):
    """``config_cls`` from the options given (the rest at their defaults); records them in ``given``."""
    values = {}
    for field in dataclasses.fields(config_cls):
        value = getattr(namespace, prefix + field.name, None)
        if value is not None:
            values[field.name] = value
            if given is not None:
                given.add(f"{config_cls.__name__}.{field.name}")
    return config_cls(**values)


def _algo_options(names):
    """For the algorithms ``names``: which algorithm's group shows each option, and the help
    suffix naming every algorithm's default where they differ."""
    fields: dict[str, list] = {}
    for name in names:
        for field in dataclasses.fields(_config(name)):
            default = field.default if field.default is not dataclasses.MISSING else field.default_factory()
            fields.setdefault(field.name, []).append((name, default))
    owners = {f: entries[0][0] for f, entries in fields.items()}
    also = {}
    for f, entries in fields.items():
        algos = ", ".join(a for a, _ in entries)
        if len({repr(d) for _, d in entries}) > 1:
            also[f] = f"{algos}; default: " + ", ".join(f"{a} {d!r}" for a, d in entries)
        elif len(entries) > 1:
            also[f] = f"{algos}; default: {entries[0][1]!r}"
    return fields, owners, also


def _train_parser(commands, parents, chosen: str | None, options: bool = True):
    """The ``train`` command; without ``options`` (another command is parsed) only its name and
    help, for the list of commands: its options read every algorithm's config."""
    train = commands.add_parser("train", parents=parents, help="train a baseline",
                                description="Train a baseline. Every option of every algorithm is listed; "
                                            "'train --algo NAME --help' lists one algorithm's.")
    if not options:
        return train, {}
    from baselines.common.config import EnvConfig, RunConfig, SelfPlayConfig

    train.add_argument("--algo", default="ppo", choices=sorted(ALGOS), help="algorithm (default: ppo)")
    fields, owners, also = _algo_options(list(ALGOS))
    if chosen in ALGOS:  # its options only, with its own defaults; the others parse but stay out of the help
        config_cls = _config(chosen)
        own = {f.name for f in dataclasses.fields(config_cls)}
        _add_config(train.add_argument_group(f"{chosen} hyperparameters"), config_cls, prefix="algo_")
        for name in ALGOS:
            other = _config(name)
            hidden = {f.name for f in dataclasses.fields(other) if f.name not in own and owners[f.name] == name}
            _add_config(train, other, prefix="algo_", only=hidden, hidden=True)
    else:
        for name in ALGOS:
            config_cls = _config(name)
            group = train.add_argument_group(f"{name} hyperparameters (--algo {name})")
            _add_config(group, config_cls, prefix="algo_", also=also,
                        only={f.name for f in dataclasses.fields(config_cls) if owners[f.name] == name})
    _add_config(train.add_argument_group("env"), EnvConfig)
    _add_config(train.add_argument_group("run"), RunConfig)
    _add_config(train.add_argument_group("soccer: self-play (every learner with actors) and the kickoff curriculum"),
                SelfPlayConfig)
    return train, fields


def _pre_algo(argv) -> str | None:
    """The ``--algo`` of a ``train`` command line (``--algo mqf`` or ``--algo=mqf``), if given."""
    if not argv or argv[0] != "train":
        return None
    pre = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    pre.add_argument("--algo")
    known, _ = pre.parse_known_args(argv[1:])
    return known.algo


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    try:
        return _main(argv)
    except (UserError, ValueError, TypeError, OSError, MemoryError, RuntimeError) as error:
        line = _one_line(error)
        if debug or line is None:
            raise
        print(f"error: {line}", file=sys.stderr)
        return 2
    except ImportError as error:
        if debug:
            raise
        print(f"error: {error.name or error} is not installed; the baselines need their extra: {EXTRA}",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except SystemExit as exit_:  # argparse: --help (0) or a usage error, already printed (2)
        return exit_.code if isinstance(exit_.code, int) else 2


def _one_line(error: BaseException) -> str | None:
    """The one line a user sees for ``error``; ``None`` for an error that is not the user's (a
    bug, shown with its traceback). A dead or hung env worker (``WorkerError``) is one line."""
    worker_error = getattr(sys.modules.get("pz_faultyrobots.wrappers.sb3"), "WorkerError", None)
    out_of_memory = isinstance(error, MemoryError) or (  # torch's allocator raises a RuntimeError
        isinstance(error, RuntimeError) and "allocate" in str(error) and "memory" in str(error))
    if isinstance(error, RuntimeError) and not out_of_memory and not (
            worker_error is not None and isinstance(error, worker_error)):
        return None
    if out_of_memory:
        text = "out of memory" + (f" ({error})" if str(error) else "")
    elif isinstance(error, OSError) and error.strerror:
        text = error.strerror + (f": {error.filename}" if error.filename else "")
    else:
        text = str(error) or type(error).__name__
    return " ".join(text.split())


def _main(argv) -> int:
    common = Parser(add_help=False)
    common.add_argument("--debug", action="store_true", help="show the traceback of an error")
    parser = Parser(prog="python -m baselines", description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    chosen = _pre_algo(argv)
    if chosen is not None and chosen not in ALGOS:
        raise UserError(f"unknown --algo {chosen!r}; valid: {', '.join(ALGOS)}")
    # the command is the first word (the only options before it are -h and --help): train's options
    # are built only for train, so that the other commands and their --help import no learner
    command = next((a for a in argv if not a.startswith("-")), None)
    _, fields = _train_parser(commands, [common], chosen, options=command == "train")

    evaluate = commands.add_parser("evaluate", parents=[common], help="evaluate a checkpoint under fault conditions")
    evaluate.add_argument("checkpoint", help="a checkpoint .zip from a run's checkpoints/")
    evaluate.add_argument("--episodes", type=_parse_value(int, "--episodes"), default=10)
    evaluate.add_argument("--faults", action="append", default=None,
                          help="a ';'-separated fault list per condition, 'none' for healthy (repeatable)")
    evaluate.add_argument("--seed", type=_parse_value(int, "--seed"), default=0)
    evaluate.add_argument("--device", default="cpu", help="torch device: cpu, cuda or auto")

    watch = commands.add_parser("watch", parents=[common], help="write a video of a checkpoint's policy, healthy "
                                                                 "and under faults")
    watch.add_argument("checkpoint", help="a checkpoint .zip from a run's checkpoints/")
    watch.add_argument("--faults", action="append", default=None,
                       help="a ';'-separated fault list per video, 'none' for healthy (repeatable; default: none)")
    watch.add_argument("--steps", type=_parse_value(int, "--steps"), default=300, help="steps per video at most")
    watch.add_argument("--seed", type=_parse_value(int, "--seed"), default=0)
    watch.add_argument("--size", type=_parse_value(int, "--size"), nargs=2, default=[480, 360], metavar=("W", "H"))
    watch.add_argument("--out", default="", help="output directory (default: runs/watch__<time>)")

    plot = commands.add_parser("plot", parents=[common], help="learning curves (mean and spread per algorithm, "
                                                               "faults marked)")
    plot.add_argument("runs", nargs="+", help="run directories (e.g. one per seed and algorithm)")
    plot.add_argument("--out", default="learning_curve.png")
    plot.add_argument("--title", default="")
    plot.add_argument("--metric", default="", help="return, length, goal_difference or win_rate "
                                                   "(default: goal_difference for soccer, else return)")

    from baselines.experiment import ALGOS as EXPERIMENT_ALGOS
    from baselines.experiment import BUDGETS, DEFAULT_ALGOS, DEFAULT_SEEDS, EXPERIMENTS

    experiment = commands.add_parser(
        "experiment", parents=[common], help="run one of report 001's experiments on Ray Tune (resumable)",
        description="Run an experiment's trials (algorithm x condition x seed) on Ray Tune, skipping finished "
                    "ones, then write its report. Trials are shared between experiments under one --root.")
    experiment.add_argument("name", choices=EXPERIMENTS + ("all",), help="the experiment ('all': the five)")
    experiment.add_argument("--budget", default="cpu", choices=sorted(BUDGETS),
                            help="cpu (default): T=60k env steps, faults at 20k and 40k, transfer 20k; paper: "
                                 "report 001's 3M steps before the fault")
    experiment.add_argument("--algos", nargs="+", default=list(DEFAULT_ALGOS), choices=EXPERIMENT_ALGOS,
                            metavar="ALGO", help=f"learners (default: {' '.join(DEFAULT_ALGOS)}; valid: "
                                                 f"{', '.join(EXPERIMENT_ALGOS)})")
    experiment.add_argument("--seeds", nargs="+", type=_parse_value(int, "--seeds"), default=list(DEFAULT_SEEDS))
    experiment.add_argument("--steps", type=_parse_value(int, "--steps"), default=None,
                            help="T instead of the budget's (faults at T/3 and 2T/3, transfer T/3)")
    experiment.add_argument("--fault-steps", nargs="+", type=_parse_value(int, "--fault-steps"), default=None,
                            metavar="N", help="fault times instead of T/3 and 2T/3 (with --steps; multiples of 400)")
    experiment.add_argument("--transfer-steps", type=_parse_value(int, "--transfer-steps"), default=None,
                            help="the transfer runs' length instead of T/3 (with --steps)")
    experiment.add_argument("--eval-every", type=_parse_value(int, "--eval-every"), default=None,
                            help="env steps between the trials' matched evaluations (a multiple of 400, or of one "
                                 "rollout of the copies with --backend warp; 0: none; default: the budget's)")
    experiment.add_argument("--backend", default="mujoco", choices=("mujoco", "warp"),
                            help="what the trials train on: mujoco (default: 4 C MuJoCo copies, one CPU each) or warp "
                                 "(--copies MuJoCo Warp copies and the learner on --device; mappo, happo, hatrpo; "
                                 "every step count a multiple of one rollout of the copies)")
    experiment.add_argument("--copies", type=_parse_value(int, "--copies"), default=None,
                            help="MuJoCo Warp copies per trial (--backend warp; default 4096)")
    experiment.add_argument("--rollout-steps", type=_parse_value(int, "--rollout-steps"), default=0,
                            help="steps of the copies between updates of a warp trial (default 0: the learner's "
                                 "n_steps, 200); part of the trial's identity")
    experiment.add_argument("--device", default=None,
                            help="where warp trials train: cuda (default), cuda:N, auto or cpu (Warp's CPU kernels)")
    experiment.add_argument("--gpus-per-trial", type=_parse_value(float, "--gpus-per-trial"), default=None,
                            help="Ray GPUs a warp trial on cuda reserves (default 1; 0.25: four trials share a GPU)")
    experiment.add_argument("--root", default="experiments", help="where trials and reports go (default: experiments)")
    experiment.add_argument("--address", default="", help="a Ray cluster to run on (default: a local Ray)")
    experiment.add_argument("--jobs", type=_parse_value(int, "--jobs"), default=0,
                            help="trials at once on this machine (default: one per CPU core)")
    experiment.add_argument("--archive", default="",
                            help="a .tar.gz of the done trials' records, read into --root first and rewritten as "
                                 "trials finish: carries an experiment to another machine or sitting")
    experiment.add_argument("--wait", action="store_true",
                            help="if another command uses --root, wait for it to finish (default: say so and exit 2)")
    experiment.add_argument("--no-report", dest="write_report", action="store_false",
                            help="do not write the report at the end")

    report = commands.add_parser("report", parents=[common], help="write an experiment's report.md and figures")
    report.add_argument("dir", help="an experiment directory (<root>/<name>) or the root of several")
    report.add_argument("--window", type=_parse_value(int, "--window"), default=40,
                        help="episodes per window of the metrics (default: 40, 10 per env copy)")
    report.add_argument("--out", default=None,
                        help="also copy the report(s) and figures here, e.g. docs/results/experiments_cpu")

    tournament = commands.add_parser(
        "tournament", parents=[common], help="soccer twos: every pair of teams plays seeded games on both sides",
        description="Teams: scripted, random, checkpoints (.zip) or run directories (their final checkpoint). "
                    "Writes games.csv, tournament.md (standings with Wilson intervals, pairings, OpenSkill "
                    "ratings), win_rates.png and a video of each pairing's first game.")
    tournament.add_argument("teams", nargs="+", help="two or more teams")
    tournament.add_argument("--games", type=_parse_value(int, "--games"), default=10,
                            help="games per pairing and side (default: 10)")
    tournament.add_argument("--seed", type=_parse_value(int, "--seed"), default=0)
    tournament.add_argument("--max-cycles", type=_parse_value(int, "--max-cycles"), default=400,
                            help="decisions per game before it is a draw (default: 400)")
    tournament.add_argument("--faults", action="append", default=None,
                            help="faults in every game, e.g. 'dead(blue_striker)' (each team plays both sides)")
    tournament.add_argument("--jobs", type=_parse_value(int, "--jobs"), default=0,
                            help="processes playing games (default: one per CPU core)")
    tournament.add_argument("--out", default="", help="output directory (default: runs/tournament__<time>)")
    tournament.add_argument("--no-video", dest="video", action="store_false")

    robustness = commands.add_parser(
        "robustness", parents=[common], help="score policies against a fixed fault suite (the robustness benchmark)",
        description="Each policy's deterministic return under every condition of a versioned fault suite, on the "
                    "same episode seeds as its healthy return; its robustness score (the IQM over the held-out test "
                    "split of return / healthy return); with --worst-case, the worst fault or pair within a severity "
                    "budget. Writes <out>/robustness.json, figures and robustness.md.")
    robustness.add_argument("policies", nargs="+", metavar="POLICY",
                            help="a checkpoint .zip, pretrained:<name>, an SB3 model .zip, or module:function / "
                                 "file.py:function (a callable {agent: (copies, obs)} -> {agent: (copies, act)})")
    robustness.add_argument("--suite", default="standard", help="the fault suite (default: standard)")
    robustness.add_argument("--suite-version", default=None, help="the suite's version (default: its newest)")
    robustness.add_argument("--split", default="all", choices=("all", "train", "test"),
                            help="the suite's conditions to play (default: all; the score is the test split's)")
    robustness.add_argument("--condition", action="append", default=None, metavar="FAULTS",
                            help="play this ';'-separated fault list instead of the suite (repeatable): replays a "
                                 "worst case with the same numbers")
    robustness.add_argument("--episodes", type=_parse_value(int, "--episodes"), default=10,
                            help="episodes per condition, each on its own state seed (default: 10)")
    robustness.add_argument("--seed", type=_parse_value(int, "--seed"), default=0)
    robustness.add_argument("--worst-case", type=_parse_value(float, "--worst-case"), default=None, metavar="BUDGET",
                            help="also search the worst fault or pair of faults of severity score <= BUDGET "
                                 "(1: a lost leg; grid, then CMA-ES)")
    robustness.add_argument("--worst-episodes", type=_parse_value(int, "--worst-episodes"), default=5,
                            help="episodes per candidate of the worst-case search (default: 5)")
    robustness.add_argument("--partition", default=None, help="env of a callable or plain SB3 policy: 2x4, 2x4d, "
                                                              "4x2 (default), 8x1")
    robustness.add_argument("--preset", default=None, help="its reward preset: PAPER_R2 (default), PAPER_R1, none")
    robustness.add_argument("--max-cycles", type=_parse_value(int, "--max-cycles"), default=None,
                            help="its episode length (default: the preset's)")
    robustness.add_argument("--threads", type=_parse_value(int, "--threads"), default=1,
                            help="threads stepping the batched copies' physics (default: 1)")
    robustness.add_argument("--out", default="", help="output directory (default: runs/robustness__<time>)")

    marl_eval = commands.add_parser(
        "marl-eval", parents=[common], help="export runs, experiments and robustness.json files as marl-eval JSON",
        description="marl-eval's raw-data JSON (environment/task/algorithm/run_k/step_i), which BenchMARL's and "
                    "Mava's tooling read: a run directory's evaluations, each condition its own task; an "
                    "experiment's trials (its root or its --archive), each arm its own task and each seed a run; "
                    "a robustness.json's conditions as tasks.")
    marl_eval.add_argument("sources", nargs="+", metavar="SOURCE",
                           help="run directories, experiment roots or archives (.tar.gz), robustness.json files")
    marl_eval.add_argument("--out", required=True, help="the JSON file to write")

    args = parser.parse_args(argv)
    if args.command == "marl-eval":
        from baselines.common.config import check_output_file
        from baselines.marl_eval import export

        check_output_file("--out", args.out, (".json",))
        data = export(args.sources, args.out)
        tasks = sum(len(t) for t in data.values())
        print(f"wrote {args.out}: {len(data)} environment(s), {tasks} task(s)")
        return 0
    if args.command == "robustness":
        return _robustness(args)
    if args.command == "tournament":
        return _tournament(args)
    if args.command == "train":
        return _train(args, fields)
    if args.command == "evaluate":
        return _evaluate(args)
    if args.command == "watch":
        return _watch(args)
    if args.command == "experiment":
        return _experiment(args)
    if args.command == "report":
        return _report(args.dir, args.window, args.out)
    from baselines.common.config import check_output_file
    from baselines.common.plots import FIGURE_SUFFIXES, default_metric, learning_curve

    for run in args.runs:
        missing = [f for f in ("config.json", "episodes.csv") if not os.path.isfile(os.path.join(run, f))]
        if not os.path.isdir(run) or missing:
            raise UserError(f"{run} is not a run directory" + (f" (it has no {' or '.join(missing)})"
                                                               if os.path.isdir(run) else ""))
    check_output_file("--out", args.out, FIGURE_SUFFIXES)
    metric = args.metric or default_metric(args.runs)
    print(f"wrote {learning_curve(args.runs, args.out, args.title, metric=metric)}")
    return 0


def _experiments_installed() -> None:
    import importlib.util

    missing = [m for m in ("ray", "rliable") if importlib.util.find_spec(m) is None]
    if missing:
        raise UserError(f"{' and '.join(missing)} not installed; the experiments need their extra: "
                        "pip install 'pz_faultyrobots[experiments]'")


def experiment_setup(args) -> dict:
    """The :class:`~baselines.experiment.Budget` fields of ``--backend``, ``--copies`` and
    ``--rollout-steps`` (none for C MuJoCo: its trials as before); a value out of range, or a
    device option without ``--backend warp``, is a one-line :class:`UserError`."""
    from baselines.experiment import check_setup

    if args.backend == "mujoco":
        given = [name for name, value in (("--copies", args.copies), ("--rollout-steps", args.rollout_steps or None),
                                          ("--device", args.device), ("--gpus-per-trial", args.gpus_per_trial))
                 if value is not None]
        if given:
            raise UserError(f"{', '.join(given)}: --backend warp's options (C MuJoCo trials train 4 copies on one CPU "
                            "each); add --backend warp or leave them out")
        return {}
    setup = {"backend": args.backend, "copies": 4096 if args.copies is None else args.copies,
             "rollout_steps": args.rollout_steps}
    try:
        check_setup(**setup)
    except ValueError as error:
        raise UserError(f"--backend warp: {error}") from None
    return setup


def experiment_budget(args):
    """The :class:`~baselines.experiment.Budget` the experiment command's options name: the named
    budget, ``--steps T`` (its shape scaled, or with ``--fault-steps``/``--transfer-steps`` as
    given) and ``--eval-every``; a value the budget refuses is a one-line :class:`UserError`."""
    from baselines.experiment import BUDGETS, Budget

    budget = BUDGETS[args.budget]
    if (args.fault_steps is not None or args.transfer_steps is not None) and args.steps is None:
        raise UserError("--fault-steps and --transfer-steps need --steps T")
    setup = experiment_setup(args)
    if setup:
        try:
            budget = dataclasses.replace(budget, **setup) if args.steps is None else budget
        except ValueError as error:
            raise UserError(f"budget {args.budget} on --backend warp: {error}; give --steps T (and --fault-steps, "
                            "--transfer-steps) in whole rollouts") from None
    if args.steps is not None:
        try:
            budget = Budget.scaled(args.steps, budget.eval_episodes, name=f"{args.budget}, --steps {args.steps}",
                                   eval_every=budget.eval_every, **setup)
            if args.fault_steps is not None or args.transfer_steps is not None:
                faults = tuple(args.fault_steps) if args.fault_steps is not None else budget.fault_steps
                budget = dataclasses.replace(
                    budget, steps=args.steps, fault_steps=faults,
                    transfer_steps=args.transfer_steps if args.transfer_steps is not None else budget.transfer_steps,
                    name=f"{args.budget}, T {args.steps}, faults {'/'.join(map(str, faults))}")
        except ValueError as error:
            raise UserError(f"budget: {error}") from None
    if args.eval_every is not None and args.eval_every != budget.eval_every:
        try:
            budget = dataclasses.replace(budget, eval_every=args.eval_every,
                                         name=f"{budget.name}, --eval-every {args.eval_every}")
        except ValueError as error:
            raise UserError(f"--eval-every: {error}") from None
    return budget


def _warp_device(args, algos) -> str:
    """The device of an experiment's warp trials (``auto`` resolved), checked with its learners,
    ``--gpus-per-trial`` and MuJoCo Warp's install before any work: one-line :class:`UserError`."""
    from baselines.common.config import check_device, resolve_device
    from baselines.experiment import DEVICE_ALGOS

    others = [a for a in algos if a not in DEVICE_ALGOS]
    if others:
        raise UserError(f"--backend warp trains {', '.join(DEVICE_ALGOS)}; leave out {', '.join(others)} (or use "
                        "--backend mujoco)")
    if args.gpus_per_trial is not None and not args.gpus_per_trial > 0:
        raise UserError(f"--gpus-per-trial must be above 0, got {args.gpus_per_trial}")
    if importlib.util.find_spec("mujoco_warp") is None:
        raise UserError("mujoco_warp is not installed; --backend warp needs its extra: pip install "
                        "'pz_faultyrobots[warp]'")
    device = "cuda" if args.device is None else args.device
    try:
        check_device(device, "--device")
        return str(resolve_device(device))
    except ValueError as error:
        raise UserError(str(error)) from None


def _experiment(args) -> int:
    from baselines.experiment import EXPERIMENTS, run_experiments

    _experiments_installed()
    if args.jobs < 0:
        raise UserError("--jobs must be at least 0 (0: one per CPU core)")
    seeds = list(dict.fromkeys(args.seeds))
    if any(s < 0 for s in seeds):
        raise UserError("--seeds must be non-negative")
    budget = experiment_budget(args)
    algos = list(dict.fromkeys(args.algos))
    device = "cpu"
    if budget.backend == "warp":
        device = _warp_device(args, algos)
    names = list(EXPERIMENTS) if args.name == "all" else [args.name]
    result = run_experiments(names, budget, algos, seeds, args.root, args.address,
                             args.jobs, archive=args.archive, wait=args.wait, device=device,
                             gpus_per_trial=args.gpus_per_trial or 1.0)
    code = 0
    if result["failed"] or result["skipped"]:
        print(f"{len(result['failed'])} trials failed, {len(result['skipped'])} skipped (their parent failed); run "
              "the same command again to retry them", file=sys.stderr)
        code = 1
    if args.write_report:
        _report(args.root if args.name == "all" else os.path.join(args.root, args.name), 40)
    return code


def _robustness(args) -> int:
    import time

    from baselines.common.config import check_output_dir

    for option, value, least in (("--episodes", args.episodes, 1), ("--worst-episodes", args.worst_episodes, 1),
                                 ("--threads", args.threads, 1)):
        if value < least:
            raise UserError(f"{option} must be at least {least}, got {value}")
    _check_seed(args.seed)
    if args.worst_case is not None and not 0 < args.worst_case <= 2:
        raise UserError(f"--worst-case BUDGET must be in (0, 2] (1: a lost leg), got {args.worst_case:g}")
    if args.max_cycles is not None and args.max_cycles < 1:
        raise UserError(f"--max-cycles must be at least 1, got {args.max_cycles}")
    from pz_faultyrobots.suite import suite

    suite(args.suite, args.suite_version, args.split)  # an unknown suite, version or split: one line, now
    env_cfg = None
    if args.partition or args.preset or args.max_cycles or any(":" in p and not p.startswith("pretrained:")
                                                               or p.endswith(".zip") for p in args.policies):
        from baselines.robustness import env_config

        preset = {"none": "", None: "PAPER_R2"}.get(args.preset, args.preset)
        env_cfg = env_config(args.partition or "4x2", preset, args.max_cycles, args.threads)
    from baselines.robustness import run
    from baselines.robustness_render import render

    out = args.out or os.path.join("runs", f"robustness__{time.strftime('%Y%m%d-%H%M%S')}")
    check_output_dir("--out", out)
    result = run(args.policies, args.suite, args.suite_version, args.split, args.condition, args.episodes, args.seed,
                 env_cfg, args.threads, args.worst_case, args.worst_episodes, out)
    if not args.condition:
        print(f"wrote {render(result, out)}")
    return 0


def _tournament(args) -> int:
    import time

    from baselines.common.config import check_output_dir
    from baselines.tournament import run_tournament
    from pz_faultyrobots.faults import parse_faults

    for option, value, least in (("--games", args.games, 1), ("--max-cycles", args.max_cycles, 1),
                                 ("--jobs", args.jobs, 0)):
        if value < least:
            raise UserError(f"{option} must be at least {least}{' (0: one per CPU core)' if least == 0 else ''}, "
                            f"got {value}")
    _check_seed(args.seed)
    if len(args.teams) < 2:
        raise UserError(f"a tournament needs at least two teams, got {args.teams}")
    from baselines.common.config import WORKER_BYTES, check_memory

    jobs = args.jobs or os.cpu_count() or 1
    processes = min(jobs, len(args.teams) * (len(args.teams) - 1) * args.games)
    if processes > 1:
        check_memory([(f"--jobs {jobs} ({processes} processes playing games, of at least {WORKER_BYTES // 10**6} MB "
                       "each)", processes * WORKER_BYTES)])
    faults = [str(f) for f in parse_faults(args.faults)] if args.faults else None
    out = args.out or os.path.join("runs", f"tournament__{time.strftime('%Y%m%d-%H%M%S')}")
    check_output_dir("--out", out)
    if os.path.exists(os.path.join(out, "tournament.md")):
        raise UserError(f"{out} already holds a tournament; choose another --out")
    summary = run_tournament(args.teams, args.games, out, seed=args.seed, max_cycles=args.max_cycles, faults=faults,
                             jobs=args.jobs or os.cpu_count() or 1, video=args.video)
    for row in summary["standings"]:
        rate = "n/a" if row["win_rate"] is None else f"{row['win_rate']:.2f} [{row['win_rate_ci'][0]:.2f}, " \
                                                      f"{row['win_rate_ci'][1]:.2f}]"
        print(f"{row['team']}: {row['wins']}-{row['draws']}-{row['losses']}, win rate over decided games {rate}")
    print(f"wrote {os.path.join(out, 'tournament.md')}")
    return 0


def _report(path: str, window: int, out: str | None = None) -> int:
    from baselines.report import write_report

    _experiments_installed()
    if window < 1:
        raise UserError(f"--window must be at least 1, got {window}")
    if not os.path.exists(path):
        raise UserError(f"{path} does not exist (an experiment directory <root>/<name>, or the root of several)")
    if out:
        from baselines.common.config import check_output_dir

        check_output_dir("--out", out)
    print(f"wrote {write_report(path, window=window, out=out)}" + (f" (copied to {out})" if out else ""))
    return 0


def _train(args, fields) -> int:
    from baselines.common.config import EnvConfig, RunConfig, SelfPlayConfig
    from baselines.common.training import OWN_LEARNERS

    module, config_cls = _module(args.algo)
    own = {f.name for f in dataclasses.fields(config_cls)}
    foreign = [f for f in fields if f not in own and getattr(args, "algo_" + f, None) is not None]
    if foreign:
        owners = {f: ", ".join(a for a, _ in fields[f]) for f in foreign}
        raise UserError("; ".join(f"--algo-{f.replace('_', '-')} is not an option of {args.algo} (it is of "
                                  f"{owners[f]})" for f in foreign))
    given: set[str] = set()
    algo_cfg = _build(config_cls, args, "algo_", given)
    env_cfg, run_cfg = _build(EnvConfig, args, given=given), _build(RunConfig, args, given=given)
    selfplay = _build(SelfPlayConfig, args, given=given)
    if env_cfg.backend == "warp":  # every copy and the learner on --device
        from baselines.common.device_runner import check_device_run, train_on_device

        try:
            check_device_run(args.algo, env_cfg, run_cfg, selfplay)
        except ValueError as error:
            raise UserError(str(error)) from None
        _check_train(args.algo, algo_cfg, env_cfg, run_cfg, selfplay, given)
        run_dir = train_on_device(args.algo, module, algo_cfg, env_cfg, run_cfg, given=given, selfplay=selfplay)
        print(open(os.path.join(run_dir, "summary.txt")).read(), end="")
        return 0
    _check_train(args.algo, algo_cfg, env_cfg, run_cfg, selfplay, given)
    if args.algo in OWN_LEARNERS:  # on the shared collection loop (the others are stable-baselines3's)
        from baselines.common.off_runner import train_off_policy

        run_dir = train_off_policy(args.algo, module, algo_cfg, env_cfg, run_cfg, given=given, selfplay=selfplay)
    else:
        run_dir = module.train(algo_cfg, env_cfg, run_cfg, selfplay, given=given)
    print(open(os.path.join(run_dir, "summary.txt")).read(), end="")
    return 0


def _check_train(algo, algo_cfg, env_cfg, run_cfg, selfplay, given) -> None:
    """The configs of a run against its env (faults, sizes: :func:`~baselines.common.training.check_run`),
    before anything is built: those a resumed run will have, the checkpoint's where not given."""
    from baselines.common.checkpoint import resume
    from baselines.common.training import check_run

    configs = [algo_cfg, env_cfg, run_cfg, selfplay]
    if run_cfg.resume:  # the checkpoint fits (algorithm, env, spaces' kwargs, mode) before its configs are used
        configs, _ = resume(algo, configs, given)
    check_run(*configs)


def _evaluate(args) -> int:
    from baselines.common.config import EnvConfig, check_device, from_dict
    from baselines.common.venvs import make_venv
    from baselines.common.training import evaluate, parse_conditions
    from baselines.policies import load_policy

    if args.episodes < 1:
        raise UserError(f"--episodes must be at least 1, got {args.episodes}")
    _check_seed(args.seed)
    check_device(args.device, "--device")
    conditions = parse_conditions(args.faults or ["none"])
    policy, meta = load_policy(args.checkpoint, device=args.device)
    config = {"algo": meta.get("algo"), "agents": meta.get("agents"), **meta.get("configs", {})}
    env_cfg = from_dict(EnvConfig, config["EnvConfig"])
    agents = config.get("agents")
    _check_conditions(env_cfg, args.faults)
    partial = _partial_team(env_cfg, agents)
    results = evaluate(policy, lambda f: make_venv(env_cfg, f, n_envs=1, processes=False, monitor=False,
                                                   agents=agents if partial else None,
                                                   opponents="random" if partial else None),
                       conditions, args.episodes, args.seed)
    for r in results:
        line = f"[{r['condition']}] mean return {r['mean_return']:.3f} ± {r['std_return']:.3f} over {r['episodes']} episodes"
        if "win_rate" in r:
            line += f"; won {r['wins']}, drew {r['draws']}, lost {r['losses']}; goals {r['goals_for']:.0f}:{r['goals_against']:.0f}"
        print(line)
    return 0


def _check_seed(seed: int, name: str = "--seed") -> None:
    from baselines.common.config import MAX_SEED

    if not 0 <= seed <= MAX_SEED:
        raise UserError(f"{name} must be in [0, {MAX_SEED}], got {seed}")


def _check_conditions(env_cfg, texts) -> None:
    """``--faults`` conditions resolved against the checkpoint's env before any episode is played."""
    import pz_faultyrobots
    from baselines.common.training import check_faults

    env = pz_faultyrobots.make(env_cfg.env_id, **env_cfg.make_kwargs())
    try:
        check_faults(env, env_cfg.make_kwargs().get("faults", ()), conditions=texts or ())
    finally:
        env.close()


def _partial_team(env_cfg, agents) -> bool:
    """Whether a checkpoint's ``agents`` are only some of its env's (a self-play team, which then
    plays the random team)."""
    import pz_faultyrobots

    return bool(agents) and len(agents) < len(pz_faultyrobots.make(env_cfg.env_id, **env_cfg.make_kwargs()).possible_agents)


def _watch(args) -> int:
    """One episode of the checkpoint's policy (deterministic) per fault condition, as a video; a
    self-play team plays the random team, as in evaluation."""
    import time

    import numpy as np

    from baselines.common.config import EnvConfig, check_memory, check_output_dir, format_bytes, from_dict
    from baselines.common.plots import write_video
    from baselines.common.venvs import make_venv
    from baselines.common.training import parse_conditions
    from baselines.common.video import annotate, caption
    from baselines.policies import load_policy

    if args.steps < 1:
        raise UserError(f"--steps must be at least 1, got {args.steps}")
    if min(args.size) < 16:
        raise UserError(f"--size must be at least 16 16 (width and height in pixels), got "
                        f"{args.size[0]} {args.size[1]}")
    frame = args.size[0] * args.size[1] * 3
    check_memory([(f"--steps {args.steps} x --size {args.size[0]} {args.size[1]} (a video of {args.steps + 1} "
                   f"frames of {format_bytes(frame)}, held until it is written)", (args.steps + 1) * frame)])
    _check_seed(args.seed)
    conditions = parse_conditions(args.faults or ["none"])
    out = args.out or os.path.join("runs", "watch__" + time.strftime("%Y%m%d-%H%M%S"))
    check_output_dir("--out", out)
    policy, meta = load_policy(args.checkpoint)
    saved = from_dict(EnvConfig, meta.get("configs", {})["EnvConfig"])
    _check_conditions(saved, args.faults)
    env_cfg = EnvConfig(**{**dataclasses.asdict(saved), "env_kwargs": {
        **saved.env_kwargs, "render_mode": "rgb_array", "width": args.size[0], "height": args.size[1]}})
    agents = meta.get("agents")
    partial = _partial_team(saved, agents)
    for name, faults in conditions:
        venv = make_venv(env_cfg, faults, n_envs=1, processes=False, monitor=False,
                         agents=agents if partial else None, opponents="random" if partial else None)
        env = venv.runners[0].env
        venv.seed(args.seed)
        obs = venv.reset()
        total = 0.0
        frames = [annotate(env.render(), [name, *caption(env, total)])]
        for _ in range(args.steps):
            actions, _ = policy.predict(obs, deterministic=True)
            obs, rewards, _, infos = venv.step(actions)
            total += float(np.mean(rewards))
            if "reset_info" in infos[0]:  # the episode ended (the copy has already started the next)
                break
            frames.append(annotate(env.render(), [name, *caption(env, total)]))
        path = write_video(os.path.join(out, "".join(c if c.isalnum() else "_" for c in name).strip("_") or "none"),
                           frames, env.metadata["render_fps"])
        venv.close()
        print(f"[{name}] {len(frames)} frames, return {total:.2f}: {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
