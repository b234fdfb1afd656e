"""Data-quality triage (stresscorr.quality): each defect injected alone is counted and named; broken
frames refused or skipped by the pipeline; the real annulus."""

import json
from pathlib import Path

import numpy as np
import pytest

from stresscorr import Sample
from stresscorr.cli import main
from stresscorr.errors import InputError
from stresscorr.quality import (
    BROKEN_FRACTION,
    DataQuality,
    normal_tangential_magnitudes,
    screen_broken_frames,
    triage,
    triage_frames,
)
from stresscorr.sample import Contacts
from stresscorr.screening import DataWarning, Screening, normal_forces
from stresscorr.stress import contacts_from_forces, stress_from_contacts

from synthetic import pegs_lattice

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "rigidlibrary-annulus10"
FILES = "particle_positions.txt + Adjacency_list.txt"
SMALL = "[analysis]\nn_modes = 16\nq_band = [0.0, 1.6]\nq_cuts = [1.0]\ngr_rmax = 2.5\n"


def lattice_frame(n=10, *, frame=1, seed=0, fn=None, ft=None, pairs=None):
    """An n x n square lattice of touching discs (radius 0.5, jittered centres), bounded, contacts
    between nearest neighbours: fn uniform in [1, 2), |ft| small (0.1 fn at most)."""
    rng = np.random.default_rng(seed)
    xy = np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 2) + 0.5
    xy = xy + rng.uniform(-0.02, 0.02, size=xy.shape)
    idx = np.arange(n * n).reshape(n, n)
    if pairs is None:
        pairs = np.array([(idx[a, b], idx[a + 1, b]) for a in range(n - 1) for b in range(n)]
                         + [(idx[a, b], idx[a, b + 1]) for a in range(n) for b in range(n - 1)])
    fn = 1.0 + rng.random(len(pairs)) if fn is None else fn
    ft = 0.1 * fn * rng.uniform(-1, 1, len(pairs)) if ft is None else ft
    radii = np.full(n * n, 0.5)
    contacts = contacts_from_forces(pairs[:, 0], pairs[:, 1], fn, ft, xy, radii)
    return _frame(xy, radii, contacts, n, frame)


def _frame(xy, radii, contacts, n, frame):
    stress = stress_from_contacts(len(xy), contacts, 1.0)
    return Sample(xy, stress, (float(n), float(n)), radii=radii, contacts=contacts, periodic=False,
                  metadata={"format": "pegs", "frame": frame, "files": ["particle_positions.txt", "Adjacency_list.txt"]})


def with_contacts(sample, **changes):
    c = sample.contacts
    fields = dict(i=c.i, j=c.j, force=c.force, branch_i=c.branch_i, branch_j=c.branch_j) | changes
    return sample.replace(contacts=Contacts(**fields))


# ------------------------------------------------------------------ one frame
def test_a_clean_frame_is_not_flagged():
    q = triage(lattice_frame(), mu=0.5)
    assert not q.flagged and not q.broken and q.reasons == []
    assert (q.tensile, q.slipping, q.outliers, q.apart, q.overlapping, q.self_contacts) == (0, 0, 0, 0, 0, 0)
    # every particle interior (no edge flags, no wall contact); corners have 2 contacts, none fewer
    assert q.n_interior == 100 and q.rattlers == 0
    assert q.z == pytest.approx(2 * 180 / 100)
    assert q.distance_median == pytest.approx(1.0, abs=0.03)
    assert q.duplicates is None and q.asymmetric is None  # the metadata do not say how the file listed them
    assert q.frame == 1 and q.label == f"frame 1 of {FILES}"
    json.dumps(q.to_dict())


def test_fn_and_ft_are_the_screening_convention():
    c = lattice_frame(6, seed=3).contacts
    fn, ft = normal_tangential_magnitudes(c)
    np.testing.assert_allclose(fn, normal_forces(c), rtol=1e-12)
    # |ft| of f = -fn n + ft t
    np.testing.assert_allclose(ft ** 2 + fn ** 2, np.sum(c.force ** 2, axis=1), rtol=1e-12)


