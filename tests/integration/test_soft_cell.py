"""The soft engine behind Simulation, and the driven cell: soft against event-driven.

The engine protocol (same Run, same stats keys, the clock lands on period boundaries, state
round trip, the Verlet list against plain per-step cell lists, threads). The driven gas, soft
against event-driven, is the paper check ``soft_gas``: its quick mode runs in the slow tier
here, its pieces in the fast one.
"""
import numpy as np
import pytest

import edmd
from edmd import physics as ph
from edmd.engines.soft.engine import SoftEngine
from paper_checks import soft_gas
from paper_checks._common import Context
from paper_checks._records import piston_contacts

CELL = edmd.SpaceGrainsCell()


# -- the engine protocol --------------------------------------------------------------------------
def test_soft_simulation_runs_and_samples_like_the_event_one():
    grains = edmd.Grains(n_grains=40)
    soft = edmd.Simulation(CELL, grains, seed=2, engine="soft")
    hard = edmd.Simulation(CELL, grains, seed=2)
    assert hard.engine.name == "event" and soft.engine.name == "soft"
    np.testing.assert_array_equal(soft.positions, hard.positions)
    run = soft.run(2)
    ref = hard.run(2)
    assert isinstance(run, edmd.Run)
    assert set(run.stats) == set(ref.stats)
    assert set(soft.engine.stats) == set(hard.engine.stats)
    assert soft.time == 2 * CELL.period
    np.testing.assert_allclose(run.times, ref.times)
    assert run.fillings.shape == ref.fillings.shape and run.transitions.shape == ref.transitions.shape
    assert np.all(run.fillings.sum(axis=1) == 40)
    assert np.all(run.transitions.sum(axis=(1, 2)) == 40)
    assert run.metadata["engine"] == "soft"
    steps = run.stats["events"]
    assert steps == pytest.approx(2 * CELL.period / soft.engine.time_step, abs=2)
    assert run.stats["piston_collisions"] > 0 and run.stats["tc_collisions"] == 0
    # the clock lands exactly on t_end, also for odd targets
    soft.engine.advance(soft.time + 1.234567e-5)
    assert soft.time == 2 * CELL.period + 1.234567e-5


def test_state_round_trip_continues_the_run():
    grains = edmd.Grains(n_grains=30, friction=0.4)
    sim = edmd.Simulation(CELL, grains, seed=4, engine="soft")
    sim.engine.advance(0.013)
    copy = SoftEngine(CELL, grains, **sim.engine.state())
    sim.engine.advance(0.02)
    copy.advance(0.02)
    np.testing.assert_allclose(copy.positions, sim.positions, rtol=0, atol=1e-12)
    np.testing.assert_allclose(copy.velocities, sim.velocities, rtol=0, atol=1e-9)
    np.testing.assert_allclose(copy.angular_velocities, sim.angular_velocities, rtol=0,
                               atol=1e-6)


@pytest.mark.parametrize("container", [CELL, edmd.PeriodicBox(length=6e-3, velocity_scale=1.0)],
                         ids=["cell", "box"])
def test_verlet_list_equals_cell_lists_every_step(container):
    """skin = 0 rebuilds the neighbour list at every step: the same trajectory."""
    grains = edmd.Grains(n_grains=80, friction=0.2)
    a = edmd.Simulation(container, grains, seed=9, engine="soft")
    b = edmd.Simulation(container, grains, seed=9, engine="soft", engine_options={"skin": 0.0})
    for sim in (a, b):
        sim.engine.advance(4e-3)
    assert b.engine.neighbour_rebuilds == b.engine.stats["events"] + 0
    assert a.engine.neighbour_rebuilds < a.engine.stats["events"] / 10
    assert a.engine.stats == b.engine.stats
    np.testing.assert_allclose(a.velocities, b.velocities, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.positions, b.positions, rtol=0, atol=1e-12)


def test_box_positions_are_folded():
    box = edmd.PeriodicBox(length=5e-3, velocity_scale=1.0)
    sim = edmd.Simulation(box, edmd.Grains(n_grains=30), seed=1, engine="soft")
    sim.run(duration=5e-3)
    p = sim.positions
    assert np.all(p >= 0) and np.all(p < box.length)


