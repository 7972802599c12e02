"""Mutants of the faulty ant's MuJoCo Warp backend (``pz_faultyrobots/ant/warp_batched.py``). Killed
by ``tests/test_warp_backend.py`` (the C backend from the same states, FaultInjector rule by rule,
draws and noise by their statistics, the autoreset and set_faults by hand); of the device runner
and loop (``tests/test_device_loop.py``); of the experiments on the device and their ready-first
scheduling (``tests/test_experiment_device.py``, ``tests/test_experiment.py``)."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from mutation import Mutant  # noqa: E402

W = "pz_faultyrobots/ant/warp_batched.py"
T = "tests/test_warp_backend.py"


def t(*names):
    return tuple(f"{T}::{n}" for n in names)


PHYSICS = t("test_the_first_steps_from_the_same_reset_states_agree", "test_one_step_from_mid_episode_states_agrees")
RULES = t("test_each_fault_kind_acts_as_the_fault_injector_does")
DRAWS = t("test_random_faults_draw_at_their_probability_and_candidates_evenly")
RESET = t("test_copies_reset_themselves_with_their_final_observation")
SET = t("test_set_faults_redraws_the_chosen_copies_and_keeps_the_others")
DEFAULT = t("test_ant_v5s_own_reward_and_contact_forces_agree")
DL = "baselines/common/device_loop.py"
PHYS = t("test_physical_faults_match_the_c_backend_world_by_world")
DR = "baselines/common/device_runner.py"
RUN = ("tests/test_device_loop.py::test_train_with_the_warp_backend_writes_a_run_that_evaluates",)
LOOP = ("tests/test_device_loop.py::test_the_device_loop_stores_what_the_numpy_loop_stores",)
EX = "baselines/experiment.py"
TE = "tests/test_experiment_device.py"
EXP = (TE,)  # report 001's experiments on the device: budgets, ids, plumbing, one run end to end
READY = ("tests/test_experiment.py::test_a_continuation_starts_as_soon_as_its_parent_is_done_and_not_after_a_failed_one",
         "tests/test_experiment_device.py::test_ray_reserves_gpus_for_device_trials_and_hands_them_the_device")

MUTATIONS = [
    Mutant("warp-velocity-from-qpos", "warp", W, "self._xy = xy = self._xpos[:, self._main, :2].clone()",
           "self._xy = xy = self._qpos[:, :2].clone()", PHYSICS),
    Mutant("warp-one-substep", "warp", W, "            for _ in range(self._frame_skip):",
           "            for _ in range(1):", PHYSICS),
    Mutant("warp-ctrl-cost-of-command", "warp", W, "ctrl_cost = ctrl_weight * applied.square().sum(dim=1)",
           "ctrl_cost = ctrl_weight * command.square().sum(dim=1)", DEFAULT),
    Mutant("warp-unhealthy-paid", "warp", W, "healthy_reward = healthy.float() * healthy_weight",
           "healthy_reward = finite.float() * healthy_weight", PHYSICS),
    Mutant("warp-actions-unclipped", "warp", W, "        return torch.clamp(command, self._ctrl_low, self._ctrl_high)",
           "        return command", DEFAULT),
    Mutant("warp-weak-squared", "warp", W, "                    value = applied * magnitude",
           "                    value = applied * magnitude * magnitude", RULES),
    Mutant("warp-stuck-at-command", "warp", W,
           "self._frozen_ctrl[:, f] = torch.where(first[:, None], self._applied, self._frozen_ctrl[:, f])",
           "self._frozen_ctrl[:, f] = torch.where(first[:, None], command, self._frozen_ctrl[:, f])", RULES),
    Mutant("warp-delay-off-by-one", "warp", W, "                    value = history[:, int(magnitude)]",
           "                    value = history[:, int(magnitude) - 1]", RULES),
    Mutant("warp-step-window-closed-at-end", "warp", W, "return self._drawn & (self._windows[:, 2] <= t) & (t < self._windows[:, 3])",
           "return self._drawn & (self._windows[:, 2] <= t) & (t <= self._windows[:, 3])", RULES),
    Mutant("warp-sensor-stuck-at-seen", "warp", W,
           "self._frozen_read[:, f] = torch.where(first[:, None], readings, self._frozen_read[:, f])",
           "self._frozen_read[:, f] = torch.where(first[:, None], seen, self._frozen_read[:, f])", RULES),
    Mutant("warp-health-of-weak-ignored", "warp", W,
           "factor = torch.where(acting, self._health_factor[None, :, None], torch.ones((), device=self.device))",
           "factor = torch.where(acting, torch.zeros((), device=self.device), torch.ones((), device=self.device))", RULES),
    Mutant("warp-probability-ignored", "warp", W, "        drawn = self._owner & happens & window",
           "        drawn = self._owner & window", DRAWS),
    Mutant("warp-first-candidate-only", "warp", W, "        pick = torch.minimum(pick, self._n_candidates - 1)",
           "        pick = torch.zeros_like(pick)", DRAWS),
    Mutant("warp-noise-unscaled", "warp", W, "                value = seen + noise * self._magnitudes[f]",
           "                value = seen + noise", DRAWS),
    Mutant("warp-episode-not-counted", "warp", W, "        self._episode = self._episode + rows.long()",
           "        self._episode = self._episode + 0 * rows.long()", RESET),
    Mutant("warp-ended-copies-keep-their-last-observation", "warp", W,
           "observations = torch.where(done[:, None, None], new_observations, observations)",
           "observations = torch.where(done[:, None, None], observations, observations)", RESET),
    Mutant("warp-contact-cost-unclipped", "warp", W,
           "clipped = torch.clamp(self._cfrc_ext, low, high) if self._needs_forces else None",
           "clipped = self._cfrc_ext.clone() if self._needs_forces else None", DEFAULT),
    Mutant("warp-set-faults-forgets-the-others", "warp", W,
           "            self._restore_episode_state(kept, previous)", "            pass", SET),
    # the on-policy loop on a device (tests/test_device_loop.py: against the NumPy loop on one env)
    Mutant("device-loop-next-state-after-reset", "warp", DL,
           "next_state = torch.where(done[:, None], infos[\"final_info\"][\"state\"], envs.state())",
           "next_state = envs.state()", LOOP),
    Mutant("device-loop-returns-run-on", "warp", DL,
           "running = torch.where(done, zero, running)", "running = running", LOOP),
    Mutant("device-loop-truncation-terminates", "warp", DL,
           "terminated = (terminations.any(dim=1) & done).float()", "terminated = done.float()", LOOP),
    Mutant("device-rollout-unscaled", "warp", "baselines/common/onpolicy.py",
           "scaled = rewards * scale if isinstance(rewards, torch.Tensor) else scale * np.asarray(rewards)",
           "scaled = rewards if isinstance(rewards, torch.Tensor) else scale * np.asarray(rewards)",
           ("tests/test_device_loop.py::test_a_rollout_kept_as_tensors_gives_the_numpy_rollouts_update",)),
    Mutant("device-env-actions-unclipped", "warp", "baselines/common/onpolicy.py",
           "return low + (actions.clamp(-1.0, 1.0) + 1.0) * 0.5 * (high - low)",
           "return low + (actions + 1.0) * 0.5 * (high - low)",
           ("tests/test_device_loop.py::test_actions_for_the_env_as_tensors_equal_the_numpy_ones",)),
    # physical perturbations, world by world (against the C copies' models)
    Mutant("warp-subtree-mass-transposed", "warp", W, 'fields["body_subtreemass"].copy_(mass @ self._subtree.T)',
           'fields["body_subtreemass"].copy_(mass @ self._subtree)', PHYS),
    Mutant("warp-inertia-unscaled", "warp", W, 'fields["body_inertia"].copy_(healthy["body_inertia"] * body[..., None])',
           'fields["body_inertia"].copy_(healthy["body_inertia"].expand_as(fields["body_inertia"]))', PHYS),
    Mutant("warp-factors-do-not-compose", "warp", W,
           "factors[part] = torch.where(on, factors[part] * self._magnitudes[f], factors[part])",
           "factors[part] = torch.where(on, torch.full_like(factors[part], self._magnitudes[f]), factors[part])", PHYS),
    Mutant("warp-physics-one-step-late", "warp", W,
           "        self._apply_physics()  # every step runs this (rows may be none): the fields of the next step\n",
           "", PHYS),
    Mutant("warp-priority-not-raised", "warp", W,
           "            priority[torch.as_tensor(geoms, dtype=torch.long, device=dev)] = int(mjm.geom_priority.max()) + 1",
           "            pass", PHYS),
    Mutant("warp-physical-health-zero", "warp", W, "1.0 if f.kind in PHYSICAL_KINDS else 0.0 for _, f in rows]",
           "0.0 for _, f in rows]", PHYS),
    # the device run through the CLI (tests/test_device_loop.py: its episodes.csv by hand)
    Mutant("device-run-episode-a-step-early", "warp", DR, "env_step = self._accounted + (t + 1) * self.n_copies",
           "env_step = self._accounted + t * self.n_copies", RUN),
    Mutant("device-run-step-faults-at-the-rollout-end", "warp", DR,
           "        self.slot_step += self.n_copies * self.n_agents\n        self._fire_due()\n",
           "        self.slot_step += self.n_copies * self.n_agents\n", RUN),
    Mutant("device-run-rows-tagged-late", "warp", DR,
           'trainer_faults = "|".join(str(f) for f, at, _ in self.fired if at <= env_step)',
           'trainer_faults = "|".join(str(f) for f, at, _ in self.fired)', RUN),
    Mutant("device-run-fault-of-the-new-episode", "warp", DL,
           'chunk["faulty"].append(done & (infos["final_info"]["fault_mask"] != 0).flatten(1).any(dim=1))',
           'chunk["faulty"].append(done & (infos["fault_mask"] != 0).flatten(1).any(dim=1))', RUN),
    Mutant("device-run-lengths-run-on", "warp", DL,
           "        length = torch.where(done, torch.zeros_like(length), length)\n", "", RUN),
    # -- the experiments on the device (baselines/experiment.py, baselines/__main__.py) --
    Mutant("exp-unit-ignores-rollout", "warp", EX,
           'copies * (rollout_steps or DEVICE_ROLLOUT)', 'copies * DEVICE_ROLLOUT', EXP),
    Mutant("exp-id-keeps-backend-defaults", "warp", EX,
           'for name in ("eval_every", "eval_faults", "backend", "copies", "rollout_steps"):',
           'for name in ("eval_every", "eval_faults"):', EXP),
    Mutant("exp-id-drops-truthy-defaults", "warp", EX,
           "            if data[name] == defaults[name]:", "            if not data[name]:", EXP),
    Mutant("exp-rollout-not-in-learner", "warp", EX,
           "dataclasses.replace(config, n_steps=self.rollout_steps) if self.rollout_steps else config", "config", EXP),
    Mutant("exp-plan-forgets-setup", "warp", EX,
           '"eval_faults": HEALTHY_EVAL_FAULTS if healthy else (), **b.setup}',
           '"eval_faults": HEALTHY_EVAL_FAULTS if healthy else ()}', EXP),
    Mutant("exp-device-copies-fixed", "warp", EX, "n_envs=trial.copies, backend=trial.backend)",
           "n_envs=N_ENVS, backend=trial.backend)", EXP),
    Mutant("exp-device-not-passed", "warp", EX, 'device=device if trial.backend == "warp" else "cpu")',
           'device="cpu")', EXP),
    Mutant("exp-c-trial-on-device", "warp", EX, 'device=device if trial.backend == "warp" else "cpu")',
           "device=device)", EXP),
    Mutant("exp-gpu-on-cpu", "warp", EX, '    if trial.backend == "warp" and device.startswith("cuda"):',
           '    if trial.backend == "warp":', EXP),
    Mutant("exp-ray-trial-device-dropped", "warp", EX,
           'device=config.get("device", "cpu"))', ")", EXP),
    Mutant("exp-old-plan-as-json", "warp", EX, 'if Budget(**old["budget"]) == budget:',
           'if old.get("budget") == json.loads(json.dumps(dataclasses.asdict(budget))):', EXP),
    Mutant("exp-c-limits-device-copies", "warp", EX,
           '    if backend == "mujoco" and (copies != N_ENVS or rollout_steps):',
           '    if copies != N_ENVS or rollout_steps:', EXP),
    Mutant("exp-cli-budget-not-on-device", "warp", "baselines/__main__.py",
           "budget = dataclasses.replace(budget, **setup) if args.steps is None else budget", "budget = budget", EXP),
    Mutant("exp-cli-scaled-not-on-device", "warp", "baselines/__main__.py",
           "eval_every=budget.eval_every, **setup)", "eval_every=budget.eval_every)", EXP),
    Mutant("exp-cli-default-copies", "warp", "baselines/__main__.py",
           '"copies": 4096 if args.copies is None else args.copies', '"copies": 4 if args.copies is None else args.copies',
           EXP),
    Mutant("exp-cli-any-learner", "warp", "baselines/__main__.py",
           "    others = [a for a in algos if a not in DEVICE_ALGOS]", "    others = []", EXP),
    Mutant("exp-report-backend-unsaid", "warp", "baselines/report.py",
           '    if budget.get("backend", "mujoco") == "mujoco":', "    if True:", EXP),
    Mutant("warp-bench-check-always-passes", "warp", "benchmarks/warp_throughput.py",
           '"passed": ends_agree and max(obs_err, reward_err) <= CHECK_ATOL}', '"passed": True}',
           ("tests/test_warp_backend.py::test_the_throughput_benchmark_runs_on_the_cpu",)),
    # -- the experiments' ready-first scheduling (killed by tests/test_experiment.py) --
    Mutant("exp-ready-ignores-parents", "experiment", EX,
           "            ready = [t for t in self.pending if t.parent and is_done(root, t.parent)] or \\",
           "            ready = [t for t in self.pending] or \\",
           READY),
    Mutant("exp-ready-skips-one-level", "experiment", EX,
           "                if t.parent in self.failed or t.parent in skipped or (",
           "                if t.parent in self.failed or (", READY),
    Mutant("exp-ready-runs-orphans", "experiment", EX,
           "                        t.parent and t.parent not in todo and not is_done(root, t.parent)):",
           "                        False):", READY),
    Mutant("exp-ready-trusts-no-error", "experiment", EX,
           "            if tid is not None and (error or not is_done(root, tid)):",
           "            if tid is not None and error:", READY),
    Mutant("exp-ready-never-finishes", "experiment", EX,
           "            return Searcher.FINISHED if not self.pending else None", "            return None", READY),
    Mutant("exp-ready-no-device", "warp", EX,
           '                return {"trial": t.to_dict(), "root": root, "device": device}',
           '                return {"trial": t.to_dict(), "root": root}', EXP),
    Mutant("exp-parent-checkpoint-in-its-dir-only", "experiment", EX,
           "    for folder in [where] + [f\"{where}.part{j}\" for j in range(k - 1, 0, -1)]:", "    for folder in [where]:",
           ("tests/test_experiment.py::test_a_killed_trial_continues_from_its_newest_checkpoint",)),
    Mutant("exp-parent-checkpoint-first-part-only", "experiment", EX,
           "    for folder in [where] + [f\"{where}.part{j}\" for j in range(k - 1, 0, -1)]:",
           "    for folder in [where] + [f\"{where}.part1\"]:",
           ("tests/test_experiment.py::test_a_killed_trial_continues_from_its_newest_checkpoint",)),
    Mutant("exp-ready-roots-first", "experiment", EX,
           "            ready = [t for t in self.pending if t.parent and is_done(root, t.parent)] or \\\n"
           "                [t for t in self.pending if not t.parent]",
           "            ready = [t for t in self.pending if not t.parent] or \\\n"
           "                [t for t in self.pending if t.parent and is_done(root, t.parent)]", READY),
    Mutant("exp-evaluations-of-own-dir-only", "experiment", "baselines/report.py",
           "            cache[tid] = trial_evaluations(self.root, self.run_dir(tid), tid)",
           "            cache[tid] = read_evaluations(os.path.join(self.run_dir(tid), \"evaluations.csv\"))",
           ("tests/test_experiment.py::test_a_fault_run_and_its_healthy_continuation_are_evaluated_at_the_same_steps",)),
    Mutant("exp-evaluations-drop-the-checkpoint-step", "experiment", "baselines/report.py",
           'if int(row["env_step"]) <= start] + own',
           'if int(row["env_step"]) < start] + own',
           ("tests/test_experiment.py::test_a_fault_run_and_its_healthy_continuation_are_evaluated_at_the_same_steps",)),
    Mutant("exp-evaluations-of-the-parent", "experiment", "baselines/report.py",
           "    if name == trial_id or trial_of_dir(name) != trial_id:", "    if name == trial_id:",
           ("tests/test_experiment.py::test_a_fault_run_and_its_healthy_continuation_are_evaluated_at_the_same_steps",)),
    Mutant("exp-marl-eval-own-rows-only", "experiment", "baselines/marl_eval.py",
           "        from_run(os.path.join(trials, name), out, arm=trial_arm(trial),\n"
           "                 rows=trial_evaluation_rows(root, os.path.join(trials, name), name))",
           "        from_run(os.path.join(trials, name), out, arm=trial_arm(trial))",
           ("tests/test_experiment.py::test_a_fault_run_and_its_healthy_continuation_are_evaluated_at_the_same_steps",)),
]
