"""Reading a sample's LAMMPS output back (synthetic dumps, no LAMMPS needed), and saving it."""

import pickle

import numpy as np
import pytest

from stresscorr import Sample
from stresscorr.io.npz import load_sample
from stresscorr.samples import ensemble
from stresscorr.samples.config import SimulationConfig
from stresscorr.samples.driver import read_contacts, read_final
from stresscorr.samples.errors import SimulationError

HEAD = ["ITEM: TIMESTEP", "200", "ITEM: NUMBER OF {what}", "{n}", "ITEM: BOX BOUNDS pp pp pp",
        "0.0 4.0", "0.0 2.0", "-0.5 0.5"]
ATOMS = ("id type diameter x y vx vy c_stress[1] c_stress[2] c_stress[4] c_vor[1]",
         ["1 1 1.0 1.0 1.0 0 0 -2.0 -4.0 0.5 4.0", "2 1 1.2 -2.0 1.0 0 0 -6.0 -8.0 1.0 4.0"])
CONTACTS = ("c_cpair[1] c_cpair[2] c_cforce[1] c_cforce[2] c_cforce[3] c_cforce[4] c_cforce[5]",
            ["2 1 1.0 0.0 0.25 1.0 0.0", "1 2 0.0 0.0 0.0 -2.0 0.0"])


def _write(path, columns, rows, item):
    what = "ATOMS" if item == "ATOMS" else "ENTRIES"
    head = [h.format(what=what, n=len(rows)) for h in HEAD]
    path.write_text("\n".join(head + [f"ITEM: {item} {columns}"] + rows) + "\n")
    return path


def test_final_dump_and_contacts(tmp_path):
    config = SimulationConfig(system="square", n_x=4, n_y=2, area_method="voronoi")
    final = read_final(_write(tmp_path / "final.dump", *ATOMS, "ATOMS"), config, 4.0)
    np.testing.assert_array_equal(final["ids"], [1, 2])
    np.testing.assert_array_equal(final["positions"], [[1.0, 1.0], [2.0, 1.0]])  # wrapped
    np.testing.assert_array_equal(final["stress"], [[-0.5, -1.0, 0.125], [-1.5, -2.0, 0.25]])
    assert final["box"] == (4.0, 2.0)
    lattice = read_final(tmp_path / "final.dump", config.replace(area_method="lattice"), 8.0)
    np.testing.assert_array_equal(lattice["areas"], [8.0, 8.0])
    c = read_contacts(_write(tmp_path / "contacts.dump", *CONTACTS, "ENTRIES"), final["ids"], final["diameters"])
    assert (c.i.tolist(), c.j.tolist()) == ([1], [0])  # the zero-force neighbour row is no contact
    np.testing.assert_allclose(c.force, [[1.0, 0.25]])
    np.testing.assert_allclose(c.branch_i - c.branch_j, [[-1.0, 0.0]])  # x_j - x_i


def test_bad_output_is_a_simulation_error(tmp_path):
    config = SimulationConfig(system="square", n_x=4, n_y=2, average_steps=100, average_every=10)
    path = _write(tmp_path / "final.dump", *ATOMS, "ATOMS")
    with pytest.raises(SimulationError, match=r"^bad output: .*final.dump: column 'f_avgstress\[1\]' missing$") as info:
        read_final(path, config, 1.0)
    assert info.value.kind == "bad output" and info.value.message.endswith("column 'f_avgstress[1]' missing")
    with pytest.raises(SimulationError, match=r"^bad output: .*nothing.dump: no such file$"):
        read_final(tmp_path / "nothing.dump", config, 1.0)
    with pytest.raises(SimulationError, match=r"bad output: .*contacts.dump:10: contact refers to atom id 2"):
        read_contacts(_write(tmp_path / "contacts.dump", *CONTACTS, "ENTRIES"), np.array([1]), np.array([1.0]))


def test_simulation_error_message_survives_pickling():
    err = SimulationError("column 'x' missing", seed=3, kind="bad output")
    back = pickle.loads(pickle.dumps(err))
    assert (back.message, str(back), back.seed) == ("column 'x' missing", str(err), 3)


def test_run_one_keeps_every_field_of_the_sample(tmp_path, monkeypatch):
    """run_one adds the index to the metadata and keeps the rest (periodic and origin too)."""
    made = Sample(np.array([[1.5, 1.0], [2.5, 1.5]]), np.ones((2, 3)), (3.0, 2.0), areas=np.full(2, 3.0),
                  radii=np.full(2, 0.5), periodic=False, origin=(1.0, 0.5),
                  metadata={"seed": 5, "wall_s": 0.1})
    seen = []

    def fake_run_sample(config, seed, workdir, *, timeout=None):
        seen.append(config)
        return made

    monkeypatch.setattr(ensemble, "run_sample", fake_run_sample)
    config = SimulationConfig(n_x=4, n_y=4)
    record = ensemble.run_one(config, 5, 0, str(tmp_path))
    assert record["ok"] and seen == [config]  # the typed config itself, not a dict
    saved = load_sample(record["path"])
    assert saved.periodic is False and saved.origin == (1.0, 0.5)
    assert saved.metadata["index"] == 0 and saved.metadata["seed"] == 5
    np.testing.assert_array_equal(saved.positions, made.positions)
    with pytest.raises(TypeError, match=r"config must be a SimulationConfig \(got dict\)"):
        ensemble.run_one(config.to_dict(), 5, 0, str(tmp_path))
