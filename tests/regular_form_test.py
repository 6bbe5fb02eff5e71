"""The regular-form transformation: z'' free of the input, on every model it applies to."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from mechanics_test import furuta_model

from pendgen.core.errors import InputError
from pendgen.symbolic.models import get_model
from pendgen.symbolic.regular_form import regular_form
from pendgen.symbolic.sliding import sliding_design, v

rng = np.random.default_rng(7)


def _zddot_along_dynamics(model, rf):
    """d/dt z_dot computed along the full explicit dynamics (input included)."""
    qdd = model.accelerations()
    zd = rf.z_dot
    out = sum(sp.diff(zd, q) * qd for q, qd in zip(model.qs, model.qds, strict=True))
    out += sum(sp.diff(zd, qd) * qdd[i] for i, qd in enumerate(model.qds))
    return out


MODELS = {"rotary": None, "cartpole": None, "cartpole-y": None, "furuta": furuta_model}


@pytest.mark.parametrize("name", list(MODELS))
def test_zddot_is_free_of_the_input(name):
    model = MODELS[name]() if MODELS[name] else get_model(name)
    rf = regular_form(model)
    u = rf.input
    assert not rf.z_ddot.has(u)
    direct = _zddot_along_dynamics(model, rf)
    # The input drops out of z'' computed along the dynamics, symbolically ...
    assert sp.simplify(sp.diff(direct, u)) == 0
    # ... and what is left is the regular form's z''.
    vals = {s: rng.uniform(-1.0, 1.0) for s in direct.free_symbols}
    vals.update({s: rng.uniform(0.2, 1.5) for s in direct.free_symbols if s.is_positive})
    assert abs(float((direct - rf.z_ddot).subs(vals))) < 1e-10


@pytest.mark.parametrize("name", ["rotary", "cartpole", "furuta"])
def test_varphi_derivative_and_origin(name):
    model = MODELS[name]() if MODELS[name] else get_model(name)
    rf = regular_form(model)
    qu = sp.Symbol(rf.unactuated, real=True)
    assert sp.simplify(sp.diff(rf.varphi, qu) - rf.dvarphi) == 0
    assert rf.varphi.subs(qu, 0) == 0
    assert not rf.varphi.has(sp.I)


@pytest.mark.parametrize("name", ["rotary", "cartpole"])
def test_zddot_has_tan_form(name):
    rf = regular_form(get_model(name))
    qu = sp.Symbol(rf.unactuated, real=True)
    assert rf.H is not None
    assert sp.simplify(rf.H * sp.tan(qu) - rf.z_ddot) == 0


def test_sliding_law_imposes_sdot_equal_v():
    """With u = control(v) the derivative of s along the dynamics is exactly v."""
    model = get_model("rotary")
    d = sliding_design(regular_form(model))
    qdd = model.accelerations().subs(d.rf.input, d.control)
    s = d.s
    sdot = sum(sp.diff(s, q) * qd for q, qd in zip(model.qs, model.qds, strict=True))
    sdot += sum(sp.diff(s, qd) * qdd[i] for i, qd in enumerate(model.qds))
    for _ in range(5):
        vals = {sym: rng.uniform(-0.8, 0.8) for sym in sdot.free_symbols}
        vals.update({sym: rng.uniform(0.1, 2.0) for sym in sdot.free_symbols if sym.is_positive})
        assert abs(float((sdot - v).subs(vals))) < 1e-9


def test_regular_form_rejects_models_of_other_shape():
    with pytest.raises(InputError, match="two coordinates"):
        regular_form(get_model("spherical"))
