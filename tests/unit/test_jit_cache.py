"""The kernels' on-disk cache follows every kernel module's source (edmd._jit)."""
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from edmd import _jit

EDMD = Path(_jit.__file__).resolve().parent


def _imports(path: Path) -> set:
    """Package-relative paths of the edmd modules that a module imports at its top level."""
    found = set()
    for dots, name, names in re.findall(r"^from (\.+)([\w.]*) import ([\w, ]+)", path.read_text(), re.M):
        base = path.parent
        for _ in range(len(dots) - 1):
            base = base.parent
        leaves = [name] if name else [n.split(" as ")[0].strip() for n in names.split(",")]
        found |= {(base / (leaf.replace(".", "/") + ".py")).relative_to(EDMD).as_posix()
                  for leaf in leaves if (base / (leaf.replace(".", "/") + ".py")).exists()}
    return found


def test_every_module_with_kernels_shares_the_key():
    # a module that decorates functions with the kernels' jit, or that a kernel module imports
    # (its functions and constants are compiled in), must be in the hash, or an edit of it could
    # leave its callers' machine code stale
    kernels = set(_jit.KERNEL_MODULES)
    uses = {p.relative_to(EDMD).as_posix() for p in EDMD.rglob("*.py")
            if "_jit.py" in _imports(p)}
    assert uses and uses <= kernels, uses - kernels
    for name in kernels:
        assert _imports(EDMD / name) <= kernels, (name, _imports(EDMD / name) - kernels)


def test_the_key_changes_with_any_kernel_source(tmp_path, monkeypatch):
    copy = tmp_path / "edmd"
    shutil.copytree(EDMD, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(_jit, "PACKAGE", copy)
    before = _jit.kernel_sources_hash()
    physics = copy / "physics.py"
    physics.write_text(physics.read_text() + "\n# an edit\n")
    assert _jit.kernel_sources_hash() != before


COLLIDE = """
import sys
sys.path.insert(0, sys.argv[1])
import numpy as np
import edmdcopy as edmd
from edmdcopy.engines.event.engine import EventEngine
box = edmd.PeriodicBox(length=10e-3)
grains = edmd.Grains(n_grains=2, restitution=0.8, friction=0.0, tc=0.0)
engine = EventEngine(box, grains, np.array([[3e-3, 5e-3, 5e-3], [6e-3, 5e-3, 5e-3]]),
                     np.array([[1.0, 0, 0], [-1.0, 0, 0]]), None)
engine.advance(2e-3)
print(engine.velocities[0, 0])
"""


@pytest.mark.slow
def test_an_edited_physics_function_takes_effect_in_the_compiled_engine(tmp_path):
    """Compile the engine of a copy of the package, edit the TC rule in its physics.py (inlined
    into the event kernel, another module), run again: the new rule acts (two compiles)."""
    copy = tmp_path / "edmdcopy"
    shutil.copytree(EDMD, copy, ignore=shutil.ignore_patterns("__pycache__"))

    def head_on_velocity():
        p = subprocess.run([sys.executable, "-c", COLLIDE, str(tmp_path)], capture_output=True,
                           text=True, timeout=900)
        assert p.returncode == 0, p.stderr
        return float(p.stdout.split()[-1])

    assert head_on_velocity() == pytest.approx(-0.8)           # head-on, eps = 0.8
    physics = copy / "physics.py"
    text = physics.read_text()
    assert "    return eps, False\n" in text
    physics.write_text(text.replace("    return eps, False\n", "    return 0.5 * eps, False\n"))
    assert head_on_velocity() == pytest.approx(-0.4)           # the edited rule, not the cached one
