"""Cost of one call: exported C in a C timing loop, ``pendgen.load`` from Python, op counts.

* **C**: ``pendgen.runtime.export_c.export(NAME, DIR)`` writes the standalone C of a
  generated function; :data:`TIMING_MAIN` (a small C main) reads the inputs from stdin,
  calls ``NAME`` in a loop timed with ``clock_gettime(CLOCK_MONOTONIC)`` -- the batch size
  doubled until one batch takes >= 20 ms, then ``repeats`` batches -- and prints ns per
  call of each batch and the outputs once. Each batch is also timed with
  ``CLOCK_PROCESS_CPUTIME_ID`` (CPU time of the process): on a shared machine the wall
  time includes the time the process waited for a core, the CPU time does not. Built with
  ``gcc -std=c99 -O2`` (the exported Makefile's flags); the function lives in its own
  translation unit, so the calls cannot be hoisted or folded away.
* **Python**: ``f = pendgen.load(NAME)`` (compiled C), ``f(*args)`` with NumPy arrays (what
  a user writes), and the same through ``f.buffer()`` (CasADi's ``FunctionBuffer``: bound
  NumPy memory, no conversion).
* **Operation count**: see :func:`op_count`.
"""

from __future__ import annotations

import collections
import statistics
import subprocess
import timeit
from pathlib import Path

import casadi as ca
import numpy as np

from pendgen.runtime.export_c import export

__all__ = [
    "TIMING_MAIN",
    "c_timing",
    "python_timing",
    "op_count",
    "step_breakdown",
    "NON_ARITHMETIC",
]

TIMING_MAIN = r"""/* bench_main.c: ns per call of NAME (written by benchmarks/percall.py). */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "NAME.h"

#define N_IN N_IN_VALUES_
#define N_OUT N_OUT_VALUES_

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv) {
  static double in[N_IN + 1], out[N_OUT + 1];
  static const casadi_real *arg[NAME_SZ_ARG + 1];
  static casadi_real *res[NAME_SZ_RES + 1];
  static casadi_int iw[NAME_SZ_IW + 1];
  static casadi_real w[NAME_SZ_W + 1];
  static const int in_sizes[] = {IN_SIZES_};
  static const int out_sizes[] = {OUT_SIZES_};
  int repeats = argc > 1 ? atoi(argv[1]) : 5;
  struct timespec c0, c1;
  int i, k, r;
  long n, j;
  volatile double sink = 0;
  for (i = 0; i < N_IN; ++i)
    if (scanf("%lf", &in[i]) != 1) { fprintf(stderr, "need %d inputs\n", N_IN); return 2; }
  for (i = 0, k = 0; i < NAME_SZ_ARG && i < (int)(sizeof in_sizes / sizeof *in_sizes); ++i) {
    arg[i] = in + k; k += in_sizes[i];
  }
  for (i = 0, k = 0; i < NAME_SZ_RES && i < (int)(sizeof out_sizes / sizeof *out_sizes); ++i) {
    res[i] = out + k; k += out_sizes[i];
  }
  NAME_incref();
  for (n = 1;; n *= 2) { /* calibrate: one batch >= 20 ms */
    double t0 = now();
    for (j = 0; j < n; ++j) { NAME(arg, res, iw, w, 0); sink += out[0]; }
    if (now() - t0 >= 0.02) break;
  }
  for (r = 0; r < repeats; ++r) {
    double t0 = now(), t1;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c0);
    for (j = 0; j < n; ++j) { NAME(arg, res, iw, w, 0); sink += out[0]; }
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c1);
    t1 = now();
    printf("ns %.3f\n", 1e9 * (t1 - t0) / n);
    printf("cpu %.3f\n", (1e9 * (c1.tv_sec - c0.tv_sec) + (c1.tv_nsec - c0.tv_nsec)) / n);
  }
  printf("calls %ld\n", n);
  printf("out");
  for (i = 0; i < N_OUT; ++i) printf(" %.17g", out[i]);
  printf("\n");
  NAME_decref();
  return sink == 12345.678; /* never true; keeps sink alive */
}
"""


def _flat(args: list[np.ndarray]) -> np.ndarray:
    return np.concatenate([np.asarray(a, float).ravel(order="F") for a in args])


def _max_diff(a: np.ndarray, b: np.ndarray) -> float:
    """Largest ``|a - b|``; equal entries (equal infinities too) count zero, NaN infinite."""
    if a.shape != b.shape:
        return float("inf")
    with np.errstate(invalid="ignore"):
        d = np.where(a == b, 0.0, np.abs(a - b))
    return float(np.where(np.isnan(d), np.inf, d).max()) if d.size else 0.0


