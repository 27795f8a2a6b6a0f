"""Symbolic analysis with sympy (for a REPL): sum functions, stationarity, Jacobian, eigenvalues.

Everything returns sympy objects. The inverse branches F_l^{-1} of Eq. (15) are sympy
``Function`` objects applied to the symbol ``phi``; F' is the ``Function`` ``dF``.

Examples
--------
>>> from reduced import symbolic
>>> S = symbolic.sum_functions(n_compartments=4)
>>> S[(1, 2)]
Finv_1(phi) + 2*Finv_2(phi) + Finv_3(phi)
>>> symbolic.homogeneous_eigenvalues(side=symbolic.sp.Rational(46, 100), diagonal=symbolic.sp.Rational(8, 100))
[0, -46*dF(n)/25, -27*dF(n)/25, -27*dF(n)/25]
"""

from __future__ import annotations

import sympy as sp

__all__ = [
    "characteristic_polynomial",
    "flux_matrix",
    "homogeneous_eigenvalues",
    "inverse_functions",
    "jacobian",
    "phi",
    "stationarity_conditions",
    "species_jacobian",
    "sum_functions",
]

#: The common flux of Eq. (14).
phi = sp.Symbol("phi", positive=True)
_dF = sp.Function("dF")


def inverse_functions(n_pieces: int = 3) -> list:
    """The inverse branches F_1^{-1}, ..., F_P^{-1} as sympy Functions (``Finv_l``)."""
    return [sp.Function(f"Finv_{k}") for k in range(1, n_pieces + 1)]


def sum_functions(n_compartments: int = 4, n_pieces: int = 3) -> dict:
    """The sum functions of Eq. (15), generalised to K compartments and P monotone pieces.

    S_(m_1, ..., m_{P-1})(phi) = sum_l m_l F_l^{-1}(phi), m_P = K - sum of the others.

    Parameters
    ----------
    n_compartments : int
        K >= 1.
    n_pieces : int
        P >= 1 (3 in the paper).

    Returns
    -------
    dict
        (m_1, ..., m_{P-1}) -> sympy expression; for P = 3 the keys are the paper's (i, j),
        i + j <= K.
    """
    if n_compartments < 1 or n_pieces < 1:
        raise ValueError(f"n_compartments and n_pieces must be >= 1, got {n_compartments!r}, {n_pieces!r}")
    inverses = [f(phi) for f in inverse_functions(n_pieces)]
    out = {}

    def counts(prefix, left, slots):
        if slots == 1:
            yield (*prefix, left)
            return
        for m in range(left + 1):
            yield from counts((*prefix, m), left - m, slots - 1)

    for c in counts((), n_compartments, n_pieces):
        out[c[:-1]] = sum((m * inv for m, inv in zip(c, inverses)), sp.Integer(0))
    return out


def flux_matrix(
    shape=(2, 2), side=sp.Symbol("c_s", positive=True), diagonal=sp.Symbol("c_d", positive=True)
) -> sp.Matrix:
    """Symbolic flux matrix of a lattice (same geometry and normalisation as ``lattice_flux_matrix``).

    Default: the 2 x 2 cell with symbols c_s, c_d, normalised so each row sums to 0
    (c_s -> c_s / (2 c_s + c_d)). Pass numbers for numbers.
    """
    n_rows, n_columns = shape
    K = n_rows * n_columns
    M = sp.zeros(K, K)
    for a in range(K):
        ya, xa = divmod(a, n_columns)
        for b in range(K):
            yb, xb = divmod(b, n_columns)
            dx, dy = abs(xa - xb), abs(ya - yb)
            M[a, b] = side if dx + dy == 1 else diagonal if dx == dy == 1 else 0
        total = sum(M.row(a))
        M[a, :] = M.row(a) / total
        M[a, a] = -1
    return M.applyfunc(sp.simplify)


def _filling_symbols(K):
    return sp.symbols(f"n1:{K + 1}", nonnegative=True)


def stationarity_conditions(C: sp.Matrix, flux=None) -> list:
    """The conditions of Eqs. (13)-(14): C^T F(n) = 0 and sum n_i = N, as sympy equations.

    Parameters
    ----------
    C : sympy.Matrix (K, K)
    flux : sympy Function, optional
        F; default the undefined ``Function("F")``.
    """
    F = flux or sp.Function("F")
    K = C.shape[0]
    n = _filling_symbols(K)
    N = sp.Symbol("N", positive=True)
    flux_vector = sp.Matrix([F(x) for x in n])
    return [sp.Eq(e, 0) for e in C.T * flux_vector] + [sp.Eq(sum(n), N)]


def jacobian(C: sp.Matrix, slopes=None) -> sp.Matrix:
    """J = C^T diag(F'(n_1), ..., F'(n_K)) (Eq. 16 with the index order of Eq. 11).

    Parameters
    ----------
    C : sympy.Matrix (K, K)
    slopes : sequence, optional
        F'(n_i); default the undefined ``dF(n_i)``.
    """
    K = C.shape[0]
    slopes = list(slopes) if slopes is not None else [_dF(x) for x in _filling_symbols(K)]
    return C.T * sp.diag(*slopes)


