"""Flux laws given as text, parsed safely: the symbol ``n`` and elementary functions only.

The text is checked token by token (numbers, ``n``, whitelisted function names, operators)
before sympy's parser sees it, with a namespace that holds nothing else; raw input is never
given to ``eval`` or ``sympify``.
"""
from __future__ import annotations

import re

import sympy as sp
from sympy.parsing.sympy_parser import convert_xor, parse_expr, standard_transformations

#: Names allowed in a flux law besides the filling ``n``.
FUNCTIONS = {"exp": sp.exp, "log": sp.log, "sqrt": sp.sqrt, "sin": sp.sin, "cos": sp.cos,
             "tan": sp.tan, "sinh": sp.sinh, "cosh": sp.cosh, "tanh": sp.tanh,
             "atan": sp.atan, "abs": sp.Abs, "Abs": sp.Abs, "Min": sp.Min, "Max": sp.Max,
             "pi": sp.pi, "E": sp.E}
MAX_LENGTH = 500
_NUMBER = re.compile(r"(?<![A-Za-z_])\d+\.?\d*(?:[eE][+-]?\d+)?|(?<![A-Za-z_\d])\.\d+(?:[eE][+-]?\d+)?")
_NAME = re.compile(r"[A-Za-z_][A-Za-z_0-9]*")
_CHARS = re.compile(r"[0-9A-Za-z_+\-*/^()., ]*")


def parse_flux(text: str):
    """Parse a flux law F(n) [grains/period] given as text.

    Parameters
    ----------
    text : str
        An expression in ``n`` with numbers, ``+ - * / ** ^ ( )`` and the functions of
        :data:`FUNCTIONS`, e.g. ``"0.3*n*exp(-n/900)"``.

    Returns
    -------
    (sympy.Expr, sympy.Symbol)
        The expression and the symbol ``n`` (non-negative).

    Raises
    ------
    ValueError
        Naming what is not allowed.

    Examples
    --------
    >>> expr, n = parse_flux("n*exp(-n/50)")
    >>> expr
    n*exp(-n/50)
    >>> parse_flux("__import__('os')")
    Traceback (most recent call last):
    ...
    ValueError: flux="__import__('os')" is not allowed: '__' may not appear
    """
    if not isinstance(text, str) or not text.strip() or len(text) > MAX_LENGTH:
        raise ValueError(f"flux={text!r} must be a non-empty expression of at most "
                         f"{MAX_LENGTH} characters")
    if "__" in text:
        raise ValueError(f"flux={text!r} is not allowed: '__' may not appear")
    if not _CHARS.fullmatch(text):
        bad = sorted(set(re.sub(r"[0-9A-Za-z_+\-*/^()., ]", "", text)))
        raise ValueError(f"flux={text!r} is not allowed: characters {''.join(bad)!r} may not "
                         "appear (use numbers, n, + - * / ** ^ and parentheses)")
    for name in _NAME.findall(_NUMBER.sub(" ", text)):
        if name != "n" and name not in FUNCTIONS:
            raise ValueError(f"flux={text!r} is not allowed: name {name!r} is unknown; allowed "
                             f"are n and {', '.join(sorted(FUNCTIONS))}")
    n = sp.Symbol("n", nonnegative=True)
    global_dict = {"Integer": sp.Integer, "Float": sp.Float, "Rational": sp.Rational,
                   "Symbol": sp.Symbol, "Function": sp.Function, "__builtins__": {}}
    try:
        expr = parse_expr(text, local_dict={"n": n, **FUNCTIONS}, global_dict=global_dict,
                          transformations=standard_transformations + (convert_xor,))
    except Exception as exc:  # tokenizer and parser errors of a whitelisted text
        raise ValueError(f"flux={text!r} is not a valid expression in n "
                         f"({type(exc).__name__})") from None
    if not isinstance(expr, sp.Expr) or not expr.free_symbols <= {n}:
        raise ValueError(f"flux={text!r} must be an expression in the single symbol n")
    if expr.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
        raise ValueError(f"flux={text!r} is not finite")
    return expr, n
