"""The symbolic engine: from a model (geometry and energy) to its equations of motion.

A model is plain data (see ``derivations/``): a frame, generalized coordinates, bodies,
potential energy and applied forces. :class:`LagrangianModel` holds it; the Euler-Lagrange
equations (7) come from :class:`sympy.physics.mechanics.LagrangesMethod`, never typed in.

Everything this module returns is written in *plain* symbols: a coordinate ``beta(t)`` becomes
``beta``, its rates ``beta_dot`` and ``beta_ddot``. That is the form the code generator, the
paper comparison and the controllers consume.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import sympy as sp
from sympy.physics import mechanics as me

__all__ = [
    "LagrangianModel",
    "plain_symbols",
    "to_plain",
    "is_affine_in",
]


def plain_symbols(name: str) -> tuple[sp.Symbol, sp.Symbol, sp.Symbol]:
    """The plain symbols of coordinate ``name``: value, rate and acceleration."""
    return (
        sp.Symbol(name, real=True),
        sp.Symbol(f"{name}_dot", real=True),
        sp.Symbol(f"{name}_ddot", real=True),
    )


def to_plain(expr: Any, q: list) -> Any:
    """Replace the time functions ``q_i(t)`` and their derivatives by plain symbols."""
    t = me.dynamicsymbols._t
    subs = {}
    for qi in q:
        name = qi.func.__name__
        s0, s1, s2 = plain_symbols(name)
        subs[qi.diff(t, 2)] = s2
        subs[qi.diff(t)] = s1
        subs[qi] = s0
    return me.msubs(expr, subs)


def is_affine_in(expr: sp.Expr, symbols: list[sp.Symbol]) -> bool:
    """True when ``expr`` is affine (degree <= 1 jointly, no products) in ``symbols``."""
    for a in symbols:
        for b in symbols:
            if sp.diff(expr, a, b) != 0:
                return False
    return True


@dataclass
class LagrangianModel:
    """A mechanical model, and what the engine derives from it.

    Parameters
    ----------
    name : str
        The model's name.
    frame : ReferenceFrame
        The inertial frame.
    q : list of dynamicsymbols
        Generalized coordinates, in the order of the state vector.
    bodies : list of RigidBody or Particle
        Their kinetic energy makes ``T``.
    potential : Expr
        Potential energy ``V``.
    forcelist : list of (Point or ReferenceFrame, Vector)
        Applied forces and torques, as for ``LagrangesMethod``.
    inputs : list of Symbol
        The inputs ``u`` (the forces must be affine in them).
    params : list of Symbol
        Physical parameters, in the order of the parameter vector.
    extra : dict
        Model-specific outputs (e.g. wheel speeds), with time functions.
    doc : str
        The model's conventions.

    Examples
    --------
    >>> from pendgen.symbolic.models import get_model
    >>> rot = get_model("rotary")
    >>> rot.mass_matrix.shape
    (2, 2)
    """

    name: str
    frame: me.ReferenceFrame
    q: list
    bodies: list
    potential: sp.Expr
    forcelist: list
    inputs: list
    params: list
    extra: dict = field(default_factory=dict)
    doc: str = ""

    @classmethod
    def from_dict(cls, data: dict) -> LagrangianModel:
        """Build from the plain data a ``derivations`` module returns."""
        return cls(**data)

    # -- names --------------------------------------------------------------------------
    @property
    def coordinate_names(self) -> list[str]:
        """The generalized coordinates' names, in the order of ``q``."""
        return [qi.func.__name__ for qi in self.q]

    @property
    def state_names(self) -> list[str]:
        """``[q..., q_dot...]``: the order of the state vector ``x``."""
        return self.coordinate_names + [f"{c}_dot" for c in self.coordinate_names]

    @property
    def input_names(self) -> list[str]:
        """The inputs' names, in the order of ``u``."""
        return [str(u) for u in self.inputs]

    @property
    def param_names(self) -> list[str]:
        """The parameters' names, in the order of ``params``."""
        return [str(p) for p in self.params]

    @cached_property
    def qs(self) -> list[sp.Symbol]:
        """Plain coordinate symbols."""
        return [plain_symbols(c)[0] for c in self.coordinate_names]

    @cached_property
    def qds(self) -> list[sp.Symbol]:
        """Plain rate symbols."""
        return [plain_symbols(c)[1] for c in self.coordinate_names]

    @cached_property
    def qdds(self) -> list[sp.Symbol]:
        """Plain acceleration symbols."""
        return [plain_symbols(c)[2] for c in self.coordinate_names]

    @property
    def states(self) -> list[sp.Symbol]:
        """Plain state symbols ``[q..., q_dot...]``."""
        return self.qs + self.qds

    # -- energy -------------------------------------------------------------------------
    @cached_property
    def kinetic_energy(self) -> sp.Expr:
        """``T``, summed over the bodies."""
        return to_plain(sp.expand(me.kinetic_energy(self.frame, *self.bodies)), self.q)

    @cached_property
    def potential_energy(self) -> sp.Expr:
        """``V``, in plain symbols."""
        return to_plain(sp.sympify(self.potential), self.q)

    @cached_property
    def energy(self) -> sp.Expr:
        """Total mechanical energy ``T + V``."""
        return self.kinetic_energy + self.potential_energy

    @cached_property
    def generalized_forces(self) -> sp.Matrix:
        """``Q_i = sum F . dv/dq_i' + T . dw/dq_i'`` from the force list (partial velocities)."""
        qd = [qi.diff() for qi in self.q]
        Q = sp.zeros(len(self.q), 1)
        for where, vec in self.forcelist:
            if isinstance(where, me.ReferenceFrame):
                vel = where.ang_vel_in(self.frame)
            else:
                vel = where.vel(self.frame)
            for i, qdi in enumerate(qd):
                Q[i] += vel.diff(qdi, self.frame).dot(vec)
        return to_plain(Q, self.q)

    # -- equations of motion ------------------------------------------------------------
    @cached_property
    def _lagranges_method(self) -> me.LagrangesMethod:
        L = me.Lagrangian(self.frame, *self.bodies)
        L -= self.potential
        lm = me.LagrangesMethod(L, self.q, forcelist=self.forcelist or None, frame=self.frame)
        lm.form_lagranges_equations()
        return lm

    @cached_property
    def mass_matrix(self) -> sp.Matrix:
        """``M(q)`` in ``M(q) q'' + h(q, q', u) = 0`` ... with ``h = bias - B u``."""
        M = to_plain(self._lagranges_method.mass_matrix, self.q)
        return M.applyfunc(lambda e: sp.trigsimp(sp.expand(e)))

    @cached_property
    def forcing(self) -> sp.Matrix:
        """``F(q, q', u)`` with ``M(q) q'' = F``."""
        F = to_plain(self._lagranges_method.forcing, self.q)
        return F.applyfunc(sp.expand)

    @cached_property
    def input_matrix(self) -> sp.Matrix:
        """``B(q, q')``: ``F = B u - bias``; checks that ``F`` is affine in ``u``."""
        for e in self.forcing:
            if not is_affine_in(e, self.inputs):
                raise ValueError(f"model {self.name}: the forcing is not affine in the inputs")
        return self.forcing.jacobian(self.inputs) if self.inputs else sp.zeros(len(self.q), 0)

    @cached_property
    def bias(self) -> sp.Matrix:
        """``h(q, q')``: Coriolis, centrifugal, gravity and input-free velocity forces."""
        u0 = {u: 0 for u in self.inputs}
        return (-self.forcing.subs(u0)).applyfunc(sp.expand)

    @cached_property
    def equations(self) -> sp.Matrix:
        """The Euler-Lagrange equations as residuals: ``M q'' + h - B u`` (= 0)."""
        qdd = sp.Matrix(self.qdds)
        return (self.mass_matrix * qdd - self.forcing).applyfunc(sp.expand)

    @cached_property
    def unactuated(self) -> list[int]:
        """Indices of coordinates whose equation carries no input."""
        B = self.input_matrix
        return [i for i in range(B.rows) if all(sp.simplify(b) == 0 for b in B.row(i))]

    def accelerations(self, simplify: bool = False) -> sp.Matrix:
        """Explicit ``q'' = M^{-1} F`` (symbolic; meant for small models).

        Uses the adjugate over the determinant, which keeps a common denominator.
        """
        M = self.mass_matrix
        det = sp.factor_terms(sp.expand(M.det(method="berkowitz")))
        adj = M.adjugate()
        qdd = (adj * self.forcing).applyfunc(sp.expand) / det
        if simplify:
            qdd = qdd.applyfunc(sp.simplify)
        return qdd

    @cached_property
    def determinant(self) -> sp.Expr:
        """``det M(q)``, the ``Delta`` of the paper for the rotary model."""
        return sp.expand(self.mass_matrix.det(method="berkowitz"))

    def restricted(self, fixed: dict[str, sp.Expr]) -> sp.Matrix:
        """Equations of the other coordinates with ``fixed`` coordinates held at constants.

        The named coordinates are set to the given constant and their rate and acceleration
        to zero; the rows of the fixed coordinates are dropped.
        """
        subs = {}
        keep = []
        for i, c in enumerate(self.coordinate_names):
            if c in fixed:
                s0, s1, s2 = plain_symbols(c)
                subs.update({s0: fixed[c], s1: 0, s2: 0})
            else:
                keep.append(i)
        eqs = self.equations.subs(subs)
        return sp.Matrix([sp.expand(eqs[i]) for i in keep])

    # -- linearization ------------------------------------------------------------------
    def linearize(self, point: dict[str, float] | None = None) -> tuple[sp.Matrix, sp.Matrix]:
        """``(A, B)`` of ``x' = A dx + B du`` at rest at ``point`` (coordinates; zero rates).

        ``point`` maps coordinate names to values; missing ones are zero, as are the inputs.
        The linearization is SymPy's own (:meth:`LagrangesMethod.linearize`); the inputs
        become functions of time for it, so that it sees them as inputs, not constants.
        """
        point = point or {}
        t = me.dynamicsymbols._t
        u_t = [sp.Function(str(u))(t) for u in self.inputs]
        to_t = dict(zip(self.inputs, u_t, strict=True))
        forces = [(where, vec.subs(to_t)) for where, vec in (self.forcelist or [])]
        L = me.Lagrangian(self.frame, *self.bodies) - self.potential
        lm = me.LagrangesMethod(L, self.q, forcelist=forces or None, frame=self.frame)
        lm.form_lagranges_equations()
        qd = [q.diff(t) for q in self.q]
        op = {q: point.get(str(s), 0) for q, s in zip(self.q, self.qs, strict=True)}
        op |= {v: 0 for v in qd} | {v.diff(t): 0 for v in qd} | dict.fromkeys(u_t, 0)
        A, B, r = lm.linearize(q_ind=self.q, qd_ind=qd, A_and_B=True, op_point=op, simplify=True)
        n_u = len(self.inputs)
        Bm = sp.zeros(2 * len(self.q), n_u)
        for j, ri in enumerate(list(r)[:n_u] if n_u else []):
            Bm[:, u_t.index(ri)] = B[:, j]
        return to_plain(A, self.q), to_plain(Bm, self.q)
