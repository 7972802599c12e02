"""The Ant's body plan, its agent partitions and the per-agent observation index tables.

No PettingZoo and no physics here: only names and index arithmetic, computed once per env.

The observation factorization follows MaMuJoCo (de Witt et al. 2020, "Deep Multi-Agent
Reinforcement Learning for Decentralized Continuous Cooperative Control"; the Gymnasium-Robotics
``mamujoco_v1`` version): the joints form a graph (each hip joined to its ankle, the four hips
joined to each other through the torso); an agent at depth ``k`` sees the joints within ``k``
hops of its own, ordered by depth and then by joint label, each with that depth's categories,
followed by the torso's global readings. We reproduce its layout, including the body lists it
attaches to each joint for ``cfrc_ext``, so that code written for MaMuJoCo sees the same vector,
but we gather each agent's vector from the Ant-v5 observation with one precomputed index table.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from pz_faultyrobots.arguments import shown

#: Legs in ``leg_i`` order: (leg id, XML root body, hip joint, ankle joint, position vs. forward).
#: Forward is +x (the direction the reward pays for), left is +y. The XML's names predate that
#: convention: e.g. ``front_right_leg`` actually sits rear-left.
LEGS = (
    ("leg_1", "front_left_leg", "hip_1", "ankle_1", "front left"),
    ("leg_2", "front_right_leg", "hip_2", "ankle_2", "back left"),
    ("leg_3", "back_leg", "hip_3", "ankle_3", "back right"),
    ("leg_4", "right_back_leg", "hip_4", "ankle_4", "front right"),
)
ACTUATOR_NAMES = tuple(name for leg in LEGS for name in (leg[2], leg[3]))

#: MaMuJoCo's built-in Ant partitions, as actuator (joint) names per agent, in its order.
PARTITIONS = {
    "2x4": (("hip_1", "ankle_1", "hip_2", "ankle_2"), ("hip_3", "ankle_3", "hip_4", "ankle_4")),
    "2x4d": (("hip_1", "ankle_1", "hip_4", "ankle_4"), ("hip_2", "ankle_2", "hip_3", "ankle_3")),
    "4x2": (("hip_1", "ankle_1"), ("hip_2", "ankle_2"), ("hip_3", "ankle_3"), ("hip_4", "ankle_4")),
    "8x1": tuple((name,) for name in ACTUATOR_NAMES),
}

LOCAL_CATEGORIES = ("qpos", "qvel", "cfrc_ext")
GLOBAL_CATEGORIES = ("qpos", "qvel")
#: Largest ``obsk``: the diameter of the joint graph (an ankle, its hip, another hip, that hip's
#: ankle), so at depth 3 every agent already sees every joint; deeper shells would be empty.
MAX_OBSK = 3


def resolve_partition(partition) -> tuple[tuple[str, ...], ...]:
    """Return the partition as a tuple of actuator-name tuples, validating custom ones."""
    if isinstance(partition, str):
        if partition not in PARTITIONS:
            raise ValueError(
                f"Unknown partition {shown(partition)}; valid partitions: {', '.join(PARTITIONS)}"
                " or a list of lists of actuator names"
            )
        return PARTITIONS[partition]
    form = f"partition must be one of {', '.join(PARTITIONS)} or a list of lists of actuator names"
    if not isinstance(partition, (list, tuple)):
        raise TypeError(f"{form}, got {shown(partition)} ({type(partition).__name__})")
    for group in partition:
        if not isinstance(group, (list, tuple)) or not all(isinstance(name, str) for name in group):
            raise TypeError(f"{form} (each agent's list holds actuator names: str), got {shown(group)} in "
                            f"{shown(partition)}")
    groups = tuple(tuple(group) for group in partition)
    seen: list[str] = []
    for group in groups:
        if not group:
            raise ValueError(f"partition {shown(partition)} has an agent with no actuator")
        for name in group:
            if name not in ACTUATOR_NAMES:
                raise ValueError(
                    f"Unknown actuator {name!r} in partition; valid actuators: "
                    + ", ".join(ACTUATOR_NAMES)
                )
            seen.append(name)
    if sorted(seen) != sorted(ACTUATOR_NAMES):
        missing = sorted(set(ACTUATOR_NAMES) - set(seen))
        doubled = sorted({n for n in seen if seen.count(n) > 1})
        raise ValueError(
            f"partition must use every actuator exactly once; missing: {missing}, repeated: {doubled}"
        )
    return groups


def default_local_categories(obsk: int, include_cfrc_ext: bool) -> list[list[str]]:
    """MaMuJoCo's Ant default: own joints' qpos, qvel (and cfrc_ext), neighbours' qpos."""
    own = ["qpos", "qvel", "cfrc_ext"] if include_cfrc_ext else ["qpos", "qvel"]
    per_depth = [own, ["qpos"]]
    return [list(per_depth[min(k, 1)]) for k in range(obsk + 1)]


