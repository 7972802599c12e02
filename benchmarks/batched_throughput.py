"""Batched envs against the physics limit and the peers, side by side in one process (issue 32).

Every contender steps the same number of copies (16 by default) of the faulty ant 4x2 with the
same pre-drawn random actions, episodes of the same length and no early termination, so each does
the same physics; rates count env steps of all copies (one copy's step = ``frame_skip`` = 5 physics
steps). Each round times every contender once, back to back; a ratio is the median over rounds
of two rates of the same round (``results.paired_ratio``).

* ``raw mj_step x5``: the physics limit: for each copy in turn ``data.ctrl[:] = a;
  mj_step(model, data, nstep=5)`` on the copies' own models, nothing else, one thread; and the same
  loop split over two threads (what this machine gives threaded MuJoCo at all, the ceiling of any
  2-thread contender: on a shared 2-vCPU machine it varies from moment to moment).
* ``MaMuJoCo Ant 4x2``: ``mamujoco_v1.parallel_env("Ant", "4x2", agent_obsk=1)`` copies stepped
  one after the other (the peer has no batched form).
* ``faulty_ant 4x2 single envs``: our PettingZoo env, the copies stepped one after the other
  (how everything trained before ``make_batched``).
* ``batched, k threads``: ``make_batched("faulty_ant-v0", num_envs=16, threads=k)``.
* soccer twos (rays, the defaults): the batched env with 1 and 2 threads and 16 single envs, when
  ``pz_faultyrobots.soccer.batched`` exists.

Memory: a fresh process per env builds 64 copies in one batched env and steps it; the growth of
its resident memory (``VmRSS``) over the process before the copies is reported.

Targets (issue 32): batched ant 1 thread >= 0.9 of the limit; 2 threads >= 1.7x the limit and
>= 3x MaMuJoCo 4x2; batched soccer 2 threads >= 1.6x its 1 thread; 64 copies < 1 GB.

Usage: ``python benchmarks/batched_throughput.py [--copies 16] [--steps 400] [--rounds 5]``
(writes ``benchmarks/results/batched_throughput.json``).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
import warnings

import mujoco
import numpy as np

import pz_faultyrobots
from results import paired_ratio, write_result

EPISODE = 200  # steps per episode for every contender
KWARGS = {"terminate_when_unhealthy": False, "max_cycles": EPISODE}


def ctrl_actions(steps: int, copies: int, seed: int = 0) -> np.ndarray:
    """(steps, copies, 8) random controls in data.ctrl order."""
    return np.random.default_rng(seed).uniform(-1.0, 1.0, size=(steps, copies, 8))


def bench_raw(actions):
    envs = [pz_faultyrobots.make("faulty_ant-v0", **KWARGS) for _ in range(actions.shape[1])]
    for c, env in enumerate(envs):
        env.reset(seed=c)

    def run():
        for i, rows in enumerate(actions):
            for env, row in zip(envs, rows):
                if i % EPISODE == 0:
                    env.physics.reset(env.np_random)
                env.data.ctrl[:] = row
                mujoco.mj_step(env.model, env.data, nstep=5)

    return run


def bench_raw_threads(actions, threads: int = 2):
    """The limit's loop split over ``threads`` threads (contiguous chunks of copies, no Python
    between the steps but the loop): what this machine gives threaded MuJoCo at all."""
    import threading

    envs = [pz_faultyrobots.make("faulty_ant-v0", **KWARGS) for _ in range(actions.shape[1])]
    for c, env in enumerate(envs):
        env.reset(seed=c)
    chunks = [list(chunk) for chunk in np.array_split(np.arange(len(envs)), threads)]

    def work(chunk):
        for i, rows in enumerate(actions):
            for c in chunk:
                env = envs[c]
                if i % EPISODE == 0:
                    env.physics.reset(env.np_random)
                env.data.ctrl[:] = rows[c]
                mujoco.mj_step(env.model, env.data, nstep=5)

    def run():
        others = [threading.Thread(target=work, args=(chunk,)) for chunk in chunks[1:]]
        for thread in others:
            thread.start()
        work(chunks[0])
        for thread in others:
            thread.join()

    return run


def bench_singles(envs, step_inputs):
    """Copies stepped one after the other through a ParallelEnv API (reset every EPISODE steps)."""
    for c, env in enumerate(envs):
        env.reset(seed=c)

    def run():
        for i, rows in enumerate(step_inputs):
            for env, joint in zip(envs, rows):
                if i % EPISODE == 0:
                    env.reset()
                env.step(joint)

    return run


def bench_mamujoco(actions):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from gymnasium_robotics import mamujoco_v1
        from gymnasium_robotics.envs.multiagent_mujoco.obsk import get_parts_and_edges

    envs = [mamujoco_v1.parallel_env("Ant", "4x2", agent_obsk=1, max_episode_steps=EPISODE + 1,
                                     terminate_when_unhealthy=False) for _ in range(actions.shape[1])]
    parts, _, _ = get_parts_and_edges("Ant", "4x2")
    index = {f"agent_{i}": [node.act_ids for node in group] for i, group in enumerate(parts)}
    inputs = [[{agent: row[idx] for agent, idx in index.items()} for row in rows] for rows in actions]
    return bench_singles(envs, inputs)


def bench_faulty_singles(actions):
    envs = [pz_faultyrobots.make("faulty_ant-v0", **KWARGS) for _ in range(actions.shape[1])]
    index = {agent: [envs[0].layout.actuator_of_joint[j] for j in joints]
             for agent, joints in envs[0].agent_actuators.items()}
    inputs = [[{agent: row[idx] for agent, idx in index.items()} for row in rows] for rows in actions]
    return bench_singles(envs, inputs)


def bench_batched(actions, threads, faults=None):
    batched = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=actions.shape[1], threads=threads,
                                           faults=faults, **KWARGS)
    batched.reset(seed=0)
    env = batched.env_at(0)
    order = np.concatenate([[env.layout.actuator_of_joint[j] for j in joints] for joints in env.agent_actuators.values()])
    per_agent = actions[:, :, order].reshape(len(actions), actions.shape[1], len(env.possible_agents), -1)
    per_agent = per_agent.astype(np.float32)

    def run():
        for rows in per_agent:  # copies reset themselves every EPISODE steps
            batched.step(rows)

    return run


def soccer_contenders(steps: int, copies: int) -> dict:
    """The soccer contenders, if the batched soccer env exists (else an empty dict)."""
    try:
        import pz_faultyrobots.soccer.batched  # noqa: F401
    except ImportError:
        return {}
    rng = np.random.default_rng(1)
    choices = rng.integers(0, 3, size=(steps, copies, 4, 3))
    kwargs = {"max_cycles": EPISODE}

    def batched(threads):
        env = pz_faultyrobots.make_batched("soccer_twos-v0", num_envs=copies, threads=threads, **kwargs)
        env.reset(seed=0)

        def run():
            for rows in choices:
                env.step(rows)

        return run

    singles = [pz_faultyrobots.make("soccer_twos-v0", **kwargs) for _ in range(copies)]
    players = singles[0].possible_agents

    def singles_run():
        for c, env in enumerate(singles):
            env.reset(seed=c)

        def run():
            for rows in choices:
                for c, env in enumerate(singles):
                    if not env.agents:
                        env.reset()
                    env.step(dict(zip(players, rows[c])))

        return run

    return {"soccer single envs": singles_run(), "soccer batched, 1 thread": batched(1),
            "soccer batched, 2 threads": batched(2)}


MEMORY_PROBE = """
import sys, numpy as np, pz_faultyrobots

