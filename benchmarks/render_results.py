"""Render the benchmark result files into the docs: no number there is typed by hand.

Reads every ``benchmarks/results/<name>.json`` (written by ``results.write_result``) and writes

* ``docs/results.md``: a section per benchmark — what it measured, its settings, the date, machine
  and command its file records, and its rates round by round;
* the marked blocks of the README and of the site's pages (``docs/*.md``): the text between
  ``<!-- results:<name> -->`` and ``<!-- /results:<name> -->`` is replaced by that benchmark's
  rendering; the rest is untouched.

A benchmark gets a rendering by an entry in :data:`RENDERERS`: a function from its file's record
to Markdown (the table and the sentences that quote its numbers).

Usage: ``python benchmarks/render_results.py [--results DIR] [--readme README.md] [--docs docs/results.md]
[--pages PAGE...]``
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import re
import textwrap
from typing import Callable

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MARKED = re.compile(r"(<!-- results:(?P<name>[\w-]+) -->\n).*?(<!-- /results:(?P=name) -->)", re.DOTALL)

#: contender names as the benchmarks print them -> as the docs write them
LABELS = {
    "raw mj_step x5 (physical limit)": "raw `mj_step` × 5 (physical limit)",
    "gymnasium Ant-v5 (1 agent)": "Gymnasium `Ant-v5` (1 agent)",
    "faulty_ant 2x4": "faulty ant 2x4",
    "faulty_ant 4x2": "faulty ant 4x2",
    "faulty_ant 8x1": "faulty ant 8x1",
    "faulty_ant 4x2 + dead(leg_1)": "faulty ant 4x2 + `dead(leg_1)`",
    "faulty_ant 4x2 + noisy(leg_2) + sensor_noise(leg_3)": "faulty ant 4x2 + `noisy(leg_2)` + `sensor_noise(leg_3)`",
    "faulty_ant 8x1 + dead(leg_1)": "faulty ant 8x1 + `dead(leg_1)`",
    "raw mj_step x5 + rays": "raw `mj_step` × 5 + rays",
    "soccer_twos rays": "soccer twos, rays",
    "soccer_twos vector": "soccer twos, vector",
    "soccer_twos rays + shaping": "soccer twos, rays + shaping",
    "soccer_twos rays + faults": "soccer twos, rays + 2 faults",
}


def label(name: str) -> str:
    return LABELS.get(name, name)


def table(header: list[str], rows: list[list], align: str = "") -> str:
    """A Markdown table; ``align`` has one letter per column, ``l`` or ``r`` (default: all ``l``)."""
    rules = "|" + "|".join("---:" if a == "r" else "---" for a in (align or "l" * len(header))) + "|"
    lines = ["| " + " | ".join(str(cell) for cell in line) + " |" for line in (header, *rows)]
    return "\n".join([lines[0], rules, *lines[1:]])


def paragraph(text: str) -> str:
    """``text`` wrapped to the README's 100 columns (never inside a word)."""
    return textwrap.fill(text, 100, break_long_words=False, break_on_hyphens=False)


def machine(record: dict) -> str:
    m = record["machine"]
    cpu = f"{m['cpu_count']} × {m['cpu']}" if m.get("cpu") else f"{m['cpu_count']} CPUs"
    return f"{cpu}, {m['platform']} (Python {m['python']}, MuJoCo {m['mujoco']}, NumPy {m['numpy']})"


def measured(record: dict) -> str:
    """When, where and how a result was measured, in one sentence (with the machine's load, if recorded)."""
    load = record["data"].get("load_average_1min_before_after")
    loaded = f", 1-minute load average {load[0]:.1f} before and {load[1]:.1f} after" if load else ""
    return f"Measured on {record['date'][:10]}, on {machine(record)}{loaded}, by `{record['command']}`"


def met(value: float, target: float, at_most: bool = False) -> str:
    return "met" if (value <= target if at_most else value >= target) else "**not met**"


def spread(ratio: dict, scale: float = 1.0, digits: int = 2) -> str:
    """``min–max`` of a paired ratio over the rounds."""
    return f"{scale * ratio['min']:.{digits}f}–{scale * ratio['max']:.{digits}f}"


def contender_table(data: dict, peer: str, ratio_digits: int) -> str:
    """Best-round rate, and the median ratios to the peer and the physical limit, per contender."""
    rows = []
    for name, row in data["contenders"].items():
        cells = [label(name), f"{row['best']:.0f}", f"{row['x_peer']['median']:.{ratio_digits}f}",
                 f"{100 * row['of_limit']['median']:.1f}"]
        rows.append([f"**{c}**" for c in cells] if name == data["ours"] else cells)
    return table(["contender", "steps/s (best round)", f"× {peer}", "% of physical limit"], rows, "lrrr")


def render_env_throughput(record: dict) -> str:
    data, settings = record["data"], record["data"]["settings"]
    ours, targets = data["contenders"][data["ours"]], data["targets"]
    x_peer, of_limit = ours["x_peer"], ours["of_limit"]
    costs = "; ".join(f"{label(c['faulted'])}: {100 * c['cost']:.1f}%" for c in data["fault_costs"])
    worst = max(c["cost"] for c in data["fault_costs"])
    how = (f"{measured(record)}: {settings['rounds']} rounds of {settings['steps']} steps (episodes of "
           f"{settings['episode_steps']}), every contender once per round, back to back. Steps/s is a "
           "contender's best round; a ratio is the median over rounds of the two rates measured in the same round.")
    verdict = (f"Targets: faulty ant 4x2 ≥ {targets['x_peer']:g}× MaMuJoCo 4x2 "
               f"(measured **{x_peer['median']:.2f}×**, "
               f"{spread(x_peer)} over the rounds: {met(x_peer['median'], targets['x_peer'])}) and "
               f"≥ {100 * targets['of_limit']:.0f}% of the physical limit (**{100 * of_limit['median']:.1f}%**, "
               f"{spread(of_limit, 100, 1)}%: {met(of_limit['median'], targets['of_limit'])}); an active fault "
               f"costs ≤ {100 * targets['fault_cost']:.0f}% of the same partition's rate without it ({costs}; "
               f"{met(worst, targets['fault_cost'], at_most=True)}).")
    return "\n\n".join([paragraph(how), contender_table(data, "MaMuJoCo 4x2", 2), paragraph(verdict)])


