"""Walled systems: moving granular walls, quasi-static compression, the experiment replicas."""

from __future__ import annotations

import re

import numpy as np
import pytest

from stresscorr.samples.config import SimulationConfig
from stresscorr.samples.driver import sample_rng
from stresscorr.samples.lammps_input import build_lammps_input, contact_model, write_data_file
from stresscorr.samples.systems import get_system
from stresscorr.samples.walled import (
    BOX_MARGIN,
    COMPRESSION_COLUMNS,
    final_walls,
    read_compression,
    SHELL_FRACTION,
    shelled_crystal,
    walled_random_start,
)

AE = dict(system="walled-amorphous", n_particles=120, box_side=12.5, compression_steps=4,
          stop_when_converged=True, n_steps=500, relax_steps=3000, stress="contacts")


def test_walled_systems_defaults_are_the_papers_experiments():
    ae = SimulationConfig(system="walled-amorphous")
    assert (ae.n_particles, ae.box_side, ae.wall_compression, ae.size_ratio) == (4065, 71.1, 0.0169, 1.4)
    assert round(ae.small_fraction * ae.n_particles) == 2710
    tle = SimulationConfig(system="walled-triangular")
    assert (tle.n_x * tle.n_y, tle.box_side, tle.wall_compression, tle.polydispersity) == (2880, 69.3, 0.0104, 0.01)
    for c in (ae, tle):
        assert c.normal_model == "hertz" and c.area_method == "voronoi"
        assert not c.system_strategy.periodic and c.system_strategy.boundary == "f f p"
    # the periodic systems keep their adhesive contacts and have no walls
    tri = SimulationConfig()
    assert (tri.normal_model, tri.box_side, tri.wall_compression) == ("jkr", 0.0, 0.0)
    # switching system re-resolves the walled defaults
    assert ae.replace(system="triangular").normal_model == "jkr"
    assert tri.replace(system="walled-amorphous").box_side == 71.1


@pytest.mark.parametrize("kwargs, message", [
    (dict(system="walled-amorphous", box_side=0.0), r"^box_side must be > 0 for the walled system 'walled-amorphous' \(got 0\)$"),
    (dict(system="walled-amorphous", box_side=20.0), r"^box_side must be large enough for 4065 discs"),
    (dict(normal_model="dmt"), r"^normal_model must be one of \['jkr', 'hertz'\] \(got 'dmt'\)$"),
    (dict(system="walled-amorphous", wall_compression=0.3), r"^wall_compression must be < 0\.2"),
    (dict(system="walled-triangular", n_y=7), r"^n_y must be even and >= 2 \(got 7\)$"),
    (dict(system="walled-amorphous", compression_steps=0), r"^compression_steps must be >= 1 \(got 0\)$"),
    # a closing phase moves the walls by compression steps: none without a compression
    (dict(system="walled-amorphous", wall_compression=0.0, compression_onset_pressure=1.0),
     r"^wall_compression must be > 0 with compression_onset_pressure > 0"),
    (dict(system="walled-amorphous", sampling="thermal"), r"^sampling must be 'final' for a walled system"),
    (dict(system="walled-triangular", box_side=40.0), r"^box_side must be >= 57\.56\d*: the 48 x 60 crystal"),
])
def test_bad_walled_values_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SimulationConfig(**kwargs)


def test_walls_use_the_particles_contact_model_and_compress_in_steps():
    c = SimulationConfig(**AE)
    cmds = build_lammps_input(c, 4)
    assert "boundary f f p" in cmds
    model = contact_model(c)
    assert model.startswith("hertz/material 100000.0 ") and "jkr" not in model
    assert f"pair_coeff * * {model}" in cmds
    walls = [x for x in cmds if " wall/gran/region " in x]
    assert len(walls) == 4 and all(f"granular {model} region" in w for w in walls)
    regions = [x for x in cmds if x.startswith("region ")]
    assert [r.split()[1] for r in regions] == ["wxlo", "wxhi", "wylo", "wyhi"]
    assert all("move" in r and "units box" in r for r in regions)
    # compression_steps runs after the setup, each a ramp + relaxation, before the final relaxation
    step_runs = [k for k, x in enumerate(cmds) if x == f"run {c.compression_ramp_steps + c.compression_relax_steps}"]
    assert len(step_runs) == c.compression_steps
    relax = cmds.index(f"run {c.relax_steps}")
    assert max(step_runs) < relax
    # the static experiment: no thermal kick before the final stage
    assert not any(x.startswith("velocity all create") for x in cmds)
    # the last step leaves the walls at the final compression
    assert cmds[cmds.index("unfix cvisc") - 1] == f"variable wu equal v_uon+{c.compression_steps}*v_du"
    # no closing phase without an onset pressure; with one, a LAMMPS loop
    assert "label close" not in cmds
    closing = build_lammps_input(c.replace(compression_onset_pressure=1.0), 4)
    assert "label close" in closing and any(x.startswith('if "$(v_cpw) < 1.0') for x in closing)


