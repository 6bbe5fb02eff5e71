"""The command line: show, and clear errors for bad usage."""

from __future__ import annotations

import subprocess
import sys

import pytest

from pendgen.cli import main


@pytest.mark.parametrize(
    "model", ["omni", "rotary", "spherical", "cartpole", "rotary-plant", "spherical-plant"]
)
def test_show_text(model, capsys):
    assert main(["show", model]) == 0
    out = capsys.readouterr().out
    assert "Euler-Lagrange equation" in out and "mass matrix" in out


def test_show_latex(capsys):
    assert main(["show", "rotary", "--format", "latex"]) == 0
    out = capsys.readouterr().out
    assert "\\begin{equation}" in out and "\\cos{\\left(\\beta \\right)}" in out


def test_bad_model_one_line_exit_2():
    r = subprocess.run(
        [sys.executable, "-m", "pendgen", "show", "nope"], capture_output=True, text=True
    )
    assert r.returncode == 2
    assert "unknown model 'nope'" in r.stderr
    assert "Traceback" not in r.stderr


def test_bad_usage_exit_2():
    r = subprocess.run(
        [sys.executable, "-m", "pendgen", "frobnicate"], capture_output=True, text=True
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr
