"""Checks that regenerate the paper's results from our own engine and reduced models.

Run ``python -m paper_checks NAME [--quick] [--out DIR] [--jobs J]``; NAME is one of
:data:`CHECKS`, :data:`EXTRA_CHECKS` or ``all`` (the checks of :data:`CHECKS`). See ``paper_checks/README.md``.
"""
CHECKS = ("criterion", "fig1_ks", "fig4_fillings", "fig5_md_diagram", "fig6_flux", "eq10_flux_matrix",
          "fig7_iterative", "fig8_theory", "fig9_convergence")
#: Checks not in ``all``: the calibration map and the soft-sphere cross-check in clusters (hours
#: of CPU in full mode), the ground experiments under gravity, the partitions' thickness,
#: the kinetic theory of binary mixtures, the soft engine in a driven mixture and competitive
#: clustering of a bidisperse gas under gravity (beyond the paper), the pairs of Fig. 4 and the
#: outside code (LAMMPS) on our decks.
EXTRA_CHECKS = ("calibrate", "soft_clusters", "soft_gas", "ground_eggers", "ground_fountain", "ground_row",
                "thickness", "mixture_kinetics", "soft_mixture", "ground_competitive",
                "mixture_cell", "mixture_segregation", "ground_clock", "fig4_pairs", "outside_lammps")

__all__ = ["CHECKS", "EXTRA_CHECKS"]
