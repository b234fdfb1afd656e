"""PeGS reader: duplicates, walls, units, frames, domain; and the real annulus experiment."""

from pathlib import Path

import numpy as np
import pytest

from stresscorr.domains import Rectangle, domain_from_description, select_interior
from stresscorr.io.errors import DataFormatError
from stresscorr.io.pegs import RIGIDLIBRARY_PX_TO_M, PegsReader, read_pegs
from stresscorr.stress import contact_virial, force_imbalance, net_forces

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "rigidlibrary-annulus10"


def write(tmp_path, positions, adjacency):
    p, a = tmp_path / "particle_positions.txt", tmp_path / "Adjacency_list.txt"
    p.write_text("\n".join(positions) + "\n")
    a.write_text("\n".join(adjacency) + "\n")
    return p, a


# three disks of radius 10 px in a row along x, touching
POSITIONS = ["1,1,10,10,10,0", "1,2,30,10,10,0", "1,3,50,10,10,0", "2,1,10,10,10,0", "2,2,30,10,10,0"]


class TestContacts:
    def test_once_and_twice(self, tmp_path):
        adj = ["1,1,2,0,1.0", "1,2,1,0,1.0", "1,2,3,0,2.0"]
        s = read_pegs(*write(tmp_path, POSITIONS, adj), frames=[1])[0]
        assert len(s.contacts) == 2
        assert s.metadata["n_listed_twice"] == 1
        moment = s.areas[:, None] * s.stress
        # contact (1,2): branch 10 along x, repulsive 1 -> -10; contact (2,3): -20
        np.testing.assert_allclose(moment[:, 0], [-10.0, -30.0, -20.0])
        np.testing.assert_allclose(moment[:, 1:], 0.0, atol=1e-12)

    def test_tangential_convention(self, tmp_path):
        # n = +x from 1 to 2, t = +y; ft = 1 pushes particle 1 along +y
        s = read_pegs(*write(tmp_path, POSITIONS, ["1,1,2,1.0,0"]), frames=[1])[0]
        np.testing.assert_allclose(s.contacts.force, [[0.0, 1.0]], atol=1e-15)
        # the copy listed as (2, 1) with the same numbers is the same physical force
        s2 = read_pegs(*write(tmp_path, POSITIONS, ["1,2,1,1.0,0"]), frames=[1])[0]
        np.testing.assert_allclose(s2.contacts.force, [[0.0, -1.0]], atol=1e-15)
        np.testing.assert_allclose(s2.stress, s.stress, atol=1e-15)

    def test_copies_that_disagree(self, tmp_path):
        paths = write(tmp_path, POSITIONS, ["1,1,2,0,1.0", "1,2,3,0,2.0", "1,2,1,0,1.5"])
        with pytest.raises(DataFormatError, match=r"Adjacency_list.txt:3: .*particle 1 and particle 2 .*listed twice "
                           r"with different values \(line 1 and this line: ft 0.0 vs 0.0, fn 1.0 vs 1.5\)"):
            PegsReader(*paths)

    def test_tangential_sign_flip_is_an_error(self, tmp_path):
        paths = write(tmp_path, POSITIONS, ["1,1,2,0.3,1.0", "1,2,1,-0.3,1.0"])
        with pytest.raises(DataFormatError, match=r":2: .*ft 0.3 vs -0.3.*symmetric under id1 <-> id2"):
            PegsReader(*paths)

    def test_three_copies(self, tmp_path):
        paths = write(tmp_path, POSITIONS, ["1,1,2,0,1.0", "1,2,1,0,1.0", "1,1,2,0,1.0"])
        with pytest.raises(DataFormatError, match=r":3: .*listed 3 times \(lines 1, 2, 3\)"):
            PegsReader(*paths)

    def test_wall_contact(self, tmp_path):
        # particle 1 at (10, 10), radius 10, touches the left wall of the bounding box (x = 0)
        paths = write(tmp_path, POSITIONS, ["1,1,0,0,3.0", "1,0,3,0,1.0"])
        s = read_pegs(*paths, frames=[1], wall_ids=[0], domain=Rectangle(0, -5, 60, 25))[0]
        assert s.metadata["n_wall_contacts"] == 2
        c = s.contacts
        assert list(c.j) == [-1, -1]
        np.testing.assert_allclose(c.branch_i, [[-10.0, 0.0], [10.0, 0.0]])
        np.testing.assert_allclose(c.force, [[3.0, 0.0], [-1.0, 0.0]])
        np.testing.assert_allclose((s.areas[:, None] * s.stress)[:, 0], [-30.0, 0.0, -10.0])

    def test_self_contact(self, tmp_path):
        with pytest.raises(DataFormatError, match=r":1: particle 2 in contact with itself"):
            PegsReader(*write(tmp_path, POSITIONS, ["1,2,2,0,1.0"]))