# -- the driven cell --------------------------------------------------------------------------------
THREADS = """
import json, sys
import numpy as np
import edmd
grains = edmd.Grains(n_grains=500, restitution=0.8, friction=0.3)
box = edmd.PeriodicBox(length=(500 * grains.volume / 0.25) ** (1 / 3))
out = {}
for key, threads in (("one", 1), ("two", 2), ("one again", 1)):
    sim = edmd.Simulation(box, grains, seed=3, engine="soft", engine_options={"threads": threads})
    run = sim.run(duration=1e-3, progress=False)
    out[key] = (np.concatenate([sim.positions, sim.velocities, sim.angular_velocities]).tolist(),
                run.stats["collisions"], run.metadata["soft.threads"])
json.dump(out, sys.stdout)
"""


def test_threads_do_not_change_the_run():
    """A dense soft gas (packing 0.25, several contacts per grain) advanced on 1 and 2 threads:
    the same contacts and the same state to the last bit (each grain adds its pairs up in its
    incidence list's order, whichever thread computed them), one thread repeatable to the last
    bit, and the thread count recorded. In a
    subprocess: the test process itself never starts OpenMP threads, which a later fork of a
    process pool would inherit badly."""
    import json
    import subprocess
    import sys

    import numba
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("this machine gives numba one thread: nothing to compare")
    done = subprocess.run([sys.executable, "-c", THREADS], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    runs = {k: (np.array(v[0]), v[1], v[2]) for k, v in json.loads(done.stdout).items()}
    assert runs["one"][1] > 500 and runs["one"][1] == runs["two"][1]
    np.testing.assert_array_equal(runs["two"][0], runs["one"][0])
    np.testing.assert_array_equal(runs["one again"][0], runs["one"][0])
    assert (runs["one"][2], runs["two"][2]) == (1, 2)


ADAPTIVE = """
import json, sys
import numpy as np
import edmd
from edmd.engines.soft import engine as se
grains = edmd.Grains(n_grains=se.PARALLEL_FROM, restitution=0.8, friction=0.3)
box = edmd.PeriodicBox(length=(grains.n_grains * grains.volume / 0.2) ** (1 / 3))
out = {}
def schedule(self):            # a schedule that changes threads and slice lengths every slice
    self.slices += 1
    return (1, 0.3) if self.slices % 2 else (2, 0.7)
for key in ("fixed", "adaptive", "switching"):
    if key == "switching":
        se.ThreadChoice.pick = schedule
    options = {"threads": 2} if key == "fixed" else {}
    sim = edmd.Simulation(box, grains, seed=3, engine="soft", engine_options=options)
    se.SLICE_GRAIN_STEPS = 20 * grains.n_grains           # slices of 20 steps
    sim.run(duration=6e-5, progress=False)
    choice = sim.engine.thread_choice
    out[key] = (np.concatenate([sim.positions, sim.velocities, sim.angular_velocities]).tolist(),
                None if choice is None else choice.slices, sim.metadata()["soft.adaptive_threads"])
json.dump(out, sys.stdout)
"""


def test_adaptive_threads_do_not_change_the_run():
    """The default from PARALLEL_FROM grains on runs each slice on one thread or on all
    (ThreadChoice): whatever the schedule of threads and slice lengths, the run is the one of
    a fixed two-thread run, to the last bit. In a subprocess (OpenMP threads stay out of the
    test process)."""
    import json
    import subprocess
    import sys

    import numba
    if numba.config.NUMBA_NUM_THREADS != 2:
        pytest.skip("written for numba's two threads of the test machine")
    done = subprocess.run([sys.executable, "-c", ADAPTIVE], capture_output=True, text=True,
                          timeout=900)
    assert done.returncode == 0, done.stderr[-2000:]
    runs = json.loads(done.stdout)
    assert runs["fixed"][1:] == [None, False]
    assert runs["adaptive"][2] and runs["adaptive"][1] >= 3 and runs["switching"][1] >= 3
    np.testing.assert_array_equal(runs["adaptive"][0], runs["fixed"][0])
    np.testing.assert_array_equal(runs["switching"][0], runs["fixed"][0])


def test_thread_choice_follows_the_faster_and_probes_the_other():
    from edmd.engines.soft.engine import PROBE_EVERY, PROBE_SHARE, ThreadChoice
    choice = ThreadChoice(2)
    assert choice.pick() == (2, PROBE_SHARE)    # both first tried on a short slice
    choice.took(2, 3e-3)                       # two threads slow (a busy core)
    assert choice.pick() == (1, PROBE_SHARE)
    choice.took(1, 1e-3)
    picks = []
    for _ in range(2 * PROBE_EVERY):
        picks.append(choice.pick())
        choice.took(picks[-1][0], 1e-3 if picks[-1][0] == 1 else 3e-3)
    assert picks.count((2, PROBE_SHARE)) == 2 and picks.count((1, 1.0)) == 2 * PROBE_EVERY - 2
    choice.took(2, 0.5e-3)                     # the other core freed
    assert choice.pick()[0] == 2


def test_threads_out_of_range_are_refused():
    grains = edmd.Grains(n_grains=20)
    for bad in (0, 1.5, 10**6):
        with pytest.raises(edmd.params.ParameterError, match=f"threads={bad!r} must be an integer in"):
            edmd.Simulation(edmd.SpaceGrainsCell(), grains, seed=3, engine="soft",
                            engine_options={"threads": bad})


# -- the driven gas, soft against event-driven (paper_checks soft_gas) ---------------------------
def test_piston_contacts_group_the_tc_chatter():
    """A grain's re-hits on the same piston less than t_c apart are one contact (the soft
    model's sustained contact); other grains, the other piston and later hits count."""
    tc = 1e-4
    rows = [(0.10, 1, 0), (0.10 + 0.8 * tc, 1, 0), (0.10 + 1.6 * tc, 1, 0), (0.30, 1, 0),
            (0.10 + 0.5 * tc, 1, 1), (0.15, 2, 0)]
    log = np.array([(t, ph.EV_PISTON, g, c) for t, g, c in rows]
                   + [(0.2, ph.EV_PAIR, 1, 2), (0.25, ph.EV_WALL, 1, 0)], float)
    assert piston_contacts(log, 0.0, 1.0, tc) == 4
    assert piston_contacts(log, 0.2, 1.0, tc) == 1
    assert piston_contacts(log[::-1], 0.0, 1.0, tc) == 4         # the log's order does not matter


def test_gas_comparison_in_standard_errors():
    rng = np.random.default_rng(1)

    def records(shift):
        return [{**{k: rng.normal(1.0 + shift, 0.1, 4) for k in soft_gas.OBSERVABLES},
                 "profile": rng.normal(0.1, 0.01, (4, 10))} for _ in range(50)]
    event = soft_gas.pooled(records(0.0))
    z, zp, chi2 = soft_gas.compare(soft_gas.pooled(records(0.0)), event)
    assert max(abs(v) for v in z.values()) < 4 and chi2 < 40
    z, _, _ = soft_gas.compare(soft_gas.pooled(records(0.05)), event)   # 5 % hot: 7 sigma
    assert min(z.values()) > 4


def test_gas_plan_gives_each_variant_its_soft_runs_and_shares_equal_event_runs():
    runs = soft_gas.plan(quick=False)
    soft = [r.name for by in runs.values() for r in by["soft"]]
    assert len(set(soft)) == 8 + 8 + 4
    assert runs["smooth"]["event"] == runs["soft k_n x 4"]["event"]   # k_n is the soft model's
    assert len({r.name for by in runs.values() for r in by["event"]}) == 2 * 48
    assert list(soft_gas.plan(quick=True)) == ["smooth", "friction mu = 0.3"]
    rough = runs["friction mu = 0.3"]
    assert rough["event"][0].params["tangential_restitution"] == pytest.approx(0.0, abs=1e-3)
    assert "tangential_restitution" not in rough["soft"][0].params
    stiff = dict(runs["soft k_n x 4"]["soft"][0].params["engine_options"])
    assert stiff["impact_speed"] == pytest.approx(2 * CELL.impact_speed)


@pytest.mark.slow
def test_driven_gas_quick_check(tmp_path):
    """``paper_checks soft_gas --quick``: the paper's cell with 250 grains, 25 periods, smooth
    and rough (mu = 0.3), 4 soft against 16 event seeds: every run on record, every observable
    within 3.5 standard errors, the rough profile's chi2 below 3 per bin (the full mode's
    criteria; its numbers are in paper_checks/README.md)."""
    rows = soft_gas.run(Context(out=tmp_path, quick=True, jobs=2))
    for row in rows:
        print(row.line())
    assert len(rows) == 1 + 2 * 5
    assert [row.line() for row in rows if not row.passed] == []
    assert (tmp_path / "soft_gas_profiles.png").stat().st_size > 10_000
