"""Checks of the arguments users pass to the envs and the fault model.

Every constructor argument of every env (and every field of a :class:`~pz_faultyrobots.faults.Fault`)
is checked before any work is done: a value of the wrong type raises ``TypeError``, a value
outside its range ``ValueError``, and both messages name the argument and what it accepts. The
bounds keep every value one that the env can run at its usual speed and memory: nothing a user
can type makes an env allocate past a machine's memory, hang, or silently use another value.

``bool`` is never taken for a number (``True`` is not ``1`` here), nor a number for a ``bool``;
NumPy scalars are taken where the Python type would be.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable

import numpy as np

#: The largest count (episodes, steps, ``max_cycles``) an argument may hold: the largest int64,
#: so that every count fits NumPy's and PyTorch's integer arrays and prints in 19 digits.
MAX_COUNT = 2**63 - 1
#: The largest magnitude of a reward weight (env rewards are sums of weighted terms of order 1:
#: a weight beyond it would only overflow the reward to inf).
MAX_WEIGHT = 1e6
#: The largest frame edge, in pixels, of ``rgb_array`` rendering (an 8192 × 8192 frame is 192 MiB).
MAX_PIXELS = 8192

_BOOLS = (bool, np.bool_)


def shown(value, limit: int = 80) -> str:
    """``repr(value)`` for a message: huge ints as their number of digits, long reprs cut short."""
    if isinstance(value, numbers.Integral) and not isinstance(value, _BOOLS):
        value = int(value)
        if value.bit_length() > 128:
            digits = int(value.bit_length() * math.log10(2)) + 1
            return f"an integer of about {digits} digits"
    try:
        text = repr(value)
    except Exception:  # a repr that fails (or is too large to make) must not hide the real error
        text = f"<{type(value).__name__} object>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def count_text(value) -> str:
    """A bound as written in messages and docs (``2**63-1`` for :data:`MAX_COUNT`)."""
    if value == MAX_COUNT:
        return "2**63-1"
    if isinstance(value, float):
        if value.is_integer() and abs(value) >= 1e5:  # 1e6, not 1e+06
            return f"{value:.0e}".replace("e+0", "e").replace("e+", "e")
        return f"{value:g}"
    return str(value)


def interval(low, high, low_open: bool = False, high_open: bool = False) -> str:
    """``[low, high]`` with ``(``/``)`` for open ends."""
    return f"{'(' if low_open else '['}{count_text(low)}, {count_text(high)}{')' if high_open else ']'}"


def is_int(value) -> bool:
    """An integer (Python or NumPy), not a ``bool``."""
    return isinstance(value, numbers.Integral) and not isinstance(value, _BOOLS)


def is_real(value) -> bool:
    """A real number (Python or NumPy int or float), not a ``bool``."""
    return isinstance(value, numbers.Real) and not isinstance(value, _BOOLS)


def check_int(name: str, value, low: int, high: int) -> int:
    """``value`` as an ``int`` in ``[low, high]``."""
    if not is_int(value):
        raise TypeError(f"{name} must be an int in {interval(low, high)}, got {shown(value)} "
                        f"({type(value).__name__})")
    if not low <= value <= high:
        raise ValueError(f"{name} must be an int in {interval(low, high)}, got {shown(value)}")
    return int(value)


def check_real(name: str, value, low: float, high: float, low_open: bool = False, high_open: bool = False,
               unit: str = "") -> float:
    """``value`` as a finite ``float`` in ``[low, high]`` (``low_open``/``high_open``: the end excluded)."""
    where = interval(low, high, low_open, high_open) + (f" {unit}" if unit else "")
    if not is_real(value):
        raise TypeError(f"{name} must be a number in {where}, got {shown(value)} ({type(value).__name__})")
    try:
        number = float(value)
    except OverflowError:  # an int too large for a float
        number = math.inf if value > 0 else -math.inf
    inside = (low < number if low_open else low <= number) and (number < high if high_open else number <= high)
    if not inside:  # NaN is never inside
        raise ValueError(f"{name} must be a finite number in {where}, got {shown(value)}")
    return number


def check_bool(name: str, value) -> bool:
    """``value`` as a ``bool`` (``True``/``False`` or a NumPy bool: no 0/1, no strings)."""
    if not isinstance(value, _BOOLS):
        raise TypeError(f"{name} must be True or False, got {shown(value)} ({type(value).__name__})")
    return bool(value)


def check_choice(name: str, value, choices) -> str:
    """``value``, a ``str`` among ``choices``."""
    valid = ", ".join(choices)
    if not isinstance(value, str):
        raise TypeError(f"{name} must be a str, one of: {valid}; got {shown(value)} ({type(value).__name__})")
    if value not in choices:
        raise ValueError(f"Unknown {name} {shown(value)}; valid: {valid}")
    return value


def check_optional_str(name: str, value) -> str | None:
    """``value``, ``None`` or a ``str``."""
    if value is not None and not isinstance(value, str):
        raise TypeError(f"{name} must be None or a str, got {shown(value)} ({type(value).__name__})")
    return value


def check_names(name: str, value, choices, what: str = "name") -> tuple[str, ...]:
    """``value``, one name or a list/tuple/set of names, each among ``choices``, as a tuple."""
    valid = ", ".join(choices)
    if isinstance(value, str):
        value = (value,)
    if not isinstance(value, (list, tuple, set, frozenset)):
        raise TypeError(f"{name} must be a {what} or a list/tuple of them (valid: {valid}), got {shown(value)} "
                        f"({type(value).__name__})")
    for item in value:
        if not isinstance(item, str):
            raise TypeError(f"{name} holds {what}s (str; valid: {valid}), got {shown(item)} in {shown(value)}")
        if item not in choices:
            raise ValueError(f"Unknown {what} {shown(item)} in {name}; valid: {valid}")
    return tuple(value)


def check_range_pair(name: str, value) -> tuple[float, float]:
    """``value``, ``(low, high)``: two numbers (``±inf`` allowed, no NaN) with ``low <= high``."""
    form = "(low, high): two numbers (±inf allowed, no NaN) with low <= high"
    if isinstance(value, (str, bytes)) or not isinstance(value, (Iterable, np.ndarray)):
        raise TypeError(f"{name} must be {form}, got {shown(value)} ({type(value).__name__})")
    items = list(value) if not isinstance(value, np.ndarray) else value.tolist()
    if len(items) != 2:
        raise ValueError(f"{name} must be {form}, got {len(items)} values: {shown(value)}")
    for item in items:
        if not is_real(item):
            raise TypeError(f"{name} must be {form}, got {shown(item)} ({type(item).__name__}) in {shown(value)}")
    try:
        low, high = (float(item) for item in items)
    except OverflowError:  # an int too large for a float
        raise ValueError(f"{name} must be {form}, got {shown(value)}") from None
    if math.isnan(low) or math.isnan(high) or not low <= high:
        raise ValueError(f"{name} must be {form}, got {shown(value)}")
    return low, high
