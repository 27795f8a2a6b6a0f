"""Reduced models of compartmentalised granular gases (the paper's Secs. IV-VI and beyond).

Flux functions and their statistics, flux matrices, the iterative (stochastic) model,
stationary states from the sum functions, numeric continuation and bifurcation diagrams,
several species (:mod:`reduced.species`: flux laws per species, Hopf points, limit cycles)
and symbolic analysis with sympy. Takes numpy arrays (``Run.fillings``,
``Run.transitions``); never imports the simulation engine.
"""

from . import species, symbolic
from .continuation import ContinuationOptions, bifurcation_diagram
from .diagram import BifurcationDiagram, Branch, SpecialPoint, describe_model
from .flux import (
    CallableFlux,
    EggersFlux,
    FluxFunction,
    MonotonePiece,
    PaperFlux,
    SympyFlux,
    example_paper_flux,
    fit_eggers_flux,
    fit_paper_flux,
)
from .iterative import IterationResult, iterate
from .matrices import (
    FluxMatrixEstimate,
    estimate_flux_matrix,
    lattice_flux_matrix,
    outflow_weights,
    paper_flux_matrix,
    shares,
    validate_flux_matrix,
)
from .species import (
    EggersMixtureFlux,
    SpeciesFlux,
    TabulatedSpeciesFlux,
    continue_species,
    fit_eggers_mixture_flux,
    limit_cycle,
    species_iterate,
    species_outflows,
)
from .stationary import (
    StationaryState,
    conserving_basis,
    group_states,
    refine_state,
    restricted_jacobian,
    stationary_flux_vector,
    stationary_states,
)
from .statistics import BinomialTest, FluxStatistics, flux_statistics, outflow_statistics

__all__ = [
    "bifurcation_diagram",
    "BifurcationDiagram",
    "BinomialTest",
    "Branch",
    "CallableFlux",
    "EggersFlux",
    "EggersMixtureFlux",
    "continue_species",
    "limit_cycle",
    "species",
    "species_iterate",
    "species_outflows",
    "fit_eggers_mixture_flux",
    "TabulatedSpeciesFlux",
    "SpeciesFlux",
    "conserving_basis",
    "describe_model",
    "ContinuationOptions",
    "estimate_flux_matrix",
    "example_paper_flux",
    "fit_eggers_flux",
    "fit_paper_flux",
    "flux_statistics",
    "outflow_statistics",
    "FluxFunction",
    "FluxMatrixEstimate",
    "FluxStatistics",
    "group_states",
    "iterate",
    "IterationResult",
    "lattice_flux_matrix",
    "outflow_weights",
    "MonotonePiece",
    "paper_flux_matrix",
    "shares",
    "PaperFlux",
    "refine_state",
    "restricted_jacobian",
    "SpecialPoint",
    "stationary_flux_vector",
    "stationary_states",
    "StationaryState",
    "symbolic",
    "SympyFlux",
    "validate_flux_matrix",
]
