"""Argument checks shared by the package: every public entry converts its arguments here, so a
wrong type, dtype, shape or sign is a ``ValueError`` naming the argument (never a silent
conversion, a ``TypeError`` or an ``OverflowError``). Ranges that depend on the scenario (map
ids, trials, bins, alpha) are checked by the library, with the same one-line messages as the
command line.
"""

from __future__ import annotations

import math
import numbers
import operator
import os
from collections.abc import Mapping
from typing import Any, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

PathLike = Union[str, "os.PathLike[str]"]

_F32_MAX = float(np.finfo(np.float32).max)
#: The largest id the native module takes (a signed 64-bit count).
_MAX_ID = 2**63 - 1


def array(x: Any, name: str, dtype: Any = np.float32) -> npt.NDArray[Any]:
    """``x`` as a C-ordered array of ``dtype`` (a copy when its layout or dtype differ).

    Refused: anything NumPy cannot read as one array of real numbers (ragged lists, strings,
    objects, complex or boolean values, masked entries) and float values that ``dtype`` cannot
    hold (``1e300`` as float32).
    """
    if isinstance(x, np.ma.MaskedArray) and np.ma.is_masked(x):
        raise ValueError(f"{name}: masked values are not supported; fill them first")
    try:
        a = np.asarray(x)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: not an array of numbers ({e})") from None
    if a.dtype.kind not in "iuf":
        raise ValueError(f"{name}: must hold real numbers (int or float), has dtype {a.dtype}")
    if np.dtype(dtype) == np.float32 and a.dtype.kind == "f" and a.dtype.itemsize > 4:
        finite = a[np.isfinite(a)]
        if finite.size and float(np.abs(finite).max()) > _F32_MAX:
            raise ValueError(f"{name}: holds {float(np.abs(finite).max())!r}, beyond float32's range")
    # (np.ascontiguousarray would turn a 0-d array into a 1-d one.)
    return np.asarray(a, dtype=dtype, order="C")


def index(x: Any, name: str) -> int:
    """``x`` as a non-negative integer id (Python or NumPy integers; not bool, not float)."""
    if isinstance(x, (bool, np.bool_)):
        raise ValueError(f"{name} must be an integer, got {x!r}")
    try:
        i = operator.index(x)
    except TypeError:
        raise ValueError(f"{name} must be an integer, got {x!r}") from None
    if not 0 <= i <= _MAX_ID:
        raise ValueError(f"{name} must be a non-negative integer, got {i}")
    return i


def real(x: Any, name: str, finite: bool = False) -> float:
    """``x`` as a float (a Python or NumPy real number, or a 0-d numeric array)."""
    if isinstance(x, np.ndarray) and x.ndim == 0 and x.dtype.kind in "iuf":
        x = x.item()
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, numbers.Real):
        raise ValueError(f"{name} must be a real number, got {x!r}")
    v = float(x)
    if finite and not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    return v


def flag(x: Any, name: str) -> bool:
    """``x`` as a bool (Python or NumPy bools only)."""
    if not isinstance(x, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {x!r}")
    return bool(x)


def text(x: Any, name: str) -> str:
    """``x`` as a str."""
    if not isinstance(x, str):
        raise ValueError(f"{name} must be a str, got {x!r}")
    return x


def path(x: Any, name: str) -> str:
    """``x`` (a str or an ``os.PathLike``) as a str path."""
    if isinstance(x, (bytes, bytearray)) or not isinstance(x, (str, os.PathLike)):
        raise ValueError(f"{name} must be a path (str or os.PathLike), got {x!r}")
    p = os.fspath(x)
    if not isinstance(p, str):
        raise ValueError(f"{name} must be a str path, got {p!r}")
    if "\0" in p:
        raise ValueError(f"{name} holds a NUL character")
    return p


def optional_path(x: Any, name: str) -> Optional[str]:
    return None if x is None else path(x, name)


def point(x: Any, name: str) -> Tuple[float, float]:
    """``x`` as one finite point (x, y): any sequence or array of exactly two numbers."""
    a = array(x, name, np.float64)
    if a.shape != (2,):
        raise ValueError(f"{name} must be one point (x, y), has shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {tuple(a.tolist())}")
    return float(a[0]), float(a[1])


def limits(x: Any) -> Optional[dict[str, float]]:
    """The physics prior's ``limits``: None or a mapping of str to real numbers (the library
    checks the keys and ranges)."""
    if x is None:
        return None
    if not isinstance(x, Mapping):
        raise ValueError(f"limits must be a dict, got {x!r}")
    return {text(k, "limits key"): real(v, f"limits[{k!r}]") for k, v in x.items()}


def reset_options(options: Any) -> Tuple[Optional[int], Optional[int], Optional[Tuple[float, float]]]:
    """``reset``'s options (``map``, ``trial``, ``goal``; each optional), checked."""
    if options is None:
        return None, None, None
    if not isinstance(options, Mapping):
        raise ValueError(f"options must be a dict, got {options!r}")
    unknown = sorted(str(k) for k in options if k not in ("map", "trial", "goal"))
    if unknown:
        raise ValueError(f"options: unknown key(s) {', '.join(unknown)} (map, trial, goal)")
    m, t, g = options.get("map"), options.get("trial"), options.get("goal")
    return (
        None if m is None else index(m, "options['map']"),
        None if t is None else index(t, "options['trial']"),
        None if g is None else point(g, "options['goal']"),
    )


def actions(x: Any, shape: Tuple[int, ...]) -> npt.NDArray[np.float64]:
    """Actions of exactly ``shape`` (last axis: speed, steering), finite, as float64."""
    a = array(x, "action", np.float64)
    if a.shape != shape:
        raise ValueError(f"action must have shape {shape} (speed, steering), has {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action must be finite, got {a.tolist()}")
    return a
