"""Pictures: every kind draws without error and shows what it should."""
import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import edmd  # noqa: E402
from edmd import plot  # noqa: E402


@pytest.fixture(scope="module")
def record(tmp_path_factory):
    path = tmp_path_factory.mktemp("plot") / "r.h5"
    edmd.Simulation(edmd.SpaceGrainsCell(), edmd.Grains(n_grains=50), seed=2).run(
        2, out=path, snapshot_every=1)
    return edmd.read_run_file(path)


def test_topview_panels_hold_their_compartment(record):
    pos, label = plot.frame(record, 0)
    axes = plot.topview(pos, record.container, record.grains.radius, title=label)
    assert axes.shape == (2, 2)
    counts = np.bincount(record.container.compartment_of(pos), minlength=4)
    # compartment 1 is bottom left, 4 top right
    assert axes[1, 0].get_title() == f"compartment 1: {counts[0]}"
    assert axes[0, 1].get_title() == f"compartment 4: {counts[3]}"
    assert len(axes[1, 0].collections[0].get_offsets()) == counts[0]


def test_snapshot3d_colours_by_compartment(record):
    pos, _ = plot.frame(record)
    ax = plot.snapshot3d(pos, record.container)
    colours = ax.collections[0].get_facecolors()
    assert len(np.unique(colours.round(3), axis=0)) == len(np.unique(
        record.container.compartment_of(pos)))


def test_fillings_and_cell_picture(record, tmp_path):
    ax = plot.fillings([record.run, record.run], labels=["first", "second"])
    assert len(ax.lines) == 8 + 1                       # 2 runs x 4 compartments, and N/K
    assert {line.get_linestyle() for line in ax.lines[:8]} == {"-", "--"}   # runs told apart
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "first" in legend and "second" in legend and any(t.startswith("N/K") for t in legend)
    fig = plot.cell_picture(*plot.frame(record)[:1], record.container, record.grains.radius)
    fig.savefig(tmp_path / "cell.pdf")
    assert (tmp_path / "cell.pdf").stat().st_size > 0


def test_frame_out_of_range(record):
    with pytest.raises(ValueError, match="frame=7 is out of range"):
        plot.frame(record, 7)
