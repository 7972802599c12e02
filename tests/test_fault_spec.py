"""The Fault spec: validation, defaults and the one-line string form."""

import dataclasses

import pytest

from pz_faultyrobots.faults import FAULT_KINDS, Fault, parse_faults


@pytest.mark.parametrize(
    "text",
    [
        "dead(leg_1)",
        "stuck(hip_2, start_step=50)",
        "weak(leg_1|leg_4, magnitude=0.3, start_episode=30000)",
        "noisy(agent_0, magnitude=0.25, end_episode=10, probability=0.5)",
        "delay(ankle_3, magnitude=3, start_episode=2, end_episode=5, start_step=1, end_step=9)",
        "inverted(front_left_leg)",
        "sensor_noise(leg_2, magnitude=0.05)",
        "sensor_dropout(hip_1|hip_2|hip_3, probability=0.125)",
        "sensor_stuck(agent_3, start_step=10, end_step=20)",
    ],
)
def test_string_form_round_trips(text):
    fault = Fault.parse(text)
    assert str(fault) == text
    assert Fault.parse(str(fault)) == fault


def test_repr_evaluates_back():
    fault = Fault("hip_2", "noisy", 0.2, start_step=3)
    assert repr(fault) == "Fault.parse('noisy(hip_2, magnitude=0.2, start_step=3)')"
    assert eval(repr(fault)) == fault


def test_parse_reads_fields_and_spaces():
    fault = Fault.parse("  weak( leg_1 | leg_2 ,probability = 0.5, magnitude=0.3 , start_step=4)")
    assert fault == Fault(target=("leg_1", "leg_2"), kind="weak", magnitude=0.3, start_step=4, probability=0.5)
    assert fault.candidates == ("leg_1", "leg_2")
    assert Fault("leg_1").kind == "dead"


def test_defaults_per_kind():
    assert Fault("leg_1", "weak").magnitude == 0.5
    assert Fault("leg_1", "noisy").magnitude == 0.1
    assert Fault("leg_1", "delay").magnitude == 5
    assert Fault("leg_1", "sensor_noise").magnitude == 0.1
    for kind in ("dead", "stuck", "inverted", "sensor_dropout", "sensor_stuck"):
        assert Fault("leg_1", kind).magnitude is None


def test_fault_is_frozen_and_hashable():
    fault = Fault("leg_1", "weak", 0.2)
    with pytest.raises(dataclasses.FrozenInstanceError):
        fault.kind = "dead"
    assert len({fault, Fault("leg_1", "weak", 0.2)}) == 1
    assert Fault(["leg_1"]).target == "leg_1"


def test_windows():
    fault = Fault("leg_1", start_episode=3, end_episode=5, start_step=10, end_step=12)
    assert [fault.in_episode_window(e) for e in range(7)] == [False] * 3 + [True] * 2 + [False] * 2
    assert [fault.in_step_window(t) for t in (9, 10, 11, 12)] == [False, True, True, False]


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(target="leg_1", kind="melted"), "valid kinds: " + ", ".join(FAULT_KINDS)),
        (dict(target="leg_1", kind="weak", magnitude=1.5), r"\[0, 1\]"),
        (dict(target="leg_1", kind="weak", magnitude=-0.1), r"\[0, 1\]"),
        (dict(target="leg_1", kind="noisy", magnitude=0.0), r"\(0, 100\]"),
        (dict(target="leg_1", kind="noisy", magnitude=float("nan")), "finite"),
        (dict(target="leg_1", kind="delay", magnitude=0), r"\[1, 1000\]"),
        (dict(target="leg_1", kind="delay", magnitude=2.5), r"\[1, 1000\]"),
        (dict(target="leg_1", kind="dead", magnitude=0.5), "takes no magnitude"),
        (dict(target="leg_1", start_episode=-1), r"in \[0, 2\*\*63-1\]"),
        (dict(target="leg_1", start_step=5, end_step=5), "must be >"),
        (dict(target="leg_1", start_episode=5, end_episode=2), "must be >"),
        (dict(target="leg_1", probability=1.5), r"\[0, 1\]"),
        (dict(target=()), "at least one"),
        (dict(target=("leg_1", "leg_1")), "repeat"),
        (dict(target="leg 1"), "identifiers"),
    ],
)
def test_invalid_specs_raise_value_error(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Fault(**kwargs)


def test_invalid_types_raise_type_error():
    with pytest.raises(TypeError):
        Fault(target=3)
    with pytest.raises(TypeError):
        Fault("leg_1", start_step=1.5)
    with pytest.raises(TypeError):
        Fault("leg_1", "weak", magnitude="big")


@pytest.mark.parametrize(
    "text, message",
    [
        ("dead", "expected 'kind"),
        ("dead()", "names no target"),
        ("dead(leg_1, when=3)", "unknown key 'when'"),
        ("dead(leg_1, start_step)", "key=value"),
        ("dead(leg_1, start_step=soon)", "not a number"),
        ("dead(leg_1, start_step=1, start_step=2)", "given twice"),
        ("broken(leg_1)", "valid kinds"),
    ],
)
def test_parse_errors(text, message):
    with pytest.raises(ValueError, match=message):
        Fault.parse(text)


def test_parse_faults_normalises_schedules():
    assert parse_faults(None) == ()
    assert parse_faults("dead(leg_1)") == (Fault("leg_1"),)
    assert parse_faults([Fault("leg_2"), "weak(leg_3)"]) == (Fault("leg_2"), Fault("leg_3", "weak"))
    with pytest.raises(TypeError):
        parse_faults([3])
