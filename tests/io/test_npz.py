"""Round trip and corruption handling of the .npz sample files."""

import json

import numpy as np
import pytest

from stresscorr import Contacts, Sample
from stresscorr.io.npz import SampleFileError, load_sample, save_sample, verify_sample


def _sample(with_contacts: bool = True) -> Sample:
    rng = np.random.default_rng(7)
    n = 12
    contacts = None
    if with_contacts:
        contacts = Contacts(
            np.array([0, 1, 2, 5]), np.array([1, 2, -1, 7]), rng.normal(size=(4, 2)),
            rng.normal(size=(4, 2)), rng.normal(size=(4, 2)),
        )
    return Sample(
        rng.uniform(0, 3, size=(n, 2)), rng.normal(size=(n, 3)), (3.0, 3.5),
        areas=rng.uniform(0.5, 1.0, n), radii=rng.uniform(0.4, 0.6, n), contacts=contacts,
        origin=(0.0, 0.0), metadata={"seed": np.int64(3), "config": {"T": 0.001, "nested": [1, 2]},
                                     "pressure": np.float64(1.5)},
    )


def test_round_trip_is_exact(tmp_path):
    s = _sample()
    path = save_sample(s, tmp_path / "a" / "s.npz")
    t = load_sample(path)
    for name in ("positions", "stress", "areas", "radii"):
        np.testing.assert_array_equal(getattr(t, name), getattr(s, name))
    for name in ("i", "j", "force", "branch_i", "branch_j"):
        np.testing.assert_array_equal(getattr(t.contacts, name), getattr(s.contacts, name))
    assert t.box == s.box and t.origin == s.origin and t.periodic is True
    assert t.metadata == {"seed": 3, "config": {"T": 0.001, "nested": [1, 2]}, "pressure": 1.5}
    assert verify_sample(path)
    assert list(tmp_path.joinpath("a").iterdir()) == [path]  # no temporary file left behind


def test_round_trip_without_contacts_or_radii(tmp_path):
    s = Sample(np.zeros((1, 2)), np.ones((1, 3)), (1.0, 2.0), periodic=False, origin=(0.0, 0.0))
    t = load_sample(save_sample(s, tmp_path / "s.npz"))
    assert t.contacts is None and t.radii is None and t.periodic is False
    np.testing.assert_array_equal(t.areas, [2.0])


def test_truncated_file_names_the_path(tmp_path):
    path = save_sample(_sample(), tmp_path / "s.npz")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    assert not verify_sample(path)
    with pytest.raises(SampleFileError, match=r"s\.npz: not a readable \.npz file"):
        load_sample(path)


def test_flipped_byte_is_detected(tmp_path):
    s = _sample(with_contacts=False)
    path = save_sample(s, tmp_path / "s.npz")
    data = bytearray(path.read_bytes())
    k = bytes(data).find(s.stress.tobytes()[:16])
    assert k > 0
    data[k] ^= 0x01
    path.write_bytes(bytes(data))
    assert not verify_sample(path)
    with pytest.raises(SampleFileError, match=r"s\.npz: .*(CRC|checksum)"):
        load_sample(path)


def test_changed_array_with_old_header_fails_the_checksum(tmp_path):
    path = save_sample(_sample(with_contacts=False), tmp_path / "s.npz")
    with np.load(path) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["stress"] = arrays["stress"].copy()
    arrays["stress"][3, 1] += 1e-12  # a valid zip, but not what was saved
    np.savez(path, **arrays)
    with pytest.raises(SampleFileError, match=r"s\.npz: checksum mismatch"):
        load_sample(path)


def test_missing_and_foreign_files(tmp_path):
    with pytest.raises(SampleFileError, match=r"nope\.npz: no such file"):
        load_sample(tmp_path / "nope.npz")
    np.savez(tmp_path / "other.npz", x=np.arange(3))
    with pytest.raises(SampleFileError, match=r"other\.npz: no 'header' entry"):
        load_sample(tmp_path / "other.npz")
    np.savez(tmp_path / "v2.npz", header=np.array(json.dumps({"format": "stresscorr-sample", "version": 3})))
    with pytest.raises(SampleFileError, match=r"unsupported version 3"):
        load_sample(tmp_path / "v2.npz")


def test_bad_arguments():
    with pytest.raises(TypeError, match=r"sample must be a stresscorr.Sample \(got dict\)"):
        save_sample({}, "x.npz")
    s = Sample(np.zeros((1, 2)), np.ones((1, 3)), (1.0, 1.0), metadata={"f": object()})
    with pytest.raises(TypeError, match=r"metadata cannot be saved as JSON"):
        save_sample(s, "x.npz")
