"""Batch throughput: many closed loops through the threaded batch function.

The generated ``<system>_<controller>_batch`` maps the 1000-sample ``_run`` function over
:data:`pendgen.build.closed_loop.BATCH` = 64 runs with a CasADi thread map of 2 threads. For the
one-thread figure the *same* construction with ``threads=1``
(``pendgen.build.closed_loop.batch_function(system, controller, threads=1)``: the ``_run``
function ``.map(64, "thread", 1)``) is generated on the fly with ``casadi.CodeGenerator``
(the options of ``pendgen regenerate``) and compiled with the loader's flags
(``pendgen.runtime.loader.CFLAGS``) into a temporary folder.
"""

from __future__ import annotations

import math
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from pendgen.build import closed_loop as cl
from pendgen.build.regenerate import CODEGEN_OPTIONS
from pendgen.runtime import loader
from pendgen.sim.simulation import initial_state

__all__ = ["initial_states", "run_batch", "build_batch", "sequential", "max_diff"]


def initial_states(loop, n: int, seed: int = 0) -> np.ndarray:
    """``n`` loop vectors ``S0`` with random initial deviations (seeded, reproducible).

    beta in +-0.2 rad, phi in +-0.3 rad, x and y in +-0.1 m; the rates zero.
    """
    rng = np.random.default_rng(seed)
    lo = np.array([-0.2, -0.3, -0.1, -0.1])
    draws = rng.uniform(lo, -lo, size=(n, 4))
    return np.array(
        [
            initial_state(
                loop.system, dict(zip(("beta", "phi", "x", "y"), row, strict=True)), loop.cd
            )
            for row in draws
        ]
    )


def run_batch(fun: ca.Function, S0: np.ndarray, loop) -> np.ndarray:
    """Final loop vectors of every run, ``S0.shape``, ``loop.n_steps`` samples each.

    Runs in blocks of :data:`~pendgen.build.closed_loop.BATCH` (the last block padded with copies
    of its first run, then discarded), ``n_steps / CHUNK`` batch calls per block.
    """
    B = cl.BATCH
    n = S0.shape[0]
    P = np.tile(loop.p[:, None], (1, B))
    out = np.empty_like(S0)
    for start in range(0, n, B):
        stop = min(n, start + B)
        Sb = np.repeat(S0[start : start + 1].T, B, axis=1)
        Sb[:, : stop - start] = S0[start:stop].T
        for _ in range(loop.n_steps // cl.CHUNK):
            Sb = np.asarray(fun(Sb, P, loop.pn, loop.gains, loop.c))
        out[start:stop] = Sb[:, : stop - start].T
    return out


def sequential(run: ca.Function, S0: np.ndarray, loop) -> np.ndarray:
    """One run's final loop vector through the single-run ``_run`` function."""
    S = S0
    for _ in range(loop.n_steps // cl.CHUNK):
        S = np.asarray(run(S, loop.p, loop.pn, loop.gains, loop.c)).ravel()
    return S


def build_batch(
    system: str, controller: str, threads: int, workdir: Path, compile_it: bool = True
) -> tuple[ca.Function | None, dict]:
    """The batch function with ``threads`` threads, generated and compiled now.

    Returns the loaded function and timings (``build_s``: CasADi construction including the
    derivation when not cached in this process, ``codegen_s``, ``compile_s``) and whether
    the C equals the committed ``generated/`` file (it should for ``threads=2``). With
    ``compile_it=False`` only the C is written (the function returned is None).
    """
    t0 = time.perf_counter()
    f = cl.batch_function(system, controller, threads=threads)
    t1 = time.perf_counter()
    name = f.name()
    out = Path(tempfile.mkdtemp(prefix=f"{threads}thr-", dir=workdir))
    cg = ca.CodeGenerator(f"{name}.c", dict(CODEGEN_OPTIONS))
    cg.add(f)
    cg.generate(str(out) + "/")
    t2 = time.perf_counter()
    committed = loader.generated_dir() / f"{name}.c"
    same = committed.is_file() and committed.read_bytes() == (out / f"{name}.c").read_bytes()
    info = {"build_s": t1 - t0, "codegen_s": t2 - t1, "compile_s": 0.0, "c_equals_generated": same}
    if not compile_it:
        return None, info
    cc = loader.compiler()
    if cc is None:
        raise RuntimeError("no C compiler: the batch benchmark needs one")
    so = out / f"{name}.so"
    subprocess.run(
        [cc, *loader.CFLAGS, "-o", str(so), str(out / f"{name}.c"), *loader.LIBS],
        check=True,
        capture_output=True,
        text=True,
    )
    info["compile_s"] = time.perf_counter() - t2
    return ca.external(name, str(so)), info


def max_diff(a: np.ndarray, b: np.ndarray) -> float:
    """Largest ``|a - b|``, equal entries (also equal infinities) counting zero, NaN infinite."""
    if a.shape != b.shape:
        return math.inf
    with np.errstate(invalid="ignore"):
        d = np.where(a == b, 0.0, np.abs(a - b))
    d = np.where(np.isnan(d), np.inf, d)
    return float(d.max()) if d.size else 0.0
