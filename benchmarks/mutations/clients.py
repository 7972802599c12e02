"""Mutants of the client faces: a batched env as one TorchRL env (``pz_faultyrobots/contrib/torchrl.py``).
Killed by ``tests/test_torchrl_batched.py`` (the package's single envs, step by step, across resets)."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from mutation import Mutant  # noqa: E402

C = "pz_faultyrobots/contrib/torchrl.py"
T = tuple(f"tests/test_torchrl_batched.py::test_specs_and_the_single_envs_numbers_across_resets[{p}]"
          for p in ("4x2", "8x1"))

MUTATIONS = [
    Mutant("torchrl-next-is-the-new-episode", "clients", C,
           'seen = torch.where(final[:, None, None], self._tensor(infos["final_obs"]), self._tensor(observations))',
           "seen = self._tensor(observations)", T),
    Mutant("torchrl-partial-reset-resets-all", "clients", C,
           "        if mask is None or self._next_first is None:  # every copy: a real reset of the batched env",
           "        if True:  # every copy: a real reset of the batched env", T),
    Mutant("torchrl-seed-ignored", "clients", C,
           "observations, _ = self.batched.reset(seed=self._seed)  # copy c seeded with seed + c",
           "observations, _ = self.batched.reset(seed=None)  # copy c seeded with seed + c", T),
    Mutant("torchrl-truncation-as-termination", "clients", C,
           '"truncated": truncated[:, index, None],', '"truncated": terminated[:, index, None],', T),
]