@dataclasses.dataclass(frozen=True)
class AntLayout:
    """Index tables of one Ant model and one observation configuration.

    ``obs_*`` offsets refer to the Ant-v5 observation vector (which is also ``state()``).
    """

    actuator_of_joint: dict[str, int]  # joint name -> actuator (ctrl) index
    qpos_obs: dict[str, int]  # joint name -> index of its qpos in the observation
    qvel_obs: dict[str, int]  # joint name -> index of its qvel in the observation
    cfrc_obs: dict[int, np.ndarray] | None  # body id -> its 6 cfrc_ext entries (None: not observed)
    joint_bodies: dict[str, tuple[int, ...]]  # MaMuJoCo's body list per joint (for cfrc_ext)
    sensor_bodies: dict[str, tuple[int, ...]]  # bodies whose readings belong to each joint
    root_qpos_obs: np.ndarray  # torso height + orientation (qpos[2:7]) in the observation
    root_qvel_obs: np.ndarray  # torso velocities (qvel[:6]) in the observation
    obs_size: int

    @classmethod
    def from_model(
        cls,
        model: mujoco.MjModel,
        exclude_current_positions: bool,
        include_cfrc_ext: bool,
    ) -> AntLayout:
        """Read the tables off ``model`` (an Ant with Gymnasium's joint and body names)."""

        def ident(kind, name):
            index = mujoco.mj_name2id(model, kind, name)
            if index < 0:
                raise ValueError(
                    f"xml_file: the MuJoCo model has no {kind.name[6:].lower()} named {name!r}; the faulty "
                    "ant needs Gymnasium's ant.xml names (joints hip_1..ankle_4, bodies "
                    "torso, front_left_leg, front_right_leg, back_leg, right_back_leg, aux_1..aux_4)"
                )
            return index

        skipped = 2 if exclude_current_positions else 0
        nq_obs = model.nq - skipped
        torso = ident(mujoco.mjtObj.mjOBJ_BODY, "torso")
        actuator_of_joint, qpos_obs, qvel_obs = {}, {}, {}
        joint_bodies, sensor_bodies = {}, {}
        joint_of_actuator = {int(model.actuator_trnid[a, 0]): a for a in range(model.nu)}
        for _leg, root_body, hip, ankle, _where in LEGS:
            root = ident(mujoco.mjtObj.mjOBJ_BODY, root_body)
            for joint in (hip, ankle):
                j = ident(mujoco.mjtObj.mjOBJ_JOINT, joint)
                if j not in joint_of_actuator:
                    raise ValueError(f"No actuator drives joint {joint!r} in the MuJoCo model")
                actuator_of_joint[joint] = joint_of_actuator[j]
                qpos_obs[joint] = int(model.jnt_qposadr[j]) - skipped
                qvel_obs[joint] = nq_obs + int(model.jnt_dofadr[j])
            hip_body = int(model.jnt_bodyid[ident(mujoco.mjtObj.mjOBJ_JOINT, hip)])
            ankle_body = int(model.jnt_bodyid[ident(mujoco.mjtObj.mjOBJ_JOINT, ankle)])
            joint_bodies[hip] = (torso, root)
            joint_bodies[ankle] = (root, hip_body, ankle_body)
            sensor_bodies[hip] = (root, hip_body)
            sensor_bodies[ankle] = (ankle_body,)
        cfrc_obs = None
        obs_size = nq_obs + model.nv
        if include_cfrc_ext:
            start = nq_obs + model.nv
            cfrc_obs = {
                body: start + 6 * (body - 1) + np.arange(6) for body in range(1, model.nbody)
            }
            obs_size += 6 * (model.nbody - 1)
        return cls(
            actuator_of_joint=actuator_of_joint,
            qpos_obs=qpos_obs,
            qvel_obs=qvel_obs,
            cfrc_obs=cfrc_obs,
            joint_bodies=joint_bodies,
            sensor_bodies=sensor_bodies,
            root_qpos_obs=np.arange(2, 7) - skipped,
            root_qvel_obs=nq_obs + np.arange(6),
            obs_size=obs_size,
        )

    # -- graph -----------------------------------------------------------------------------
    @staticmethod
    def neighbours(joint: str) -> set[str]:
        """Joints one hop away: a hip's ankle and the other hips; an ankle's hip."""
        hips = {leg[2] for leg in LEGS}
        for _leg, _root, hip, ankle, _where in LEGS:
            if joint == hip:
                return (hips - {hip}) | {ankle}
            if joint == ankle:
                return {hip}
        raise KeyError(joint)

    @classmethod
    def joints_by_depth(cls, own: tuple[str, ...], obsk: int) -> list[list[str]]:
        """Breadth-first shells around ``own``: depth 0 is ``own``; each sorted by label."""
        shells = [set(own)]
        seen = set(own)
        for _ in range(obsk):
            shell = set().union(*(cls.neighbours(j) for j in shells[-1])) - seen
            seen |= shell
            shells.append(shell)
        # MaMuJoCo orders each shell by its node labels, which are "hip1", "ankle1", ...
        return [sorted(shell, key=lambda j: j.replace("_", "")) for shell in shells]

    def agent_obs_index(
        self,
        own: tuple[str, ...],
        obsk: int,
        local_categories: list[list[str]],
        global_categories: tuple[str, ...],
    ) -> np.ndarray:
        """Indices into the Ant-v5 observation that make up one agent's observation."""
        index: list[int] = []
        seen_bodies: dict[str, set[int]] = {}
        for depth, shell in enumerate(self.joints_by_depth(own, obsk)):
            for joint in shell:
                for category in local_categories[depth]:
                    if category == "qpos":
                        index.append(self.qpos_obs[joint])
                    elif category == "qvel":
                        index.append(self.qvel_obs[joint])
                    else:  # cfrc_ext: each body once per agent, as MaMuJoCo
                        seen = seen_bodies.setdefault(category, set())
                        for body in self.joint_bodies[joint]:
                            if body not in seen:
                                index.extend(self.cfrc_obs[body].tolist())
                                seen.add(body)
        for category in global_categories:
            index.extend((self.root_qpos_obs if category == "qpos" else self.root_qvel_obs).tolist())
        return np.asarray(index, dtype=np.intp)

    def joint_readings(self, joint: str) -> np.ndarray:
        """Entries of the observation that a sensor fault on ``joint`` corrupts."""
        index = [self.qpos_obs[joint], self.qvel_obs[joint]]
        if self.cfrc_obs is not None:
            for body in self.sensor_bodies[joint]:
                index.extend(self.cfrc_obs[body].tolist())
        return np.asarray(index, dtype=np.intp)


