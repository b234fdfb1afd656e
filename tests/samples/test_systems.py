"""The system registry: names, defaults, validation, packings and LAMMPS fragments of each system."""

import numpy as np
import pytest

from stresscorr.samples import config as config_module
from stresscorr.samples.config import SimulationConfig
from stresscorr.samples.driver import check_packing, sample_rng
from stresscorr.samples.lammps_input import build_lammps_input
from stresscorr.samples.lattices import Packing, square_lattice
from stresscorr.samples.packings import build_packing
from stresscorr.samples.systems import (
    AREA_RULES,
    SYSTEMS,
    LatticeSystem,
    System,
    get_system,
    register_system,
)

#: Small configs of every registered system (a new system adds its line here).
SMALL = {
    "triangular": dict(n_x=6, n_y=4),
    "square": dict(n_x=5, n_y=5),
    "amorphous": dict(n_particles=30, jamming_pressure=1e-3, jamming_engine="numpy"),
}
#: Small walled systems (tests/samples/test_walled.py tests them).
WALLED = {
    "walled-amorphous": dict(n_particles=40, box_side=7.0),
    "walled-triangular": dict(n_x=6, n_y=6, box_side=14.0),
}
#: Small 3D systems (tests/samples/test_fcc.py tests them).
THREE_D = {
    "fcc": dict(n_x=2, n_y=2, n_z=2, contacts=False),
    "amorphous-3d": dict(n_particles=30, contacts=False),
}


def test_registry_names_and_the_derived_defaults():
    assert set(SYSTEMS) == {"triangular", "square", "fcc", "amorphous", "amorphous-3d", "walled-amorphous",
                            "walled-triangular"}
    assert set(SMALL) | set(WALLED) | set(THREE_D) == set(SYSTEMS)
    assert all(isinstance(s, System) and s.name == name for name, s in SYSTEMS.items())
    # stresscorr.samples.config.SYSTEMS is derived from the registry: name -> defaults
    assert set(config_module.SYSTEMS) == set(SYSTEMS)
    for name, system in SYSTEMS.items():
        assert config_module.SYSTEMS[name] == dict(system.defaults)
        assert SimulationConfig(system=name, **{**SMALL, **WALLED, **THREE_D}[name]).system_strategy is system
    assert get_system("square") is SYSTEMS["square"]
    assert [n for n, s in SYSTEMS.items() if s.is_lattice] == ["triangular", "square", "fcc"]
    assert [n for n, s in SYSTEMS.items() if s.dim == 3] == ["fcc", "amorphous-3d"]


KNOWN = r"\['amorphous', 'amorphous-3d', 'fcc', 'square', 'triangular', 'walled-amorphous', 'walled-triangular'\]"


def test_unknown_system_names_the_registered_ones():
    with pytest.raises(ValueError, match=rf"^system must be one of {KNOWN} \(got 'bcc'\)$"):
        get_system("bcc")
    with pytest.raises(ValueError, match=rf"^system must be one of {KNOWN} \(got 'bcc'\)$"):
        SimulationConfig(system="bcc")
    with pytest.raises(ValueError, match=r"^system must be one of \[.*\] \(got 'bcc'\)$"):
        SimulationConfig().replace(system="bcc")


@pytest.mark.parametrize("name", sorted(SMALL))
def test_each_registered_system_builds_a_packing(name):
    config = SimulationConfig(system=name, **SMALL[name])
    system = config.system_strategy
    packing = build_packing(config, sample_rng(3))
    assert isinstance(packing, Packing)
    assert packing.n_particles == system.max_particles(config)  # no vacancies here
    assert np.all((packing.positions >= 0) & (packing.positions < np.array(packing.box)))
    check_packing(packing, config, 3)  # a box LAMMPS can run
    again = system.build_packing(config, sample_rng(3))
    np.testing.assert_array_equal(again.positions, packing.positions)
    np.testing.assert_array_equal(again.diameters, packing.diameters)
    # the LAMMPS input takes the system's fragments
    cmds = build_lammps_input(config, 3)
    assert f"boundary {system.boundary}" in cmds
    (halt,) = [c for c in cmds if c.startswith("fix halt")]
    assert halt.endswith(f"v_ekin > {float(system.max_particles(config))!r} error hard message yes")
    assert config.area_method in system.area_methods
    for command in config.area_rule.commands:
        assert command in cmds


