"""Named dataset configurations: which objects, and how much of each.

The presets follow the project's data discipline (DESIGN.md): training objects are generated
objects with new seeds and pybullet's ``random_urdfs`` 000-799, validation objects another seed
and 800-899; ``random_urdfs`` 900-999 and the bundled ``fixtures/objects`` (seed 0, the test set)
are never used. The object-wise validation split of a preset's dataset is exactly its
validation objects, so a model's object-wise figure is measured on objects it never saw.

``dexnet3``
    All three classes: 300 generated training objects (seed 1) and ``random_urdfs`` 000-399;
    75 generated validation objects (seed 2) and 800-899. 700 / 175 objects: an 80/20
    object-wise split. 250 grasps per object (the paper's 375k grasps over 1,500 objects),
    3 stable poses, 5 images per pose: 463,358 datapoints.
``dexnet3-image``
    The objects of ``dexnet3``, with each image's own grasps (``grasp_source="image"``): 50
    per image, drawn as the image planners draw candidates from the evaluation's sensor
    (``carmine`` noise), labelled on the true mesh. The paper's mesh grasps carry exact
    normals and positions that a planner never sees at test time; see ``docs/dataset.md``.
    Its images carry the sensor's noise, so training adds none (``suctionkit train --noise
    auto``); ``dexnet3``'s are noise-free and training adds the same sensor's noise online.
``dexnet3-image-full``
    ``dexnet3-image`` on the whole training allotment of DESIGN.md: 600 generated training
    objects (300 of seed 1, as ``dexnet3``, and 300 of seed 101, so no validation set of
    ``suctionkit objects generate --seed S`` may use S = 101) and ``random_urdfs`` 000-799; the
    same validation objects as ``dexnet3``. 1,400 training objects (the paper's 1,500 in all),
    twice ``dexnet3``'s 700 (round 8's rule 10, ``docs/results/validation_round8_rule.md``;
    its measurements in ``docs/results/validation_round8.json``).
``dexnet3-image-household``
    ``dexnet3-image`` with the open containers of :mod:`suctionkit.objects.household` added:
    60 training objects (household seed 7) and 15 validation objects (household seed 8), all
    Typical. Every other object, and every draw of them, is ``dexnet3-image``'s (round 11,
    rule 15, ``docs/results/validation_round11_rule15.md``).
``dexnet4-heap``
    Bin picking (Dex-Net 4.0-style heaps): the objects of ``dexnet3`` settled in the bin
    protocol's bin, 1-6 per heap (``scene="heap"``), 300 heaps (each drawn from training
    objects only, or from validation objects only for the object-wise split) with 10 images
    each from the bin camera and the evaluation's sensor noise, 50 grasps per image drawn as
    the image planners draw them over the heap, each labelled on the object it touches with
    that object's own mass (``target_mass_kg="object"``), 0 where the cup would land on or
    hit a neighbour or the bin (:mod:`suctionkit.dataset.heap`).
``dexnet3-adv``
    Adversarial-like generated objects only (the paper's ablation that trains on adversarial
    objects): 160 training objects (seed 3) and 40 validation objects (seed 4), 150 grasps, 3
    stable poses, 5 images per pose.

Generated objects come from the training families of :mod:`suctionkit.objects.novel` (and,
for ``dexnet3-image-household``, :mod:`suctionkit.objects.household`), none of which the test
set holds (before issue 16 they were scaled copies of the test families). No preset draws the
held-out families of :mod:`suctionkit.objects.heldout`.

Sizes were chosen so that generation takes minutes and a model trains within the hour on two
CPU cores (issue 12); the paper's Dex-Net 3.0 is larger (2.8 M datapoints, 1,500 objects).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

from suctionkit.dataset.generate import DatasetConfig
from suctionkit.errors import ConfigError, did_you_mean
from suctionkit.objects.classes import MANIFEST_NAME, OBJECT_CLASSES

log = logging.getLogger(__name__)

TEST_RANDOM_URDFS = range(900, 1000)
"""pybullet ``random_urdfs`` held out as test objects: never in a dataset."""


@dataclass(frozen=True)
class ObjectSource:
    """One group of a preset's objects.

    Attributes
    ----------
    kind : ``"generated"`` or ``"random_urdfs"``
    role : ``"train"`` or ``"val"``
    seed, count : int
        Generated objects: the seed and number (spread over ``classes`` in turn).
    classes : tuple of str
    families : str
        Generated objects: ``"training"`` or ``"household"``
        (:data:`suctionkit.objects.catalog.FAMILY_SETS`; never ``"held-out"``).
    start, stop : int
        ``random_urdfs`` ``start`` to ``stop - 1``.
    """

    kind: str
    role: str
    seed: int = 0
    count: int = 0
    classes: tuple[str, ...] = OBJECT_CLASSES
    start: int = 0
    stop: int = 0
    families: str = "training"

    def __post_init__(self) -> None:
        if self.kind == "generated" and self.seed == 0:
            raise ConfigError("generated objects with seed 0 are the bundled test set")
        if self.families not in ("training", "household"):
            raise ConfigError(
                f"families={self.families!r}: a dataset draws from the training or household "
                "families only (the held-out ones are for validation)"
            )

    @property
    def folder_name(self) -> str:
        """The folder of generated objects under a preset's object cache."""
        if self.families == "training":
            return f"{self.role}_s{self.seed}"
        return f"{self.role}_{self.families}_s{self.seed}"
        if self.kind == "random_urdfs" and set(range(self.start, self.stop)) & set(
            TEST_RANDOM_URDFS
        ):
            raise ConfigError("random_urdfs 900-999 are test objects and never in a dataset")


