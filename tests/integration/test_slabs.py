"""Cells built from parts: slabs (partitions of any thickness, blocks) met exactly by the event
engine at their faces, edges and corners; zero thickness reproduces the zero-thickness walls of
before event for event; no grain ever enters a slab."""
import dataclasses
import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

import edmd
from edmd import layout as lay
from edmd import physics as ph
from edmd import surfaces as sf
from edmd.params import INERTIA_FACTOR

G = 9.81
DATA = Path(__file__).parent.parent / "data"
BLOCK = edmd.Slab((10e-3, 12e-3, -8e-3), (18e-3, 16e-3, 6e-3))
CELL_WITH_BLOCK = edmd.Container(size=(30e-3, 30e-3, 60e-3), pistons=edmd.Pistons(5e-3, 10.0, 50e-3),
                                 slabs=[BLOCK])


def fingerprint(sim, n_periods) -> dict:
    """Events, collisions, final fillings and a hash of the final engine state of a run."""
    run = sim.run(n_periods)
    e = sim.engine
    h = hashlib.sha256()
    for a in (e.pos, e.vel, e.omega, e.t_upd):
        h.update(np.ascontiguousarray(a + 0.0).tobytes())   # -0.0 and 0.0 alike
    return {"events": int(run.stats["events"]), "pair": int(run.stats["collisions"]),
            "wall": int(run.stats["wall_collisions"]), "piston": int(run.stats["piston_collisions"]),
            "fillings": run.fillings[-1].tolist(), "sha256": h.hexdigest()}


def test_zero_thickness_reproduces_the_walls_of_before_event_for_event():
    """The paper's cell (N = 4200, 30 periods) and a shaken box whose partitions stand 5 mm
    above the floor (300 grains, 30 periods, the curved paths of the field): the same final
    state to the last bit as the zero-thickness walls before slabs (tests/data)."""
    ref = json.loads((DATA / "zero_thickness_runs.json").read_text())
    sim = edmd.Simulation(edmd.SpaceGrainsCell(), edmd.Grains.paper(4200), seed=1)
    assert fingerprint(sim, 30) == ref["paper_cell_4200_30"]
    box = edmd.ShakenBox(partition_gap=5e-3, partition_height=30e-3)
    sim = edmd.Simulation(box, edmd.Grains.paper(300), seed=1)
    assert fingerprint(sim, 30) == ref["shaken_box_gap_300_30"]


def _nearest_point(p, slab):
    return np.clip(p, slab.lo, slab.hi)


def _first_contact(container, x0, v0, grains):
    """One grain from x0 with v0 [m, m/s] until its first wall event: (time, kind, position at
    contact, velocity and spin after)."""
    sim = edmd.Simulation(container, grains, seed=0, positions=[x0], velocities=[v0],
                          engine_options={"log_size": 1})
    e = sim.engine
    t = 0.0
    while len(e.logged_events) == 0:
        t += 1e-3
        e.advance(t)
    t_hit, kind, _, code = e.logged_events[0]
    assert code == sf.SLAB_CODE                      # the block, not a wall
    p = np.array(x0) + np.array(v0) * t_hit
    return t_hit, int(kind), p, e.vel[0].copy(), e.omega[0].copy()


# where a grain of radius R meets the block: the feature's point c, the direction u from it to
# the grain's centre at the contact, and the velocity (an oblique approach)
R = 0.5e-3
TARGETS = {"face": ((14e-3, 14e-3, 6e-3), (0, 0, 1), (0.05, -0.03, -0.4)),
           "edge": ((18e-3, 14e-3, 6e-3), (1, 0, 1), (-0.3, 0.02, -0.3)),
           "corner": ((18e-3, 16e-3, 6e-3), (1, 1, 1), (-0.3, -0.25, -0.32))}


def _start(target, before=0.01):
    """The start that reaches the target's contact ``before`` [s] later on a straight path."""
    c, u, v0 = (np.array(x, float) for x in TARGETS[target])
    return c + R * u / np.linalg.norm(u) - v0 * before, v0


