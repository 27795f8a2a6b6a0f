"""Every example runs in its reduced size and writes a non-empty figure; the symbolic
session passes as a doctest. Each script runs as a subprocess in a temporary folder."""
import doctest
import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

# (script, extra arguments, figure it writes); each takes seconds with its size flag.
CASES = [
    ("quickstart.py", ["--grains", "200", "--periods", "3"], "quickstart.png"),
    ("paper_run.py", ["--quick", "--run-file", "paper_run.h5"], "paper_run.png"),
    ("measure_flux.py", ["--quick", "--save-fit", "fit.json"], "measure_flux.png"),
    ("diagram_from_flux.py", ["--quick"], "diagram.png"),
    ("dask_sweep.py", ["--quick", "--out-dir", "sweep"], "dask_sweep.png"),
    ("lattice_3x3.py", ["--quick"], "lattice_3x3.png"),
    ("custom_flux.py", ["--quick"], "custom_flux.png"),
    ("ground_demon.py", ["--quick"], "ground_demon.png"),
    ("mixture_cell.py", ["--quick"], "mixture_cell.png"),
]


def run_example(script, args, cwd, timeout=600):
    proc = subprocess.run([sys.executable, str(EXAMPLES / script), *args], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, "MPLBACKEND": "Agg"})
    assert proc.returncode == 0, f"{script} failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"
    return proc


@pytest.mark.parametrize("script, args, figure", CASES, ids=[c[0] for c in CASES])
def test_example_writes_its_figure(script, args, figure, tmp_path):
    run_example(script, args, tmp_path)
    out = tmp_path / figure
    assert out.is_file() and out.stat().st_size > 0


def test_out_flag_and_fit_file_chain(tmp_path):
    """measure_flux --save-fit feeds diagram_from_flux --fit; --out names the figure."""
    run_example("measure_flux.py", ["--quick", "--save-fit", "fit.json", "--out", "a.png"],
                tmp_path)
    assert (tmp_path / "fit.json").exists(), "the quick fit wrote no fit file"
    run_example("diagram_from_flux.py", ["--quick", "--fit", "fit.json", "--out", "b.png"],
                tmp_path)
    assert (tmp_path / "a.png").stat().st_size > 0 and (tmp_path / "b.png").stat().st_size > 0


def test_symbolic_session_doctest():
    result = doctest.testfile(str(EXAMPLES / "symbolic_session.md"), module_relative=False,
                              optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 20 and result.failed == 0


def test_every_example_is_tested():
    scripts = {p.name for p in EXAMPLES.glob("*.py")}
    assert scripts == {c[0] for c in CASES}


def test_readme_library_lines_run(tmp_path, monkeypatch):
    """The README's ten lines of library run as written (a smaller run) and save the diagram."""
    import re

    import matplotlib

    matplotlib.use("Agg")
    readme = (EXAMPLES.parent / "README.md").read_text()
    code = re.search(r"## Ten lines of library\s+```python\n(.*?)```", readme, re.S).group(1)
    assert "Grains.paper(4200)" in code and "n_periods=1200" in code
    small = code.replace("Grains.paper(4200)", "Grains.paper(200)").replace("n_periods=1200", "n_periods=2")
    monkeypatch.chdir(tmp_path)
    exec(compile(small, "README.md", "exec"), {})
    assert (tmp_path / "diagram.png").stat().st_size > 0


def test_citation_version_is_the_package_version():
    import edmd

    citation = (EXAMPLES.parent / "CITATION.cff").read_text()
    assert f"\nversion: {edmd.__version__}\n" in citation
    assert "doi: 10.1103/PhysRevE.88.012202" in citation
