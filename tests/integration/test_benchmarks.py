"""The benchmark script's measuring functions run and measure what they say (tiny sizes)."""
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

_path = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_engine.py"
_spec = importlib.util.spec_from_file_location("bench_engine", _path)
bench = sys.modules.setdefault("bench_engine", importlib.util.module_from_spec(_spec))
_spec.loader.exec_module(bench)         # registered first: numba's cache finds it again


def test_flatness_measures_every_size_every_round():
    per_event, per_grain = bench.flatness(sizes=(200, 400), rounds=2, collisions=500)
    assert per_event.shape == (2, 2) and np.all(np.isfinite(per_event)) and np.all(per_event > 0)
    # the engine's memory per grain: at least positions, velocities, times and links
    assert all(100 < b < 1000 for b in per_grain)


def test_random_cycle_reads_every_line_once():
    nxt = bench.random_cycle(64 * 1000)
    seen, i = set(), 0
    for _ in range(1000):
        assert i % 8 == 0 and i not in seen         # one read per 64-byte line, no repeats
        seen.add(i)
        i = int(nxt[i])
    assert i == 0 and len(seen) == 1000             # back at the start after every line
    assert bench.load_latency_ns(64 * 1000, steps=10_000) > 0


def test_calendar_alone_runs():
    assert np.isfinite(bench.queue_ns_per_event(500, reps=10_000))


def _fake_code(tmp_path, body):
    script = tmp_path / "other.py"
    script.write_text(body)
    return f"{sys.executable} {script} {{n}} {{phi}} {{collisions}}"


def test_against_alternates_another_code_with_ours(tmp_path):
    command = _fake_code(tmp_path, "import sys\n"
                         "n, phi, c = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])\n"
                         "print('warm-up collisions_per_s 1')\n"
                         "print('N', n, 'collisions_per_s', n * phi * c)\n")
    theirs, ours = bench.against(command, sizes=(200, 400), phi=0.1, rounds=2, collisions=500)
    # the other code's last report, for the N it was given, every round
    np.testing.assert_allclose(theirs, [[200 * 0.1 * 500, 400 * 0.1 * 500]] * 2)
    assert ours.shape == (2, 2) and np.all(np.isfinite(ours)) and np.all(ours > 0)


def test_against_says_what_the_other_code_failed_to_print(tmp_path):
    command = _fake_code(tmp_path, "print('done')\n")
    with pytest.raises(ValueError, match="printed no 'collisions_per_s <number>'.*done"):
        bench.other_code_rate(command, 200, 0.1, 500)


def test_segments_make_the_collisions_asked_for():
    sim, omega = bench.equilibrated_box(400, 0.1)
    run, _, _ = bench.timed(sim, duration=bench.duration_for(400, omega, 4000))
    assert 3000 < run.stats["collisions"] < 5000      # Enskog's rate, within its noise


def test_mixture_gas_holds_both_species_at_the_packing_fraction():
    sim, duration = bench.mixture_gas(400, 0.1, 2)
    mix = sim.grains
    assert mix.counts == (356, 44) and duration > 0
    assert mix.volume / sim.container.volume == pytest.approx(0.1)
    assert sim.engine.species_collisions.min() > 0          # melted: every pair kind met
