"""HDF5 result trees: round trip, atomic write, clear errors."""

import numpy as np
import pytest

from stresscorr.results import read_tree, write_tree


def test_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    tree = {
        "maps": {"mean": rng.normal(size=(8, 8, 3, 3)), "stderr": rng.random((8, 8, 3, 3))},
        "profiles": {"theta": np.linspace(0, 1, 5), "xxxx": {"mean": np.arange(5.0)}},
        "label": "triangular",
        "flag": True,
        "count": 3,
    }
    path = write_tree(tmp_path / "r.h5", tree, attrs={"config": {"run": {"seed": 1}}, "seeds": [1, 2]})
    back = read_tree(path)
    np.testing.assert_array_equal(back["maps"]["mean"], tree["maps"]["mean"])
    np.testing.assert_array_equal(back["profiles"]["xxxx"]["mean"], np.arange(5.0))
    assert back["label"] == "triangular" and back["flag"] is True and back["count"] == 3
    assert back["config"] == {"run": {"seed": 1}} and back["seeds"] == [1, 2]
    assert not list(tmp_path.glob("*.tmp"))


def test_failed_write_leaves_previous_file(tmp_path):
    path = write_tree(tmp_path / "r.h5", {"a": np.ones(3)})
    with pytest.raises(ValueError, match="without '/'"):
        write_tree(path, {"bad/key": np.zeros(2)})
    np.testing.assert_array_equal(read_tree(path)["a"], np.ones(3))
    assert not list(tmp_path.glob(".*tmp"))


def test_missing_and_corrupt_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such result file"):
        read_tree(tmp_path / "nope.h5")
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"not hdf5 at all")
    with pytest.raises(ValueError, match="bad.h5: not a readable HDF5 result file"):
        read_tree(bad)