def render_soccer_throughput(record: dict) -> str:
    data, settings = record["data"], record["data"]["settings"]
    ours, targets, cost = data["contenders"][data["ours"]], data["targets"], data["step_cost_us"]
    x_peer, of_limit = ours["x_peer"], ours["of_limit"]
    how = (f"{measured(record)}: {settings['rounds']} rounds, each timing every contender once, back to back "
           f"({settings['steps']} steps each; dm_control {settings['peer_steps']}). Steps/s is a contender's "
           "best round; a ratio is the median over rounds of the two rates measured in the same round.")
    verdict = (f"Targets: soccer twos (rays) ≥ {targets['x_peer']:g}× dm_control soccer (measured "
               f"**{x_peer['median']:.1f}×**, {spread(x_peer, digits=1)} over the rounds: "
               f"{met(x_peer['median'], targets['x_peer'])}) and ≥ {100 * targets['of_limit']:.0f}% of the physical "
               f"limit (**{100 * of_limit['median']:.1f}%**, {spread(of_limit, 100, 1)}%: "
               f"{met(of_limit['median'], targets['of_limit'])}).")
    split = (f"A step of soccer twos (rays) takes {cost['step']:.0f} µs (medians over the rounds): "
             f"{cost['physics']:.0f} µs of physics (5 steps of 0.02 s), {cost['rays']:.0f} µs of rays "
             f"(`physics.rays()`: the four `mj_multiRay` calls and their tagging) and {cost['rest']:.0f} µs of "
             "the rest (Python and NumPy: actions, rules, rewards, observations).")
    return "\n\n".join([paragraph(how), contender_table(data, "dm_control soccer", 1), paragraph(verdict),
                        paragraph(split)])


#: learner names as ``offpolicy_throughput.py`` writes them -> as the docs write them
LEARNERS = {"maddpg state": "MADDPG, state critics", "maddpg obs": "MADDPG, observation critics",
            "maddpg auto": "MADDPG, critics `auto`", "mqf": "MQF"}


def times(ratio: dict, digits: int = 2) -> str:
    """A paired ratio's median and its spread over the rounds, e.g. ``1.66× (1.50–1.80)``."""
    return f"{ratio['median']:.{digits}f}× ({spread(ratio, digits=digits)})"


def render_offpolicy_throughput(record: dict) -> str:
    data, settings, targets = record["data"], record["data"]["settings"], record["data"]["targets"]
    how = (f"{measured(record)}: batch {settings['batch']}, {settings['copies']} env copies, a buffer filled by "
           f"{settings['fill']} env steps of random actions; {settings['rounds']} rounds, each timing every "
           f"contender for {settings['updates']} updates, back to back. A cost is the median over rounds; a ratio "
           "is the median over rounds of the two costs measured in the same round (its range over the rounds "
           "in brackets).")
    rows, verdicts = [], []
    for hidden, width in data["widths"].items():
        costs, td3 = width["contenders"], width["contenders"]["SB3 TD3 Ant-v5"]["ms_per_update"]
        for name, scaling in width["scaling_8_over_2"].items():
            x_td3 = width["maddpg_4x2_over_td3"].get(name)
            rows.append([hidden.replace(",", ", "), LEARNERS.get(name, name),
                         *(f"{costs[f'{name} {p}']['ms_per_update']:.2f}" for p in ("2x4", "4x2", "8x1")),
                         times(scaling), f"{times(x_td3)}, TD3 {td3:.2f} ms" if x_td3 else ""])
            verdicts.append(f"{LEARNERS.get(name, name)} at {hidden.replace(',', '-')}: "
                            f"{met(scaling['median'], targets['scaling_8_over_2'], at_most=True)}"
                            + (f" and {met(x_td3['median'], targets['maddpg_4x2_over_td3'], at_most=True)}"
                               if x_td3 else ""))
    verdict = (f"Targets: a learner's cost per update for 8 agents ≤ {targets['scaling_8_over_2']:g}× that for 2 "
               f"agents, and MADDPG's 4x2 update ≤ {targets['maddpg_4x2_over_td3']:g}× SB3 TD3's: "
               + "; ".join(verdicts) + ".")
    header = ["hidden layers", "learner", "2x4 ms/update", "4x2", "8x1", "8 agents / 2 agents", "4x2 / SB3 TD3"]
    return "\n\n".join([paragraph(how), table(header, rows, "llrrrrr"), paragraph(verdict)])


def render_selfplay_throughput(record: dict) -> str:
    data, settings = record["data"], record["data"]["settings"]
    contenders, ratios, reference = data["contenders"], data["ratios"], data["reference"]
    target = data["targets"]["batched / every agent a slot"]
    ppo = settings["ppo"]
    how = (f"{measured(record)}: SB3 PPO (n_steps {ppo['n_steps']}, batch {ppo['batch_size']}, "
           f"{ppo['n_epochs']} epochs) on soccer twos (vector observations), {settings['rounds']} rounds, each "
           f"training every contender for {settings['slot_steps_per_round']} learner slot steps, back to back. "
           "Rates are the learner's slot steps/s (median over rounds); agent steps/s also counts the opponents; "
           "a ratio is the median over rounds of the two rates measured in the same round.")
    rows = []
    for name, row in contenders.items():
        cells = [name, row["copies"], row["learner_slots"], f"{row['median']:.0f}",
                 f"{row['median'] * row['agents_per_slot']:.0f}", f"{row['x_reference']['median']:.2f}"]
        rows.append([f"**{c}**" for c in cells] if name == data["ours"] else cells)
    header = ["contender", "copies", "learner slots", "slot steps/s", "agent steps/s", f"× {reference}"]
    batched = ratios["batched / every agent a slot"]
    copies = {name: row["copies"] for name, row in contenders.items()}
    verdict = (f"Target: self-play (batched) ≥ {target:g}× every agent a slot for the same training, i.e. as "
               f"many learner slots ({copies[data['ours']]} copies against {copies[reference]}; measured "
               f"**{times(batched)}**: {met(batched['median'], target)}). The batched opponents run "
               f"{times(ratios['batched / per agent'])} the rate of the per-agent path "
               f"(`OpponentPlayer`, one `predict` per opponent and copy), which runs "
               f"{times(ratios['per agent / every agent a slot'])} every agent a slot. Diagnostics: with random "
               f"opponents (no opponent inference) self-play runs {times(ratios['random opponents / every agent a slot'])} "
               f"every agent a slot, and batched self-play {times(ratios['batched / random opponents'])} of that "
               f"ceiling; with as many copies as the reference (half its learner slots, so twice the physics "
               f"and rollout forwards per learner sample) it runs "
               f"{times(ratios['batched 4 copies / every agent a slot'])} every agent a slot.")
    return "\n\n".join([paragraph(how), table(header, rows, "lrrrrr"), paragraph(verdict)])


