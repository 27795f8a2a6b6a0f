r"""Several species in compartments: flux laws per species, the iterative model, stationary
states and their stability, and continuation in a parameter with fold, branch and Hopf points.

The fillings of a K-compartment system with S species are an array ``n`` (K, S). Each species s
leaves compartment j at the rate F_s(n_j) per period, a function of the fillings of every
species there (:class:`SpeciesFlux`), and is shared among the neighbours by the flux matrix C
of the geometry (the same for all species):

.. math:: \frac{dn_{k,s}}{dt} = \sum_j C_{jk} F_s(n_{j,1}, \dots, n_{j,S}),

the paper's Eq. (11) species by species (time in periods); the iterative model is its Euler
step with an integer (binomial) variant. Every species is conserved on its own, so the
stationary states and their stability live on the subspace sum_k dn_{k,s} = 0 of each
species ((K - 1) S dimensions, basis :func:`species_basis`). The Jacobian there,

.. math:: J_{(k,s),(j,r)} = C_{jk}\, \partial F_s / \partial n_r\,(n_j),

may have complex eigenvalues: a pair crossing the imaginary axis is a **Hopf point** of the ODE,
where compartments start to oscillate (the granular clock), and the discrete map's
eigenvalues are 1 + lambda. :func:`continue_species` follows a branch of stationary states in
any parameter of the laws by pseudo-arclength continuation and locates folds (the parameter
turns back), branch points (a real eigenvalue crosses 0) and Hopf points (a complex pair
crosses), the latter with the frequency of the pair; :func:`limit_cycle` integrates the ODE
past a Hopf point for the oscillation's period and amplitude.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .matrices import validate_flux_matrix
from .stationary import conserving_basis

__all__ = ["EggersMixtureFlux", "LimitCycle", "SpeciesBranch", "SpeciesFlux", "SpeciesOutflows",
           "TabulatedSpeciesFlux",
           "SpeciesPoint", "continue_species", "fit_eggers_mixture_flux", "limit_cycle",
           "refine_species_state", "species_basis", "species_iterate", "species_jacobian",
           "species_ode", "species_outflows", "species_rates"]


class SpeciesFlux:
    """Outflows per period of every species from one compartment, F(n): (..., S) -> (..., S).

    Parameters
    ----------
    outflow : callable
        ``outflow(n)`` with n (..., S) fillings [grains] of one compartment (any leading
        shape) returning the (..., S) outflows [grains per period].
    n_species : int
        S.
    jacobian : callable, optional
        ``jacobian(n)`` (..., S, S): dF_s/dn_r. Default: central finite differences.
    description : str
        A line naming the law (diagram titles, ``repr``).

    Examples
    --------
    >>> import numpy as np
    >>> F = SpeciesFlux(lambda n: 0.1 * n * np.exp(-n.sum(axis=-1, keepdims=True) / 100), 2)
    >>> F(np.array([50.0, 50.0])).round(3).tolist()
    [1.839, 1.839]
    """

    def __init__(self, outflow, n_species: int, *, jacobian=None, description: str = ""):
        if not (isinstance(n_species, (int, np.integer)) and n_species >= 1):
            raise ValueError(f"n_species={n_species!r} must be an integer >= 1")
        self._outflow, self._jacobian = outflow, jacobian
        self.n_species = int(n_species)
        self.description = description or "F(n)"

    def __call__(self, n) -> np.ndarray:
        return np.asarray(self._outflow(np.asarray(n, dtype=float)), dtype=float)

    def jacobian(self, n) -> np.ndarray:
        """(..., S, S) dF_s/dn_r at the fillings n (..., S)."""
        n = np.asarray(n, dtype=float)
        if self._jacobian is not None:
            return np.asarray(self._jacobian(n), dtype=float)
        out = np.empty(n.shape + (self.n_species,))
        for r in range(self.n_species):
            h = 1e-6 * (1.0 + np.abs(n[..., r]))
            up, down = n.copy(), n.copy()
            up[..., r] += h
            down[..., r] -= h
            out[..., :, r] = (self(up) - self(down)) / (2 * h[..., None])
        return out

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.description})"


class EggersMixtureFlux(SpeciesFlux):
    r"""Eggers' flux (:class:`reduced.EggersFlux`) extended to several species:

    .. math:: F_s(n) = a_s\, n_s\, m\, e^{-b_s m^2},\qquad m = \sum_r w_r n_r,

    one species with w = 1 being Eggers' a n^2 exp(-b n^2): the grains of all species cool the
    gas together, weighted by w_r (a larger grain dissipates more), and species s escapes over
    the partition with its own b_s (a heavier grain needs a hotter gas). A natural form for fits
    of measured two-species fluxes; the literature we could reach gives no published formula
    for it (docs/literature_mixtures.md).

    Parameters
    ----------
    a, b, weights : sequence of float, one per species
        a_s [1/(period grain)] >= 0, b_s [1/grain^2] >= 0, w_s > 0 (dimensionless).
    """

    def __init__(self, a, b, weights):
        self.a, self.b, self.w = (np.asarray(v, dtype=float) for v in (a, b, weights))
        if not (self.a.shape == self.b.shape == self.w.shape and self.a.ndim == 1):
            raise ValueError("a, b and weights must be sequences of one number per species")
        if (self.a < 0).any() or (self.b < 0).any() or (self.w <= 0).any():
            raise ValueError("a and b must be >= 0 and the weights > 0")
        text = ", ".join(f"a={x:.3g} b={y:.3g} w={z:.3g}" for x, y, z in zip(self.a, self.b, self.w))
        super().__init__(self._flux, len(self.a), jacobian=self._derivative,
                         description=f"Eggers mixture: {text}")

    def _flux(self, n):
        m = (n * self.w).sum(axis=-1, keepdims=True)
        return self.a * n * m * np.exp(-self.b * m * m)

    def _derivative(self, n):
        m = (n * self.w).sum(axis=-1, keepdims=True)
        e = np.exp(-self.b * m * m)
        # dF_s/dn_r = a_s e (delta_sr m + n_s w_r (1 - 2 b_s m^2))
        own = (self.a * e * m)[..., :, None] * np.eye(self.n_species)
        cross = (self.a * e * n * (1 - 2 * self.b * m * m))[..., :, None] * self.w
        return own + cross


# -- measured outflows ----------------------------------------------------------------------------
@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SpeciesOutflows:
    """Outflows of every species from a compartment, observed once a period: the fillings
    ``n`` (m, S) of the compartment at the start of the period and the grains of each species
    ``x`` (m, S) that left it during the period, pooled over compartments, periods and runs."""

    n: np.ndarray
    x: np.ndarray

    def binned(self, edges, *, min_count: int = 5):
        """Mean outflows in bins of the fillings: ``edges`` a sequence of S bin-edge arrays
        [grains]; returns (centres (b, S) of the bins' observations, mean outflow (b, S),
        standard error (b, S), count (b,)) of the bins with at least ``min_count``
        observations (the error from the spread within the bin; successive periods are
        correlated, so it is a lower bound)."""
        S = self.n.shape[1]
        if len(edges) != S:
            raise ValueError(f"edges must give {S} arrays of bin edges, one per species")
        idx = [np.digitize(self.n[:, s], edges[s]) - 1 for s in range(S)]
        inside = np.all([(i >= 0) & (i < len(e) - 1) for i, e in zip(idx, edges)], axis=0)
        keys = np.ravel_multi_index([i[inside] for i in idx], [len(e) - 1 for e in edges])
        n, x = self.n[inside], self.x[inside]
        order = np.argsort(keys, kind="stable")
        keys, n, x = keys[order], n[order], x[order]
        cuts = np.flatnonzero(np.diff(keys)) + 1
        out = []
        for nb, xb in zip(np.split(n, cuts), np.split(x, cuts)):
            if len(nb) >= min_count:
                out.append((nb.mean(axis=0), xb.mean(axis=0),
                            xb.std(axis=0, ddof=1) / np.sqrt(len(xb)), len(xb)))
        if not out:
            raise ValueError(f"no bin holds {min_count} observations")
        centre, mean, err, count = (np.array(v) for v in zip(*out))
        return centre, mean, err, count


def species_outflows(species_fillings, species_transitions) -> SpeciesOutflows:
    """The outflows of every species from every compartment in every period of one or several
    runs: ``species_fillings`` (P + 1, K, S) and ``species_transitions`` (P, K, K, S) of
    :class:`edmd.Run` (or lists of them). X_{k,s} = n_{k,s} - transitions[t, k, k, s]."""
    if isinstance(species_fillings, np.ndarray) and species_fillings.ndim == 3:
        species_fillings, species_transitions = [species_fillings], [species_transitions]
    ns, xs = [], []
    for f, tr in zip(species_fillings, species_transitions):
        f, tr = np.asarray(f), np.asarray(tr)
        if f.ndim != 3 or tr.shape != (f.shape[0] - 1, f.shape[1], f.shape[1], f.shape[2]):
            raise ValueError(f"species_fillings {f.shape} and species_transitions {tr.shape} must "
                             "be (P + 1, K, S) and (P, K, K, S)")
        stay = np.einsum("tkks->tks", tr)
        ns.append(f[:-1].reshape(-1, f.shape[2]))
        xs.append((f[:-1] - stay).reshape(-1, f.shape[2]))
    return SpeciesOutflows(n=np.concatenate(ns).astype(float), x=np.concatenate(xs).astype(float))


def fit_eggers_mixture_flux(outflows: SpeciesOutflows, edges, *, min_count: int = 5):
    """:class:`EggersMixtureFlux` fitted to the binned mean outflows (weighted least squares,
    the first species' weight fixed to 1). Returns (flux, standard errors of (a, b, weights)
    as a dict of arrays, reduced chi2)."""
    from scipy.optimize import least_squares
    centre, mean, err, _count = outflows.binned(edges, min_count=min_count)
    S = centre.shape[1]
    sigma = np.maximum(err, 0.5 * np.median(err[err > 0]) if (err > 0).any() else 1.0)
    m = centre @ np.ones(S)
    # start: one species' Eggers fit for each (a from the small-m slope, b from the peak)
    a0 = np.array([max(np.median(mean[:, s] / np.maximum(centre[:, s] * m, 1e-9)), 1e-12)
                   for s in range(S)])
    b0 = np.full(S, 1.0 / max(np.max(m), 1.0) ** 2)

    def model(q):
        a, b, w = q[:S], q[S:2 * S], np.concatenate([[1.0], q[2 * S:]])
        return EggersMixtureFlux(np.abs(a), np.abs(b), np.abs(w))

    def residual(q):
        return ((model(q)(centre) - mean) / sigma).ravel()

    q0 = np.concatenate([a0, b0, np.ones(S - 1)])
    fit = least_squares(residual, q0, x_scale=np.abs(q0) + 1e-12, method="lm", max_nfev=20000)
    dof = max(fit.fun.size - fit.x.size, 1)
    chi2 = float(fit.fun @ fit.fun / dof)
    try:
        cov = np.linalg.inv(fit.jac.T @ fit.jac) * chi2
        se = np.sqrt(np.diag(cov))
    except np.linalg.LinAlgError:
        se = np.full(fit.x.size, np.nan)
    errors = {"a": se[:S], "b": se[S:2 * S], "weights": np.concatenate([[0.0], se[2 * S:]])}
    return model(fit.x), errors, chi2


class TabulatedSpeciesFlux(SpeciesFlux):
    """The measured outflows as a flux law: F_s(n) = n_s p_s(n), with p_s the outflow per
    grain of species s measured in bins of the fillings, linear between the bins' mean
    fillings (a Delaunay triangulation of them) and the nearest bin's value outside; no law's
    form assumed. Built by :meth:`from_outflows`."""

    def __init__(self, centres, per_grain):
        from scipy.interpolate import LinearNDInterpolator, NearestNDInterpolator
        centres, per_grain = np.asarray(centres, float), np.asarray(per_grain, float)
        S = centres.shape[1]
        self.centres, self.per_grain = centres, per_grain
        if S == 1:                      # one filling: linear in it, the end bins' values beyond
            order = np.argsort(centres[:, 0])
            x, y = centres[order, 0], per_grain[order]

            def linear(flat):
                return np.stack([np.interp(flat[:, 0], x, y[:, s]) for s in range(y.shape[1])], axis=-1)
        else:
            linear = LinearNDInterpolator(centres, per_grain) if len(centres) > S else None
        nearest = NearestNDInterpolator(centres, per_grain) if S > 1 else None

        def outflow(n):
            flat = n.reshape(-1, S)
            p = linear(flat) if linear is not None else np.full(flat.shape, np.nan)
            outside = np.isnan(p).any(axis=1)
            if outside.any():
                p[outside] = nearest(flat[outside])
            return (flat * np.clip(p, 0.0, 1.0)).reshape(n.shape)

        super().__init__(outflow, S, description=f"table of {len(centres)} bins")

    @classmethod
    def from_outflows(cls, outflows: SpeciesOutflows, edges, *, min_count: int = 5):
        """The table of ``outflows`` binned by ``edges`` (one array per species [grains]), the
        bins with at least ``min_count`` observations; p_s = mean X_s / mean n_s (0 where the
        bin holds none of species s)."""
        centre, mean, _err, _count = outflows.binned(edges, min_count=min_count)
        per_grain = np.divide(mean, centre, out=np.zeros_like(mean), where=centre > 0)
        return cls(centre, per_grain)


# -- the model ------------------------------------------------------------------------------------
def _check(flux, C, n):
    C = validate_flux_matrix(C)
    n = np.asarray(n, dtype=float)
    if n.shape[-2:] != (C.shape[0], flux.n_species):
        raise ValueError(f"fillings of shape {n.shape} must end in (K, S) = "
                         f"({C.shape[0]}, {flux.n_species})")
    return C, n


def species_rates(flux: SpeciesFlux, C, n) -> np.ndarray:
    """dn/dt (..., K, S) [grains per period] of the fillings n (..., K, S): C^T F(n) per species."""
    C, n = _check(flux, C, n)
    return np.einsum("jk,...js->...ks", C, flux(n))


def species_basis(n_compartments: int, n_species: int) -> np.ndarray:
    """Orthonormal basis (K S, (K - 1) S) of the fillings that keep every species' total,
    the flattened index being k S + s."""
    return np.kron(conserving_basis(n_compartments), np.eye(n_species))


def species_jacobian(flux: SpeciesFlux, C, n, *, restricted: bool = True) -> np.ndarray:
    """Jacobian of :func:`species_rates` at n (K, S): (K S, K S) with entries
    C_jk dF_s/dn_r(n_j) at row k S + s, column j S + r; ``restricted`` (default) gives it on the
    subspace of :func:`species_basis` ((K - 1) S square), where its eigenvalues decide the
    stability of a stationary state."""
    C, n = _check(flux, C, n)
    K, S = n.shape
    d = flux.jacobian(n)                                     # (K, S, S): dF_s/dn_r at n_j
    J = np.einsum("jk,jsr->ksjr", C, d).reshape(K * S, K * S)
    if not restricted:
        return J
    Q = species_basis(K, S)
    return Q.T @ J @ Q


def refine_species_state(flux: SpeciesFlux, C, n, *, tol: float = 1e-12,
                         max_newton: int = 50) -> np.ndarray:
    """The stationary state (K, S) near the fillings n, with every species' total kept:
    Newton's method on the rates restricted to :func:`species_basis`. Raises ``ValueError``
    when it does not converge."""
    C, n = _check(flux, C, n)
    K, S = n.shape
    Q = species_basis(K, S)
    x = n.reshape(-1).copy()
    scale = max(1.0, np.abs(x).max())
    for _ in range(max_newton):
        g = Q.T @ species_rates(flux, C, x.reshape(K, S)).reshape(-1)
        step = np.linalg.lstsq(species_jacobian(flux, C, x.reshape(K, S)), -g, rcond=None)[0]
        x = x + Q @ step
        if np.abs(step).max() <= tol * scale:
            return x.reshape(K, S)
    raise ValueError("Newton's method did not converge to a stationary state from these fillings")


def species_iterate(flux: SpeciesFlux, C, n0, n_steps: int, *, noise=None, seed=None,
                    record_every: int = 1, transitions: bool = False):
    """The iterative model: fillings (R, n_records, K, S) of R realisations from n0 ((K, S) or
    (R, K, S)), one step a period, record r being step ``r * record_every``.

    Compartment j sends X_{j,s} = w_j F_s(n_j) grains of species s (w_j = -c_jj, clipped to
    [0, n_{j,s}]) to its neighbours k in the shares c_jk / w_j. ``noise=None``: the
    deterministic map, the Euler step of the ODE; ``"binomial"``: integer fillings,
    X_{j,s} ~ B(n_{j,s}, X_{j,s} / n_{j,s}) split by a multinomial draw. Every species' total
    is conserved (exactly for the integers). With ``transitions`` (and ``record_every=1``)
    also the (R, n_steps, K, K, S) counts of each step, as :class:`edmd.Run` has them
    (``[t, j, k, s]``: species s in j at step t and in k at t + 1).
    """
    C, n = _check(flux, C, n0)
    if noise not in (None, "binomial"):
        raise ValueError(f"noise={noise!r} must be None or 'binomial'")
    if not (isinstance(record_every, (int, np.integer)) and record_every >= 1):
        raise ValueError(f"record_every={record_every!r} must be an integer >= 1")
    if transitions and record_every != 1:
        raise ValueError("transitions are recorded at every step: record_every must be 1")
    n = np.array(n[None] if n.ndim == 2 else n, dtype=float)
    if noise == "binomial":
        n = np.rint(n)
    rng = np.random.default_rng(seed)
    R, K, S = n.shape
    w = -np.diag(C)
    share = np.divide(C, w[:, None], out=np.zeros_like(C), where=w[:, None] > 0)
    np.fill_diagonal(share, 0.0)
    records, moves = [n.copy()], []
    diagonal = np.arange(K)
    for step in range(1, n_steps + 1):
        X = np.clip(flux(n) * w[None, :, None], 0.0, n)
        if noise is None:
            M = share[None, :, :, None] * X[:, :, None, :]                 # (R, j, k, S)
        else:
            p = np.divide(X, n, out=np.zeros_like(X), where=n > 0)
            gone = rng.binomial(n.astype(np.int64), np.clip(p, 0.0, 1.0))
            M = np.zeros((R, K, K, S))
            for j in np.flatnonzero(w > 0):
                M[:, j] = np.transpose(rng.multinomial(gone[:, j, :], share[j]), (0, 2, 1))
            X = gone.astype(float)
        M[:, diagonal, diagonal, :] = n - X
        n = M.sum(axis=1)
        if transitions:
            moves.append(M)
        if step % record_every == 0:
            records.append(n.copy())
    fillings = np.stack(records, axis=1)
    if not transitions:
        return fillings
    moves = np.stack(moves, axis=1) if moves else np.zeros((R, 0, K, K, S))
    return fillings, (moves.astype(np.int64) if noise == "binomial" else moves)


def species_ode(flux: SpeciesFlux, C, n0, duration: float, *, n_points: int = 1000,
                rtol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (11) species by species integrated over ``duration`` [periods] from n0 (K, S):
    (times (n_points,), fillings (n_points, K, S))."""
    from scipy.integrate import solve_ivp
    C, n = _check(flux, C, n0)
    K, S = n.shape
    times = np.linspace(0.0, duration, n_points)
    sol = solve_ivp(lambda _t, x: species_rates(flux, C, x.reshape(K, S)).reshape(-1),
                    (0.0, duration), n.reshape(-1), t_eval=times, rtol=rtol, atol=rtol * max(1.0, np.abs(n).max()),
                    method="DOP853")
    if not sol.success:
        raise RuntimeError(f"the integration failed: {sol.message}")
    return sol.t, sol.y.T.reshape(-1, K, S)


