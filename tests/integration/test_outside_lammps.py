"""LAMMPS beside our engines (issue: an outside code): the contact law maps exactly onto
LAMMPS' granular models (a grain on the floor, two grains head-on: LAMMPS and our soft engine
restitute the same to the discretisation), the sampling steps, and the check's quick mode
(slow tier). Skipped where LAMMPS is not installed (``pip install -e '.[lammps]'``)."""
import math

import numpy as np
import pytest

import edmd
from edmd.engines.soft.engine import SoftEngine
from paper_checks import _outside as o
from paper_checks import outside_lammps as ol
from paper_checks._common import Context

needs_lammps = pytest.mark.skipif(not o.available(), reason="LAMMPS is not installed (pip install -e '.[lammps]')")
BOX = edmd.ShakenBox(width=25e-3, depth=25e-3, height=100e-3, amplitude=0.0, gravity=0.0,
                     partition_height=0.0, compartments=(1, 1))


def _after(grains, pos, vel, steps, finer=1, container=BOX):
    """Velocities after ``steps`` time steps of the soft engine and of LAMMPS from (pos, vel)
    in ``container``, with the soft engine's contact law and its time step / ``finer`` (made
    a sampled one)."""
    dt = SoftEngine(container, grains, pos, vel, impact_speed=o.IMPACT_SPEED, threads=1).time_step / finer
    dt = o.sampled_step(container.period if container.amplitude else 0.025, dt)[0]
    soft = SoftEngine(container, grains, pos, vel, impact_speed=o.IMPACT_SPEED, threads=1, dt=dt)
    steps *= finer
    law = o.contact_law(soft)
    lmp = o.open_lammps(container, grains, law, dt, pos, vel)
    try:
        lmp.command(f"run {steps}")
        theirs = lmp.numpy.extract_atom("v")[:grains.n_grains].copy()
    finally:
        lmp.close()
    soft.advance(steps * law["dt"])
    return soft.vel.copy(), theirs, soft


@needs_lammps
def test_a_grain_on_the_floor_restitutes_alike():
    g = edmd.Grains(n_grains=1, restitution=0.8)
    pos, vel = np.array([[12e-3, 12e-3, g.radius + 1e-5]]), np.array([[0.0, 0.0, -0.3]])
    ours, theirs, soft = _after(g, pos, vel, 300)
    assert ours[0, 2] > 0 and theirs[0, 2] > 0                     # bounced, both
    assert theirs[0, 2] == pytest.approx(ours[0, 2], rel=2e-3)
    assert theirs[0, 2] / 0.3 == pytest.approx(0.8, abs=5e-3)      # eps, to the discretisation


@needs_lammps
def test_two_grains_head_on_restitute_alike():
    """At the soft engine's step (50 a pair contact) LAMMPS restitutes 0.697 for eps 0.7 and
    ours 0.6994: LAMMPS' error is of first order in the step (0.7037, 0.7018, 0.6997 at a half,
    a quarter, an eighth of it; where the contact starts within a step), ours of second order
    (0.69985, 0.69996, 0.69999). So the two agree to 0.5 % at the step the runs take and to
    0.05 % at an eighth of it."""
    g = edmd.Grains(n_grains=2, restitution=0.7)
    r = g.radius
    pos = np.array([[12e-3 - r - 5e-6, 12e-3, 50e-3], [12e-3 + r + 5e-6, 12e-3, 50e-3]])
    vel = np.array([[0.2, 0.0, 0.0], [-0.2, 0.0, 0.0]])
    for finer, rel in ((1, 5e-3), (8, 5e-4)):
        ours, theirs, _ = _after(g, pos, vel, 200, finer)
        eps_ours, eps_theirs = (ours[1, 0] - ours[0, 0]) / 0.4, (theirs[1, 0] - theirs[0, 0]) / 0.4
        assert eps_theirs == pytest.approx(eps_ours, rel=rel)
        assert eps_ours == pytest.approx(0.7, rel=1e-3)


@needs_lammps
def test_a_grain_on_a_partitions_edge_reflects_alike():
    """Elastic smooth grain onto the top edge of a 1 mm partition of the paper's cell (a region
    block in LAMMPS): both codes reflect it along the line to the edge, to 1e-3."""
    cell = edmd.SpaceGrainsCell(partition_thickness=1e-3)
    g = edmd.Grains(n_grains=1, restitution=1.0)
    d = np.array([-1.0, 0.0, -1.0]) / math.sqrt(2)             # towards the edge x = 15.5 mm, z = 15 mm
    pos = (np.array([15.5e-3, 7e-3, 15e-3]) - d * (g.radius + 2e-5))[None]
    ours, theirs, _ = _after(g, pos, 0.3 * d[None], 400, container=cell)
    np.testing.assert_allclose(ours[0], -0.3 * d, atol=3e-4)
    np.testing.assert_allclose(theirs[0], ours[0], atol=3e-4)
    with pytest.raises(ValueError, match="thickness"):
        o.slab_commands(edmd.SpaceGrainsCell(), {"kn": 1.0, "eps_wall": 0.9, "xgt_wall": 1.0, "mu": 0.0})