def render_maac_throughput(record: dict) -> str:
    data, settings = record["data"], record["data"]["settings"]
    targets, ratios = data["targets"], data["ratios"]
    how = (f"{measured(record)}: batch {settings['batch']}, width {settings['width']} (MAAC: actors "
           f"{settings['width']}-{settings['width']}, critic encoders, {settings['attend_heads']} attention heads and "
           f"heads of {settings['width']}; MADDPG: actors and state critics {settings['width']}-{settings['width']}), "
           f"continuous actions, one torch thread; {settings['rounds']} rounds of {settings['updates']} updates per "
           "contender, back to back. A cost is the median over rounds; a ratio the median of the two costs measured "
           "in the same round (its range over the rounds in brackets).")
    work = data.get("work_ratios")
    header, align = ["contender", "agents", "ms per update"], "lrr"
    rows = [[name, row["agents"], f"{row['ms_per_update']:.1f}"] for name, row in data["contenders"].items()]
    if work:
        header, align = header + ["GFLOP per update"], align + "r"
        for row, contender in zip(rows, data["contenders"].values()):
            row.append(f"{contender['gflop_per_update']:.2f}")
    first, second = "maac 4x2 / maddpg 4x2", "maac 8x1 / maac 2x4"
    verdict = (f"Targets: MAAC 4x2 ≤ {targets[first]:g}× MADDPG 4x2 (measured **{times(ratios[first])}**: "
               f"{met(ratios[first]['median'], targets[first], at_most=True)}) and MAAC 8x1 ≤ {targets[second]:g}× "
               f"MAAC 2x4 (**{times(ratios[second])}**: {met(ratios[second]['median'], targets[second], at_most=True)}); "
               f"4x2 over 2x4: {times(ratios['maac 4x2 / maac 2x4'])}.")
    if work:
        verdict += (f" The floating-point work alone (matrix products forward and backward, counted by torch's "
                    f"FlopCounterMode) is {work[first]:.2f}× and {work[second]:.2f}× respectively.")
        below = [name for name in (first, second) if work[name] > targets[name]]
        if below:
            verdict += (" " + " and ".join(f"the target {name} ≤ {targets[name]:g}×" for name in below).capitalize()
                        + (" asks" if len(below) == 1 else " ask") + " for less time than that work ratio: MAAC "
                        "evaluates its whole critic three times an update (target, loss, the policy step) and every "
                        "agent's critic reads every agent.")
    return "\n\n".join([paragraph(how), table(header, rows, align), paragraph(verdict)])


def render_onpolicy_throughput(record: dict) -> str:
    data, settings = record["data"], record["data"]["settings"]
    reference, targets, ratios = data["reference"], data["targets"], data["ratios"]
    ppo = settings["ppo"]
    how = (f"{measured(record)}: faulty ant {settings['partition']} `{settings['preset']}`, {settings['copies']} env "
           f"copies, {settings['steps']} env steps of training (updates included) per contender and round, "
           f"{settings['rounds']} rounds, one torch thread. MAPPO, HAPPO and HATRPO at HARL's MaMuJoCo defaults "
           f"(rollouts of {settings['configs']['happo']['n_steps']} steps of each copy, networks "
           f"{settings['configs']['happo']['hidden'].replace(',', '-')}); {reference} as the learning benchmark runs "
           f"it (n_steps {ppo['n_steps']} per slot, minibatches of {ppo['batch_size']}, {ppo['n_epochs']} epochs). "
           "A rate is the median over rounds; a ratio the median of the ratios within a round (range in brackets).")
    rows = [[name if name == reference else name.upper(), f"{rate:.0f}", "1" if name == reference else times(ratios[name])]
            for name, rate in data["rates"].items()]
    verdict = "Targets: " + "; ".join(f"{name.upper()} ≥ {target:g}× {reference} (**{times(ratios[name])}**: "
                                      f"{met(ratios[name]['median'], target)})" for name, target in targets.items()) + "."
    return "\n\n".join([paragraph(how), table(["learner", "env steps/s", f"× {reference}"], rows, "lrr"),
                          paragraph(verdict)])


def render_soak(record: dict) -> str:
    data, settings = record["data"], record["data"]["settings"]
    rows = []
    for name, r in data["rows"].items():
        rows.append([name, r["steps"], r["episodes"], r["schedule_changes"], r["refused"], r["exceptions"],
                     r["non_finite"], r["physics_unstable"]])
    total = sum(r["steps"] for r in data["rows"].values())
    bad = sum(r["exceptions"] + r["non_finite"] + r["refused_but_changed"] for r in data["rows"].values())
    rss = data["rss_mb"]
    how = (f"{measured(record)}: {settings['steps']} env steps per configuration (after a warm-up of "
           f"{settings['warmup_steps']}), a new random fault schedule every {settings['change_every']} steps, "
           f"seed {settings['seed']}.")
    verdict = (f"{total} env steps in all: {bad} exceptions, non-finite values or refused schedules that changed "
               f"an env; resident memory {rss['start']:.1f} MB after the warm-up and {rss['end']:.1f} MB at the end "
               f"({rss['growth']:+.1f} MB; the soak fails above {data['max_rss_growth_mb']:g} MB).")
    header = ["env", "steps", "episodes", "schedules", "refused", "exceptions", "non-finite", "physics_unstable"]
    return "\n\n".join([paragraph(how), table(header, rows, "lrrrrrrr"), paragraph(verdict)])


#: algorithm keys as ``learning.py`` writes them -> the README's row names
POLICIES = {"ppo": "PPO, shared", "mqf": "MQF, VDN", "mqf_qmix": "MQF, QMIX", "maac": "MAAC, attention critics",
            "mappo": "MAPPO, an actor per agent", "happo": "HAPPO", "hatrpo": "HATRPO"}


def short_name(algo: str, settings: dict) -> str:
    """A learner's name in running text: ``MADDPG``, ``MQF`` (``MQF (VDN)`` beside ``MQF (QMIX)``)."""
    if algo == "mqf_qmix":
        return "MQF (QMIX)"
    if algo == "mqf":
        return "MQF (VDN)" if "mqf_qmix" in settings.get("configs", {}) else "MQF"
    return policy_name(algo, settings).split(",")[0]


def policy_name(algo: str, settings: dict) -> str:
    if algo == "maddpg":
        critic = settings.get("configs", {}).get("maddpg", {}).get("critic_input", settings.get("maddpg_critic"))
        return {"state": "MADDPG, critics on `state()`", "obs": "MADDPG, critics on all observations"}.get(
            critic, f"MADDPG, critics `{critic}`")
    return POLICIES.get(algo, algo)


def mean_std(values: list[float], digits: int = 1) -> str:
    import statistics

    return f"{statistics.fmean(values):.{digits}f} ± {statistics.pstdev(values):.{digits}f}"


#: Two-sided 95% quantiles of Student's t by degrees of freedom (1-10), for confidence intervals
#: of a mean over a few seeds.
T95 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306, 9: 2.262, 10: 2.228}


def ci95(values: list[float], digits: int = 1) -> str:
    """The 95% confidence interval of the mean over seeds (Student's t), as ``[low, high]``."""
    import statistics

    n = len(values)
    if n < 2:
        return "—"
    half = T95.get(n - 1, 1.96) * statistics.stdev(values) / n**0.5
    mean = statistics.fmean(values)
    return f"[{mean - half:.{digits}f}, {mean + half:.{digits}f}]"