# -- continuation in a parameter ----------------------------------------------------------------------
@dataclass(frozen=True, slots=True, kw_only=True)
class SpeciesPoint:
    """A special point of a branch: ``kind`` "fold", "branch" or "hopf", the parameter value,
    the fillings (K, S), the restricted Jacobian's eigenvalues there and, at a Hopf point, the
    angular frequency [1/period] of the crossing pair and the period 2 pi / omega [periods]."""

    kind: str
    parameter: float
    fillings: np.ndarray
    eigenvalues: np.ndarray
    frequency: float = float("nan")

    @property
    def period(self) -> float:
        """2 pi / frequency [periods] (Hopf points; nan otherwise)."""
        return 2 * np.pi / self.frequency if self.frequency > 0 else float("nan")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SpeciesBranch:
    """A branch of stationary states followed in a parameter.

    Attributes
    ----------
    parameter : (m,) array
    fillings : (m, K, S) array
    eigenvalues : (m, (K - 1) S) complex array
        Of the restricted Jacobian, sorted by decreasing real part.
    stable : (m,) bool array
        Every eigenvalue with a negative real part (the ODE's stability).
    special : tuple of SpeciesPoint
    name : str
        The parameter's name.
    """

    parameter: np.ndarray
    fillings: np.ndarray
    eigenvalues: np.ndarray
    stable: np.ndarray
    special: tuple = field(default=())
    name: str = "p"

    def plot(self, ax=None, *, compartment: int = 0, species: int = 0):
        """n_{compartment, species} against the parameter, stable solid and unstable dashed,
        the special points marked and named in the legend; returns the Axes."""
        import matplotlib.pyplot as plt
        if ax is None:
            ax = plt.subplots(figsize=(6, 4))[1]
        y = self.fillings[:, compartment, species]
        for flag, style in ((True, "-"), (False, "--")):
            ax.plot(self.parameter, np.where(self.stable == flag, y, np.nan), style, color="C0",
                    label="stable" if flag else "unstable")
        marks = {"fold": "s", "branch": "o", "hopf": "*"}
        for kind, marker in marks.items():
            pts = [p for p in self.special if p.kind == kind]
            if pts:
                label = kind if kind != "hopf" else "Hopf (" + ", ".join(
                    f"{self.name} = {p.parameter:.4g}, period {p.period:.3g} T" for p in pts) + ")"
                ax.plot([p.parameter for p in pts], [p.fillings[compartment, species] for p in pts],
                        marker, color="C3", ms=9, ls="none", label=label)
        ax.set_xlabel(self.name)
        ax.set_ylabel(f"n (compartment {compartment}, species {species})")
        ax.legend(fontsize=8)
        return ax


