"""Fuzz pass over the text readers, 2D and 3D: mutated files either read or raise DataFormatError.

Each case writes a small valid data set in one text format (built here, in the style of
tests/io/): PeGS, generic and LAMMPS dumps of 2D discs, a 3D triclinic LAMMPS dump with a 3D
contact dump, and an extended XYZ file (ASE; skipped when it is missing). Then hypothesis
mutates one of its files: lines deleted, duplicated or swapped,
the file cut after a line or in the middle of one, a field replaced by garbage (text,
NaN, inf, huge or negative numbers), a line inserted, fields swapped between two lines
(ids swapped). The reader must then either give valid Samples or raise
:class:`~stresscorr.io.errors.DataFormatError` (or a subclass) whose message starts with
the path of one of its files; never IndexError, KeyError, a bare ValueError from
``Sample`` or numpy, or a warning (warnings are errors in this suite).

``STRESSCORR_FUZZ_EXAMPLES`` (or ``STRESSCORR_HYPOTHESIS_SCALE``, tests/conftest.py) raises the
number of examples for the deep search by hand. Each example has a time limit
(:data:`EXAMPLE_SECONDS`): a reader that hangs fails in seconds, naming the mutation, instead of
stalling the run (an atom count of 1e23 once made ASE skip lines for minutes). Every defect the
search found is pinned as an ``@example``.
"""

from __future__ import annotations

import math
import os
import signal
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from stresscorr import Sample
from stresscorr.io.errors import DataFormatError
from stresscorr.io.readers import open_frames

pytestmark = pytest.mark.fuzz

N_EXAMPLES = int(os.environ.get("STRESSCORR_FUZZ_EXAMPLES", "60")) * max(1, int(float(os.environ.get(
    "STRESSCORR_HYPOTHESIS_SCALE", "1"))))
#: Longest time one mutated data set may take to read (the valid ones take milliseconds).
EXAMPLE_SECONDS = 10


@contextmanager
def time_limit(seconds: int, what: str):
    """Fail (not hang) when the block runs longer than ``seconds`` (SIGALRM; the main thread)."""
    def expired(signum, frame):
        raise AssertionError(f"{what} took more than {seconds} s: a hang")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


# ---------------------------------------------------------------- valid data sets
def _pegs() -> dict[str, list[str]]:
    """An annulus (inner ring flagged -1, outer ring 1) of 12 discs, 2 frames, contacts listed once or twice."""
    pos, adj = ["# frame, id, x, y, r, edge"], []
    centre, rows = (100.0, 100.0), []
    for k in range(4):
        a = k * math.pi / 2
        rows.append((k + 1, 40.0, a, -1))
        rows.append((k + 5, 70.0, a, 1))
        rows.append((k + 9, 55.0, a + math.pi / 4, 0))
    for frame in (1, 2):
        for pid, rho, a, flag in rows:
            x, y = centre[0] + rho * math.cos(a), centre[1] + rho * math.sin(a)
            pos.append(f"{frame},{pid},{x:.6f},{y:.6f},10,{flag}")
        for id1, id2, ft, fn in [(1, 9, 0.1, 1.0), (9, 5, -0.2, 2.0), (2, 10, 0.0, 0.5), (10, 6, 0.3, 1.5), (3, 11, 0.0, 1.0)]:
            adj.append(f"{frame},{id1},{id2},{ft},{fn * frame}")
            adj.append(f"{frame},{id2},{id1},{ft},{fn * frame}")
    return {"particle_positions.txt": pos, "Adjacency_list.txt": adj}


_XY = {1: (0.0, 0.0), 2: (2.0, 0.0), 3: (0.0, 2.0), 4: (2.0, 2.0)}
_PAIRS = [(1, 2, 1.0, 0.1), (1, 3, 2.0, -0.2), (2, 4, 0.5, 0.0), (3, 4, 1.5, 0.05)]


def _generic_contacts() -> dict[str, list[str]]:
    """Radii, no stress columns (stress from contacts on the line of centres), a box."""
    part = ["# box = 4 4", "# origin = -1 -1", "frame,id,x,y,radius"]
    con = ["frame,id1,id2,fn,ft"]
    for frame in (10, 20):
        part += [f"{frame},{k},{x},{y},1.0" for k, (x, y) in _XY.items()]
        con += [f"{frame},{a},{b},{fn},{ft}" for a, b, fn, ft in _PAIRS]
    return {"particles.csv": part, "contacts.csv": con}


def _generic_stress() -> dict[str, list[str]]:
    """Stress and area columns, contacts with contact points and a wall contact, no box (bounding rectangle)."""
    part = ["# format = stresscorr-generic-1", "id,x,y,radius,area,sxx,syy,sxy"]
    part += [f"{k},{x},{y},1.0,3.5,{-k},{-2 * k},{0.1 * k}" for k, (x, y) in _XY.items()]
    con = ["id1,id2,cx,cy,fn,ft"]
    con += [f"{a},{b},{(_XY[a][0] + _XY[b][0]) / 2},{(_XY[a][1] + _XY[b][1]) / 2},{fn},{ft}" for a, b, fn, ft in _PAIRS]
    con.append("1,-1,-1.0,0.0,0.7,0.0")
    return {"particles.csv": part, "contacts.csv": con}


