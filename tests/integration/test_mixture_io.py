"""Mixtures in files, exports, the command line and the pictures: a run file of a Mixture reads
back exactly (its species, pair tables and species datasets) and is checksummed, the extended
XYZ names each grain's species, ``--mixture`` parses or is refused in one line, and every
picture of a mixture run is drawn (by species, each grain with its own radius)."""
import contextlib
import io

import h5py
import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from PIL import Image  # noqa: E402

import edmd  # noqa: E402
from edmd import plot  # noqa: E402
from edmd.animate import animate  # noqa: E402
from edmd.cli import main  # noqa: E402
from edmd.files import (  # noqa: E402
                        RunFile,
                        RunFileError,
                        describe,
                        grains_fields,
                        grains_from_fields,
                        read_run_file,
                        write_run_file,
)

PERIODS = 4
MIX = edmd.Mixture([edmd.Grains.paper(40), edmd.Grains.paper(10, radius=1e-3, density=3000.0)],
                   pair_restitution={(1, 0): 0.8}, pair_friction={})


class _Crash(Exception):
    pass


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    """A mixture run of 40 small and 10 large grains, checkpoints every 2 periods, snapshots
    every period."""
    path = tmp_path_factory.mktemp("mixture") / "mix.h5"
    run = edmd.Simulation(edmd.SpaceGrainsCell(), MIX, seed=1).run(
        PERIODS, out=path, checkpoint_every=2, snapshot_every=1)
    return path, run


def test_round_trip_is_exact(mixed):
    path, run = mixed
    rf = read_run_file(path)
    assert rf.grains == MIX and rf.schema_version == 2
    assert rf.grains.pair_friction == {} and rf.grains.pair_tangential_restitution is None
    for name in ("fillings", "transitions", "species_fillings", "species_transitions"):
        assert np.array_equal(getattr(rf.run, name), getattr(run, name)), name
    assert rf.run.species_fillings.shape == (PERIODS + 1, 4, 2)
    assert rf.run.species_fillings[-1].sum(axis=0).tolist() == [40, 10]
    assert rf.run.metadata == run.metadata
    assert grains_from_fields({k[len("grains."):]: v for k, v in run.metadata.items()
                               if k.startswith("grains.")}) == MIX


def test_layout_of_a_mixture_file(mixed):
    path, _ = mixed
    with h5py.File(path) as f:
        assert f.attrs["schema_version"] == 2
        grains = f["parameters/grains"]
        assert grains.attrs["species"] == 2 and sorted(grains) == ["species_0", "species_1"]
        assert grains["species_1"].attrs["radius"] == 1e-3
        assert grains["species_1"].attrs["density"] == 3000.0
        assert grains.attrs["pair_restitution"].tolist() == [[0.0, 1.0, 0.8]]
        assert grains.attrs["pair_friction"].shape == (0, 3)                     # given, empty
        assert isinstance(grains.attrs["pair_tangential_restitution"], h5py.Empty)   # not given
        assert f["run/species_transitions"].shape == (PERIODS, 4, 4, 2)


def test_a_file_of_one_grains_is_as_before(tmp_path):
    path = tmp_path / "one.h5"
    edmd.Simulation(edmd.SpaceGrainsCell(), edmd.Grains(n_grains=20), seed=1).run(1, out=path)
    with h5py.File(path) as f:
        assert f.attrs["schema_version"] == 1
        assert "species" not in f["parameters/grains"].attrs and not len(f["parameters/grains"])
        assert "species_fillings" not in f["run"]
    rf = read_run_file(path)
    assert rf.grains == edmd.Grains(n_grains=20) and rf.run.species_fillings.shape == (2, 4, 1)


def test_a_changed_species_dataset_is_refused(mixed, tmp_path):
    path, _ = mixed
    edited = tmp_path / "edited.h5"
    edited.write_bytes(path.read_bytes())
    with h5py.File(edited, "a") as f:
        data = f["run/species_fillings"]
        data[-1] = data[-1][:, ::-1]             # the species swapped in the last sample
    with pytest.raises(RunFileError, match="checksum"):
        read_run_file(edited)
    with h5py.File(edited, "a") as f:            # and a changed species' radius
        f["parameters/grains/species_0"].attrs["radius"] = 0.6e-3
    with pytest.raises(RunFileError, match="checksum"):
        read_run_file(edited)


