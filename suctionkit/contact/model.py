"""A complete contact model: cup, perturbations, target mass and J, as one loadable unit.

This is what ``suctionkit calibrate`` chooses (paper Sec. VII: the contact model's parameters
set by grid search for the highest average precision on executed grasps) and what
``--contact-model FILE`` hands to ``suctionkit dataset generate``, ``suctionkit evaluate`` and
the known-model planners (``contact_model=``).

A contact-model file is JSON, either a ``calibration.json`` written by ``suctionkit calibrate``
(its ``best.contact_model`` is used) or a plain object with any of the keys::

    {"cup": {SuctionCup fields}, "perturbations": {Perturbations fields},
     "mass_kg": 1.0 | "object", "min_mass_kg": 0.0, "num_samples": 10}

Keys left out keep their defaults; an unknown key, at the top or inside ``cup`` /
``perturbations``, is a :class:`~suctionkit.errors.ConfigError` naming the known ones.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields
from pathlib import Path

from suctionkit.constants import DEFAULT_TARGET_MASS
from suctionkit.contact.robust import Perturbations
from suctionkit.cup import SuctionCup
from suctionkit.errors import ConfigError

CALIBRATION_KEY = "best"
"""Key of a ``calibration.json`` whose ``contact_model`` entry is the calibrated model."""


@dataclass(frozen=True)
class ContactModel:
    """The parameters of the compliant suction contact model and its robust metric.

    Attributes
    ----------
    cup : SuctionCup
        Geometry and material (cone height, spring stretch limit, V, kappa, torque scaling).
    perturbations : Perturbations
        Standard deviations of the robust metric's perturbations and the friction distribution.
    mass_kg : float or "object"
        Mass whose weight is the target wrench; ``"object"`` (the calibrated default,
        :data:`suctionkit.constants.DEFAULT_TARGET_MASS`) is each object's own mass.
    num_samples : int
        J, perturbed samples per grasp (20, the calibration's best point; the authors' 10).
    min_mass_kg : float
        A floor under the target mass (0: none). With ``mass_kg="object"`` a label is
        computed for ``max(own mass, floor)``: a light object is then only held where a grasp
        would also hold the floor's mass, which a network that cannot see the mass can learn,
        while a heavy object keeps its own, stricter target.

    The defaults are the calibrated model (:data:`suctionkit.cup.CALIBRATION_RUN`).
    """

    cup: SuctionCup = field(default_factory=SuctionCup)
    perturbations: Perturbations = field(default_factory=Perturbations)
    mass_kg: float | str = DEFAULT_TARGET_MASS
    num_samples: int = 20
    min_mass_kg: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.cup, SuctionCup):
            raise ConfigError(f"ContactModel.cup={self.cup!r} must be a SuctionCup")
        if not isinstance(self.perturbations, Perturbations):
            raise ConfigError(
                f"ContactModel.perturbations={self.perturbations!r} must be a Perturbations"
            )
        mass_ok = self.mass_kg == "object" or (
            isinstance(self.mass_kg, (int, float))
            and not isinstance(self.mass_kg, bool)
            and 0 < float(self.mass_kg) < float("inf")
        )
        if not mass_ok:
            raise ConfigError(
                f"ContactModel.mass_kg={self.mass_kg!r} must be a positive finite number of "
                "kilograms or 'object' (each object's own mass)"
            )
        floor = self.min_mass_kg
        if (
            isinstance(floor, bool)
            or not isinstance(floor, (int, float))
            or not (0 <= float(floor) < float("inf"))
        ):
            raise ConfigError(
                f"ContactModel.min_mass_kg={floor!r} must be a finite number of kilograms >= 0"
            )
        j = self.num_samples
        if isinstance(j, bool) or not isinstance(j, int) or j < 1:
            raise ConfigError(f"ContactModel.num_samples={j!r} must be an integer >= 1")

    def target_mass_kg(self, obj) -> float:
        """The target mass for ``obj``: its own mass when ``mass_kg == "object"``, and at least
        :attr:`min_mass_kg`."""
        mass = float(obj.mass_kg) if self.mass_kg == "object" else float(self.mass_kg)
        return max(mass, float(self.min_mass_kg))

    def to_dict(self) -> dict:
        """JSON-ready fields (nested dicts for the cup and the perturbations)."""
        pert = {f.name: getattr(self.perturbations, f.name) for f in fields(Perturbations)}
        pert["friction_range"] = list(pert["friction_range"])
        return {
            "cup": self.cup.to_dict(),
            "perturbations": pert,
            "mass_kg": self.mass_kg,
            "num_samples": self.num_samples,
            "min_mass_kg": self.min_mass_kg,
        }

    @classmethod
    def from_dict(cls, data: dict) -> ContactModel:
        """Inverse of :meth:`to_dict`; keys left out keep their defaults, unknown ones raise."""
        if not isinstance(data, dict):
            raise ConfigError(f"a contact model must be a JSON object of fields, got {data!r}")
        known = [f.name for f in fields(cls)]
        unknown = sorted(set(data) - set(known))
        if unknown:
            raise ConfigError(f"ContactModel has no field(s) {unknown}; known: {known}")
        values = dict(data)
        if "cup" in values and isinstance(values["cup"], dict):
            values["cup"] = SuctionCup.from_dict(values["cup"])
        if "perturbations" in values and isinstance(values["perturbations"], dict):
            pert = dict(values["perturbations"])
            names = [f.name for f in fields(Perturbations)]
            bad = sorted(set(pert) - set(names))
            if bad:
                raise ConfigError(f"Perturbations has no field(s) {bad}; known: {names}")
            if "friction_range" in pert:
                pert["friction_range"] = tuple(float(x) for x in pert["friction_range"])
            values["perturbations"] = Perturbations(**pert)
        return cls(**values)


def load_contact_model(path: str | Path) -> ContactModel:
    """Read a contact-model file: a ``calibration.json`` (its best model) or a plain one.

    Raises
    ------
    ConfigError
        The file is missing, not JSON, or holds an unknown key or a bad value (the message
        names the file).
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except OSError as exc:
        raise ConfigError(f"contact model {str(path)!r} cannot be read: {exc}") from exc
    except json.JSONDecodeError as exc:
        raise ConfigError(f"contact model {str(path)!r} is not JSON: {exc}") from exc
    if isinstance(data, dict) and CALIBRATION_KEY in data:
        data = (
            data[CALIBRATION_KEY].get("contact_model")
            if isinstance(data[CALIBRATION_KEY], dict)
            else None
        )
        if data is None:
            raise ConfigError(f"{str(path)!r}: its {CALIBRATION_KEY!r} has no 'contact_model'")
    try:
        return ContactModel.from_dict(data)
    except ConfigError as exc:
        raise ConfigError(f"contact model {str(path)!r}: {exc}") from exc


def as_contact_model(value) -> ContactModel | None:
    """``None``, a ContactModel, its dict, or the path of a contact-model file, as a model."""
    if value is None or isinstance(value, ContactModel):
        return value
    if isinstance(value, dict):
        return ContactModel.from_dict(value)
    if isinstance(value, (str, Path)):
        return load_contact_model(value)
    raise ConfigError(
        f"contact_model={value!r} must be None, a ContactModel, its dict or a JSON file path"
    )
