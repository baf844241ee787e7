"""The tensor-dataset layout of the Dex-Net authors: write it, read it, stream it.

A dataset is a folder::

    config.json                         fields, datapoints_per_file, generation settings
    tensors/<field>_<NNNNN>.npz         one array per field and file, key ``arr_0``
    splits/<name>/train_indices.npz     global datapoint indices (key ``arr_0``)
    splits/<name>/val_indices.npz
    README.md                           the dataset card (written by the generator)

This is the layout of the authors' ``autolab_core.TensorDataset`` that gqcnn trains on, so a
folder written by their pipeline opens here by its field names, and ours opens there. Files are
read one at a time: memory does not grow with the size of the dataset.

``.npz`` files are written with fixed zip timestamps, so the same arrays give the same bytes.

Example
-------
>>> import numpy as np, tempfile
>>> from suctionkit.dataset import open_dataset, write_dataset
>>> root = tempfile.mkdtemp()
>>> write_dataset(root, {"x": np.arange(10.0)}, datapoints_per_file=4)
>>> ds = open_dataset(root)
>>> ds.num_datapoints, ds.num_files, ds.datapoints_per_file
(10, 3, [4, 4, 2])
>>> float(ds.load("x", 2)[1])
9.0
"""

from __future__ import annotations

import io
import json
import logging
import os
import re
import zipfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from suctionkit.errors import SuctionKitError

log = logging.getLogger(__name__)

CONFIG_NAME = "config.json"
CARD_NAME = "README.md"
TENSORS_DIR = "tensors"
SPLITS_DIR = "splits"
NPZ_KEY = "arr_0"
ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)
"""Timestamp written into every npz member, so equal arrays give equal files."""
TENSOR_FILE = re.compile(r"^(?P<field>.+)_(?P<index>\d{5,})\.npz$")
DEFAULT_DATAPOINTS_PER_FILE = 1000

HAND_POSE_COLUMNS = (
    "grasp_row_px",
    "grasp_col_px",
    "gripper_depth_m",
    "image_angle_rad",
    "approach_angle_rad",
    "approach_image_du",
    "approach_image_dv",
)
"""Meaning of the 7 columns of ``hand_poses``.

Columns 2 and 4 are what gqcnn reads as the suction pose input (its ``read_pose_data`` for
``GripperMode.SUCTION`` takes ``pose_arr[:, 2]`` and ``pose_arr[:, 4]``, and its trainer
symmetrises by negating column 4). Columns 0-1 are the grasp pixel, column 3 the in-plane angle
by which the thumbnail was rotated. Column 4 is signed relative to the stored thumbnail: positive
when the approach's image projection points down its rows, so flipping a thumbnail upside down
(or rotating it by 180 degrees) negates it, and a left-right flip leaves it. Columns 5-6 are the
unit image direction of the approach at the grasp pixel, before rotation.
"""


class DatasetError(SuctionKitError, ValueError):
    """A dataset folder that cannot be read or written (missing files, mismatched config)."""


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------


def to_npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """An uncompressed ``.npz`` of ``arrays`` with fixed timestamps (deterministic bytes)."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
        for key, value in arrays.items():
            info = zipfile.ZipInfo(f"{key}.npy", date_time=ZIP_EPOCH)
            info.external_attr = 0o644 << 16
            member = io.BytesIO()
            np.lib.format.write_array(member, np.ascontiguousarray(value), allow_pickle=False)
            zf.writestr(info, member.getvalue())
    return buffer.getvalue()


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file, fsync, then rename.

    A reader sees either the old file or the whole new one, never a part. On failure (a full
    disk, say) the temporary file is removed and the error names the folder.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise DatasetError(
            f"could not write {path.name} in {path.parent}: {exc.strerror or exc} "
            "(is the disk full or the folder read-only?); files already written are intact"
        ) from exc


def save_npz(path: str | Path, arrays: dict[str, np.ndarray]) -> None:
    """Atomically write a deterministic ``.npz``."""
    write_bytes_atomic(path, to_npz_bytes(arrays))


def save_json(path: str | Path, data: dict) -> None:
    """Atomically write ``data`` as indented JSON."""
    write_bytes_atomic(path, (json.dumps(data, indent=2, sort_keys=True) + "\n").encode())


def tensor_path(root: str | Path, field: str, index: int) -> Path:
    return Path(root) / TENSORS_DIR / f"{field}_{index:05d}.npz"


def describe_field(array: np.ndarray) -> dict:
    """The authors' per-field config entry: dtype and per-datapoint shape."""
    array = np.asarray(array)
    entry = {"dtype": array.dtype.name}
    shape = array.shape[1:]
    for key, size in zip(("height", "width", "channels"), shape):
        entry[key] = int(size)
    if len(shape) > 3:
        entry["shape"] = [int(s) for s in shape]
    return entry


