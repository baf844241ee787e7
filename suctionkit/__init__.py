"""suctionkit: robust suction grasp planning from point clouds and depth images (Dex-Net 3.0).

The top level re-exports the core types lazily so that ``import suctionkit`` stays fast.
"""

from __future__ import annotations

from suctionkit.lazy import lazy_exports

__version__ = "0.1.0"

_EXPORTS = {
    "SuctionCup": "suctionkit.cup",
    "SuctionGrasps": "suctionkit.grasp",
    "ObjectModel": "suctionkit.mesh",
    "load_object": "suctionkit.mesh",
    "create_object": "suctionkit.mesh",
    "compute_stable_poses": "suctionkit.mesh",
    "MeshError": "suctionkit.errors",
    "DepthError": "suctionkit.errors",
    "CameraError": "suctionkit.errors",
    "GraspError": "suctionkit.errors",
    "ConfigError": "suctionkit.errors",
    "CameraIntrinsics": "suctionkit.camera",
    "DepthImage": "suctionkit.image",
    "PointCloud": "suctionkit.image",
}

__all__ = sorted(_EXPORTS) + ["__version__"]

__getattr__ = lazy_exports(__name__, _EXPORTS)
