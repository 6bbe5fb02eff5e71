"""The paper's printed equations, transcribed as printed -- errors included.

Each :class:`PrintedEquation` is one numbered equation (or one row of one) of the paper's
Sections 2 and 3, typed from the paper by hand into SymPy with pendgen's symbols. Nothing in
this module is computed from the engine: the derived counterparts live in
:mod:`pendgen.paper.verify`, which compares the two.

Where the extracted text is ambiguous (a lost dot, a matrix that must be read as row sums)
the *literal* reading is transcribed and the entry's ``note`` says so.

Symbols
-------
The paper's symbols map to pendgen's as follows (see :data:`SYMBOL_MAP` for the reason of
each): ``I_{p_xx}, I_{Pxx} -> Ipxx`` (likewise ``yy``, ``zz``), ``R_c -> Rc``, ``L_c -> Lc``,
``R_w -> Rw``, ``K_t -> Kt``, ``R_a -> Ra``, ``M_t -> Mt``; the yaw inertia of the robot
*with what it carries* (``I_y`` in (1), ``I_czz`` in (6), ``I_Czz`` in (21)-(23)) ->
``ICzz``; the robot's *own* yaw inertia in the rotary model (``I_czz`` in (12), ``I_Czz`` in
(24), (25), Delta, (31), (41)) -> ``Iczz``; the disturbances ``d_phi1 -> d_phi1``,
``d_x1 -> d_x1``; the gains ``k_x, a_x, b_x`` of Section 3.2 -> ``k, a, b``; ``lambda -> lam``.

A symbol that stands for another printed quantity (``Delta``, ``H``, ``v_s``, ``a1`` ...) is
kept as a symbol, a *reference*, and :attr:`PrintedEquation.refs` names the entry that
defines it; the comparison decides what to put there.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

__all__ = [
    "PrintedEquation",
    "EQUATIONS",
    "SYMBOLS",
    "SYMBOL_MAP",
    "LATEX_NAMES",
    "get",
    "ids",
]

# -- symbols --------------------------------------------------------------------------------
_PARAMS = "g M m l Rc Lc Rw Ipxx Ipyy Ipzz Iczz Kt Ra n Mt ICzz".split()
_COORDS = ["x", "y", "phi", "beta", "alpha"]
_REAL = (
    [c + suffix for c in _COORDS for suffix in ("", "_dot", "_ddot")]
    + "tau Fx Fy u1 u2 u3 f1 f2 f3 omega1 omega2 omega3 d_phi1 d_x1 v omega".split()
    + "Delta H v_s z_phi_dot z_x_dot a1 a2 b1 b2".split()
)

#: Every symbol the transcription uses, by name, with the assumptions the engine uses.
SYMBOLS: dict[str, sp.Symbol] = {}
SYMBOLS.update({p: sp.Symbol(p, positive=True) for p in _PARAMS})
SYMBOLS.update({r: sp.Symbol(r, real=True) for r in _REAL})
# the sliding design's gains and loop-transformation slopes (as pendgen.symbolic.sliding
# declares them)
SYMBOLS.update({s: sp.Symbol(s, positive=True) for s in ("k", "a", "b", "K2", "g1")})
SYMBOLS["s"] = sp.Symbol("s")  # Laplace variable
# Claims are about the signs of gains, so there the gains are merely real.
CLAIM_SYMBOLS: dict[str, sp.Symbol] = {
    s: sp.Symbol(s, real=True) for s in ("k", "a", "b", "lam", "W")
}
CLAIM_SYMBOLS.update({s: sp.Symbol(s, positive=True) for s in ("K2", "g1", "delta")})

_S = SYMBOLS
g, M, m, l, Rc, Lc, Rw = (_S[n] for n in "g M m l Rc Lc Rw".split())
Ipxx, Ipyy, Ipzz, Iczz, ICzz = (_S[n] for n in "Ipxx Ipyy Ipzz Iczz ICzz".split())
Kt, Ra, n, Mt = (_S[n] for n in "Kt Ra n Mt".split())
x, y, phi, beta, alpha = (_S[n] for n in _COORDS)
x_dot, y_dot, phi_dot, beta_dot, alpha_dot = (_S[c + "_dot"] for c in _COORDS)
x_ddot, y_ddot, phi_ddot, beta_ddot, alpha_ddot = (_S[c + "_ddot"] for c in _COORDS)
tau, Fx, Fy = _S["tau"], _S["Fx"], _S["Fy"]
u1, u2, u3, f1, f2, f3 = (_S[n] for n in "u1 u2 u3 f1 f2 f3".split())
omega1, omega2, omega3 = _S["omega1"], _S["omega2"], _S["omega3"]
d_phi1, d_x1, v = _S["d_phi1"], _S["d_x1"], _S["v"]
Delta, H, v_s, z_phi_dot, z_x_dot = (_S[n] for n in "Delta H v_s z_phi_dot z_x_dot".split())
a1, a2, b1, b2 = (_S[n] for n in "a1 a2 b1 b2".split())
k, a, b, K2, g1, s = (_S[n] for n in "k a b K2 g1 s".split())
omega = _S["omega"]
kc, ac, bc, lam, W = (CLAIM_SYMBOLS[n] for n in ("k", "a", "b", "lam", "W"))
K2c, g1c, delta = CLAIM_SYMBOLS["K2"], CLAIM_SYMBOLS["g1"], CLAIM_SYMBOLS["delta"]
sin, cos, tan, log, sqrt = sp.sin, sp.cos, sp.tan, sp.log, sp.sqrt
half = sp.Rational(1, 2)

#: Paper symbol -> (pendgen symbol, why).
SYMBOL_MAP: dict[str, tuple[str, str]] = {
    "I_{p_xx}, I_{Pxx}, I_{pxx}": ("Ipxx", "pendulum's central inertia about x' / x_p"),
    "I_{p_yy}, I_{Pyy}, I_{pyy}": ("Ipyy", "pendulum's central inertia about y' / y_p"),
    "I_{p_zz}, I_{Pzz}, I_{pzz}": ("Ipzz", "pendulum's central inertia along the rod"),
    "I_y in (1)": (
        "ICzz",
        "undefined in the paper; it stands where the yaw inertia of the robot's rigid body "
        "must be, the robot with what it carries, as (6) and (21)-(23) use it",
    ),
    "I_{czz} in (6)": ("ICzz", "the same rigid body as (1): the omni model's yaw inertia"),
    "I_{Czz} in (21)-(23)": ("ICzz", "defined there as the robot with the pendulum"),
    "I_{czz} in (12), (41)": ("Iczz", "the robot's own yaw inertia (Section 2.2)"),
    "I_{Czz} in (24), (25), Delta, (31), (41)": (
        "Iczz",
        "the rotary equations already carry the pendulum's inertia in their other terms, so "
        "reading I_Czz as robot + pendulum (21) would count the pendulum twice; it is the "
        "I_czz of (12) written with a capital C",
    ),
    "M_t": ("Mt", "robot with the pendulum (Section 2.1)"),
    "M, m": ("M, m", "robot without the pendulum, pendulum (Section 2.3)"),
    "R_c, L_c, R_w": ("Rc, Lc, Rw", "pivot offset, chassis radius, wheel radius"),
    "K_t, R_a, n": ("Kt, Ra, n", "torque constant, armature resistance, gear ratio"),
    "tau_phi": ("tau", "yaw torque on the robot"),
    "d_{phi_1}": ("d_phi1", "matched disturbance, enters with tau: tau -> tau + d_phi1"),
    "d_{x1}": ("d_x1", "matched disturbance, enters with F_x: Fx -> Fx + d_x1"),
    "omega_i (5)": ("omega1..omega3", "wheel speeds, a reference to (2)"),
    "k_x, a_x, b_x": ("k, a, b", "the generic gains of pendgen.symbolic.sliding"),
    "lambda, W, delta (40)": ("lam, W, delta", "super-twisting gains and disturbance bound"),
    "Delta": ("Delta", "reference to the determinant under (25)"),
    "H(beta, phi_dot), H(alpha, alpha_dot)": ("H", "reference to (30) / (95)"),
    "v_s": ("v_s", "reference to (31) / (96)"),
    "z_phi_dot, z_x_dot": ("z_phi_dot, z_x_dot", "rate of the regular-form coordinate"),
    "a_1, a_2, b_1, b_2": ("a1, a2, b1, b2", "references to the coefficients of (6)"),
}

#: LaTeX for the symbols (``sympy.latex(..., symbol_names=LATEX_NAMES)``).
LATEX_NAMES: dict[sp.Symbol, str] = {}
for _c, _tex in [
    ("x", "x"),
    ("y", "y"),
    ("phi", r"\phi"),
    ("beta", r"\beta"),
    ("alpha", r"\alpha"),
]:
    LATEX_NAMES[_S[_c]] = _tex
    LATEX_NAMES[_S[_c + "_dot"]] = rf"\dot{{{_tex}}}"
    LATEX_NAMES[_S[_c + "_ddot"]] = rf"\ddot{{{_tex}}}"
LATEX_NAMES.update(
    {
        Ipxx: "I_{p_{xx}}",
        Ipyy: "I_{p_{yy}}",
        Ipzz: "I_{p_{zz}}",
        Iczz: "I_{czz}",
        ICzz: "I_{Czz}",
        Rc: "R_c",
        Lc: "L_c",
        Rw: "R_w",
        Kt: "K_t",
        Ra: "R_a",
        Mt: "M_t",
        tau: r"\tau_\phi",
        Fx: "F_x",
        Fy: "F_y",
        u1: "u_1",
        u2: "u_2",
        u3: "u_3",
        f1: "f_1",
        f2: "f_2",
        f3: "f_3",
        omega1: r"\omega_1",
        omega2: r"\omega_2",
        omega3: r"\omega_3",
        d_phi1: r"d_{\phi_1}",
        d_x1: "d_{x1}",
        Delta: r"\Delta",
        H: "H",
        v_s: "v_s",
        z_phi_dot: r"\dot{z}_\phi",
        z_x_dot: r"\dot{z}_x",
        a1: "a_1",
        a2: "a_2",
        b1: "b_1",
        b2: "b_2",
        K2: "K_2",
        g1: "g_1",
        omega: r"\omega",
        lam: r"\lambda",
        delta: r"\delta",
        K2c: "K_2",
        g1c: "g_1",
    }
)


# -- the entry ------------------------------------------------------------------------------
@dataclass(frozen=True)
class PrintedEquation:
    """One printed equation, as printed.

    Attributes
    ----------
    id : str
        The paper's equation number without parentheses (``"12"``, ``"Delta"``,
        ``"23.u2"``, ``"6.a1"`` for a coefficient printed under (6)).
    section : str
        The paper's section (``"2.2"``).
    title : str
        What the equation is, in a few words.
    kind : {"equation", "expression", "claim"}
        ``equation``: ``printed`` is a :class:`sympy.Eq` (or a list of them, one per row),
        an equation of motion compared up to a nonzero factor; ``expression``: ``printed`` is
        the right-hand side of ``quantity = printed`` (a scalar or a Matrix); ``claim``:
        ``printed`` is a tuple of relations, the hypotheses of a claim.
    printed : Expr, Matrix, Eq or tuple of Relational
        The transcription.
    quantity : str
        What the expression is equal to (LaTeX), for ``expression`` entries.
    pivot : Symbol or None
        For an ``equation``: the acceleration whose coefficient normalizes the row.
    refs : dict
        Reference symbol -> id of the printed entry that defines it, or ``None`` where the
        paper gives no closed form (e.g. ``z_phi_dot``).
    sources : tuple of str
        The printed equations this one is derived from in the paper, if any.
    paper_symbols : str
        The paper's own symbols in this entry and the pendgen symbol each becomes.
    note : str
        Reading of the extracted text: ambiguities, literal readings.
    """

    id: str
    section: str
    title: str
    kind: str
    printed: object
    quantity: str = ""
    pivot: sp.Symbol | None = None
    refs: dict = field(default_factory=dict)
    sources: tuple = ()
    paper_symbols: str = ""
    note: str = ""


def _eq(lhs, rhs=0) -> sp.Eq:
    return sp.Eq(lhs, rhs, evaluate=False)


_E: list[PrintedEquation] = []


def _add(**kw) -> None:
    _E.append(PrintedEquation(**kw))


# -- 2.1 the omni-directional robot ----------------------------------------------------------
_rot = sp.Matrix([[cos(phi), -sin(phi), 0], [sin(phi), cos(phi), 0], [0, 0, 1]])
_s3 = sqrt(3) / 2
_add(
    id="1",
    section="2.1",
    title="robot dynamics: accelerations from the wheel forces",
    kind="expression",
    quantity=r"[\ddot{x}_W, \ddot{y}_W, \ddot{\phi}]^T",
    printed=sp.diag(Mt, Mt, ICzz)
    * _rot
    * sp.Matrix([[1, -half, -half], [0, _s3, -_s3], [Lc, Lc, Lc]])
    * sp.Matrix([f1, f2, f3]),
    paper_symbols="M_t -> Mt; I_y -> ICzz (I_y is undefined: the yaw inertia of the robot "
    "body); f_1..f_3 -> f1..f3",
    note="Transcribed literally: the accelerations are the mass matrix diag(M_t, M_t, I_y) "
    "*times* the force map, where Newton's law needs its inverse.",
)
_add(
    id="2",
    section="2.1",
    title="wheel speeds from the robot's velocity",
    kind="expression",
    quantity=r"[\omega_1, \omega_2, \omega_3]^T",
    printed=(1 / Rw)
    * sp.Matrix([[1, 0, Lc], [-half, _s3, Lc], [-half, -_s3, Lc]])
    * _rot.T
    * sp.Matrix([x_dot, y_dot, phi_dot]),
    paper_symbols="R_w -> Rw, L_c -> Lc",
)
_add(
    id="4",
    section="2.1",
    title="wheel force from the motor voltage, (3) put into (4)",
    kind="expression",
    quantity=r"[f_1, f_2, f_3]^T",
    printed=sp.Matrix(
        [
            (1 / Rw) * (Kt / Ra * u - Kt**2 / Ra * w)
            for u, w in [(u1, omega1), (u2, omega2), (u3, omega3)]
        ]
    ),
    refs={omega1: "2", omega2: "2", omega3: "2"},
    paper_symbols="K_t, R_a, R_w -> Kt, Ra, Rw; omega_m -> omega_i (the motor turns with "
    "the wheel: (4) has no gear)",
    note="(4) f = tau_m / R_w with tau_m from (3); (4) has no gear, so the motor speed "
    "omega_m is the wheel speed omega_i. The paper says (5) combines (3) and (4), yet (5) "
    "carries a gear ratio n that neither has.",
)
_add(
    id="5",
    section="2.1",
    title="wheel forces from the motor voltages (with gear n)",
    kind="expression",
    quantity=r"[f_1, f_2, f_3]^T",
    printed=n * Kt / (Rw * Ra) * sp.Matrix([u1, u2, u3])
    - n**2 * Kt**2 / (Rw * Ra) * sp.Matrix([omega1, omega2, omega3]),
    refs={omega1: "2", omega2: "2", omega3: "2"},
    paper_symbols="n -> n (gear ratio, not defined in the paper's list)",
)
_add(
    id="6.Aw",
    section="2.1",
    title="structure of A_w in (6): diag(a1, a1, a2)",
    kind="expression",
    quantity="A_w",
    printed=sp.diag(a1, a1, a2),
    refs={a1: "6.a1", a2: "6.a2"},
    note="Compared with the Jacobian of the derived accelerations with respect to the "
    "velocities, a1, a2 standing for the derived coefficients.",
)
_cph, _sph = cos(phi), sin(phi)
_add(
    id="6.Bw",
    section="2.1",
    title="structure of B_w(phi) in (6)",
    kind="expression",
    quantity=r"B_w(\phi)",
    printed=sp.Matrix(
        [
            [2 * b1 * _cph, -b1 * _cph - sqrt(3) * b1 * _sph, -b1 * _cph + sqrt(3) * b1 * _sph],
            [2 * b1 * _sph, -b1 * _sph + sqrt(3) * b1 * _cph, -b1 * _sph - sqrt(3) * b1 * _cph],
            [b2, b2, b2],
        ]
    ),
    refs={b1: "6.b1", b2: "6.b2"},
    note="Compared with the Jacobian of the derived accelerations with respect to the "
    "voltages, b1, b2 standing for the derived coefficients.",
)
_add(
    id="6.a1",
    section="2.1",
    title="coefficient a1 of (6)",
    kind="expression",
    quantity="a_1",
    printed=-3 * Kt**2 / (2 * Rw**2 * Mt * Ra),
    paper_symbols="M_t -> Mt",
)
_add(
    id="6.a2",
    section="2.1",
    title="coefficient a2 of (6)",
    kind="expression",
    quantity="a_2",
    printed=-3 * Kt**2 * Lc**2 / (Rw**2 * ICzz * Ra),
    paper_symbols="I_czz -> ICzz (the rigid body of (1): robot with what it carries)",
)
_add(
    id="6.b1",
    section="2.1",
    title="coefficient b1 of (6)",
    kind="expression",
    quantity="b_1",
    printed=Kt / (2 * Rw * Mt * Ra),
    paper_symbols="M_t -> Mt",
)
_add(
    id="6.b2",
    section="2.1",
    title="coefficient b2 of (6)",
    kind="expression",
    quantity="b_2",
    printed=Kt * Lc / (Rw * ICzz * Ra),
    paper_symbols="I_czz -> ICzz (as in a2)",
)

# -- 2.2 the rotary pendulum -----------------------------------------------------------------
_sb, _cb = sin(beta), cos(beta)
_add(
    id="11",
    section="2.2",
    title="rotary pendulum, equation of beta",
    kind="equation",
    pivot=beta_ddot,
    printed=_eq(
        (m * l**2 + Ipxx) * beta_ddot
        + m * l * Rc * _cb * phi_ddot
        + (Ipzz - m * l**2 - Ipyy) * _sb * _cb * phi_dot**2
        - m * g * l * _sb,
        0,
    ),
    paper_symbols="I_{p_xx}.. -> Ipxx..; R_c -> Rc",
)
_add(
    id="12",
    section="2.2",
    title="rotary pendulum, equation of phi",
    kind="equation",
    pivot=phi_ddot,
    printed=_eq(
        m * l * Rc * _cb * beta_ddot
        + (m * l**2 * _sb**2 + m * Rc**2 + Ipyy * _sb**2 + Ipzz * _cb**2 + Iczz) * phi_ddot
        + m * l * Rc * _sb * beta_dot
        - 2 * (Ipzz - m * l**2 - Ipyy) * _sb * _cb * phi_dot,
        tau,
    ),
    paper_symbols="I_czz -> Iczz (robot's own yaw inertia); tau_phi -> tau",
    note="Literal reading: 'm l R_c sin(beta) beta_dot' and '... sin(beta) cos(beta) "
    "phi_dot' (one rate each, where the dimensions need a product of two rates: probably "
    "lost squares/dots in the typesetting).",
)
_Mphi = (m * l**2 + Ipyy) * _sb**2 + Ipzz * _cb**2 + m * Rc**2 + Iczz
_A = m * l**2 + Ipyy - Ipzz
_add(
    id="24",
    section="3.1",
    title="rotary pendulum, beta'' solved",
    kind="expression",
    quantity=r"\ddot{\beta}",
    printed=(1 / Delta)
    * (
        _A * phi_dot**2 * _sb * _cb * _Mphi
        + 2 * m * l * Rc * _A * phi_dot * _sb * _cb**2
        + m**2 * l**2 * Rc**2 * beta_dot * _sb * _cb
        + g * m * l * _sb * _Mphi
        - m * l * Rc * _cb * (tau + d_phi1)
    ),
    refs={Delta: "Delta"},
    sources=("11", "12"),
    paper_symbols="I_{Pxx} -> Ipxx; I_{Czz} -> Iczz (see SYMBOL_MAP); d_{phi_1} -> d_phi1",
    note="Literal reading of the single rates 'phi_dot' and 'beta_dot' in the 2nd and 3rd "
    "terms (they are what printed (12) gives).",
)
_add(
    id="25",
    section="3.1",
    title="rotary pendulum, phi'' solved",
    kind="expression",
    quantity=r"\ddot{\phi}",
    printed=(1 / Delta)
    * (
        -m * l * Rc * (Ipyy - Ipzz + m * l**2) * phi_dot**2 * _sb * _cb**2
        - 2
        * phi_dot
        * _sb
        * _cb
        * (m * l**2 * (Ipxx + Ipyy - Ipzz) + m**2 * l**4 - Ipxx * Ipzz + Ipxx * Ipyy)
        - m * l * Rc * (Ipxx + m * l**2) * beta_dot * _sb
        - g * m**2 * l**2 * Rc * _sb * _cb
        + (m * l**2 + Ipxx) * (tau + d_phi1)
    ),
    refs={Delta: "Delta"},
    sources=("11", "12"),
    paper_symbols="I_{pxx} -> Ipxx; d_{phi_1} -> d_phi1",
)
_add(
    id="Delta",
    section="3.1",
    title="determinant of the rotary mass matrix (under (25))",
    kind="expression",
    quantity=r"\Delta",
    printed=(m * l**2 + Ipyy) * (m * l**2 + Ipxx) * _sb**2
    - (m**2 * l**2 * Rc**2 - m * l**2 * Ipzz - Ipxx * Ipzz) * _cb**2
    + (m * l**2 + Ipxx) * (m * Rc**2 + Iczz),
    sources=("11", "12"),
    paper_symbols="I_{Czz} -> Iczz (see SYMBOL_MAP)",
)
_add(
    id="27",
    section="3.1",
    title="regular-form change of variables varphi(beta)",
    kind="expression",
    quantity=r"\varphi(\beta)",
    printed=-(m * l**2 + Ipxx) / (m * l * Rc) * log((1 + tan(beta / 2)) / (1 - tan(beta / 2))),
    paper_symbols="I_{pxx} -> Ipxx",
)
_add(
    id="30",
    section="3.1",
    title="regular form: H(beta, phi_dot) of z'' = H tan(beta)",
    kind="expression",
    quantity=r"H(\beta, \dot{\phi})",
    printed=g / Rc
    + phi_dot**2 / (m * l * Rc * _cb) * ((m * l**2 + Ipyy - Ipzz) * _cb**2 + m * l**2 + Ipxx),
    paper_symbols="I_{Pxx} -> Ipxx",
)
_add(
    id="31",
    section="3.1",
    title="regular form: v_s = beta''",
    kind="expression",
    quantity=r"v_s(\beta, \dot{\beta}, \dot{\phi}, \tau_\phi)",
    printed=(1 / Delta)
    * (
        ((Ipzz - m * l**2 - Ipyy) * phi_dot**2 * _sb * _cb + g * m * l * _sb) * _Mphi
        + m * l * Rc * _cb * (2 * _A * phi_dot * _sb * _cb + beta_dot * m * l * Rc * _sb - tau)
    ),
    refs={Delta: "Delta"},
    sources=("24",),
    paper_symbols="I_{Czz} -> Iczz",
    note="(31) restates (24) without the disturbance.",
)
_add(
    id="35",
    section="3.1",
    title="the input v that gives s_dot = v",
    kind="expression",
    quantity="v",
    printed=v_s + k * (H * tan(beta) + a * z_phi_dot) + b * beta_dot,
    refs={v_s: "31", H: "30", z_phi_dot: None},
)
_add(
    id="41",
    section="3.1",
    title="rotary control torque tau_phi",
    kind="expression",
    quantity=r"\tau_\phi",
    printed=-1
    / (m * l * Rc * _cb)
    * (
        (v - k * H * tan(beta) - k * a * z_phi_dot - b * beta_dot) * Delta
        + phi_dot**2
        * _sb
        * _cb
        * (
            (Ipzz - m * l**2 - Ipyy)
            * (m * Rc**2 + m * l**2 * _sb**2 + Ipyy * _sb**2 + Ipzz * _cb**2)
            - m * l**2 * Iczz
        )
        - g * m * l * _sb * (m * l**2 * _sb**2 + Ipyy * _sb**2 + Ipzz * _cb**2 + m * Rc**2 + Iczz)
        - m**2 * l**2 * Rc**2 * beta_dot * _sb * _cb
        - 2 * m * l * Rc * _A * phi_dot * _sb * _cb**2
    ),
    refs={Delta: "Delta", H: "30", z_phi_dot: None},
    sources=("35", "31"),
    paper_symbols="I_{czz} and I_{Czz} (both appear) -> Iczz",
    note="The phi_dot^2 bracket prints '- m l^2 I_czz'; literal reading.",
)

# -- 2.3 the spherical pendulum --------------------------------------------------------------
_sa, _ca = sin(alpha), cos(alpha)
_add(
    id="15",
    section="2.3",
    title="spherical pendulum, equation of x",
    kind="equation",
    pivot=x_ddot,
    printed=_eq(
        (m + M) * x_ddot
        + (m * l * _ca * _cb) * alpha_ddot
        + (-m * l * _sa * _sb) * beta_ddot
        + (-m * l * alpha_dot * _sa * _cb - m * l * beta_dot * _ca * _sb) * alpha_dot
        + (-m * l * beta_dot * _sa * _cb - m * l * alpha_dot * _ca * _sb) * beta_dot,
        Fx,
    ),
)
_add(
    id="16",
    section="2.3",
    title="spherical pendulum, equation of alpha",
    kind="equation",
    pivot=alpha_ddot,
    printed=_eq(
        (m * l * _ca * _cb) * x_ddot
        + (m * l**2 * _cb**2 + Ipyy * _cb**2 + Ipzz * _sb**2) * alpha_ddot
        + (
            -m * l**2 * beta_dot * _sb * _cb
            - Ipyy * beta_dot * _sb * _cb
            + Ipzz * beta_dot * _sb * _cb
        )
        * alpha_dot
        + (
            -m * l**2 * alpha_dot * _sb * _cb
            - Ipyy * alpha_dot * _sb * _cb
            + Ipzz * alpha_dot * _sb * _cb
        )
        * beta_dot
        - m * g * l * _sa * _cb,
        0,
    ),
)
_add(
    id="17",
    section="2.3",
    title="spherical pendulum, equation of y",
    kind="equation",
    pivot=y_ddot,
    printed=_eq((m + M) * y_ddot + (m * l * _cb) * beta_ddot - m * l * beta_dot**2 * _sb, Fy),
)
_add(
    id="18",
    section="2.3",
    title="spherical pendulum, equation of beta",
    kind="equation",
    pivot=beta_ddot,
    printed=_eq(
        (-m * l * _sa * _sb) * x_ddot
        + (m * l * _cb) * y_ddot
        + (m * l**2 + Ipxx) * beta_ddot
        + (
            m * l**2 * alpha_dot * _sb * _cb
            + Ipyy * alpha_dot * _sb * _cb
            - Ipzz * alpha_dot * _sb * _cb
        )
        * alpha_dot
        - m * g * l * _ca * _sb,
        0,
    ),
)

# -- 2.4 voltages from forces and torque (23), read as row sums ------------------------------
_X = Fx / Mt - a1 * x_dot
_Y = Fy / Mt - a1 * y_dot
_Z = tau / ICzz - a2 * phi_dot
_rows23 = {
    "u1": _cph / (3 * b1) * _X + _sph / (3 * b1) * _Y + _Z / (3 * b2),
    "u2": -(sqrt(3) * _sph - _cph) / (6 * b1) * _X
    - (sqrt(3) * _cph + _sph) / (6 * b1) * _Y
    + _Z / (3 * b2),
    "u3": -(sqrt(3) * _sph - _cph) / (6 * b1) * _X
    - (sqrt(3) * _cph + _sph) / (6 * b1) * _Y
    + _Z / (3 * b2),
}
for _name, _row in _rows23.items():
    _add(
        id=f"23.{_name}",
        section="2.4",
        title=f"motor voltage {_name} from Fx, Fy, tau",
        kind="expression",
        quantity=_name.replace("u", "u_"),
        printed=_row,
        refs={a1: "6.a1", a2: "6.a2", b1: "6.b1", b2: "6.b2"},
        sources=("6.Aw", "6.Bw"),
        paper_symbols="I_{Czz} -> ICzz; M_t -> Mt",
        note="(23) is printed as a 3x3 'matrix' equal to the vector u_c; read as the sum of "
        "each row's three entries (the F_x, F_y and tau parts). Rows 2 and 3 are printed "
        "identical.",
    )

# -- 3.1 zero dynamics and the loop transformation -------------------------------------------
_add(
    id="58",
    section="3.1",
    title="G0(s), zero dynamics from u_z to beta",
    kind="expression",
    quantity="G_0(s)",
    printed=k * (s + a) / (s**2 * (s + b)),
)
_add(
    id="59",
    section="3.1",
    title="G1(s) = (1 + K2 G0)/(1 + g1 G0)",
    kind="expression",
    quantity="G_1(s)",
    printed=(s**2 * (s + b) + K2 * k * (s + a)) / (s**2 * (s + b) + g1 * k * (s + a)),
)
_add(
    id="62",
    section="3.1",
    title="denominator of Re G1(j omega)",
    kind="expression",
    quantity=r"\Delta_{G_1}(\omega)",
    printed=(-b * omega**2 + g1 * k * a) ** 2 + omega**2 * (-(omega**2) + g1 * k) ** 2,
)
_add(
    id="63",
    section="3.1",
    title="numerator of Re G1(j omega)",
    kind="expression",
    quantity=r"\Delta_{G_1}(\omega)\,\mathrm{Re}[G_1(j\omega)]",
    printed=omega**6
    + (b**2 - k * (K2 + g1)) * omega**4
    + (K2 * g1 * k**2 - b * k * a * (K2 + g1)) * omega**2
    + K2 * g1 * k**2 * a**2,
)

# claims: the hypotheses, as printed
_add(
    id="40",
    section="3.1",
    title="super-twisting gain condition",
    kind="claim",
    printed=(
        sp.Gt(lam, 2 * delta),
        sp.Gt(W, lam * (5 * delta * lam + 4 * delta**2) / (2 * (lam - 2 * delta))),
    ),
    paper_symbols="lambda -> lam, W -> W, delta -> delta (|d_phi| <= delta |s|^(1/2), (37))",
    note="Claim: with (37), (40) makes the super-twisting loop (36), (38), (39) converge to "
    "s = s_dot = 0 in finite time (Moreno & Osorio).",
)
_add(
    id="60",
    section="3.1",
    title="Routh-Hurwitz condition for G1",
    kind="claim",
    printed=(sp.Gt(kc, 0), sp.Gt(bc, ac), sp.Gt(ac, 0)),
    note="Claim: (60) makes G1(s) Hurwitz (analytic in Re s >= 0), for K2 > g1 > 0.",
)
_add(
    id="64",
    section="3.1",
    title="condition for Re G1(j omega) > 0",
    kind="claim",
    printed=(sp.Gt(bc**2, kc * (K2c + g1c)), sp.Gt(K2c * g1c * kc**2, bc * kc * ac * (K2c + g1c))),
    note="Claim: (64) gives Re G1(j omega) > 0 for all omega.",
)
_add(
    id="65",
    section="3.1",
    title="simple gain choice for (64)",
    kind="claim",
    printed=(sp.Eq(kc, K2c + g1c), sp.Gt(bc, K2c + g1c), sp.Lt(ac * bc, K2c * g1c)),
    sources=("64",),
    note="Claim: (65) implies (64), hence Re G1(j omega) > 0.",
)
_add(
    id="66",
    section="3.1",
    title="strict positive realness of G1",
    kind="claim",
    printed=(
        sp.Gt(bc, ac),
        sp.Gt(ac, 0),
        sp.Eq(kc, K2c + g1c),
        sp.Gt(bc, K2c + g1c),
        sp.Lt(ac * bc, K2c * g1c),
    ),
    sources=("60", "65"),
    note="Claim: (66) = (60) and (65) together; it makes G1 strictly positive real.",
)

# -- 3.2 the spherical pendulum as two cart-poles --------------------------------------------
_add(
    id="85",
    section="3.2",
    title="cart-pole X: equation of x",
    kind="equation",
    pivot=x_ddot,
    printed=_eq(
        (m + M) * x_ddot + (m * l * _ca) * alpha_ddot - (m * l * alpha_dot * _sa) * alpha_dot, Fx
    ),
)
_add(
    id="86",
    section="3.2",
    title="cart-pole X: equation of alpha",
    kind="equation",
    pivot=alpha_ddot,
    printed=_eq((m * l * _ca) * x_ddot + (m * l**2 + Ipyy) * alpha_ddot - m * g * l * _sa, 0),
)
_add(
    id="87",
    section="3.2",
    title="cart-pole Y: equation of y",
    kind="equation",
    pivot=y_ddot,
    printed=_eq(
        (m + M) * y_ddot + (m * l * _cb) * beta_ddot - (m * l * beta_dot * _sb) * beta_dot, Fy
    ),
)
_add(
    id="88",
    section="3.2",
    title="cart-pole Y: equation of beta",
    kind="equation",
    pivot=beta_ddot,
    printed=_eq((m * l * _cb) * y_ddot + (m * l**2 + Ipxx) * beta_ddot - m * g * l * _sb, 0),
)
_Dx = m**2 * l**2 + M * m * l**2 + (m + M) * Ipyy - m**2 * l**2 * _ca**2
_add(
    id="89",
    section="3.2",
    title="cart-pole X: x'' solved",
    kind="expression",
    quantity=r"\ddot{x}",
    sources=("85", "86"),
    printed=((m * l**2 + Ipyy) * (m * l * alpha_dot**2 * _sa) - m**2 * l**2 * g * _sa * _ca) / _Dx
    + (m * l**2 + Ipyy) / _Dx * (Fx + d_x1),
    paper_symbols="d_{x1} -> d_x1",
)
_add(
    id="90",
    section="3.2",
    title="cart-pole X: alpha'' solved",
    kind="expression",
    quantity=r"\ddot{\alpha}",
    sources=("85", "86"),
    printed=(-(m**2) * l**2 * alpha_dot**2 * _sa * _ca + (m + M) * m * g * l * _sa) / _Dx
    + (-m * l * _ca) / _Dx * (Fx + d_x1),
    paper_symbols="d_{x1} -> d_x1",
)
_add(
    id="92",
    section="3.2",
    title="regular-form change of variables varphi(alpha)",
    kind="expression",
    quantity=r"\varphi(\alpha)",
    printed=-(m * l**2 + Ipyy) / (m * l) * log((1 + tan(alpha / 2)) / (1 - tan(alpha / 2))),
)
_add(
    id="95",
    section="3.2",
    title="regular form: H(alpha, alpha_dot)",
    kind="expression",
    quantity=r"H(\alpha, \dot{\alpha})",
    printed=g + (m * l**2 + Ipyy) / (m * l * _ca) * alpha_dot**2,
)
_Dx2 = (m + M) * (m * l**2 + Ipyy) - m**2 * l**2 * _ca**2
_add(
    id="96",
    section="3.2",
    title="regular form: v_s = alpha''",
    kind="expression",
    quantity=r"v_s(\alpha, \dot{\alpha}, F_x)",
    sources=("90",),
    printed=(-(m**2) * l**2 * alpha_dot**2 * _sa * _ca + (m + M) * m * g * l * _sa) / _Dx2
    + (-m * l * _ca) / _Dx2 * Fx,
    note="(96) restates (90) without the disturbance.",
)
_add(
    id="100",
    section="3.2",
    title="the input v that gives s_x_dot = v",
    kind="expression",
    quantity="v",
    printed=v_s + k * (H * tan(alpha) + a * z_x_dot) + b * alpha_dot,
    refs={v_s: "96", H: "95", z_x_dot: None},
    paper_symbols="k_x, a_x, b_x -> k, a, b",
)
_add(
    id="104",
    section="3.2",
    title="cart-pole control force F_x",
    kind="expression",
    quantity="F_x",
    sources=("100", "96"),
    printed=-1
    / (m * l * _ca)
    * (
        (v - k * H * tan(alpha) - k * a * z_x_dot - b * alpha_dot) * _Dx2
        + m**2 * l**2 * alpha_dot**2 * _sa * _ca
        - (m + M) * m * g * l * _sa
    ),
    refs={H: "95", z_x_dot: None},
    paper_symbols="k_x, a_x, b_x -> k, a, b",
)


def _order(e: PrintedEquation) -> tuple:
    head = e.id.split(".")[0]
    number = 25.5 if head == "Delta" else float(head)  # Delta is printed under (25)
    return (number, e.id)


#: Every transcribed entry, in the paper's order.
EQUATIONS: dict[str, PrintedEquation] = {e.id: e for e in sorted(_E, key=_order)}


def ids() -> list[str]:
    """The ids of every transcribed entry."""
    return list(EQUATIONS)


def get(eid: str) -> PrintedEquation:
    """The entry with id ``eid`` (KeyError when unknown)."""
    return EQUATIONS[eid]
