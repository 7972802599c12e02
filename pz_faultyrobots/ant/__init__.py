"""Faulty ant: MuJoCo Ant split into agents, with faults. Documentation: :mod:`pz_faultyrobots.ant.faulty_ant`."""

from pz_faultyrobots.ant.faulty_ant import PAPER_R1, PAPER_R2, FaultyAntEnv
from pz_faultyrobots.ant.layout import ACTUATOR_NAMES, LEGS, PARTITIONS

__all__ = ["ACTUATOR_NAMES", "LEGS", "PARTITIONS", "PAPER_R1", "PAPER_R2", "FaultyAntEnv"]