def test_data_file_of_a_walled_sample_has_a_margin(tmp_path):
    c = SimulationConfig(**AE)
    packing = walled_random_start(c, sample_rng(2))
    system = c.system_strategy
    path = write_data_file(packing, tmp_path / "w.data", bounds=system.data_bounds(c, packing))
    text = path.read_text()
    m = BOX_MARGIN * c.diameter
    assert f"{-m!r} {c.box_side + m!r} xlo xhi" in text
    r = 0.5 * packing.diameters[:, None]
    assert np.all((packing.positions >= r) & (packing.positions <= c.box_side - r))
    # a periodic sample's data file is unchanged: [0, L]
    tri = SimulationConfig(n_x=4, n_y=4)
    lattice = get_system("triangular").build_packing(tri, sample_rng(2))
    assert "0.0 " in write_data_file(lattice, tmp_path / "t.data").read_text().splitlines()[5]


def test_shelled_crystal_start():
    c = SimulationConfig(system="walled-triangular")
    p = shelled_crystal(c, sample_rng(5))
    small = p.diameters < 1.2
    assert small.sum() == 2880 and np.all(small[:2880])
    big = ~small
    # the shell at SHELL_FRACTION of its area: about 8 layers of large discs out to the walls
    r = 0.5 * p.diameters
    crystal_lo = (p.positions[small] - r[small, None]).min(axis=0)
    crystal_hi = (p.positions[small] + r[small, None]).max(axis=0)
    shell_area = c.box_side**2 - np.prod(crystal_hi - crystal_lo)
    assert np.pi / 4 * np.sum(p.diameters[big] ** 2) / shell_area == pytest.approx(SHELL_FRACTION, abs=2e-3)
    assert (c.box_side - (crystal_hi - crystal_lo).max()) / 2 / (c.size_ratio * c.diameter) > 6
    # every disc inside the walls, no large disc over the crystal's extent
    assert np.all((p.positions >= r[:, None]) & (p.positions <= c.box_side - r[:, None]))
    q = p.positions[big]
    assert np.all(np.any((q < crystal_lo - r[big, None]) | (q > crystal_hi + r[big, None]), axis=1))
    # the crystal is the periodic lattice's, with the same polydispersity, at the centre
    assert np.std(p.diameters[small]) == pytest.approx(0.01, rel=0.1)
    np.testing.assert_allclose((crystal_lo + crystal_hi) / 2, c.box_side / 2, atol=0.6)
    np.testing.assert_array_equal(shelled_crystal(c, sample_rng(5)).positions, p.positions)
    assert not np.array_equal(shelled_crystal(c, sample_rng(6)).positions[big], p.positions[big])


def test_final_walls_and_the_compression_log(tmp_path):
    c = SimulationConfig(**AE)
    lo, hi = final_walls(c)
    assert lo == pytest.approx(0.5 * 12.5 * c.wall_compression) and hi == pytest.approx(12.5 - lo)
    path = tmp_path / "compression.txt"
    rows = ["# " + " ".join(COMPRESSION_COLUMNS)]
    rows += [" ".join(str(v) for v in [k, 0.004 * k, 700, 1e-8, 2e-3, 10.0 * k, 1, 2, 3, 4, 11.0 * k, 0.03 * k, 10.0 * k])
             for k in range(1, 4)]
    path.write_text("\n".join(rows) + "\n")
    record = read_compression(path)
    assert record["k"] == [1.0, 2.0, 3.0] and record["wall_shift"][-1] == pytest.approx(0.09)
    assert final_walls(c, record) == pytest.approx((0.09, 12.5 - 0.09))
    path.write_text(path.read_text() + "4 0.1 oops\n")
    with pytest.raises(ValueError, match=re.escape(f"{path}:5: not a row of")):
        read_compression(path)


