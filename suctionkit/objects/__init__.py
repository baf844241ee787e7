"""Object sources: the paper's classes, mesh primitives and per-class recipes, the bundled
sets, pybullet's objects and your own folders of meshes.

Both dataset generation (training objects) and evaluation (test objects) use these, so they
live in the core. Modules:

``classes``        the class names, the manifest file name, the bundled root
``primitives``     boxes, cylinders, revolutions, extrusions, height fields, booleans
``basic``, ``typical``, ``adversarial``   each class's generator functions and bundled recipes
``recipes``        what a recipe is, materials, graspable limits
``catalog``        every generator by name, the bundled recipes, training recipes
``novel``          the training families (none of them in the test set)
``household``      open containers, a family set added to datasets in round 11
``heldout``        validation-only families: no dataset draws them
``writing``        OBJ and manifest text, :func:`generate_objects`
``contact_sheet``  a PNG of a set
``spec``           :class:`ObjectSpec`, :class:`ObjectSet`, cached loading
``bundled``, ``pybullet``, ``urdf``, ``folder``   the loaders
``sources``        :func:`load_object_set` and :func:`load_object` over all of them
"""

from __future__ import annotations

from suctionkit.lazy import lazy_exports

_EXPORTS = {
    "OBJECT_CLASSES": "suctionkit.objects.classes",
    "UNCLASSIFIED": "suctionkit.objects.classes",
    "MANIFEST_NAME": "suctionkit.objects.classes",
    "BUNDLED_ROOT": "suctionkit.objects.classes",
    "ObjectSpec": "suctionkit.objects.spec",
    "ObjectSet": "suctionkit.objects.spec",
    "load_object_set": "suctionkit.objects.sources",
    "load_named_object": "suctionkit.objects.sources",
    "available_object_sets": "suctionkit.objects.sources",
    "OBJECT_SET_NAMES": "suctionkit.objects.sources",
    "load_object_folder": "suctionkit.objects.folder",
    "load_pybullet_objects": "suctionkit.objects.pybullet",
    "generate_objects": "suctionkit.objects.writing",
    "build_recipes": "suctionkit.objects.catalog",
    "build_training_recipes": "suctionkit.objects.catalog",
    "create_mesh": "suctionkit.objects.catalog",
    "GENERATORS": "suctionkit.objects.catalog",
}

__all__ = sorted(_EXPORTS)

__getattr__ = lazy_exports(__name__, _EXPORTS)
