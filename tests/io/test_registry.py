"""Readers register themselves by format name; options a format does not take are refused."""

import numpy as np
import pytest

from stresscorr import Sample
from stresscorr.io import FORMATS, NpzReader, SampleFileError, load_frames, open_frames, save_sample
from stresscorr.io.base import FrameReader


def test_builtin_formats_are_registered_in_order():
    assert list(FORMATS)[:6] == ["pegs", "generic", "lammps-dump", "npz", "gsd", "extxyz"]
    assert FORMATS["npz"] is NpzReader


def test_a_new_format_is_one_class(tmp_path):
    class OneParticle(FrameReader):
        format_name = "test-one-particle"
        n_paths = (1, 1)
        path_usage = "any file"

        def __init__(self, path, *, stress=1.0):
            self.files = [str(path)]
            self.value = stress

        @property
        def frames(self):
            return (0,)

        def _build(self, index):
            return Sample([[0.5, 0.5]], [[self.value, 0.0, 0.0]], (1.0, 1.0))

    try:
        assert FORMATS["test-one-particle"] is OneParticle
        (frame,) = load_frames(tmp_path / "x", format="test-one-particle", stress=2.0)
        assert frame.stress[0, 0] == 2.0
        with pytest.raises(ValueError, match=r"^format 'test-one-particle' does not take the option 'px_to_m' \(its options are stress\)$"):
            open_frames(tmp_path / "x", format="test-one-particle", px_to_m=1.0)
    finally:
        FORMATS.pop("test-one-particle")


def test_registering_a_name_twice_is_refused():
    with pytest.raises(TypeError, match="format 'pegs' is registered twice"):
        class Again(FrameReader):  # noqa: F841
            format_name = "pegs"


@pytest.mark.parametrize("fmt, option", [("generic", "px_to_m"), ("lammps-dump", "px_to_m"), ("npz", "frames")])
def test_an_option_the_format_does_not_take_is_refused_before_reading(fmt, option, tmp_path):
    # The file does not exist: the option is refused first, without touching it.
    with pytest.raises(ValueError, match=rf"^format '{fmt}' does not take the option '{option}' \("):
        open_frames(tmp_path / "missing", format=fmt, **{option: 1.0})


def test_npz_frames_are_sample_files(tmp_path):
    rng = np.random.default_rng(0)
    paths = []
    for k in range(3):
        s = Sample(rng.random((5, 2)), rng.normal(size=(5, 3)), (1.0, 1.0), metadata={"k": k})
        paths.append(save_sample(s, tmp_path / f"sample_{k:04d}.npz"))
    frames = load_frames(paths, format="npz")
    assert [f.metadata["k"] for f in frames] == [0, 1, 2]
    with pytest.raises(SampleFileError, match="nope.npz: no such file"):
        open_frames([paths[0], tmp_path / "nope.npz"], format="npz")
    with pytest.raises(ValueError, match=r"format 'npz' takes at least 1 file\(s\)"):
        open_frames([], format="npz")
