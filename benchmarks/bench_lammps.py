"""Our soft engine against LAMMPS on the same deck, per grain-step, on one core and two.

    python benchmarks/bench_lammps.py [--n 4200] [--steps 2000]

The deck: the paper's cell without partitions (its pistons, 30 x 30 mm, ``edmd.Grains.paper``:
rough grains), N grains from our uniform start, the soft engine's contact law and time step
in both codes (:mod:`paper_checks._outside`). Each code first runs a tenth of the steps
(compiling or loading its kernels, building its neighbour lists), then ``--steps`` steps,
timed by the wall clock: our soft engine on 1 and 2 numba threads, LAMMPS on 1 and 2 MPI
ranks (``mpiexec`` of the mpich wheel; its own loop time). Printed: microseconds per
grain-step and our cost against LAMMPS' (below 1: we are faster). Needs the ``[lammps]``
extra and a quiet machine.
"""
import argparse
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import edmd  # noqa: E402
from edmd.engines.soft.engine import SoftEngine  # noqa: E402
from paper_checks import _outside as o  # noqa: E402

CELL = edmd.SpaceGrainsCell(partition_height=0.0, compartments=(1, 1))


def start(n: int, seed: int = 1):
    """Grains, positions, velocities of our uniform start of N ``Grains.paper`` in CELL, and
    the contact law of both codes (its step made one that divides the sampling interval, as
    the LAMMPS deck of a cell needs)."""
    sim = edmd.Simulation(CELL, edmd.Grains.paper(n), seed=seed)
    soft = SoftEngine(CELL, sim.grains, sim.positions, sim.velocities, threads=1)
    law = {**o.contact_law(soft), "dt": o.sampled_step(CELL.period, soft.time_step)[0]}
    return sim.grains, sim.positions, sim.velocities, law


def ours(n: int, steps: int, threads: int) -> float:
    """Wall seconds per grain-step of our soft engine on ``threads`` threads."""
    grains, pos, vel, law = start(n)
    soft = SoftEngine(CELL, grains, pos, vel, threads=threads, dt=law["dt"])
    soft.advance(steps // 10 * law["dt"])
    t0 = time.perf_counter()
    soft.advance(soft.time + steps * law["dt"])
    return (time.perf_counter() - t0) / (n * steps)


def lammps(n: int, steps: int, ranks: int) -> float:
    """Wall seconds per grain-step of LAMMPS on ``ranks`` MPI ranks (its loop time)."""
    mpiexec = Path(sys.prefix) / "bin" / "mpiexec"
    out = subprocess.run([str(mpiexec), "-n", str(ranks), sys.executable, __file__, "--worker", str(n),
                          "--steps", str(steps)], capture_output=True, text=True, check=True).stdout
    return float(out.split("loop:")[1].split()[0]) / (n * steps)


def worker(n: int, steps: int) -> None:
    """One MPI rank of a LAMMPS run (``--worker N``): prints the timed loop's wall seconds."""
    grains, pos, vel, law = start(n)
    lmp = o.open_lammps(CELL, grains, law, law["dt"], pos, vel)
    lmp.command(f"run {steps // 10}")
    t0 = time.perf_counter()
    lmp.command(f"run {steps}")
    wall = time.perf_counter() - t0
    if lmp.extract_setting("world_rank") == 0:
        print(f"loop: {wall}")
    lmp.close()


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, nargs="+", default=[4200])
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--worker", type=int, help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.worker:
        worker(a.worker, a.steps)
        return
    print(f"the paper's cell without partitions, Grains.paper; us per grain-step (wall), {a.steps} steps")
    print(f"{'N':>6} {'cores':>5} {'ours':>8} {'LAMMPS':>8} {'ours/LAMMPS':>12}")
    for n in a.n:
        for cores in (1, 2):
            mine, theirs = ours(n, a.steps, cores), lammps(n, a.steps, cores)
            print(f"{n:>6} {cores:>5} {1e6 * mine:>8.3f} {1e6 * theirs:>8.3f} {mine / theirs:>12.2f}")


if __name__ == "__main__":
    main()
