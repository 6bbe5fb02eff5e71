"""Parameter and gain files: the defaults load; every kind of bad file is rejected clearly."""

from __future__ import annotations

import math
import re

import pytest

from pendgen.core.errors import InputError
from pendgen.core.gains import load_gains
from pendgen.core.params import default_path, load_params


def test_defaults_load_with_provenance():
    for system in ("rotary", "spherical"):
        p = load_params(system)
        assert math.isclose(p["Mt"], p["M"] + p["m"])
        for key in ("M", "m", "l", "Kt", "Ra", "Rw", "Lc", "Iczz", "n", "V_max"):
            unit, src = p.provenance[key]
            assert unit and src, key
    assert load_params("rotary")["Rc"] > 0


def _write(tmp_path, text):
    f = tmp_path / "p.toml"
    f.write_text(text)
    return f


def _replace(key, new_line):
    lines = default_path().read_text().splitlines()
    out, table = [], None
    for line in lines:
        if line.startswith("["):
            table = line.strip("[]")
        if table in ("robot", "rotary") and line.split("=")[0].strip() == key:
            if new_line is not None:
                out.append(new_line)
            continue
        out.append(line)
    return "\n".join(out) + "\n"


@pytest.mark.parametrize(
    "text_fn,needle",
    [
        (lambda: _replace("m", "m = -0.2"), "m = -0.2"),
        (lambda: _replace("l", "l = 0"), "l = 0"),
        (lambda: _replace("Kt", 'Kt = "fast"'), "not a number"),
        (lambda: _replace("Ra", "Ra = nan"), "not finite"),
        (lambda: _replace("n", "n = 0.5"), "gear ratio"),
        (lambda: _replace("Ipzz", "Ipzz = 1.0"), "triangle inequality"),
        (lambda: _replace("m", "m = 0.2\nmass = 3"), "unknown key"),
        (lambda: "[robot]\ng = 9.81\n[rotray]\nm = 0.3\n", "unknown table [rotray]"),
        (lambda: "[spherical]\nRc = 0.1\n", "unknown key [spherical] Rc"),
        (lambda: "this is = = not toml", "not valid TOML"),
    ],
)
def test_bad_parameter_files(tmp_path, text_fn, needle):
    f = _write(tmp_path, text_fn())
    with pytest.raises(InputError) as exc:
        load_params("rotary", f)
    msg = str(exc.value)
    assert needle in msg
    assert str(f) in msg


def test_unreadable_and_unknown():
    with pytest.raises(InputError, match="cannot read"):
        load_params("rotary", "/nonexistent/params.toml")
    with pytest.raises(InputError, match="unknown system"):
        load_params("double")
    with pytest.raises(InputError, match="unknown parameter"):
        load_params("rotary", {"mass": 1.0})
    with pytest.raises(InputError, match="derived"):
        load_params("rotary", {"Mt": 1.0})


def test_overrides():
    p = load_params("spherical", {"m": 0.3})
    assert p["m"] == 0.3 and math.isclose(p["Mt"], p["M"] + 0.3)
    with pytest.raises(InputError, match="must be > 0"):
        load_params("spherical", {"M": -1})


def test_gains_defaults_and_errors(tmp_path):
    g = load_gains("rotary")
    assert set(g) == {"design", "stsmc", "smc", "lqr", "pd"}
    assert len(load_gains("spherical")["lqr"]["Q"]) == 8
    with pytest.raises(InputError, match="W"):
        load_gains("rotary", {"stsmc": {"W": -1.0}})
    bad = tmp_path / "g.toml"
    # with overlays a missing key is the default; what is still rejected names key and file
    for text, needle in [
        ("[rotary.stsmc]\nkk = 1\n", "unknown key [rotary.stsmc] kk"),
        ("[rotary.stsmcc]\nk = 1\n", "unknown table [rotary.stsmcc]"),
        ("[rotry.stsmc]\nk = 1\n", "unknown system table [rotry]"),
        ("[rotary.smc]\nq = -1\n", "[rotary.smc] q"),
    ]:
        bad.write_text(text)
        with pytest.raises(InputError, match=re.escape(needle)) as exc:
            load_gains("rotary", bad)
        assert str(bad) in str(exc.value)
    text = re.sub(r"(\[rotary\.lqr\]\nQ = )\[[^]]*\]", r"\1[1.0, 1.0]", default_gains_text())
    assert "Q = [1.0, 1.0]" in text
    bad.write_text(text)
    with pytest.raises(InputError, match="list of 4"):
        load_gains("rotary", bad)


def default_gains_text():
    from pendgen.core.gains import default_gains_path

    return default_gains_path().read_text()


def test_default_gains_file_is_the_rule_output():
    """gains.toml is written by pendgen.design.gain_rule; any drift (by hand or by a change of the
    rule or the parameters) fails here."""
    from pendgen.design.gain_rule import render_gains_toml

    assert default_gains_text() == render_gains_toml(), "run: python -m pendgen.design.gain_rule"
