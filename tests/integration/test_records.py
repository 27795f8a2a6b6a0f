"""The one record store of the paper checks: identity and checksum, atomic writes, skip and
resume, the compact tables (paper_checks._records)."""
import json
import zipfile

import numpy as np
import pytest

from paper_checks import _records as rs
from paper_checks import calibrate
from paper_checks._common import ONE_COMPARTMENT
from paper_checks._records import RecordStore, RecordTable, RunSpec, read_checked, write_checked

POINT = calibrate.grain_point(0.9, 0.3)


def _cell(n=20, seed=1, periods=2):
    return calibrate._cell(POINT, n, seed, 1, periods=periods)


def test_a_record_is_read_only_with_its_identity_and_checksum(tmp_path):
    run, other = _cell(), _cell(seed=2)
    store = RecordStore(tmp_path)
    arrays = {"fillings": np.array([[5, 5, 5, 5]] * 3, np.int16),
              "transitions": np.repeat(np.diag([5, 5, 5, 5])[None], 2, axis=0).astype(np.int16)}
    store.put(run, arrays, {"wall_time_s": 1.0})
    rec = store.get(run)
    assert np.array_equal(rec["fillings"], arrays["fillings"]) and rec["stats"] == {"wall_time_s": 1.0}
    # another run's record under this run's name: not this run's
    store.path(other).write_bytes(store.path(run).read_bytes())
    assert store.get(other) is None
    # a changed array with the old checksum: damaged
    with np.load(store.path(run)) as f:
        body = {k: f[k] for k in f.files}
    body["fillings"] = body["fillings"] + 1
    np.savez_compressed(store.path(run), **body)
    assert store.get(run) is None
    # foreign files: not a zip, a zip without an identity, a record of the old format
    store.path(run).write_bytes(b"not a record")
    assert store.get(run) is None
    np.savez(store.path(run), fillings=arrays["fillings"])
    assert store.get(run) is None
    np.savez(store.path(run), identity=np.array(run.identity()), **arrays)       # no checksum
    assert store.get(run) is None and store.raw(run, legacy=True) is None        # nor legacy-named
    np.savez(tmp_path / f"{run.name}.npz", identity=np.array(run.identity()),
             stats=np.array("{}"), **arrays)
    assert store.get(run) is None                                  # only pack reads that format
    assert np.array_equal(store.raw(run, legacy=True)["fillings"], arrays["fillings"])


def test_a_record_of_another_sampling_layout_is_not_read(tmp_path, monkeypatch):
    run = calibrate._cell(POINT, 60, 1, 0, ONE_COMPARTMENT, 3, "onset")
    store = RecordStore(tmp_path)
    store.folder.mkdir(exist_ok=True)
    store.put(run, {"D": np.zeros((3, 4), np.float32)})
    assert store.get(run) is not None
    monkeypatch.setattr(rs, "PROFILE_BINS", 50)         # the same run sampled on other bins
    assert store.get(run) is None


def test_an_untrusted_record_is_computed_again(tmp_path):
    run = _cell()
    store = RecordStore(tmp_path)
    other = _cell(seed=7)
    store.put(other, {"fillings": np.zeros((3, 4), np.int16)})    # a sound record of another run
    store.path(other).rename(store.path(run))                      # under this run's name
    assert store.get(run) is None
    quiet = {"jobs": 1, "echo": lambda *a: None}
    assert store.compute([run], **quiet) == {"made": 1, "failed": {}}
    rec = store.get(run)
    assert rec["fillings"].shape == (3, 4) and np.all(rec["fillings"].sum(axis=1) == 20)
    assert store.compute([run], **quiet)["made"] == 0                            # then skipped


