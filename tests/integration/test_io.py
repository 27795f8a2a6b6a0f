"""Run files: round trip, atomic checkpoints, exact resume, refusal of corrupt files."""
import json

import h5py
import numpy as np
import pytest

import edmd
from edmd.files import RunFileError, read_run_file

N, PERIODS = 60, 6


def _sim(seed=3, **cell):
    return edmd.Simulation(edmd.SpaceGrainsCell(**cell), edmd.Grains(n_grains=N), seed=seed)


class _Crash(Exception):
    pass


def _crash_at(sample):
    def callback(sim, s):
        if s == sample:
            raise _Crash
    return callback


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    """An uninterrupted run with checkpoints every 2 periods and snapshots every 3."""
    path = tmp_path_factory.mktemp("io") / "straight.h5"
    run = _sim().run(PERIODS, out=path, checkpoint_every=2, snapshot_every=3)
    return path, run


def test_rebuilt_engine_follows_the_same_events():
    sim = _sim()
    sim.run(2)
    state = sim.engine.state()
    twin = edmd.EventEngine(sim.container, sim.grains, **{k: v for k, v in state.items()
                                                          if k != "time"}, time=state["time"])
    t = sim.time + 0.25
    sim.engine.advance(t)
    twin.advance(t)
    assert np.array_equal(sim.engine.positions, twin.positions)
    assert np.array_equal(sim.engine.velocities, twin.velocities)


def test_restore_goes_on_from_a_saved_state_and_refuses_a_foreign_one():
    sim, twin = _sim(), _sim()
    sim.run(2)
    state, counters = sim.engine.state(), sim.engine.counters.copy()
    sim.run(1)
    twin.restore(state, counters)
    twin.run(1)
    assert np.array_equal(sim.positions, twin.positions)
    physical = ("collisions", "wall_collisions", "piston_collisions", "tc_collisions")
    assert [sim.engine.stats[k] for k in physical] == [twin.engine.stats[k] for k in physical]
    with pytest.raises(edmd.params.ParameterError, match="state does not fit engine 'event'"):
        twin.restore({**state, "accelerations": state["velocities"]})


def test_round_trip(straight):
    path, run = straight
    loaded = edmd.load(path)
    for name in ("fillings", "transitions", "times", "kinetic_energy"):
        assert np.array_equal(getattr(loaded, name), getattr(run, name))
    assert loaded.stats["events"] == run.stats["events"]
    assert loaded.metadata == run.metadata
    rf = read_run_file(path)
    assert rf.complete and rf.periods_done == PERIODS and rf.seed == 3
    assert rf.container == edmd.SpaceGrainsCell() and rf.grains == edmd.Grains(n_grains=N)
    assert rf.snapshots.step.tolist() == [0, 3, 6]
    assert np.allclose(rf.snapshots.position[-1], rf.positions_at_checkpoint())
    assert rf.checkpoint.period_index == PERIODS


def test_h5md_layout_and_plain_attributes(straight):
    path, _ = straight
    with h5py.File(path, "r") as f:
        assert f["h5md"].attrs["version"].tolist() == [1, 1]
        assert f["particles/all/position/value"].shape == (3, N, 3)
        assert f["particles/all/position/step"][()].tolist() == [0, 3, 6]
        assert f["particles/all/box"].attrs["dimension"] == 3
        assert f.attrs["schema_version"] == 1

        def no_object(name, obj):
            for value in obj.attrs.values():
                assert not (isinstance(value, np.ndarray) and value.dtype.kind == "O")
        f.visititems(no_object)
        json.loads(f["checkpoint"].attrs["rng_state"])


def test_resume_after_crash_is_exact(straight, tmp_path):
    path, run = straight
    crashed = tmp_path / "crashed.h5"
    with pytest.raises(_Crash):
        _sim().run(PERIODS, out=crashed, checkpoint_every=2, snapshot_every=3,
                   callback=_crash_at(3))
    rf = read_run_file(crashed)
    assert not rf.complete and rf.periods_done == 2
    resumed = edmd.Simulation.resume(crashed)
    assert np.array_equal(resumed.fillings, run.fillings)
    assert np.array_equal(resumed.transitions, run.transitions)
    assert resumed.stats["events"] == run.stats["events"]
    a, b = read_run_file(path), read_run_file(crashed)
    assert a.checkpoint.rng_state == b.checkpoint.rng_state
    for key, value in a.checkpoint.state.items():
        assert np.array_equal(value, b.checkpoint.state[key])
    assert np.array_equal(a.snapshots.position, b.snapshots.position)


def test_resume_restores_the_generator(tmp_path):
    sim = _sim()
    sim.rng.random(5)
    with pytest.raises(_Crash):
        sim.run(4, out=tmp_path / "r.h5", checkpoint_every=2, callback=_crash_at(3))
    restored = edmd.Simulation.from_file(tmp_path / "r.h5")
    expected = _sim()
    expected.rng.random(5)
    assert restored.rng.random() == expected.rng.random()


def test_resume_extends_a_complete_run(straight, tmp_path):
    path, run = straight
    copy = tmp_path / "copy.h5"
    copy.write_bytes(path.read_bytes())
    longer = edmd.Simulation.resume(copy, n_periods=PERIODS + 2)
    assert longer.n_samples == PERIODS + 2
    assert np.array_equal(longer.fillings[: PERIODS + 1], run.fillings)