#: Largest angle [rad] between the tangents of two consecutive points of a branch.
MAX_TURN = 0.1


def _sorted_eigenvalues(J):
    lam = np.linalg.eigvals(J)
    return lam[np.argsort(-lam.real, kind="stable")]


class _Curve:
    """The stationary states of ``flux_of(p)`` near a start as the zero set of the restricted
    rates G(u, p), u the coordinates on :func:`species_basis` about the start; arclength in
    the scaled coordinates (u / scale, p / width)."""

    def __init__(self, flux_of, C, start, width):
        self.flux_of, self.C = flux_of, C
        self.shape = start.shape
        self.Q = species_basis(*start.shape)
        self.base = start.reshape(-1)
        self.scale = np.array([max(1.0, np.abs(self.base).max())] * self.Q.shape[1] + [width])

    def fillings(self, z):
        return (self.base + self.Q @ z[:-1]).reshape(self.shape)

    def residual(self, z):
        return self.Q.T @ species_rates(self.flux_of(z[-1]), self.C, self.fillings(z)).reshape(-1)

    def jacobian(self, z):
        """(the restricted Jacobian in u, the full one in z)."""
        p = z[-1]
        ju = species_jacobian(self.flux_of(p), self.C, self.fillings(z))
        h = 1e-7 * max(1.0, abs(p))
        up, down = z.copy(), z.copy()
        up[-1] += h
        down[-1] -= h
        jp = (self.residual(up) - self.residual(down)) / (2 * h)
        return ju, np.hstack([ju, jp[:, None]])

    def tangent(self, z, previous):
        """Unit tangent in scaled coordinates, oriented along ``previous`` (or towards larger
        p when ``previous`` is a number: the sign wanted for the parameter)."""
        t = np.linalg.svd(self.jacobian(z)[1] * self.scale)[2][-1]
        if np.ndim(previous) == 0:
            return t if t[-1] * previous >= 0 else -t
        return t if t @ previous >= 0 else -t

    def correct(self, z, tangent=None, anchor=None):
        """Newton's method at fixed p (no tangent) or on the hyperplane through ``anchor``
        orthogonal to ``tangent`` (scaled); returns (z, converged)."""
        z = z.copy()
        for _ in range(60):
            g = self.residual(z)
            ju, jz = self.jacobian(z)
            if tangent is None:
                dz = np.append(np.linalg.lstsq(ju, -g, rcond=None)[0], 0.0)
            else:
                h = ((z - anchor) / self.scale) @ tangent
                A = np.vstack([jz, tangent / self.scale])
                dz = np.linalg.lstsq(A, -np.append(g, h), rcond=None)[0]
            z += dz
            if (np.abs(dz) <= 1e-11 * self.scale).all():
                return z, True
        return z, False

    def spectrum(self, z):
        return _sorted_eigenvalues(self.jacobian(z)[0])


