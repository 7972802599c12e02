"""The faulty ant on MuJoCo Warp against the C batched env on the same machine (issue 36).

Contenders, each stepping faulty ant 4x2 ``PAPER_R2`` (no early termination, episodes of 200 steps,
so every contender does the same physics) with random actions, rates in env steps of all copies
per second (one copy's step is ``frame_skip`` = 5 physics steps):

* ``c batched, k threads``: ``make_batched("faulty_ant-v0", num_envs=C, threads=k)`` on the
  machine's CPU cores (``k`` = its cores, and 1), NumPy actions drawn beforehand;
* ``warp, N copies``: ``make_batched(..., backend="warp", device=D, num_envs=N)``, the actions drawn
  on the device by torch (what a policy on the device hands it), the step's result left there;
  each timed after warm-up steps (kernel compilation, CUDA's lazy loading), synchronised at the end.

* ``happo on warp``: HAPPO training on the Warp copies (``run_on_device``), env steps/s over whole
  rollouts, updates included.

Before the timings, :func:`check_against_c` checks the backend on the benchmark's own device: 15
steps from the C backend's reset states against C MuJoCo, within the tests' tolerance (the
result file records the errors and the verdict: a GPU's kernels are not the CPU kernels CI runs).

Targets on one H100 (issue 36): >= 1M env steps/s at 4,096+ copies; HAPPO training >= 100k env
steps/s; report 001's malfunction experiment at the paper budget for HAPPO, 10 seeds, in <= 2 hours
(:func:`experiment_estimate`: the plan's env steps over the measured training rate, an estimate
until a GPU session long enough to run it). This machine has no GPU:
``--device cpu`` runs the same script on Warp's CPU kernels at a few copies (what the tests check
for correctness; no CPU figure is a target). The GPU machines lent here hold PyTorch but neither
MuJoCo nor Warp, and take at most 64 MiB of files a call: ``benchmarks/device_wheels.py`` carries the
wheels over in parts, one a call, and its last call installs them and runs this script.

Usage: ``python benchmarks/warp_throughput.py --device cuda [--copies 1024 4096 8192] [--steps 200]``
(writes ``benchmarks/results/warp_throughput.json``; ``--no-write`` prints only).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import pz_faultyrobots
from results import write_result

KWARGS = {"partition": "4x2", "terminate_when_unhealthy": False, "max_cycles": 200}


def env_kwargs() -> dict:
    from pz_faultyrobots.faulty_ant_v0 import PAPER_R2

    return {**PAPER_R2, **KWARGS}


def bench_c(copies: int, threads: int, steps: int) -> float:
    envs = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=copies, threads=threads, **env_kwargs())
    envs.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, copies, 4, 2)).astype(np.float32)
    envs.step(actions[0])
    start = time.perf_counter()
    for a in actions:
        envs.step(a)
    elapsed = time.perf_counter() - start
    envs.close()
    return steps * copies / elapsed


def bench_warp(copies: int, device: str, steps: int, warmup: int) -> float:
    import torch

    envs = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=copies, backend="warp", device=device,
                                        **env_kwargs())
    envs.reset(seed=0)
    generator = torch.Generator(device=envs.device).manual_seed(0)

    def actions():
        return torch.rand(copies, 4, 2, generator=generator, device=envs.device) * 2 - 1

    for _ in range(warmup):
        envs.step(actions())
    if envs.device.type == "cuda":
        torch.cuda.synchronize()
    start = time.perf_counter()
    for _ in range(steps):
        envs.step(actions())
    if envs.device.type == "cuda":
        torch.cuda.synchronize()
    elapsed = time.perf_counter() - start
    envs.close()
    return steps * copies / elapsed


def bench_train(copies: int, device: str, rollouts: int, n_steps: int) -> float:
    """HAPPO training on the Warp copies (``run_on_device``: acting, storing, GAE and updates on the
    device), env steps of all copies per second over ``rollouts`` rollouts of ``n_steps``, after one
    untimed rollout."""
    import torch

    from baselines.common.config import HAPPOConfig
    from baselines.common.device_loop import run_on_device, spec_of
    from baselines.happo import HAPPO

    envs = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=copies, backend="warp", device=device,
                                        **env_kwargs())
    learner = HAPPO(HAPPOConfig(n_steps=n_steps), spec_of(envs), seed=0, device=str(envs.device))
    run_on_device(learner, envs, n_steps, seed=0)  # warm-up: kernels, allocations
    if envs.device.type == "cuda":
        torch.cuda.synchronize()
    start = time.perf_counter()
    run_on_device(learner, envs, rollouts * n_steps, seed=1)
    if envs.device.type == "cuda":
        torch.cuda.synchronize()
    elapsed = time.perf_counter() - start
    envs.close()
    return rollouts * n_steps * copies / elapsed


#: the C and the Warp step agree to this from the same state (tests/test_warp_backend.py's ATOL)
CHECK_ATOL = 2e-3


def check_against_c(device: str, copies: int = 16, steps: int = 15, seed: int = 0) -> dict:
    """The check that runs where the timings do (a GPU's kernels are not the CPU's the tests run
    on): from the C backend's reset states, ``steps`` steps of the same random actions on both
    backends; the largest absolute differences of the observations and rewards, whether every
    termination and truncation agrees, and whether all is within :data:`CHECK_ATOL`."""
    import torch

    c = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=copies, **env_kwargs())
    w = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=copies, backend="warp", device=device, **env_kwargs())
    c.reset(seed=seed)
    w.reset(seed=seed)
    datas = [c.env_at(i).physics.data for i in range(copies)]
    w.set_physics_state(np.stack([d.qpos for d in datas]), np.stack([d.qvel for d in datas]),
                        step_counts=np.zeros(copies, dtype=int))
    rng = np.random.default_rng(seed + 1)
    obs_err = reward_err = 0.0
    ends_agree = True
    for _ in range(steps):
        actions = rng.uniform(-1, 1, (copies, 4, 2)).astype(np.float32)
        co, cr, cte, ctr, _ = c.step(actions)
        wo, wr, wte, wtr, _ = w.step(torch.as_tensor(actions, device=w.device))
        obs_err = max(obs_err, float(np.abs(wo.cpu().numpy() - co).max()))
        reward_err = max(reward_err, float(np.abs(wr.cpu().numpy() - cr).max()))
        ends_agree &= bool((wte.cpu().numpy() == cte).all() and (wtr.cpu().numpy() == ctr).all())
    c.close()
    w.close()
    return {"copies": copies, "steps": steps, "max_abs_obs": obs_err, "max_abs_reward": reward_err,
            "ends_agree": ends_agree, "atol": CHECK_ATOL,
            "passed": ends_agree and max(obs_err, reward_err) <= CHECK_ATOL}


def experiment_estimate(rate: float, seeds: int = 10, copies: int = 2500) -> dict:
    """Hours that report 001's malfunction experiment at the paper budget would train for HAPPO on
    ``seeds`` seeds, on ``copies`` Warp copies a trial (2,500 × 200 steps: the budget in whole
    rollouts), at the measured training ``rate``, one trial at a time: the plan's env steps over
    the rate. An estimate from a measured rate (the trials' C MuJoCo evaluations and start-up are
    left out), not a timing of the experiment."""
    import dataclasses

    from baselines import experiment as E

    budget = dataclasses.replace(E.BUDGETS["paper"], backend="warp", copies=copies)
    trials = E.plan("malfunction", budget, ["happo"], list(range(seeds)))["trials"]
    steps = sum(t.steps for t in trials.values())
    return {"trials": len(trials), "env_steps": steps, "copies": copies, "seeds": seeds,
            "hours_at_measured_rate": steps / rate / 3600, "target_hours": 2.0}


def main(argv=None):
    parser = argparse.ArgumentParser(description="MuJoCo Warp faulty ant against the C batched env (issue 36).")
    parser.add_argument("--device", default="cuda", help="the Warp backend's device (cuda, cuda:N or cpu)")
    parser.add_argument("--copies", type=int, nargs="+", default=[1024, 4096, 8192], help="Warp copies to time")
    parser.add_argument("--c-copies", type=int, default=64, help="copies of the C batched env")
    parser.add_argument("--steps", type=int, default=200, help="timed env steps per contender")
    parser.add_argument("--warmup", type=int, default=20, help="untimed Warp steps first")
    parser.add_argument("--train-copies", type=int, nargs="*", default=[4096],
                        help="copies of the HAPPO training runs to time (none: no training timed)")
    parser.add_argument("--train-rollouts", type=int, default=2, help="timed HAPPO rollouts")
    parser.add_argument("--n-steps", type=int, default=200, help="HAPPO's rollout length (HARL's episode_length)")
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args(argv)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    check = check_against_c(args.device)
    print(f"check on {args.device} against C MuJoCo ({check['copies']} copies, {check['steps']} steps): "
          f"observations within {check['max_abs_obs']:.1e}, rewards within {check['max_abs_reward']:.1e}, ends "
          f"{'agree' if check['ends_agree'] else 'DISAGREE'}: {'passed' if check['passed'] else 'FAILED'} "
          f"(tolerance {CHECK_ATOL})", flush=True)
    rows = {}
    for threads in sorted({1, cores}):
        rows[f"c batched, {args.c_copies} copies, {threads} threads"] = bench_c(args.c_copies, threads, args.steps)
        print(f"c batched, {threads} threads: {rows[f'c batched, {args.c_copies} copies, {threads} threads']:,.0f}",
              flush=True)
    for copies in args.copies:
        rate = bench_warp(copies, args.device, args.steps, args.warmup)
        rows[f"warp {args.device}, {copies} copies"] = rate
        print(f"warp {args.device}, {copies} copies: {rate:,.0f} env steps/s", flush=True)
    training = {}
    for copies in args.train_copies:
        rate = bench_train(copies, args.device, args.train_rollouts, args.n_steps)
        training[f"happo on warp {args.device}, {copies} copies"] = rate
        print(f"happo training, warp {args.device}, {copies} copies: {rate:,.0f} env steps/s", flush=True)
    best_c = max(v for k, v in rows.items() if k.startswith("c batched"))
    data = {"settings": {**KWARGS, "preset": "PAPER_R2", "steps": args.steps, "warmup": args.warmup,
                         "device": args.device, "cores": cores},
            "unit": "env steps/s (all copies)", "check": check, "rates": rows, "training": training,
            "training_settings": {"algo": "happo", "n_steps": args.n_steps, "rollouts": args.train_rollouts},
            "warp_over_best_c": {k: v / best_c for k, v in rows.items() if k.startswith("warp")},
            "target": {"env_steps_per_s": 1_000_000, "copies_at_least": 4096, "happo_training_env_steps_per_s": 100_000,
                       "device": "one H100"}}
    if training:
        best = max(training.values())
        data["malfunction_paper_happo_10_seeds"] = estimate = experiment_estimate(best)
        print(f"report 001's malfunction experiment, paper budget, HAPPO, 10 seeds ({estimate['env_steps']:,} env "
              f"steps): {estimate['hours_at_measured_rate']:.2f} h at {best:,.0f} env steps/s (estimated; target "
              "<= 2 h)", flush=True)
    if args.device.startswith("cuda"):
        import torch

        data["gpu"] = torch.cuda.get_device_name(0)
    for key, ratio in data["warp_over_best_c"].items():
        print(f"{key}: {ratio:.2f}x the best C batched rate")
    if not args.no_write:
        print("wrote", write_result("warp_throughput", data))
    return data


if __name__ == "__main__":
    main()
