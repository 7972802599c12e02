"""Mutants of the off-policy learners: MADDPG, MQF (VDN, independent, and QMIX's mixer), MAAC, their
shared parts (the joint replay buffer, Polyak averaging, the batched networks, the action bases,
per-member gradient clipping, Gumbel samples) and the demonstrations (behaviour cloning into the
actors, the kept demonstrations' loss ``demo_loss`` of ``baselines/common/offpolicy.py``).

Most are killed by ``tests/test_offpolicy_updates.py``, which recomputes one update of each learner
by hand in plain torch on a tiny batch (TD targets, losses, the gradients the optimisers are handed,
the Polyak step of every target), and by ``tests/test_bootstrap.py``'s targets by hand."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from mutation import Mutant  # noqa: E402

U = "tests/test_offpolicy_updates.py"
B = "tests/test_bootstrap.py"
COMMON = "tests/test_offpolicy_common.py"
DEMO = "tests/test_demonstrations.py"
MADDPG, MQF, MAAC = "baselines/maddpg.py", "baselines/mqf.py", "baselines/maac.py"
MIXERS, BASIS = "baselines/common/mixers.py", "baselines/common/basis.py"
BUFFERS, NETS = "baselines/common/buffers.py", "baselines/common/nets.py"
DEMOS, OFF = "baselines/common/demonstrations.py", "baselines/common/offpolicy.py"
CONFIG = "baselines/common/config.py"  # the learners' configs

#: True for the run on the tests as they were before tests/test_offpolicy_updates.py
BEFORE = False


def t(new=(), old=()):
    """The new file's tests by name, then fast existing ones (``old``); before the new file, the
    existing tests that cover the mutant (``old``, learning runs included)."""
    tests = tuple(old) if BEFORE else tuple(f"{U}::{n}" for n in new) + tuple(o for o in old if not o.startswith("@"))
    assert tests, "a mutant needs tests (pytest without any would run the whole suite)"
    return tests


# existing tests (the "@" ones are learning runs or slow: only in the before-run)
MADDPG_LEARN = "@tests/test_maddpg.py::test_maddpg_reaches_90_percent_of_the_optimum"
MADDPG_DISCRETE = "@tests/test_maddpg.py::test_discrete_maddpg_finds_the_best_joint_action"
MQF_LEARN = "@tests/test_mqf.py::test_mqf_reaches_90_percent_of_the_optimum"
QMIX_LEARN = "@tests/test_mqf.py::test_mqf_qmix_reaches_90_percent_of_the_optimum"
MAAC_LEARN = "@tests/test_maac.py::test_maac_coordinates_in_a_matrix_game"
MAAC_INVEST = "@tests/test_maac.py::test_maac_learns_to_invest_across_truncations"
MQF_INVEST = "@tests/test_bootstrap.py::test_mqf_vdn_learns_to_invest_across_truncations"
MADDPG_INVEST = "@tests/test_bootstrap.py::test_maddpg_learns_to_invest_across_truncations"
B_MADDPG = f"{B}::test_maddpg_td_target_by_hand"
# test_bootstrap's MQF targets by hand are those without double Q (now the default): before-run only
B_MQF = f"@{B}::test_mqf_td_target_by_hand"
B_READS = f"@{B}::test_targets_read_the_target_networks_not_the_online_ones"
B_READS_MADDPG = f"{B}::test_targets_read_the_target_networks_not_the_online_ones[maddpg-state]"
CRITICS_ONLY = f"{COMMON}::test_a_critics_only_update_leaves_the_actors_and_their_targets"
MAAC_FAST = "tests/test_maac.py::test_the_soft_target_by_hand_with_terminations_and_truncations"
MAAC_BASELINE = "tests/test_maac.py::test_the_discrete_baseline_is_the_expectation_over_the_agents_own_actions"
MAAC_ATTENTION = "tests/test_maac.py::test_attention_weights_sum_to_one_over_the_others_and_skip_the_agent_itself"
MAAC_LOGPROB = "tests/test_maac.py::test_squashed_gaussian_log_probabilities_match_torch"
QMIX_MONOTONIC = "tests/test_mqf.py::test_qmix_is_monotonic_in_every_agents_value"
MQF_SCALING = "tests/test_mqf.py::test_coefficient_scaling_and_precomputed_table"
KEPT = f"{DEMO}::test_kept_demonstrations_add_their_weighted_likelihood_to_the_actors_loss"
DEMO_LOGLIK = f"{DEMO}::test_the_off_policy_actors_log_likelihood_by_hand"
DEMO_RUN = f"@{DEMO}::test_a_soccer_run_of_an_off_policy_learner_starts_from_the_clone"
DEMO_SB3_RUN = f"@{DEMO}::test_a_run_starts_from_the_clone"
DEMO_RETURNS = f"{DEMO}::test_returns_are_each_players_discounted_rewards_to_the_end_of_its_game"
DEMO_GRADIENT = f"{DEMO}::test_the_demonstration_gradient_is_the_weighted_likelihood_by_hand"


def before(*tests):
    """Existing tests, with the slow ones (``@``) run only in the before-run."""
    return tuple(x[1:] if x.startswith("@") and BEFORE else x for x in tests)


MUTATIONS = [
    # -- MADDPG -------------------------------------------------------------------------------
    Mutant("maddpg-target-online-actor", "maddpg", MADDPG,
           "next_actions = self._policy(self.actor_target, next_obs.transpose(0, 1))",
           "next_actions = self._policy(self.actor, next_obs.transpose(0, 1))",
           t(("test_maddpg_update_by_hand",), before(B_MADDPG, B_READS_MADDPG))),
    Mutant("maddpg-target-online-critic", "maddpg", MADDPG,
           "target_q = self.critic_target(self._critic_input(", "target_q = self.critic(self._critic_input(",
           t(("test_maddpg_update_by_hand",), before(B_MADDPG, B_READS_MADDPG))),
    Mutant("maddpg-target-ignores-termination", "maddpg", MADDPG,
           "return rewards + self.config.gamma * not_done * target_q", "return rewards + self.config.gamma * target_q",
           t(("test_maddpg_update_by_hand",), before(B_MADDPG))),
    Mutant("maddpg-target-current-state", "maddpg", MADDPG,
           "next_state = None if batch.next_state is None else self._tensor(batch.next_state)",
           "next_state = None if batch.next_state is None else self._tensor(batch.state)",
           t(("test_maddpg_update_by_hand",), before(B_MADDPG))),
    Mutant("maddpg-team-reward", "maddpg", MADDPG,
           "rewards = self._tensor(batch.rewards).T.unsqueeze(-1)  # (agents, B, 1)",
           "rewards = self._tensor(batch.rewards).mean(1, keepdim=True).T.unsqueeze(-1)  # (agents, B, 1)",
           t(("test_maddpg_update_by_hand",), before(B_MADDPG))),
    Mutant("maddpg-actor-replaces-the-others-actions", "maddpg", MADDPG,
           "joint = eye * own + (1.0 - eye) * stored", "joint = eye * stored + (1.0 - eye) * own",
           t(("test_maddpg_update_by_hand",), before(MADDPG_LEARN))),
    Mutant("maddpg-actor-descends-q", "maddpg", MADDPG,
           "actor_loss = -self.critic(critic_in).mean()", "actor_loss = self.critic(critic_in).mean()",
           t(("test_maddpg_update_by_hand",), before(MADDPG_LEARN))),
    Mutant("maddpg-critic-target-not-updated", "maddpg", MADDPG,
           "        polyak_update(self.critic_target, self.critic, c.tau)\n"
           "        polyak_update(self.actor_target, self.actor, c.tau)\n",
           "        polyak_update(self.actor_target, self.actor, c.tau)\n",
           t(("test_maddpg_update_by_hand",), before(MADDPG_LEARN, MADDPG_INVEST))),
    Mutant("maddpg-critics-only-target-not-updated", "maddpg", MADDPG,
           "        if not actors:\n            polyak_update(self.critic_target, self.critic, c.tau)\n",
           "        if not actors:\n",
           t(("test_maddpg_critics_only_update_moves_the_critic_target_by_tau",), before(CRITICS_ONLY))),
    Mutant("maddpg-actor-polyak-arguments-swapped", "maddpg", MADDPG,
           "polyak_update(self.actor_target, self.actor, c.tau)", "polyak_update(self.actor, self.actor_target, c.tau)",
           t(("test_maddpg_update_by_hand",), before(MADDPG_LEARN, MADDPG_INVEST))),
    Mutant("maddpg-actor-clips-the-critics", "maddpg", MADDPG,
           "torch.nn.utils.clip_grad_norm_(self.actor.parameters(), c.grad_clip)",
           "torch.nn.utils.clip_grad_norm_(self.critic.parameters(), c.grad_clip)",
           t(("test_maddpg_update_by_hand",), before(MADDPG_LEARN))),
    Mutant("maddpg-critic-unclipped", "maddpg", MADDPG,
           "torch.nn.utils.clip_grad_norm_(self.critic.parameters(), c.grad_clip)\n        self.critic_opt.step()",
           "self.critic_opt.step()",
           t(("test_maddpg_update_by_hand",), before(MADDPG_LEARN))),
    Mutant("maddpg-discrete-logit-penalty-sign", "maddpg", MADDPG,
           "actor_loss = actor_loss + 1e-3 * (logits**2).mean()", "actor_loss = actor_loss - 1e-3 * (logits**2).mean()",
           t(("test_maddpg_discrete_actor_loss_by_hand",), before(MADDPG_DISCRETE))),

    # -- MQF (VDN, independent) and its action basis ------------------------------------------
    # (before double Q the target's line read ``self.greedy(self.target, self._tensor(batch.next_obs), ...)``)
    Mutant("mqf-table-rows-set-major", "mqf_vdn", MQF,
           "self._table.index_select(0, rows).view(sets, n, -1))",
           "self._table.index_select(0, rows).view(n, sets, -1).transpose(0, 1))", (MQF_SCALING,)),
    Mutant("mqf-sample-actions-other-rows", "mqf_vdn", MQF,
           "return (self._table_actions.index_select(0, rows).view(sets, n, -1),",
           "return (self._table_actions.index_select(0, rows.flip(0)).view(sets, n, -1),", (MQF_SCALING,)),
    Mutant("mqf-target-online-net", "mqf_vdn", MQF,
           "_, next_values = self.greedy(self.target, next_obs, sets=c.target_sample_sets)",
           "_, next_values = self.greedy(self.net, next_obs, sets=c.target_sample_sets)",
           t(("test_mqf_update_by_hand",), before(B_MQF, B_READS))),
    Mutant("mqf-double-q-valued-by-the-online-net", "mqf_vdn", MQF,
           "next_values = self.q_values(self.target, next_obs, next_actions)",
           "next_values = self.q_values(self.net, next_obs, next_actions)",
           t(("test_mqf_update_by_hand",))),
    Mutant("mqf-double-q-chosen-by-the-target", "mqf_vdn", MQF,
           "next_actions, _ = self.greedy(self.net, next_obs, sets=c.target_sample_sets)",
           "next_actions, _ = self.greedy(self.target, next_obs, sets=c.target_sample_sets)",
           t(("test_mqf_update_by_hand",))),
    Mutant("mqf-double-q-off-by-default", "mqf_vdn", CONFIG,
           "double_q: bool = option(True,", "double_q: bool = option(False,",
           t(("test_double_q_is_the_default_and_older_checkpoints_load_without_it",))),
    Mutant("mqf-double-q-on-for-old-checkpoints", "mqf_vdn", MQF,
           '"precomputed": 0, "double_q": False}', '"precomputed": 0, "double_q": True}',
           t(("test_double_q_is_the_default_and_older_checkpoints_load_without_it",))),
    Mutant("mqf-vdn-target-mean-of-agents", "mqf_vdn", MQF,
           "return rewards.mean(dim=1) + c.gamma * not_done * next_values.sum(dim=1)",
           "return rewards.mean(dim=1) + c.gamma * not_done * next_values.mean(dim=1)",
           t(("test_mqf_update_by_hand",), before(B_MQF))),
    Mutant("mqf-vdn-reward-sum", "mqf_vdn", MQF,
           "return rewards.mean(dim=1) + c.gamma * not_done * next_values.sum(dim=1)",
           "return rewards.sum(dim=1) + c.gamma * not_done * next_values.sum(dim=1)",
           t(("test_mqf_update_by_hand",), before(B_MQF))),
    Mutant("mqf-iql-ignores-termination", "mqf_vdn", MQF,
           "return rewards + c.gamma * not_done[:, None] * next_values", "return rewards + c.gamma * next_values",
           t(("test_mqf_update_by_hand",), before(B_MQF))),
    Mutant("mqf-vdn-online-mean-of-agents", "mqf_vdn", MQF,
           "q = q.sum(dim=1)", "q = q.mean(dim=1)",
           t(("test_mqf_update_by_hand",), before(MQF_LEARN))),
    Mutant("mqf-online-q-from-the-target", "mqf_vdn", MQF,
           "q = self.q_values(self.net, self._tensor(b.obs), self._tensor(b.actions))",
           "q = self.q_values(self.target, self._tensor(b.obs), self._tensor(b.actions))",
           t(("test_mqf_update_by_hand",), before(MQF_LEARN))),
    Mutant("mqf-target-not-updated", "mqf_vdn", MQF,
           "        polyak_update(self.target, self.net, c.tau)\n", "",
           t(("test_mqf_update_by_hand",), before(MQF_LEARN, MQF_INVEST))),
    Mutant("mqf-polyak-arguments-swapped", "mqf_vdn", MQF,
           "polyak_update(self.target, self.net, c.tau)", "polyak_update(self.net, self.target, c.tau)",
           t(("test_mqf_update_by_hand",), before(MQF_LEARN, MQF_INVEST))),
    Mutant("mqf-coefficient-scaling-inverted", "mqf_vdn", MQF,
           "norms.pow(-config.coefficient_scaling)", "norms.pow(config.coefficient_scaling)",
           t((), before(MQF_SCALING))),
    Mutant("mqf-greedy-values-agent-major", "mqf_vdn", MQF,
           "values.reshape(n_agents, batch).T)", "values.reshape(batch, n_agents))",
           t(("test_mqf_update_by_hand",), before(B_MQF))),
    Mutant("mqf-exploration-unclipped", "mqf_vdn", MQF,
           "            actions = actions + self.rng.normal(0.0, noise, actions.shape)\n        return np.clip(actions, -1.0, 1.0)",
           "            actions = actions + self.rng.normal(0.0, noise, actions.shape)\n        return actions",
           t(("test_mqf_exploration_stays_in_the_box",), before(MQF_LEARN))),
    Mutant("basis-legendre-recursion-off-by-one", "mqf_vdn", BASIS,
           "values.append(((2 * n + 1) * a * values[n] - n * values[n - 1]) / (n + 1))",
           "values.append(((2 * n + 1) * a * values[n] - n * values[n - 1]) / n)",
           t((), before(f"{COMMON}::test_basis_values_against_references"))),
    Mutant("basis-fourier-without-pi", "mqf_vdn", BASIS,
           "torch.cos(torch.pi * x @ alpha.T.to(actions.dtype))", "torch.cos(x @ alpha.T.to(actions.dtype))",
           t((), before(f"{COMMON}::test_basis_values_against_references"))),
    Mutant("basis-degree-below-rank", "mqf_vdn", BASIS,
           "if sum(a) <= rank])", "if sum(a) < rank])",
           t((), before(f"{COMMON}::test_multi_indices_total_degree"))),

    # row_max: max(dim=-1) in blocks (the greedy choice of an MQF batch)
    Mutant("row-max-index-counts-blocks-by-their-number", "mqf_vdn", BASIS,
           "return values.view(lead), (first_block * block + offset).view(lead)",
           "return values.view(lead), (first_block * per_row + offset).view(lead)",
           t((), before(f"{COMMON}::test_row_max_is_numpys_max_and_first_argmax",
                        f"{COMMON}::test_greedy_action_of_a_large_batch_is_numpys_argmax"))),
    Mutant("row-max-block-of-another-row", "mqf_vdn", BASIS,
           "rows = torch.arange(blocks.shape[0], device=scores.device) * per_row + first_block",
           "rows = torch.arange(blocks.shape[0], device=scores.device) * block + first_block",
           t((), before(f"{COMMON}::test_row_max_is_numpys_max_and_first_argmax"))),
    Mutant("row-max-block-by-its-sum", "mqf_vdn", BASIS,
           "first_block = blocks.amax(dim=-1).max(dim=-1).indices",
           "first_block = blocks.sum(dim=-1).max(dim=-1).indices",
           t((), before(f"{COMMON}::test_row_max_is_numpys_max_and_first_argmax"))),
    Mutant("row-max-last-block-of-a-tie", "mqf_vdn", BASIS,
           "first_block = blocks.amax(dim=-1).max(dim=-1).indices",
           "first_block = (blocks.amax(dim=-1).flip(-1).max(dim=-1).indices.neg() + per_row - 1)",
           t((), before(f"{COMMON}::test_row_max_is_numpys_max_and_first_argmax"))),
    Mutant("row-max-blocks-of-odd-length", "mqf_vdn", BASIS,
           "divisors = [b for b in range(16, n // 4 + 1, 4) if n % b == 0]",
           "divisors = [b for b in range(16, n // 4 + 1) if n % b != 0]",
           t((), before(f"{COMMON}::test_row_max_is_numpys_max_and_first_argmax"))),

    # -- QMIX on MQF --------------------------------------------------------------------------
    Mutant("qmix-mixer-not-in-the-optimiser", "qmix", MQF,
           "self.optimizer = adam([*self.net.parameters(), *self.mixer.parameters()], lr=config.lr)",
           "self.optimizer = adam(self.net.parameters(), lr=config.lr)",
           t(("test_every_parameter_of_the_qmix_mixer_is_in_the_optimiser", "test_mqf_update_by_hand"),
             before(QMIX_LEARN))),
    Mutant("qmix-mixer-target-not-updated", "qmix", MQF,
           "        polyak_update(self.mixer_target, self.mixer, c.tau)\n", "",
           t(("test_mqf_update_by_hand",), before(QMIX_LEARN))),
    Mutant("qmix-target-reads-the-current-state", "qmix", MQF,
           "next_total = self.mixer_target(next_values, self._tensor(batch.next_state))",
           "next_total = self.mixer_target(next_values, self._tensor(batch.state))",
           t(("test_mqf_update_by_hand",), before(B_MQF, QMIX_LEARN))),
    Mutant("qmix-target-online-mixer", "qmix", MQF,
           "next_total = self.mixer_target(next_values, self._tensor(batch.next_state))",
           "next_total = self.mixer(next_values, self._tensor(batch.next_state))",
           t(("test_mqf_update_by_hand",), before(B_READS, QMIX_LEARN))),
    Mutant("qmix-online-q-tot-is-the-vdn-sum", "qmix", MQF,
           'if c.mixer == "vdn":\n            q = q.sum(dim=1)', 'if c.mixer != "none":\n            q = q.sum(dim=1)',
           t(("test_mqf_update_by_hand",), before(QMIX_LEARN))),
    Mutant("qmix-online-reads-the-next-state", "qmix", MQF,
           "q = self.mixer(q, self._tensor(b.state))", "q = self.mixer(q, self._tensor(b.next_state))",
           t(("test_mqf_update_by_hand",), before(QMIX_LEARN))),
    Mutant("qmix-team-reward-summed", "qmix", MQF,
           "return rewards.mean(dim=1) + c.gamma * not_done * next_total",
           "return rewards.sum(dim=1) + c.gamma * not_done * next_total",
           t(("test_mqf_update_by_hand",), before(B_MQF))),
    Mutant("qmix-mixer-gradients-unclipped", "qmix", MQF,
           "torch.nn.utils.clip_grad_norm_([*self.net.parameters(), *self.mixer.parameters()], c.grad_clip)",
           "torch.nn.utils.clip_grad_norm_(self.net.parameters(), c.grad_clip)",
           t(("test_mqf_update_by_hand",), before(QMIX_LEARN))),
    Mutant("qmix-w1-not-non-negative", "qmix", MIXERS,
           "w1 = self.hyper_w1(state).abs().view(", "w1 = self.hyper_w1(state).view(",
           t(("test_qmix_mixer_by_hand",), before(QMIX_MONOTONIC))),
    Mutant("qmix-w2-not-non-negative", "qmix", MIXERS,
           "w2 = self.hyper_w2(state).abs()  # (B, embed)", "w2 = self.hyper_w2(state)  # (B, embed)",
           t(("test_qmix_mixer_by_hand",), before(QMIX_MONOTONIC))),
    Mutant("qmix-relu-for-elu", "qmix", MIXERS,
           "hidden = F.elu(", "hidden = F.relu(",
           t(("test_qmix_mixer_by_hand",), before(B_MQF))),
    Mutant("qmix-no-state-value", "qmix", MIXERS,
           "return (hidden * w2).sum(-1) + self.value(state).squeeze(-1)", "return (hidden * w2).sum(-1)",
           t(("test_qmix_mixer_by_hand",), before(B_MQF))),
    Mutant("qmix-w1-embed-major", "qmix", MIXERS,
           ".abs().view(batch, self.n_agents, self.embed)", ".abs().view(batch, self.embed, self.n_agents).transpose(1, 2)",
           t(("test_qmix_mixer_by_hand",), before(B_MQF))),

    # -- the replay buffer, Polyak averaging, the batched networks -----------------------------
    Mutant("replay-samples-unfilled-rows", "replay", BUFFERS,
           "index = rng.integers(0, self.size, size=batch_size)", "index = rng.integers(0, self.capacity, size=batch_size)",
           t(("test_replay_samples_only_what_was_stored",), before(f"{COMMON}::test_joint_buffer_keeps_transitions_aligned"))),
    Mutant("replay-next-obs-is-obs", "replay", BUFFERS,
           "self.next_obs[index] = next_obs", "self.next_obs[index] = obs",
           t((), before(f"{COMMON}::test_joint_buffer_keeps_transitions_aligned"))),
    Mutant("replay-saves-rows-up-to-the-position", "replay", BUFFERS,
           "data = {k: getattr(self, k)[:self.size].copy()", "data = {k: getattr(self, k)[:self.position].copy()",
           t(("test_replay_resumes_a_wrapped_ring_exactly",), before("tests/test_mqf.py::test_save_load_round_trip"))),
    Mutant("replay-loads-the-position-as-the-size", "replay", BUFFERS,
           'self.position, self.size = int(data["position"]), int(data["size"])',
           'self.position, self.size = int(data["size"]), int(data["size"])',
           t(("test_replay_resumes_a_wrapped_ring_exactly",), before("tests/test_mqf.py::test_save_load_round_trip"))),
    Mutant("polyak-weights-swapped", "replay", NETS,
           "torch._foreach_add_(targets, sources, alpha=tau)", "torch._foreach_add_(targets, sources, alpha=1.0 - tau)",
           t((), before(f"{COMMON}::test_polyak_update"))),
    Mutant("batched-mlp-hidden-activation-on-the-output", "replay", NETS,
           "return self.output_activation(self.layers[-1](x))", "return self.activation(self.layers[-1](x))",
           t(("test_batched_mlp_output_activation_and_initialisation",),
             before(f"{COMMON}::test_batched_mlp_equals_separate_mlps", MADDPG_LEARN))),
    Mutant("batched-linear-init-bound-of-the-output", "replay", NETS,
           "bound = 1.0 / math.sqrt(in_features)", "bound = 1.0 / math.sqrt(out_features)",
           t(("test_batched_mlp_output_activation_and_initialisation",),
             before(f"{COMMON}::test_batched_mlp_equals_separate_mlps"))),
    Mutant("gumbel-straight-through-without-gradient", "replay", NETS,
           "return hard - soft.detach() + soft", "return hard - soft + soft.detach()",
           t(("test_gumbel_straight_through_forward_is_the_argmax_and_backward_the_relaxed_sample",),
             before(f"{COMMON}::test_gumbel_straight_through_is_one_hot_with_gradients"))),
    Mutant("clip-per-member-scales-up", "replay", NETS,
           "scale = (max_norm / (norms + 1e-6)).clamp(max=1.0)", "scale = (max_norm / (norms + 1e-6)).clamp(min=1.0)",
           t(("test_clip_grad_norm_per_member_by_hand",), before(MAAC_LEARN))),

    # nets.adam, the multi-tensor Adam of every learner, and its step kind kept over a checkpoint's
    Mutant("adam-drops-weight-decay", "replay", NETS,
           "return torch.optim.Adam(params, foreach=True, **kwargs)",
           "return torch.optim.Adam(params, foreach=True, **{k: v for k, v in kwargs.items() if k != 'weight_decay'})",
           t((), before(f"{COMMON}::test_adam_steps_as_torchs_loop_adam"))),
    Mutant("adam-loop-step", "replay", NETS,
           "return torch.optim.Adam(params, foreach=True, **kwargs)",
           "return torch.optim.Adam(params, foreach=False, **kwargs)",
           t((), before(f"{COMMON}::test_adam_steps_as_torchs_loop_adam"))),
    Mutant("load-takes-the-checkpoints-step-kind", "replay", "baselines/common/learner.py",
           '                group["foreach"] = foreach\n', '                pass\n',
           t((), before(f"{COMMON}::test_a_loaded_learner_steps_with_foreach_adam_whatever_its_checkpoint_says"))),
    Mutant("load-reads-the-step-kind-after-the-checkpoint", "replay", "baselines/common/learner.py",
           '            speed = [group.get("foreach") for group in getattr(part, "param_groups", ())]\n'
           '            part.load_state_dict(value)\n',
           '            part.load_state_dict(value)\n'
           '            speed = [group.get("foreach") for group in getattr(part, "param_groups", ())]\n',
           t((), before(f"{COMMON}::test_a_loaded_learner_steps_with_foreach_adam_whatever_its_checkpoint_says"))),

    # -- MAAC ---------------------------------------------------------------------------------
    Mutant("maac-target-online-critic", "maac", MAAC,
           "out, _, _ = self.critic_target(next_obs, next_actions)", "out, _, _ = self.critic(next_obs, next_actions)",
           t(("test_maac_update_by_hand",), before(MAAC_FAST))),
    Mutant("maac-target-online-actor", "maac", MAAC,
           "next_actions, next_log_pi = self._sample(self.actor_target(next_obs))",
           "next_actions, next_log_pi = self._sample(self.actor(next_obs))",
           t(("test_maac_update_by_hand",), before(MAAC_FAST, MAAC_INVEST))),
    Mutant("maac-target-entropy-bonus-sign", "maac", MAAC,
           "(next_q - self.config.alpha * next_log_pi)", "(next_q + self.config.alpha * next_log_pi)",
           t(("test_maac_update_by_hand",), before(MAAC_FAST))),
    Mutant("maac-value-loss-mean-over-agents", "maac", MAAC,
           "value_loss = ((q - y) ** 2).mean(dim=(1, 2)).sum()", "value_loss = ((q - y) ** 2).mean()",
           t(("test_maac_update_by_hand",), before(MAAC_LEARN))),
    Mutant("maac-attention-penalty-per-logit", "maac", MAAC,
           "penalty = c.attention_penalty * n * c.attend_heads * off_diagonal.square().mean()",
           "penalty = c.attention_penalty * off_diagonal.square().mean()",
           t(("test_maac_update_by_hand",), before(MAAC_LEARN))),
    Mutant("maac-shared-gradients-divided-by-the-heads", "maac", MAAC,
           "p.grad.mul_(1.0 / n)", "p.grad.mul_(1.0 / c.attend_heads)",
           t(("test_maac_update_by_hand",), before(MAAC_LEARN))),
    Mutant("maac-critic-clip-not-scaled-by-agents", "maac", MAAC,
           "torch.nn.utils.clip_grad_norm_(self.critic.parameters(), c.critic_grad_clip * n)",
           "torch.nn.utils.clip_grad_norm_(self.critic.parameters(), c.critic_grad_clip)",
           t(("test_maac_update_by_hand",), before(MAAC_LEARN))),
    Mutant("maac-advantage-sign", "maac", MAAC,
           "advantage = q - baseline", "advantage = baseline - q",
           t(("test_maac_update_by_hand",), before(MAAC_LEARN))),
    Mutant("maac-entropy-term-not-detached", "maac", MAAC,
           "(log_pi * (c.alpha * log_pi.detach() - advantage))", "(log_pi * (c.alpha * log_pi - advantage))",
           t(("test_maac_update_by_hand",), before(MAAC_LEARN))),
    Mutant("maac-continuous-score-through-the-sample", "maac", MAAC,
           "log_pi = self.log_prob(policy_out, sampled.detach())", "log_pi = self.log_prob(policy_out, sampled)",
           t(("test_maac_continuous_actor_gradient_by_hand",), before(MAAC_INVEST))),
    Mutant("maac-actor-clip-over-all-agents", "maac", MAAC,
           "clip_grad_norm_per_member(list(self.actor.parameters()), c.grad_clip, n)",
           "torch.nn.utils.clip_grad_norm_(self.actor.parameters(), c.grad_clip)",
           t(("test_maac_update_by_hand",), before(MAAC_LEARN))),
    Mutant("maac-baseline-uniform-over-actions", "maac", MAAC,
           "return q, (self._distribution(policy_out).exp() * out).sum(-1, keepdim=True)",
           "return q, out.mean(-1, keepdim=True)",
           t(("test_maac_update_by_hand",), before(MAAC_BASELINE))),
    Mutant("maac-attention-scaled-by-d", "maac", MAAC,
           "scaled = logits * (1.0 / math.sqrt(d))", "scaled = logits * (1.0 / d)",
           t(("test_maac_update_by_hand",), before(MAAC_ATTENTION, MAAC_LEARN))),
    Mutant("maac-target-statistics-copied", "maac", MAAC,
           "t.lerp_(b, self.config.tau)", "t.copy_(b)",
           t(("test_maac_targets_and_their_input_statistics_follow_by_tau",), before(MAAC_LEARN, MAAC_INVEST))),
    Mutant("maac-tanh-correction-sign", "maac", MAAC,
           "log_prob = log_prob - (2 * (math.log(2.0) - raw - F.softplus(-2.0 * raw))).sum(-1, keepdim=True)",
           "log_prob = log_prob + (2 * (math.log(2.0) - raw - F.softplus(-2.0 * raw))).sum(-1, keepdim=True)",
           t((), before(MAAC_LOGPROB))),

    # -- demonstrations: behaviour cloning and the kept demonstrations' loss -------------------
    Mutant("demo-clone-not-copied-into-the-target-actors", "demonstrations", DEMOS,
           "    learner.actor_target.load_state_dict(learner.actor.state_dict())\n", "",
           t(("test_clone_learner_fits_the_actors_and_copies_them_into_the_target_actors",), before(DEMO_RUN))),
    Mutant("demo-clone-overwritten-by-the-target-actors", "demonstrations", DEMOS,
           "learner.actor_target.load_state_dict(learner.actor.state_dict())",
           "learner.actor.load_state_dict(learner.actor_target.state_dict())",
           t(("test_clone_learner_fits_the_actors_and_copies_them_into_the_target_actors",), before(DEMO_RUN))),
    Mutant("demo-per-slot-models-fit-every-slot", "demonstrations", DEMOS,
           'rows = slice(None) if shared else data["slot"] == i', 'rows = slice(None) if not shared else data["slot"] == i',
           t(("test_warm_start_fits_each_slot_model_on_its_own_rows",), before(DEMO_SB3_RUN))),
    Mutant("demo-loss-sign", "demonstrations", OFF,
           "return -weight * self.demo_log_prob(obs[:, index], actions[:, index]).mean()",
           "return weight * self.demo_log_prob(obs[:, index], actions[:, index]).mean()",
           t(("test_maddpg_update_by_hand",), before(KEPT))),
    Mutant("demo-loss-draws-from-the-agent-axis", "demonstrations", OFF,
           "index = torch.randint(obs.shape[1], (self.config.batch_size,)",
           "index = torch.randint(obs.shape[0], (self.config.batch_size,)",
           t(("test_maddpg_update_by_hand",), before(KEPT))),
    Mutant("demo-maddpg-added-with-the-wrong-sign", "demonstrations", MADDPG,
           "actor_loss = actor_loss + demo\n", "actor_loss = actor_loss - demo\n",
           t(("test_maddpg_update_by_hand",), before(KEPT, DEMO_RUN))),
    Mutant("demo-maac-not-per-agent", "demonstrations", MAAC,
           "actor_loss = actor_loss + n * demo", "actor_loss = actor_loss + demo",
           t(("test_maac_update_by_hand",), before(KEPT, DEMO_RUN))),
    Mutant("demo-continuous-maddpg-target-not-rescaled", "demonstrations", MADDPG,
           "target = (actions.to(out.dtype) - low) / (high - low) * 2.0 - 1.0", "target = actions.to(out.dtype)",
           t(("test_continuous_demonstrations_are_rescaled_to_the_actors_range",), before(DEMO_LOGLIK))),
    Mutant("demo-continuous-maac-not-rescaled", "demonstrations", MAAC,
           "squashed = (actions.to(out.dtype) - low) / (high - low) * 2.0 - 1.0", "squashed = actions.to(out.dtype)",
           t(("test_continuous_demonstrations_are_rescaled_to_the_actors_range",), before(DEMO_LOGLIK))),
    Mutant("demo-returns-run-forward", "demonstrations", DEMOS,
           "for k in range(len(returns) - 1, -1, -1):", "for k in range(len(returns)):",
           t((), before(DEMO_RETURNS))),
    Mutant("demo-gradient-sign", "demonstrations", DEMOS,
           "return -self.weight * log_prob.mean()", "return self.weight * log_prob.mean()",
           t((), before(DEMO_GRADIENT))),
]