def resident():  # bytes of this process now (Linux), not its peak: imports may have peaked higher
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmRSS:"))

env_id, copies = sys.argv[1], int(sys.argv[2])
probe = pz_faultyrobots.make(env_id)
probe.reset(seed=0)
before = resident()
batched = pz_faultyrobots.make_batched(env_id, num_envs=copies, threads=2)
batched.reset(seed=0)
shape = (copies, len(batched.possible_agents), batched.act_size)
for _ in range(20):
    batched.step(np.ones(shape, dtype=np.int64) if env_id.startswith("soccer") else np.zeros(shape))
print(before, resident())
"""


def memory(env_id: str, copies: int) -> dict | None:
    """Peak resident memory of ``copies`` copies of ``env_id`` in one batched env (a fresh process)."""
    done = subprocess.run([sys.executable, "-c", MEMORY_PROBE, env_id, str(copies)], capture_output=True, text=True)
    if done.returncode != 0:
        return None
    before, after = (int(x) for x in done.stdout.split())
    return {"env": env_id, "copies": copies, "process_before_bytes": before, "process_after_bytes": after,
            "copies_bytes": after - before}


def main(argv=None):
    parser = argparse.ArgumentParser(description="Batched envs against the physics limit and MaMuJoCo.")
    parser.add_argument("--copies", type=int, default=16)
    parser.add_argument("--steps", type=int, default=400, help="steps of every copy per round")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args(argv)
    actions = ctrl_actions(args.steps, args.copies)
    contenders = {
        "raw mj_step x5 (physics limit)": bench_raw(actions),
        "raw mj_step x5, 2 threads (the machine's ceiling)": bench_raw_threads(actions, 2),
        "MaMuJoCo Ant 4x2": bench_mamujoco(actions),
        "faulty_ant 4x2 single envs": bench_faulty_singles(actions),
        "batched 4x2, 1 thread": bench_batched(actions, 1),
        "batched 4x2, 2 threads": bench_batched(actions, 2),
        "batched 4x2 + dead(leg_1), 2 threads": bench_batched(actions, 2, ["dead(leg_1)"]),
        **soccer_contenders(args.steps, args.copies),
    }
    steps = args.steps * args.copies
    best = dict.fromkeys(contenders, 0.0)
    rounds = []
    for _ in range(args.rounds):
        rates = {}
        for name, run in contenders.items():
            start = time.perf_counter()
            run()
            rates[name] = steps / (time.perf_counter() - start)
            best[name] = max(best[name], rates[name])
        rounds.append(rates)
    limit, peer = "raw mj_step x5 (physics limit)", "MaMuJoCo Ant 4x2"
    rows = {name: {"best": best[name], "of_limit": paired_ratio(rounds, name, limit),
                   "x_peer": paired_ratio(rounds, name, peer)} for name in contenders if not name.startswith("soccer")}
    targets = [
        ("batched ant, 1 thread / physics limit", paired_ratio(rounds, "batched 4x2, 1 thread", limit), 0.9),
        ("batched ant, 2 threads / physics limit", paired_ratio(rounds, "batched 4x2, 2 threads", limit), 1.7),
        ("batched ant, 2 threads / MaMuJoCo 4x2", paired_ratio(rounds, "batched 4x2, 2 threads", peer), 3.0),
        ("batched ant, 1 thread / single envs", paired_ratio(rounds, "batched 4x2, 1 thread",
                                                             "faulty_ant 4x2 single envs"), None),
        ("raw mj_step, 2 threads / 1 thread (the machine)", paired_ratio(
            rounds, "raw mj_step x5, 2 threads (the machine's ceiling)", limit), None),
        ("batched ant, 2 threads / raw mj_step, 2 threads", paired_ratio(
            rounds, "batched 4x2, 2 threads", "raw mj_step x5, 2 threads (the machine's ceiling)"), None),
    ]
    if "soccer batched, 2 threads" in contenders:
        for name in ("soccer single envs", "soccer batched, 1 thread", "soccer batched, 2 threads"):
            rows[name] = {"best": best[name], "x_single": paired_ratio(rounds, name, "soccer single envs")}
        targets.append(("batched soccer, 2 threads / 1 thread",
                        paired_ratio(rounds, "soccer batched, 2 threads", "soccer batched, 1 thread"), 1.6))
        targets.append(("batched soccer, 1 thread / single envs",
                        paired_ratio(rounds, "soccer batched, 1 thread", "soccer single envs"), None))
    memories = [m for m in (memory("faulty_ant-v0", 64), memory("soccer_twos-v0", 64) if
                            "soccer batched, 2 threads" in contenders else None) if m is not None]

    print(f"{args.copies} copies, {args.steps} steps each per round, {args.rounds} rounds")
    print(f"{'contender':<42} {'steps/s':>9}")
    for name, row in rows.items():
        print(f"{name:<42} {row['best']:9.0f}")
    print()
    for label, ratio, target in targets:
        goal = f"(target >= {target}x)" if target else ""
        print(f"{label:<44} = {ratio['median']:.2f}x  [{ratio['min']:.2f}, {ratio['max']:.2f}]  {goal}")
    for m in memories:
        print(f"memory: {m['copies']} copies of {m['env']} = {m['copies_bytes'] / 2**20:.0f} MiB (target < 1 GiB)")
    if not args.no_write:
        path = write_result("batched_throughput", {
            "settings": {"copies": args.copies, "steps": args.steps, "rounds": args.rounds, "episode_steps": EPISODE},
            "unit": "env steps/s (all copies)",
            "rows": rows,
            "targets": [{"name": label, "ratio": ratio, "target": target} for label, ratio, target in targets],
            "memory": memories,
            "rounds": rounds,
        })
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
