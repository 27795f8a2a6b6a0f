"""A period advanced in slices (the compiled loop returning to Python between them, where a
Ctrl-C is taken and a run's cost watched) is the same computation as in one call, and a long
run says what it will cost early."""
import numpy as np
import pytest

import edmd
from edmd import simulation
from edmd.engines.event import engine as event_engine
from edmd.engines.soft import engine as soft_engine


def _final_state(engine, watch=None):
    sim = edmd.Simulation(edmd.SpaceGrainsCell(), edmd.Grains.paper(300), seed=3, engine=engine)
    sim.engine.watch = watch
    sim.engine.advance((2.0 if engine == "event" else 0.25) * sim.container.period)
    return sim.positions, sim.velocities, sim.engine.stats["events"]


@pytest.mark.parametrize("engine, module, name, small", [
    ("event", event_engine, "SLICE_EVENTS", 997),
    ("soft", soft_engine, "SLICE_GRAIN_STEPS", 300 * 997),
])
def test_slices_are_bit_identical_to_one_call(engine, module, name, small, monkeypatch):
    whole = _final_state(engine)
    calls = []
    monkeypatch.setattr(module, name, small)
    sliced = _final_state(engine, calls.append)
    assert len(calls) > 10                                   # it did return between slices
    assert all(np.diff(calls) >= 0)                          # at the time reached, in order
    np.testing.assert_array_equal(sliced[0], whole[0])
    np.testing.assert_array_equal(sliced[1], whole[1])
    assert sliced[2] == whole[2]


def test_a_long_run_says_so_after_its_first_period_and_why(monkeypatch):
    monkeypatch.setattr(simulation, "LONG_RUN_SECONDS", 0.0)
    sim = edmd.Simulation(edmd.SpaceGrainsCell(), edmd.Grains.paper(200), seed=1)
    with pytest.warns(simulation.RunCostWarning, match=r"this run will take about .* events a period"):
        sim.run(2)
    # a cost made of TC collisions names the chatter and what the soft engine would cost
    watch = simulation._CostWatch(sim, sim.time + 1.0)
    stats = dict(sim.engine.stats)
    later = {**stats, "events": stats["events"] + 1000, "tc_collisions": stats["tc_collisions"] + 900}
    text = watch.reason(3600.0, 0.1, 30.0, later, stats)
    assert "90 % of the events are collisions made elastic by the TC rule" in text
    assert "the soft engine" in text and "s a period here" in text


def test_a_quick_run_says_nothing(recwarn):
    sim = edmd.Simulation(edmd.SpaceGrainsCell(), edmd.Grains.paper(50), seed=1)
    sim.run(2)
    assert not [w for w in recwarn if issubclass(w.category, simulation.RunCostWarning)]


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")  # the drop, shown
def test_a_ctrl_c_dropped_by_a_finalizer_still_stops_the_run():
    # Python's KeyboardInterrupt raised inside a finalizer (the garbage collector runs them at
    # any moment; CI saw one in a weakref callback) is printed and ignored: the run went on
    import signal

    class Finalizer:
        def __del__(self):
            signal.raise_signal(signal.SIGINT)

    def callback(sim, sample):
        if sample == 1:
            Finalizer()                                  # collected at once: the Ctrl-C is dropped

    sim = edmd.Simulation(edmd.SpaceGrainsCell(), edmd.Grains.paper(50), seed=1)
    # Python's own handler, as at a terminal (a background job starts with SIGINT ignored)
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            sim.run(5, callback=callback)
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler   # given back
    finally:
        signal.signal(signal.SIGINT, before)
    assert sim.time == pytest.approx(sim.container.period)   # stopped after the first period
    sim.engine.advance(1.5 * sim.container.period)           # and the signal is not raised again
