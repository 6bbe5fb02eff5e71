"""Derived quantities of any model by a generic name, and the symbols a paper maps to.

A paper's entries, the built-in paper's and a user's alike, are compared with a model through
names that every derived model of the kind has, in the model's own coordinate, state and input
names (``<model>`` is a model's name: a project's system ``furuta`` has the models ``furuta``
and ``furuta-plant``; the paper's are ``rotary``, ``cartpole``, ``omni`` ...):

=================================================  ==========================================
name                                               the derived quantity
=================================================  ==========================================
``<model>.eom.<q>``                                the Euler-Lagrange residual of coordinate
                                                   ``q`` (``M q'' + h - B u``, = 0)
``<model>.acceleration[.<q>]``                     ``q''`` solved (``M^{-1} F``)
``<model>.mass_matrix[.<q>.<q>]``                  ``M(q)`` or one entry
``<model>.bias[.<q>]``                             ``h(q, q')``: Coriolis, centrifugal, gravity
``<model>.input_matrix[.<q>.<u>]``                 ``B(q, q')`` or one entry
``<model>.generalized_forces``                     ``Q = B u`` (the inputs' virtual work)
``<model>.inverse_dynamics[.<u>]``                 ``B^{-1} (M q'' + h)``: the inputs that give
                                                   the accelerations ``q''`` (square ``B``)
``<model>.determinant``                            ``det M``
``<model>.kinetic_energy``, ``.potential_energy``  ``T``, ``V``
``<model>.linearization.A[.<x>.<x>]``              ``A`` of ``x' = A x + B u`` at the upright
                                                   (every coordinate 0, at rest), or an entry
``<model>.linearization.B[.<x>.<u>]``              its ``B``, or an entry
``<model>.extra.<name>``                           a quantity the derivation returns besides
                                                   (``extra``), in plain symbols
``<model>.world_frame.A[.<q>.<q>]``                ``A = d q''/d q'`` of ``q'' = A q' + B(q) u``
                                                   (models declared ``world_frame = true``)
``<model>.world_frame.B[.<q>.<u>]``                ``B(q) = d q''/d u``
``<model>.regular_form.<part>``                    the regular form ``z'' = H tan(q_u)``,
                                                   ``q_u'' = v_s`` (models declared
                                                   ``regular_form = true``): ``varphi``,
                                                   ``H``, ``v_s``, ``z_dot``
``<model>.sliding.<part>``                         the sliding design on it: ``s_dot``
                                                   (drift + gain times the input),
                                                   ``control`` (the input for
                                                   ``s_dot = v``), ``G0``, ``G1``,
                                                   ``re_G1_numerator``, ``re_G1_denominator``
``<model>.claim.<check>``                          a claim checked on that sliding design:
                                                   ``routh-hurwitz``, ``re-G1-positive``,
                                                   ``gain-choice``, ``strictly-positive-real``
``claim.super-twisting``                           the Moreno-Osorio conditions (no model)
=================================================  ==========================================

:func:`model_symbols` is what a project's symbol map may point to: every model's
coordinates, rates, accelerations, inputs and parameters, with the assumptions of its
derivation (a positive mass, a real angle).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence

import sympy as sp

from pendgen.core.project import per_project
from pendgen.core.registry import get_model_entry
from pendgen.symbolic.mechanics import LagrangianModel, to_plain
from pendgen.symbolic.models import get_model
from pendgen.symbolic.sliding import sliding_of
from pendgen.symbolic.world_frame import world_frame

__all__ = [
    "DerivedNames",
    "counterpart",
    "names_of",
    "model_symbols",
    "inverse",
    "KINDS",
    "CLAIMS",
    "MODEL_FREE",
]

#: The claims checked on a model's sliding design (``<model>.claim.<check>``).
CLAIMS = ("routh-hurwitz", "re-G1-positive", "gain-choice", "strictly-positive-real")
#: Names of no model.
MODEL_FREE = ("claim.super-twisting",)

_RF_PARTS = ("varphi", "H", "v_s", "z_dot")
_SLIDING_PARTS = ("s_dot", "control", "G0", "G1", "re_G1_numerator", "re_G1_denominator")

#: The generic kinds, and the indices each takes (``q``: a coordinate, ``x``: a state,
#: ``u``: an input, ``extra``: a name of the derivation's ``extra``).
KINDS: dict[str, tuple[tuple[str, ...], ...]] = {
    "eom": (("q",),),
    "acceleration": ((), ("q",)),
    "mass_matrix": ((), ("q", "q")),
    "bias": ((), ("q",)),
    "input_matrix": ((), ("q", "u")),
    "generalized_forces": ((),),
    "inverse_dynamics": ((), ("u",)),
    "determinant": ((),),
    "kinetic_energy": ((),),
    "potential_energy": ((),),
    "linearization.A": ((), ("x", "x")),
    "linearization.B": ((), ("x", "u")),
    "extra": (("extra",),),
    "world_frame.A": ((), ("q", "q")),
    "world_frame.B": ((), ("q", "u")),
    **{f"regular_form.{p}": ((),) for p in _RF_PARTS},
    **{f"sliding.{p}": ((),) for p in _SLIDING_PARTS},
    **{f"claim.{c}": ((),) for c in CLAIMS},
}
#: The kinds of two words (``linearization.A`` ...).
_PREFIXES = ("linearization", "world_frame", "regular_form", "sliding", "claim")


def _split(name: str) -> tuple[str, str, list[str]] | None:
    parts = name.split(".")
    if len(parts) < 2:
        return None
    model, rest = parts[0], parts[1:]
    two = rest[0] in _PREFIXES and len(rest) >= 2
    kind = ".".join(rest[:2]) if two else rest[0]
    idx = rest[2:] if two else rest[1:]
    return (model, kind, idx) if kind in KINDS else None


def _declared(model: str, kind: str) -> bool:
    """Whether the model has ``kind``.

    A world frame and a regular form as its declaration says; inverse dynamics with as many
    inputs as coordinates.
    """
    if kind == "inverse_dynamics":
        B = get_model(model).input_matrix
        return bool(B.rows == B.cols)
    if kind.startswith("world_frame."):
        return get_model_entry(model).world_frame
    if kind.split(".")[0] in ("regular_form", "sliding", "claim"):
        return get_model_entry(model).regular_form
    return True


def _axes(m: LagrangianModel) -> dict[str, list[str]]:
    return {"q": m.coordinate_names, "x": m.state_names, "u": m.input_names, "extra": list(m.extra)}


def _indices(m: LagrangianModel, kind: str, idx: list[str]) -> tuple[int, ...] | None:
    """The positions of ``idx`` in the model's axes for ``kind``; None when they do not fit."""
    axes = _axes(m)
    for shape in KINDS[kind]:
        if len(shape) == len(idx) and all(i in axes[a] for a, i in zip(shape, idx, strict=True)):
            return tuple(axes[a].index(i) for a, i in zip(shape, idx, strict=True))
    return None


