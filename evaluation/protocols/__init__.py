"""The evaluation protocols; each module owns its units of work.

``novel`` (:mod:`evaluation.protocols.novel`)
    plan one grasp from a noisy depth image of an object in a random resting pose (paper
    Table III, Fig. 7).
``known-best``, ``known-random`` (:mod:`evaluation.protocols.known`)
    rank or classify grasps precomputed on the mesh in a known stable pose (paper Tables II and
    IV, Figs. 6 and 8).
``bin`` (:mod:`evaluation.protocols.bin`)
    clear bins of settled heaps, pick after pick (past the paper).

A protocol module has ``plan_units(config, objects, done) -> [TrialUnit]`` (the units with a
missing key; the bin protocol also reads the records, whose last pick holds a bin's state)
and ``run_unit(backend, config, unit, emit)`` (run them, calling ``emit(record)``
as each trial finishes). The runner only uses :func:`plan_units` and :func:`run_unit` here.
"""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType

from evaluation.config import PROTOCOLS, EvaluationConfig
from evaluation.protocols import bin as bin_protocol
from evaluation.protocols import known, novel
from evaluation.protocols.known import compute_reachable, sample_stable_pose
from evaluation.scenes import TrialUnit

__all__ = ["PROTOCOL_MODULES", "compute_reachable", "plan_units", "run_unit", "sample_stable_pose"]

PROTOCOL_MODULES: dict[str, ModuleType] = {
    "novel": novel,
    "known-best": known,
    "known-random": known,
    "bin": bin_protocol,
}
"""The module that owns each protocol's units."""
assert set(PROTOCOL_MODULES) == set(PROTOCOLS)


def plan_units(
    config: EvaluationConfig,
    objects: dict[str, list[tuple[str, str]]],
    done: set,
    records=(),
) -> list[TrialUnit]:
    """Every unit of every protocol of ``config`` with a missing key, in a deterministic order.

    Parameters
    ----------
    objects : dict
        ``{object set: [(object name, class)]}`` (already cut to ``max_objects``).
    done : set of tuple
        Keys (``evaluation.records.record_key``) already recorded.
    records : sequence of dict
        The records themselves (the bin protocol resumes a bin from its last one).
    """
    units: list[TrialUnit] = []
    for protocol in config.protocols:
        module = PROTOCOL_MODULES[protocol]
        if module is known:
            units += known.plan_units(protocol, config, objects, done)
        elif module is bin_protocol:
            units += bin_protocol.plan_units(config, objects, done, records)
        else:
            units += module.plan_units(config, objects, done)
    return units


def run_unit(backend, config: EvaluationConfig, unit: TrialUnit, emit: Callable) -> None:
    """Run one unit with its protocol, calling ``emit(record)`` as each trial finishes."""
    PROTOCOL_MODULES[unit.protocol].run_unit(backend, config, unit, emit)