def test_truncated_and_corrupt_files_are_refused(straight, tmp_path):
    path, _ = straight
    data = path.read_bytes()
    short = tmp_path / "short.h5"
    short.write_bytes(data[: len(data) // 2])
    with pytest.raises(RunFileError, match="short.h5"):
        edmd.load(short)
    with h5py.File(path, "r") as f:
        offset = f["run/fillings"].id.get_offset()
    bad = bytearray(data)
    bad[offset] ^= 0xFF
    corrupt = tmp_path / "corrupt.h5"
    corrupt.write_bytes(bytes(bad))
    with pytest.raises(RunFileError, match="checksum"):
        edmd.load(corrupt)
    with pytest.raises(RunFileError, match="no such run file"):
        edmd.load(tmp_path / "missing.h5")
    text = tmp_path / "text.h5"
    text.write_text("not hdf5")
    with pytest.raises(RunFileError):
        edmd.load(text)


def test_other_schema_is_refused(straight, tmp_path):
    path, _ = straight
    other = tmp_path / "other.h5"
    other.write_bytes(path.read_bytes())
    with h5py.File(other, "a") as f:
        f.attrs["schema_version"] = 99
    with pytest.raises(RunFileError, match="schema_version=99"):
        edmd.load(other)


def test_atomic_write_leaves_no_temporary(straight):
    path, _ = straight
    assert not path.with_name(path.name + ".tmp").exists()


def test_drive_stop_and_given_fillings(tmp_path):
    fillings = (30, 10, 10, 10)
    sim = edmd.Simulation(edmd.SpaceGrainsCell(drive_stop=0.2), edmd.Grains(n_grains=N), seed=1,
                          fillings=fillings)
    run = sim.run(3, out=tmp_path / "f.h5")
    assert run.fillings[0].tolist() == list(fillings)
    rf = read_run_file(tmp_path / "f.h5")
    assert rf.initial_fillings == fillings and rf.container.drive_stop == 0.2
    bottom, top = sim.container.piston_positions(0.25)
    assert bottom == -sim.container.piston_distance / 2


def test_stop_drive_mid_run():
    sim = _sim()
    sim.run(2)
    sim.stop_drive()
    assert sim.container.drive_stop == pytest.approx(0.2)
    energy = sim.run(2).kinetic_energy
    assert energy[-1] < energy[0]
    with pytest.raises(ValueError, match="period boundary"):
        sim.run(duration=0.05)
        sim.stop_drive()


def test_xyz_export(straight, tmp_path):
    path, _ = straight
    out = tmp_path / "s.xyz"
    assert edmd.export_xyz(path, out) == 3
    lines = out.read_text().splitlines()
    assert lines[0] == str(N) and "Properties=species:S:1:pos:R:3" in lines[1]
    assert len(lines) == 3 * (N + 2)
    ase = pytest.importorskip("ase.io")
    frames = ase.read(out, index=":")
    assert len(frames) == 3 and len(frames[0]) == N


def test_run_save_and_load(tmp_path):
    sim = _sim()
    run = sim.run(1)
    run.save(tmp_path / "r.h5")
    assert np.array_equal(edmd.Run.load(tmp_path / "r.h5").fillings, run.fillings)
    rf = edmd.read_run_file(tmp_path / "r.h5")   # the run's own container, grains, engine, seed
    assert (rf.container, rf.grains, rf.engine, rf.seed) == (sim.container, sim.grains, "event", sim.seed)


def test_a_soft_run_saves_as_soft(tmp_path):
    sim = edmd.Simulation(edmd.SpaceGrainsCell(), edmd.Grains(n_grains=20, friction=0.3), seed=3,
                          engine="soft")
    run = sim.run(duration=2e-4)
    run.save(tmp_path / "s.h5")
    rf = edmd.read_run_file(tmp_path / "s.h5")
    assert rf.engine == "soft" and rf.grains == sim.grains


def test_not_plain_parameter_is_refused(tmp_path):
    sim = edmd.Simulation(edmd.SpaceGrainsCell(), edmd.Grains(n_grains=N), seed=1,
                          engine_options={"cell_factor": 1.0})
    sim.engine_options["cell_factor"] = {"nested": 1}
    with pytest.raises(ValueError, match="plain value"):
        sim.run(1, out=tmp_path / "x.h5")
    assert not (tmp_path / "x.h5").exists() and not (tmp_path / "x.h5.tmp").exists()


def test_full_disk_keeps_the_last_good_file(straight, tmp_path, monkeypatch):
    import errno

    from edmd.files import record
    path, run = straight
    real_fill, calls = record._fill, []

    def failing_fill(*args):
        calls.append(1)
        if len(calls) == 3:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_fill(*args)
    monkeypatch.setattr(record, "_fill", failing_fill)
    out = tmp_path / "full.h5"
    with pytest.raises(OSError, match="No space left"):
        _sim().run(PERIODS, out=out, checkpoint_every=2, snapshot_every=3)
    monkeypatch.setattr(record, "_fill", real_fill)
    assert not out.with_name(out.name + ".tmp").exists()
    assert read_run_file(out).periods_done == 2
    assert np.array_equal(edmd.Simulation.resume(out).fillings, run.fillings)


def test_changed_attribute_is_refused(straight, tmp_path):
    path, _ = straight
    other = tmp_path / "edited.h5"
    other.write_bytes(path.read_bytes())
    with h5py.File(other, "a") as f:
        f["parameters/grains"].attrs["restitution"] = 0.5
    with pytest.raises(RunFileError, match="checksum"):
        edmd.load(other)