@per_project
def _linearization(model: str) -> tuple[sp.Matrix, sp.Matrix]:
    A, B = get_model(model).linearize()
    return A.applyfunc(sp.cancel), B.applyfunc(sp.cancel)


@per_project
def _acceleration(model: str) -> sp.Matrix:
    return get_model(model).accelerations()


def inverse(A: sp.Matrix) -> sp.Matrix:
    """Inverse through the adjugate, the determinant trig-simplified (it is often constant)."""
    det = sp.trigsimp(sp.expand(A.det(method="berkowitz")))
    return (A.adjugate() / det).applyfunc(lambda e: sp.trigsimp(sp.expand(e)))


@per_project
def _inverse_dynamics(model: str) -> sp.Matrix:
    """``B^{-1} (M q'' + h)`` in plain symbols, each entry trig-simplified."""
    m = get_model(model)
    if m.input_matrix.rows != m.input_matrix.cols:
        raise KeyError(f"{model}: its input matrix is not square (no inverse dynamics)")
    u = inverse(m.input_matrix) * (m.mass_matrix * sp.Matrix(m.qdds) + m.bias)
    return u.applyfunc(lambda e: sp.trigsimp(sp.expand(e)))


def _whole(model: str, kind: str, idx: list[str]):
    m = get_model(model)
    if kind == "eom":
        return m.equations
    if kind == "acceleration":
        return _acceleration(model)
    if kind == "inverse_dynamics":
        return _inverse_dynamics(model)
    if kind == "extra":
        return sp.Matrix([to_plain(e, m.q) for e in m.extra[idx[0]]])
    if kind.startswith("linearization."):
        A, B = _linearization(model)
        return A if kind.endswith("A") else B
    if kind.startswith("world_frame."):
        wf = world_frame(model)
        return wf.A if kind.endswith("A") else wf.B
    if kind.startswith("regular_form."):
        return getattr(sliding_of(model).rf, kind.split(".")[1])
    if kind.startswith("sliding."):
        sd, part = sliding_of(model), kind.split(".")[1]
        if part == "s_dot":
            return sd.s_dot_drift + sd.s_dot_gain * sd.rf.input
        val = getattr(sd, part)
        return val.as_expr() if isinstance(val, sp.Poly) else val
    return getattr(m, kind)


