"""Parameter objects reject bad values at construction, naming the parameter and the range."""
import math

import pytest

import edmd


@pytest.mark.parametrize("kwargs, name", [
    ({"n_grains": 0}, "n_grains"),
    ({"n_grains": 2.5}, "n_grains"),
    ({"n_grains": 10, "restitution": 0.0}, "restitution"),
    ({"n_grains": 10, "restitution": 1.2}, "restitution"),
    ({"n_grains": 10, "wall_restitution": -0.1}, "wall_restitution"),
    ({"n_grains": 10, "radius": -1e-3}, "radius"),
    ({"n_grains": 10, "friction": -0.5}, "friction"),
    ({"n_grains": 10, "tangential_restitution": 1.5}, "tangential_restitution"),
    ({"n_grains": 10, "tc": -1.0}, "tc"),
    ({"n_grains": 10, "density": 0.0}, "density"),
])
def test_grains_reject_bad_values(kwargs, name):
    with pytest.raises(ValueError, match=name):
        edmd.Grains(**kwargs)


@pytest.mark.parametrize("kwargs, name", [
    ({"width": 0.0}, "width"),
    ({"amplitude": 0.03}, "amplitude"),
    ({"frequency": -1.0}, "frequency"),
    ({"partition_height": 0.041}, "partition_height"),
    ({"compartments": (0, 2)}, "compartments"),
    ({"compartments": (2,)}, "compartments"),
    ({"compartments": 4}, "compartments"),
    ({"drive_stop": 0.05}, "drive_stop"),
])
def test_cell_rejects_bad_values(kwargs, name):
    with pytest.raises(ValueError, match=name):
        edmd.SpaceGrainsCell(**kwargs)


def test_error_states_the_allowed_range():
    with pytest.raises(ValueError, match=r"in \(0, 1\]"):
        edmd.Grains(n_grains=1, restitution=2.0)


def test_simulation_rejects_grains_that_cannot_fit():
    cell = edmd.SpaceGrainsCell()
    with pytest.raises(ValueError, match="n_grains"):
        edmd.Simulation(cell, edmd.Grains(n_grains=200_000))
    with pytest.raises(ValueError, match="partition_height"):
        edmd.Simulation(edmd.SpaceGrainsCell(partition_height=39e-3), edmd.Grains(n_grains=10))
    with pytest.raises(ValueError, match="engine"):
        edmd.Simulation(cell, edmd.Grains(n_grains=10), engine="dem")


def test_paper_defaults_and_derived_numbers():
    cell = edmd.SpaceGrainsCell()
    assert (cell.width, cell.piston_distance, cell.amplitude) == (30e-3, 50e-3, 5e-3)
    assert (cell.frequency, cell.partition_height, cell.compartments) == (10.0, 30e-3, (2, 2))
    assert cell.max_volume == pytest.approx(60e-3 * 30e-3 * 30e-3)
    assert cell.piston_speed == pytest.approx(5e-3 * 2 * math.pi * 10)
    g = edmd.Grains(n_grains=1)
    soft = edmd.SoftContact.from_grains(g, cell.impact_speed)
    # SPEC: k_n about 1.0e4 N/m, t_contact about 2.5e-5 s (pi R / (100 v) for eps -> 1)
    assert soft.stiffness == pytest.approx(1.03e4, rel=0.01)
    assert soft.contact_duration == pytest.approx(2.5e-5, rel=0.03)
    assert g.tc_for(cell.impact_speed) == soft.contact_duration
