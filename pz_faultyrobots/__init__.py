"""pz_faultyrobots: PettingZoo environments of robots that break.

Importing the package registers every env in PettingZoo's registry under ``faultyrobots/``::

    import pz_faultyrobots
    env = pz_faultyrobots.make("faulty_ant-v0", partition="4x2", faults=["dead(leg_1)"])
    envs = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=16, threads=2)  # 16 copies, one call

The import is light (no MuJoCo, torch or stable-baselines3 until an env is created). On a
Linux machine without a display, ``MUJOCO_GL`` defaults to ``egl`` (if MuJoCo was not imported
before) so that ``render_mode="rgb_array"`` works headless.
"""

import os as _os
import sys as _sys

if (
    _sys.platform.startswith("linux")
    and "MUJOCO_GL" not in _os.environ
    and not (_os.environ.get("DISPLAY") or _os.environ.get("WAYLAND_DISPLAY"))
    and "mujoco" not in _sys.modules
):
    _os.environ["MUJOCO_GL"] = "egl"

from pz_faultyrobots.faults import FAULT_KINDS, Fault  # noqa: E402
from pz_faultyrobots.batched import make_batched  # noqa: E402
from pz_faultyrobots.registration import make, pprint_registry, register_envs  # noqa: E402

__version__ = "0.1.0"
__all__ = ["FAULT_KINDS", "Fault", "make", "make_batched", "pprint_registry", "__version__"]

register_envs()
