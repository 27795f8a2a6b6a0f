"""edmd.animate: a GIF from the snapshots of a tiny run file."""
import pytest
from PIL import Image

import edmd
from edmd.animate import animate


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("animate") / "run.h5"
    sim = edmd.Simulation(edmd.SpaceGrainsCell(), edmd.Grains(n_grains=60), seed=3)
    sim.run(n_periods=3, out=path, snapshot_every=1, progress=False)
    return path


def test_gif_has_one_frame_per_snapshot(run_file, tmp_path):
    out = animate(run_file, out=tmp_path / "run.gif", fps=5, dpi=40)
    assert out == tmp_path / "run.gif" and out.stat().st_size > 0
    with Image.open(out) as im:
        assert im.format == "GIF"
        assert im.n_frames == 4          # snapshots at periods 0, 1, 2, 3


def test_frames_subset_and_run_file_record(run_file, tmp_path):
    rf = edmd.read_run_file(run_file)
    out = animate(rf, out=tmp_path / "sub.gif", frames=[0, -1], dpi=40, title="two frames")
    with Image.open(out) as im:
        assert im.n_frames == 2


def test_no_snapshots_is_a_clear_error(tmp_path):
    path = tmp_path / "plain.h5"
    sim = edmd.Simulation(edmd.SpaceGrainsCell(), edmd.Grains(n_grains=30), seed=1)
    sim.run(n_periods=1, out=path, progress=False)
    with pytest.raises(ValueError, match="snapshot_every"):
        animate(path, out=tmp_path / "x.gif")
    assert not (tmp_path / "x.gif").exists()


@pytest.mark.parametrize("kwargs, match", [({"fps": 0}, "fps"), ({"dpi": 1}, "dpi"),
                                           ({"frames": [7]}, "frames"), ({"frames": []}, "frames")])
def test_wrong_options(run_file, tmp_path, kwargs, match):
    with pytest.raises(ValueError, match=match):
        animate(run_file, out=tmp_path / "x.gif", **kwargs)


def test_a_run_object_is_refused(tmp_path):
    run = edmd.Simulation(edmd.SpaceGrainsCell(), edmd.Grains(n_grains=20), seed=1).run(n_periods=1, progress=False)
    with pytest.raises(ValueError, match="run file"):
        animate(run, out=tmp_path / "x.gif")
