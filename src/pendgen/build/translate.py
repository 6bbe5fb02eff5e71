"""SymPy -> CasADi: an expression-tree translator for the derived expressions.

The translator walks a SymPy expression tree and builds the same expression out of CasADi
symbols (``SX`` or ``MX``). Every node is translated once: results are memoized on the SymPy
node, so a subexpression that occurs many times in a matrix (``sin(beta)``, ``m*l``, ...)
becomes one CasADi node, and CasADi's code generator emits it once. ``sympy.cse`` can be run
first (``cse=True``) to expose sharing that SymPy's own tree does not have.

Handled nodes: ``Add``, ``Mul``, ``Pow`` (integer, negative, rational and symbolic
exponents; ``sqrt`` is ``Pow(., 1/2)``), the elementary functions in :data:`FUNCTIONS`
(``sin``, ``cos``, ``tan``, ``sec``, ``log``, ``Abs``, ``sign``, ...), ``Symbol``, and the
numbers ``Integer``, ``Rational``, ``Float`` and the constants ``pi`` and ``E``. Anything else
raises :class:`TranslationError` naming the node, never a silent approximation.

Examples
--------
>>> import casadi as ca, sympy as sp
>>> a, b = sp.symbols("a b")
>>> A, B = ca.SX.sym("a"), ca.SX.sym("b")
>>> e = translate(sp.sin(a) ** 2 + sp.sqrt(b) / 3, {a: A, b: B})
>>> float(ca.Function("f", [A, B], [e])(0.5, 4.0))  # doctest: +ELLIPSIS
0.8965...
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import casadi as ca
import sympy as sp

__all__ = ["TranslationError", "Translator", "translate", "translate_matrix", "FUNCTIONS"]


class TranslationError(ValueError):
    """A SymPy node the translator does not know, or a symbol without a CasADi value."""


def _sec(x):
    return 1 / ca.cos(x)


def _csc(x):
    return 1 / ca.sin(x)


def _cot(x):
    return ca.cos(x) / ca.sin(x)


# SymPy function class -> CasADi implementation (unary unless noted).
FUNCTIONS: dict[type, Callable[..., Any]] = {
    sp.sin: ca.sin,
    sp.cos: ca.cos,
    sp.tan: ca.tan,
    sp.sec: _sec,
    sp.csc: _csc,
    sp.cot: _cot,
    sp.asin: ca.asin,
    sp.acos: ca.acos,
    sp.atan: ca.atan,
    sp.atan2: ca.atan2,  # binary: atan2(y, x)
    sp.sinh: ca.sinh,
    sp.cosh: ca.cosh,
    sp.tanh: ca.tanh,
    sp.exp: ca.exp,
    sp.log: ca.log,
    sp.Abs: ca.fabs,
    sp.sign: ca.sign,
    sp.floor: ca.floor,
    sp.ceiling: ca.ceil,
}


def _pow(base, exponent: sp.Expr, translate_node: Callable[[sp.Expr], Any]):
    """``base ** exponent`` with the cheap and exact special cases first."""
    if exponent.is_Integer:
        n = int(exponent)
        if n == 0:
            return 1.0
        mag = abs(n)
        # Small integer powers as products: exact, and what a hand-written C would do.
        if mag == 1:
            r = base
        elif mag == 2:
            r = base * base  # CasADi turns x*x into sq(x)
        elif mag == 3:
            r = base * (base * base)
        elif mag == 4:
            sq = base * base
            r = sq * sq
        else:
            r = ca.constpow(base, float(mag))
        return 1 / r if n < 0 else r
    if exponent.is_Rational:
        p, q = int(exponent.p), int(exponent.q)
        if q == 2:
            root = ca.sqrt(base)
            r = root if abs(p) == 1 else _pow(base, sp.Integer((abs(p) - 1) // 2), translate_node)
            if abs(p) != 1:
                r = r * root
            return 1 / r if p < 0 else r
        return ca.constpow(base, float(exponent))
    if exponent.is_Number:  # a Float exponent
        return ca.constpow(base, float(exponent))
    return ca.power(base, translate_node(exponent))


class Translator:
    """Translate SymPy expressions into CasADi expressions over given symbols.

    Parameters
    ----------
    symbols : mapping
        SymPy ``Symbol`` -> CasADi expression (usually an element of an ``SX.sym`` vector).
        Symbols are matched by identity, so ``Symbol("x", real=True)`` and ``Symbol("x")``
        are different symbols, as in SymPy.

    Notes
    -----
    One :class:`Translator` keeps its memo across calls, so translating the rows of a matrix
    one by one (or several matrices that share terms) shares the common nodes.
    """

    def __init__(self, symbols: Mapping[sp.Symbol, Any]):
        self.symbols = dict(symbols)
        self._memo: dict[sp.Basic, Any] = {}

    def __call__(self, expr: Any) -> Any:
        """Translate one scalar expression (or a Python number)."""
        return self.node(sp.sympify(expr))

    def node(self, e: sp.Basic) -> Any:
        """Translate node ``e``, memoized on the node."""
        try:
            return self._memo[e]
        except KeyError:
            pass
        out = self._translate(e)
        self._memo[e] = out
        return out

    def _translate(self, e: sp.Basic) -> Any:
        if e.is_Symbol:
            try:
                return self.symbols[e]
            except KeyError:
                known = ", ".join(sorted(str(s) for s in self.symbols))
                raise TranslationError(
                    f"symbol {e} has no CasADi value (known symbols: {known})"
                ) from None
        if e in (sp.zoo, sp.oo, -sp.oo, sp.nan):
            raise TranslationError(f"non-finite number {e} in the expression")
        if e.is_Number:
            if e.is_Integer or e.is_Rational or e.is_Float:
                if not e.is_finite:
                    raise TranslationError(f"non-finite number {e} in the expression")
                return float(e)
            raise TranslationError(f"unsupported number {e!r} ({type(e).__name__})")
        if isinstance(e, sp.NumberSymbol):  # pi, E, ...
            return float(e)
        if e.is_Add:
            terms = [self.node(a) for a in e.args]
            acc = terms[0]
            for t in terms[1:]:
                acc = acc + t
            return acc
        if e.is_Mul:
            return self._mul(e)
        if e.is_Pow:
            base, exponent = e.args
            return _pow(self.node(base), exponent, self.node)
        if isinstance(e, sp.Function):
            impl = FUNCTIONS.get(type(e))
            if impl is None:
                raise TranslationError(
                    f"unsupported SymPy function {type(e).__name__} in {e}; supported: "
                    + ", ".join(sorted(f.__name__ for f in FUNCTIONS))
                )
            return impl(*[self.node(a) for a in e.args])
        raise TranslationError(f"unsupported SymPy node {type(e).__name__}: {e}")

    def _mul(self, e: sp.Mul) -> Any:
        # Collect the factors with negative integer exponents into one division: a*b/(c*d)
        # costs one division instead of two, and is what SymPy's printers emit as well.
        num, den = [], []
        for f in e.args:
            if f.is_Pow and f.exp.is_Integer and f.exp < 0:
                den.append(_pow(self.node(f.base), -f.exp, self.node))
            else:
                num.append(self.node(f))
        acc = num[0] if num else 1.0
        for f in num[1:]:
            acc = acc * f
        if den:
            d = den[0]
            for f in den[1:]:
                d = d * f
            acc = acc / d
        return acc


def translate(expr: Any, symbols: Mapping[sp.Symbol, Any]) -> Any:
    """Translate one SymPy expression; see :class:`Translator`.

    Parameters
    ----------
    expr : sympy.Expr or number
    symbols : mapping
        SymPy symbol -> CasADi expression.

    Returns
    -------
    casadi.SX or casadi.MX or float

    Raises
    ------
    TranslationError
        An unsupported node, or a free symbol missing from ``symbols``.
    """
    return Translator(symbols)(expr)


def translate_matrix(
    mat: sp.MatrixBase | list,
    symbols: Mapping[sp.Symbol, Any] | Translator,
    kind: type = ca.SX,
    cse: bool = False,
) -> Any:
    """Translate a SymPy matrix (or list = column) into a dense CasADi matrix.

    Parameters
    ----------
    mat : sympy.Matrix or list of expressions
        A list is a column vector.
    symbols : mapping or Translator
        SymPy symbol -> CasADi expression, or a :class:`Translator` to share its memo.
    kind : casadi.SX or casadi.MX
        The CasADi matrix type of the result.
    cse : bool
        Run :func:`sympy.cse` first. Sharing within the SymPy tree is exploited either way
        (memo); CSE also finds repeated products that are not single SymPy nodes.

    Returns
    -------
    casadi.SX or casadi.MX
        Of the shape of ``mat``; structural zeros are kept as (dense) zeros so that every
        output entry has a fixed position.
    """
    m = sp.Matrix(mat) if not isinstance(mat, sp.MatrixBase) else mat
    tr = symbols if isinstance(symbols, Translator) else Translator(symbols)
    entries = list(m)  # row-major
    if cse:
        # Deterministic CSE symbols, so regeneration is reproducible.
        gen = (sp.Symbol(f"_cse{i}") for i in range(10**9))
        replacements, reduced = sp.cse(entries, symbols=gen, order="canonical")
        for sym, sub in replacements:
            tr.symbols[sym] = tr(sub)
        entries = reduced
    out = kind.zeros(m.rows, m.cols)
    for k, e in enumerate(entries):
        i, j = divmod(k, m.cols)
        out[i, j] = tr(e)
    return ca.densify(out)