def continue_species(flux_of, C, start, p_range, *, step: float = 0.01, max_points: int = 5000,
                     name: str = "p", imag_tol: float = 1e-7) -> SpeciesBranch:
    """Follow the stationary states of ``flux_of(p)`` (a :class:`SpeciesFlux` for each value of
    the parameter p) from near the fillings ``start`` (K, S) at ``p_range[0]`` until p leaves
    ``p_range`` (pseudo-arclength continuation; every species keeps the total of ``start``).

    Between consecutive points the restricted Jacobian's eigenvalues are watched: a real one
    crossing 0 is a branch point, a complex pair (|Im| > ``imag_tol``) crossing the imaginary
    axis a Hopf point, and a turn of the parameter a fold; each is located by bisection on the
    arclength. ``step`` is the largest arclength step as a fraction of the width of
    ``p_range`` (in units scaled by the largest filling and that width).
    """
    p0, p1 = (float(v) for v in p_range)
    if p1 == p0:
        raise ValueError(f"p_range={p_range!r} must have two different ends")
    C = validate_flux_matrix(C)
    start = np.asarray(start, dtype=float)
    curve = _Curve(flux_of, C, start, abs(p1 - p0))
    z, ok = curve.correct(np.append(np.zeros(curve.Q.shape[1]), p0))
    if not ok:
        raise ValueError("no stationary state near the start fillings at the first parameter value")
    t = curve.tangent(z, np.sign(p1 - p0))
    lam = curve.spectrum(z)
    points, special, ds = [(z, lam)], [], step
    while len(points) < max_points and min(p0, p1) <= z[-1] <= max(p0, p1):
        guess = z + ds * t * curve.scale
        zn, ok = curve.correct(guess, t, guess)
        tn = curve.tangent(zn, t) if ok else t
        # a step that the corrector carries far from the predictor or that turns the tangent
        # by more than MAX_TURN may have jumped to another branch: halve it
        if not ok or t @ tn < np.cos(MAX_TURN) or \
                np.linalg.norm((zn - guess) / curve.scale) > 0.5 * ds:
            ds /= 2
            if ds < 1e-9:
                break
            continue
        lam_n = curve.spectrum(zn)
        for kind in _crossings(lam, lam_n, t, tn, imag_tol):
            special.append(_locate(curve, kind, z, t, ds, imag_tol))
        z, t, lam = zn, tn, lam_n
        points.append((z, lam))
        ds = min(step, 1.5 * ds)
    lam = np.array([q[1] for q in points])
    return SpeciesBranch(parameter=np.array([q[0][-1] for q in points]),
                         fillings=np.array([curve.fillings(q[0]) for q in points]),
                         eigenvalues=lam, stable=(lam.real < 0).all(axis=1),
                         special=tuple(sorted(special, key=lambda q: q.parameter)), name=name)