def test_inconsistent_species_datasets_are_refused(mixed, tmp_path):
    """A file written whole (a valid checksum) whose species do not add up is refused too."""
    path, _ = mixed
    rf = read_run_file(path)
    rf.run.species_fillings = rf.run.species_fillings[..., ::-1].copy()   # counts 10, 40
    write_run_file(tmp_path / "bad.h5", rf)
    with pytest.raises(RunFileError, match="inconsistent /run species datasets"):
        read_run_file(tmp_path / "bad.h5")


def test_save_run_and_resume_rebuild_the_mixture(mixed, tmp_path):
    path, straight = mixed
    straight.save(tmp_path / "saved.h5")
    assert read_run_file(tmp_path / "saved.h5").grains == MIX

    def crash(sim, s):
        if s == 3:
            raise _Crash
    out = tmp_path / "killed.h5"
    with pytest.raises(_Crash):
        edmd.Simulation(edmd.SpaceGrainsCell(), MIX, seed=1).run(
            PERIODS, out=out, checkpoint_every=2, snapshot_every=1, callback=crash)
    assert read_run_file(out).periods_done == 2
    resumed = edmd.Simulation.resume(out)
    assert np.array_equal(resumed.species_fillings, straight.species_fillings)
    assert np.array_equal(resumed.species_transitions, straight.species_transitions)


def test_a_soft_mixture_run_saves_as_soft(tmp_path):
    sim = edmd.Simulation(edmd.SpaceGrainsCell(), MIX, seed=3, engine="soft")
    sim.run(duration=1e-4).save(tmp_path / "soft.h5")
    rf = read_run_file(tmp_path / "soft.h5")
    assert rf.engine == "soft" and rf.grains == MIX and rf.run.species_fillings.shape == (1, 4, 2)


def test_plain_fields_of_grains_and_mixtures():
    grains = edmd.Grains(n_grains=5)
    assert grains_from_fields(grains_fields(grains)) == grains
    one = edmd.Mixture([grains])
    assert grains_from_fields(grains_fields(one)) == one      # a one-species Mixture stays one
    with pytest.raises(ValueError, match="unknown mixture fields"):
        grains_from_fields({**grains_fields(MIX), "2.radius": 1e-3})


def test_description_lists_the_species(mixed):
    text = describe(read_run_file(mixed[0]))
    assert "run file, schema 2" in text
    assert "grains: 50 of 2 species (40 x 0.5 mm, 10 x 1 mm)" in text
    assert "species 2: 10, R = 1 mm, density = 3000 kg/m^3, eps = 0.85" in text
    assert "pair eps (given): 1-2 0.8" in text and "pair t_c [s]: 1-2" in text


def test_xyz_has_a_species_column_and_each_radius(mixed, tmp_path):
    path, _ = mixed
    out = tmp_path / "mix.xyz"
    assert edmd.export_xyz(path, out) == PERIODS + 1
    lines = out.read_text().splitlines()
    assert "Properties=species:S:1:Z:I:1:pos:R:3:vel:R:3:radius:R:1:compartment:I:1:species_id:I:1" \
        in lines[1]
    assert 'mixture="species1:40:R=0.5mm:rho=2500,species2:10:R=1mm:rho=3000"' in lines[1]
    rows = [line.split() for line in lines[2:52]]
    assert [r[0] for r in rows] == ["species1"] * 40 + ["species2"] * 10
    assert {r[8] for r in rows[:40]} == {"0.5"} and {r[8] for r in rows[40:]} == {"1"}
    assert {r[1] for r in rows} == {"0"} and [r[10] for r in rows] == ["1"] * 40 + ["2"] * 10
    ase = pytest.importorskip("ase.io")
    frames = ase.read(out, index=":")
    assert len(frames) == PERIODS + 1 and len(frames[0]) == 50
    assert np.bincount(frames[0].arrays["species_id"]).tolist() == [0, 40, 10]
    assert sorted(set(frames[-1].arrays["radius"].tolist())) == [0.5, 1.0]


