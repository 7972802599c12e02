"""Any saved policy, ready to act: a checkpoint of any learner (the package's own or SB3's), a
policy-only export, or ``pretrained:<name>``.

It sits with the commands (it names every learner), above the run driver and the loop, so that
nothing under ``baselines/common/`` imports an algorithm: ``evaluate``, ``watch``, the tournament,
the experiments and the pretrained policies' builder load through :func:`load_policy`.
"""

from __future__ import annotations

import importlib

from baselines.common.checkpoint import CheckpointError, read_checkpoint
from baselines.common.off_runner import LearnerPolicy
from baselines.common.sb3_runner import load_sb3_policy
from baselines.common.training import OWN_LEARNERS, SB3_LEARNERS
from baselines.common.zoo import resolve


def load_policy(checkpoint: str, device: str = "cpu"):
    """``(policy, meta)``: the policy saved in ``checkpoint`` — any learner's, ours or SB3's —
    ready for ``policy.predict(slot_obs, deterministic=True)``, and the checkpoint's metadata
    (algorithm, configs, agents). Nothing in the file runs: our learners' ``learner.pt`` is read by
    weights only, and SB3's policies are built from the metadata with only their ``policy.pth``
    read (:func:`~baselines.common.sb3_runner.load_sb3_policy`). ``checkpoint`` may be ``pretrained:<name>``
    (:mod:`baselines.common.zoo`). Raises :class:`~baselines.common.checkpoint.CheckpointError`
    (one line) for a checkpoint that holds no run configuration or an unknown learner."""
    checkpoint = resolve(checkpoint)

    meta = read_checkpoint(checkpoint)
    algo = meta.get("algo")
    if not algo or "EnvConfig" not in meta.get("configs", {}):
        raise CheckpointError(f"checkpoint {checkpoint} holds no run configuration (a checkpoint of an earlier "
                              "version outside its run directory: put it back in <run>/checkpoints/)")
    if algo in OWN_LEARNERS:
        module = importlib.import_module(f"baselines.{algo}")
        return LearnerPolicy(module.load_learner(checkpoint, device=device)), meta
    if algo not in SB3_LEARNERS:
        raise CheckpointError(f"checkpoint {checkpoint} holds a {algo} model; known learners: "
                              + ", ".join(SB3_LEARNERS + OWN_LEARNERS))
    return load_sb3_policy(algo, checkpoint, meta, device=device), meta