class TestFramesUnitsDomain:
    def test_px_to_m(self, tmp_path):
        paths = write(tmp_path, POSITIONS, ["1,1,2,0,1.0"])
        px = read_pegs(*paths, frames=[1])[0]
        m = read_pegs(*paths, frames=[1], px_to_m=0.5)[0]
        np.testing.assert_allclose(m.positions, 0.5 * px.positions)
        np.testing.assert_allclose(m.radii, 0.5 * px.radii)
        np.testing.assert_allclose(m.box, np.multiply(0.5, px.box))
        np.testing.assert_allclose(m.areas, 0.25 * px.areas)
        # a_p sigma_p = branch x force: scales like a length
        np.testing.assert_allclose(m.areas[:, None] * m.stress, 0.5 * px.areas[:, None] * px.stress)

    def test_frames(self, tmp_path):
        paths = write(tmp_path, POSITIONS, ["1,1,2,0,1.0", "2,1,2,0,4.0"])
        reader = PegsReader(*paths)
        assert reader.frames == (1, 2)
        assert [s.n_particles for s in reader] == [3, 2]
        assert reader[1].metadata["frame"] == 2
        assert PegsReader(*paths, frames=[2]).frames == (2,)
        with pytest.raises(ValueError, match=r"frames selects no frame \(got \[\]\)"):
            PegsReader(*paths, frames=[])
        with pytest.raises(ValueError, match=r"frame\(s\) \[7\] not in .*available: 1..2 \(2 frames\)"):
            PegsReader(*paths, frames=[7])

    def test_contacts_of_a_frame_without_particles(self, tmp_path):
        with pytest.raises(DataFormatError, match=r"Adjacency_list.txt:2: frame 3 has contacts but no particles"):
            PegsReader(*write(tmp_path, POSITIONS, ["1,1,2,0,1.0", "3,1,2,0,1.0"]))

    def test_repeated_particle_id(self, tmp_path):
        with pytest.raises(DataFormatError, match=r"particle_positions.txt:2: particle id 1 appears twice in frame 1"):
            PegsReader(*write(tmp_path, ["1,1,10,10,10,0", "1,1,30,10,10,0"], []))

    def test_bounding_box_domain_and_areas(self, tmp_path):
        s = read_pegs(*write(tmp_path, POSITIONS, []), frames=[1])[0]
        assert s.origin == (0.0, 0.0) and s.box == (60.0, 20.0)
        assert domain_from_description(s.metadata["domain"]) == Rectangle(0, 0, 60, 20)
        assert s.areas.sum() == pytest.approx(1200.0)
        np.testing.assert_array_equal(s.stress, 0.0)
        disc = read_pegs(*write(tmp_path, POSITIONS, []), frames=[1], areas="disc")[0]
        np.testing.assert_allclose(disc.areas, np.pi * 100)
        cells = read_pegs(*write(tmp_path, POSITIONS, ["1,1,2,0,1.0"]), frames=[1], areas="voronoi")[0]
        np.testing.assert_allclose(cells.areas, 400.0, rtol=0.02)  # three 20 x 20 cells
        moment = read_pegs(*write(tmp_path, POSITIONS, ["1,1,2,0,1.0"]), frames=[1])[0]
        np.testing.assert_allclose(cells.areas[:, None] * cells.stress, moment.areas[:, None] * moment.stress)

    def test_auto_domain_rejects_flags_that_are_not_rings(self, tmp_path):
        # a box: flag -1 on the left wall, 1 on the right wall
        rows = [f"1,{k},{10 + 20 * (k % 5)},{10 + 20 * (k // 5)},10,{-1 if k % 5 == 0 else (1 if k % 5 == 4 else 0)}"
                for k in range(25)]
        s = read_pegs(*write(tmp_path, rows, []))[0]
        assert s.metadata["domain"]["kind"] == "rectangle"
        assert s.metadata["domain_choice"].startswith("bounding-box (annulus fit rejected")
        assert s.metadata["annulus_fit"] is None

    def test_auto_domain_finds_an_annulus(self, tmp_path):
        phi = np.linspace(0, 2 * np.pi, 40, endpoint=False)
        rows = [f"1,{k + 1},{500 + 110 * np.cos(p)},{400 + 110 * np.sin(p)},10,-1" for k, p in enumerate(phi)]
        rows += [f"1,{k + 41},{500 + 290 * np.cos(p)},{400 + 290 * np.sin(p)},10,1" for k, p in enumerate(phi)]
        s = read_pegs(*write(tmp_path, rows, []))[0]
        assert s.metadata["domain_choice"] == "annulus fitted to the edge flags"
        d = s.metadata["domain"]
        np.testing.assert_allclose(d["centre"], (500, 400), atol=1e-6)
        np.testing.assert_allclose([d["inner_radius"], d["outer_radius"]], [100, 300], atol=1e-6)
        assert s.origin == pytest.approx((200, 100)) and s.box == pytest.approx((600, 600))

    def test_whitespace_files(self, tmp_path):
        paths = write(tmp_path, [r.replace(",", " ") for r in POSITIONS], ["1 1 2 0 1.0"])
        assert len(read_pegs(*paths)[0].contacts) == 1

    @pytest.mark.parametrize(
        "options, message",
        [
            ({"px_to_m": 0}, "px_to_m must be a finite number > 0, got 0"),
            ({"domain": "circle"}, r"domain must be a Domain or one of \('auto', 'annulus', 'bounding-box'\), got 'circle'"),
            ({"areas": "cells"}, r"areas must be one of \('scaled-disc', 'disc', 'voronoi'\), got 'cells'"),
            ({"contact_point": "x"}, "contact_point must be one of"),
            ({"domain": "annulus"}, r"needs >= 3 particles flagged -1 \(inner ring\), got 0"),
        ],
    )
    def test_bad_options(self, tmp_path, options, message):
        with pytest.raises(ValueError, match=message):
            PegsReader(*write(tmp_path, POSITIONS, []), **options)