@pytest.mark.parametrize("target", sorted(TARGETS))
def test_a_grain_reflects_exactly_at_each_face_edge_and_corner(target):
    """eps = 1, smooth: the contact lies R from the block's nearest point (the target), the
    normal velocity is reversed along the line to that point and the speed is kept; rough
    with eps = 0.8: the normal velocity is -eps times the incoming one and the angular
    momentum about the contact point is conserved (the impulse acts there)."""
    x0, v0 = _start(target)
    grains = edmd.Grains(n_grains=1, restitution=1.0, radius=R)
    t, kind, p, v, _ = _first_contact(CELL_WITH_BLOCK, x0, v0, grains)
    assert kind == (ph.EV_WALL if target == "face" else ph.EV_EDGE)
    assert t == pytest.approx(0.01, rel=1e-9)
    c = _nearest_point(p, BLOCK)
    np.testing.assert_allclose(c, TARGETS[target][0], rtol=0, atol=1e-12)
    n = (c - p) / np.linalg.norm(c - p)
    assert np.linalg.norm(c - p) == pytest.approx(R, rel=1e-9)
    np.testing.assert_allclose(v, v0 - 2 * np.dot(v0, n) * n, rtol=0, atol=1e-14)
    assert np.dot(v, v) == pytest.approx(np.dot(v0, v0), rel=1e-14)
    rough = edmd.Grains(n_grains=1, restitution=0.8, friction=0.3, tangential_restitution=0.35,
                        radius=R)
    t, _, p, v, w = _first_contact(CELL_WITH_BLOCK, x0, v0, rough)
    c = _nearest_point(p, BLOCK)
    n = (c - p) / np.linalg.norm(c - p)
    assert np.dot(v, n) == pytest.approx(-0.8 * np.dot(v0, n), rel=1e-12)
    inertia = INERTIA_FACTOR * R**2                                   # per unit mass
    before = np.cross(p - c, v0)
    after = np.cross(p - c, v) + inertia * w
    np.testing.assert_allclose(after, before, rtol=0, atol=1e-12 * R * np.linalg.norm(v0))
    assert np.linalg.norm(w) > 0                                      # friction acted


@pytest.mark.parametrize("gravity", [(0.0, 0.0, -G), (-4.0, 3.0, -8.0)])
@pytest.mark.parametrize("layout", ["thick", "block"])
def test_elastic_grains_keep_their_energy_with_slabs_in_gravity(gravity, layout):
    """eps = 1, smooth, no TC rule: kinetic + potential energy is conserved to round-off through
    contacts with thick partitions (faces, edges) and a free block (and its corners) along the
    curved paths of a field (the conservative search on a slab's distance)."""
    if layout == "thick":
        cell = edmd.SpaceGrainsCell(amplitude=0.0, gravity=gravity, partition_thickness=3e-3)
    else:
        cell = edmd.Container(size=(30e-3, 30e-3, 50e-3), pistons=edmd.Pistons(0.0, 10.0, 50e-3),
                              slabs=[BLOCK], gravity=gravity)
    grains = edmd.Grains(n_grains=200, restitution=1.0, tc=0.0)
    sim = edmd.Simulation(cell, grains, seed=4)
    g = np.array(gravity)

    def energy():
        return sim.kinetic_energy() - grains.mass * float(np.sum(sim.positions @ g))
    e0 = energy()
    sim.run(duration=0.3, progress=False)
    st = sim.engine.stats
    assert st["wall_collisions"] > 100 and st["edge_collisions"] > 0
    assert energy() == pytest.approx(e0, rel=1e-11)
    _assert_outside_slabs(sim)


