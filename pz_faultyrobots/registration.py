"""Registration of every env in PettingZoo's registry (and the single-agent ones in Gymnasium's),
and the Gymnasium-style ``make``."""

from __future__ import annotations

import importlib
import inspect

import pettingzoo

NAMESPACE = "faultyrobots"

#: name -> (module with ``env``/``parallel_env``, one-line description)
ENVS = {
    "faulty_ant-v0": ("pz_faultyrobots.faulty_ant_v0", "MuJoCo Ant split into 2/4/8 agents, with faults"),
    "soccer_twos-v0": ("pz_faultyrobots.soccer_twos_v0", "2v2 MuJoCo soccer (striker + goalie), ray perception"),
}
#: Gymnasium (single-agent) envs: name -> (entry point, one-line description)
GYM_ENVS = {
    "FaultyAnt-v0": ("pz_faultyrobots.faulty_ant_gym:FaultyAntGymEnv", "the whole faulty ant as one Gymnasium agent"),
}
#: Gymnasium envs with a vectorized form: name -> ``make_vec``'s ``vector_entry_point``
GYM_VECTOR_ENVS = {"FaultyAnt-v0": "pz_faultyrobots.faulty_ant_gym:FaultyAntVectorEnv"}


def full_id(env_id: str) -> str:
    """``faulty_ant-v0``, ``faulty_ant_v0`` or ``faultyrobots/faulty_ant-v0`` -> the full id."""
    if not isinstance(env_id, str):
        raise TypeError(f"env id must be a str, got {type(env_id).__name__}")
    name = env_id.strip()
    if name.startswith(NAMESPACE + "/"):
        name = name[len(NAMESPACE) + 1:]
    if "-v" not in name and "_v" in name:
        head, _, version = name.rpartition("_v")
        if version.isdigit():
            name = f"{head}-v{version}"
    if name not in ENVS:
        raise ValueError(
            f"Unknown env id {env_id!r}; registered: "
            + ", ".join(f"{NAMESPACE}/{n}" for n in ENVS)
        )
    return f"{NAMESPACE}/{name}"


def register_envs() -> None:
    """Register every env under ``faultyrobots/`` in PettingZoo's AEC and parallel registries."""
    for name, (module, _doc) in ENVS.items():
        env_id = f"{NAMESPACE}/{name}"
        if env_id not in pettingzoo.parallel_registry:
            pettingzoo.register("parallel", env_id, entry_point=f"{module}:parallel_env")
        if env_id not in pettingzoo.aec_registry:
            pettingzoo.register("aec", env_id, entry_point=f"{module}:env")
    import gymnasium

    for name, (entry_point, _doc) in GYM_ENVS.items():
        env_id = f"{NAMESPACE}/{name}"
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id, entry_point=entry_point, vector_entry_point=GYM_VECTOR_ENVS.get(name))


def make(env_id: str, **kwargs):
    """Create the ``ParallelEnv`` registered as ``env_id`` with keyword arguments ``kwargs``.

    Every keyword goes to the env as given (``max_cycles`` included: ``pettingzoo.make`` reads a
    ``max_cycles=-1`` as "the env's default", this function passes it on to be refused), and is
    checked there before anything is built; a keyword the env does not take raises ``TypeError``
    naming the ones it does.
    """
    spec = pettingzoo.spec("parallel", full_id(env_id))
    creator = spec.entry_point
    if isinstance(creator, str):
        module, _, name = creator.partition(":")
        creator = getattr(importlib.import_module(module), name)
    try:
        parameters = inspect.signature(creator).parameters
    except (TypeError, ValueError):  # no signature to read: the env checks its own keywords
        parameters = {}
    if parameters and not any(p.kind is p.VAR_KEYWORD for p in parameters.values()):
        unknown = [key for key in kwargs if key not in parameters]
        if unknown:
            raise TypeError(f"{spec.id} takes no argument {', '.join(map(repr, unknown))}; valid: "
                            + ", ".join(parameters))
    return spec.make(**kwargs)


def pprint_registry() -> None:
    """Print the ids of this package's envs with a line on each."""
    for name, (_module, doc) in ENVS.items():
        print(f"{NAMESPACE}/{name:<20} {doc}")
    for name, (_entry, doc) in GYM_ENVS.items():
        print(f"{NAMESPACE}/{name:<20} {doc} (gymnasium.make)")