def test_rattlers_z_and_the_residual():
    s = lattice_frame(6)
    keep = ~np.isin(s.contacts.i, [14]) & ~np.isin(s.contacts.j, [14])  # particle 14 loses its contacts
    c = s.contacts
    s = with_contacts(s, i=c.i[keep], j=c.j[keep], force=c.force[keep], branch_i=c.branch_i[keep],
                      branch_j=c.branch_j[keep])
    q = triage(s)
    assert q.rattlers == 1 and not q.flagged  # reported, not flagged
    # the residual is rms |net force| of the interior particles with contacts over the mean |f|
    from stresscorr.stress import net_forces

    net = np.linalg.norm(net_forces(36, s.contacts), axis=1)
    held = np.bincount(s.contacts.i, minlength=36) + np.bincount(s.contacts.j, minlength=36) > 0
    assert q.residual == pytest.approx(np.sqrt(np.mean(net[held] ** 2)) / np.mean(np.linalg.norm(s.contacts.force, axis=1)))
    assert q.residual > 0.5  # random lattice forces are not balanced


def test_tensile_contacts_are_counted_and_named():
    s = lattice_frame()
    force = s.contacts.force.copy()
    force[:3] *= -1
    q = triage(with_contacts(s, force=force))
    assert q.tensile == 3 and not q.broken
    assert q.reasons == ["3 tensile contact(s) (fn < 0)"]


def test_slipping_contacts_with_a_given_mu():
    base = lattice_frame()
    fn = 1.0 + np.random.default_rng(0).random(len(base.contacts))
    ft = 0.1 * fn
    ft[[5, 9]] = 0.8 * fn[[5, 9]]
    q = triage(lattice_frame(fn=fn, ft=ft), mu=0.5)
    assert q.slipping == 2 and q.mu == 0.5
    assert q.reasons == ["2 contact(s) with |ft| > mu fn (mu = 0.5)"]
    # without mu: the frame's own 99th percentile, counted, not a flag
    q = triage(lattice_frame(fn=fn, ft=ft))
    assert q.mu is None and q.mu_estimate == pytest.approx(np.quantile(np.abs(ft) / fn, 0.99))
    assert q.slipping == 2 and not q.flagged


def test_force_outliers():
    s = lattice_frame()
    force = s.contacts.force.copy()
    force[[0, 7]] *= 50.0
    q = triage(with_contacts(s, force=force))
    assert q.outliers == 2
    assert q.reasons == ["2 force outlier(s) (|f| > median + 10 x 1.4826 MAD)"]


def test_a_frame_with_shuffled_contact_ids_is_broken():
    s = lattice_frame()
    perm = np.random.default_rng(1).permutation(s.n_particles)
    q = triage(with_contacts(s, i=perm[s.contacts.i], j=perm[s.contacts.j]))
    assert q.broken and q.apart_fraction > 0.5 and q.beyond_broken_ratio > 0
    assert q.reasons[0].startswith(f"{round(100 * q.apart_fraction)}% of its contacts ({q.apart}) join particles ")
    assert q.reasons[0].endswith("farther apart than the sum of their radii (contact ids that do not match the positions)")


def test_a_few_distant_contacts_flag_a_frame_many_break_it():
    s = lattice_frame()
    n_pairs = len(s.contacts)
    j = s.contacts.j.copy()
    # contact 0 (particle 0 - 10) re-pointed to particle 3, three lattice spacings off (ratio ~3, < 5x)
    assert (s.contacts.i[0], j[0]) == (0, 10)
    j[0] = 3
    q = triage(with_contacts(s, j=j))
    assert q.apart == 1 and q.beyond_broken_ratio == 0 and not q.broken and q.flagged
    assert q.reasons == ["1 contact(s) between particles more than 2x the median centre distance apart"]
    # one contact across the domain (> 5x): broken
    j[0] = s.n_particles - 1
    assert triage(with_contacts(s, j=j)).broken
    # more than 5% three spacings off: broken
    k = int(np.ceil(BROKEN_FRACTION * n_pairs)) + 1
    i = s.contacts.i.copy()
    j = s.contacts.j.copy()
    horizontal = np.flatnonzero((j - i == 10) & (i % 10 < 7))[:k]  # (a, b) - (a + 1, b): re-pointed to (a, b + 3)
    j[horizontal] = i[horizontal] + 3
    q = triage(with_contacts(s, j=j))
    assert q.apart == k and q.beyond_broken_ratio == 0 and q.broken


