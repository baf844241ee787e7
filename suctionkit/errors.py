"""Exceptions raised by suctionkit. Each names the bad input, its value, and what is accepted."""

from __future__ import annotations


class SuctionKitError(Exception):
    """Base class of every suctionkit error."""


class MeshError(SuctionKitError, ValueError):
    """A mesh file or array that cannot be used (empty, non-finite, degenerate, not closed)."""


class DepthError(SuctionKitError, ValueError):
    """A depth image that cannot be used (wrong shape, units, all missing)."""


class CameraError(SuctionKitError, ValueError):
    """Camera intrinsics or poses that are malformed."""


class GraspError(SuctionKitError, ValueError):
    """Grasp arrays with the wrong shape or dtype (degenerate rows are marked invalid instead)."""


class ConfigError(SuctionKitError, ValueError):
    """A configuration with an unknown key or a value out of range."""


class ObjectSetError(ConfigError):
    """An unknown object set or object name, or an unreadable manifest, URDF or object folder."""


class MissingExtraError(SuctionKitError, ImportError):
    """An optional dependency is missing; the message names the extra to install."""


def require(module: str, extra: str):
    """Import an optional heavy dependency or raise an ImportError naming the extra.

    Parameters
    ----------
    module : str
        Module name, e.g. ``"pybullet"``.
    extra : str
        The suctionkit extra that installs it, e.g. ``"sim"``.
    """
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise MissingExtraError(
            f"{module!r} is needed for this feature; install it with "
            f"`pip install 'suctionkit[{extra}]'`"
        ) from exc


def did_you_mean(name: str, candidates, n: int = 3, cutoff: float = 0.4) -> str:
    """The "did you mean" hint for an unknown ``name``: ``"; did you mean 'a' or 'b'?"`` or ``""``.

    Parameters
    ----------
    name : str
        The unknown name as given.
    candidates : iterable of str
        The names that would be accepted (duplicates are ignored, order is kept).
    n : int
        At most this many suggestions.
    cutoff : float
        Similarity in [0, 1] below which a candidate is not suggested (``difflib``'s ratio).

    Examples
    --------
    >>> did_you_mean("adversrial", ["basic", "typical", "adversarial"])
    "; did you mean 'adversarial'?"
    """
    import difflib

    unique = list(dict.fromkeys(str(c) for c in candidates))
    close = difflib.get_close_matches(str(name), unique, n=n, cutoff=cutoff)
    return f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""


class PlannerInputError(SuctionKitError, ValueError):
    """An observation that a planner cannot use (e.g. a known-model planner given no model)."""


class UnknownPlannerError(ConfigError):
    """A planner name that is not registered; the message suggests the closest names."""