def _generic_periodic() -> dict[str, list[str]]:
    """A periodic box, contacts across the boundary, branch vectors given."""
    part = ["# periodic = true", "# box = 4 4", "frame,id,x,y,sxx,syy,sxy"]
    part += [f"0,{k},{x + 0.5},{y + 0.5},1,1,0" for k, (x, y) in _XY.items()]
    con = ["frame,id1,id2,bx,by,fn,ft", "0,1,2,1,0,1.0,0", "0,2,1,1,0,1.0,0", "0,3,1,0,-1,0.5,0.1"]
    return {"particles.csv": part, "contacts.csv": con}


def _dump_header(timestep: int, n: int, bounds: str, box, item: str, columns: str) -> list[str]:
    count = "NUMBER OF ATOMS" if item == "ATOMS" else "NUMBER OF ENTRIES"
    lines = ["ITEM: TIMESTEP", str(timestep), f"ITEM: {count}", str(n), f"ITEM: BOX BOUNDS {bounds}"]
    return lines + [f"{lo} {hi}" for lo, hi in box] + [f"ITEM: {item} {columns}"]


def _lammps_local() -> dict[str, list[str]]:
    """Bounded box, an atom dump with stress and a six-column dump local (normal + tangential)."""
    box = ((-1, 3), (-1, 3), (-0.5, 0.5))
    atoms, local = [], []
    for t in (0, 100):
        atoms += _dump_header(t, 4, "ff ff pp", box, "ATOMS", "id type x y radius c_s[1] c_s[2] c_s[3] c_s[4]")
        atoms += [f"{k} 1 {x} {y} 1.0 {-k} {-k} 0 {0.5 * k}" for k, (x, y) in sorted(_XY.items(), reverse=True)]
        local += _dump_header(t, 4, "ff ff pp", box, "ENTRIES", "c_pa[1] c_pa[2] c_pf[1] c_pf[2] c_pf[3] c_pf[4]")
        local += [f"{a} {b} {fn} 0 0 {ft}" for a, b, fn, ft in _PAIRS]
    return {"dump.atoms": atoms, "dump.local": local}


def _lammps_periodic() -> dict[str, list[str]]:
    """Periodic box, scaled coordinates, stress columns only (no contacts)."""
    box = ((0, 4), (0, 2), (-0.5, 0.5))
    atoms = _dump_header(5, 3, "pp pp pp", box, "ATOMS", "id xs ys c_p[1] c_p[2] c_p[4] c_vor[1]")
    atoms += ["3 0.9 0.5 1 2 3 2.5", "1 0.1 0.1 -1 -2 0 2.5", "2 0.5 0.99 0 0 1 3"]
    return {"dump.atoms": atoms}


def _lammps_triclinic() -> dict[str, list[str]]:
    """A triclinic periodic 3D cell, per-atom volumes, six stress columns, a 3D dump local of forces."""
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
    """Two frames of a triclinic cell with a per-atom stress (6 components)."""
    lines = []
    for step in (1, 2):
        lines += ["3", f'Lattice="4.0 0.0 0.0 0.5 3.0 0.0 0.3 -0.2 2.0" Properties=species:S:1:pos:R:3:stress:R:6 '
                       f'step={step} pbc="T T T"',
                  "Ar 0.5 0.5 0.5 -1 -2 -3 0.1 0.2 0.3", "Ar 1.5 1.0 1.0 1 2 3 4 5 6", "Ar 3.0 2.5 1.5 0 0 0 0 0 0"]
    return {"frames.xyz": lines}


#: name -> (format, the data set's files, reader options)
CASES = {
    "pegs": ("pegs", _pegs, {}),
    "generic-contacts": ("generic", _generic_contacts, {}),
    "generic-stress": ("generic", _generic_stress, {}),
    "generic-periodic": ("generic", _generic_periodic, {}),
    "lammps-local": ("lammps-dump", _lammps_local, {}),
    "lammps-periodic": ("lammps-dump", _lammps_periodic, {"area": "c_vor[1]"}),
    "lammps-triclinic": ("lammps-dump", _lammps_triclinic, {"volume": "c_vor[1]"}),
    "extxyz": ("extxyz", _extxyz, {}),
}
#: The 3D cases: two frames each, of dimension 3.
CASES_3D = ("lammps-triclinic", "extxyz")
#: The formats of an optional package: the module to skip on.
OPTIONAL = {"extxyz": "ase"}


def _skip_missing(fmt: str) -> None:
    if fmt in OPTIONAL:
        pytest.importorskip(OPTIONAL[fmt])