@pytest.fixture(scope="module")
def annulus():
    if not DATA.is_dir():
        pytest.skip(f"real data folder {DATA} is absent")
    return PegsReader(DATA / "particle_positions.txt", DATA / "Adjacency_list.txt", px_to_m=RIGIDLIBRARY_PX_TO_M)


class TestRealAnnulus:
    def test_frames_particles_contacts(self, annulus):
        assert annulus.frames == tuple(range(1, 21))
        samples = list(annulus)
        counts = [s.n_particles for s in samples]
        assert counts[0] == 1781 and min(counts) == 1776 and max(counts) == 1789
        contacts = [len(s.contacts) for s in samples]
        # README: every contact is listed twice (92782 rows in all)
        assert sum(contacts) * 2 == 92782
        assert all(s.metadata["n_listed_twice"] == len(s.contacts) for s in samples)
        assert contacts[0] == 2447

    def test_geometry(self, annulus):
        fit = annulus.annulus_fit
        np.testing.assert_allclose(fit.centre, (3111, 3171), atol=2)
        assert fit.inner_radius == pytest.approx(1482, abs=2)
        assert fit.outer_radius == pytest.approx(2977, abs=2)
        s = annulus[0]
        # the box is the annulus' bounding square (metres), enlarged to hold every centre
        assert s.box[0] == pytest.approx(2 * fit.outer_radius * RIGIDLIBRARY_PX_TO_M, rel=0.01)
        assert s.periodic is False
        assert s.metadata["domain"]["kind"] == "annulus"

    def test_stress_sum_rule_and_sign(self, annulus):
        for s in (annulus[0], annulus[-1]):
            total = (s.areas[:, None] * s.stress).sum(axis=0)
            np.testing.assert_allclose(total, contact_virial(s.contacts), rtol=1e-10)
            mean = s.mean_stress()
            assert mean[0] < 0 and mean[1] < 0  # no tensile forces: compressed
            assert abs(mean[2]) < 0.1 * abs(mean[0])

    def test_force_balance_is_partial(self, annulus):
        # README: net force on an interior particle ~0.65 of the mean contact force
        s = annulus[0]
        interior = np.array(s.metadata["edge_flags"]) == 0
        net = np.hypot(*net_forces(s.n_particles, s.contacts).T)
        mean_force = np.hypot(*s.contacts.force.T).mean()
        assert 0.55 < net[interior].mean() / mean_force < 0.75
        ratio = force_imbalance(s.n_particles, s.contacts)
        assert np.nanmedian(ratio[interior]) > 0.5

    def test_interior_selection(self, annulus):
        s = annulus[0]
        flags = np.array(s.metadata["edge_flags"])
        inner = select_interior(s)
        assert inner.n_particles <= int((flags == 0).sum())
        assert set(inner.metadata["edge_flags"]) == {0}
        assert len(inner.metadata["ids"]) == inner.n_particles
        deeper = select_interior(s, margin=2 * float(np.median(s.radii)))
        assert 0.6 * inner.n_particles < deeper.n_particles < inner.n_particles


def test_real_contact_list_cut_at_a_force_threshold():
    """README: only frames 10 and 18 of Adjacency_list_fmin1e-02.txt have contacts; the reader reads the
    other 18 as frames without contacts (zero stress), which the analysis leaves out (tests/test_screening.py)."""
    if not DATA.is_dir():
        pytest.skip(f"real data folder {DATA} is absent")
    from stresscorr.screening import normal_forces, zero_stress_reason

    reader = PegsReader(DATA / "particle_positions.txt", DATA / "Adjacency_list_fmin1e-02.txt", px_to_m=RIGIDLIBRARY_PX_TO_M)
    frames = list(reader)
    with_contacts = [s.metadata["frame"] for s in frames if len(s.contacts)]
    assert with_contacts == [10, 18]
    assert [s.metadata["frame"] for s in frames if zero_stress_reason(s)] == [f for f in range(1, 21) if f not in (10, 18)]
    assert all(zero_stress_reason(s) == "no contacts (all-zero stress)" for s in frames if not len(s.contacts))
    # 1860 and 900 rows, every contact listed twice; no tensile force in this set either
    assert [len(frames[9].contacts), len(frames[17].contacts)] == [930, 450]
    assert all(np.all(normal_forces(s.contacts) > 0) for s in frames)


def test_real_full_contact_list_has_no_tensile_contact(annulus):
    from stresscorr.screening import normal_forces

    assert all(np.all(normal_forces(s.contacts) > 0) for s in annulus)