@pytest.mark.lammps
def test_a_small_walled_compression_runs(tmp_path):
    from stresscorr.samples.driver import run_sample

    c = SimulationConfig(**AE)
    s = run_sample(c, 9, tmp_path / "s")
    lo, hi = final_walls(c, s.metadata["compression"])
    assert s.box == pytest.approx((hi - lo, hi - lo)) and not s.periodic
    assert s.metadata["domain"] == {"kind": "rectangle", "bounds": [0.0, 0.0, hi - lo, hi - lo]}
    assert np.all((s.positions > 0) & (s.positions < hi - lo))
    log = s.metadata["compression"]
    assert log["k"] == [1.0, 2.0, 3.0, 4.0]
    assert log["compression"][-1] == pytest.approx(c.wall_compression)
    assert log["wall_shift"][-1] == pytest.approx(0.5 * c.box_side * c.wall_compression, rel=1e-9)
    # the walls push (every wall, every step) and the load grows with the compression
    walls = np.array([log[k] for k in ("f_xlo", "f_xhi", "f_ylo", "f_yhi")])
    assert np.all(walls > 0) and np.all(np.diff(log["wall_pressure"]) > 0)
    # the stress from the contact list is LAMMPS' virial pressure of the final state
    inside = (hi - lo) ** 2
    pressure = -0.5 * np.sum((s.stress[:, 0] + s.stress[:, 1]) * s.areas) / inside
    assert pressure == pytest.approx(log["pressure"][-1], rel=0.02)
    # force balance of the box: after each relaxed step the boundary virial of all wall forces
    # (normal and tangential) is the discs' virial; the normal load alone is larger (wall friction)
    np.testing.assert_allclose(log["boundary_pressure"], log["pressure"], rtol=0.03)
    assert log["wall_pressure"][-1] > 1.05 * log["pressure"][-1]
    assert "velocity all create" not in (tmp_path / "s" / "in.lammps").read_text()
    # the relaxation after the compression counts its own steps (a maximum)
    assert 0 < s.metadata["relax_steps_used"] <= c.relax_steps


@pytest.mark.lammps
def test_the_closing_phase_relaxes_first_then_steps_to_the_onset(tmp_path):
    from stresscorr.samples.driver import run_sample

    c = SimulationConfig(**{**AE, "compression_onset_pressure": 40.0})
    s = run_sample(c, 9, tmp_path / "s")
    log = s.metadata["compression"]
    k = np.array(log["k"])
    closing = np.flatnonzero(k == 0)
    assert len(closing) >= 3 and closing.tolist() == list(range(len(closing)))
    shift = np.array(log["wall_shift"])
    pressure = np.array(log["wall_pressure"])
    step = 0.5 * c.box_side * c.wall_compression / c.compression_steps
    # the first pass relaxes with the walls at rest, each further pass moves them one compression step
    assert shift[0] == 0.0
    np.testing.assert_allclose(np.diff(shift[closing]), step, rtol=1e-9)
    # it stops at the first relaxed state above the onset: the zero of compression
    assert pressure[closing[-1]] >= 40.0 and np.all(pressure[closing[:-1]] < 40.0)
    # then the compression, of the side there, in compression_steps equal steps
    onset = shift[closing[-1]]
    du = 0.5 * (c.box_side - 2 * onset) * c.wall_compression / c.compression_steps
    np.testing.assert_allclose(shift[len(closing):], onset + du * np.arange(1, c.compression_steps + 1), rtol=1e-9)
    lo, hi = final_walls(c, log)
    assert s.box == pytest.approx((hi - lo, hi - lo)) and lo == pytest.approx(shift[-1])
    with pytest.raises(ValueError, match="need the compression log"):
        final_walls(c)


@pytest.mark.lammps
def test_snapshots_at_chosen_compression_steps(tmp_path):
    from stresscorr.io.lammps_dump import read_dump_frame
    from stresscorr.samples.driver import run_sample

    c = SimulationConfig(**{**AE, "compression_snapshot_every": 2})
    run_sample(c, 9, tmp_path / "s")
    written = sorted(p.name for p in (tmp_path / "s").glob("compress*.dump"))
    assert written == ["compress.2.dump", "compress.4.dump", "compress_contacts.2.dump", "compress_contacts.4.dump"]
    atoms = read_dump_frame(tmp_path / "s" / "compress.2.dump", "ATOMS")
    assert len(atoms.table) == c.n_particles and atoms.table.has("c_stress[1]")
    contacts = read_dump_frame(tmp_path / "s" / "compress_contacts.4.dump", "ENTRIES")
    assert len(contacts.table) > c.n_particles  # a jammed packing: more than one contact per disc
