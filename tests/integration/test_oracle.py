"""The compiled scheduler against the pure-Python oracle, event by event.

Both share the physics functions and every prediction is a function of the lazy grain states
alone, so the two sequences of physical events (time, kind, grains or wall) must be
identical: same kinds and partners, same times to the last bit.
"""
import numpy as np
import pytest

import edmd

CASES = {
    "box-elastic": (edmd.PeriodicBox(length=0.006), dict(n_grains=30, restitution=1.0), 2000, 1.0),
    "cell-2x2": (edmd.SpaceGrainsCell(), dict(n_grains=40, restitution=0.9), 600, 0.6),
    "cell-2x2-pistons-together": (edmd.SpaceGrainsCell(piston_phase=np.pi),
                                  dict(n_grains=40, restitution=0.9), 600, 0.6),
    "cell-2x2-partitions-of-their-own": (edmd.SpaceGrainsCell(partition_restitution=1.0, partition_friction=0.0,
                                                              partition_thickness=1e-3),
                                         dict(n_grains=40, restitution=0.9, friction=0.3), 600, 0.6),
    "small-cell-dense": (edmd.SpaceGrainsCell(width=12e-3, piston_distance=20e-3, amplitude=3e-3,
                                              partition_height=8e-3),
                         dict(n_grains=60, restitution=0.95), 1500, 0.5),
    "cell-3x3-rough": (edmd.SpaceGrainsCell(width=15e-3, piston_distance=20e-3, amplitude=4e-3,
                                            partition_height=6e-3, compartments=(3, 3)),
                       dict(n_grains=40, restitution=0.9, friction=0.3), 1000, 0.5),
    "row-1x4-stopped": (edmd.SpaceGrainsCell(width=8e-3, depth=32e-3, piston_distance=20e-3,
                                             amplitude=3e-3, partition_height=8e-3,
                                             compartments=(1, 4), drive_stop=0.2),
                        dict(n_grains=40, restitution=0.95), 1000, 0.5),
}


@pytest.mark.parametrize("name", list(CASES))
def test_kernel_matches_oracle_event_by_event(name):
    container, gkw, n_log, duration = CASES[name]
    grains = edmd.Grains(**gkw)
    fast = edmd.Simulation(container, grains, seed=3, engine_options={"log_size": n_log})
    slow = edmd.Simulation(container, grains, seed=3, engine="oracle",
                           engine_options={"log_size": n_log})
    fast.engine.advance(duration)
    slow.engine.advance(duration)
    a, b = fast.engine.logged_events, slow.engine.logged_events
    assert len(a) == len(b) >= min(n_log, 300)
    kinds = set(a[:, 1].astype(int))
    if isinstance(container, edmd.SpaceGrainsCell):
        assert {2, 4} <= kinds                  # walls and pistons took part
    mismatch = np.nonzero(np.any(a != b, axis=1))[0]
    assert len(mismatch) == 0, f"first difference at event {mismatch[0]}: {a[mismatch[0]]} vs {b[mismatch[0]]}"
    if len(a) < n_log:                         # the whole run was logged: same final state
        np.testing.assert_array_equal(fast.positions, slow.positions)
        np.testing.assert_array_equal(fast.velocities, slow.velocities)


def test_oracle_supports_the_whole_simulation_front(tmp_path):
    # the engine contract: stop_drive, checkpointed run files and resume work on the oracle as
    # on the event engine, with the same samples (the event sequences are the same)
    runs = {}
    for engine in ("oracle", "event"):
        sim = edmd.Simulation(edmd.SpaceGrainsCell(), edmd.Grains(n_grains=30), seed=2, engine=engine)
        sim.run(n_periods=2)
        sim.stop_drive()
        path = tmp_path / f"{engine}.h5"
        sim.run(n_periods=3, out=path, checkpoint_every=1)
        runs[engine] = edmd.load(path)
        assert edmd.read_run_file(path).checkpoint.engine == engine
    np.testing.assert_array_equal(runs["oracle"].fillings, runs["event"].fillings)
    np.testing.assert_array_equal(runs["oracle"].transitions, runs["event"].transitions)
    longer = edmd.Simulation.resume(tmp_path / "oracle.h5", n_periods=4)
    assert longer.n_samples == 4
