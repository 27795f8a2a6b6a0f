"""The granular-demon command line, run from subprocesses on small inputs."""
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import edmd
from edmd.files import RunFileError, read_run_file

EXE = shutil.which("granular-demon")
RUN = ["run", "--grains", "150", "--periods", "40", "--seed", "1", "--checkpoint-every", "3"]


def cli(*args, cwd=None, check=True):
    cmd = [EXE] if EXE else [sys.executable, "-m", "edmd.cli"]
    p = subprocess.run(cmd + [str(a) for a in args], capture_output=True, text=True, cwd=cwd,
                       timeout=300)
    if check and p.returncode != 0:
        raise AssertionError(f"{args} exited {p.returncode}: {p.stderr}")
    return p


def user_error(*args, match, in_process=False):
    """A user mistake: exit code 2 and one line on stderr, without a traceback (run in a
    subprocess, or through ``edmd.cli.main`` in this process when ``in_process``)."""
    if in_process:
        import contextlib
        import io

        from edmd.cli import main
        buf = io.StringIO()
        with contextlib.redirect_stderr(buf):
            code = main([str(a) for a in args])
        p = subprocess.CompletedProcess(args, code, "", buf.getvalue())
    else:
        p = cli(*args, check=False)
    assert p.returncode == 2, p.stderr
    err = p.stderr.strip()
    assert err.startswith("granular-demon: error:") and "\n" not in err, err
    assert "Traceback" not in p.stderr
    assert match in err, err
    return err


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted run of the command that the kill test interrupts."""
    folder = tmp_path_factory.mktemp("cli")
    cli(*RUN, "--snapshot-every", "10", "--out", folder / "ref.h5", "--quiet")
    return folder / "ref.h5"


def test_kill_9_and_resume_match(reference, tmp_path):
    out = tmp_path / "run.h5"
    cmd = [EXE] if EXE else [sys.executable, "-m", "edmd.cli"]
    proc = subprocess.Popen(cmd + RUN + ["--snapshot-every", "10", "--out", str(out), "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    done = 0
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if out.exists():
                try:
                    done = read_run_file(out).periods_done
                except RunFileError:
                    done = 0
                if done >= 6:
                    break
            time.sleep(0.01)
        assert proc.poll() is None, "the run finished before it could be killed"
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    killed = read_run_file(out)
    assert not killed.complete and 6 <= killed.periods_done < 40
    cli("resume", out, "--quiet")
    ref, res = read_run_file(reference), read_run_file(out)
    assert res.complete
    assert np.array_equal(res.run.fillings, ref.run.fillings)
    assert np.array_equal(res.run.transitions, ref.run.transitions)
    assert np.array_equal(res.snapshots.position, ref.snapshots.position)
    assert np.array_equal(edmd.load(out).fillings, edmd.load(reference).fillings)


def test_run_resume_info(reference, tmp_path):
    p = cli("info", reference)
    assert "complete (40 of 40 periods)" in p.stdout and "grains: 150" in p.stdout
    assert "already complete" in cli("resume", reference).stdout
    p = cli("run", "--grains", "40", "--periods", "3", "--seed", "2", "--width", "20",
            "--piston-distance", "40", "--amplitude", "4", "--frequency", "12",
            "--partition-height", "20", "--compartments", "2x1", "--radius", "0.6",
            "--restitution", "0.8", "--wall-restitution", "0.95", "--fillings", "30,10",
            "--stop-drive-at", "2", "--piston-phase", "180", "--partition-restitution", "1",
            "--partition-friction", "0", "--out", tmp_path / "small.h5")
    assert "events_per_s=" in p.stderr and "<" in p.stderr  # progress bar: events/s, ETA
    rf = read_run_file(tmp_path / "small.h5")
    c, g = rf.container, rf.grains
    assert c.width == pytest.approx(0.02) and c.frequency == 12 and c.compartments == (2, 1)
    assert c.drive_stop == pytest.approx(2 / 12) and g.radius == pytest.approx(6e-4)
    assert c.piston_phase == pytest.approx(math.pi)
    assert (c.partition_restitution, c.partition_friction) == (1.0, 0.0)
    assert g.wall_restitution == 0.95 and rf.run.fillings[0].tolist() == [30, 10]


def test_wrong_inputs(tmp_path):
    base = ["run", "--grains", "40", "--periods", "2"]
    user_error(*base, "--restitution", "1.5", "--out", tmp_path / "a.h5",
               match="restitution=1.5 is out of range: restitution must be in (0, 1]")
    user_error("info", tmp_path / "missing.h5", match="no such run file")
    user_error("bogus", match="invalid choice")
    for args, match in [
        (["--amplitude", "30", "--out", tmp_path / "a.h5"], "--amplitude=30 mm is out of range"),
        (["--compartments", "2y2", "--out", tmp_path / "a.h5"], "2x2"),
        (["--fillings", "1,2", "--out", tmp_path / "a.h5"], "fillings"),
        (["--grains", "many", "--out", tmp_path / "a.h5"], "'many' is not an integer"),
        (["--grains", "100000", "--out", tmp_path / "a.h5"], "n_grains=100000 is out of range"),
        (["--piston-phase", "200", "--out", tmp_path / "a.h5"], "--piston-phase=200 degrees is out of range"),
        (["--piston-phase", "90", "--stop-drive-at", "1", "--out", tmp_path / "a.h5"],
         "drive_stop must be inf with piston_phase"),
        (["--out", tmp_path / "nofolder" / "a.h5"], "does not exist"),
        ([], "--out"),
    ]:
        user_error(*base, *args, match=match, in_process=True)
    user_error("resume", tmp_path / "missing.h5", match="no such run file", in_process=True)
    (tmp_path / "text.h5").write_text("hello")
    user_error("info", tmp_path / "text.h5", match="truncated or corrupt", in_process=True)


def test_unwritable_folder(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    target = folder if os.geteuid() != 0 else "/proc"
    try:
        user_error("run", "--grains", "40", "--periods", "2", "--out", f"{target}/a.h5",
                   match="a.h5")
    finally:
        folder.chmod(0o700)


def test_truncated_file_refused(reference, tmp_path):
    data = reference.read_bytes()
    short = tmp_path / "short.h5"
    short.write_bytes(data[: len(data) // 3])
    user_error("info", short, match="short.h5")
    user_error("resume", short, match="short.h5")


def test_existing_output_is_not_overwritten(reference):
    user_error("run", "--grains", "40", "--periods", "2", "--out", reference,
               match="resume it")


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sweep")
    p = cli("sweep", "--grains", "40,60", "--seeds", "1,2", "--periods", "3",
            "--checkpoint-every", "2", "--snapshot-every", "1", "--out-dir", folder,
            "--workers", "2", "--quiet")
    return folder, p


def test_sweep(swept):
    folder, p = swept
    assert len(list(folder.glob("*.h5"))) == 4
    assert p.stdout.splitlines()[0].split()[:3] == ["n_grains", "seed", "status"]
    again = cli("sweep", "--grains", "40,60", "--seeds", "1,2", "--periods", "3",
                "--checkpoint-every", "2", "--snapshot-every", "1", "--out-dir", folder,
                "--workers", "2", "--quiet")
    assert again.stdout.count("skipped") == 4
    user_error("sweep", "--grains", "40", "--periods", "2", "--restitution", "0",
               "--out-dir", folder, match="restitution=0.0 is out of range")
    user_error("sweep", "--grains", "40", "--periods", "2", "--vary", "colour=1,2",
               "--out-dir", folder, match="NAME=v1,v2")


def test_sweep_varies_another_parameter(tmp_path):
    p = cli("sweep", "--grains", "30", "--vary", "amplitude=4,5", "--periods", "2",
            "--out-dir", tmp_path, "--workers", "1", "--quiet")
    assert p.stdout.splitlines()[0].split()[:2] == ["n_grains", "amplitude"]
    amplitudes = sorted(read_run_file(f).container.amplitude for f in tmp_path.glob("*.h5"))
    assert amplitudes == pytest.approx([4e-3, 5e-3])


def test_flux_and_diagram(swept, tmp_path):
    folder, _ = swept
    files = sorted(folder.glob("*.h5"))
    p = cli("flux", *files)
    assert p.stdout.startswith("# n  observations")
    rows = [line.split() for line in p.stdout.splitlines()[1:] if not line.startswith("#")]
    assert sum(int(r[1]) for r in rows) == 4 * 3 * 4  # runs x periods x compartments
    assert "# binomial test of X_n ~ B(n, p_n)" in p.stdout and "# flux matrix C" in p.stdout
    p = cli("flux", *files, "--fit", check=False)     # 12 periods: a fit, with its warnings
    assert ("+- one standard error" in p.stdout and "# warning:" in p.stdout) or \
        "cannot be fitted" in p.stderr
    fit = tmp_path / "fit.json"
    fit.write_text('{"kind": "paper", "c1": 0.3, "c2": 0.05, "p": 0.2, "capacity": 100,'
                   ' "sigma_over_area": 0.0035}')
    p = cli("diagram", "--fit", fit, "--n-range", "1,400", "--out", tmp_path / "d.npz",
            "--plot", tmp_path / "d.png")
    assert "branch at N =" in p.stdout and (tmp_path / "d.png").stat().st_size > 0
    p = cli("diagram", "--flux", "0.3*n*exp(-n/100)", "--n-range", "1,200")
    assert "BifurcationDiagram" in p.stdout
    cli("plot", "diagram", tmp_path / "d.npz", "--out", tmp_path / "d2.pdf")
    user_error("diagram", "--flux", "__import__('os').system('echo hi')",
               match="is not a number, n")
    user_error("diagram", "--flux", "open(n)", match="name 'open' is unknown", in_process=True)
    user_error("diagram", "--fit", tmp_path / "nofit.json", match="nofit.json", in_process=True)
    (tmp_path / "bad.json").write_text('{"kind": "paper", "c1": "import os"}')
    user_error("diagram", "--fit", tmp_path / "bad.json", match="must hold the numbers",
               in_process=True)
    user_error("flux", tmp_path / "missing.h5", match="no such run file")


def test_plot_and_xyz(swept, tmp_path):
    folder, _ = swept
    run = sorted(folder.glob("*.h5"))[0]
    for kind in ("fillings", "topview", "snapshot3d", "cell"):
        out = tmp_path / f"{kind}.png"
        cli("plot", kind, run, "--out", out)
        assert out.read_bytes()[:4] == b"\x89PNG"
    user_error("plot", "topview", run, "--frame", "9", "--out", tmp_path / "t.png",
               match="frame=9 is out of range")
    user_error("plot", "fillings", run, "--out", tmp_path / "nofolder" / "f.pdf", match="f.pdf",
               in_process=True)
    user_error("plot", "mosaic", run, "--out", tmp_path / "f.png", match="invalid choice",
               in_process=True)
    p = cli("xyz", run, "--out", tmp_path / "r.xyz")
    assert "4 frame(s)" in p.stdout
    lines = (tmp_path / "r.xyz").read_text().splitlines()
    assert lines[0] == "40" and 'pbc="F F F"' in lines[1]
    user_error("xyz", tmp_path / "missing.h5", "--out", tmp_path / "r2.xyz", match="missing.h5")


def test_diagram_flux_expression_refused_fast(tmp_path):
    # a constant tower and a law that overflows on the range: one-line errors naming --flux
    user_error("diagram", "--flux", "9**9**9**9", match="overflows")
    user_error("diagram", "--flux", "exp(exp(exp(n)))",
               match="--flux='exp(exp(exp(n)))' is not finite on n in [1, 16000]")


def test_diagram_shares_act_or_are_refused(tmp_path):
    # each share option changes the diagram of the 2 x 2 cell (the stationary states are those
    # of F alone; their eigenvalues are C's), or is refused with a reason
    import reduced
    eigenvalues = []
    for k, args in enumerate(((), ("--diagonal", "0.3"), ("--side", "0.4"), ("--side", "0.46"))):
        cli("diagram", "--flux", "n*exp(-n/900)", "--n-range", "1,8000", *args,
            "--out", tmp_path / f"d{k}.npz")
        d = reduced.BifurcationDiagram.load(tmp_path / f"d{k}.npz")
        # the branches as a set: which of two branches leaving a branch point is followed first
        # may change with the last bits of C (0.46 and 1 - 2 x 0.46 against the paper's matrix)
        branches = sorted(d.branches, key=lambda b: (len(b.n_total), round(float(b.n_total[0]), 3),
                                                     round(float(b.n_total[-1]), 3)))
        eigenvalues.append(np.concatenate([b.eigenvalues[:3].ravel() for b in branches]))
    for k in (1, 2):
        assert not np.allclose(eigenvalues[k], eigenvalues[0])
    np.testing.assert_allclose(eigenvalues[3], eigenvalues[0], atol=1e-4)  # 0.46 fixes 0.08
    user_error("diagram", "--side", "1.5", match="--side=1.5 is out of range")
    user_error("diagram", "--side", "0.6", match="--side <= 0.5")
    user_error("diagram", "--side", "0.4", "--diagonal", "0.3", match="2 x side + diagonal")


def test_animate(tmp_path):
    run = tmp_path / "snap.h5"
    cli("run", "--grains", "40", "--periods", "2", "--seed", "1", "--snapshot-every", "1",
        "--out", str(run))
    gif = tmp_path / "run.gif"
    cli("animate", str(run), "--out", str(gif), "--dpi", "30")
    assert gif.stat().st_size > 0
    plain = tmp_path / "plain.h5"
    cli("run", "--grains", "40", "--periods", "1", "--seed", "1", "--out", str(plain))
    p = cli("animate", str(plain), "--out", str(tmp_path / "x.gif"), check=False)
    assert p.returncode == 2 and "snapshot" in p.stderr and "Traceback" not in p.stderr


def test_new_user_mistakes_name_the_option_or_file(tmp_path, reference):
    # no subcommand: a hint of --help; a negative seed: the option and its range
    p = cli(check=False)
    assert p.returncode == 2 and "--help" in p.stderr
    user_error("run", "--grains", "10", "--periods", "1", "--seed", "-1", "--out", tmp_path / "a.h5",
               match="argument --seed: -1 is out of range: it must be >= 0", in_process=True)
    # a run file where a diagram file is expected, a text file where a fit is expected
    user_error("plot", "diagram", reference, "--out", tmp_path / "d.png",
               match="is not a diagram file", in_process=True)
    notes = tmp_path / "notes.txt"
    notes.write_text("not json\n")
    user_error("diagram", "--fit", notes, match="is not a JSON flux fit", in_process=True)


def test_flux_refuses_runs_of_different_cells(tmp_path, reference):
    other = tmp_path / "row.h5"
    cli("run", "--grains", "40", "--periods", "2", "--seed", "1", "--compartments", "1x3",
        "--out", other, "--quiet")
    user_error("flux", reference, other, match="is a run of another cell", in_process=True)


def test_a_run_without_seed_records_and_prints_the_one_it_drew(tmp_path):
    p = cli("run", "--grains", "20", "--periods", "1", "--out", tmp_path / "r.h5", "--quiet")
    seed = int(p.stdout.split()[1])
    assert f"--seed {seed}" in p.stdout and read_run_file(tmp_path / "r.h5").seed == seed
    again = subprocess.run([sys.executable, "-m", "edmd", "run", "--grains", "20", "--periods", "1",
                            "--seed", str(seed), "--out", str(tmp_path / "s.h5"), "--quiet"],
                           capture_output=True, text=True, timeout=300)    # python -m edmd works
    assert again.returncode == 0, again.stderr
    np.testing.assert_array_equal(edmd.load(tmp_path / "s.h5").fillings,
                                  edmd.load(tmp_path / "r.h5").fillings)


def test_an_internal_error_keeps_its_traceback(monkeypatch, tmp_path):
    # only the user's mistakes become one line; a bug surfaces with its traceback
    from edmd import cli as cli_module

    def broken(a):
        raise ValueError("operands could not be broadcast together")   # as numpy would

    monkeypatch.setattr(cli_module, "cmd_info", broken)
    with pytest.raises(ValueError, match="broadcast"):
        cli_module.main(["info", str(tmp_path / "any.h5")])
    user_error("diagram", "--n-range", "5,1", match="0 <= lo < hi", in_process=True)


def test_layouts_and_varied_values_that_cannot_be_built_are_refused(tmp_path):
    user_error("diagram", "--compartments", "1x1", match="--compartments=1x1", in_process=True)
    user_error("diagram", "--compartments", "1x3", "--side", "0", match="no neighbour", in_process=True)
    user_error("diagram", "--compartments", "0x2", match="at least one column", in_process=True)
    user_error("sweep", "--grains", "10", "--periods", "1", "--vary", "radius=9", "--out-dir",
               tmp_path / "s", match="the run with radius=9 is out of range", in_process=True)
    fit = tmp_path / "fit.json"
    fit.write_text('{"kind": "paper", "c1": 0.9, "c2": 0.9, "p": 0.2, "capacity": 100,'
                   ' "sigma_over_area": 0.0035}')
    user_error("diagram", "--fit", fit, match="c1 + c2 must be <= 1", in_process=True)


# -- nothing a user types destroys a result (issue: the front door) --------------------------------
def test_no_command_writes_over_its_input_or_an_existing_file(reference, tmp_path):
    run = tmp_path / "s.h5"
    run.write_bytes(reference.read_bytes())
    before = run.read_bytes()
    # an output named like the input is refused before any work, the input left as it was
    user_error("xyz", run, "--out", run, match="must end in .xyz", in_process=True)
    user_error("flux", run, "--fit", "--save-fit", run, match="must end in .json", in_process=True)
    user_error("animate", run, "--out", tmp_path / "x.h5", match="must end in .gif", in_process=True)
    for out in ("x.jpg2", "x.h5"):
        user_error("plot", "topview", run, "--out", tmp_path / out,
                   match="must end in .png, .pdf, .svg or another type", in_process=True)
    user_error("run", "--grains", "10", "--periods", "1", "--out", tmp_path / "a.txt",
               match="must end in .h5 or .hdf5", in_process=True)
    assert not (tmp_path / "a.txt").exists()
    # a run file whose name has an output's suffix is still an input, never an output
    disguised = tmp_path / "r.json"
    disguised.write_bytes(before)
    user_error("flux", disguised, "--fit", "--save-fit", disguised, match="is also an input",
               in_process=True)
    user_error("plot", "fillings", tmp_path / "r.png", "--out", tmp_path / "r.png",
               match="is also an input", in_process=True)
    assert run.read_bytes() == before and disguised.read_bytes() == before
    # an existing output: refused without --overwrite, replaced with it
    out = tmp_path / "s.xyz"
    cli("xyz", run, "--out", out)
    user_error("xyz", run, "--out", out, match="exists", in_process=True)
    cli("xyz", run, "--out", out, "--overwrite")
    table = tmp_path / "flux.tsv"
    cli("flux", run, "--out", table)
    user_error("flux", run, "--out", table, match="--overwrite", in_process=True)
    user_error("diagram", "--out", table, match="must end in .npz", in_process=True)


def test_flux_prints_bins_writes_the_table_and_plots(tmp_path, monkeypatch):
    from edmd import cli as cli_module
    run = tmp_path / "wide.h5"
    cli("run", "--grains", "200", "--periods", "4", "--seed", "2", "--compartments", "1x2",
        "--fillings", "170,30", "--out", run, "--quiet")
    monkeypatch.setattr(cli_module, "MAX_PRINTED_ROWS", 3)      # more fillings than that
    import contextlib
    import io
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert cli_module.main(["flux", str(run), "--out", str(tmp_path / "f.tsv")]) == 0
    text = buf.getvalue()
    assert "in bins of" in text and "plot flux" in text
    rows = [r for r in (tmp_path / "f.tsv").read_text().splitlines() if not r.startswith("#")]
    assert len(rows) > 3 and sum(int(r.split()[1]) for r in rows) == 4 * 2   # periods x compartments
    cli("plot", "flux", run, "--out", tmp_path / "f.png")
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"


def test_diagram_uses_the_measured_matrix_of_a_fit(tmp_path):
    fit = {"kind": "paper", "c1": 0.3, "c2": 0.05, "p": 0.2, "capacity": 100,
           "sigma_over_area": 0.0035}
    (tmp_path / "paper.json").write_text(json.dumps(fit))
    C = [[-1.0, 0.3, 0.3, 0.4], [0.3, -1.0, 0.4, 0.3], [0.3, 0.4, -1.0, 0.3], [0.4, 0.3, 0.3, -1.0]]
    (tmp_path / "measured.json").write_text(json.dumps({**fit, "flux_matrix": C,
                                                        "compartments": [2, 2]}))
    p = cli("diagram", "--fit", tmp_path / "measured.json", "--n-range", "1,400")
    assert "# C measured with the fit" in p.stdout
    p = cli("diagram", "--fit", tmp_path / "paper.json", "--n-range", "1,400")
    assert "# C of the paper's Eq. (10)" in p.stdout
    p = cli("diagram", "--fit", tmp_path / "measured.json", "--n-range", "1,400", "--side", "0.4")
    assert "side 0.4, diagonal 0.2" in p.stdout          # given shares win over the fit's C


def test_flux_laws_that_are_no_flux_and_coarse_ranges(tmp_path):
    user_error("diagram", "--flux", "0", match="is zero on the whole range", in_process=True)
    user_error("diagram", "--flux=-n", match="is negative on n in", in_process=True)
    err = user_error("diagram", "--flux", "n*" * 3000 + "n", match="(6001 characters)",
                     in_process=True)
    assert len(err) < 300
    p = cli("diagram", "--n-range", "1,1e9")
    assert "granular-demon: warning: --n-range=1,1e+09 is wide for this flux" in p.stderr
    assert "warning" not in cli("diagram").stderr


def test_out_of_range_gravity_and_layouts_name_what_the_user_typed(tmp_path):
    user_error("run", "--grains", "10", "--periods", "1", "--gravity=1e9", "--out", tmp_path / "a.h5",
               match="|g| must be <= 1000 m/s^2", in_process=True)
    user_error("run", "--grains", "10", "--periods", "1", "--compartments", "100x100",
               "--out", tmp_path / "a.h5", match="--compartments=100x100 is out of range",
               in_process=True)
    user_error("run", "--grains", "10", "--periods", "1", "--radius", "9",
               "--out", tmp_path / "a.h5", match="--radius=9 mm is out of range", in_process=True)
    with pytest.raises(edmd.params.ParameterError, match="gravity"):
        edmd.SpaceGrainsCell(gravity=(0.0, 0.0, -1e4))
    with pytest.raises(edmd.params.ParameterError, match=r"gravity=2000.0 is out of range"):
        edmd.ShakenBox(gravity=2000.0)


def test_ctrl_c_stops_a_run_at_once_and_names_its_file(tmp_path):
    out = tmp_path / "long.h5"
    cmd = [EXE] if EXE else [sys.executable, "-m", "edmd.cli"]
    # a run far longer than the test (a loaded machine must not finish it before the signal)
    # the child takes Ctrl-C as at a terminal even when this test runs in a background job
    # (which a non-interactive shell starts with SIGINT ignored, and children inherit that)
    proc = subprocess.Popen(cmd + ["run", "--grains", "2000", "--periods", "100000", "--seed", "1",
                                   "--out", str(out), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 300
        while not out.exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        assert out.exists() and proc.poll() is None, "the run wrote no start checkpoint"
        time.sleep(1.0)                                   # inside the first periods
        proc.send_signal(signal.SIGINT)
        t0 = time.monotonic()
        _, err = proc.communicate(timeout=60)
        waited = time.monotonic() - t0
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert f"resume with 'granular-demon resume {out}'" in err
    assert waited < 10, f"Ctrl-C took {waited:.1f} s"


def test_info_and_xyz_say_everything_in_one_unit(reference, tmp_path):
    text = cli("info", reference).stdout
    assert "beta0 = 0.35" in text and "t_c = " in text and "density = 2500" in text
    cli("xyz", reference, "--out", tmp_path / "r.xyz")
    lines = (tmp_path / "r.xyz").read_text().splitlines()
    assert 'units="pos:mm vel:mm/s radius:mm time:s"' in lines[1]
    first = lines[2].split()
    assert first[0] == "X"
    rf = read_run_file(reference)
    v = rf.snapshots.velocity[0, 0] * 1e3                 # mm/s
    np.testing.assert_allclose([float(x) for x in first[4:7]], v, rtol=1e-5)
