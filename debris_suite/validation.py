"""Argument checks that raise a ValueError naming the parameter and its allowed range.

Every setting is checked before any MJCF is built or compiled, so a bad value fails at once
with a message a user can act on, rather than as a MuJoCo compile error or a silent NaN later.
"""

from __future__ import annotations

import math
from typing import Iterable


def _is_real(value) -> bool:
  return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def require_finite(name: str, value) -> None:
  """Raises ValueError unless `value` is a finite number."""
  if not _is_real(value):
    raise ValueError(f'{name} must be a finite number, got {value!r}')


def require_positive(name: str, value) -> None:
  """Raises ValueError unless `value` is a finite number > 0."""
  if not _is_real(value) or value <= 0:
    raise ValueError(f'{name} must be a finite number > 0, got {value!r}')


def require_non_negative(name: str, value) -> None:
  """Raises ValueError unless `value` is a finite number >= 0."""
  if not _is_real(value) or value < 0:
    raise ValueError(f'{name} must be a finite number >= 0, got {value!r}')


def require_open_interval(name: str, value, low: float, high: float) -> None:
  """Raises ValueError unless low < value < high."""
  if not _is_real(value) or not low < value < high:
    raise ValueError(f'{name} must lie in the open interval ({low}, {high}), got {value!r}')


def require_half_open_interval(name: str, value, low: float, high: float) -> None:
  """Raises ValueError unless low <= value < high."""
  if not _is_real(value) or not low <= value < high:
    raise ValueError(f'{name} must lie in [{low}, {high}), got {value!r}')


def require_int_at_least(name: str, value, minimum: int) -> None:
  """Raises ValueError unless `value` is an integer >= minimum."""
  if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
    raise ValueError(f'{name} must be an integer >= {minimum}, got {value!r}')


def require_choice(name: str, value, choices: Iterable[str]) -> None:
  """Raises ValueError unless `value` is one of `choices`."""
  choices = tuple(choices)
  if value not in choices:
    raise ValueError(f'{name} must be one of {", ".join(map(repr, choices))}, got {value!r}')


def require_vector(name: str, value, length: int) -> None:
  """Raises ValueError unless `value` is a sequence of `length` finite numbers."""
  try:
    items = tuple(value)
  except TypeError:
    items = None
  if items is None or len(items) != length or not all(_is_real(v) for v in items):
    raise ValueError(f'{name} must be {length} finite numbers, got {value!r}')


def require_bool(name: str, value) -> None:
  """Raises ValueError unless `value` is True or False."""
  if not isinstance(value, bool):
    raise ValueError(f'{name} must be true or false, got {value!r}')


def require_positive_or_none(name: str, value) -> None:
  """Raises ValueError unless `value` is None (off) or a finite number > 0."""
  if value is not None:
    require_positive(name, value)
