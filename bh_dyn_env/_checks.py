"""Argument checks shared by the package's constructors, so that a bad value gets a ValueError naming it,
and the recording of those arguments for pickling.

``math.isfinite`` and NumPy's conversions raise their own TypeError or ValueError on a string or
``None``, naming neither the argument nor what it should be; these checks refuse such values
with the same message as any other bad value.
"""

from __future__ import annotations

import copy
import math
import numbers
import os
from pathlib import Path

import numpy as np
from gymnasium.utils import EzPickle
from numpy.typing import ArrayLike


def is_finite_number(value: object) -> bool:
    """Whether ``value`` is a finite real number: a Python or NumPy scalar, not a bool, string or ``None``."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def is_flag(value: object) -> bool:
    """Whether ``value`` is a bool (Python's or NumPy's): a string such as ``"False"`` is not."""
    return isinstance(value, (bool, np.bool_))


def is_integer(value: object) -> bool:
    """Whether ``value`` is an integer (Python's or NumPy's), not a bool, float or string."""
    return isinstance(value, int | np.integer) and not is_flag(value)


def real_pair(value: object) -> tuple[float, float] | None:
    """``value`` as a pair of real numbers (NaN and infinities included, bools not), or None if it is not one."""
    try:
        first, second = value
    except (TypeError, ValueError):
        return None
    numeric = all(isinstance(v, numbers.Real) and not is_flag(v) for v in (first, second))
    return (first, second) if numeric else None


def unknown_fields(values: dict, dataclass: type) -> str:
    """The keys of ``values`` that name no field of ``dataclass``, listed for a message ("" if none).

    Keys of any type: a dict from YAML or user code may hold an int key, which ``sorted`` would not mix with str.
    """
    fields = dataclass.__dataclass_fields__
    return ", ".join(sorted(key if isinstance(key, str) else repr(key) for key in values if key not in fields))


def refuse_masked(name: str, value: object) -> None:
    """A ValueError naming ``name`` if ``value`` is a masked array with masked entries: NumPy's conversions
    drop the mask and would take the hidden values as given."""
    if np.ma.is_masked(value):
        raise ValueError(f"{name} has masked entries, got {value!r}")


def checked_action(action: ArrayLike, shape: tuple[int, ...]) -> np.ndarray:
    """``action`` as an array of finite real numbers of ``shape``, or a ValueError saying what is wrong with it."""
    if type(action) is not np.ndarray:
        refuse_masked("action", action)
        try:
            action = np.asarray(action)
        except ValueError as error:  # a ragged nesting, which NumPy refuses without naming the argument
            raise ValueError(f"action must be an array of real numbers of shape {shape}, got {action!r}") from error
    if action.dtype.kind not in "fiub":  # strings, objects and complex numbers are not actions
        raise ValueError(f"action must hold real numbers, got dtype {action.dtype}")
    if action.shape != shape:
        raise ValueError(f"action must have shape {shape}, got {action.shape}")
    # One dot product finds NaN or inf; the exact test runs only if it overflowed.
    flat = action if action.ndim == 1 else action.reshape(-1)
    if not math.isfinite(flat.dot(flat)) and not np.isfinite(action).all():
        raise ValueError(f"action must be finite, got {action}")
    return action


def mujoco_base(env: object, needed_by: str) -> object:
    """The unwrapped MuJoCo environment under ``env``, or a ValueError saying ``needed_by`` needs one."""
    base = getattr(env, "unwrapped", None)
    if not all(hasattr(base, name) for name in ("model", "data", "dt")):
        raise ValueError(f"{needed_by} needs a MuJoCo environment (with model, data and dt), got {base!r}")
    return base


def finite_array(name: str, value: ArrayLike, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a new float array of exactly ``shape`` with finite entries, or a ValueError naming ``name``."""
    refuse_masked(name, value)
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a finite array of shape {shape}, got {value!r}") from error
    if array.shape != shape:
        raise ValueError(f"{name} must be a finite array of shape {shape}, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name} must be a finite array of shape {shape}, got {value!r}")
    return array


def nonnegative_array(name: str, value: ArrayLike, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` (a number, or an array broadcastable to ``shape``) as a new float array of ``shape``.

    Raises:
        ValueError: Naming ``name``, if ``value`` is not numeric (a string or bool), does not broadcast to
            ``shape``, or has an entry that is negative, not finite or masked.
    """
    refuse_masked(name, value)
    try:
        given = np.asarray(value)
        if given.dtype.kind not in "fiu":  # NumPy would turn "0.1" into 0.1 and True into 1.0
            raise TypeError(f"dtype {given.dtype}")
        array = np.broadcast_to(given.astype(np.float64), shape)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a number or an array of shape {shape}, got {value!r}") from error
    if not (np.isfinite(array).all() and (array >= 0).all()):
        raise ValueError(f"{name} must be finite and non-negative, got {value!r}")
    return array.copy()


def resolve_xml(xml_file: object, folder: Path) -> Path:
    """The absolute path of the model ``xml_file`` names, in Gymnasium's manner.

    A ``Path`` (any ``os.PathLike``), or a string that is absolute, starts from the home folder
    (``~``) or starts with ``.``, is the user's; any other string names a file of ``folder``
    when there is one (so a file of the same name in the working folder never replaces a
    default), else a file relative to the working folder.

    Raises:
        ValueError: Naming ``xml_file``, if it is not a path or names no existing file.
    """
    given = os.fspath(xml_file) if isinstance(xml_file, (str, os.PathLike)) else None
    if not isinstance(given, str):
        raise ValueError(f"xml_file must be a path or a file name, got {xml_file!r}")
    path = Path(given).expanduser()
    users_path = not isinstance(xml_file, str) or path.is_absolute() or given.startswith((".", "~"))
    if not users_path and (folder / path).is_file():
        path = folder / path
    if not path.is_file():
        raise ValueError(f"xml_file {given!r} does not exist")
    return path.absolute()


def record_arguments(env: EzPickle, *args: object, **kwargs: object) -> None:
    """``EzPickle.__init__`` with copies of the arguments.

    A pickled or deep-copied env is rebuilt from what EzPickle recorded, so a dict or list the
    user passed (a gait, a range) and changes afterwards must not be recorded by reference.
    """
    EzPickle.__init__(env, *copy.deepcopy(args), **copy.deepcopy(kwargs))
