"""Typed configuration: frozen dataclasses that refuse unknown keys and check their ranges (one
shared mechanism)."""

from __future__ import annotations

import math
from dataclasses import fields, is_dataclass, replace
from typing import TypeVar

from suctionkit.errors import ConfigError

C = TypeVar("C", bound="ConfigMixin")


class ConfigMixin:
    """``replace``, ``to_dict``, ``from_dict`` and range checks for a frozen configuration
    dataclass.

    An unknown field name is a :class:`ConfigError` naming the class, the unknown keys and the
    known ones, never a silently ignored setting. Fields that are themselves configurations
    (``JudgeConfig.tool``) become nested dicts in :meth:`to_dict` and are rebuilt, with their
    own checks, by :meth:`from_dict`. A class checks its ranges once, in ``__post_init__``,
    with :meth:`check_ranges`.

    Examples
    --------
    >>> from suctionkit.cup import SuctionCup
    >>> SuctionCup().replace(radius_m=0.01).radius_m
    0.01
    """

    def replace(self: C, **changes) -> C:
        """A copy with some fields changed; unknown names are an error."""
        check_config_keys(type(self), changes)
        return replace(self, **changes)

    def to_dict(self) -> dict:
        """Field values; nested configurations become dicts, tuples lists (JSON-ready)."""
        return {f.name: _plain(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_dict(cls: type[C], data: dict) -> C:
        """Inverse of :meth:`to_dict`; nested dicts build the nested configurations."""
        if not isinstance(data, dict):
            raise ConfigError(f"{cls.__name__} must be given as a dict of fields, got {data!r}")
        check_config_keys(cls, data)
        values = dict(data)
        defaults = cls()
        for f in fields(cls):
            nested = getattr(defaults, f.name)
            if isinstance(nested, ConfigMixin) and isinstance(values.get(f.name), dict):
                values[f.name] = type(nested).from_dict(values[f.name])
        return cls(**values)

    def check_ranges(self, checks: dict[str, bool], allowed: str) -> None:
        """Raise :class:`ConfigError` for the first field whose check is False (or whose
        numeric value is not finite), naming the class, the field, its value and ``allowed``.
        """
        for name, ok in checks.items():
            value = getattr(self, name)
            finite = not isinstance(value, float) or math.isfinite(value)
            if not (ok and finite):
                raise ConfigError(
                    f"{type(self).__name__}.{name}={value!r} is out of range ({allowed})"
                )


def _plain(value):
    if isinstance(value, ConfigMixin) and is_dataclass(value):
        return value.to_dict()
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def check_config_keys(cls: type, data: dict) -> None:
    """Raise :class:`ConfigError` if ``data`` has keys that are not fields of dataclass ``cls``."""
    known = {f.name for f in fields(cls)}
    unknown = set(data) - known
    if unknown:
        raise ConfigError(
            f"{cls.__name__} has no field(s) {sorted(unknown)}; known: {sorted(known)}"
        )