def _cli(*args):
    """``granular-demon`` in this process: exit code, stdout, stderr."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in args])
    return code, out.getvalue(), err.getvalue()


def test_cli_mixture_parses_into_a_mixture():
    from edmd.cli import _mixture_of, _parameters, build_parser
    a = build_parser().parse_args(["run", "--mixture", "40:0.5,10:1:3000", "--restitution", "0.9",
                                   "--periods", "1", "--out", "x.h5"])
    grains = _mixture_of(_parameters(a), a.mixture)
    assert grains == edmd.Mixture([edmd.Grains.paper(40, restitution=0.9),
                                   edmd.Grains.paper(10, radius=1e-3, density=3000.0,
                                                     restitution=0.9)])
    a = build_parser().parse_args(["run", "--mixture", "40:0.5,10:1", "--fillings", "25,5,5,5/4,3,2,1",
                                   "--periods", "1", "--out", "x.h5"])
    assert _parameters(a)["fillings"] == ((25, 4), (5, 3), (5, 2), (5, 1))   # compartments x species


@pytest.mark.parametrize("args, match", [
    (["--mixture", "40:0.5,10"], "--mixture: '40:0.5,10' must be COUNT:RADIUS[:DENSITY]"),
    (["--mixture", "40:0.5:2500:1"], "must be COUNT:RADIUS[:DENSITY]"),
    (["--mixture", "forty:0.5"], "must be COUNT:RADIUS[:DENSITY]"),
    (["--mixture", "40:0.5,0:1"], "species '0:1' is out of range"),
    (["--mixture", "40:-0.5"], "species '40:-0.5' is out of range"),
    (["--mixture", "40:0.5:0"], "DENSITY > 0"),
    (["--mixture", "40:0.5", "--grains", "10"], "not allowed with argument"),
    ([], "one of the arguments --grains --mixture is required"),
    (["--mixture", "40:0.5,10:1", "--radius", "1"], "--radius is not an option with --mixture"),
    (["--mixture", "40:0.5,10:20"], "--mixture=40:0.5,10:20 is out of range"),
    (["--mixture", "40:0.5,10:1", "--fillings", "10,10,10,10"], "one list of grains per compartment for each species"),
    (["--grains", "40", "--fillings", "10,10,10,10/1,1,1,1"], "must be one list"),
])
def test_cli_mixture_mistakes_are_one_line(tmp_path, args, match):
    out = tmp_path / "x.h5"
    code, _, err = _cli("run", *args, "--periods", "1", "--out", out, "--quiet")
    assert code == 2 and err.startswith("granular-demon: error:") and err.count("\n") == 1, err
    assert match in err, err
    assert not out.exists()


def test_cli_run_info_xyz_plot_animate(tmp_path):
    run = tmp_path / "mix.h5"
    code, out, err = _cli("run", "--mixture", "40:0.5,10:1", "--periods", "2", "--seed", "2",
                          "--snapshot-every", "1", "--out", run, "--quiet")
    assert code == 0, err
    assert "species 1: [" in out and "species 2: [" in out
    assert read_run_file(run).grains.counts == (40, 10)
    code, out, _ = _cli("info", run)
    assert code == 0 and "grains: 50 of 2 species (40 x 0.5 mm, 10 x 1 mm)" in out
    assert _cli("xyz", run, "--out", tmp_path / "mix.xyz")[0] == 0
    for kind in ("species", "cell", "topview", "snapshot3d"):
        code, _, err = _cli("plot", kind, run, "--out", tmp_path / f"{kind}.png")
        assert code == 0 and (tmp_path / f"{kind}.png").stat().st_size > 0, err
    assert _cli("animate", run, "--out", tmp_path / "mix.gif", "--dpi", "40", "--quiet")[0] == 0
    with Image.open(tmp_path / "mix.gif") as im:
        assert im.n_frames == 3


def test_cli_sweep_of_mixtures(tmp_path):
    out = tmp_path / "sweep"
    code, text, err = _cli("sweep", "--mixture", "30:0.5,8:1", "--mixture", "20:0.5,4:1.2",
                           "--restitution", "0.9", "--periods", "2", "--workers", "1",
                           "--out-dir", out, "--quiet")
    assert code == 0, err
    files = sorted(out.glob("*.h5"))
    assert [f.name for f in files] == ["grains=20r0.5mm+4r1.2mm_seed=1.h5",
                                       "grains=30r0.5mm+8r1mm_seed=1.h5"]
    grains = read_run_file(files[1]).grains
    assert grains.counts == (30, 8) and [g.restitution for g in grains.species] == [0.9, 0.9]
    assert [g.radius for g in grains.species] == [0.5e-3, 1e-3]
    for args, match in ((["--vary", "restitution=0.8,0.9"],
                         "--vary restitution is not an option with --mixture"),
                        (["--vary", "radius=0.4,0.5"], "--vary radius is not an option"),
                        (["--mixture", "20:0.5,5:20"], "--mixture=20:0.5,5:20 is out of range")):
        code, _, err = _cli("sweep", "--mixture", "30:0.5,8:1", *args, "--periods", "2",
                            "--out-dir", tmp_path / "other", "--quiet")
        assert code == 2 and match in err and err.count("\n") == 1, err


def test_pictures_colour_by_species_and_draw_each_radius(mixed, tmp_path):
    rf = read_run_file(mixed[0])
    pos, label = plot.frame(rf)
    axes = plot.topview(pos, rf.container, rf.grains, title=label)
    comp, species = rf.container.compartment_of(pos), MIX.species_index
    legend = [t.get_text() for t in axes[0, 0].figure.legends[0].get_texts()]
    assert legend == ["40 x R 0.5 mm", "10 x R 1 mm"]
    for c in range(4):
        ax = axes[1 - c // 2, c % 2]
        each = np.bincount(species[comp == c], minlength=2)
        assert ax.get_title() == f"compartment {c + 1}: {each.sum()} ({each[0]} + {each[1]})"
        disks = ax.collections[0]                  # each grain's diameter [mm]
        assert np.allclose(disks.get_widths(), 2 * MIX.per_grain("radius")[comp == c] / 1e-3)
        faces = np.unique(disks.get_facecolors().round(3), axis=0)
        assert len(faces) == len(np.unique(species[comp == c]))
    # a front view to scale in a shaken box, each grain with its own diameter
    box = edmd.ShakenBox()
    rng = np.random.default_rng(1)
    inside = rng.random((50, 3)) * np.array([45e-3, 20e-3, 50e-3]) + 2.5e-3
    fig = plot.cell_picture(inside, box, MIX, title="t = 1 T")
    fig.savefig(tmp_path / "box.png")
    front = [ax for ax in fig.get_axes() if ax.get_ylabel() == "z [mm]"][0]
    widths = np.concatenate([c.get_widths() for c in front.collections])
    assert sorted(set(np.round(widths, 6))) == [1.0, 2.0]          # diameters [mm]
    ax = plot.species_fillings(rf.run)
    assert len(ax.lines) == 4 * 2 + 1
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "species 1: 40 x R 0.5 mm" in labels and "species 2: 10 x R 1 mm" in labels
    ax.figure.savefig(tmp_path / "species.png")


def test_animation_of_a_mixture(mixed, tmp_path):
    out = animate(mixed[0], out=tmp_path / "mix.gif", dpi=40, frames=[0, -1])
    with Image.open(out) as im:
        assert im.n_frames == 2


def test_a_hand_built_mixture_file(tmp_path):
    """A RunFile of a mixture built by hand (no engine) round-trips its species datasets."""
    rng = np.random.default_rng(3)
    K, S = 4, 2
    sp = MIX.species_index
    comps = rng.integers(0, K, (S + 1, MIX.n_grains))
    sf = np.stack([np.stack([np.bincount(c[sp == s], minlength=K) for s in range(2)], axis=1)
                   for c in comps])
    st = np.stack([np.stack([edmd.files.transition_counts(a[sp == s], b[sp == s], K)
                             for s in range(2)], axis=-1) for a, b in zip(comps[:-1], comps[1:])])
    run = edmd.Run(fillings=sf.sum(2), transitions=st.sum(3), times=np.arange(S + 1) * 0.1,
                   stats={}, kinetic_energy=np.ones(S + 1), species_fillings=sf,
                   species_transitions=st)
    rf = RunFile(container=edmd.SpaceGrainsCell(), grains=MIX, engine="event", run=run,
                 snapshots=edmd.files.Snapshots.empty(MIX.n_grains), n_periods=S, complete=True,
                 initial_fillings=tuple(map(tuple, sf[0].tolist())))
    write_run_file(tmp_path / "hand.h5", rf)
    back = read_run_file(tmp_path / "hand.h5")
    assert back.grains == MIX and back.initial_fillings == rf.initial_fillings
    assert np.array_equal(back.run.species_fillings, sf)
    assert np.array_equal(back.run.species_transitions, st)
    totals_only = edmd.Run(fillings=run.fillings, transitions=run.transitions, times=run.times,
                           stats={}, kinetic_energy=run.kinetic_energy)
    rf.run = totals_only
    with pytest.raises(ValueError, match="fillings and transitions of each species"):
        write_run_file(tmp_path / "totals.h5", rf)
    assert not (tmp_path / "totals.h5").exists()
