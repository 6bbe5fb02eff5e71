"""``pendgen show MODEL``: the derived equations of one model, as text or LaTeX."""

from __future__ import annotations

import argparse

import sympy as sp

from pendgen.core.errors import InputError
from pendgen.symbolic.models import get_model
from pendgen.symbolic.regular_form import regular_form

__all__ = ["SHOWABLE", "render", "configure", "run"]

SHOWABLE = ("omni", "rotary", "spherical", "cartpole", "rotary-plant", "spherical-plant")


def _omni_world_frame(model) -> tuple[sp.Matrix, sp.Matrix]:
    """``A_w`` and ``B_w(phi)`` of (6): ``P'' = A_w P' + B_w u`` from the derived dynamics."""
    qdd = model.mass_matrix.inv() * model.forcing
    A = qdd.jacobian(model.qds).applyfunc(sp.simplify)
    B = qdd.jacobian(model.inputs).applyfunc(sp.simplify)
    return A, B


def render(name: str, fmt: str = "text") -> str:
    """The derived equations of model ``name`` as a ``"text"`` or ``"latex"`` document."""
    if name not in SHOWABLE:
        raise InputError(f"unknown model {name!r}; known models: {', '.join(SHOWABLE)}")
    if fmt not in ("text", "latex"):
        raise InputError(f"unknown format {fmt!r}; expected text or latex")
    m = get_model(name)
    out: list[str] = []

    def eq(label: str, lhs, rhs=0):
        if fmt == "latex":
            out.append(
                f"% {label}\n\\begin{{equation}}\n{sp.latex(lhs)} = {sp.latex(rhs)}"
                "\n\\end{equation}"
            )
        else:
            out.append(f"{label}:\n    {sp.sstr(lhs)} = {sp.sstr(rhs)}")

    head = f"Model {name}: q = {m.coordinate_names}, u = {m.input_names}"
    out.append(f"% {head}" if fmt == "latex" else head)
    for i, c in enumerate(m.coordinate_names):
        eq(f"Euler-Lagrange equation of {c}", sp.collect(m.equations[i], m.qdds))
    eq("mass matrix M(q)", sp.Symbol("M"), m.mass_matrix)
    eq("input matrix B (M q'' + h = B u)", sp.Symbol("B"), m.input_matrix)
    eq("total energy T + V", sp.Symbol("E"), m.energy)
    if name == "omni":
        A, B = _omni_world_frame(m)
        eq("world-frame model (6): A_w", sp.Symbol("A_w"), A)
        eq("world-frame model (6): B_w(phi)", sp.Symbol("B_w"), B)
    if name in ("rotary", "cartpole"):
        rf = regular_form(m)
        eq(f"regular form: varphi({rf.unactuated})", sp.Symbol("varphi"), rf.varphi)
        eq("regular form: z", sp.Symbol("z"), rf.z)
        eq("regular form: z''", sp.Symbol("z_ddot"), rf.z_ddot)
        if rf.H is not None:
            eq(f"regular form: H (z'' = H tan {rf.unactuated})", sp.Symbol("H"), rf.H)
    return "\n\n".join(out) + "\n"


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", help=f"one of: {', '.join(SHOWABLE)}")
    p.add_argument("--format", choices=("text", "latex"), default="text")


def run(args: argparse.Namespace) -> int:
    print(render(args.model, args.format), end="")
    return 0
