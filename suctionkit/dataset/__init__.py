"""Dex-Net 3.0 datasets: generation from meshes, and the authors' tensor layout.

Public API
----------
- :func:`open_dataset`, :class:`TensorDataset`: read a tensor dataset (ours or the authors'),
  streaming file by file, with batches and a torch adapter.
- :func:`write_dataset`: write in-memory arrays in that layout.
- :class:`DatasetConfig`, :func:`generate_dataset`: the generation pipeline (stable poses,
  surface grasps, robust wrench resistance labels, rendered images, rotated thumbnails).
- :data:`HAND_POSE_COLUMNS`: the meaning of the ``hand_poses`` columns.

Imports are lazy so ``import suctionkit.dataset`` stays fast.
"""

from __future__ import annotations

from suctionkit.lazy import lazy_exports

_EXPORTS = {
    "open_dataset": "suctionkit.dataset.layout",
    "write_dataset": "suctionkit.dataset.layout",
    "TensorDataset": "suctionkit.dataset.layout",
    "DatasetError": "suctionkit.dataset.layout",
    "HAND_POSE_COLUMNS": "suctionkit.dataset.layout",
    "DatasetConfig": "suctionkit.dataset.generate",
    "generate_dataset": "suctionkit.dataset.generate",
    "compute_task": "suctionkit.dataset.generate",
    "PRESETS": "suctionkit.dataset.presets",
}

__all__ = sorted(_EXPORTS)

__getattr__ = lazy_exports(__name__, _EXPORTS)