def validate_categories(local_categories, global_categories, obsk: int, include_cfrc_ext: bool):
    """Check user-given observation categories; return them as lists/tuples.

    ``local_categories`` is a list (or tuple) of ``obsk + 1`` lists of category names, one per
    depth, from ``qpos``, ``qvel``, ``cfrc_ext``; ``global_categories`` a list or tuple of names
    from ``qpos``, ``qvel`` (or one name)."""
    valid_local = LOCAL_CATEGORIES if include_cfrc_ext else ("qpos", "qvel")
    form = f"local_categories must be a list of obsk + 1 lists of category names ({', '.join(valid_local)})"
    if not isinstance(local_categories, (list, tuple)):
        raise TypeError(f"{form}, got {shown(local_categories)} ({type(local_categories).__name__})")
    if len(local_categories) != obsk + 1:
        raise ValueError(
            f"local_categories needs one list per depth 0..obsk ({obsk + 1}), got {len(local_categories)}"
        )
    local = []
    for depth_categories in local_categories:
        if not isinstance(depth_categories, (list, tuple)):
            raise TypeError(f"{form}, got {shown(depth_categories)} in {shown(local_categories)}")
        for category in depth_categories:
            if not isinstance(category, str):
                raise TypeError(f"{form}, got {shown(category)} in {shown(local_categories)}")
            if category not in valid_local:
                hint = "" if include_cfrc_ext else " (cfrc_ext needs include_cfrc_ext_in_observation=True)"
                raise ValueError(
                    f"Unknown local category {shown(category)} in local_categories; valid: {', '.join(valid_local)}{hint}"
                )
        local.append(list(depth_categories))
    if isinstance(global_categories, str):
        global_categories = (global_categories,)
    if not isinstance(global_categories, (list, tuple)):
        raise TypeError(f"global_categories must be a list or tuple of category names ({', '.join(GLOBAL_CATEGORIES)}), "
                        f"got {shown(global_categories)} ({type(global_categories).__name__})")
    glob = tuple(global_categories)
    for category in glob:
        if not isinstance(category, str):
            raise TypeError(f"global_categories holds category names (str: {', '.join(GLOBAL_CATEGORIES)}), "
                            f"got {shown(category)}")
        if category not in GLOBAL_CATEGORIES:
            raise ValueError(
                f"Unknown global category {shown(category)} in global_categories; valid: {', '.join(GLOBAL_CATEGORIES)}"
            )
    return local, glob