def write_dataset(
    out_dir: str | Path,
    arrays: dict[str, np.ndarray],
    config: dict | None = None,
    datapoints_per_file: int = DEFAULT_DATAPOINTS_PER_FILE,
    splits: dict[str, tuple[np.ndarray, np.ndarray]] | None = None,
) -> None:
    """Write in-memory arrays as a tensor dataset (tests, conversions, small datasets).

    Parameters
    ----------
    out_dir : path
        Created if missing.
    arrays : dict of str -> (N, ...) array
        Every field has the same first dimension.
    config : dict, optional
        Extra entries for ``config.json`` (``fields`` and ``datapoints_per_file`` are filled in).
    datapoints_per_file : int
    splits : dict of name -> (train_indices, val_indices), optional
    """
    sizes = {name: len(a) for name, a in arrays.items()}
    if len(set(sizes.values())) > 1:
        raise DatasetError(f"write_dataset: fields have different lengths {sizes}")
    if int(datapoints_per_file) != datapoints_per_file or datapoints_per_file < 1:
        raise DatasetError(f"datapoints_per_file={datapoints_per_file!r} must be >= 1")
    n = next(iter(sizes.values()), 0)
    root = Path(out_dir)
    (root / TENSORS_DIR).mkdir(parents=True, exist_ok=True)
    for k, start in enumerate(range(0, n, datapoints_per_file)):
        for name, a in arrays.items():
            save_npz(tensor_path(root, name, k), {NPZ_KEY: a[start : start + datapoints_per_file]})
    for name, (train, val) in (splits or {}).items():
        save_split(root, name, train, val)
    entry = dict(config or {})
    entry["fields"] = {name: describe_field(a) for name, a in arrays.items()}
    entry["datapoints_per_file"] = int(datapoints_per_file)
    entry["num_datapoints"] = int(n)
    save_json(root / CONFIG_NAME, entry)


def save_split(root: str | Path, name: str, train, val) -> None:
    """Write ``splits/<name>/{train,val}_indices.npz``."""
    folder = Path(root) / SPLITS_DIR / name
    folder.mkdir(parents=True, exist_ok=True)
    save_npz(folder / "train_indices.npz", {NPZ_KEY: np.asarray(train, dtype=np.int64)})
    save_npz(folder / "val_indices.npz", {NPZ_KEY: np.asarray(val, dtype=np.int64)})


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------


def _npz_length(path: Path) -> int:
    """First dimension of the array in an npz, read from its header only."""
    with zipfile.ZipFile(path) as zf:
        name = f"{NPZ_KEY}.npy" if f"{NPZ_KEY}.npy" in zf.namelist() else zf.namelist()[0]
        with zf.open(name) as fh:
            version = np.lib.format.read_magic(fh)
            if version == (1, 0):
                shape, _, _ = np.lib.format.read_array_header_1_0(fh)
            else:
                shape, _, _ = np.lib.format.read_array_header_2_0(fh)
    return int(shape[0]) if shape else 1


def _load_npz(path: Path) -> np.ndarray:
    with np.load(path, allow_pickle=False) as data:
        key = NPZ_KEY if NPZ_KEY in data.files else data.files[0]
        return data[key]


