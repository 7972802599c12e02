"""Results in marl-eval's format: ``python -m baselines marl-eval SOURCE... --out results.json``.

marl-eval (InstaDeep; Gorsane et al. 2022, "Towards a Standardised Performance Evaluation
Protocol for Cooperative MARL"), which BenchMARL and Mava's tooling read, takes one JSON of
``{environment: {task: {algorithm: {run_k: {step_i: {"step_count": int, metric: [per episode]},
..., "absolute_metrics": {metric: [per episode]}}}}}}``. A SOURCE is

* a run directory of the run driver: its ``evaluations.csv``, one ``step_i`` per evaluation
  (``episode_return``: each evaluation episode's return; a file written before the per-episode
  column gives the mean as one value), and its last evaluation as ``absolute_metrics``; the
  task is the partition and preset, and each evaluation condition other than the faults in force
  its own task (``4x2_PAPER_R2`` and ``4x2_PAPER_R2__dead(leg_1)``); the algorithm is the run's
  learner, the run its seed;
* an archive of run directories (``.tar.gz``);
* an experiment (``python -m baselines experiment``): its root directory or its ``--archive``
  (``.tar.gz``, checked and unpacked into a scratch folder as ``experiment --archive`` reads it).
  Every finished trial is a run directory as above, its task named after the arm it belongs to:
  the faults it trains with as given (steps included), and for a trial that continues another
  one's checkpoint, the parent's faults and that checkpoint (``4x2_PAPER_R2__healthy``,
  ``4x2_PAPER_R2__step=400000:dead(leg_1) from healthy step_400000``); seeds are the runs;
* a ``robustness.json``: one task per condition of the suite (and ``healthy``), the learner
  labels as algorithms, each policy a run, its returns as ``absolute_metrics`` (and a single
  ``step_0`` at step 0, since the benchmark scores one final policy);
* a benchmark's results file (``benchmarks/results/*.json``): the learning benchmark, the healthy
  and anchor curves, the robustness study (:func:`from_benchmark`).

``benchmarks/marl_eval_exports.py`` writes every committed result this way into
``benchmarks/results/marl_eval/``.
"""

from __future__ import annotations

import csv
import json
import os

ENVIRONMENT = {"faulty_ant-v0": "faulty_ant", "soccer_twos-v0": "soccer_twos"}
METRIC = "episode_return"


def _run_task(config: dict) -> tuple[str, str]:
    env = config.get("EnvConfig", {})
    kwargs = env.get("env_kwargs", {})
    parts = [str(kwargs.get("partition", "")), env.get("preset", "")]
    return ENVIRONMENT.get(env.get("env_id", ""), env.get("env_id", "env")), "_".join(p for p in parts if p) or "default"


def from_run(run_dir: str, out: dict, arm: str = "", rows: list | None = None) -> None:
    """Add run directory ``run_dir``'s evaluations to the marl-eval dict ``out`` (``arm``, an
    experiment trial's arm, added to its task names; ``rows``, its evaluations' rows where they
    are not its ``evaluations.csv`` alone: a trial that continues a killed attempt of itself)."""
    with open(os.path.join(run_dir, "config.json")) as f:
        config = json.load(f)
    environment, task = _run_task(config)
    task = f"{task}__{arm}" if arm else task
    algo = config.get("algo", "unknown")
    seed = config.get("RunConfig", {}).get("seed", 0)
    if rows is None:
        with open(os.path.join(run_dir, "evaluations.csv"), newline="") as f:
            rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{run_dir} has no evaluation (evaluations.csv is empty)")
    by_condition: dict[str, list[dict]] = {}
    for row in rows:
        by_condition.setdefault(row["condition"], []).append(row)
    for condition, evaluations in by_condition.items():
        name = task if condition == "current" else f"{task}__{condition}"
        runs = out.setdefault(environment, {}).setdefault(name, {}).setdefault(algo, {})
        run_name = f"run_{seed}"
        while run_name in runs:  # two run directories of one seed: both kept
            run_name += "_"
        run = {}
        for i, row in enumerate(evaluations):
            returns = [float(v) for v in row.get("returns", "").split()] or [float(row["mean_return"])]
            run[f"step_{i}"] = {"step_count": int(row["env_step"]), METRIC: returns}
        run["absolute_metrics"] = {METRIC: run[f"step_{len(evaluations) - 1}"][METRIC]}
        runs[run_name] = run


