"""Mutants of the physical perturbations (``mass``, ``friction``, ``damping``): the injector's
model writes, the targets' parts, and the envs' calls that keep the model in step. Killed by
``tests/test_physical_faults.py`` (Ant-v5 with its model changed by hand) and the batched envs'
bit-for-bit tests."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from mutation import Mutant  # noqa: E402

F = "pz_faultyrobots/faults.py"
E = "pz_faultyrobots/env_common.py"
P = "tests/test_physical_faults.py"
B = "tests/test_batched.py"
BS = "tests/test_batched_soccer.py"


def t(*names, file=P):
    return tuple(f"{file}::{n}" for n in names)


HAND = t("test_matches_ant_v5_with_its_model_changed_by_hand", "test_a_window_changes_the_steps_taken_inside_it")
WINDOW = t("test_window_ends_and_the_model_is_healthy_again", "test_a_window_changes_the_steps_taken_inside_it")

MUTATIONS = [
    Mutant("phys-mass-without-inertia", "physical", F,
           "                inertia[target.bodies] *= factor\n", "", HAND),
    Mutant("phys-subtree-not-updated", "physical", F,
           "model.body_mass[:], model.body_inertia[:], model.body_subtreemass[:] = mass, inertia, subtree",
           "model.body_mass[:], model.body_inertia[:] = mass, inertia", HAND),
    Mutant("phys-mass-matrix-of-simple-bodies-stale", "physical", F,
           "        model.dof_M0[:] = m0\n", "",
           t("test_soccer_matches_its_model_changed_by_hand_and_mass_moves_players_differently")),
    Mutant("phys-constants-without-inertia", "physical", F,
           "scratch.body_mass[:], scratch.body_inertia[:] = mass, inertia", "scratch.body_mass[:] = mass",
           t("test_soccer_matches_its_model_changed_by_hand_and_mass_moves_players_differently")),
    Mutant("phys-friction-without-priority", "physical", F,
           "                priority[target.geoms] = self._top_priority\n", "",
           t("test_a_slipperier_foot_slips_on_the_floor", "test_matches_ant_v5_with_its_model_changed_by_hand")),
    Mutant("phys-damping-on-bodies", "physical", F,
           "                damping[target.dofs] *= factor", "                damping[target.bodies] *= factor", HAND),
    Mutant("phys-from-last-not-healthy", "physical", F,
           'mass, inertia = healthy["body_mass"].copy(), healthy["body_inertia"].copy()',
           "mass, inertia = model.body_mass.copy(), model.body_inertia.copy()", HAND + WINDOW),
    Mutant("phys-never-restored", "physical", F,
           "        if not on:\n            for name, value in healthy.items():\n                getattr(model, name)[:] = value\n"
           "            self._physics_on = ()\n            return\n",
           "        if not on:\n            self._physics_on = ()\n            return\n", WINDOW),
    Mutant("phys-window-ignored", "physical", F,
           "on = tuple(d for d in self._physical_drawn if d.fault.in_step_window(t))",
           "on = tuple(self._physical_drawn)", WINDOW),
    Mutant("phys-health-zeroed", "physical", F,
           "                if not d.fault.is_physical:\n                    health[idx]",
           "                if True:\n                    health[idx]", t("test_health_values_stay_one_under_a_physical_fault")),
    Mutant("phys-no-apply-at-reset", "physical", E,
           "        self.injector.apply_physics(0)\n", "",
           t("test_episode_end_restores_and_the_next_episode_draws_again", "test_matches_ant_v5_with_its_model_changed_by_hand")),
    Mutant("phys-set-faults-late", "physical", E,
           "        self.injector.set_schedule(faults)\n        self.injector.apply_physics(self._t)\n",
           "        self.injector.set_schedule(faults)\n",
           t("test_set_faults_takes_effect_now_and_a_refused_one_changes_nothing")),
    Mutant("phys-copy-not-reapplied", "physical", E,
           "        injector.apply_physics(self._t)  # the fresh model", "        pass  # the fresh model",
           t("test_copies_and_pickles_carry_the_perturbed_model")),
    Mutant("phys-ant-step-not-applied", "physical", "pz_faultyrobots/ant/faulty_ant.py",
           "        self.injector.apply_physics(t)\n", "", HAND + WINDOW),
    Mutant("phys-soccer-step-not-applied", "physical", "pz_faultyrobots/soccer/soccer_twos.py",
           "        self.injector.apply_physics(t)\n", "",
           t("test_equals_single_envs_with_every_fault_kind", file=BS)
           + t("test_soccer_matches_its_model_changed_by_hand_and_mass_moves_players_differently")),
    Mutant("phys-batched-not-applied", "physical", "pz_faultyrobots/ant/batched.py",
           "        t = self._t\n        if self._physical_copies:\n            self._apply_physics()\n", "        t = self._t\n",
           t("test_equals_single_envs_with_every_fault_kind", file=B)),
    Mutant("phys-batched-soccer-not-applied", "physical", "pz_faultyrobots/soccer/batched.py",
           "        if self._physical_copies:\n            self._apply_physics()\n", "",
           t("test_equals_single_envs_with_every_fault_kind", file=BS)),
    Mutant("phys-subtree-of-joint-body-only", "physical", E,
           "        below[body] = body in roots or below[model.body_parentid[body]]",
           "        below[body] = body in roots", HAND),
    Mutant("phys-drive-targets-accepted", "physical", F,
           "            if table is not None and fault.is_physical:", "            if False:",
           t("test_soccer_players_take_them_and_a_drive_has_no_body")),
    Mutant("phys-factor-unbounded", "physical", F,
           "        if not MIN_FACTOR <= value <= MAX_FACTOR:", "        if not 0 < value:",
           t("test_factors_are_bounded")),
]