def _counts(lam, imag_tol):
    """(unstable real eigenvalues, unstable complex ones) of a spectrum."""
    complex_ = np.abs(lam.imag) > imag_tol
    return int(((lam.real > 0) & ~complex_).sum()), int(((lam.real > 0) & complex_).sum())


def _crossings(lam_a, lam_b, t_a, t_b, imag_tol):
    """The special points between two consecutive points of a branch."""
    out = []
    if t_a[-1] * t_b[-1] < 0:
        out.append("fold")
    (ra, ca), (rb, cb) = _counts(lam_a, imag_tol), _counts(lam_b, imag_tol)
    if ca != cb:
        out.append("hopf")
    if ra != rb and "fold" not in out:
        out.append("branch")
    return out


def _test_value(curve, kind, z, t_ref, imag_tol):
    """A function of the point z that changes sign at the special point ``kind``."""
    if kind == "fold":
        return curve.tangent(z, t_ref)[-1]
    lam = curve.spectrum(z)
    pick = np.abs(lam.imag) > imag_tol if kind == "hopf" else np.abs(lam.imag) <= imag_tol
    part = lam[pick].real
    return part[np.argmin(np.abs(part))] if part.size else np.nan


def _locate(curve, kind, z_a, t_a, ds, imag_tol):
    """Bisection on the arclength from z_a (tangent t_a) over one step ds."""
    def at(s):
        guess = z_a + s * t_a * curve.scale
        return curve.correct(guess, t_a, guess)[0]

    lo, hi = 0.0, ds
    f_lo = _test_value(curve, kind, z_a, t_a, imag_tol)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        f = _test_value(curve, kind, at(mid), t_a, imag_tol)
        if np.sign(f) == np.sign(f_lo):
            lo, f_lo = mid, f
        else:
            hi = mid
        if hi - lo <= 1e-13 * ds:
            break
    z = at(0.5 * (lo + hi))
    lam = curve.spectrum(z)
    freq = float("nan")
    if kind == "hopf":
        pair = lam[np.abs(lam.imag) > imag_tol]
        freq = float(np.abs(pair[np.argmin(np.abs(pair.real))].imag))
    return SpeciesPoint(kind=kind, parameter=float(z[-1]), fillings=curve.fillings(z),
                        eigenvalues=lam, frequency=freq)


