"""Parameter, gain and scenario files are read once per process and file version.

The loaders keep their results per file version: an edited or replaced file is read again,
and what a caller does to a result changes no later result (nor a simulation's bits).
"""

from __future__ import annotations

import os

import numpy as np
import pytest

import pendgen
from pendgen.core.errors import InputError
from pendgen.core.gains import load_gains
from pendgen.core.params import check_physical, check_physical_columns, load_params
from pendgen.core.scenarios import default_scenarios_path, load_scenario
from pendgen.core.tomlfiles import file_version, read_toml


def _later(path, seconds: float = 2.0) -> None:
    """Move the file's modification time on, as a later save would."""
    st = os.stat(path)
    ns = int(seconds * 1e9)
    os.utime(path, ns=(st.st_atime_ns + ns, st.st_mtime_ns + ns))


def test_an_edited_parameter_file_is_read_again(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("[rotary]\nm = 0.3\n")
    assert load_params("rotary", f)["m"] == 0.3
    f.write_text("[rotary]\nm = 0.35\n")  # another size
    assert load_params("rotary", f)["m"] == 0.35
    f.write_text("[rotary]\nm = 0.25\n")  # the same size, saved later
    _later(f)
    assert load_params("rotary", f)["m"] == 0.25
    g = tmp_path / "new.toml"
    g.write_text("[rotary]\nm = 0.45\n")
    os.replace(g, f)  # replaced by another file (a new inode)
    assert load_params("rotary", f)["m"] == 0.45
    f.write_text("[rotary]\nm = -1.0\n")
    with pytest.raises(InputError, match="m = -1.0 is non-physical"):
        load_params("rotary", f)  # a bad version is an error every time, not cached
    with pytest.raises(InputError, match="m = -1.0 is non-physical"):
        load_params("rotary", f)
    f.unlink()
    with pytest.raises(InputError, match="cannot read parameter file"):
        load_params("rotary", f)


def test_an_edited_gain_file_is_read_again(tmp_path):
    f = tmp_path / "g.toml"
    f.write_text("[rotary.stsmc]\nW = 50.0\n")
    assert load_gains("rotary", f)["stsmc"]["W"] == 50.0
    f.write_text("[rotary.stsmc]\nW = 60.0\n")
    _later(f)
    assert load_gains("rotary", f)["stsmc"]["W"] == 60.0
    r = pendgen.simulate("rotary", "stsmc", duration=1.0, gains=f)
    assert r.gains["stsmc"]["W"] == 60.0


def test_an_edited_scenario_file_is_read_again(tmp_path):
    f = tmp_path / "s.toml"
    text = default_scenarios_path().read_text()
    f.write_text(text)
    before = load_scenario("rotary", "disturbance", f)
    assert before == load_scenario("rotary", "disturbance")
    changed = text.replace("d_tau = 0.1 ", "d_tau = 0.125 ", 1)
    assert changed != text
    f.write_text(changed)
    assert load_scenario("rotary", "disturbance", f)["c"]["d_tau"] == 0.125
    assert load_scenario("rotary", "disturbance")["c"] == before["c"]  # the packaged one


def test_what_a_caller_does_to_a_result_changes_no_later_one(tmp_path):
    P, G = load_params("rotary"), load_gains("rotary")
    sc = load_scenario("rotary", "disturbance")
    keep = (dict(P.values), dict(P.origin), dict(P.provenance))
    keep_g = {
        t: {k: list(v) if isinstance(v, list) else v for k, v in tab.items()}
        for t, tab in G.items()
    }
    keep_sc = {"x0": dict(sc["x0"]), "c": dict(sc["c"])}
    P.values["m"], P.origin["m"], P.provenance["m"] = 99.0, "mine", ("kg", "mine")
    G["stsmc"]["W"] = -1.0
    G["lqr"]["Q"][0] = -5.0
    del G["pd"]
    sc["c"]["d_tau"], sc["x0"]["beta"] = 99.0, 1.0
    P2, G2, sc2 = (
        load_params("rotary"),
        load_gains("rotary"),
        load_scenario("rotary", "disturbance"),
    )
    assert (P2.values, P2.origin, P2.provenance) == keep
    assert G2 == keep_g
    assert {"x0": sc2["x0"], "c": sc2["c"]} == keep_sc
    f = tmp_path / "p.toml"
    f.write_text("[rotary]\nl = 0.25\n")
    _, data = read_toml(f, "parameter")
    data["rotary"]["l"] = 7.0
    assert read_toml(f, "parameter")[1] == {"rotary": {"l": 0.25}}
    assert load_params("rotary", f)["l"] == 0.25


def test_a_mutated_result_does_not_change_the_next_simulation():
    kw = {"scenario": "disturbance", "duration": 2.0}
    a = pendgen.simulate("rotary", "stsmc", **kw)
    a.params.values["m"] = 10.0
    a.gains["stsmc"]["W"] = 1.0
    a.gains["lqr"]["Q"][0] = 1e6
    b = pendgen.simulate("rotary", "stsmc", **kw)
    assert b.params["m"] != 10.0 and b.gains["stsmc"]["W"] != 1.0
    assert a.signals.keys() == b.signals.keys()
    for name, v in a.signals.items():
        assert np.array_equal(v, b.signals[name]), name


def test_file_version_changes_with_the_file(tmp_path):
    f = tmp_path / "x.toml"
    f.write_text("a = 1\n")
    v1 = file_version(f, "parameter")
    assert file_version(str(f), "parameter") == v1  # str or Path, one key
    f.write_text("a = 12\n")
    assert file_version(f, "parameter") != v1
    with pytest.raises(InputError, match="nope.toml: cannot read gain file"):
        file_version(tmp_path / "nope.toml", "gain")


@pytest.mark.parametrize("n", [1, 3])
def test_the_matrix_check_decides_and_words_as_the_one_by_one(n):
    """check_physical_columns accepts what check_physical accepts, and raises its message."""
    rng = np.random.default_rng(n)
    P = load_params("rotary")
    names = [k for k in P.values if k not in ("Mt", "ICzz")]
    base = np.array([[P[k] for k in names]] * n)
    order = sorted(names)  # the message names the first bad one in this order
    tried = 0
    for _ in range(300):
        M = base.copy()
        for _ in range(rng.integers(0, 3)):
            i, j = rng.integers(n), rng.integers(len(names))
            M[i, j] = rng.choice([0.0, -1.0, np.nan, np.inf, 0.5, 1.0, 1e3, M[i, j] * 3])
        cols = {k: M[:, names.index(k)] for k in order}
        try:
            check_physical(cols, where="here")
            want = None
        except InputError as exc:
            want = str(exc)
        try:
            check_physical_columns(names, M, where="here", order=order)
            got = None
        except InputError as exc:
            got = str(exc)
        assert got == want
        tried += want is not None
    assert tried > 50  # bad matrices were among those tried