@dataclass
class TensorDataset:
    """A tensor dataset on disk, read file by file.

    Attributes
    ----------
    root : Path
    config : dict
        ``config.json`` (empty if the folder has none).
    fields : list of str
        Field names present in ``tensors/`` (every file index has each of them).
    """

    root: Path
    config: dict
    fields: list[str]
    _file_indices: list[int]

    @property
    def num_files(self) -> int:
        return len(self._file_indices)

    @property
    def card_path(self) -> Path | None:
        path = self.root / CARD_NAME
        return path if path.exists() else None

    @cached_property
    def datapoints_per_file(self) -> list[int]:
        """Number of datapoints in each file, read from the npz headers of one field."""
        sizes = self.config.get("file_sizes")
        if isinstance(sizes, list) and len(sizes) == self.num_files:
            return [int(s) for s in sizes]
        field = self.fields[0]
        return [_npz_length(self._path(field, k)) for k in range(self.num_files)]

    @cached_property
    def file_offsets(self) -> np.ndarray:
        """``(num_files + 1,)`` global index of each file's first datapoint, then the total."""
        return np.concatenate([[0], np.cumsum(self.datapoints_per_file)]).astype(np.int64)

    @property
    def num_datapoints(self) -> int:
        return int(self.file_offsets[-1])

    def __len__(self) -> int:
        return self.num_datapoints

    def _path(self, field: str, file_index: int) -> Path:
        return tensor_path(self.root, field, self._file_indices[file_index])

    def load(self, field: str, file_index: int) -> np.ndarray:
        """The array of one field in one file (file indices count from 0 in file order)."""
        if field not in self.fields:
            raise DatasetError(f"{self.root}: no field {field!r}; fields: {self.fields}")
        if not 0 <= file_index < self.num_files:
            raise DatasetError(f"{self.root}: file index {file_index} not in [0, {self.num_files})")
        return _load_npz(self._path(field, file_index))

    def iter_files(
        self, fields: Sequence[str] | None = None, file_indices: Sequence[int] | None = None
    ) -> Iterator[tuple[int, dict[str, np.ndarray]]]:
        """Yield ``(file_index, {field: array})`` one file at a time."""
        fields = list(fields or self.fields)
        for k in range(self.num_files) if file_indices is None else file_indices:
            yield int(k), {f: self.load(f, int(k)) for f in fields}

    def load_field(self, field: str) -> np.ndarray:
        """A whole field in memory (for small fields: labels, poses)."""
        parts = [self.load(field, k) for k in range(self.num_files)]
        return np.concatenate(parts) if parts else np.zeros(0)

    def locate(self, indices) -> tuple[np.ndarray, np.ndarray]:
        """File index and index within the file of global datapoint indices."""
        indices = np.asarray(indices, dtype=np.int64)
        if indices.size and (indices.min() < 0 or indices.max() >= self.num_datapoints):
            raise DatasetError(
                f"{self.root}: datapoint indices must be in [0, {self.num_datapoints})"
            )
        files = np.searchsorted(self.file_offsets, indices, side="right") - 1
        return files, indices - self.file_offsets[files]

    @property
    def split_names(self) -> list[str]:
        folder = self.root / SPLITS_DIR
        return sorted(p.name for p in folder.iterdir() if p.is_dir()) if folder.exists() else []

    def split(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """``(train_indices, val_indices)`` of a named split (``image_wise``, ``object_wise``)."""
        folder = self.root / SPLITS_DIR / name
        if not folder.exists():
            raise DatasetError(
                f"{self.root}: no split {name!r}; splits: {self.split_names or 'none'}"
            )
        return (
            _load_npz(folder / "train_indices.npz").astype(np.int64),
            _load_npz(folder / "val_indices.npz").astype(np.int64),
        )

    def iter_batches(
        self,
        indices=None,
        fields: Sequence[str] | None = None,
        batch_size: int = 64,
        shuffle: bool = False,
        seed: int | None = None,
        files_in_buffer: int = 4,
        drop_last: bool = False,
    ) -> Iterator[dict[str, np.ndarray]]:
        """Batches of the selected datapoints, streamed file by file.

        With ``shuffle``, files come in a random order and datapoints are shuffled within a
        buffer of ``files_in_buffer`` files, so memory stays at a few files however large the
        dataset is. Deterministic under ``seed``.
        """
        fields = list(fields or self.fields)
        rng = np.random.default_rng(seed)
        if indices is None:
            indices = np.arange(self.num_datapoints)
        files, local = self.locate(indices)
        order = np.unique(files)
        if shuffle:
            order = rng.permutation(order)
        by_file = {int(f): local[files == f] for f in order}
        pending: dict[str, list[np.ndarray]] = {f: [] for f in fields}
        held = 0

        def drain(final: bool):
            nonlocal held
            if held == 0:
                return
            merged = {f: np.concatenate(pending[f]) for f in fields}
            perm = rng.permutation(held) if shuffle else np.arange(held)
            stop = held if final else held - held % batch_size
            for start in range(0, stop, batch_size):
                take = perm[start : start + batch_size]
                if len(take) < batch_size and drop_last:
                    break
                yield {f: merged[f][take] for f in fields}
            rest = perm[stop:]
            for f in fields:
                pending[f] = [merged[f][rest]] if len(rest) else []
            held = len(rest)

        for count, f in enumerate(order, start=1):
            keep = by_file[int(f)]
            data = {name: self.load(name, int(f)) for name in fields}
            for name in fields:
                pending[name].append(data[name][keep])
            held += len(keep)
            if count % files_in_buffer == 0:
                yield from drain(final=False)
        yield from drain(final=True)

    def to_torch(self, indices=None, fields=None, batch_size: int = 64, shuffle=False, seed=None):
        """A torch ``IterableDataset`` of batches (use ``DataLoader(ds, batch_size=None)``)."""
        from suctionkit.errors import require

        torch = require("torch", "learn")
        dataset = self

        class _Batches(torch.utils.data.IterableDataset):
            def __init__(self):
                super().__init__()
                self.epoch = 0

            def __iter__(self):
                epoch_seed = None if seed is None else [seed, self.epoch]
                self.epoch += 1
                for batch in dataset.iter_batches(indices, fields, batch_size, shuffle, epoch_seed):
                    yield {k: torch.from_numpy(np.ascontiguousarray(v)) for k, v in batch.items()}

        return _Batches()


def open_dataset(path: str | Path) -> TensorDataset:
    """Open a tensor dataset folder (ours or one written by the authors' pipeline).

    Raises
    ------
    DatasetError
        The folder or its ``tensors/`` is missing, or a field lacks some file.
    """
    root = Path(path)
    if not root.is_dir():
        raise DatasetError(f"dataset folder {root} does not exist")
    tensors = root / TENSORS_DIR
    if not tensors.is_dir():
        raise DatasetError(
            f"{root} is not a tensor dataset: it has no {TENSORS_DIR}/ folder "
            f"(expected {TENSORS_DIR}/<field>_<NNNNN>.npz files)"
        )
    config = {}
    if (root / CONFIG_NAME).exists():
        try:
            config = json.loads((root / CONFIG_NAME).read_text())
        except json.JSONDecodeError as exc:
            raise DatasetError(f"{root / CONFIG_NAME} is not valid JSON: {exc}") from exc
    found: dict[str, set[int]] = {}
    for entry in os.scandir(tensors):
        match = TENSOR_FILE.match(entry.name)
        if match:
            found.setdefault(match["field"], set()).add(int(match["index"]))
    if not found:
        raise DatasetError(f"{tensors} holds no <field>_<NNNNN>.npz files")
    indices = sorted(set.union(*found.values()))
    incomplete = {f: sorted(set(indices) - s)[:5] for f, s in found.items() if s != set(indices)}
    if incomplete:
        raise DatasetError(
            f"{root}: fields missing some files (first missing indices): {incomplete}"
        )
    fields = sorted(found)
    declared = list(config.get("fields", {}))
    if declared:
        fields = [f for f in declared if f in found] + [f for f in fields if f not in declared]
    return TensorDataset(root=root, config=config, fields=fields, _file_indices=indices)
