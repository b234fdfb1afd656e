"""The fuzz pass of tests/test_fuzz_readers.py over the 3D text formats: a 3D triclinic
LAMMPS dump with a 3D contact dump, and an extended XYZ file (ASE). Mutated files either
read or raise DataFormatError naming one of the files."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stresscorr.io.readers import open_frames
from test_fuzz_readers import MUTATION, N_EXAMPLES, check_reader, mutate


def _lammps_3d() -> dict[str, list[str]]:
    head = ["ITEM: BOX BOUNDS xy xz yz pp pp pp", "0 4.8 0.5", "-0.2 3 0.3", "0 2 -0.2"]
    atoms, local = [], []
    for t in (0, 100):
        atoms += ["ITEM: TIMESTEP", str(t), "ITEM: NUMBER OF ATOMS", "3", *head,
                  "ITEM: ATOMS id type x y z radius c_vor[1] c_s[1] c_s[2] c_s[3] c_s[4] c_s[5] c_s[6]"]
        atoms += ["2 1 1.0 1.5 0.5 0.5 8 -1 -2 -3 0.4 0.5 0.6", "1 1 0.5 0.5 1.5 0.5 8 -4 -5 -6 0.1 0.2 0.3",
                  "3 1 3.0 2.0 1.0 0.5 8 1 2 3 4 5 6"]
        local += ["ITEM: TIMESTEP", str(t), "ITEM: NUMBER OF ENTRIES", "2", *head,
                  "ITEM: ENTRIES c_pa[1] c_pa[2] c_pf[1] c_pf[2] c_pf[3]", "1 2 1.0 0.1 0.2", "2 3 -0.5 0 0.3"]
    return {"dump.atoms": atoms, "dump.local": local}


def _extxyz() -> dict[str, list[str]]:
    lines = []
    for step in (1, 2):
        lines += ["3", f'Lattice="4.0 0.0 0.0 0.5 3.0 0.0 0.3 -0.2 2.0" Properties=species:S:1:pos:R:3:stress:R:6 '
                       f'step={step} pbc="T T T"',
                  "Ar 0.5 0.5 0.5 -1 -2 -3 0.1 0.2 0.3", "Ar 1.5 1.0 1.0 1 2 3 4 5 6", "Ar 3.0 2.5 1.5 0 0 0 0 0 0"]
    return {"frames.xyz": lines}


CASES = {"lammps-3d": ("lammps-dump", _lammps_3d, {"volume": "c_vor[1]"}), "extxyz": ("extxyz", _extxyz, {})}


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz3d")


def _skip_missing(fmt):
    if fmt == "extxyz":
        pytest.importorskip("ase")


@pytest.mark.parametrize("case", sorted(CASES))
def test_valid_files_read(case, workdir):
    fmt, build, options = CASES[case]
    _skip_missing(fmt)
    paths = []
    for name, lines in build().items():
        path = workdir / f"valid-{case}-{name}"
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        paths.append(path)
    samples = list(open_frames(paths, format=fmt, **options))
    assert len(samples) == 2 and all(s.dim == 3 for s in samples)


@pytest.mark.parametrize("case", sorted(CASES))
@settings(max_examples=N_EXAMPLES, deadline=None)
@given(which=st.integers(0, 1), ops=st.lists(MUTATION, min_size=1, max_size=4))
def test_mutated_files_read_or_raise_data_format_error(case, workdir, which, ops):
    fmt, build, options = CASES[case]
    _skip_missing(fmt)
    files = build()
    target = list(files)[which % len(files)]
    paths = []
    for name, lines in files.items():
        path = workdir / f"{case}-{name}"
        path.write_text(mutate(lines, ops) if name == target else "\n".join(lines) + "\n", encoding="utf-8")
        paths.append(path)
    check_reader(fmt, paths, options)
