"""Typed configuration: frozen dataclasses that refuse unknown keys (one shared mechanism)."""

from __future__ import annotations

from dataclasses import fields, replace
from typing import TypeVar

from suctionkit.errors import ConfigError

C = TypeVar("C", bound="ConfigMixin")


class ConfigMixin:
    """``replace``, ``to_dict`` and ``from_dict`` for a frozen configuration dataclass.

    An unknown field name is a :class:`ConfigError` naming the class, the unknown keys and the
    known ones, never a silently ignored setting.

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
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls: type[C], data: dict) -> C:
        check_config_keys(cls, data)
        return cls(**data)


def check_config_keys(cls: type, data: dict) -> None:
    """Raise :class:`ConfigError` if ``data`` has keys that are not fields of dataclass ``cls``."""
    known = {f.name for f in fields(cls)}
    unknown = set(data) - known
    if unknown:
        raise ConfigError(
            f"{cls.__name__} has no field(s) {sorted(unknown)}; known: {sorted(known)}"
        )