def test_a_write_that_fails_leaves_no_partial_file(tmp_path, monkeypatch):
    path = tmp_path / "rec.npz"
    write_checked(path, "old", {"a": np.arange(3)})
    before = path.read_bytes()

    def half_then_fail(f, **arrays):
        f.write(b"PK\x03\x04 half a zip")
        raise OSError("disk full")
    monkeypatch.setattr(np, "savez_compressed", half_then_fail)
    with pytest.raises(OSError, match="disk full"):
        write_checked(path, "new", {"a": np.arange(4)})
    assert path.read_bytes() == before                        # the old record, whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rec.npz"]   # no temporary left
    with pytest.raises(OSError):
        write_checked(tmp_path / "fresh.npz", "new", {"a": np.arange(4)})
    assert not (tmp_path / "fresh.npz").exists()
    assert read_checked(path, "old")["a"].tolist() == [0, 1, 2]


def test_run_specs_name_files_by_identity():
    a, b = _cell(), _cell()
    assert a == b and a.key == b.key and a.identity() == b.identity()
    assert RunSpec(a.kind, a.parameters, a.seed, a.n_periods, stage=5) == a        # stage is not identity
    narrow = rs.spec("cell", {"n_grains": 10, "width": 0.03}, 1, 5)
    wide = rs.spec("cell", {"n_grains": 10, "width": 0.04}, 1, 5)
    assert narrow.name == wide.name and narrow.key != wide.key                    # a label, not a key
    started = rs.spec("cell", {"n_grains": 10, "width": 0.03, "fillings": (10, 0)}, 1, 5)
    assert "start=10-0" in started.name and started.key != narrow.key
    with pytest.raises(ValueError, match="kind"):
        RunSpec("movie", a.parameters, 1, 5)
    with pytest.raises(ValueError, match="n_periods"):
        RunSpec("cell", a.parameters, 1, 0)


def test_table_round_trip_keeps_every_array_bit_for_bit(tmp_path):
    rng = np.random.default_rng(2)
    rows = {"a": {"fillings": rng.integers(0, 4000, (7, 4)).astype(np.int16),
                  "D": rng.random((5, 4)).astype(np.float32), "scalar": np.array(3.5),
                  "empty": np.zeros((0, 4), np.int64), "stats": {"cpu_s": 1.5, "names": ["x"]}},
            "b": {"fillings": np.array([[32000, -32000]], np.int16), "D": rng.random((2, 4)).astype(np.float32),
                  "stats": {}}}
    path = RecordTable(rows).save(tmp_path / "t.npz")
    back = RecordTable.load(path)
    assert set(back.rows) == set(rows)
    assert back.get("a", "another layout") is None
    for key, rec in rows.items():
        got = back.get(key)
        assert set(got) == set(rec) and got["stats"] == rec["stats"]
        for name, value in rec.items():
            if name != "stats":
                assert got[name].dtype == value.dtype and got[name].shape == value.shape
                assert np.array_equal(got[name], value), (key, name)
    with zipfile.ZipFile(path) as z:
        assert {i.compress_type for i in z.infolist()} == {zipfile.ZIP_LZMA}
    # a table whose members do not match its checksum is not read
    with np.load(path) as f:
        body = {k: f[k] for k in f.files}
    body["D"] = body["D"] * 2
    np.savez(tmp_path / "bad.npz", **body)
    assert RecordTable.load(tmp_path / "bad.npz") is None
    assert RecordTable.load(tmp_path / "absent.npz") is None
    store = RecordStore(tmp_path / "runs", table=tmp_path / "bad.npz")
    with pytest.warns(UserWarning, match="checksum"):
        assert store.get(_cell()) is None


def _synthetic_onset(P=30, seed=1):
    rng = np.random.default_rng(seed)
    names = ["events", "collisions", "wall_collisions", "piston_collisions", "tc_collisions"]
    return {"D": rng.random((P, 4)).astype(np.float32), "mean_height": rng.random((P, 4)).astype(np.float32),
            "hist": rng.integers(0, 40, (P, 4, 25)).astype(np.int16),
            "counters": np.cumsum(rng.integers(0, 500, (P, len(names))), axis=0),
            "stats": {"cpu_s": 2.0, "counter_names": names}}


