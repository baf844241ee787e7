"""Collision geometry for the simulator: cached VHACD decompositions and swept-volume checks.

The dynamics body of an object is a compound of convex parts from ``pybullet.vhacd`` (so that
concavities survive), cached on disk by a hash of the mesh and the decomposition parameters.
Geometric queries of the judge (rays, swept tool volumes) run against the object's *exact*
triangle mesh instead, loaded as a separate static, non-colliding body.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from suctionkit.config import ConfigMixin
from suctionkit.geometry import compute_frames
from suctionkit.native import silence_native_stdout  # noqa: F401 - re-exported

log = logging.getLogger(__name__)

CACHE_ENV = "SUCTIONKIT_CACHE"
"""Environment variable that overrides the cache root (default ``~/.cache/suctionkit``)."""


@dataclass(frozen=True)
class VhacdParams(ConfigMixin):
    """Parameters of the VHACD convex decomposition (names follow ``pybullet.vhacd``)."""

    resolution: int = 100_000
    """Voxels used to rasterise the mesh (pybullet's default). Parts bulge past the surface by
    up to about half a voxel: on the bundled objects the exact mesh then rests at most ~1.3 mm
    above the table (1.7 mm at 50 000, 0.8 mm at 400 000 for three to six times the build
    time)."""
    concavity: float = 0.0025
    """Largest allowed concavity of a part, metres (pybullet's default)."""
    max_vertices_per_hull: int = 64
    """Vertex budget per convex part (pybullet's default)."""
    depth: int = 20
    """Largest clipping depth (pybullet's default)."""
    min_volume_per_hull: float = 1e-4
    """Smallest part volume, relative to the object's (pybullet's default)."""

    def __post_init__(self) -> None:
        self.check_ranges(
            {
                "resolution": self.resolution >= 10_000,
                "concavity": self.concavity > 0,
                "max_vertices_per_hull": self.max_vertices_per_hull >= 4,
                "depth": self.depth >= 1,
                "min_volume_per_hull": self.min_volume_per_hull >= 0,
            },
            "resolution >= 10000, concavity > 0, max_vertices_per_hull >= 4, depth >= 1, "
            "min_volume_per_hull >= 0",
        )


def compute_cache_dir() -> Path:
    """The cache root: ``$SUCTIONKIT_CACHE`` or ``~/.cache/suctionkit``."""
    root = os.environ.get(CACHE_ENV)
    return Path(root).expanduser() if root else Path.home() / ".cache" / "suctionkit"


def compute_vhacd_key(vertices: np.ndarray, faces: np.ndarray, params: VhacdParams) -> str:
    """SHA-1 of the mesh arrays and the decomposition parameters.

    Parameters
    ----------
    vertices : (V, 3) float64
    faces : (F, 3) int64
    params : VhacdParams
    """
    h = hashlib.sha1()
    h.update(np.ascontiguousarray(vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(faces, dtype=np.int64).tobytes())
    h.update(json.dumps(asdict(params), sort_keys=True).encode())
    return h.hexdigest()


def count_convex_parts(path: Path) -> int:
    """Number of ``o`` groups (convex parts) in a decomposition OBJ."""
    with open(path) as f:
        return sum(1 for line in f if line.startswith("o "))


def load_convex_decomposition(
    vertices: np.ndarray,
    faces: np.ndarray,
    params: VhacdParams | None = None,
    cache_dir: Path | None = None,
) -> Path | None:
    """Path of a cached VHACD decomposition (an OBJ with one ``o`` group per convex part).

    Builds it on a cache miss: the mesh is written to a temporary OBJ, decomposed into a
    temporary output file next to the cache entry and moved into place with ``os.replace``, so
    a concurrent reader never sees a half-written file.

    Parameters
    ----------
    vertices : (V, 3) float64
    faces : (F, 3) int64
    params : VhacdParams, optional
    cache_dir : Path, optional
        Defaults to ``compute_cache_dir()``; entries live under ``<cache_dir>/vhacd/``.

    Returns
    -------
    Path or None
        ``None`` if VHACD failed (the caller falls back to the convex hull).
    """
    import trimesh

    with silence_native_stdout((1, 2)):  # pybullet prints its build time on import
        import pybullet

    params = params or VhacdParams()
    root = (cache_dir or compute_cache_dir()) / "vhacd"
    path = root / f"{compute_vhacd_key(vertices, faces, params)}.obj"
    if path.is_file():
        log.debug("VHACD cache hit %s", path)
        return path
    root.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="vhacd_") as tmp:
        mesh_in = Path(tmp) / "in.obj"
        trimesh.Trimesh(vertices, faces, process=False).export(str(mesh_in))
        fd, out_tmp = tempfile.mkstemp(prefix=path.stem, suffix=".obj.tmp", dir=root)
        os.close(fd)
        try:
            with silence_native_stdout():
                pybullet.vhacd(
                    str(mesh_in),
                    out_tmp,
                    str(Path(tmp) / "vhacd.log"),
                    resolution=params.resolution,
                    concavity=params.concavity,
                    maxNumVerticesPerCH=params.max_vertices_per_hull,
                    depth=params.depth,
                    minVolumePerCH=params.min_volume_per_hull,
                )
            if os.path.getsize(out_tmp) == 0 or count_convex_parts(Path(out_tmp)) == 0:
                log.warning("VHACD produced no convex parts for mesh %s", path.stem)
                return None
            os.replace(out_tmp, path)
        except Exception as exc:  # pybullet raises its own error type; fall back on any
            log.warning("VHACD failed for mesh %s: %s", path.stem, exc)
            return None
        finally:
            if os.path.exists(out_tmp):
                os.remove(out_tmp)
    log.info("VHACD decomposition cached at %s (%d parts)", path, count_convex_parts(path))
    return path


def is_convex(vertices: np.ndarray, faces: np.ndarray, rel_tol: float = 1e-3) -> bool:
    """True if the mesh's volume equals its convex hull's within ``rel_tol``."""
    import trimesh

    mesh = trimesh.Trimesh(vertices, faces, process=False)
    if not mesh.is_volume:
        return False
    hull = mesh.convex_hull.volume
    return bool(hull > 0 and abs(hull - mesh.volume) <= rel_tol * hull)


def compute_cylinder_min_z(start: np.ndarray, end: np.ndarray, radius_m: float) -> float:
    """Lowest world z of a solid cylinder with axis from ``start`` to ``end`` (each (3,)).

    The lowest point of each end disc is its centre minus ``radius * sqrt(1 - a_z^2)`` for the
    unit axis ``a``; a cylinder's lowest point lies on one of its two end discs.
    """
    axis = np.asarray(end, float) - np.asarray(start, float)
    length = np.linalg.norm(axis)
    a_z = axis[2] / length if length > 0 else 1.0
    drop = radius_m * np.sqrt(max(0.0, 1.0 - a_z**2))
    return float(min(start[2], end[2]) - drop)


def compute_cylinder_penetration(
    client, body_id: int, start: np.ndarray, end: np.ndarray, radius_m: float
) -> float:
    """Deepest penetration (metres, >= 0) of a solid cylinder into a body.

    A temporary static cylinder spanning ``start`` to ``end`` is created in ``client``, queried
    with ``getClosestPoints`` and removed. A cylinder moving along its own axis sweeps exactly a
    longer cylinder, so one query covers a whole straight approach.

    Returns
    -------
    float
        0.0 when the cylinder does not touch the body.
    """
    import pybullet

    start, end = np.asarray(start, float), np.asarray(end, float)
    axis = end - start
    length = float(np.linalg.norm(axis))
    if length <= 0:
        return 0.0
    R = compute_frames(axis[None] / length)[0]
    shape = client.createCollisionShape(pybullet.GEOM_CYLINDER, radius=radius_m, height=length)
    body = client.createMultiBody(
        0,
        shape,
        basePosition=((start + end) / 2).tolist(),
        baseOrientation=Rotation.from_matrix(R).as_quat().tolist(),
    )
    # The probe never takes part in the dynamics (it is deleted before the next step).
    client.setCollisionFilterGroupMask(body, -1, 0, 0)
    try:
        points = client.getClosestPoints(body, body_id, distance=0.0)
    finally:
        client.removeBody(body)
    if not points:
        return 0.0
    return float(max(0.0, -min(pt[8] for pt in points)))