@pytest.mark.parametrize("engine", ["event", "soft"])
def test_a_slab_of_its_own_material_restitutes_its_own(engine):
    """Rough grains (wall restitution 0.9, mu 0.3) in a cell whose block has restitution 0.5
    and no friction: a grain meeting the block's top face obliquely leaves with -0.5 times its
    normal velocity, its tangential velocity and spin untouched; one meeting a side wall
    head-on leaves with -0.9 times its own. The event engine exactly; the soft engine exactly
    as smooth grains of wall restitution 0.5 meet a block of no material of its own (both
    0.2013 for 0.2: its contact's discretisation at eps 0.5, 0.2005 at a quarter of the step)."""
    own = edmd.Slab(BLOCK.lo, BLOCK.hi, restitution=0.5, friction=0.0)
    cell = dataclasses.replace(CELL_WITH_BLOCK, slabs=[own])
    x0, v0 = _start("face")
    x1, v1 = np.array([3e-3, 25e-3, -15e-3]), np.array([-0.4, 0.0, 0.0])

    def after(container, **grains):
        sim = edmd.Simulation(container, edmd.Grains(n_grains=2, radius=R, **grains), seed=0,
                              positions=[x0, x1], velocities=[v0, v1], engine=engine)
        sim.engine.advance(0.0105)
        return sim.velocities, sim.angular_velocities

    v, w = after(cell, restitution=0.9, friction=0.3)
    tol = 1e-12 if engine == "event" else 1e-2
    assert v[0, 2] == pytest.approx(-0.5 * v0[2], rel=tol)
    np.testing.assert_allclose(v[0, :2], v0[:2], rtol=1e-12)
    assert np.abs(w[0]).max() < 1e-9
    assert v[1, 0] == pytest.approx(-0.9 * v1[0], rel=tol)
    if engine == "soft":
        reference, _ = after(CELL_WITH_BLOCK, restitution=0.9, wall_restitution=0.5)
        np.testing.assert_allclose(v[0], reference[0], rtol=1e-12)


def _assert_outside_slabs(sim):
    g = sim.container.kernel_array()
    p = sim.positions
    for i in range(lay.n_slabs(g)):
        o = np.array([sf.slab_offsets(*q, g, i) for q in p])
        assert np.sqrt((o**2).sum(axis=1)).min() >= sim.grains.radius * (1 - 1e-9)


@pytest.mark.parametrize("container", [
    edmd.SpaceGrainsCell(partition_thickness=2e-3, partition_height=20e-3),
    CELL_WITH_BLOCK,
    edmd.ShakenBox(width=20e-3, height=40e-3, amplitude=1.5e-3, frequency=20.0,
                   partition_height=15e-3, partition_gap=3e-3, partition_thickness=2e-3,
                   compartments=(2, 2)),
], ids=["thick-cell", "block", "thick-shaken-box"])
def test_oracle_follows_the_engine_with_slabs(container):
    """The pure-Python oracle and the compiled scheduler: the same physical events, bit for bit,
    with thick partitions and a block (straight paths) and thick partitions in a shaken box."""
    grains = edmd.Grains(n_grains=40, radius=1e-3, restitution=0.8, friction=0.3)
    runs = {}
    for engine in ("event", "oracle"):
        sim = edmd.Simulation(container, grains, seed=2, engine=engine,
                              engine_options={"log_size": 3000})
        sim.run(duration=1.0, progress=False)
        runs[engine] = sim.engine.logged_events
    a, b = runs["event"], runs["oracle"]
    assert len(a) > 500 and ph.EV_EDGE in set(a[:, 1].astype(int))
    assert np.array_equal(a, b)


def _dense_run(n_periods, n_grains):
    cell = edmd.SpaceGrainsCell(partition_thickness=4e-3)
    sim = edmd.Simulation(cell, edmd.Grains.paper(n_grains), seed=3,
                          fillings=(n_grains - 30, 10, 10, 10))
    sim.run(n_periods, callback=lambda s, k: _assert_outside_slabs(s))
    return sim


def test_no_grain_enters_a_thick_partition_in_a_cluster():
    """A cluster pressed against 4 mm partitions (reduced; the slow tier runs 10^8 events)."""
    sim = _dense_run(20, 1500)
    assert sim.engine.stats["edge_collisions"] > 0


@pytest.mark.slow
def test_no_grain_enters_a_thick_partition_in_1e8_events():
    sim = _dense_run(1, 3000)
    while sim.engine.stats["events"] < 1e8:
        sim.run(50, callback=lambda s, k: _assert_outside_slabs(s))


