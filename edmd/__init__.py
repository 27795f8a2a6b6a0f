"""Event-driven (and soft-sphere) simulation of vibrated grains: the SpaceGrains cell in microgravity,
boxes shaken under gravity.

>>> import edmd
>>> cell = edmd.SpaceGrainsCell()
>>> cell.n_compartments
4
"""
from .engines.event.engine import EventEngine, StalledRunError
from .files import Run, RunFileError, export_xyz, load, read_run_file
from .geometry import Container, PeriodicBox, Pistons, ShakenBox, Slab, SpaceGrainsCell
from .params import Grains, Mixture, SoftContact
from .simulation import RunCostWarning, Simulation
from .sweep import SweepResult, sweep

__version__ = "0.1.0"
__all__ = ["Container", "EventEngine", "Grains", "Mixture", "PeriodicBox", "Pistons", "Run", "RunCostWarning",
           "RunFileError", "ShakenBox",
           "Simulation", "Slab", "SoftContact", "SpaceGrainsCell", "StalledRunError", "SweepResult",
           "__version__", "export_xyz", "load", "read_run_file", "sweep"]
