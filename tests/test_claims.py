"""The claims registry's consistency: unique ids and texts, valid labels and experiments, quotes
exactly for report 001's claims, lookups by id and by a report page's claim name, and every claim
name baselines/report.py enters found in the registry. Report 001 itself lies outside the
repository: its quotes are checked only where ``PZ_FAULTYROBOTS_REPORT_001`` names its text file."""

import os
import re

import pytest

from baselines import claims as C

REPORT_PY = os.path.join(os.path.dirname(__file__), os.pardir, "baselines", "report.py")
#: claims of the registry that no report page enters yet
NOT_ON_A_PAGE_YET: set = set()


def test_ids_and_texts_are_unique_and_ids_snake_case():
    ids = [c.id for c in C.CLAIMS]
    assert len(ids) == len(set(ids)) and len({c.text for c in C.CLAIMS}) == len(ids)
    assert all(re.fullmatch(r"[a-z0-9]+(_[a-z0-9]+)*", i) for i in ids)


def test_every_field_holds_one_of_its_valid_values():
    for c in C.CLAIMS:
        assert c.experiment in C.EXPERIMENTS and c.label in C.LABELS, c.id
        assert c.direction in (1, -1) and isinstance(c.direction, int) and not isinstance(c.direction, bool), c.id
        assert isinstance(c.paired, bool) and " vs " in c.compares and c.text.strip() == c.text != "", c.id
        assert "(" not in c.text, c.id  # the case in parentheses is the report page's, not the claim's


def test_quotes_are_given_exactly_for_report_001_s_claims():
    for c in C.CLAIMS:
        from_report = c.label.startswith("report 001")
        assert bool(c.quote.strip()) == from_report, c.id
        assert c.quote == c.quote.strip(), c.id


def test_the_review_s_labels():
    statements = {c.id for c in C.CLAIMS if c.label == "report 001's statement"}
    assert statements == {"front_left_worse_than_hind_leg", "r2_moves_farther_than_r1", "maddpg_high_control_cost"}
    assert C.by_id("later_fault_adapts_better").label == "report 001's open question"
    for claim_id in ("pretraining_beats_fault_from_start", "four_agents_beat_two", "eight_agents_beat_four",
                     "dropout_hurts_more_than_noise"):
        assert C.by_id(claim_id).label == "the project's hypothesis"


def test_a_report_page_s_claim_name_finds_its_claim():
    assert C.of_name("front-left worse than hind leg (maddpg)").id == "front_left_worse_than_hind_leg"
    assert C.of_name("later fault adapts better (happo, leg_2)").id == "later_fault_adapts_better"
    assert C.of_name("4x2 beats 2x4").id == "four_agents_beat_two"
    with pytest.raises(ValueError, match="valid: "):
        C.of_name("front-left better than hind leg (maddpg)")
    with pytest.raises(ValueError, match="valid: "):
        C.by_id("no_such_claim")


def test_the_families_split_the_registry_by_experiment():
    assert sum(len(C.family(e)) for e in C.EXPERIMENTS) == len(C.CLAIMS)
    assert {c.id for c in C.family("scaling")} == {"four_agents_beat_two", "eight_agents_beat_four"}
    assert C.family("soccer") == ()
    with pytest.raises(ValueError, match="valid: malfunction"):
        C.family("walking")


def test_each_scaling_claim_compares_a_partition_with_the_next_smaller_one():
    from baselines.experiment import PARTITIONS

    pairs = set()
    for c in C.family("scaling"):
        a, b = c.text.split(" beats ")
        assert c.compares.endswith(f"{a} vs {b}") and c.direction == 1, c.id
        pairs.add((a, b))
    assert pairs == {(PARTITIONS[i + 1], PARTITIONS[i]) for i in range(len(PARTITIONS) - 1)}


def _page_claim_patterns():
    """The claim texts report.py passes to ``_claim``, as regexes (an f-string's fields match anything)."""
    with open(REPORT_PY, encoding="utf-8") as f:
        source = f.read()
    texts = re.findall(r'_claim\(claims, f"(.*?) \(\{', source)
    return [(t, "".join(re.escape(part) if i % 2 == 0 else ".+"
                        for i, part in enumerate(re.split(r"(\{[^}]*\})", t)))) for t in texts]


def test_every_claim_report_py_enters_is_in_the_registry():
    patterns = _page_claim_patterns()
    assert len(patterns) >= 7  # the page's claims were found at all
    for text, pattern in patterns:
        assert any(re.fullmatch(pattern, c.text) for c in C.CLAIMS), text
    unmatched = {c.id for c in C.CLAIMS if not any(re.fullmatch(p, c.text) for _, p in patterns)}
    assert unmatched <= NOT_ON_A_PAGE_YET


@pytest.mark.skipif(not os.environ.get("PZ_FAULTYROBOTS_REPORT_001"),
                    reason="PZ_FAULTYROBOTS_REPORT_001 does not name report 001's text")
def test_every_quote_is_report_001_s_text_verbatim():
    with open(os.environ["PZ_FAULTYROBOTS_REPORT_001"], encoding="utf-8") as f:
        report = " ".join(f.read().split())
    for c in C.CLAIMS:
        assert " ".join(c.quote.split()) in report, c.id