def test_duplicates_asymmetric_and_self_contacts_from_the_raw_rows():
    s = lattice_frame(4)
    i, j = s.contacts.i, s.contacts.j
    both = (np.concatenate([i, j]), np.concatenate([j, i]))  # every contact twice, both orders
    q = triage(s, raw=both)
    assert (q.duplicates, q.asymmetric, q.self_contacts) == (0, 0, 0) and not q.flagged
    # the first contact listed a third time in the same order, the second only once
    raw = (np.concatenate([i, j[1:], i[:1]]), np.concatenate([j, i[1:], j[:1]]))
    q = triage(s, raw=raw)
    assert (q.duplicates, q.asymmetric, q.self_contacts) == (1, 1, 0)
    assert q.reasons == ["1 duplicate contact(s) (listed again in the same order)",
                         "1 contact(s) listed in one order only (the file lists its contacts twice)"]
    # a file that lists every contact once has no asymmetric pairs
    assert triage(s, raw=(i, j)).asymmetric == 0
    # a self-contact: the Sample cannot hold it, the file's rows can; broken
    q = triage(s, raw=(np.append(i, 3), np.append(j, 3)))
    assert q.self_contacts == 1 and q.broken
    assert q.reasons[0] == "1 self-contact(s) (a particle in contact with itself)"


def test_duplicates_and_asymmetric_pairs_from_the_pegs_reader(tmp_path):
    from stresscorr.io.pegs import read_pegs

    positions = ["1,1,10,10,10,0", "1,2,30,10,10,0", "1,3,50,10,10,0", "1,4,70,10,10,0"]
    p, a = tmp_path / "p.txt", tmp_path / "a.txt"
    p.write_text("\n".join(positions) + "\n")
    # 1-2 in both orders, 2-3 twice in the same order, 3-4 once
    a.write_text("1,1,2,0,1.0\n1,2,1,0,1.0\n1,2,3,0,2.0\n1,2,3,0,2.0\n1,3,4,0,1.5\n")
    s = read_pegs(p, a)[0]
    assert s.metadata["n_listed_twice"] == 2 and s.metadata["n_repeated_same_order"] == 1
    q = triage(s)
    assert q.duplicates == 1 and q.asymmetric == 2  # 2-3 and 3-4 are not listed in both orders


def test_three_dimensional_frames():
    n = 4
    xyz = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), -1).reshape(-1, 3) + 0.5
    idx = np.arange(n ** 3).reshape(n, n, n)
    pairs = []
    for axis in range(3):
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[axis], hi[axis] = slice(0, n - 1), slice(1, n)
        pairs.append(np.column_stack([idx[tuple(lo)].ravel(), idx[tuple(hi)].ravel()]))
    pairs = np.concatenate(pairs)
    normal = xyz[pairs[:, 1]] - xyz[pairs[:, 0]]
    fn = 1.0 + np.random.default_rng(0).random(len(pairs))
    contacts = Contacts(pairs[:, 0], pairs[:, 1], -fn[:, None] * normal, 0.5 * normal, -0.5 * normal)
    s = Sample(xyz, stress_from_contacts(n ** 3, contacts, 1.0), (4.0, 4.0, 4.0), radii=np.full(n ** 3, 0.5),
               contacts=contacts, periodic=False)
    q = triage(s)
    assert not q.flagged and q.rattlers == 0 and q.tensile == 0 and q.distance_median == pytest.approx(1.0)
    assert q.z == pytest.approx(2 * len(pairs) / n ** 3)
    fn3, ft3 = normal_tangential_magnitudes(contacts)
    np.testing.assert_allclose(fn3, fn) and np.testing.assert_allclose(ft3, 0.0, atol=1e-12)


def test_without_radii_half_the_nearest_neighbour_distance_stands_for_them():
    s = lattice_frame()
    q = triage(s.replace(radii=None))
    assert not q.flagged and q.distance_median == pytest.approx(1.0, abs=0.05)
    perm = np.random.default_rng(1).permutation(s.n_particles)
    assert triage(with_contacts(s, i=perm[s.contacts.i], j=perm[s.contacts.j]).replace(radii=None)).broken