def test_pack_then_load_gives_the_same_summary(tmp_path):
    """A grain point's records packed into the table (the raw records then gone) summarise
    to the same numbers as the raw records."""
    from test_calibrate import _synthetic_cell_record
    shares = {400: [0.25] * 4, 2000: [0.85, 0.05, 0.05, 0.05], 4200: [0.45, 0.05, 0.05, 0.45],
              7500: [0.25] * 4}
    cells = {calibrate._cell(POINT, n, 1, 1, periods=60): _synthetic_cell_record(n, s, n)
             for n, s in shares.items()}
    onsets = {calibrate._cell(POINT, n, 1, 0, ONE_COMPARTMENT, 30, "onset"): _synthetic_onset(30, n)
              for n in (200, 300)}
    store = RecordStore(tmp_path / "runs", table=tmp_path / "table.npz", reduce=calibrate.reduce_record)
    for r, rec in {**cells, **onsets}.items():
        rec = {k: (v.astype(np.int16) if k in ("fillings", "transitions") else v) for k, v in rec.items()}
        store.put(r, {k: v for k, v in rec.items() if k != "stats"}, rec["stats"])
    runs = list(cells) + list(onsets)
    from paper_checks.onset import onset_from_records

    def summary(s):
        return json.dumps(calibrate.summarise_point(POINT, s.records(runs), onset_from_records),
                          default=calibrate._json, sort_keys=True)
    from_records = summary(store)
    packed = store.pack(runs)
    assert packed["rows"] == packed["from_records"] == len(runs)
    for r in runs:
        store.path(r).unlink()
    fresh = RecordStore(tmp_path / "runs", table=tmp_path / "table.npz", reduce=calibrate.reduce_record)
    assert len(fresh.records(runs)) == len(runs)
    assert summary(fresh) == from_records
    # a table is not a raw record: regenerating ignores it
    regen = RecordStore(tmp_path / "runs", table=tmp_path / "table.npz", reduce=calibrate.reduce_record,
                        use_table=False)
    assert regen.records(runs) == {}
    # packing again without the raw records keeps the table's rows
    assert fresh.pack(runs)["rows"] == len(runs)
    assert summary(RecordStore(tmp_path / "runs", table=tmp_path / "table.npz",
                               reduce=calibrate.reduce_record)) == from_records


def test_phase_samples_visit_the_four_phases_in_time_order():
    class Engine:
        def __init__(self):
            self.times = []

        def advance(self, t):
            self.times.append(t)

    class Sim:
        container = type("C", (), {"period": 0.1})()
        engine = Engine()
    sim = Sim()
    got = list(rs.phase_samples(sim, range(1, 3)))
    assert got == [(1, 1), (1, 2), (1, 3), (1, 0), (2, 1), (2, 2), (2, 3), (2, 0)]
    assert sim.engine.times == pytest.approx([0.125, 0.15, 0.175, 0.2, 0.225, 0.25, 0.275, 0.3])


def test_the_compact_cell_record_gives_the_same_flux_statistics_and_matrix():
    """Outflows and summed transitions (a table's cell row) give exactly the flux statistics
    and the flux matrix of the full transition counts."""
    from test_calibrate import _synthetic_cell_record

    import reduced
    raw = _synthetic_cell_record(400, [0.4, 0.3, 0.2, 0.1], 5, n_periods=80)
    small = rs.cell_summary(_cell(), {**raw, "fillings": raw["fillings"].astype(np.int16),
                                      "transitions": raw["transitions"].astype(np.int16)})
    full = reduced.flux_statistics(raw["fillings"], raw["transitions"])
    compact = reduced.outflow_statistics(small["fillings"].astype(np.int64),
                                         small["outflows"].astype(np.int64))
    for name in ("pair_n", "pair_x", "pair_count"):
        assert np.array_equal(getattr(full, name), getattr(compact, name))
    assert np.array_equal(reduced.estimate_flux_matrix(raw["transitions"]).matrix,
                          reduced.estimate_flux_matrix(small["flows"][None]).matrix)
