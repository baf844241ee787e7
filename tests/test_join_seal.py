"""scripts/join_seal.py: one dataset's labels where both datasets' cups seal."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from script_helpers import load_script

from suctionkit.dataset import open_dataset, write_dataset
from suctionkit.learn.training import compute_soft_targets


def _dataset(root, seal, quality, obj=None):
    n = len(seal)
    arrays = {
        "obj_labels": np.asarray(obj if obj is not None else np.arange(n) // 2, dtype=np.int32),
        "pose_labels": np.zeros(n, dtype=np.int32),
        "image_labels": np.arange(n, dtype=np.int32),
        "grasp_labels": np.arange(n, dtype=np.int32),
        "hand_poses": np.tile(np.arange(7, dtype=np.float32), (n, 1)),
        "depth_ims_tf_table": np.random.default_rng(n).random((n, 4, 4, 1), dtype=np.float32),
        "seal": np.asarray(seal, dtype=np.uint8),
        "robust_suction_wrench_resistance": np.asarray(quality, dtype=np.float32),
    }
    split = (np.arange(0, n - 2), np.arange(n - 2, n))
    write_dataset(root, arrays, datapoints_per_file=3, splits={"object_wise": split})
    return arrays


def test_the_joined_seal_is_the_and_of_both_and_every_other_field_is_the_base(tmp_path):
    js = load_script("join_seal")
    base = _dataset(tmp_path / "mass", [1, 1, 0, 1, 0, 1, 1], [0.9, 0.1, 0.0, 0.5, 0.0, 1.0, 0.3])
    _dataset(tmp_path / "labels", [1, 0, 1, 1, 0, 0, 1], [0.2, 0.0, 0.8, 0.9, 0.0, 0.0, 0.7])
    out = tmp_path / "joined"
    assert js.main([str(tmp_path / "mass"), str(tmp_path / "labels"), str(out)]) == 0

    joined = open_dataset(out)
    assert joined.num_datapoints == 7 and joined.datapoints_per_file == [3, 3, 1]
    np.testing.assert_array_equal(joined.load_field("seal"), [1, 0, 0, 1, 0, 0, 1])
    for field in ("robust_suction_wrench_resistance", "depth_ims_tf_table", "hand_poses"):
        np.testing.assert_array_equal(joined.load_field(field), base[field])
    # Tensors other than the seal are the base's own files, linked, not copied or rewritten.
    src = tmp_path / "mass" / "tensors" / "depth_ims_tf_table_00001.npz"
    assert os.path.samefile(src, out / "tensors" / "depth_ims_tf_table_00001.npz")
    assert not os.path.samefile(tmp_path / "mass" / "tensors" / "seal_00000.npz",
                                out / "tensors" / "seal_00000.npz")
    np.testing.assert_array_equal(joined.split("object_wise")[1], [5, 6])
    # The training target follows the joined seal: the base's quality, zero where either fails.
    target = compute_soft_targets(joined.load_field("robust_suction_wrench_resistance"),
                                  joined.load_field("seal"))
    np.testing.assert_allclose(target, [0.9, 0, 0, 0.5, 0, 0, 0.3], rtol=1e-6)

    record = json.loads((out / "config.json").read_text())["seal_join"]
    assert record["base_seal_fraction"] == pytest.approx(5 / 7)
    assert record["source_seal_fraction"] == pytest.approx(4 / 7)
    assert record["joined_seal_fraction"] == pytest.approx(3 / 7)
    assert record["positive_fraction_at_0.2"] == pytest.approx(3 / 7)
    # The base is untouched.
    np.testing.assert_array_equal(open_dataset(tmp_path / "mass").load_field("seal"), base["seal"])


def test_datasets_of_different_datapoints_or_an_existing_out_are_refused_before_writing(tmp_path):
    js = load_script("join_seal")
    _dataset(tmp_path / "a", [1, 1, 0, 1], [0.9, 0.1, 0.0, 0.5])
    _dataset(tmp_path / "b", [1, 1, 0, 1], [0.9, 0.1, 0.0, 0.5], obj=[0, 0, 1, 2])
    with pytest.raises(SystemExit, match=r"obj_labels_00001\.npz differs"):
        js.main([str(tmp_path / "a"), str(tmp_path / "b"), str(tmp_path / "out")])
    assert not (tmp_path / "out").exists() and not (tmp_path / ".out.partial").exists()

    _dataset(tmp_path / "c", [1, 1, 0, 1, 1], [0.9, 0.1, 0.0, 0.5, 0.2])
    with pytest.raises(SystemExit, match="not the same datapoints"):
        js.main([str(tmp_path / "a"), str(tmp_path / "c"), str(tmp_path / "out")])

    (tmp_path / "out").mkdir()
    with pytest.raises(SystemExit, match="already exists"):
        js.main([str(tmp_path / "a"), str(tmp_path / "a"), str(tmp_path / "out")])