def trial_arm(trial: dict) -> str:
    """The arm of an experiment trial (its ``trial.json``'s ``trial``): its faults as given, or
    ``healthy``; a continued trial adds its parent's faults and the checkpoint it starts from; a
    repaired one says so."""
    arm = "+".join(trial.get("faults") or []) or "healthy"
    if trial.get("parent"):
        arm += f" from {'+'.join(trial.get('parent_faults') or []) or 'healthy'} {trial['parent_checkpoint']}"
    if trial.get("repair"):
        arm += " repaired"
    return arm


def from_experiment(root: str, out: dict) -> int:
    """Add every finished trial under experiment root ``root`` to ``out`` (its evaluations across
    the killed attempts it continues: :func:`baselines.report.trial_evaluation_rows`); the number
    of trials."""
    from baselines.report import trial_evaluation_rows

    trials = os.path.join(root, "trials")
    names = sorted(n for n in os.listdir(trials) if os.path.isfile(os.path.join(trials, n, "trial.json"))) \
        if os.path.isdir(trials) else []
    if not names:
        raise ValueError(f"{root} holds no finished trial (no trials/*/trial.json)")
    for name in names:
        with open(os.path.join(trials, name, "trial.json")) as f:
            record = json.load(f)
        trial = dict(record["trial"], parent_faults=record.get("parent_faults", []))
        from_run(os.path.join(trials, name), out, arm=trial_arm(trial),
                 rows=trial_evaluation_rows(root, os.path.join(trials, name), name))
    return len(names)


def from_archive(path: str, out: dict) -> int:
    """Add archive ``path`` to ``out``: an experiment's ``--archive`` (its trials; the archive
    checked whole and unpacked into a scratch folder first, as ``experiment --archive`` does), or
    an archive of run directories (each top-level folder with an ``evaluations.csv``, its members
    checked first by :func:`~baselines.common.run.read_tar`). The number of trials or runs."""
    import tempfile

    from baselines.common.run import read_member, read_tar, write_file_inside
    from baselines.experiment import read_archive

    archive, files = read_tar(path, "marl-eval")
    with archive:
        trials = any(parts[0] == "trials" for parts in files)
        with tempfile.TemporaryDirectory(prefix="marl_eval_") as root:
            if trials:
                read_archive(path, root)
                return from_experiment(root, out)
            runs = sorted({parts[0] for parts in files if len(parts) == 2 and parts[1] == "evaluations.csv"})
            if not runs:
                raise ValueError(f"{path} holds neither an experiment's trials nor run directories")
            for parts, member in files.items():
                if len(parts) == 2 and parts[0] in runs and parts[1] in ("config.json", "evaluations.csv"):
                    write_file_inside(root, list(parts), read_member(archive, member))
            for run in runs:
                from_run(os.path.join(root, run), out)
            return len(runs)


def from_robustness(result: dict, out: dict) -> None:
    """Add a ``robustness.json``'s policies (``result``, the file's content) to ``out``: a task per
    condition."""
    for i, record in enumerate(result["policies"]):
        environment = ENVIRONMENT.get(record["env"]["env_id"], record["env"]["env_id"])
        base = "_".join(str(p) for p in (record["env"].get("partition", ""), record["env"].get("preset", "")) if p)
        conditions = [("healthy", record["healthy"]["returns"])] + [(c["name"], c["returns"]) for c in record["conditions"]]
        algo = record["learner"].replace(",", ";")  # marl-eval refuses commas in algorithm names
        for condition, returns in conditions:
            runs = out.setdefault(environment, {}).setdefault(f"{base}__{condition}", {}).setdefault(algo, {})
            runs[f"run_{len(runs)}"] = {"step_0": {"step_count": 0, METRIC: list(returns)},
                                        "absolute_metrics": {METRIC: list(returns)}}


def _single(value: float, steps: int) -> dict:
    return {"step_0": {"step_count": int(steps), METRIC: [float(value)]}, "absolute_metrics": {METRIC: [float(value)]}}