def test_area_rules():
    assert list(AREA_RULES) == ["lattice", "voronoi"]
    lattice, voronoi = AREA_RULES["lattice"], AREA_RULES["voronoi"]
    np.testing.assert_array_equal(lattice.areas(3, {}, cell_area=0.5), [0.5, 0.5, 0.5])
    with pytest.raises(ValueError, match=r"area_method 'lattice' needs a packing with a lattice cell area"):
        lattice.areas(3, {}, cell_area=None)
    cells = np.array([0.8, 1.2])
    assert voronoi.areas(2, {"c_vor[1]": cells}, cell_area=None) is cells
    assert voronoi.dump_columns == ("c_vor[1]",) and lattice.dump_columns == ()


@pytest.fixture
def walled_square():
    """A test-only system: a square lattice in a box with walls in x (registered, then removed)."""

    class WalledSquare(LatticeSystem):
        name = "walled-square-test"
        defaults = {"n_x": 4, "n_y": 4, "spacing": 0.98, "young_modulus": 1e6,
                    "polydispersity": 0.0, "area_method": "voronoi"}
        area_methods = ("voronoi",)
        boundary = "f p p"
        periodic = False

        def perfect_lattice(self, n_x, n_y, spacing, diameter):
            return square_lattice(n_x, n_y, spacing, diameter)

        def commands(self, config):
            return ["fix wall all wall/gran granular hooke 1000.0 0.0 xplane 0.0 NULL"]

    register_system(WalledSquare)
    try:
        yield SYSTEMS[WalledSquare.name]
    finally:
        del SYSTEMS[WalledSquare.name]


def test_a_new_system_is_one_class(walled_square):
    config = SimulationConfig(system="walled-square-test")
    assert (config.n_x, config.area_method, config.system_strategy) == (4, "voronoi", walled_square)
    assert "walled-square-test" in config_module.SYSTEMS
    assert build_packing(config, sample_rng(1)).n_particles == 16
    cmds = build_lammps_input(config, 1)
    assert "boundary f p p" in cmds
    assert cmds.index("fix e2d all enforce2d") < cmds.index(walled_square.commands(config)[0]) < cmds.index("timestep 0.001")
    with pytest.raises(ValueError, match=r"^area_method must be one of \['voronoi'\] for the walled-square-test system \(got 'lattice'\)$"):
        SimulationConfig(system="walled-square-test", area_method="lattice")
    # replace() re-resolves the defaults of the new system
    assert config.replace(system="square").area_method == "lattice"
    assert SimulationConfig(system="square").replace(system="walled-square-test").n_x == 4


def test_register_system_rejects_bad_classes(walled_square):
    with pytest.raises(ValueError, match=r"system 'walled-square-test' is already registered \(WalledSquare\)"):
        register_system(type(walled_square))
    with pytest.raises(TypeError, match=r"a system must be a subclass of System"):
        register_system(dict)

    class NoArea(System):
        name = "no-area-test"
        area_methods = ("cells",)

    with pytest.raises(ValueError, match=r"NoArea.area_methods must be some of \['lattice', 'voronoi'\] \(got \['cells'\]\)"):
        register_system(NoArea)

    class BadDefault(System):
        name = "bad-default-test"
        defaults = {"area_method": "lattice"}
        area_methods = ("voronoi",)

    with pytest.raises(ValueError, match=r"BadDefault: default area_method 'lattice' is not in \['voronoi'\]"):
        register_system(BadDefault)
    assert "no-area-test" not in SYSTEMS and "bad-default-test" not in SYSTEMS
