r"""Pseudo-arclength continuation of stationary states in N, for any K and any flux matrix C.

Stationary states with sum n_i = N form curves in filling space: the solutions of the
K - 1 independent equations

.. math:: g(n) = Q^T C^T F(n) = 0,

with Q an orthonormal basis of the subspace sum dn_i = 0 (C^T F always lies in it), and
N = 1 . n read off along the curve. The curve is followed by Keller's pseudo-arclength
method (Euler predictor along the tangent, Newton corrector on the hyperplane orthogonal
to it, step-size control by Newton iterations and by the turning of the tangent).

Between consecutive points, three test functions are watched:

- the N-component of the tangent, which changes sign at a **fold**;
- the sign of det [Dg; t^T], which changes at a simple **branch point**;
- the number of unstable eigenvalues of the restricted Jacobian Q^T J Q, which changes
  by m when m eigenvalues cross zero together. Symmetric compartment systems have such
  multiple branch points (the homogeneous state of the 2 x 2 cell loses 3 eigenvalues at
  once, the side pair being degenerate): det changes sign only for odd m, the count sees
  every m. A complex pair crossing (Hopf) changes the count by 2 with no zero eigenvalue;
  it is labelled ``"hopf"``.

Each event is located by bisection on the arclength (the last interval is stored). At a
branch point the near-null space of Dg, orthogonal to the branch tangent, gives the
directions to switch along; for multiplicity > 1 its basis, their pairwise combinations
and the projections of the symmetry-adapted directions e_S - |S|/K (the fixed-point
subspaces of states with the compartments of S alike) are all tried. A candidate lands on
the new branch by Newton on the hyperplane d . (n - n*) = h. Directions already explored
at a branch point (the parent branch, branches that reached it) are skipped, and a branch
point found again on another branch is recognised by its location.

F may have kinks (breakpoints where F' jumps, e.g. the paper's N_m): the corrector still
converges there, eigenvalues may then jump across 0 rather than cross it; such points are
flagged ``smooth=False``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from .diagram import BifurcationDiagram, Branch, SpecialPoint
from .flux import as_flux
from .matrices import validate_flux_matrix
from .stationary import conserving_basis

__all__ = ["ContinuationOptions", "bifurcation_diagram"]

_LOCATE_NEWTON = 60  # Newton converges only linearly next to a branch point


@dataclass(frozen=True, slots=True, kw_only=True)
class ContinuationOptions:
    """Options of the continuation (lengths in units of the width of ``n_range``).

    Parameters
    ----------
    initial_step, min_step, max_step : float
        Arclength steps as fractions of the width of the N range (dimensionless).
    max_turn : float
        Largest angle between successive tangents [rad]; larger turns halve the step.
    newton_tol : float
        Relative size of the last Newton correction at convergence.
    max_newton : int
        Newton iterations before a step is refused.
    bisection_tol : float
        Length of the final bisection interval, as a fraction of the width.
    switch_offset : float
        Distance from a branch point at which a new branch is sought (fraction of width).
    max_steps : int
        Steps per branch.
    max_branches : int
        Branches in the whole diagram.
    max_subset_size : int
        Compartment count up to which the symmetry-adapted directions of all subsets are
        tried at multiple branch points (2^K directions).
    """

    initial_step: float = 1e-3
    min_step: float = 1e-9
    max_step: float = 1e-2
    max_turn: float = 0.15
    newton_tol: float = 1e-11
    max_newton: int = 8
    bisection_tol: float = 1e-11
    switch_offset: float = 2e-4
    max_steps: int = 20_000
    max_branches: int = 400
    max_subset_size: int = 12

    def __post_init__(self):
        for name in ("initial_step", "min_step", "max_step", "max_turn", "newton_tol", "bisection_tol", "switch_offset"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if not self.min_step <= self.initial_step <= self.max_step:
            raise ValueError(
                f"need min_step <= initial_step <= max_step, got {self.min_step!r}, {self.initial_step!r}, {self.max_step!r}"
            )
        for name in ("max_newton", "max_steps", "max_branches", "max_subset_size"):
            if not (int(getattr(self, name)) == getattr(self, name) and getattr(self, name) >= 1):
                raise ValueError(f"{name} must be an integer >= 1, got {getattr(self, name)!r}")


@dataclass(slots=True)
class _Point:
    """A computed point of a branch with its test functions."""

    x: np.ndarray
    tangent: np.ndarray
    eigenvalues: np.ndarray
    det_sign: float

    @property
    def n_unstable(self) -> int:
        return int(np.sum(self.eigenvalues.real > 0))

    @property
    def dn_total(self) -> float:
        return float(self.tangent.sum())


@dataclass(slots=True)
class _BranchPoint:
    """A located branch point and the unit directions already explored from it."""

    index: int  # in the special-point list
    x: np.ndarray
    tangent: np.ndarray
    multiplicity: int
    smooth: bool
    explored: list


class _Continuation:
    """The system g(n) = Q^T C^T F(n) = 0 and the continuation machinery."""

    def __init__(self, flux, C, n_range, options):
        self.flux = flux
        self.C = C
        self.K = C.shape[0]
        self.Q = conserving_basis(self.K)
        self.QtCt = self.Q.T @ C.T
        self.n_range = n_range
        self.width = n_range[1] - n_range[0]
        self.options = options
        self.branches: list[Branch] = []
        self.points: list[SpecialPoint] = []
        self.branch_points: list[_BranchPoint] = []
        self.symmetries = _automorphisms(C) if self.K <= options.max_subset_size else [np.arange(self.K)]

    # -- the system ---------------------------------------------------------------------
    def g(self, x):
        with np.errstate(over="ignore", invalid="ignore"):
            return self.QtCt @ self.flux(x)

    def dg(self, x):
        with np.errstate(over="ignore", invalid="ignore"):
            return self.QtCt * self.flux.derivative(x)[None, :]

    def eigenvalues(self, x):
        eig = np.linalg.eigvals(self.dg(x) @ self.Q)
        return eig[np.argsort(-eig.real, kind="stable")]

    def correct(self, x, normal, base, value, max_newton=None):
        """Newton on g(x) = 0, normal . (x - base) = value; returns (x, iterations) or None."""
        scale = max(1.0, float(np.abs(x).max()))
        for iteration in range(1, (max_newton or self.options.max_newton) + 1):
            residual = np.append(self.g(x), normal @ (x - base) - value)
            try:
                dx = np.linalg.solve(np.vstack([self.dg(x), normal]), residual)
            except np.linalg.LinAlgError:
                return None
            x = x - dx
            if not np.all(np.isfinite(x)):
                return None
            if np.abs(dx).max() <= self.options.newton_tol * scale:
                return x, iteration
        return None

    def null_vectors(self, x, count):
        """The ``count`` right singular vectors of Dg(x) with the smallest singular values."""
        _, _, vt = np.linalg.svd(self.dg(x))
        return vt[-count:].T

    def tangent(self, x, previous):
        """Unit tangent at x, oriented along ``previous``."""
        try:
            t = np.linalg.solve(np.vstack([self.dg(x), previous]), np.eye(self.K)[-1])
        except np.linalg.LinAlgError:
            t = self.null_vectors(x, 1)[:, 0]
        t = t / np.linalg.norm(t)
        return t if t @ previous >= 0 else -t

    def point(self, x, previous_tangent):
        t = self.tangent(x, previous_tangent)
        det = np.linalg.det(np.vstack([self.dg(x), t]))
        return _Point(x=x, tangent=t, eigenvalues=self.eigenvalues(x), det_sign=float(np.sign(det)))

    def on_kink(self, x):
        tol = 1e-7 * max(1.0, self.width)
        return any(np.any(np.abs(x - b) < tol) for b in self.flux.breakpoints)

    # -- events -------------------------------------------------------------------------
    def locate(self, a: _Point, b: _Point, step: float, s_a: float, branch_index: int):
        """Bisect the interval (a, b) for the event that changed a test function."""
        fold = a.dn_total * b.dn_total < 0
        if fold:
            def side(p):
                return p.dn_total * a.dn_total > 0
        elif a.det_sign != b.det_sign:
            def side(p):
                return p.det_sign == a.det_sign
        else:
            def side(p):
                return p.n_unstable == a.n_unstable
        lo, hi = 0.0, step
        p_lo, p_hi = a, b
        while hi - lo > self.options.bisection_tol * self.width:
            mid = 0.5 * (lo + hi)
            found = self.correct(a.x + mid * a.tangent, a.tangent, a.x, mid, max_newton=_LOCATE_NEWTON)
            if found is None:
                break
            p_mid = self.point(found[0], a.tangent)
            if side(p_mid):
                lo, p_lo = mid, p_mid
            else:
                hi, p_hi = mid, p_mid
        mid = 0.5 * (lo + hi)
        found = self.correct(a.x + mid * a.tangent, a.tangent, a.x, mid, max_newton=_LOCATE_NEWTON)
        x = found[0] if found is not None else 0.5 * (p_lo.x + p_hi.x)
        eig = self.eigenvalues(x)
        smooth = not self.on_kink(x)
        jump = abs(b.n_unstable - a.n_unstable)
        scale = max(np.abs(a.eigenvalues).max(), np.abs(b.eigenvalues).max(), 1e-300)
        near_zero = int(np.sum(np.abs(eig) < 1e-4 * scale))
        if fold:
            kind, multiplicity = "fold", 1
        elif smooth and not near_zero and np.any(np.abs(eig.imag) > 1e-4 * scale):
            kind, multiplicity = "hopf", 2
        else:  # real eigenvalues cross 0 (smooth) or jump across it (at a kink of F)
            kind, multiplicity = "branch", max(near_zero if smooth else 0, jump, 1)
        converged = hi - lo <= self.options.bisection_tol * self.width
        point = SpecialPoint(
            kind=kind,
            fillings=x,
            branch=branch_index,
            arclength=s_a + mid,
            bracket=np.array([s_a + lo, s_a + hi]),
            bracket_fillings=np.stack([p_lo.x, p_hi.x]),
            multiplicity=multiplicity,
            smooth=smooth,
            eigenvalues=eig,
            located=converged,
        )
        return point, p_lo.tangent, converged

    def find_branch_point(self, x, tol):
        for known in self.branch_points:
            if np.linalg.norm(known.x - x) < tol:
                return known
        return None

    def register(self, point: SpecialPoint, tangent_in, tangent_out, converged: bool) -> None:
        """Record a special point; a branch point already known only gains explored directions."""
        if point.kind != "branch":
            self.points.append(point)
            return
        spread = np.linalg.norm(point.bracket_fillings[1] - point.bracket_fillings[0])
        known = self.find_branch_point(point.fillings, max(1e-5 * self.width, 10 * spread))
        if known is not None:
            known.explored.extend([-tangent_in, tangent_out])
            return
        self.points.append(point)
        self.branch_points.append(
            _BranchPoint(
                index=len(self.points) - 1,
                x=point.fillings,
                tangent=tangent_in,
                multiplicity=point.multiplicity,
                smooth=point.smooth,
                explored=[-tangent_in, tangent_out],
            )
        )

    def commit(self, points, arclength, events, origin: _BranchPoint | None) -> None:
        """Store a branch, its special points, and their images under the symmetries of C."""
        fillings = np.array([p.x for p in points])
        eigenvalues = np.array([p.eigenvalues for p in points])
        probe = [0, len(points) // 2, -1]
        tol = 1e-6 * self.width
        seen: list[np.ndarray] = []
        for perm in self.symmetries:
            image = fillings[:, perm]
            if any(np.abs(image[probe] - other[probe]).max() < tol for other in seen):
                continue
            seen.append(image)
            origin_index = -1
            if origin is not None:
                origin_image = self.find_branch_point(origin.x[perm], tol)
                origin_index = origin_image.index if origin_image is not None else origin.index
                if origin_image is not None:
                    origin_image.explored.append(points[0].tangent[perm])
            index = len(self.branches)
            self.branches.append(Branch(fillings=image, eigenvalues=eigenvalues, arclength=np.asarray(arclength), origin=origin_index))
            for point, tangent_in, tangent_out, converged in events:
                moved = SpecialPoint(
                    kind=point.kind,
                    fillings=point.fillings[perm],
                    branch=index,
                    arclength=point.arclength,
                    bracket=point.bracket,
                    bracket_fillings=point.bracket_fillings[:, perm],
                    multiplicity=point.multiplicity,
                    smooth=point.smooth,
                    eigenvalues=point.eigenvalues,
                    located=point.located,
                )
                self.register(moved, tangent_in[perm], tangent_out[perm], converged)

    # -- one branch ---------------------------------------------------------------------
    def follow(self, start: _Point, prefix: list[_Point] = ()):
        """Continue from ``start`` along its tangent until the range or the domain ends.

        Returns the points, their arclengths and the located events.
        """
        opts = self.options
        points = [*prefix, start]
        arclength = [0.0] * len(prefix) + [float(np.linalg.norm(start.x - prefix[-1].x)) if prefix else 0.0]
        events = []
        step = opts.initial_step * self.width
        current = start
        n_lo, n_hi = self.n_range
        for _ in range(opts.max_steps):
            found = self.correct(current.x + step * current.tangent, current.tangent, current.x, step)
            new = None
            if found is not None:
                x, iterations = found
                if np.all(x >= 0):
                    candidate = self.point(x, current.tangent)
                    turn = np.arccos(np.clip(candidate.tangent @ current.tangent, -1.0, 1.0))
                    if turn <= opts.max_turn or step <= 4 * opts.min_step * self.width:
                        new = candidate
                elif step <= 4 * opts.min_step * self.width:
                    break  # the branch leaves n >= 0
            if new is None:
                step *= 0.5
                if step < opts.min_step * self.width:
                    break
                continue
            if (current.dn_total * new.dn_total < 0 or current.det_sign != new.det_sign
                    or current.n_unstable != new.n_unstable):
                point, tangent_in, converged = self.locate(current, new, step, arclength[-1], -1)
                events.append((point, tangent_in, new.tangent, converged))
            points.append(new)
            arclength.append(arclength[-1] + step)
            current = new
            n_total = current.x.sum()
            if n_total > n_hi or n_total < n_lo:
                break
            if len(points) > 5 and np.linalg.norm(current.x - start.x) < step:
                break  # closed loop
            if iterations <= 3:
                step = min(1.6 * step, opts.max_step * self.width)
        return points, arclength, events

    # -- branch switching ---------------------------------------------------------------
    def directions(self, bp: _BranchPoint) -> list[np.ndarray]:
        """Unit directions to switch along at a branch point (orthogonal to its tangent)."""
        t = bp.tangent
        basis = self.null_vectors(bp.x, bp.multiplicity + 1) if bp.smooth else self.Q
        basis = basis - np.outer(t, t @ basis)
        u, s, _ = np.linalg.svd(basis, full_matrices=False)
        basis = u[:, s > 1e-8 * s.max()]
        if bp.smooth:
            basis = basis[:, : bp.multiplicity]
        candidates = list(basis.T)
        if basis.shape[1] > 1:
            candidates += [(a + sign * b) / np.sqrt(2) for a, b in itertools.combinations(basis.T, 2) for sign in (1, -1)]
            if self.K <= self.options.max_subset_size:
                for size in range(1, self.K // 2 + 1):
                    for subset in itertools.combinations(range(self.K), size):
                        d = -np.full(self.K, size / self.K)
                        d[list(subset)] += 1.0
                        projected = basis @ (basis.T @ d)
                        if np.linalg.norm(projected) > 0.5 * np.linalg.norm(d):
                            candidates.append(projected)
        unique: list[np.ndarray] = []
        for d in candidates:
            d = d / np.linalg.norm(d)
            if all(abs(d @ e) < 0.999 for e in unique):
                unique.append(d)
        return unique

    def switch(self, bp: _BranchPoint) -> None:
        """Seek and follow every new branch through a branch point."""
        offset = self.options.switch_offset * self.width
        head_eigenvalues = self.eigenvalues(bp.x)
        for d in self.directions(bp):
            for sign in (1.0, -1.0):
                if len(self.branches) >= self.options.max_branches:
                    return
                found = self.correct(bp.x + sign * offset * d, d, bp.x, sign * offset)
                if found is None or np.any(found[0] < 0):
                    continue
                r = found[0] - bp.x
                distance = np.linalg.norm(r)
                if not 0.1 * offset < distance < 10 * offset:
                    continue
                u = r / distance
                if any(u @ e > 0.98 for e in bp.explored):
                    continue
                tangent = self.tangent(found[0], u)
                head = _Point(x=bp.x, tangent=u, eigenvalues=head_eigenvalues, det_sign=0.0)
                points, arclength, events = self.follow(self.point(found[0], tangent), prefix=[head])
                self.commit(points, arclength, events, origin=bp)

    # -- the whole diagram --------------------------------------------------------------
    def run(self) -> BifurcationDiagram:
        from .stationary import stationary_flux_vector

        n_lo = self.n_range[0]
        try:
            pi = stationary_flux_vector(self.C)
        except ValueError:
            pi = np.ones(self.K)
        x0 = n_lo * pi / self.K
        found = self.correct(x0, np.ones(self.K) / np.sqrt(self.K), x0, 0.0)
        if found is None:
            raise ValueError(f"no stationary state found near the homogeneous filling at N = {n_lo!r}")
        self.commit(*self.follow(self.point(found[0], pi / np.linalg.norm(pi))), origin=None)
        done = 0
        while done < len(self.branch_points) and len(self.branches) < self.options.max_branches:
            self.switch(self.branch_points[done])
            done += 1
        return BifurcationDiagram(branches=self.branches, special_points=self.points, n_range=self.n_range)


def _automorphisms(C, atol: float = 1e-9) -> list[np.ndarray]:
    """Permutations p of the compartments with C[p][:, p] == C (the symmetries of the system)."""
    K = C.shape[0]
    found: list[np.ndarray] = []
    perm: list[int] = []

    def extend():
        i = len(perm)
        if i == K:
            found.append(np.array(perm))
            return
        for c in range(K):
            if c in perm or abs(C[c, c] - C[i, i]) > atol:
                continue
            if all(abs(C[c, perm[j]] - C[i, j]) <= atol and abs(C[perm[j], c] - C[j, i]) <= atol for j in range(i)):
                perm.append(c)
                extend()
                perm.pop()

    extend()
    return found


def bifurcation_diagram(flux, C, n_range=(1.0, 16000.0), *, options: ContinuationOptions | None = None) -> BifurcationDiagram:
    """Stationary branches against N by pseudo-arclength continuation, with branch switching.

    Starts from the state with all compartments near the homogeneous filling (n ~ N pi / K,
    pi spanning the kernel of C^T; n_i = N/K for a symmetric C) at N = ``n_range[0]``,
    follows it, locates folds and branch points, and follows every branch found from
    every branch point, recursively. Branches stop where N leaves ``n_range`` or a
    filling would turn negative.

    Parameters
    ----------
    flux : FluxFunction
        F(n) [grains/period].
    C : array_like, (K, K)
        Flux matrix.
    n_range : (float, float)
        Interval of N [grains], 0 < lo < hi.
    options : ContinuationOptions, optional

    Returns
    -------
    BifurcationDiagram

    Examples
    --------
    >>> import reduced
    >>> d = reduced.bifurcation_diagram(reduced.example_paper_flux(), reduced.paper_flux_matrix(), n_range=(1, 16000))
    >>> sorted({p.kind for p in d.special_points})
    ['branch', 'fold']
    """
    flux = as_flux(flux)
    C = validate_flux_matrix(C)
    lo, hi = (float(v) for v in n_range)
    if not 0 < lo < hi:
        raise ValueError(f"n_range must satisfy 0 < lo < hi, got {n_range!r}")
    return _Continuation(flux, C, (lo, hi), options or ContinuationOptions()).run()
