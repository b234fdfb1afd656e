"""LAMMPS dumps as users write them: one file per frame (``dump ... snap.*.dump``) with
matching contact dumps, patterns, virials split into parts, the kinetic stress; and a real
LAMMPS run that checks the kinetic term and the split against LAMMPS' own totals."""

import numpy as np
import pytest

from stresscorr.analysis import analyze_samples
from stresscorr.config import parse_config
from stresscorr.io.errors import DataFileNotFoundError, DataFormatError
from stresscorr.io.lammps_dump import LammpsDumpReader, read_lammps_dump
from stresscorr.io.readers import expand_paths, open_frames

TIMESTEPS = (1000, 200, 50)  # written in this order; the ensemble is in timestep order
N_SIDE = 4
L = 4.0
COLUMNS = "id type x y radius vx vy mass c_sp[1] c_sp[2] c_sp[3] c_sp[4] c_vor[1]"


def atoms_frame(timestep, rng, *, n_side=N_SIDE, length=L, columns=COLUMNS, extra=None):
    n = n_side * n_side
    ids = (rng.permutation(n) + 1).tolist()
    rows = []
    for k in ids:
        x, y = ((k - 1) % n_side + 0.5) * length / n_side, ((k - 1) // n_side + 0.5) * length / n_side
        vx, vy, m = rng.normal(size=2).tolist() + [1.0 + 0.1 * k]
        s = rng.normal(size=4).tolist()
        values = [k, 1, x, y, 0.5, vx, vy, m, *s, 1.0]
        if extra:
            values += extra(k)
        rows.append(" ".join(repr(v) for v in values))
    head = ["ITEM: TIMESTEP", str(timestep), "ITEM: NUMBER OF ATOMS", str(n), "ITEM: BOX BOUNDS pp pp pp",
            f"0 {length!r}", f"0 {length!r}", "-0.5 0.5", f"ITEM: ATOMS {columns}"]
    return head + rows


def local_frame(timestep, rng, *, n_side=N_SIDE):
    pairs = [(k, k + 1) for k in range(1, n_side * n_side) if k % n_side]  # horizontal neighbours
    rows = [f"{a} {b} {-abs(rng.normal())!r} 0.0 0.0 {rng.normal() * 0.1!r}" for a, b in pairs]
    head = ["ITEM: TIMESTEP", str(timestep), "ITEM: NUMBER OF ENTRIES", str(len(rows)), "ITEM: BOX BOUNDS pp pp pp",
            f"0 {L!r}", f"0 {L!r}", "-0.5 0.5", "ITEM: ENTRIES c_pa[1] c_pa[2] c_pf[1] c_pf[2] c_pf[3] c_pf[4]"]
    return head + rows


def write(path, lines):
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture
def run(tmp_path):
    """The same frames as per-frame files (snap.T.dump, contacts.T.dump) and concatenated."""
    rng = np.random.default_rng(7)
    frames = {t: (atoms_frame(t, rng), local_frame(t, rng)) for t in TIMESTEPS}
    per_frame = tmp_path / "frames"
    per_frame.mkdir()
    for t, (a, c) in frames.items():
        write(per_frame / f"snap.{t}.dump", a)
        write(per_frame / f"contacts.{t}.dump", c)
    write(tmp_path / "all.dump", [line for t in sorted(TIMESTEPS) for line in frames[t][0]])
    write(tmp_path / "all.local", [line for t in sorted(TIMESTEPS) for line in frames[t][1]])
    return tmp_path


def assert_same_samples(a, b):
    assert len(a) == len(b)
    for s, t in zip(a, b):
        np.testing.assert_array_equal(s.positions, t.positions)
        np.testing.assert_array_equal(s.stress, t.stress)
        np.testing.assert_array_equal(s.areas, t.areas)
        assert s.box == t.box and s.metadata["timestep"] == t.metadata["timestep"]
        if s.contacts is None:
            assert t.contacts is None
        else:
            for name in ("i", "j", "force", "branch_i", "branch_j"):
                np.testing.assert_array_equal(getattr(s.contacts, name), getattr(t.contacts, name))


def test_per_frame_files_read_as_the_concatenated_file_in_timestep_order(run):
    files = sorted((run / "frames").glob("*.dump"))  # name order: contacts first, snap.1000 before snap.200
    reader = open_frames(files, format="lammps-dump")
    assert reader.frames == (50, 200, 1000)
    one = open_frames([run / "all.dump", run / "all.local"], format="lammps-dump")
    assert one.frames == reader.frames
    assert_same_samples(list(reader), list(one))
    assert all(len(s.contacts) == 12 for s in reader)
    # each frame names its own files (messages, labels), atom dump first
    assert reader[0].metadata["files"] == [str(run / "frames" / "snap.50.dump"), str(run / "frames" / "contacts.50.dump")]
    assert one[0].metadata["files"] == [str(run / "all.dump"), str(run / "all.local")]


def test_patterns_expand_like_the_shell(run):
    frames = run / "frames"
    by_pattern = open_frames([str(frames / "snap.*.dump"), str(frames / "contacts.*.dump")], format="lammps-dump")
    by_list = open_frames(sorted(frames.glob("snap.*")) + sorted(frames.glob("contacts.*")), format="lammps-dump")
    assert_same_samples(list(by_pattern), list(by_list))
    assert len(by_pattern) == 3
    assert expand_paths(str(frames / "snap.[12]*.dump")) == [str(frames / "snap.1000.dump"), str(frames / "snap.200.dump")]
    with pytest.raises(DataFileNotFoundError, match=r"nothing\.\*\.dump: no file matches this pattern$"):
        open_frames(str(frames / "nothing.*.dump"), format="lammps-dump")
    # a file whose name holds a wildcard character is read as it is
    odd = run / "snap[1].dump"
    odd.write_text((frames / "snap.50.dump").read_text())
    assert expand_paths(str(odd)) == [str(odd)]
    assert open_frames(str(odd), format="lammps-dump").frames == (50,)


def test_atom_frames_without_contact_dumps_and_contact_frames_matched_by_timestep(run):
    frames = run / "frames"
    atoms_only = open_frames(str(frames / "snap.*.dump"), format="lammps-dump")
    assert all(s.contacts is None for s in atoms_only)
    # a multi-frame atom dump with per-frame contact dumps
    mixed = open_frames([str(frames / "contacts.*.dump"), run / "all.dump"], format="lammps-dump")
    assert_same_samples(list(mixed), list(open_frames([run / "all.dump", run / "all.local"], format="lammps-dump")))
    (frames / "contacts.200.dump").unlink()
    with pytest.raises(DataFormatError, match=r"the 2 dump local files: no contact entries for timestep 200 of .*snap\.200\.dump$"):
        open_frames([str(frames / "*.dump")], format="lammps-dump")


@pytest.mark.parametrize(
    "case, message",
    [
        ("repeated", r"frames/snap\.200\.dump:1: timestep 200 appears twice \(first at line 1 of .*copy\.dump\)"),
        ("twice", r"the file .*snap\.50\.dump is given twice"),
        ("contacts only", r"contacts\.1000\.dump: no atom dump \(ITEM: ATOMS\) among the 3 file\(s\)"),
        ("not a dump", r"bad\.dump:3: expected 'ITEM: NUMBER OF ATOMS' \(dump custom\) or 'ITEM: NUMBER OF ENTRIES'"),
    ],
)
def test_faults_of_a_set_of_files_name_the_file(run, case, message):
    frames = run / "frames"
    paths = sorted(frames.glob("snap.*.dump"))
    if case == "repeated":
        (run / "copy.dump").write_text((frames / "snap.200.dump").read_text())
        paths = [run / "copy.dump"] + paths
    elif case == "twice":
        paths = paths + [frames / "snap.50.dump"]
    elif case == "contacts only":
        paths = sorted(frames.glob("contacts.*.dump"))
    else:
        paths = paths + [write(run / "bad.dump", ["ITEM: TIMESTEP", "0", "ITEM: NUMBER OF BONDS", "0"])]
    with pytest.raises((DataFormatError, ValueError), match=message):
        open_frames(paths, format="lammps-dump")


ANALYSIS = parse_config({"analysis": {"n_modes": 8, "q_cuts": [], "q_band": [0.0, 3.0], "gr_rmax": 1.5}}).analysis


def test_frames_of_another_particle_count_or_box_as_the_estimator_takes_them(tmp_path):
    """A frame with more particles is one more sample; a box 1% off is rescaled; a box
    further off is refused, naming the frame's file and timestep."""
    rng = np.random.default_rng(3)
    write(tmp_path / "snap.0.dump", atoms_frame(0, rng))
    write(tmp_path / "snap.100.dump", atoms_frame(100, rng, n_side=5))
    write(tmp_path / "snap.200.dump", atoms_frame(200, rng, length=L * 1.005))
    reader = open_frames(str(tmp_path / "snap.*.dump"), format="lammps-dump")
    assert [s.n_particles for s in reader] == [16, 25, 16]
    res = analyze_samples(reader, ANALYSIS)
    assert res.n_samples == 3 and res.box_stretch == pytest.approx(1 - 1 / 1.005, rel=1e-9)
    write(tmp_path / "snap.300.dump", atoms_frame(300, rng, length=L * 1.1))
    reader = open_frames(str(tmp_path / "snap.*.dump"), format="lammps-dump")
    with pytest.raises(ValueError, match=r"^timestep 300 of snap\.300\.dump: sample box \(4\.4, 4\.4\) differs from the "
                                         r"first sample's \(4\.0, 4\.0\) \(timestep 0 of snap\.0\.dump\) by 9\.09% \(> 1%\)"):
        analyze_samples(reader, ANALYSIS)


# ------------------------------------------------------------------ columns
def one_frame(tmp_path, columns, extra=None, name="d.dump"):
    return write(tmp_path / name, atoms_frame(0, np.random.default_rng(5), columns=columns, extra=extra))


def raw(path, name):
    """A column of the (single-frame) file, by atom id."""
    lines = path.read_text().splitlines()
    names = lines[8].split()[2:]
    rows = np.array([[float(v) for v in ln.split()] for ln in lines[9:]])
    rows = rows[np.argsort(rows[:, 0])]
    return rows[:, names.index(name)]


def test_a_virial_split_into_pair_and_fix_parts_is_added(tmp_path):
    columns = COLUMNS + " c_sf[1] c_sf[2] c_sf[3] c_sf[4]"
    path = one_frame(tmp_path, columns, extra=lambda k: [0.1 * k, -0.2 * k, 0.0, 0.05 * k])
    with pytest.raises(DataFormatError, match=r"d\.dump:1: 2 per-atom stress computes in the header \(c_sp, c_sf\): "
                                              r"name the ones to use, e.g. stress_columns = \['c_sp'\] for one, or "
                                              r"\['c_sp', 'c_sf'\] to add them"):
        read_lammps_dump(path)
    (both,) = read_lammps_dump(path, stress_columns=["c_sp", "c_sf"], area="c_vor[1]")
    (spelled,) = read_lammps_dump(path, stress_columns=["c_sp[1]", "c_sp[2]", "c_sp[4]", "c_sf[1]", "c_sf[2]", "c_sf[4]"],
                                  area="c_vor[1]")
    (pair,) = read_lammps_dump(path, stress_columns=["c_sp"], area="c_vor[1]")
    np.testing.assert_array_equal(both.stress, spelled.stress)
    for col, c in ((0, 1), (1, 2), (2, 4)):
        np.testing.assert_allclose(both.stress[:, col], raw(path, f"c_sp[{c}]") + raw(path, f"c_sf[{c}]"), rtol=1e-15)
        np.testing.assert_array_equal(pair.stress[:, col], raw(path, f"c_sp[{c}]"))
    assert both.metadata["stress_columns"] == ["c_sp[1]", "c_sp[2]", "c_sp[4]", "c_sf[1]", "c_sf[2]", "c_sf[4]"]
    with pytest.raises(ValueError, match=r"stress_columns must name columns in threes"):
        read_lammps_dump(path, stress_columns=["c_sp[1]", "c_sp[2]"])
    with pytest.raises(DataFormatError, match=r"stress_columns entry 'c_nope' is neither a column nor a compute"):
        read_lammps_dump(path, stress_columns=["c_sp", "c_nope"])


def test_per_atom_area_column(tmp_path):
    path = one_frame(tmp_path, COLUMNS.replace("c_vor[1]", "c_vor[1]"))
    (default,) = read_lammps_dump(path)
    (voronoi,) = read_lammps_dump(path, area="c_vor[1]")
    np.testing.assert_allclose(default.areas, L * L / 16)
    np.testing.assert_array_equal(voronoi.areas, 1.0)
    np.testing.assert_allclose(voronoi.stress * voronoi.areas[:, None], default.stress * default.areas[:, None], rtol=1e-15)


def test_kinetic_stress_is_added_only_when_asked(tmp_path):
    path = one_frame(tmp_path, COLUMNS)
    (plain,) = read_lammps_dump(path, area="c_vor[1]")
    (kinetic,) = read_lammps_dump(path, area="c_vor[1]", kinetic=True)
    assert plain.metadata["kinetic"] is False and kinetic.metadata["kinetic"] is True
    m, vx, vy = raw(path, "mass"), raw(path, "vx"), raw(path, "vy")
    np.testing.assert_allclose(kinetic.stress - plain.stress, -m[:, None] * np.column_stack([vx * vx, vy * vy, vx * vy]),
                               rtol=1e-12, atol=1e-14)
    without_mass = one_frame(tmp_path, COLUMNS.replace("mass", "c_m"), name="e.dump")
    with pytest.raises(DataFormatError, match=r"e\.dump:1: timestep 0: the kinetic stress needs the columns vx vy mass "
                                              r"\(dump custom \.\.\. vx vy mass\); no mass in"):
        read_lammps_dump(without_mass, kinetic=True)
    with pytest.raises(TypeError, match=r"kinetic must be True or False, got 'yes'"):
        read_lammps_dump(path, kinetic="yes")


def test_triclinic_dumps_need_the_tilt_factors_and_no_xz_yz_in_2d(tmp_path):
    """Triclinic dumps are read (tests/io/test_lammps_triclinic.py); their bounds lines need the
    tilt factor, and a 2D reading refuses the tilts of a third edge off z."""
    lines = atoms_frame(0, np.random.default_rng(1))
    lines[4] = "ITEM: BOX BOUNDS xy xz yz pp pp pp"
    with pytest.raises(DataFormatError, match=r"d\.dump:6: expected two finite box bounds and a tilt factor"):
        LammpsDumpReader(write(tmp_path / "d.dump", lines))
    lines[5:8] = [f"0 {L!r} 0.0", f"0 {L!r} 0.5", "-0.5 0.5 0.0"]
    with pytest.raises(DataFormatError, match=r"e\.dump:1: timestep 0: a 2D reading of a triclinic box needs the tilts "
                                              r"xz = yz = 0 \(the third edge along z\), got xz = 0.5, yz = 0.0"):
        LammpsDumpReader(write(tmp_path / "e.dump", lines))


# ------------------------------------------------------------------ real LAMMPS
def _lammps():
    from stresscorr.samples.runner import load_lammps

    try:
        return load_lammps()
    except ImportError as exc:  # pragma: no cover - environment dependent
        pytest.skip(f"LAMMPS Python module not usable: {exc}")


@pytest.mark.lammps
def test_real_lammps_kinetic_term_and_split_virial_against_lammps_totals(tmp_path):
    """``stress/atom NULL`` (with the kinetic part) equals ``NULL virial`` plus the reader's
    ``-m v v``; ``NULL pair`` + ``NULL fix`` equals ``NULL virial`` (here ``fix addforce`` with ``fix_modify virial yes``);
    one file per frame reads as the multi-frame file of the same run."""
    lmp = _lammps().lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    script = f"""
    units lj
    dimension 2
    boundary p p p
    atom_style sphere
    comm_modify vel yes
    newton off
    lattice sq 1.0
    region box block 0 6 0 6 -0.5 0.5
    create_box 1 box
    create_atoms 1 box
    set group all diameter 1.05
    set group all density/disc 1.0
    displace_atoms all random 0.02 0.02 0 11
    pair_style granular
    pair_coeff * * hooke 1000.0 0.5 tangential linear_history 500.0 1.0 0.5
    fix integ all nve/sphere disc
    fix e2d all enforce2d
    fix push all addforce 0.1 0.0 0.0
    fix_modify push virial yes
    velocity all create 0.05 5
    timestep 0.001
    compute sv all stress/atom NULL virial
    compute sk all stress/atom NULL
    compute sp all stress/atom NULL pair
    compute sf all stress/atom NULL fix
    dump d1 all custom 20 {tmp_path}/snap.*.dump id x y radius vx vy mass c_sv[1] c_sv[2] c_sv[4] c_sk[1] c_sk[2] c_sk[4] c_sp[1] c_sp[2] c_sp[4] c_sf[1] c_sf[2] c_sf[4]
    dump_modify d1 format float %.17g
    dump d2 all custom 20 {tmp_path}/all.dump id x y radius vx vy mass c_sv[1] c_sv[2] c_sv[4] c_sk[1] c_sk[2] c_sk[4] c_sp[1] c_sp[2] c_sp[4] c_sf[1] c_sf[2] c_sf[4]
    dump_modify d2 format float %.17g
    run 100
    """
    try:
        for line in script.strip().splitlines():
            lmp.command(line.strip())
    finally:
        lmp.close()
    per_frame = open_frames(str(tmp_path / "snap.*.dump"), format="lammps-dump", stress_columns=["c_sv"])
    assert per_frame.frames == (0, 20, 40, 60, 80, 100)
    assert_same_samples(list(per_frame), list(open_frames(tmp_path / "all.dump", format="lammps-dump", stress_columns=["c_sv"])))
    last = str(tmp_path / "snap.100.dump")
    (virial,) = read_lammps_dump(last, stress_columns=["c_sv"], kinetic=True)
    (full,) = read_lammps_dump(last, stress_columns=["c_sk"])
    (split,) = read_lammps_dump(last, stress_columns=["c_sp", "c_sf"])
    (pair,) = read_lammps_dump(last, stress_columns=["c_sp"])
    scale = np.abs(full.stress).max()
    np.testing.assert_allclose(virial.stress, full.stress, rtol=0, atol=1e-12 * scale)
    (no_ke,) = read_lammps_dump(last, stress_columns=["c_sv"])
    np.testing.assert_allclose(split.stress, no_ke.stress, rtol=0, atol=1e-12 * scale)
    assert np.abs(split.stress - pair.stress).max() > 1e-3 * scale  # the fix's part is really there
    assert np.abs(full.stress - no_ke.stress).max() > 1e-3 * scale  # and the kinetic one