# -- oscillations -------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class LimitCycle:
    """A sustained oscillation of the ODE: ``period`` [periods of the drive], ``amplitude``
    (K, S) half the peak-to-peak swing of each filling [grains], and the last stretch of the
    trajectory (``times``, ``fillings``) it was measured on."""

    period: float
    amplitude: np.ndarray
    times: np.ndarray
    fillings: np.ndarray


def limit_cycle(flux: SpeciesFlux, C, start, *, duration: float, transient: float,
                n_points: int = 20000) -> LimitCycle:
    """Integrate the ODE from ``start`` (K, S) for ``duration`` periods and measure the
    oscillation after ``transient``: its period from the upward crossings of the mean by
    the most swinging filling (interpolated), its amplitude from the extremes. A state that
    settles (no swing above 1e-6 of the fillings) raises ``ValueError``."""
    if not 0 <= transient < duration:
        raise ValueError(f"transient={transient!r} must be in [0, duration={duration!r})")
    t, n = species_ode(flux, C, start, duration, n_points=n_points)
    keep = t >= transient
    t, n = t[keep], n[keep]
    swing = 0.5 * (n.max(axis=0) - n.min(axis=0))
    k, s = np.unravel_index(np.argmax(swing), swing.shape)
    if swing[k, s] <= 1e-6 * max(1.0, np.abs(n).max()):
        raise ValueError("the trajectory settles: no limit cycle from this start")
    x = n[:, k, s] - 0.5 * (n[:, k, s].max() + n[:, k, s].min())
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    if len(up) < 2:
        raise ValueError("fewer than two oscillations after the transient: integrate longer")
    crossings = t[up] - x[up] * (t[up + 1] - t[up]) / (x[up + 1] - x[up])
    return LimitCycle(period=float(np.mean(np.diff(crossings))), amplitude=swing, times=t,
                      fillings=n)
