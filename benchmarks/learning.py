"""Learning benchmark on faulty ant ``PAPER_R2`` (4x2, or ``--partition``): PPO (shared), MADDPG,
MQF (and with ``--algos``: MAAC, MQF with the QMIX mixer ``mqf_qmix``, MAPPO, HAPPO, HATRPO) vs
random actions.

For each algorithm and seed, trains the ``baselines`` learner for ``--env-steps`` env steps
(steps of one env copy; the slot counters count ``4 ×`` as many, one per agent), then reports,
over seeds, mean ± spread (standard deviation) of

* the training return of the last 10% of episodes,
* the deterministic evaluation return (``--eval-episodes`` episodes),

next to a uniformly random policy's return on the same env and seeds, the training steps/s, and
writes each algorithm's learning curve over seeds (``<algo>_learning_curve.png`` in ``--out``).
MADDPG and MQF take one gradient update per step of the 4 copies (batch 256, hidden 64-64);
MADDPG's critics read the env's state (``--maddpg-critic obs``: all observations). MAAC, MAPPO,
HAPPO and HATRPO run at their defaults (the official code's, HARL's MaMuJoCo configs).

``--jobs N`` trains N (algorithm, seed) runs at once, each a process with one torch thread (the
training rates are then measured with N runs sharing the machine). ``--reuse`` takes a finished
run directory already under ``--out`` whose saved configuration equals the one this invocation
would train (same learner config, env, steps, seed) instead of training it again, so that seeds
can be added to an earlier run; the result lists which runs were reused.

``--archive FILE`` (a ``.tar.gz``) carries finished runs between machines or sittings: it is
rewritten after every finished run with the small files of every finished run under ``--out``
(configuration, CSVs, summary; no checkpoints or TensorBoard events), and read back into ``--out``
before ``--reuse`` looks for runs — commit it, and a later invocation elsewhere reuses its runs.

Writes ``result.json`` into ``--out`` and the result file ``benchmarks/results/learning.json``
(``learning_maddpg_obs.json`` with ``--maddpg-critic obs``, ``learning_8x1.json`` with
``--partition 8x1``; ``--name`` chooses) that ``render_results.py`` renders.

Usage: ``python benchmarks/learning.py [--algos ppo maddpg mqf] [--env-steps 200000] [--seeds 0 1 2]
[--jobs 1] [--reuse]``
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import time

import numpy as np

import pz_faultyrobots
from baselines import happo, hatrpo, maac, maddpg, mappo, mqf, ppo
from baselines.experiment import learner_config
from baselines.common.config import EnvConfig, RunConfig
from baselines.common.off_runner import train_off_policy
from baselines.common.plots import learning_curve
from baselines.common.run import read_csv
from pz_faultyrobots.faulty_ant_v0 import PAPER_R2
from results import run_all, write_result


ALGOS = ("ppo", "maddpg", "mqf", "maac", "mqf_qmix", "mappo", "happo", "hatrpo")
#: the learners of the package's own loop, and their modules
MODULES = {"maddpg": maddpg, "mqf": mqf, "maac": maac, "mqf_qmix": mqf, "mappo": mappo, "happo": happo,
           "hatrpo": hatrpo}


def random_returns(seeds, episodes: int, partition: str = "4x2") -> list[float]:
    """Mean-over-agents return of uniformly random actions, ``episodes`` per seed."""
    returns = []
    for seed in seeds:
        env = pz_faultyrobots.make("faulty_ant-v0", partition=partition, **PAPER_R2)
        rng = np.random.default_rng(seed)
        env.reset(seed=seed)
        for _ in range(episodes):
            total = 0.0
            while env.agents:
                actions = {a: rng.uniform(-1, 1, env.action_space(a).shape) for a in env.agents}
                _, rewards, _, _, _ = env.step(actions)
                total += float(np.mean(list(rewards.values())))
            returns.append(total)
            env.reset()
    return returns


def algo_config(algo: str, args):
    """The learner's config for ``algo``: the one the experiments train with
    (:func:`baselines.experiment.learner_config`)."""
    return learner_config(algo, args.maddpg_critic)


def run_configs(algo: str, seed: int, args):
    """The (learner, env, run) configs of one training run of this benchmark."""
    env = EnvConfig(env_id="faulty_ant-v0", preset="PAPER_R2", env_kwargs={"partition": args.partition},
                    n_envs=args.n_envs)
    run = RunConfig(total_timesteps=args.env_steps, seed=seed, runs_dir=args.out, progress=False,
                    eval_episodes=args.eval_episodes)
    return algo_config(algo, args), env, run


def train_one(algo: str, seed: int, args) -> tuple[str, float]:
    """Train one run; its directory and wall time (s)."""
    start = time.time()
    config, env, run = run_configs(algo, seed, args)
    if algo == "ppo":
        run_dir = ppo.train(config, env, run)
    else:
        run_dir = train_off_policy(algo.split("_")[0], MODULES[algo], config, env, run)
    return run_dir, time.time() - start


def finished_run(algo: str, seed: int, args) -> str | None:
    """The newest finished run directory under ``--out`` trained with exactly this benchmark's
    configuration of ``algo`` and ``seed``, or None."""
    configs = run_configs(algo, seed, args)
    expected = {type(c).__name__: dataclasses.asdict(c) for c in configs}
    algo = algo.split("_")[0]  # mqf_qmix runs are mqf runs
    # a field the saved run predates had its default value then
    defaults = {type(c).__name__: dataclasses.asdict(type(c)()) for c in configs}
    if not os.path.isdir(args.out):
        return None
    for name in sorted(os.listdir(args.out), reverse=True):
        run_dir = os.path.join(args.out, name)
        if not all(os.path.exists(os.path.join(run_dir, f)) for f in ("config.json", "summary.txt",
                                                                       "evaluations.csv", "episodes.csv")):
            continue
        with open(os.path.join(run_dir, "config.json")) as f:
            saved = json.load(f)
        if saved.get("algo") != algo or saved.get("resumed_from"):
            continue
        if any({**defaults[key], **saved.get(key, {})} != value for key, value in expected.items()):
            continue
        return run_dir
    return None


#: the files of a run directory that ``--reuse`` and the result need
RUN_FILES = ("config.json", "summary.txt", "evaluations.csv", "episodes.csv", "trainer_faults.csv")


def write_archive(path: str, out: str) -> int:
    """Rewrite ``path`` with :data:`RUN_FILES` of every finished run under ``out``; the runs written.
    Regular files only: a symlinked run or file, or a special file, is refused in one line."""
    from baselines.common.run import SAFE_NAME, write_tar

    runs = sorted(d for d in os.listdir(out) if SAFE_NAME.fullmatch(d) and os.path.exists(os.path.join(out, d, "summary.txt")))
    write_tar(path, [(os.path.join(out, run, name), f"{run}/{name}") for run in runs for name in RUN_FILES], root=out)
    return len(runs)


def _archived_runs(path: str):
    """Open archive ``path`` and check all of it first: ``(tarfile, {run: [(file, member)]})``.
    A symlink, hard link, device, fifo, absolute or ``..`` member (:func:`~baselines.common.run.read_tar`),
    a run name that is not one file name, or a ``config.json`` that is not a JSON object refuses the
    whole archive in one line; other members are not this benchmark's and are left in it."""
    from baselines.common.run import check_name, read_json_member, read_tar

    archive, files = read_tar(path)
    runs = {}
    try:
        for parts, member in files.items():
            if len(parts) != 2 or parts[1] not in RUN_FILES:
                continue
            try:
                check_name(parts[0], "a run name")
            except ValueError as error:
                raise ValueError(f"{path}: member {member.name!r}: {error}") from None
            if parts[1] == "config.json" and not isinstance(read_json_member(archive, member, path), dict):
                raise ValueError(f"{path}: member {member.name!r} is not a run's configuration (a JSON object)")
            runs.setdefault(parts[0], []).append((parts[1], member))
    except BaseException:
        archive.close()
        raise
    return archive, runs