@needs_lammps
def test_a_moving_piston_kicks_alike():
    """A grain at rest 4.2 mm above the bottom piston's mid-position (the paper's cell, no
    partitions) is hit as the piston rises (at 0.14 T, at 0.2 m/s; it leaves at 0.378 m/s): LAMMPS' wiggling wall,
    its cosine turned into our sine by the deck's quarter period before the atoms, kicks it
    as our piston does, to 1 %; hit a quarter period late or by a wall wiggling about
    another centre, the grain would leave at another speed (or not at all)."""
    cell = edmd.SpaceGrainsCell(partition_height=0.0)
    g = edmd.Grains(n_grains=1, restitution=0.85)
    pos, vel = np.array([[15e-3, 15e-3, -20.7e-3]]), np.zeros((1, 3))
    ours, theirs, _ = _after(g, pos, vel, 40000, container=cell)
    assert ours[0, 2] > 0.2                                          # kicked up
    assert theirs[0, 2] == pytest.approx(ours[0, 2], rel=1e-2)
    with pytest.raises(ValueError, match="quarter period"):
        o.cell_commands(cell, o.contact_law(SoftEngine(cell, g, pos, vel, threads=1)), 3e-7)


def test_the_sampled_step_divides_a_sampling_interval():
    dt, k = o.sampled_step(0.025, 6.3e-7)
    assert dt <= 6.3e-7 and k % o.CONTACT_STRIDE == 0
    assert k * dt == pytest.approx(0.025 / o.PHASES, rel=1e-12)
    assert 6.3e-7 / dt < 1 + o.CONTACT_STRIDE / k


def test_the_blocks_and_the_profile_statistic():
    rng = np.random.default_rng(1)
    rec = lambda: {"height": rng.normal(1, 0.1, 80), "ke": rng.normal(2, 0.1, (80, o.PHASES)),  # noqa: E731
                   "floor": rng.normal(3, 0.1, 80),
                   "profile": rng.poisson(100, (80, len(o.HEIGHT_BINS) - 1))}
    a, b = ol.blocks([rec(), rec()]), ol.blocks([rec(), rec()])
    assert len(a["height"]) == 2 * 80 // o.BLOCK
    assert ol.mean_err(a["height"])[0] == pytest.approx(1, abs=0.02)
    chi2, bins = ol.profile_chi2(a["profile"], b["profile"])
    assert bins == len(o.HEIGHT_BINS) - 1 and chi2 < 3                  # the same law
    b["profile"][:, 0] *= 1.5
    assert ol.profile_chi2(a["profile"], b["profile"])[0] > 3            # a different one
    assert ol.amplitude(8.0) * (2 * math.pi * 40) ** 2 / 9.81 == pytest.approx(8.0)


@pytest.mark.slow
@needs_lammps
def test_quick_check(tmp_path):
    rows = ol.run(Context(out=tmp_path, quick=True, jobs=1))
    assert rows[0].passed and rows[0].ours == len(ol.plan(Context(out=tmp_path, quick=True))) == 14
    # the gas (each scalar, merged hits and profile per engine), Eggers' a, b and N_c, the cell
    # (energy and profile of four codes), the compartment (energy, profile, D, phase profiles)
    assert sum("against LAMMPS" in r.quantity for r in rows) == 2 * (len(ol.SCALARS) + 1) + 1 + 3 + 8 + 4
    assert {r.status for r in rows[1:]} == {"INFO"}                     # a few periods inform
    eggers = [r for r in rows if r.quantity.startswith("Eggers' box (A")]
    assert len(eggers) == 2 and all(r.ours > 0 and r.paper > 0 for r in eggers)   # b and a fitted
    for name in ("outside_lammps.png", "outside_lammps_cells.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_the_cell_blocks_and_the_eggers_fit():
    """Block values of cell records, and Eggers' F fitted to synthetic outflows drawn from a
    known F (binomial outflows of a two-compartment box): b back within its jackknife error."""
    import reduced
    rng = np.random.default_rng(3)
    rec = {"ke": rng.normal(1.0, 0.1, (10, 4)), "D": rng.normal(0.2, 0.01, (10, 4)),
           "zprof": rng.poisson(20, (10, 4, 30)).astype(np.int16)}
    b = ol.cell_blocks([rec, rec], 5)
    assert b["ke"].shape == (4, 4) and b["D"].shape == (4,) and b["phase_profile"].shape == (4, 4, 30)
    np.testing.assert_allclose(b["profile"].sum(axis=1), 1.0)
    F = reduced.EggersFlux(a=2e-4, b=2.5e-5)
    records = []
    for n0 in (200, 400, 600, 300):
        fill, trans = [np.array([n0, 0])], []
        for _ in range(300):
            x = rng.binomial(fill[-1], np.minimum(F(fill[-1].astype(float)) / np.maximum(fill[-1], 1), 1.0))
            t = np.diag(fill[-1] - x) + np.array([[0, x[0]], [x[1], 0]])
            trans.append(t)
            fill.append(t.sum(axis=0))
        records.append({"fillings": np.array(fill), "transitions": np.array(trans)})
    fit = ol.eggers_flux(records)
    assert abs(fit["b"] - 2.5e-5) < 3.5 * fit["err_b"] + 1e-6 and fit["err_b"] > 0