def counterpart(name: str):
    """The derived quantity of the generic ``name`` (module docstring), of the active project.

    Raises
    ------
    KeyError
        When ``name`` is not a generic name of a model (its model, kind or indices), or the
        model's declaration does not give it the kind (a world frame, a regular form).
    """
    from pendgen.symbolic.models import model_names

    split = _split(name)
    if split is None or split[0] not in model_names() or not _declared(split[0], split[1]):
        raise KeyError(f"no derived quantity {name!r}")
    model, kind, idx = split
    m = get_model(model)
    pos = _indices(m, kind, idx)
    if pos is None:
        raise KeyError(f"no derived quantity {name!r}")
    if kind.startswith("claim."):
        raise KeyError(f"{name!r} is a claim, not a quantity")
    val = _whole(model, kind, idx)
    if kind == "extra":
        return val
    if isinstance(val, sp.MatrixBase) and pos:
        return val[pos[0]] if len(pos) == 1 else val[pos[0], pos[1]]
    return val


def _kinds_of(model: str) -> list[tuple[str, tuple[tuple[str, ...], ...]]]:
    """The kinds ``model`` has: all but those its declaration does not give it."""
    return [(k, shapes) for k, shapes in KINDS.items() if _declared(model, k)]


def names_of(model: str) -> list[str]:
    """Every generic name of ``model`` (of the active project), entries of matrices included."""
    m = get_model(model)
    axes = _axes(m)
    out = []
    for kind, shapes in _kinds_of(model):
        for shape in shapes:
            combos: list[list[str]] = [[]]
            for a in shape:
                combos = [c + [i] for c in combos for i in axes[a]]
            out += [".".join([model, kind, *c]) for c in combos]
    return out


def _names_text(model: str) -> str:
    """The generic names of ``model`` in a few words: its names, its entries as forms."""
    m = get_model(model)
    axes = _axes(m)
    whole, entries = [], []
    for kind, shapes in _kinds_of(model):
        for shape in shapes:
            if len(shape) <= 1:
                combos = [[i] for i in axes[shape[0]]] if shape else [[]]
                whole += [".".join([model, kind, *c]) for c in combos]
            else:
                entries.append(".".join([model, kind, *(f"<{a}>" for a in shape)]))
    where = "; ".join(f"{a}: {', '.join(axes[a]) or 'none'}" for a in ("q", "x", "u"))
    return f"{', '.join(whole)}, and the entries {', '.join(entries)} ({where})"


class DerivedNames:
    """The derived quantities a printed file may name: listed ones and generic ones.

    Parameters
    ----------
    models : sequence of str
        The models whose generic names are accepted (of the active project).
    named : iterable of str
        Names accepted besides (default :data:`MODEL_FREE`).
    concrete : bool
        Whether :meth:`text` lists the generic names of each model (a project's few; the
        entries of its matrices as forms) or only the forms (the package's many models).
    """

    def __init__(
        self, models: Sequence[str], named: Iterable[str] = MODEL_FREE, *, concrete: bool = False
    ) -> None:
        self.models, self.named, self.concrete = list(models), list(named), concrete

    def __contains__(self, name: object) -> bool:
        """Whether ``name`` is listed or a generic name of one of the models."""
        if name in self.named:
            return True
        split = _split(str(name))
        if split is None or split[0] not in self.models or not _declared(split[0], split[1]):
            return False
        return _indices(get_model(split[0]), split[1], split[2]) is not None

    def __iter__(self) -> Iterator[str]:
        """The listed names (the generic ones are too many to list for every model)."""
        return iter(self.named)

    def text(self, name: str | None = None) -> str:
        """The accepted names, for a message (one line).

        For a ``name`` of a known model, that model's own names (the misspelt part is then
        one of them).
        """
        parts = list(self.named)
        model = name.split(".")[0] if name else None
        if model in self.models and not self.concrete:
            return ", ".join([*parts, _names_text(model)])
        if self.concrete:
            parts += [_names_text(m) for m in self.models]
        else:
            forms = ", ".join(f"<model>.{k}" for k in KINDS)
            parts.append(f"or a generic name ({forms}; models: {', '.join(self.models)})")
        return ", ".join(parts)


def model_symbols(models: Iterable[str]) -> dict[str, sp.Symbol]:
    """Every symbol of the ``models`` by name, with the assumptions of their derivations.

    Coordinates, their rates and accelerations (real), inputs and parameters as the
    derivation declares them. A name two models give different assumptions is the first's.
    """
    out: dict[str, sp.Symbol] = {}
    for name in models:
        m = get_model(name)
        for s in [*m.qs, *m.qds, *m.qdds, *m.inputs, *m.params]:
            out.setdefault(s.name, s)
    return out