def species_jacobian(C: sp.Matrix, n_species: int = 2, *, derivatives=None,
                     restricted: bool = True) -> sp.Matrix:
    """The Jacobian of the model of several species (:mod:`reduced.species`): entries
    C_jk dF_s/dn_r(n_j) at row k S + s, column j S + r.

    Parameters
    ----------
    C : sympy.Matrix (K, K)
    n_species : int
        S.
    derivatives : sympy.Matrix (S, S), optional
        dF_s/dn_r, the same in every compartment (a state whose compartments hold the same
        fillings, e.g. the symmetric one); default: each species' flux ``F_s`` an undefined
        Function of the fillings ``n{j}_{r}`` of compartment j, differentiated there.
    restricted : bool
        On the subspace that keeps every species' total (coordinates n{k}_{s} - n{K}_{s},
        k < K), where the eigenvalues decide stability (default); else the full K S matrix.

    Examples
    --------
    Two compartments exchanging both species at the symmetric state: the trace and the
    determinant of the characteristic polynomial give the Hopf condition (trace 0,
    determinant > 0: F_aa + F_bb = 0 with F_aa F_bb > F_ab F_ba):

    >>> import sympy as sp
    >>> from reduced import symbolic
    >>> D = sp.Matrix(2, 2, sp.symbols("F_aa F_ab F_ba F_bb"))
    >>> J = symbolic.species_jacobian(sp.Matrix([[-1, 1], [1, -1]]), derivatives=D)
    >>> sp.expand(symbolic.characteristic_polynomial(J))
    4*F_aa*F_bb + 2*F_aa*lambda - 4*F_ab*F_ba + 2*F_bb*lambda + lambda**2
    """
    K, S = C.shape[0], n_species
    n = [[sp.Symbol(f"n{j + 1}_{r + 1}", nonnegative=True) for r in range(S)] for j in range(K)]
    F = [sp.Function(f"F_{s + 1}") for s in range(S)]
    J = sp.zeros(K * S, K * S)
    for k in range(K):
        for j in range(K):
            if C[j, k] == 0:
                continue
            for s in range(S):
                for r in range(S):
                    slope = (sp.diff(F[s](*n[j]), n[j][r]) if derivatives is None
                             else derivatives[s, r])
                    J[k * S + s, j * S + r] = C[j, k] * slope
    if not restricted:
        return J
    # coordinates x_{k,s} = n_{k,s} - n_{K,s} of the conserving subspace: n_{K,s} = N_s - sum x
    E = sp.zeros(K * S, (K - 1) * S)
    for k in range(K - 1):
        for s in range(S):
            E[k * S + s, k * S + s] = 1
            E[(K - 1) * S + s, k * S + s] = -1
    P = sp.zeros((K - 1) * S, K * S)
    for k in range(K - 1):
        for s in range(S):
            P[k * S + s, k * S + s] = 1
    return P * J * E


def characteristic_polynomial(J: sp.Matrix, variable=sp.Symbol("lambda")) -> sp.Expr:
    """det(lambda I - J) as a factored sympy expression."""
    return sp.factor(J.charpoly(variable).as_expr())


def homogeneous_eigenvalues(
    shape=(2, 2), side=sp.Symbol("c_s", positive=True), diagonal=sp.Symbol("c_d", positive=True)
) -> list:
    """Closed-form eigenvalues of J at the homogeneous state n_i = N/K.

    There J = F'(N/K) C^T, so its eigenvalues are F'(N/K) times those of C (the zero of
    grain conservation included). For the 2 x 2 cell with weights c_s (sides) and c_d
    (diagonal) they are 0, -4 c_s/(2 c_s + c_d) F' (mode (1, -1, -1, 1)) and, twice,
    -2 (c_s + c_d)/(2 c_s + c_d) F' (modes (1, 1, -1, -1), (1, -1, 1, -1)): with Eq. (10)
    0, -1.84 F', -1.08 F', -1.08 F'. All three non-zero ones change sign together where
    F'(N/K) does: a branch point of multiplicity 3 of the uniform state.

    Returns
    -------
    list of sympy expressions in ``dF(n)`` (n = N/K), with multiplicities repeated,
    sorted with the zero mode first.
    """
    C = flux_matrix(shape, side, diagonal)
    columns = [sp.simplify(sum(C.col(j))) for j in range(C.shape[1])]
    if any(c != 0 for c in columns):
        raise ValueError(
            f"the homogeneous state n_i = N/K is not stationary for shape={shape!r}: C^T 1 = {columns} != 0 "
            "(compartments with different numbers of neighbours); use stationarity_conditions and jacobian instead"
        )
    slope = _dF(sp.Symbol("n", positive=True))
    eig = []
    for value, multiplicity in C.eigenvals().items():
        eig += [sp.simplify(value * slope)] * multiplicity
    return sorted(eig, key=lambda e: (e != 0, sp.default_sort_key(e)))