# ---------------------------------------------------------------- mutations
GARBAGE = st.sampled_from(
    ["", " ", "abc", "nan", "NaN", "inf", "-inf", "1e999", "-1", "0", "-0", "1.5", "999", "-999",
     "99999999999999999999999", "1e-320", "0x10", "1,2", "1 2", "\x00", "\u00e9", "ITEM: TIMESTEP",
     "ITEM: ATOMS id x y", "# box = 1", "# periodic = maybe", "frame,id,x,y", "1e308", "-1.7e308", "1e-300"]
) | st.text(st.characters(blacklist_categories=("Cs",)), max_size=8)

INDEX = st.integers(0, 10**6)
MUTATION = st.one_of(
    st.tuples(st.just("delete"), INDEX),
    st.tuples(st.just("duplicate"), INDEX),
    st.tuples(st.just("cut-after-line"), INDEX),
    st.tuples(st.just("cut-mid-line"), INDEX, INDEX),
    st.tuples(st.just("replace-field"), INDEX, INDEX, GARBAGE),
    st.tuples(st.just("insert-line"), INDEX, GARBAGE),
    st.tuples(st.just("swap-lines"), INDEX, INDEX),
    st.tuples(st.just("swap-fields"), INDEX, INDEX, INDEX),
)


def _split(line: str) -> tuple[list[str], str]:
    sep = "," if "," in line else " "
    return line.split(sep), sep


def mutate(lines: list[str], ops) -> str:
    """The file text after applying ``ops`` (indices taken modulo the current sizes)."""
    lines = list(lines)
    ends_mid_line = False
    for op, *args in ops:
        if not lines:
            lines = [""]
        k = args[0] % len(lines)
        if op == "delete":
            del lines[k]
        elif op == "duplicate":
            lines.insert(k, lines[k])
        elif op == "cut-after-line":
            lines = lines[: k + 1]
        elif op == "cut-mid-line":
            line = lines[k]
            lines = lines[:k] + [line[: args[1] % (len(line) + 1)]]
            ends_mid_line = True  # no trailing newline: the file ends mid-line
        elif op == "replace-field":
            fields, sep = _split(lines[k])
            fields[args[1] % len(fields)] = args[2]
            lines[k] = sep.join(fields)
        elif op == "insert-line":
            lines.insert(k, args[1])
        elif op == "swap-lines":
            m = args[1] % len(lines)
            lines[k], lines[m] = lines[m], lines[k]
        elif op == "swap-fields":
            m = args[1] % len(lines)
            a, sep_a = _split(lines[k])
            b, sep_b = _split(lines[m])
            f = args[2] % min(len(a), len(b))
            a[f], b[f] = b[f], a[f]
            lines[k], lines[m] = sep_a.join(a), sep_b.join(b)
    return "\n".join(lines) + ("" if ends_mid_line else "\n")


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


def check_reader(fmt: str, paths: list[Path], options: dict) -> None:
    """The reader contract under garbage: valid samples or a located DataFormatError."""
    names = [str(p) for p in paths]
    try:
        with time_limit(EXAMPLE_SECONDS, f"reading {names}"):
            reader = open_frames(paths, format=fmt, **options)
            samples = list(reader)
    except DataFormatError as err:
        assert err.path in names, f"error names {err.path!r}, not one of the files {names}"
        assert str(err).startswith(err.path), str(err)
        return
    assert len(samples) == len(reader.frames) >= 1
    for s in samples:
        assert isinstance(s, Sample)
        assert s.n_particles >= 1
        for arr in (s.positions, s.stress, s.areas):
            assert np.all(np.isfinite(arr))
        assert np.all(s.areas > 0)


@pytest.mark.parametrize("case", sorted(CASES))
def test_valid_files_read(case, workdir):
    fmt, build, options = CASES[case]
    _skip_missing(fmt)
    files = build()
    paths = []
    for name, lines in files.items():
        path = workdir / f"valid-{case}-{name}"
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        paths.append(path)
    samples = list(open_frames(paths, format=fmt, **options))
    assert samples and all(isinstance(s, Sample) for s in samples)
    if case in CASES_3D:
        assert len(samples) == 2 and all(s.dim == 3 for s in samples)


@pytest.mark.parametrize("case", sorted(CASES))
@settings(max_examples=N_EXAMPLES, deadline=None)
@given(which=st.integers(0, 1), ops=st.lists(MUTATION, min_size=1, max_size=4))
# Found by the search (CI, 2026-12-15): an extended XYZ atom count of 1e23 hung ASE's reader for
# minutes (it skipped the counted lines one by one past the end of the file).
@example(which=0, ops=[("replace-field", 0, 0, "99999999999999999999999")])
def test_mutated_files_read_or_raise_data_format_error(case, workdir, which, ops):
    fmt, build, options = CASES[case]
    _skip_missing(fmt)
    files = build()
    target = list(files)[which % len(files)]
    paths = []
    for name, lines in files.items():
        path = workdir / f"{case}-{name}"
        text = mutate(lines, ops) if name == target else "\n".join(lines) + "\n"
        path.write_text(text, encoding="utf-8")
        paths.append(path)
    check_reader(fmt, paths, options)
