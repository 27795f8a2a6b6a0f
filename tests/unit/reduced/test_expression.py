"""The flux-law parser: whitelisted, bounded in time and memory, exact where it can be."""

import time

import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import reduced
from reduced.expression import MAX_NODES, check_finite, parse_flux


@pytest.mark.parametrize(
    "text, match",
    [
        ("__import__('os')", "name '__import__' is unknown"),
        ("n.__class__", "is not a number, n"),
        ("eval(n)", "name 'eval'"),
        ("lambda: n", "is not a number, n"),
        ("x * n", "name 'x'"),
        ("n; n", "not a valid expression"),
        ("1/0", "divides by zero"),
        ("exp", "name 'exp'"),
        ("n" * 600, "at most"),
        ("9**9**9**9", "overflows"),
        ("10**400 * n", "overflows"),
        ("n**1000", "exponent larger"),
        ("log(-1) + n", "not a finite real"),
        ("exp(n, n)", "takes one argument"),
        ("'a' + n", "is not a number"),
        ("+".join(["n"] * 150), f"more than {MAX_NODES} syntax nodes"),
        # sympy simplifies n - n to 0 while building: such numbers are folded in floats too
        ("2**(n-n+1e5)", "overflows"),
        ("((n-n+2)**100)**100", "overflows"),
        ("9**(n-n+9**9)", "overflows"),
        ("n**(n-n+1000)", "exponent larger"),
        ("-" * 120 + "n", "deeper"),
    ],
)
def test_parser_refuses_naming_the_reason(text, match):
    with pytest.raises(ValueError, match=match):
        parse_flux(text)


def test_parser_keeps_the_law():
    expr, n = parse_flux("0.3*n*exp(-n/9e2) + n^2/(1+n) + pi - E")
    want = sp.Float(0.3) * n * sp.exp(-n / 900) + n**2 / (1 + n) + sp.pi.evalf() - sp.E.evalf()
    assert float((expr - want).subs(n, 123.4)) == pytest.approx(0.0, abs=1e-9)
    assert parse_flux("n*exp(-n/50)")[0] == n * sp.exp(-n / 50)  # integers stay exact


def test_sympy_flux_from_text_goes_through_the_parser():
    F = reduced.SympyFlux("n*exp(-n/50)")
    assert float(F(50.0)) == pytest.approx(50 * 2.718281828459045**-1)
    with pytest.raises(ValueError, match="overflows"):
        reduced.SympyFlux("9**9**9**9")


def test_non_finite_on_the_range_is_named():
    F = reduced.SympyFlux("exp(exp(exp(n)))")
    with pytest.raises(ValueError, match="law is not finite on n in \\[1, 16000\\]"):
        check_finite(F, (1, 16000), label="law")
    check_finite(reduced.SympyFlux("n*exp(-n/900)"), (1, 16000), label="law")


_atoms = st.sampled_from(["n", "9", "99", "0", "1e308", "0.5", "pi", "-1", "1e-300"])


def _combine(children):
    return st.one_of(
        st.tuples(children, st.sampled_from(["+", "-", "*", "/", "**", "^"]), children).map(
            lambda t: f"({t[0]}{t[1]}{t[2]})"
        ),
        st.tuples(st.sampled_from(["exp", "log", "sqrt", "sinh", "Max", "abs"]), children).map(
            lambda t: f"{t[0]}({t[1]})"
        ),
    )


@settings(max_examples=300, deadline=None)
@given(st.recursive(_atoms, _combine, max_leaves=40))
def test_adversarial_expressions_end_quickly(text):
    # whatever the text, the parser answers (an expression or a ValueError) within a bound,
    # and a law it accepts is evaluated on the paper's range within a bound too
    t0 = time.perf_counter()
    try:
        F = reduced.SympyFlux(text)
        check_finite(F, (1, 16000), label="law")
    except ValueError:
        pass
    assert time.perf_counter() - t0 < 2.0, text