def c_timing(
    name: str,
    f: ca.Function,
    args: list[np.ndarray],
    workdir: Path,
    repeats: int = 5,
    cc: str = "gcc",
) -> dict:
    """Median ns per call of the exported C of ``name`` at inputs ``args``.

    Also checks that the C program's outputs equal ``f(*args)`` (the loaded function),
    returned as ``max_abs_diff_vs_load``.
    """
    out = workdir / name
    export(name, out)
    in_sizes = [f.nnz_in(i) for i in range(f.n_in())]
    out_sizes = [f.nnz_out(i) for i in range(f.n_out())]
    src = (
        TIMING_MAIN.replace("N_IN_VALUES_", str(sum(in_sizes)))
        .replace("N_OUT_VALUES_", str(sum(out_sizes)))
        .replace("IN_SIZES_", ", ".join(map(str, in_sizes)))
        .replace("OUT_SIZES_", ", ".join(map(str, out_sizes)))
        .replace("NAME", name)
    )
    (out / "bench_main.c").write_text(src)
    exe = out / "bench_timing"
    subprocess.run(
        [
            cc,
            "-std=c99",
            "-O2",
            "-o",
            str(exe),
            str(out / "bench_main.c"),
            str(out / f"{name}.c"),
            "-lm",
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    stdin = " ".join(repr(float(v)) for v in _flat(args))
    proc = subprocess.run(
        [str(exe), str(repeats)], input=stdin, capture_output=True, text=True, check=True
    )
    ns, cpu, calls, outs = [], [], 0, []
    for line in proc.stdout.splitlines():
        key, *vals = line.split()
        if key == "ns":
            ns.append(float(vals[0]))
        elif key == "cpu":
            cpu.append(float(vals[0]))
        elif key == "calls":
            calls = int(vals[0])
        elif key == "out":
            outs = [float(v) for v in vals]
    res = f(*args)
    res = res if isinstance(res, tuple) else (res,)
    ref = _flat([np.asarray(r) for r in res])
    return {
        "ns_per_call": statistics.median(ns),
        "ns_all": ns,
        "cpu_ns_per_call": statistics.median(cpu),
        "cpu_ns_all": cpu,
        "calls_per_batch": calls,
        "repeats": repeats,
        "max_abs_diff_vs_load": _max_diff(np.array(outs), ref),
    }


def python_timing(f: ca.Function, args: list[np.ndarray], repeats: int = 5) -> dict:
    """Median µs per call from Python: ``f(*args)`` and through ``f.buffer()``."""

    def timed(stmt) -> list[float]:
        n, _ = timeit.Timer(stmt).autorange()
        return [t / n * 1e6 for t in timeit.repeat(stmt, number=n, repeat=repeats)]

    direct = timed(lambda: f(*args))
    buf, trigger = f.buffer()
    ins = [np.array(a, dtype=float, order="F") for a in args]
    outs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
    for i, a in enumerate(ins):
        buf.set_arg(i, memoryview(a))
    for i, o in enumerate(outs):
        buf.set_res(i, memoryview(o))
    buffered = timed(trigger)
    return {
        "us_call": statistics.median(direct),
        "us_buffer": statistics.median(buffered),
        "repeats": repeats,
    }


# Instructions that move data rather than compute: inputs, outputs, constants, copies,
# slicing and concatenation.
NON_ARITHMETIC = frozenset(
    getattr(ca, n)
    for n in (
        "OP_INPUT",
        "OP_OUTPUT",
        "OP_CONST",
        "OP_PARAMETER",
        "OP_GETNONZEROS",
        "OP_GETNONZEROS_PARAM",
        "OP_SETNONZEROS",
        "OP_ADDNONZEROS",
        "OP_VERTCAT",
        "OP_HORZCAT",
        "OP_DIAGCAT",
        "OP_VERTSPLIT",
        "OP_HORZSPLIT",
        "OP_DIAGSPLIT",
        "OP_RESHAPE",
        "OP_TRANSPOSE",
        "OP_ASSIGN",
        "OP_SUBREF",
        "OP_SUBASSIGN",
        "OP_PROJECT",
        "OP_CALL",
    )
    if hasattr(ca, n)
)
_OPNAMES = {getattr(ca, n): n[3:].lower() for n in dir(ca) if n.startswith("OP_")}


def op_count(f: ca.Function) -> dict:
    """CasADi operation count of one evaluation of ``f`` (a floor on its work).

    * An SX function (the model functions and, since it is one expression, the loop step):
      ``n_instructions()`` (its whole algorithm), the arithmetic ones among them (without
      inputs, outputs and constants) and ``by_op``, the arithmetic ones by operation.
    * An MX function: every instruction of its algorithm; a call of an SX function counts
      the callee's arithmetic operations (as many times as it is called, recursively for MX
      callees); an elementwise MX operation counts the number of entries it produces
      (``x + h/2 k1`` on the 11 plant states is 11 operations); linear solves count one
      each (a 3x3 QR is ~50 flops, not included). Data movement (slices, concatenations,
      copies) is not counted.
    """
    if f.is_a("SXFunction"):
        ops = collections.Counter(f.instruction_id(k) for k in range(f.n_instructions()))
        arith = {k: v for k, v in ops.items() if k not in NON_ARITHMETIC}
        by_op = {_OPNAMES.get(k, str(k)): v for k, v in sorted(arith.items(), key=lambda i: -i[1])}
        return {
            "kind": "SX",
            "instructions": f.n_instructions(),
            "arithmetic": sum(arith.values()),
            "by_op": by_op,
            "calls": {},
        }
    total = 0
    calls: dict[str, dict] = {}
    own = 0
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        if op == ca.OP_CALL:
            g = f.instruction_MX(k).which_function()
            sub = op_count(g)
            entry = calls.setdefault(g.name(), {"n": 0, "arithmetic": sub["arithmetic"]})
            entry["n"] += 1
            total += sub["arithmetic"]
        elif op not in NON_ARITHMETIC:
            nnz = f.instruction_MX(k).nnz()
            own += nnz if _OPNAMES.get(op) != "solve" else 1
    return {
        "kind": "MX",
        "instructions": f.n_instructions(),
        "arithmetic": total + own,
        "mx_level": own,
        "calls": calls,
    }


def step_breakdown(system: str, controller: str) -> dict:
    """Where the operations of ``<system>_<controller>_step`` go.

    Each part of the sample as a function of its own (SX, CSE on): the encoder model, the
    controller, the inverse map and one evaluation of the plant (``<system>_loop_plant``,
    called once per Runge-Kutta stage, ``len(RK_A) N_SUB`` times), with its arithmetic
    operation count and how often the step evaluates it. ``parts_sum`` is what the step
    would cost with every part evaluated separately; the step itself (one SX expression)
    counts ``step``; ``shared`` is the difference: subexpressions the step evaluates once
    for several parts (the parameter-only terms of the plant, the same angle's sine in
    several stages, ...) and the glue (stage combinations, saturation, fall check, metrics)
    on top of the parts. The plant row also splits into its mass matrix and forcing (the
    polynomial form the ODE uses; a part of it, the parameter-only coefficients, is shared
    between the stages in the step) and the ``L D L^T`` solve (of a dense symbolic matrix:
    the plant's zeros make the real one a little cheaper).
    """
    from pendgen.build import closed_loop as cl
    from pendgen.build.controllers import controller_function
    from pendgen.build.functions import _context, ldl_solve
    from pendgen.core.loop import N_SUB, RK_A, SCENARIO_ENTRIES
    from pendgen.core.registry import get_system

    lay = cl.layout(system)
    xa = ca.SX.sym("xa", lay.nxa)
    sens = ca.SX.sym("sens", lay.nsens)
    pn = ca.SX.sym("pn", len(lay.p))
    cv = ca.SX.sym("c", len(SCENARIO_ENTRIES))
    c = {n: cv[i] for i, n in enumerate(SCENARIO_ENTRIES)}
    y, sn = cl.encoder_sensor(system, xa, sens, pn, c)
    enc = ca.Function("enc", [xa, sens, pn, cv], [y, sn], {"cse": True})
    ctx = _context(get_system(system).plant_model)
    Mp, Fp = ctx.MF_poly
    mf = ca.Function("mf", [ctx.x, ctx.u, ctx.p], [Mp, Fp], {"cse": True})
    M = ca.SX.sym("M", Mp.shape[0], Mp.shape[1])
    F = ca.SX.sym("F", Fp.shape[0])
    solve = ca.Function("ldl", [M, F], [ldl_solve(M, F)], {"cse": True})
    step = cl.step_function(system, controller)
    n_plant = len(RK_A) * N_SUB
    parts = {
        "loop_plant": (cl.plant_function(system), n_plant),
        "  of which mass matrix and forcing": (mf, n_plant),
        "  of which L D L^T solve": (solve, n_plant),
        "encoder_sensor": (enc, 1),
        "controller": (controller_function(system, controller), 1),
        "inverse_map": (cl.inverse_map_function(system), 1),
    }
    rows = {k: {"ops": op_count(f)["arithmetic"], "n": n} for k, (f, n) in parts.items()}
    total = sum(r["ops"] * r["n"] for k, r in rows.items() if not k.startswith(" "))
    ops = op_count(step)
    return {
        "parts": rows,
        "parts_sum": total,
        "step": ops["arithmetic"],
        "shared": total - ops["arithmetic"],
        "by_op": ops["by_op"],
        "n_sub": N_SUB,
    }