def test_a_frame_without_contacts():
    s = lattice_frame()
    q = triage(s.replace(contacts=None))
    assert q.n_contacts == 0 and q.z == 0 and q.rattlers == 100 and q.residual is None and not q.broken


# ------------------------------------------------------------------ frames
def test_an_identical_frame_is_flagged_by_its_hash():
    a, b = lattice_frame(frame=1, seed=0), lattice_frame(frame=2, seed=1)
    same = a.replace(metadata=dict(a.metadata, frame=3))
    dq = triage_frames([a, b, same])
    assert [f.identical_to for f in dq.frames] == [None, None, f"frame 1 of {FILES}"]
    assert dq.identical_frames == [[1, 3]]
    assert dq.flagged_frames == [{"frame": 3, "reasons": [f"same positions as frame 1 of {FILES}"]}]
    d = dq.to_dict()
    assert d["totals"]["n_frames"] == 3 and d["totals"]["n_flagged"] == 1 and d["totals"]["n_broken"] == 0
    assert set(d) == {"frames", "totals", "flagged_frames", "identical_frames", "bad_frames", "skipped_frames"}
    json.dumps(d)


def shuffled(sample, seed=1):
    perm = np.random.default_rng(seed).permutation(sample.n_particles)
    return with_contacts(sample, i=perm[sample.contacts.i], j=perm[sample.contacts.j])


def test_broken_frames_are_refused_in_one_line_naming_them():
    frames = [lattice_frame(frame=f, seed=f) for f in (1, 2, 3, 4)]
    frames[1], frames[3] = shuffled(frames[1]), shuffled(frames[3], seed=2)
    with pytest.raises(InputError) as info:
        screen_broken_frames(frames)
    text = str(info.value)
    assert "\n" not in text
    assert text.startswith(f"{FILES}: frames 2, 4 are broken: ")
    assert "% of their contacts join particles " in text
    assert text.endswith("x farther apart than the sum of their radii (contact ids that do not match the positions); "
                         "[data] bad_frames = 'skip' leaves them out")
    record = Screening()
    with pytest.warns(DataWarning, match=r"frames 2, 4 are broken: .*; left out \(\[data\] bad_frames = 'skip'\)"):
        kept = screen_broken_frames(frames, "skip", record=record)
    assert [k.metadata["frame"] for k in kept] == [1, 3]
    dq = record.data_quality
    assert dq["skipped_frames"] == [2, 4] and dq["bad_frames"] == "skip" and dq["totals"]["n_broken"] == 2
    assert [f["frame"] for f in dq["flagged_frames"]] == [2, 4]
    assert Screening.from_dict(record.to_dict()).data_quality == dq  # stored in results.h5 and read back
    with pytest.raises(InputError, match=r"frames 2, 4 are broken: .*; no frame is left to analyse$"):
        screen_broken_frames([frames[1], frames[3]], "skip")
    with pytest.raises(ValueError, match=r"bad_frames must be one of 'error', 'skip', got 'drop'"):
        screen_broken_frames(frames, "drop")


def test_a_self_contact_breaks_a_frame_and_the_text_says_so():
    s = lattice_frame(4)
    q = triage(s, raw=(np.append(s.contacts.i, 3), np.append(s.contacts.j, 3)))
    assert DataQuality([q]).broken_text() == (
        f"{FILES}: frame 1 is broken: 1 self-contact(s) (a particle in contact with itself)")


# ------------------------------------------------------------------ the command line
def shuffle_frame(adjacency: Path, frame: int, n: int, seed=1):
    """Rewrite the adjacency list with the contact ids of ``frame`` permuted (1-based ids 1..n)."""
    perm = np.random.default_rng(seed).permutation(n) + 1
    rows = []
    for line in adjacency.read_text().splitlines():
        f, i, j, ft, fn = line.split(",")
        if int(f) == frame:
            i, j = str(perm[int(i) - 1]), str(perm[int(j) - 1])
        rows.append(",".join([f, i, j, ft, fn]))
    adjacency.write_text("\n".join(rows) + "\n")