def read_archive(path: str, out: str) -> int:
    """Unpack the runs of ``path`` that ``out`` does not hold yet; how many. The whole archive is
    checked before anything is written, and files are written as regular files into real
    directories of ``out``, never through a symlink."""
    from baselines.common.run import read_member, write_file_inside

    archive, runs = _archived_runs(path)
    added = 0
    with archive:
        for run, members in sorted(runs.items()):
            if os.path.lexists(os.path.join(out, run)):
                continue
            for name, member in members:
                write_file_inside(out, [run, name], read_member(archive, member))
            added += 1
    return added


def check_paths(args) -> None:
    """``--out`` a directory (or a path to create one), ``--archive`` a file (or a path to create
    one) that, if it exists, :func:`read_archive` reads: else one line, before any work."""
    from baselines.common.config import check_output_dir
    from baselines.common.run import check_output_file

    check_output_dir("--out", args.out)
    if args.archive:
        check_output_file(args.archive, "--archive")
        if os.path.lexists(args.archive):
            _archived_runs(args.archive)[0].close()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--algos", nargs="+", default=["ppo", "maddpg", "mqf"], choices=ALGOS)
    parser.add_argument("--partition", default="4x2", choices=["2x4", "2x4d", "4x2", "8x1"])
    parser.add_argument("--env-steps", type=int, default=200_000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--n-envs", type=int, default=4)
    parser.add_argument("--eval-episodes", type=int, default=20)
    parser.add_argument("--out", default="runs/bench_learning")
    parser.add_argument("--maddpg-critic", default="state", choices=maddpg.CRITIC_INPUTS,
                        help="what MADDPG's critics read besides the joint action")
    parser.add_argument("--jobs", type=int, default=1, help="runs trained at once (one process each)")
    parser.add_argument("--reuse", action="store_true",
                        help="take finished runs under --out with this benchmark's configuration instead of retraining")
    parser.add_argument("--archive", default="",
                        help="a .tar.gz of the finished runs' small files: read into --out first, rewritten as runs finish")
    parser.add_argument("--results-dir", default=None, help="where the result file goes ('' to skip writing it)")
    parser.add_argument("--name", default="",
                        help="result file name in benchmarks/results/ (default: learning, or learning_maddpg_<critic>)")
    args = parser.parse_args(argv)
    check_paths(args)
    os.makedirs(args.out, exist_ok=True)
    load_before = os.getloadavg()[0]
    agents = len(pz_faultyrobots.make("faulty_ant-v0", partition=args.partition).possible_agents)
    if args.jobs < 1:
        parser.error("--jobs must be at least 1")
    trials = [(algo, seed) for algo in args.algos for seed in args.seeds]
    if args.archive and os.path.exists(args.archive):
        print(f"{read_archive(args.archive, args.out)} runs unpacked from {args.archive}", flush=True)
    done, reused = {}, []
    for trial in trials:
        run_dir = finished_run(*trial, args) if args.reuse else None
        if run_dir is not None:
            done[trial] = (run_dir, None)
            reused.append(run_dir)
            print(f"{trial[0]} seed {trial[1]}: reusing {run_dir}", flush=True)
    def trained(task, result):
        trial = task[:2]
        done[trial] = result
        print(f"{trial[0]} seed {trial[1]}: {result[1]:.0f} s ({result[0]})", flush=True)
        if args.archive:
            write_archive(args.archive, args.out)

    run_all(train_one, [(*t, args) for t in trials if t not in done], args.jobs, trained)
    results = {}
    for algo in args.algos:
        run_dirs, final, evals, rates, times = [], [], [], [], []
        for seed in args.seeds:
            run_dir, elapsed = done[(algo, seed)]
            rows = read_csv(os.path.join(run_dir, "episodes.csv"))
            returns = np.array([float(r["return"]) for r in rows])
            final.append(float(returns[-max(1, len(returns) // 10):].mean()))
            evals.append(float(read_csv(os.path.join(run_dir, "evaluations.csv"))[-1]["mean_return"]))
            summary = open(os.path.join(run_dir, "summary.txt")).read()
            rates.append(float(re.search(r"env steps/s: (\d+)", summary).group(1)))
            if elapsed is None:
                elapsed = float(re.search(r"wall time: ([\d.]+) s", summary).group(1))
            run_dirs.append(run_dir)
            times.append(elapsed)
            print(f"{algo} seed {seed}: last-10% return {final[-1]:.2f}, eval {evals[-1]:.2f}, "
                  f"{rates[-1]:.0f} env steps/s, {elapsed:.0f} s ({run_dir})", flush=True)
        curve = learning_curve(run_dirs, os.path.join(args.out, f"{algo}_learning_curve.png"))
        results[algo] = {
            "last10_mean": float(np.mean(final)), "last10_std": float(np.std(final)), "last10": final,
            "eval_mean": float(np.mean(evals)), "eval_std": float(np.std(evals)), "eval": evals,
            "env_steps_per_s": float(np.mean(rates)), "slot_steps_per_s": float(np.mean(rates)) * agents,
            "env_steps_per_s_per_seed": rates, "wall_s": times,
            "curve": curve, "runs": run_dirs,
        }
    random = random_returns(args.seeds, args.eval_episodes, args.partition)
    results["random"] = {"mean": float(np.mean(random)), "std": float(np.std(random)), "episodes": len(random)}
    with open(os.path.join(args.out, "result.json"), "w") as f:
        json.dump({"env_steps": args.env_steps, "seeds": args.seeds, **results}, f, indent=2)
    settings = {
        "env": "faulty_ant-v0", "partition": args.partition, "preset": "PAPER_R2", "agents": agents,
        "env_steps": args.env_steps, "seeds": args.seeds, "n_envs": args.n_envs,
        "eval_episodes": args.eval_episodes, "maddpg_critic": args.maddpg_critic, "jobs": args.jobs,
        "reused_runs": reused,
        "configs": {algo: dataclasses.asdict(algo_config(algo, args)) for algo in args.algos},
    }
    name = args.name or ("learning" if args.maddpg_critic == "state" else f"learning_maddpg_{args.maddpg_critic}")
    if args.partition != "4x2" and not args.name:
        name += f"_{args.partition}"
    if args.results_dir != "":
        kwargs = {} if args.results_dir is None else {"results_dir": args.results_dir}
        path = write_result(name, {"settings": settings,
                                   "load_average_1min_before_after": [load_before, os.getloadavg()[0]],
                                   "algos": {a: results[a] for a in args.algos},
                                   "random": results["random"]}, **kwargs)
        print(f"wrote {path}")
    for algo in args.algos:
        r = results[algo]
        print(f"{algo}: last-10% return {r['last10_mean']:.2f} ± {r['last10_std']:.2f}, "
              f"eval {r['eval_mean']:.2f} ± {r['eval_std']:.2f}, {r['env_steps_per_s']:.0f} env steps/s; "
              f"curve {r['curve']}")
    print(f"random: {results['random']['mean']:.2f} ± {results['random']['std']:.2f}")
    return results


if __name__ == "__main__":
    import sys

    try:
        main()
    except ValueError as error:  # a bad --out or --archive: one line
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
