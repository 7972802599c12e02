"""The claims the experiments test, where each comes from, and which way it points.

Each experiment's report page (:mod:`baselines.report`) enters its claims as ``"text (case)"``,
the case naming the learner and, where it matters, the leg: ``"front-left worse than hind leg
(maddpg)"``. :data:`CLAIMS` lists one :class:`Claim` per text, with its source:

* ``"report 001's statement"`` — something report 001 (the faulty-ant report in the design's
  ``seeds/``) says it found; :attr:`Claim.quote` is its sentence, verbatim;
* ``"report 001's open question"`` — something report 001 asks and leaves open; the quote is the
  question;
* ``"the project's hypothesis"`` — a claim the project added to make an experiment decide
  something (no quote).

A claim compares two arms over seeds, ``x`` against ``y`` in the order the report page passes
them (:attr:`Claim.compares` names them); :attr:`Claim.direction` is ``+1`` where ``x > y`` is
claimed, ``-1`` where ``x < y`` is; :attr:`Claim.paired` says whether the two arms' runs of one
seed share a checkpoint (then :func:`baselines.stats.paired` tests them, else
:func:`baselines.stats.unpaired`). One experiment's claims form one family for
:func:`baselines.stats.decide`.
"""

from __future__ import annotations

import dataclasses
import re

EXPERIMENTS = ("malfunction", "rewards", "transfer", "scaling", "sensors", "soccer")
LABELS = ("report 001's statement", "report 001's open question", "the project's hypothesis")


@dataclasses.dataclass(frozen=True)
class Claim:
    """One claim an experiment tests."""

    id: str
    """short snake_case name."""
    experiment: str
    """the experiment that tests it, one of :data:`EXPERIMENTS`."""
    text: str
    """the claim as the report page states it (without the case in parentheses)."""
    label: str
    """where it comes from, one of :data:`LABELS`."""
    quote: str
    """report 001's sentence it comes from, verbatim; ``""`` for the project's hypotheses."""
    direction: int
    """``+1``: ``x > y`` claimed; ``-1``: ``x < y``."""
    compares: str
    """what ``x`` and ``y`` are, ``"x vs y"``."""
    paired: bool
    """whether one seed's ``x`` and ``y`` runs continue the same checkpoint."""


CLAIMS = (
    Claim("front_left_worse_than_hind_leg", "malfunction", "front-left worse than hind leg",
          "report 001's statement",
          "As the learned behavior within front left leg malfunction is much less optimal compared to that of "
          "the hind leg.",
          +1, "final return, back-left leg dead vs front-left leg dead (latest fault time)", True),
    Claim("later_fault_adapts_better", "malfunction", "later fault adapts better", "report 001's open question",
          "For the malfunction experiment, a point to control would be malfunction timing; does the length of "
          "training affect the capacity to adapt?",
          +1, "return / pre-fault return at equal env steps after the fault, latest fault time vs earliest", True),
    Claim("pretraining_beats_fault_from_start", "malfunction", "healthy pre-training beats training with the fault",
          "the project's hypothesis", "",
          +1, "final return, fault at the latest fault time vs leg dead from the start", False),
    Claim("r2_moves_farther_than_r1", "rewards", "R2 moves farther than R1", "report 001's statement",
          "This is tested with the MADDPG model that was trained with R2; R2 allowed for MADDPG to move beyond "
          "the suboptimal behavior of standstill.",
          +1, "evaluation distance, PAPER_R2 vs PAPER_R1", False),
    Claim("maddpg_high_control_cost", "rewards", "MADDPG's control cost is high", "report 001's statement",
          "It is also apparent through the control cost that MADDPG suffers tremendously, it makes sense that "
          "the value is very high as the value was not",
          +1, "applied control cost in evaluation, MADDPG vs another learner", False),
    Claim("malfunction_helps_transfer_vs_scratch", "transfer", "malfunction experience helps transfer vs scratch",
          "report 001's open question",
          "Building off of this experiment, the next aim was to test transferability of knowledge; the curiosity "
          "was whether or not the experience of malfunction on one limb would lead to some form of advantageous "
          "learning on an adjacent limb.",
          +1, "first-window return with the adjacent leg dead, from the malfunction model vs from scratch", False),
    Claim("malfunction_helps_transfer_vs_healthy", "transfer", "malfunction experience helps transfer vs from healthy",
          "report 001's open question",
          "Building off of this experiment, the next aim was to test transferability of knowledge; the curiosity "
          "was whether or not the experience of malfunction on one limb would lead to some form of advantageous "
          "learning on an adjacent limb.",
          +1, "first-window return with the adjacent leg dead, from the malfunction model vs from the healthy "
              "model", True),
    Claim("four_agents_beat_two", "scaling", "4x2 beats 2x4", "the project's hypothesis", "",
          +1, "final return, 4x2 vs 2x4", False),
    Claim("eight_agents_beat_four", "scaling", "8x1 beats 4x2", "the project's hypothesis", "",
          +1, "final return, 8x1 vs 4x2", False),
    Claim("dropout_hurts_more_than_noise", "sensors", "dropout hurts more than noise", "the project's hypothesis", "",
          +1, "return drop right after the fault, sensor dropout vs sensor noise", True),
)

_BY_ID = {c.id: c for c in CLAIMS}
_BY_TEXT = {c.text: c for c in CLAIMS}
#: a report page's claim name: the text, then the case in parentheses
_NAME = re.compile(r"^(?P<text>.*?) \((?P<case>[^()]*)\)$")


def by_id(claim_id: str) -> Claim:
    """The claim named ``claim_id``."""
    if claim_id not in _BY_ID:
        raise ValueError(f"Unknown claim {claim_id!r}; valid: {', '.join(_BY_ID)}")
    return _BY_ID[claim_id]


def of_name(name: str) -> Claim:
    """The claim behind a report page's claim name, ``"text (case)"`` or the bare text."""
    match = _NAME.match(name)
    text = match["text"] if match else name
    if text not in _BY_TEXT:
        raise ValueError(f"No claim states {text!r}; valid: {', '.join(repr(t) for t in _BY_TEXT)}")
    return _BY_TEXT[text]


def family(experiment: str) -> tuple[Claim, ...]:
    """The claims ``experiment`` tests (one family for :func:`baselines.stats.decide`)."""
    if experiment not in EXPERIMENTS:
        raise ValueError(f"Unknown experiment {experiment!r}; valid: {', '.join(EXPERIMENTS)}")
    return tuple(c for c in CLAIMS if c.experiment == experiment)
