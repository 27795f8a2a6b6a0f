"""A sweep over the number of grains N on a local Dask cluster (the MD side of Fig. 7).

    python examples/dask_sweep.py [--grains 400,800,1600,3200,4200] [--seeds 1,2]
                                  [--periods 600] [--out-dir sweep] [--out dask_sweep.png]
                                  [--quick]

``edmd.sweep`` runs every (N, seed) into its own run file, on any
``concurrent.futures.Executor`` or a ``dask.distributed.Client``. Here the client is a
local cluster of two single-threaded worker processes; point ``Client`` at a scheduler
address instead to use a real cluster (the tasks are plain parameters, so the workers need
only the package). A rerun skips the complete files and resumes the interrupted ones.
The figure shows the fillings averaged over the second half of each run, sorted in each
run, as shares n_i/N against N: about 1/4 each for a gas, one share near 1 for one cluster,
two near 1/2 for two.

``--quick``: N = 100, 200, one seed, 3 periods.
"""
import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import edmd  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--grains", default="400,800,1600,3200,4200", help="values of N")
    ap.add_argument("--seeds", default="1,2", help="seeds (comma list)")
    ap.add_argument("--periods", type=int, default=600, help="periods per run (600)")
    ap.add_argument("--out-dir", default="sweep", help="folder of the run files (sweep)")
    ap.add_argument("--quick", action="store_true", help="N = 100, 200; one seed; 3 periods")
    ap.add_argument("--out", default="dask_sweep.png", help="figure file (dask_sweep.png)")
    args = ap.parse_args(argv)
    grains = [100, 200] if args.quick else [int(x) for x in args.grains.split(",")]
    seeds = [1] if args.quick else [int(x) for x in args.seeds.split(",")]
    periods = 3 if args.quick else args.periods

    from dask.distributed import Client, LocalCluster

    # Two worker processes, one thread each (the engine is single-threaded numba code).
    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        print(client)
        result = edmd.sweep({}, {"n_grains": grains}, seeds=seeds, n_periods=periods,
                            out_dir=args.out_dir, executor=client, progress=False,
                            checkpoint_every=max(1, min(50, periods)))
    print(result.format_table())
    for fail in result.failed:
        print(f"failed: {fail.path}: {fail.error}")

    table = result.table()
    n = table["n_grains"]
    shares = np.sort(table["mean_fillings"], axis=1)[:, ::-1] / n[:, None]
    fig, ax = plt.subplots(figsize=(6, 4))
    for i in range(shares.shape[1]):
        ax.plot(n, shares[:, i], "o", ms=5, mfc="none", color=f"C{i}",
                label=f"{i + 1}{'st' if i == 0 else 'nd' if i == 1 else 'rd' if i == 2 else 'th'}"
                      " fullest")
    ax.axhline(0.25, color="0.7", lw=0.8, ls=":")
    ax.set(xlabel="N [grains]", ylabel="$n_i/N$ (mean of the 2nd half)", ylim=(0, 1),
           title=f"{len(result.runs)} runs on a local Dask cluster")
    ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")
    return 1 if result.failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