def render_learning(record: dict) -> str:
    data, settings = record["data"], record["data"]["settings"]
    algos, random = data["algos"], data["random"]
    how = (f"{measured(record)}: faulty ant {settings['partition']} `{settings['preset']}`, "
           f"{settings['env_steps']} env steps ({settings['env_steps'] * settings['agents']} agent-slot steps) "
           f"per seed in {settings['n_envs']} copies, seeds {', '.join(map(str, settings['seeds']))}; random "
           f"actions on the same env and seeds ({random['episodes']} episodes). Returns are over a 100-step "
           "episode (mean over agents, which share the reward); mean ± standard deviation over seeds and the "
           "95% confidence interval of the mean (Student's t), the seeds' values in parentheses. Env steps/s is "
           "the mean over seeds of a run's training rate.")
    reused = settings.get("reused_runs") or []
    if reused:
        stamps = sorted(re.search(r"__(\d{8}-\d{6})", os.path.basename(r.rstrip("/"))).group(1) for r in reused)
        when = lambda stamp: f"{stamp[:4]}-{stamp[4:6]}-{stamp[6:8]} {stamp[9:11]}:{stamp[11:13]}"  # noqa: E731
        total = sum(len(a.get("runs", [])) for a in algos.values())
        how += (f" {len(reused)} of the {total} runs were trained by earlier invocations with the same configuration "
                f"and taken as they were (`--reuse`), started between {when(stamps[0])} and {when(stamps[-1])}, "
                "often beside another run on the 2 cores: their rates are indicative.")
    known = ("maddpg", "mqf", "mqf_qmix", "maac", "mappo", "happo", "hatrpo", "ppo")
    order = [a for a in known if a in algos] + [a for a in algos if a not in known]
    rows = []
    for algo in order:
        r = algos[algo]
        rows.append([f"{policy_name(algo, settings)} (seeds: {', '.join(f'{v:.1f}' for v in r['last10'])})",
                     f"**{mean_std(r['last10'])}** {ci95(r['last10'])}", f"**{mean_std(r['eval'])}** {ci95(r['eval'])}",
                     f"{r['env_steps_per_s']:,.0f}"])
    rows.append(["random actions", "—", f"{random['mean']:.1f} ± {random['std']:.1f}", ""])
    header = ["policy", "return, last 10% of training episodes",
              f"deterministic evaluation ({settings['eval_episodes']} episodes)", "env steps/s"]
    parts = [paragraph(how), table(header, rows, "lrrr")]
    configs = settings.get("configs", {})
    said = []
    if "ppo" in configs:
        c = configs["ppo"]
        said.append(f"PPO `n_steps` {c['n_steps']} per slot, batch {c['batch_size']}, {c['n_epochs']} epochs, "
                    f"hidden {c['net_arch'].replace(',', '-')}")
    if "maac" in configs:
        c = configs["maac"]
        said.append(f"MAAC batch {c['batch_size']}, actors {c['hidden'].replace(',', '-')}, critics {c['critic_hidden']} "
                    f"with {c['attend_heads']} heads, {c['updates_per_step']} updates every {c['update_every']} env "
                    f"steps, temperature {c['alpha']:g}")
    for algo in ("maddpg", "mqf", "mqf_qmix"):
        if algo in configs:
            c = configs[algo]
            said.append(f"{short_name(algo, settings)} batch {c['batch_size']}, hidden {c['hidden'].replace(',', '-')}, "
                        f"{c['updates_per_step']} gradient update per step of the {settings['n_envs']} copies, "
                        f"{c['learning_starts']} steps of random actions first"
                        + (f", {c['n_samples']} sampled actions per bootstrap target in "
                           f"{c['target_sample_sets']} sets, coefficient scaling {c['coefficient_scaling']:g}"
                           if algo.startswith("mqf") else ""))
    onpolicy = [a for a in ("mappo", "happo", "hatrpo") if a in configs]
    if onpolicy:
        c = configs[onpolicy[0]]
        said.append(f"{', '.join(a.upper() for a in onpolicy)} at HARL's MaMuJoCo defaults: rollouts of "
                    f"{c['n_steps']} steps of each copy, networks {c['hidden'].replace(',', '-')}"
                    + (f", HATRPO's KL bound {configs['hatrpo']['kl_threshold']:g}" if "hatrpo" in configs else ""))
    if said:
        source = f"benchmarks/results/{record.get('benchmark', 'learning')}.json"
        parts.append(paragraph("Settings: " + "; ".join(said) + "; the rest as the learners' defaults "
                               f"(`{source}` lists them all)."))
    if len(order) > 1:
        by_return = sorted(order, key=lambda a: -algos[a]["last10_mean"])
        by_eval = sorted(order, key=lambda a: -algos[a]["eval_mean"])
        fastest = max(order, key=lambda a: algos[a]["env_steps_per_s"])
        others = [a for a in order if a != fastest]
        rates = ", ".join(f"{algos[fastest]['env_steps_per_s'] / algos[a]['env_steps_per_s']:.1f}× "
                          f"{short_name(a, settings)}'s" for a in others)
        parts.append(paragraph(
            "At this budget, ranked by the return of the last 10% of training: "
            + ", ".join(short_name(a, settings) for a in by_return)
            + "; by deterministic evaluation: " + ", ".join(short_name(a, settings) for a in by_eval)
            + f". {short_name(fastest, settings)} trains at the highest rate ({rates} env steps/s)."))
    return "\n\n".join(parts)


def render_pretrained(record: dict) -> str:
    data, settings = record["data"], record["data"]["settings"]
    random = data["random"]
    ants = {n: e for n, e in data["policies"].items() if "none" in e["evaluation"]}
    teams = {n: e for n, e in data["policies"].items() if "vs random" in e["evaluation"]}
    parts = [paragraph(
        f"{measured(record)}: deterministic evaluation. Faulty ant: {settings['episodes']} episodes of "
        f"{settings['env']} per condition from seed {settings['evaluation_seed']} (mean ± standard deviation over "
        "episodes), a uniformly random policy on the same env as the peer. Soccer: "
        f"{settings['episodes']} games on each side against the random and the scripted team (first goal wins, "
        "400 steps at most), won–drawn–lost and the win rate over decided games.")]
    if ants:
        rows = []
        for name, entry in ants.items():
            ev = entry["evaluation"]
            rows.append([f"`pretrained:{name}`", entry["description"],
                         f"{ev['none']['mean_return']:.1f} ± {ev['none']['std_return']:.1f} "
                         f"({ev['none']['mean_return'] / random['mean']:.1f}× random)",
                         f"{ev['dead(leg_1)']['mean_return']:.1f} ± {ev['dead(leg_1)']['std_return']:.1f}",
                         f"{entry['bytes'] / 1e3:.0f} kB"])
        rows.append(["random actions", "uniform in [-1, 1]", f"{random['mean']:.1f} ± {random['std']:.1f}", "", ""])
        parts.append(table(["policy", "what", "return, healthy", "return, `dead(leg_1)`", "file"], rows, "llrrr"))
    if teams:
        def record_of(r):
            decided = r["won"] + r["lost"]
            rate = f", {r['won'] / decided:.0%} of decided" if decided else ""
            return f"{r['won']}–{r['drawn']}–{r['lost']}{rate}"

        rows = [[f"`pretrained:{name}`", entry["description"], record_of(entry["evaluation"]["vs random"]),
                 record_of(entry["evaluation"]["vs scripted"]), f"{entry['bytes'] / 1e3:.0f} kB"]
                for name, entry in teams.items()]
        parts.append(table(["team", "what", "vs the random team", "vs the scripted team", "file"], rows, "llrrr"))
    by_command: dict[str, list[str]] = {}
    for name, entry in data["policies"].items():
        by_command.setdefault(entry["command"], []).append(f"`{name}`")
    commands = [f"{' and '.join(names)}: `{command}`" for command, names in by_command.items()]
    parts.append(paragraph("Trained by the package's own commands — " + "; ".join(commands) + " (policies of one "
                           "command are one run: the healthy faulty ant is its checkpoint at the fault, the other its "
                           "end)."))
    return "\n\n".join(parts)


