"""A contact sheet: every object of a set drawn in its most probable resting pose (PNG)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

CLASS_COLOURS = {
    "basic": (0.35, 0.55, 0.85),
    "typical": (0.35, 0.7, 0.4),
    "adversarial": (0.85, 0.45, 0.3),
}


def save_contact_sheet(
    objects, classes, path: str | Path, columns: int = 8, title: str | None = None
) -> None:
    """Draw every object in its most probable resting pose as a shaded thumbnail grid.

    Parameters
    ----------
    objects : dict of str to ObjectModel
    classes : dict of str to str
        Class of each object (sets the colour).
    path : str or Path
        PNG to write.
    columns : int
        Thumbnails per row.
    title : str, optional
        Heading; by default it names the bundled objects.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    names = list(objects)
    rows = int(np.ceil(len(names) / columns))
    fig = plt.figure(figsize=(2.2 * columns, 2.4 * rows), dpi=90)
    light = np.array([0.4, -0.5, 0.77])
    light /= np.linalg.norm(light)
    elev, azim = np.radians(30.0), np.radians(-60.0)
    eye = np.array([np.cos(elev) * np.cos(azim), np.cos(elev) * np.sin(azim), np.sin(elev)])
    for i, name in enumerate(names):
        obj = objects[name]
        T = obj.stable_poses[0]
        v = obj.vertices @ T[:3, :3].T + T[:3, 3]
        tris = v[obj.faces]
        normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-18)
        front = normals @ eye > 0  # back faces only confuse matplotlib's depth sort
        tris, normals = tris[front], normals[front]
        shade = 0.35 + 0.65 * np.clip(normals @ light, 0.0, 1.0)
        colour = np.asarray(CLASS_COLOURS.get(classes[name], (0.6, 0.6, 0.6)))
        ax = fig.add_subplot(rows, columns, i + 1, projection="3d")
        ax.add_collection3d(
            Poly3DCollection(
                tris,
                facecolors=shade[:, None] * colour,
                edgecolors=shade[:, None] * colour,  # hides the seams between faces
                linewidths=0.3,
            )
        )
        centre = (v.min(axis=0) + v.max(axis=0)) / 2
        half = (v.max(axis=0) - v.min(axis=0)).max() / 2
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_zlim(centre[2] - half, centre[2] + half)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=np.degrees(elev), azim=np.degrees(azim))
        ax.set_axis_off()
        ext = np.round(1000 * obj.extents).astype(int)
        ax.set_title(
            f"{name}\n{ext[0]}x{ext[1]}x{ext[2]} mm, {1000 * obj.mass_kg:.0f} g",
            fontsize=8,
            color=colour * 0.7,
        )
    fig.suptitle(
        (title or "suctionkit bundled objects")
        + ": basic (blue), typical (green), adversarial (orange)",
        fontsize=12,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.98))
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