def from_benchmark(result: dict, out: dict) -> None:
    """Add a benchmark's results file (``benchmarks/results/*.json``, the file's content) to
    ``out``: the learning benchmark (``benchmarks/learning.py``: each seed's final evaluation, the
    mean of its episodes, as one value at the run's last step; the random policy as an algorithm),
    the healthy and anchor curves (``benchmarks/healthy_curves.py``: every evaluation of every
    run, each the mean of its episodes; a learner's shorter runs as ``algo@T``), and the
    robustness study (its ``robustness.json``)."""
    name, data = result.get("benchmark", "?"), result["data"]
    if "robustness" in data and "policies" in data["robustness"]:
        return from_robustness(data["robustness"], out)
    settings = data.get("settings", {})
    if "algos" in data:  # the learning benchmark
        environment = ENVIRONMENT.get(settings["env"], settings["env"])
        task = out.setdefault(environment, {}).setdefault(f"{settings['partition']}_{settings['preset']}", {})
        for algo, entry in data["algos"].items():
            task[algo] = {f"run_{seed}": _single(value, settings["env_steps"])
                          for seed, value in zip(settings["seeds"], entry["eval"])}
        random = data.get("random")
        if random:  # one value: the mean over its episodes
            task["random"] = {"run_0": _single(random["mean"], 0)}
        return
    runs = data.get("runs")
    if isinstance(runs, list) and runs and all(isinstance(r, dict) and "grid" in r for r in runs):  # curves
        task = {"paper_r2": "4x2_PAPER_R2", "mamujoco": "4x2_mamujoco"}[settings.get("task", "paper_r2")]
        longest: dict[str, int] = {}
        for r in data["runs"]:
            longest[r["algo"]] = max(longest.get(r["algo"], 0), r["grid"]["total_steps"])
        algos = out.setdefault("faulty_ant", {}).setdefault(task, {})
        for r in data["runs"]:
            total = r["grid"]["total_steps"]
            algo = r["algo"] if total == longest[r["algo"]] else f"{r['algo']}@{total}"
            run = {f"step_{i}": {"step_count": int(step), METRIC: [float(value)]}
                   for i, (step, value) in enumerate(zip(r["steps"], r["returns"]))}
            run["absolute_metrics"] = {METRIC: [float(r["returns"][-1])]}
            algos.setdefault(algo, {})[f"run_{r['seed']}"] = run
        return
    raise ValueError(f"the results file of {name!r} holds no learning result marl-eval can take")


def export(sources, out_path: str) -> dict:
    """The marl-eval dict of ``sources`` (run directories, experiment roots and archives,
    ``robustness.json`` files and benchmarks' results files), written to ``out_path``."""
    out: dict = {}
    for source in sources:
        if os.path.isdir(source) and os.path.isfile(os.path.join(source, "evaluations.csv")):
            from_run(source, out)
        elif os.path.isdir(source) and os.path.isdir(os.path.join(source, "trials")):
            from_experiment(source, out)
        elif os.path.isdir(source):
            raise ValueError(f"{source} is neither a run directory (no evaluations.csv) nor an experiment root "
                             "(no trials/)")
        elif source.endswith(".tar.gz") and os.path.isfile(source):
            from_archive(source, out)
        elif source.endswith(".json") and os.path.isfile(source):
            with open(source) as f:
                result = json.load(f)
            if "policies" in result:
                from_robustness(result, out)
            elif "benchmark" in result and "data" in result:
                from_benchmark(result, out)
            else:
                raise ValueError(f"{source} is neither a robustness.json nor a benchmark's results file")
        else:
            raise ValueError(f"{source}: give run directories, experiment roots or archives (.tar.gz), "
                             "robustness.json files or benchmark results files")
    check(out)
    with open(out_path + ".tmp", "w") as f:
        json.dump(out, f, indent=1)
    os.replace(out_path + ".tmp", out_path)
    return out


def check(data: dict) -> None:
    """Raise ``ValueError`` where ``data`` breaks marl-eval's documented structure (its README's
    "Data Structure for Raw Experiment data") or what its ``data_process_pipeline`` needs: no
    comma in an algorithm's name, the same steps in every run of an algorithm."""
    for env, tasks in data.items():
        for task, algos in tasks.items():
            for algo, runs in algos.items():
                if "," in algo:
                    raise ValueError(f"{env}/{task}: algorithm {algo!r} has a comma, which marl-eval refuses")
                shapes = {tuple(sorted(steps)) for steps in runs.values()}
                if len(shapes) > 1:
                    raise ValueError(f"{env}/{task}/{algo}: its runs hold different steps ({len(shapes)} layouts); "
                                     "marl-eval needs every run of an algorithm evaluated at the same steps")
                for run, steps in runs.items():
                    where = f"{env}/{task}/{algo}/{run}"
                    if not run.startswith("run_") or "absolute_metrics" not in steps:
                        raise ValueError(f"{where}: a run is 'run_<k>' with 'absolute_metrics'")
                    for key, value in steps.items():
                        if key == "absolute_metrics":
                            metrics = value
                        elif key.startswith("step_"):
                            if not isinstance(value.get("step_count"), int):
                                raise ValueError(f"{where}/{key}: no integer step_count")
                            metrics = {k: v for k, v in value.items() if k != "step_count"}
                        else:
                            raise ValueError(f"{where}: unexpected key {key!r}")
                        for name, values in metrics.items():
                            if not isinstance(values, list) or not values or not all(
                                    isinstance(v, (int, float)) for v in values):
                                raise ValueError(f"{where}/{key}/{name}: a non-empty list of numbers")