SOCCER_TEAMS = {"maddpg": "MADDPG, discrete (critics on the state)", "mqf": "MQF, continuous (VDN)",
                "maac": "MAAC, discrete (attention critics)",
                "random": "random", "scripted": "scripted striker + goalkeeper"}


def render_soccer_offpolicy(record: dict) -> str:
    data, settings = record["data"], record["data"]["settings"]
    how = (f"{measured(record)}: {settings['env_steps']} env steps of training per learner in "
           f"{settings['copies']} copies, {settings.get('obs_type', 'vector')} observations, seed {settings['seed']}, "
           f"reward scale {settings['reward_scale']:g}; "
           f"then {settings['games']} games of up to {settings['max_cycles_games']} steps against random purple "
           "players.")
    rows = []
    for name, team in data["teams"].items():
        train = team.get("train")
        rows.append([SOCCER_TEAMS.get(name, name), f"{team['wins']}–{team['draws']}–{team['losses']}",
                     f"{team['goals_for']}:{team['goals_against']}", f"{100 * team['facing_ball']:.1f}%",
                     f"{train['env_steps_per_s']:,.0f}" if train else ""])
    header = ["blue team", "won–drawn–lost", "goals", "steps a blue player faces the ball", "env steps/s"]
    trained = [(n, t["train"]) for n, t in data["teams"].items() if t.get("train")]
    returns = "; ".join(f"{SOCCER_TEAMS.get(n, n).split(',')[0]}: {t['return_first10']:.3f} → {t['return_last10']:.3f} "
                        f"over {t['episodes']} episodes" for n, t in trained)
    parts = [paragraph(how), table(header, rows, "lrrrr")]
    if returns:
        parts.append(paragraph(f"Training return (scaled), mean of the first and of the last 10% of episodes: "
                               f"{returns}."))
    return "\n\n".join(parts)


#: benchmark name -> its rendering (for the README block and the docs section)
def render_experiment_throughput(record: dict) -> str:
    data, settings = record["data"], record["data"]["settings"]
    how = (f"{measured(record)}: {settings['trials']} experiment trials per setting, each a healthy faulty ant "
           f"{settings['partition']} `{settings['preset']}` run of {settings['steps']} env steps of "
           f"{settings['algo'].upper()} ({settings['n_envs']} copies) plus its {settings['eval_episodes']} evaluation "
           "episodes, as Ray Tune trials (one CPU and one torch thread each, workers reused) on a local Ray started once "
           f"({data['ray_init_s']:.1f} s, not counted).")
    rows = [[f"Ray Tune, {k} at once", f"{r['wall_s']:.0f}", f"{r['trials_per_hour']:.1f}",
             f"{sum(r['trial_wall_s']) / len(r['trial_wall_s']):.1f}"] for k, r in data["rows"].items()]
    rows += [[f"plain processes, {k} at once", f"{r['wall_s']:.0f}", f"{r['trials_per_hour']:.1f}",
              f"{sum(r['trial_wall_s']) / len(r['trial_wall_s']):.1f}"] for k, r in data.get("plain", {}).items()]
    verdict = (f"Two trials at once give **{data['ratio']:.2f}×** the trial throughput of one at a time on Ray "
               f"(target ≥ {data['target']:g}×: {met(data['ratio'], data['target'])})")
    if "plain_ratio" in data:
        verdict += (f"; the same trials in plain processes without Ray give {data['plain_ratio']:.2f}×, what this "
                    "machine itself gives two processes at once")
    verdict += (f". Ray's overhead per trial (wall time per trial one at a time, minus the time inside the trial): "
                f"**{data['overhead_per_trial_s']:.1f} s**.")
    if data.get("before"):
        then = data["before"]
        verdict += (f" Against the code before (measured just before, {then['date'][:10]}, `{then['command']}`): "
                    f"two at once give **{data['rows']['2']['trials_per_hour']:.1f}** trials per hour, before "
                    f"{then['trials_per_hour_2']:.1f}: **{then['x_before']:.2f}×**.")
    return "\n\n".join([paragraph(how), table(["trials", "wall time (s)", "trials per hour",
                                                "inside a trial (s)"], rows, "lrrr"), paragraph(verdict)])


def render_experiment_scheduling(record: dict) -> str:
    """One seed's malfunction experiment at ``--jobs 2``, handed out a wave at a time (the base)
    and ready-first (``experiment_scheduling.py``)."""
    data, settings = record["data"], record["data"]["settings"]
    how = (f"{measured(record)}: `experiment malfunction`, {settings['algo'].upper()}, one seed, T = "
           f"{settings['steps']:,} env steps with the fault at {settings['fault_step']:,} (the healthy run, two from "
           f"the start, two continuations), `--jobs {settings['jobs']}`, the whole command from each tree in turn.")
    rows = [[k + 1, f"{r['base']:.1f}", f"{r['now']:.1f}"] for k, r in enumerate(data["rounds"])]
    s = data["speedup"]
    verdict = (f"Handing out each continuation as soon as its parent is done takes the experiment "
               f"**{s['median']:.2f}×** faster than a wave at a time (rounds {s['min']:.2f}–{s['max']:.2f}×).")
    return "\n\n".join([paragraph(how), table(["round", "a wave at a time (s)", "ready-first (s)"], rows, "rrr"),
                         paragraph(verdict)])