def test_containers_of_parts_through_files_and_the_command_line(tmp_path):
    sim = edmd.Simulation(CELL_WITH_BLOCK, edmd.Grains(n_grains=50), seed=1)
    sim.run(3, out=tmp_path / "block.h5")
    rf = edmd.read_run_file(tmp_path / "block.h5")
    assert rf.container == CELL_WITH_BLOCK
    lossy = dataclasses.replace(CELL_WITH_BLOCK, slabs=[edmd.Slab(BLOCK.lo, BLOCK.hi, restitution=0.5)])
    edmd.Simulation(lossy, edmd.Grains(n_grains=20), seed=1).run(1, out=tmp_path / "lossy.h5")
    assert edmd.read_run_file(tmp_path / "lossy.h5").container == lossy
    again = edmd.Simulation.resume(tmp_path / "block.h5", n_periods=5)
    assert again.n_samples == 5
    res = edmd.sweep({"container": CELL_WITH_BLOCK}, {"n_grains": [30, 40]}, n_periods=2,
                     out_dir=tmp_path / "sweep", executor=None, progress=False)
    assert len(res.runs) == 2 and not res.failed
    assert all(edmd.read_run_file(p).container == CELL_WITH_BLOCK for p in res.table()["path"])
    import matplotlib
    matplotlib.use("Agg")
    from edmd import plot
    fig = plot.cell_picture(*plot.frame(rf, -1)[:1], rf.container, 0.5e-3)
    assert len(fig.axes) == 2                 # the 3D snapshot and one top view per compartment
    from edmd.cli import main
    assert main(["run", "--grains", "60", "--periods", "2", "--partition-thickness", "2",
                 "--out", str(tmp_path / "thick.h5"), "--quiet"]) == 0
    rf = edmd.read_run_file(tmp_path / "thick.h5")
    assert rf.container.partition_thickness == pytest.approx(2e-3)
    assert "(2 mm thick)" in edmd.files.describe(rf)
    assert main(["sweep", "--grains", "30", "--periods", "1", "--vary", "partition-thickness=0,2",
                 "--out-dir", str(tmp_path / "thick"), "--workers", "1", "--quiet"]) == 0
    found = sorted(edmd.read_run_file(p).container.partition_thickness
                   for p in (tmp_path / "thick").glob("*.h5"))
    assert found == pytest.approx([0.0, 2e-3])
    assert main(["run", "--container", "shaken-box", "--grains", "40", "--periods", "1",
                 "--partition-restitution", "0.6", "--out", str(tmp_path / "box.h5"), "--quiet"]) == 0
    box = edmd.read_run_file(tmp_path / "box.h5").container
    assert box.partition_restitution == 0.6 and box.partition_friction is None
    assert "eps 0.6" in box.summary()


def test_slab_and_container_parameters_are_refused_by_name():
    with pytest.raises(edmd.params.ParameterError, match="hi=.* is out of range"):
        edmd.Slab((0, 0, 0), (1e-3, -1e-3, 1e-3))
    with pytest.raises(edmd.params.ParameterError, match="slabs\\[0\\]"):
        edmd.Container(size=(30e-3, 30e-3, 60e-3), pistons=edmd.Pistons(5e-3, 10.0, 50e-3),
                       slabs=[edmd.Slab((0, 0, -24e-3), (1e-3, 1e-3, 0))])    # in the pistons' way
    with pytest.raises(edmd.params.ParameterError, match="partition_thickness"):
        edmd.SpaceGrainsCell(partition_thickness=20e-3)
    with pytest.raises(edmd.params.ParameterError, match="shaking"):
        edmd.Container(size=(30e-3, 30e-3, 60e-3), pistons=edmd.Pistons(5e-3, 10.0, 50e-3),
                       shaking=(1e-3, 20.0))
    assert math.isclose(edmd.SpaceGrainsCell(partition_thickness=2e-3).container().min_volume,
                        30e-3 * 30e-3 * 40e-3 - 2e-3 * 30e-3 * 30e-3 - 2 * 2e-3 * 14e-3 * 30e-3)