@dataclass(frozen=True)
class Preset:
    name: str
    description: str
    config: DatasetConfig
    sources: tuple[ObjectSource, ...] = field(default_factory=tuple)


DEXNET3_SOURCES = (
    ObjectSource("generated", "train", seed=1, count=300),
    ObjectSource("random_urdfs", "train", start=0, stop=400),
    ObjectSource("generated", "val", seed=2, count=75),
    ObjectSource("random_urdfs", "val", start=800, stop=900),
)
"""The objects of ``dexnet3``, ``dexnet3-image`` and ``dexnet4-heap``."""

DEXNET3_FULL_SOURCES = (
    ObjectSource("generated", "train", seed=1, count=300),
    ObjectSource("generated", "train", seed=101, count=300),
    ObjectSource("random_urdfs", "train", start=0, stop=800),
    ObjectSource("generated", "val", seed=2, count=75),
    ObjectSource("random_urdfs", "val", start=800, stop=900),
)
"""The objects of ``dexnet3-image-full``: every training object DESIGN.md allows, the
validation objects of ``dexnet3``."""

HOUSEHOLD_SOURCES = (
    *DEXNET3_SOURCES,
    ObjectSource("generated", "train", seed=7, count=60, families="household"),
    ObjectSource("generated", "val", seed=8, count=15, families="household"),
)
"""The objects of ``dexnet3-image-household``: those of ``dexnet3`` and 60 + 15 open
containers (:mod:`suctionkit.objects.household`; round 11, rule 15)."""

IMAGE_CONFIG = DatasetConfig(
    stable_poses=3,
    images_per_pose=5,
    grasp_source="image",
    grasps_per_image=50,
    noise="carmine",
    seed=0,
)
"""The dataset config of ``dexnet3-image`` and ``dexnet3-image-full``: each image's own grasps."""

PRESETS = {
    "dexnet3": Preset(
        "dexnet3",
        "Dex-Net 3.0-style: generated objects of all three classes and pybullet random_urdfs",
        DatasetConfig(grasps_per_object=250, stable_poses=3, images_per_pose=5, seed=0),
        DEXNET3_SOURCES,
    ),
    "dexnet3-image": Preset(
        "dexnet3-image",
        "the dexnet3 objects with each image's own grasps, drawn as the planners draw them",
        IMAGE_CONFIG,
        DEXNET3_SOURCES,
    ),
    "dexnet3-image-full": Preset(
        "dexnet3-image-full",
        "dexnet3-image on the whole training allotment: 600 generated objects and "
        "random_urdfs 000-799",
        IMAGE_CONFIG,
        DEXNET3_FULL_SOURCES,
    ),
    "dexnet3-image-household": Preset(
        "dexnet3-image-household",
        "dexnet3-image with 60 training and 15 validation open containers (bowls, cups, "
        "lidless boxes) added",
        IMAGE_CONFIG,
        HOUSEHOLD_SOURCES,
    ),
    "dexnet4-heap": Preset(
        "dexnet4-heap",
        "heaps of 1-6 dexnet3 objects settled in a bin, each image's grasps labelled on the "
        "object they touch",
        DatasetConfig(
            scene="heap",
            heaps=300,
            objects_per_heap=6,
            min_objects_per_heap=1,
            images_per_heap=10,
            grasp_source="image",
            grasps_per_image=50,
            noise="carmine",
            target_mass_kg="object",
            seed=0,
        ),
        DEXNET3_SOURCES,
    ),
    "dexnet3-adv": Preset(
        "dexnet3-adv",
        "adversarial-like generated objects only (the paper's Adversarial-trained ablation)",
        DatasetConfig(grasps_per_object=150, stable_poses=3, images_per_pose=5, seed=0),
        (
            ObjectSource("generated", "train", seed=3, count=160, classes=("adversarial",)),
            ObjectSource("generated", "val", seed=4, count=40, classes=("adversarial",)),
        ),
    ),
}


def get_preset(name: str) -> Preset:
    try:
        return PRESETS[name]
    except KeyError:
        raise ConfigError(
            f"unknown dataset preset {name!r}{did_you_mean(name, PRESETS)}; "
            f"presets: {sorted(PRESETS)}"
        ) from None


def build_preset_objects(preset: Preset, folder: str | Path, repair: str | None = None):
    """The specs of a preset's objects, writing its generated objects under ``folder``.

    Generated objects go to ``folder/<role>_s<seed>/`` (``<role>_<families>_s<seed>/`` for
    other family sets; rebuilt only if missing; generation is deterministic). Returns
    ``(specs, val_names)``.
    """
    from suctionkit.objects import generate_objects, load_object_folder, load_pybullet_objects
    from suctionkit.repair import DEFAULT_REPAIR

    repair = repair or DEFAULT_REPAIR
    folder = Path(folder)
    specs, val_names = [], []
    for source in preset.sources:
        if source.kind == "generated":
            out = folder / source.folder_name
            if not (out / MANIFEST_NAME).exists():
                log.info("generating %d objects (seed %d) in %s", source.count, source.seed, out)
                generate_objects(
                    out, seed=source.seed, count=source.count, classes=source.classes,
                    families=source.families,
                )  # fmt: skip
            group = list(load_object_folder(out, repair=repair))
        elif source.kind == "random_urdfs":
            names = [f"random_{i:03d}" for i in range(source.start, source.stop)]
            group = list(load_pybullet_objects(names, repair=repair))
        else:
            raise ConfigError(f"unknown object source kind {source.kind!r}")
        specs += group
        if source.role == "val":
            val_names += [s.name for s in group]
    return specs, val_names