def render_healthy_curves(record: dict) -> str:
    """The learners' healthy curves (``healthy_curves.py``): the IQM over seeds at a few steps and
    whether the curve is flat by its end (the script's plateau rule); for the anchor task beside
    HARL's published returns at 2M env steps."""
    data, settings = record["data"], record["data"]["settings"]
    how = (f"{measured(record)}: {settings['env']}; evaluations of {settings['eval_episodes']} deterministic "
           f"episodes every {settings['eval_every']:,} env steps (the last grid run; each run records its own), "
           f"one core per run, {', '.join(f'{k} {v}' for k, v in data['versions'].items())}.")
    rows = []
    for name, entry in data["learners"].items():
        curve = entry["curve"]
        picks = [curve[len(curve) * k // 4 - 1] for k in (1, 2, 3, 4)]
        cells = [f"{p['iqm']:.1f} ({p['step']:,})" for p in picks]
        plateau = entry.get("plateau")
        if plateau is None:
            flat = "too few points"
        elif plateau["flat"]:
            flat = f"flat: 90% of its final {plateau['final']:.1f} from {plateau['plateau_step']:,}"
        else:
            change = plateau["final"] / plateau["previous_fifth"] - 1 if plateau["previous_fifth"] else float("nan")
            flat = f"still rising: last fifth {plateau['final']:.1f}, {change:+.0%} over the fifth before"
        harl = data.get("harl_2m", {}).get(name.split("@")[0])
        rows.append([name, ", ".join(map(str, entry["seeds"])), *cells, flat, f"{harl:,}" if harl else ""])
    header = ["learner", "seeds", "IQM at a quarter (env step)", "at half", "at three quarters", "at the end",
              "plateau (5% rule)"]
    if data.get("harl_2m"):
        header.append("HARL at 2M (Ant-v2)")
    else:
        rows = [r[:-1] for r in rows]
    return "\n\n".join([paragraph(how), table(header, rows, "ll" + "r" * (len(header) - 2))])


#: the mutation rows in the order the docs list them, and how they are named there
MUTATION_ROWS = {"maddpg": "MADDPG", "mqf_vdn": "MQF, VDN", "qmix": "MQF, QMIX", "maac": "MAAC",
                 "replay": "replay buffer, nets", "demonstrations": "demonstrations", "mappo": "MAPPO",
                 "happo": "HAPPO", "hatrpo": "HATRPO", "gae": "GAE", "value_norm": "value normalisation",
                 "onpolicy_core": "on-policy core", "report_metrics": "report: metrics",
                 "report_stats": "report: statistics", "report_claims": "report: claims", "tournament": "tournament"}


def render_mutation(record: dict) -> str:
    data = record["data"]
    summary = data["summary"]
    order = [k for k in MUTATION_ROWS if k in summary] + sorted(k for k in summary if k not in MUTATION_ROWS)
    rows = [[MUTATION_ROWS.get(k, k), summary[k]["total"], summary[k]["killed"], summary[k]["equivalent"],
             summary[k]["survived"]] for k in order]
    totals = {key: sum(s[key] for s in summary.values()) for key in ("total", "killed", "equivalent", "survived")}
    rows.append(["**all**", f"**{totals['total']}**", f"**{totals['killed']}**", f"**{totals['equivalent']}**",
                 f"**{totals['survived']}**"])
    text = [paragraph(
        f"`make mutation` applied {totals['total'] - totals['equivalent']} declared one-line bugs "
        f"(`benchmarks/mutations/`), one at a time, each against the tests that cover it, in "
        f"{data['seconds'] / 60:.1f} minutes with {data['settings']['jobs']} workers; "
        f"{totals['killed']} were caught, {totals['survived']} survived, and {totals['equivalent']} "
        + ("is declared equivalent (it cannot change any result; the reason is below)." if totals["equivalent"] == 1
           else "are declared equivalent (they cannot change any result; the reasons are below).")), "",
        table(["what it breaks", "mutants", "killed", "equivalent", "survived"], rows, "lrrrr")]
    survivors = [m for m in data["mutants"] if m["status"] == "survived"]
    if survivors:
        text += ["", "Survivors (a test is missing):", ""] + [
            f"* `{m['id']}` — `{m['file']}:{m['line']}`" for m in survivors]
    equivalent = [m for m in data["mutants"] if m["status"] == "equivalent"]
    if equivalent:
        text += ["", "Equivalent mutants:", ""] + [f"* `{m['id']}` — {m['reason']}" for m in equivalent]
    return "\n".join(text)


def render_batched_throughput(record: dict) -> str:
    data, settings = record["data"], record["data"]["settings"]
    how = (f"{measured(record)}: {settings['copies']} copies of every contender, {settings['steps']} steps of "
           f"each copy per round (episodes of {settings['episode_steps']}), {settings['rounds']} rounds timing every "
           "contender once, back to back. Steps/s counts the steps of all copies (best round); a ratio is the "
           "median over rounds of two rates of the same round (min–max in brackets).")
    rows = [[label(name), f"{row['best']:.0f}"] for name, row in data["rows"].items()]
    verdicts = []
    for target in data["targets"]:
        ratio = target["ratio"]
        goal = (f" (target ≥ {target['target']:g}×: {met(ratio['median'], target['target'])})"
                if target["target"] else "")
        verdicts.append(f"* {target['name']}: **{ratio['median']:.2f}×** ({spread(ratio)}){goal}")
    for m in data.get("memory", []):
        verdicts.append(f"* memory of {m['copies']} copies of `{m['env']}` in one batched env: "
                        f"**{m['copies_bytes'] / 2**20:.0f} MiB** (target < 1 GiB: {met(m['copies_bytes'], 2**30, True)})")
    return "\n\n".join([paragraph(how), table(["contender", "env steps/s (best round)"], rows, "lr"),
                         "\n".join(verdicts)])


def render_training_throughput(record: dict) -> str:
    data, settings = record["data"], record["data"]["settings"]
    how = (f"{measured(record)}: training runs through the CLI (faulty ant 4x2 `PAPER_R2`, 4 copies; "
           f"{settings['steps']} env steps, off-policy learners {settings['off_policy_steps']} from their 100th "
           f"step), each in a fresh process pinned to one core, this tree against the base tree "
           f"`{settings.get('base_commit') or os.path.basename(settings['base'].rstrip('/'))}` (the last commit before "
           "the work), alternating, "
           f"{settings['rounds']} rounds. A rate is the run's own env steps/s (`summary.txt`); a ratio is the median "
           "over rounds of the two rates of one round.")
    rows = [[r["algo"].upper(), f"{r['today']:.0f}", f"{r['now']:.0f}", f"{r['ratio']['median']:.2f}× "
             f"({spread(r['ratio'])})", f"≥ {r['target']:g}×: {met(r['ratio']['median'], r['target'])}"]
            for r in data["rows"]]
    text = [paragraph(how), table(["learner", "before (env steps/s)", "now", "now / before", "target"], rows,
                                  "lrrrl")]
    if data.get("two_cores"):
        two = data["two_cores"]
        text.append(paragraph(f"HAPPO on two cores (`{settings['two_cores']} --torch-threads 2`) over one core: "
                              f"**{two['median']:.2f}×** ({spread(two)}; target ≥ 1.6×: {met(two['median'], 1.6)})."))
    return "\n\n".join(text)


def render_install_footprint(record: dict) -> str:
    """The set-up's time and disk, one sentence (the README's install line)."""
    data = record["data"]
    by = {r["extra"]: r for r in data["installs"]}
    what = {"baselines": "`make demo`'s install (the package with its baselines)",
            "test": "`make test`'s (the test extras)"}
    parts = [f"{what.get(extra, f'`.[{extra}]`')}: {r['seconds'] / 60:.1f} min and {r['bytes'] / 2**30:.2f} GiB"
             for extra, r in by.items()]
    return paragraph(f"Set-up, each in a fresh virtual environment: {'; '.join(parts)} ({measured(record)}, 1-minute "
                     f"load average {data['load_average']:.1f}, packages from a local index).")


def render_robustness_speed(record: dict) -> str:
    data = record["data"]
    return paragraph(
        f"The standard suite ({data['conditions']} conditions with healthy, {data['episodes']} episodes each) on "
        f"`{data['policy']}`: **{min(data['seconds']):.0f} s** with {data['threads']} threads, "
        f"{data['ratio_to_target']:.2f} of the 10-minute target "
        f"({met(min(data['seconds']), data['target_seconds'], at_most=True)}); two runs gave the same returns: "
        f"{'yes' if data['deterministic'] else '**no**'} ({measured(record)}, 1-minute load average "
        f"{data['load_average']:.1f}).")


def render_training_profile(record: dict) -> str:
    """Where a run's time goes, and its floor (``training_profile.py``)."""
    data, settings = record["data"], record["data"]["settings"]
    base = settings.get("base_commit") or os.path.basename(settings.get("base", "").rstrip("/"))
    how = (f"{measured(record)}: one training run per learner and round through the CLI (faulty ant 4x2 `PAPER_R2`, "
           f"4 copies, one core, {settings['steps']} env steps; off-policy learners {settings['off_policy_steps']} "
           "from their 100th step) with wall-clock timers around the parts of its loop, and a short run of the same "
           "command whose updates `torch.profiler` splits; the round with the median rate is shown.")
    parts = list(data["rows"][0]["seconds"])
    header = ["part"] + [r["algo"].upper() for r in data["rows"]]
    rows = [[part] + [f"{r['seconds'][part]:.2f} s ({r['shares'][part]:.0%})" for r in data["rows"]] for part in parts]
    rows.append(["**the run** (env steps/s)"] + [f"{r['wall']:.2f} s ({r['rate']:.0f})" for r in data["rows"]])
    rows.append(["**floor**: physics + matrix products + layer norms (env steps/s)"]
                + [f"{r['floor_seconds']:.2f} s ({r['floor_rate']:.0f})" for r in data["rows"]])
    text = [paragraph(how), table(header, rows, "l" + "r" * len(data["rows"]))]
    sentences = []
    for r in data["rows"]:
        line = (f"{r['algo'].upper()} runs at {r['rate'] / r['floor_rate']:.0%} of its floor: were everything but the "
                f"physics and the update's matrix products and layer norms free, it would train "
                f"{r['floor_rate'] / r['rate']:.2f}× faster")
        if "floor_over_base" in r:
            line += (f"; against the code before the work (`{base}`, measured in the same rounds) it trains "
                     f"**{r['now_over_base']:.2f}×**, and its floor is **{r['floor_over_base']:.2f}×**")
            if r.get("target") and "base_rate" in r:
                need = r["steps"] / (r["target"] * r["base_rate"])  # the run's seconds at the target
                if need <= r["floor_seconds"]:
                    line += (f". Its target, ≥ {r['target']:g}× the code before, is beyond that floor: no rewrite "
                             "keeping this arithmetic reaches it on one core")
                else:
                    cut = 1 - (need - r["floor_seconds"]) / (r["wall"] - r["floor_seconds"])
                    line += (f". Its target, ≥ {r['target']:g}× the code before, would take removing "
                             f"{cut:.0%} of the time the run spends outside its floor")
        if "two_cores_bound" in r:
            line += (f". On two cores, were the physics and those kernels halved and the rest not, it would train "
                     f"at most **{r['two_cores_bound']:.2f}×** its one-core rate (target for one run on two cores: "
                     f"≥ 1.6×: {'within reach' if r['two_cores_bound'] >= 1.6 else '**beyond the bound**'})")
        sentences.append(line + ".")
    text.append(paragraph(" ".join(sentences)))
    return "\n\n".join(text)


def render_learning_identity(record: dict) -> str:
    """Each learner's run against the code before the work, bit for bit (``learning_identity.py``)."""
    data, settings = record["data"], record["data"]["settings"]
    base = settings.get("base_commit") or os.path.basename(settings["base"].rstrip("/"))
    rows = [[r["algo"].upper(), f"{r['steps']}", f"{r['episodes']}", r["eval_now"], r["eval_base"],
             "**identical**" if r["identical"] else f"differs from episode {r['first_difference']}"]
            for r in data["rows"]]
    same = [r["algo"].upper() for r in data["rows"] if r["identical"]]
    again = data.get("relearned", {})
    differing = [r["algo"] for r in data["rows"] if not r["identical"]]
    verdict = (f"All {len(same)} learners learn exactly as before: their learning benchmarks stand unchanged."
               if len(same) == len(data["rows"]) else
               f"Identical: {', '.join(same) or 'none'}: their learning benchmarks stand unchanged. "
               + ("".join(f"{a.upper()} differs (its arithmetic changed) and its learning benchmark was re-run "
                          f"below. " for a in differing if a in again)
                  + "".join(f"{a.upper()} differs and its learning benchmark is still to re-run. "
                            for a in differing if a not in again)))
    parts = [
        paragraph(f"{measured(record)}: the same training command (faulty ant 4x2 `PAPER_R2`, 4 copies, seed 0, one "
                  f"thread) in this tree and in the code before the throughput work (`{base}`), each in a fresh "
                  "process; every episode return (17 digits) and the final deterministic evaluation compared "
                  "exactly."),
        table(["learner", "env steps", "episodes", "evaluation now", "before", "episode returns"], rows, "lrrrrl"),
        paragraph(verdict.strip())]
    if again:
        names = {"last10": "last 10% of training returns", "eval": "final evaluation"}
        relearned_rows = [[algo.upper(), f"`{found['file']}.json`, {found['seeds']} seeds", names[key],
                           f"{v['mean']:.2f}", f"{v['earlier_mean']:.2f} [{v['earlier_interval'][0]:.2f}, "
                           f"{v['earlier_interval'][1]:.2f}] ({found['earlier_seeds']} seeds)",
                           "**inside**" if v["inside"] else "outside"]
                          for algo, found in again.items() for key in ("last10", "eval") for v in [found[key]]]
        parts += [paragraph("The learners that differ, their learning benchmark re-run (`benchmarks/learning.py`, "
                            "200k env steps, the same seeds) against the earlier one (`learning.json`): the new "
                            "mean over seeds against the earlier seeds' mean and its 95% t-interval."),
                  table(["learner", "re-run", "measure", "mean now", "earlier mean [95% interval]", "verdict"],
                        relearned_rows, "lllrrl")]
    return "\n\n".join(parts)


def render_selfplay_cli(record: dict) -> str:
    """Soccer self-play through the CLI against every agent a slot (``selfplay_cli.py``)."""
    data, settings = record["data"], record["data"]["settings"]
    names = list(data["contenders"])
    rows = [[f"{k + 1}"] + [f"{row[n]['rate']:.0f} ({row[n]['wall']:.1f} s)" for n in names]
            for k, row in enumerate(data["rounds"])]
    ratio = data["ratio"]
    return "\n\n".join([
        paragraph(f"{measured(record)}: SB3 PPO on soccer twos (`{settings['obs_type']}` observations, n_steps "
                  f"{settings['ppo']['n_steps']}, batch {settings['ppo']['batch_size']}) through the CLI, 16 learner "
                  f"slots either way and {settings['slot_steps']} learner slot steps a run, each run in a fresh "
                  "process on one core, alternating: "
                  + "; ".join(f"{n} `{data['contenders'][n]}`" for n in names) + "."),
        table(["round"] + [f"{n} (learner slot steps/s)" for n in names], rows, "l" + "r" * len(names)),
        paragraph(f"Self-play trains at **{ratio['median']:.2f}×** the rate of every agent a slot ({spread(ratio)}; "
                  f"target ≥ {data['target']:g}×: {met(ratio['median'], data['target'])}). It simulates twice the "
                  "copies for the same learner samples and plays the opponents besides.")])


RENDERERS: dict[str, Callable[[dict], str]] = {
    "selfplay_cli": render_selfplay_cli,
    "training_profile": render_training_profile,
    "learning_identity": render_learning_identity,
    "experiment_scheduling": render_experiment_scheduling,
    "install_footprint": render_install_footprint,
    "robustness_speed": render_robustness_speed,
    "batched_throughput": render_batched_throughput,
    "training_throughput": render_training_throughput,
    "env_throughput": render_env_throughput,
    "soccer_throughput": render_soccer_throughput,
    "offpolicy_throughput": render_offpolicy_throughput,
    "selfplay_throughput": render_selfplay_throughput,
    "learning": render_learning,
    "learning_maddpg_obs": render_learning,
    "learning_maac": render_learning,
    "learning_hatrpo": render_learning,
    "learning_8x1": render_learning,
    "soccer_offpolicy_rays": render_soccer_offpolicy,
    "soccer_offpolicy": render_soccer_offpolicy,
    "soak": render_soak,
    "maac_throughput": render_maac_throughput,
    "onpolicy_throughput": render_onpolicy_throughput,
    "experiment_throughput": render_experiment_throughput,
    "pretrained": render_pretrained,
    "mutation": render_mutation,
    "healthy_curves": render_healthy_curves,
    "healthy_curves_2m": render_healthy_curves,
    "healthy_curves_4m": render_healthy_curves,
    "anchor_curves": render_healthy_curves,
}


def read_results(results_dir: str) -> dict[str, dict]:
    """Every result file in ``results_dir``, by benchmark name."""
    records = {}
    for path in sorted(glob.glob(os.path.join(results_dir, "*.json"))):
        with open(path) as f:
            records[os.path.splitext(os.path.basename(path))[0]] = json.load(f)
    return records


def render(name: str, record: dict) -> str:
    if name not in RENDERERS:
        raise KeyError(f"no renderer for benchmark {name!r}; add one to RENDERERS (have: {', '.join(RENDERERS)})")
    return RENDERERS[name](record)


def rounds_table(data: dict) -> str:
    """Every contender's rate round by round (a round's entry a number, or a run's record with its
    ``rate``)."""
    rounds, digits = data["rounds"], data.get("round_digits", 0)
    header = ["contender", *(f"round {i + 1}" for i in range(len(rounds)))]

    def rate(value):
        return value["rate"] if isinstance(value, dict) else value

    return table(header, [[label(name), *(f"{rate(r[name]):.{digits}f}" for r in rounds)] for name in rounds[0]],
                 "l" + "r" * len(rounds))


def setting(value) -> str:
    """A setting's value as the docs write it: nested values as JSON."""
    return json.dumps(value) if isinstance(value, (dict, list, tuple)) else str(value)


def render_docs(records: dict[str, dict]) -> str:
    """``docs/results.md``: a section per benchmark that has a renderer."""
    parts = ["# Benchmark results", "",
             paragraph("Rendered by `python benchmarks/render_results.py` from `benchmarks/results/*.json`, "
                       "which each benchmark writes when it runs: edit neither by hand, rerun the benchmark.")]
    for name, record in records.items():
        if name not in RENDERERS:
            continue
        settings = record["data"].get("settings", {})
        parts += ["", f"## {name}", "", render(name, record), "",
                  paragraph("Settings: " + ", ".join(f"`{key}` = {setting(value)}" for key, value in settings.items()) + "."),
                  "", paragraph(f"Recorded {record['date']} on {machine(record)}; command: `{record['command']}`.")]
        if record["data"].get("rounds"):
            parts += ["", f"Per round ({record['data'].get('unit', 'per second')}):", "",
                      rounds_table(record["data"])]
    return "\n".join(parts) + "\n"


def render_markers(text: str, records: dict[str, dict]) -> str:
    """``text`` with every marked block replaced by its benchmark's rendering."""
    def replace(match):
        name = match["name"]
        if name not in records:
            raise KeyError(f"marker results:{name} has no result file {name}.json")
        return f"{match[1]}{render(name, records[name])}\n{match[3]}"

    return MARKED.sub(replace, text)


def main(argv=None):
    parser = argparse.ArgumentParser(description="Render benchmarks/results/*.json into the docs.")
    parser.add_argument("--results", default=os.path.join(REPO, "benchmarks", "results"))
    parser.add_argument("--readme", default=os.path.join(REPO, "README.md"))
    parser.add_argument("--docs", default=os.path.join(REPO, "docs", "results.md"))
    parser.add_argument("--pages", nargs="*", default=None,
                        help="other pages with marked blocks (default: the *.md beside --docs: the site's pages)")
    args = parser.parse_args(argv)
    records = read_results(args.results)
    pages = args.pages if args.pages is not None else sorted(
        p for p in glob.glob(os.path.join(os.path.dirname(os.path.abspath(args.docs)), "*.md"))
        if os.path.abspath(p) != os.path.abspath(args.docs))
    rendered = {}
    for path in [args.readme, *pages]:  # every page rendered in full before a file is touched
        with open(path) as f:
            text = f.read()
        new = render_markers(text, records)
        if new != text or path == args.readme:
            rendered[path] = new
    docs = render_docs(records)
    with open(args.docs, "w") as f:
        f.write(docs)
    for path, text in rendered.items():
        with open(path, "w") as f:
            f.write(text)
    print(f"rendered {', '.join(records)} into {args.docs}, {args.readme} and {len(pages)} pages")


if __name__ == "__main__":
    main()
