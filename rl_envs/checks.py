"""The one checker of every scalar argument: env constructors, solvers, learners, the CLI and
sweep files all call these, so one value gets one answer and one message wherever it is given.

Each ``check_*`` returns the value in its canonical type (``int`` or ``float``) or raises a
:class:`ValueError` that names the argument, the allowed values and what was given. Strings
and booleans are never numbers here: ``alpha='0.5'`` and ``step_reward=True`` are refused,
not converted (a typo in a config file must not become a silently different experiment), and
an integer argument refuses a float even when it is whole (``1e3`` in a TOML file), so that
``1000`` and ``1000.0`` can never name two different runs.
"""

from __future__ import annotations

import math
import numbers
import operator
from collections.abc import Iterable
from typing import Any

import numpy as np

__all__ = [
    "SEED_MAX",
    "check_bool",
    "check_choice",
    "check_gamma",
    "check_int",
    "check_real",
    "check_seed",
    "check_size",
]

#: The largest seed every consumer takes (NumPy's legacy ``np.random.seed``, which SB3 calls,
#: takes ``0..2**32 - 1``).
SEED_MAX = 2**32 - 1


def _is_bool(value: Any) -> bool:
    return isinstance(value, (bool, np.bool_)) or (
        isinstance(value, np.ndarray) and value.dtype == np.bool_
    )


def check_int(name: str, value: Any, *, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an ``int`` in ``[low, high]`` (either bound may be None), or a ValueError.

    Python and NumPy integers (and 0-d integer arrays) are accepted; floats, strings and
    booleans are not, even ``1000.0``.
    """
    try:
        if _is_bool(value):
            raise TypeError
        number = operator.index(value)
    except TypeError:
        raise ValueError(f"{name} must be {_int_range(low, high)}, got {value!r}") from None
    if (low is not None and number < low) or (high is not None and number > high):
        raise ValueError(f"{name} must be {_int_range(low, high)}, got {number}")
    return int(number)


def _int_range(low: int | None, high: int | None) -> str:
    if low is None and high is None:
        return "an integer"
    if high is None:
        return {0: "a non-negative integer", 1: "a positive integer"}.get(
            low, f"an integer >= {low}"
        )
    if low is None:
        return f"an integer <= {high}"
    return f"an integer in {low}..{high}"


def check_seed(name: str, value: Any) -> int:
    """A seed: an integer in ``0..2**32 - 1`` (:data:`SEED_MAX`)."""
    return check_int(name, value, low=0, high=SEED_MAX)


def check_real(
    name: str,
    value: Any,
    *,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """``value`` as a finite ``float`` in the interval from ``low`` to ``high``, or a ValueError.

    The bounds are closed unless ``low_open``/``high_open``; an infinite bound only says that
    side is unbounded (NaN and ±inf are never accepted). Python and NumPy reals (and 0-d real
    arrays) are accepted; strings and booleans are not.
    """
    interval = _interval(low, high, low_open, high_open)
    ok = not _is_bool(value) and (
        isinstance(value, numbers.Real)
        or (
            isinstance(value, np.ndarray)
            and value.ndim == 0
            and np.issubdtype(value.dtype, np.number)
            and not np.issubdtype(value.dtype, np.complexfloating)
        )
    )
    if not ok:
        raise ValueError(f"{name} must be a finite number{interval}, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"{name} must be a finite number{interval}, got {number}")
    below = number <= low if low_open else number < low
    above = number >= high if high_open else number > high
    if below or above:
        raise ValueError(f"{name} must be a finite number{interval}, got {number}")
    return number


def _interval(low: float, high: float, low_open: bool, high_open: bool) -> str:
    if math.isinf(low) and math.isinf(high):
        return ""
    if math.isinf(high):
        return f" {'>' if low_open else '>='} {low:g}"
    if math.isinf(low):
        return f" {'<' if high_open else '<='} {high:g}"
    return f" in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"


def check_size(what: str, nbytes: int, max_bytes: int | None, *, way_past: str) -> None:
    """Refuse, before any memory is spent, a job estimated to need ``nbytes`` when that is
    more than ``max_bytes`` (None: no bound). The message gives the estimate, the bound and
    ``way_past``: how to go past it (a smaller job, or a larger ``max_bytes``)."""
    if max_bytes is None:
        return
    max_bytes = check_int("max_bytes", max_bytes, low=1)
    if nbytes > max_bytes:
        raise ValueError(
            f"{what} would need about {nbytes / 2**30:,.2f} GiB of memory, more than "
            f"its bound of {max_bytes:,} bytes ({max_bytes / 2**30:.2f} GiB): {way_past}"
        )


def check_gamma(value: Any, name: str = "gamma") -> float:
    """A discount factor: a number in ``[0, 1]``."""
    return check_real(name, value, low=0.0, high=1.0)


def check_bool(name: str, value: Any) -> bool:
    """A switch: ``True`` or ``False`` only (``"no"`` is not False, and ``1`` is not True)."""
    return bool(check_choice(name, value, (True, False)))


def check_choice(name: str, value: Any, allowed: Iterable[Any]) -> Any:
    """``value`` if it is one of ``allowed`` (compared with ``==``, booleans never equal to
    numbers), else a ValueError listing them."""
    allowed = list(allowed)
    for option in allowed:
        if _is_bool(option) == _is_bool(value) and option == value:
            return option
    raise ValueError(f"{name} must be one of {allowed}, got {value!r}")