def test_the_cli_refuses_a_broken_frame_and_skips_it_when_asked(tmp_path, capsys):
    p, a = pegs_lattice(tmp_path, frames=(1, 2, 3), n=8)
    shuffle_frame(a, 2, 64)
    cfg = tmp_path / "a.toml"
    cfg.write_text(SMALL)
    argv = ["analyze", str(p), str(a), "--format", "pegs", "--config", str(cfg)]
    assert main([*argv, "--out", str(tmp_path / "e")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith(f"stresscorr: error: {FILES}: frame 2 is broken: ")
    assert err.rstrip().endswith("(contact ids that do not match the positions); [data] bad_frames = 'skip' leaves them out")

    cfg.write_text(SMALL + "[data]\nbad_frames = 'skip'\n")
    out = tmp_path / "s"
    assert main([*argv, "--out", str(out)]) == 0
    lines = capsys.readouterr().err.splitlines()
    assert [line for line in lines if "broken" in line] == [
        next(line for line in lines if line.startswith(f"stresscorr: warning: {FILES}: frame 2 is broken: "))]
    assert lines[0].endswith("; left out ([data] bad_frames = 'skip')")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_samples"] == 2
    dq = summary["data_quality"]
    assert dq["skipped_frames"] == [2] and dq["totals"]["n_broken"] == 1 and len(dq["frames"]) == 3
    assert dq["flagged_frames"][0]["frame"] == 2 and "join particles" in dq["flagged_frames"][0]["reasons"][0]
    html = (out / "report.html").read_text()
    assert "<h2>Data quality</h2>" in html and "3 frames, 1 flagged, 1 broken (1 left out: " in html
    # stresscorr report DIR redoes the report from results.h5: the triage travels with the correlations
    assert main(["report", str(out)]) == 0
    assert json.loads((out / "summary.json").read_text())["data_quality"] == dq


def test_bad_frames_is_a_checked_setting(tmp_path, capsys):
    p, a = pegs_lattice(tmp_path, frames=(1,), n=6)
    cfg = tmp_path / "a.toml"
    cfg.write_text("[data]\nbad_frames = 'drop'\n")
    assert main(["analyze", str(p), str(a), "--format", "pegs", "--config", str(cfg), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err == "stresscorr: error: a.toml: [data] bad_frames must be one of 'error', 'skip' (got 'drop')\n"


# ------------------------------------------------------------------ the real annulus
@pytest.mark.skipif(not DATA.exists(), reason=f"real photoelastic data not found at {DATA}")
def test_the_real_annulus_has_no_broken_frame():
    from stresscorr.io.pegs import RIGIDLIBRARY_PX_TO_M, read_pegs

    frames = read_pegs(DATA / "particle_positions.txt", DATA / "Adjacency_list.txt", px_to_m=RIGIDLIBRARY_PX_TO_M)
    dq = triage_frames(frames)
    print("\nframe  z      rattlers  tensile  slipping  outliers  residual  median d/(ri+rj)  flagged")
    for f in dq.frames:
        print(f"{f.frame:5d}  {f.z:.3f}  {f.rattlers:8d}  {f.tensile:7d}  {f.slipping:8d}  {f.outliers:8d}  "
              f"{f.residual:8.3f}  {f.distance_median:16.4f}  {'; '.join(f.reasons)}")
    totals = dq.totals()
    print(json.dumps(totals, indent=1))
    assert totals["n_frames"] == 20 and totals["n_broken"] == 0 and dq.identical_frames == []
    # every contact listed twice in both orders (README): nothing merged wrongly, no tensile force
    assert totals["duplicates"] == 0 and totals["asymmetric"] == 0 and totals["tensile"] == 0
    assert totals["apart"] == 0 and totals["overlapping"] == 2  # frames 14, 15: one contact each at 0.45x
    for f in dq.frames:
        assert f.distance_median == pytest.approx(1.107, abs=0.006)  # README: touching centres 1.107 (r_i + r_j) apart
        assert 2.2 < f.z < 3.1 and 0.8 < f.residual < 1.15
        assert 0.08 < f.rattlers / f.n_interior < 0.27
    assert [f["frame"] for f in dq.flagged_frames] == [4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 18]
