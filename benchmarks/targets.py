"""The speed targets of the batch engine (issue 12), each measured with its before figure.

* :func:`loop_cost`: ns per 1 ms sample of the metrics-only compiled loop on one core
  (``simulate_many(threads=1)``, runs that do not fall), wall and CPU time, beside the
  CasADi arithmetic operations per sample of that function and CPU ns per operation;
* :func:`outside_share`: the time of a ``pendgen.simulate`` call spent outside the
  compiled loop -- the call against its ``_chunk`` calls alone, through a
  ``Function.buffer`` on the same inputs and into a run-length output buffer;
* :func:`many_runs`: n runs x d s through ``simulate_many`` with per-run initial states,
  plant parameters and gains, on 1 and on 2 threads (bit-identity of the two checked);
* :func:`peak_memory`: the peak resident memory of a metrics-only batch of 100,000 runs,
  measured in a child process (``resource.getrusage`` max RSS) beside the same process's
  peak before the batch.

Times are the minimum over repeats (on a shared machine the minimum is the least
disturbed); CPU times are ``time.process_time`` of this process (both threads of the
two-thread batch count).
"""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
import time
from collections.abc import Callable
from types import SimpleNamespace

import numpy as np

import pendgen
from pendgen.core.gains import load_gains
from pendgen.core.params import load_params
from pendgen.core.scenarios import load_scenario
from pendgen.runtime.loader import load
from pendgen.sim.cases import resolve_cases

__all__ = [
    "BEFORE",
    "TARGETS",
    "per_run_cases",
    "loop_cost",
    "outside_share",
    "outside_share_in_child",
    "many_runs",
    "peak_memory",
]

#: Figures before this work: the issue's (make bench of the old engine) and, where the
#: engine of the previous session was measured by the lead on the idle machine, those.
BEFORE = {
    "ns_per_sample": "issue: 1,800-2,200 ns (4,116 ops, 0.44 ns/op); simulate_many 1 thread "
    "(lead, idle): 693 ns",
    "outside_pct": "issue: ~55 % (45-53 ms call, loop ~22 ms); make bench before the "
    "overhead pass (idle): 27 % (2.2 ms of 8.2 ms)",
    "runs_10k_s": "issue: 140.7 s (one gain set); simulate_many (lead, idle, 533 ns/sample "
    "on 2 threads): ~53 s",
    "speedup": "1.30x (lead, idle)",
    "memory_100k": "not measured",
    "python_control": "315x (issue)",
    "scipy": "133x (issue)",
}
TARGETS = {
    "ns_per_sample": "<= 600 ns",
    "outside_pct": "<= 10 %",
    "runs_10k_s": "<= 20 s",
    "speedup": ">= 1.8x",
    "memory_100k": "< 1 GiB",
    "python_control": ">= 1000x",
    "scipy": ">= 300x",
}


def _best(fn: Callable[[], object], repeats: int) -> tuple[float, float, object]:
    """Minimum wall and CPU time [s] of ``repeats`` calls of ``fn``, and its last result."""
    wall, cpu, out = [], [], None
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    return min(wall), min(cpu), out


def per_run_cases(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """Cases with everything per run: initial deviations, plant mass and length, gains.

    beta in +-0.2 rad, phi in +-0.3 rad, x and y in +-0.1 m (as the old batch benchmark);
    ``m``, ``l`` and the sliding gains ``k``, ``lambda``, ``W`` each 0.9-1.1 times the
    defaults, independently per run.
    """
    rng = np.random.default_rng(seed)
    P = load_params("rotary")
    G = load_gains("rotary")["stsmc"]
    lo = np.array([-0.2, -0.3, -0.1, -0.1])
    draws = rng.uniform(lo, -lo, size=(n, 4))
    cases = {q: draws[:, i] for i, q in enumerate(("beta", "phi", "x", "y"))}
    for k, base in (("m", P["m"]), ("l", P["l"])):
        cases[k] = base * rng.uniform(0.9, 1.1, n)
    for k in ("k", "lambda", "W"):
        cases[k] = G[k] * rng.uniform(0.9, 1.1, n)
    return cases


def _ops() -> int:
    """CasADi arithmetic operations per sample of the timed ``rotary_stsmc_run``.

    Its SX callee (the ``mapaccum`` of 4-sample blocks) over the chunk's samples: the
    metrics-only step, without the per-sample output of ``rotary_stsmc_step``.
    """
    import percall

    from pendgen.core.loop import CHUNK

    ops = percall.op_count(load("rotary_stsmc_run", compiled=False))
    return round(sum(c["n"] * c["arithmetic"] for c in ops["calls"].values()) / CHUNK)


def loop_cost(*, runs: int, duration: float, repeats: int) -> dict:
    """ns per sample of the metrics-only loop on one thread, with the operation count."""
    cases = {"beta": np.linspace(-0.05, 0.05, runs)}  # none falls: every sample is run

    def go():
        return pendgen.simulate_many(
            "rotary", "stsmc", cases, scenario="nominal", duration=duration, threads=1
        )

    go()  # load and compile outside the timing
    wall, cpu, r = _best(go, repeats)
    samples = runs * round(duration / 1e-3)
    ops = _ops()
    return {
        "runs": runs,
        "duration_s": duration,
        "fell": int(r.fell.sum()),
        "ns_per_sample": 1e9 * wall / samples,
        "cpu_ns_per_sample": 1e9 * cpu / samples,
        "ops": ops,
        "cpu_ns_per_op": 1e9 * cpu / samples / ops,
        "how": "simulate_many(threads=1), the _run function, min of repeats",
    }


def outside_share(*, duration: float, repeats: int) -> dict:
    """Share of a ``pendgen.simulate`` call spent outside the compiled loop.

    The compiled part alone is the same ``_chunk`` calls on the same inputs through a
    ``Function.buffer``, writing the per-sample outputs as ``simulate`` must: into a fresh
    buffer of the whole run (each chunk its rows). The older reference, every chunk
    writing one reused 1 s buffer (which stays in cache), is measured beside it. The three
    are timed in turn, in a shuffled order each round (``repeats`` rounds, at least 200: ~3 s), so
    that a slower phase of a shared machine falls on all of them and none always follows
    the same one; the minimum of each is taken (``outside_pct``). Beside it the typical
    call: the median over the rounds of ``1 - loop / simulate``, the two timed within the
    same round (``outside_pct_typical``).
    """
    kw = {"scenario": "disturbance", "duration": duration}
    sc = load_scenario("rotary", "disturbance")
    rc = resolve_cases(
        "rotary",
        "stsmc",
        {},
        x0=sc["x0"],
        c=dict(sc["c"], sensors=0.0),
        params=load_params("rotary"),
        nominal=None,
        gains=load_gains("rotary"),
    )
    f = load("rotary_stsmc_chunk")
    buf, trigger = f.buffer()
    S = [rc.S0[0].copy(), np.empty_like(rc.S0[0])]
    ny = f.nnz_out(1)
    ins = [rc.p[0].copy(), rc.pn[0].copy(), rc.gains[0].copy(), rc.c[0].copy()]
    for i, a in enumerate(ins, start=1):
        buf.set_arg(i, memoryview(a))
    n_chunks = round(duration)
    kept: dict[str, list] = {"loop": [], "simulate": []}

    def keep(name: str, x) -> None:
        """The last two results of each stay alive, as a caller's would (each its own)."""
        kept[name].append(x)
        del kept[name][:-2]

    def run_buffer() -> None:
        Y = np.empty(n_chunks * ny)
        for k in range(n_chunks):
            buf.set_arg(0, memoryview(S[k % 2]))
            buf.set_res(0, memoryview(S[(k + 1) % 2]))
            buf.set_res(1, memoryview(Y[k * ny : (k + 1) * ny]))
            trigger()
        keep("loop", Y)

    one = np.empty(ny)

    def reused_buffer() -> None:
        buf.set_res(1, memoryview(one))
        for k in range(n_chunks):
            buf.set_arg(0, memoryview(S[k % 2]))
            buf.set_res(0, memoryview(S[(k + 1) % 2]))
            trigger()

    def sim() -> None:
        keep("simulate", pendgen.simulate("rotary", "stsmc", **kw))

    fns = {"simulate": sim, "loop": run_buffer, "loop_reused": reused_buffer}
    wall: dict[str, list[float]] = {k: [] for k in fns}
    cpu: dict[str, list[float]] = {k: [] for k in fns}
    for fn in fns.values():
        fn()  # load and compile outside the timing
    order = list(fns.items())
    rng = random.Random(0)
    for _ in range(max(repeats, 200)):
        rng.shuffle(order)  # a call after another of them finds the caches that one left
        for name, fn in order:
            w0, c0 = time.perf_counter(), time.process_time()
            fn()
            wall[name].append(time.perf_counter() - w0)
            cpu[name].append(time.process_time() - c0)
    w = {k: min(v) for k, v in wall.items()}
    c = {k: min(v) for k, v in cpu.items()}
    return {
        "duration_s": duration,
        "simulate_s": w["simulate"],
        "simulate_cpu_s": c["simulate"],
        "loop_s": w["loop"],
        "loop_cpu_s": c["loop"],
        "outside_pct": 100 * (1 - w["loop"] / w["simulate"]),
        "outside_pct_typical": 100
        * float(np.median(1 - np.array(wall["loop"]) / np.array(wall["simulate"]))),
        "outside_cpu_pct": 100 * (1 - c["loop"] / c["simulate"]),
        "loop_reused_buffer_s": w["loop_reused"],
        "outside_pct_vs_reused_buffer": 100 * (1 - w["loop_reused"] / w["simulate"]),
        "how": "pendgen.simulate (disturbance) against its _chunk calls through "
        "Function.buffer into a fresh run-length output buffer (and, beside, into one reused "
        "1 s buffer), timed in turn in shuffled order, min of rounds (typical: median of "
        "the per-round shares)",
    }


def outside_share_in_child(*, duration: float, repeats: int) -> dict:
    """:func:`outside_share` measured in a fresh process, as a user's script would call.

    The bench's own process holds the peers' modules and data (SymPy, SciPy,
    python-control; ~240 MB), which a ``simulate`` call of a user does not share its
    caches with; the figure of this process is measured beside it by the caller.
    """
    from pathlib import Path

    here = str(Path(__file__).resolve().parent)
    code = (
        f"import json, sys; sys.path.insert(0, {here!r}); import targets; "
        f"print(json.dumps(targets.outside_share(duration={duration!r}, repeats={repeats!r})))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"outside-share child failed:\n{r.stderr[-3000:]}")
    return json.loads(r.stdout.splitlines()[-1]) | {"process": "a fresh child process"}


def _same(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return bool(np.array_equal(a, b, equal_nan=True))


def many_runs(*, runs: int, duration: float, repeats: int = 1, pieces: int = 8) -> dict:
    """``runs`` runs x ``duration`` s with per-run everything, 1 and 2 threads.

    The runs go in ``pieces`` consecutive slices, each run on 1 thread and then on 2 (the
    order alternating from slice to slice), and the times are summed: the speed of this
    shared machine drifts by tens of percent over a minute, and a 1-thread run in a slow
    minute against a 2-thread run in a fast one (or the reverse) measured 1.24x and 2.01x
    for the same code. Each slice pays its own drain of the batch at the end, so the
    2-thread figure is, if anything, pessimistic. ``repeats`` is unused (one pass of each).

    Beside the ratio of the sums, each slice's own ratio (its 1-thread and 2-thread runs
    seconds apart) and their median, and the CPU time per slice: a slice whose 2-thread
    CPU time jumps for the same work ran while the host slowed both cores, which the
    ratio of sums carries in full and the median of pairs does not.
    """
    cases = per_run_cases(runs)
    bounds = np.linspace(0, runs, pieces + 1).round().astype(int)
    wall = {1: 0.0, 2: 0.0}
    cpu = {1: 0.0, 2: 0.0}
    parts: dict[int, list] = {1: [], 2: []}
    slices: list[dict] = []
    pendgen.simulate_many("rotary", "stsmc", {"beta": [0.0] * 64}, duration=1.0)
    for k in range(pieces):
        piece = {name: v[bounds[k] : bounds[k + 1]] for name, v in cases.items()}
        this: dict = {}
        for threads in (1, 2) if k % 2 == 0 else (2, 1):
            w0, c0 = time.perf_counter(), time.process_time()
            r = pendgen.simulate_many(
                "rotary", "stsmc", piece, scenario="nominal", duration=duration, threads=threads
            )
            dw, dc = time.perf_counter() - w0, time.process_time() - c0
            wall[threads] += dw
            cpu[threads] += dc
            this[f"time_{threads}_s"], this[f"cpu_{threads}_s"] = dw, dc
            parts[threads].append(r)
        this["speedup"] = this["time_1_s"] / this["time_2_s"]
        this["cpu_ratio"] = this["cpu_2_s"] / this["cpu_1_s"]
        slices.append(this)
    out = {f"threads_{t}": {"time_s": wall[t], "cpu_s": cpu[t]} for t in (1, 2)}

    def joined(rs: list) -> SimpleNamespace:
        def cat(get):
            return np.concatenate([get(r) for r in rs])

        metrics = {
            g: {q: cat(lambda r, g=g, q=q: r.metrics[g][q]) for q in rs[0].metrics[g]}
            for g in ("max_abs", "max_deviation", "steady_state_range", "settling_time",
                      "chattering")
        }  # fmt: skip
        metrics["control_effort"] = cat(lambda r: r.metrics["control_effort"])
        return SimpleNamespace(
            fell=cat(lambda r: r.fell), t_fall=cat(lambda r: r.t_fall), metrics=metrics
        )

    res = {t: joined(parts[t]) for t in (1, 2)}
    one, two = res[1], res[2]
    identical = _same(one.fell, two.fell) and _same(one.t_fall, two.t_fall)
    for group in ("max_abs", "max_deviation", "steady_state_range", "settling_time", "chattering"):
        for k in one.metrics[group]:
            identical &= _same(one.metrics[group][k], two.metrics[group][k])
    identical &= _same(one.metrics["control_effort"], two.metrics["control_effort"])
    samples = runs * round(duration / 1e-3)
    t1, t2 = out["threads_1"]["time_s"], out["threads_2"]["time_s"]
    return {
        "runs": runs,
        "duration_s": duration,
        "per_run": sorted(cases),
        "pieces": pieces,
        "fell": int(one.fell.sum()),
        **out,
        "speedup": t1 / t2,
        "slices": slices,
        "speedup_median_of_slices": float(np.median([x["speedup"] for x in slices])),
        "cpu_ratio_median_of_slices": float(np.median([x["cpu_ratio"] for x in slices])),
        "ns_per_sample_2_threads": 1e9 * t2 / samples,
        "bit_identical_1_vs_2_threads": bool(identical),
        "cpus": os.cpu_count(),
    }


_CEILING_CHILD = r"""
import sys, time
sys.path.insert(0, {here!r})
import pendgen, targets
cases = targets.per_run_cases({runs})
pendgen.simulate_many("rotary", "stsmc", {{"beta": [0.0]}}, duration=1.0, threads=1)
sys.stdout.write("ready\n"); sys.stdout.flush(); sys.stdin.readline()  # start together
t = time.perf_counter()
pendgen.simulate_many("rotary", "stsmc", cases, duration={duration!r}, threads=1)
print(time.perf_counter() - t)
"""


def two_process_ceiling(*, runs: int, duration: float, rounds: int = 3) -> dict:
    """What two cores of this machine give at best: the same 1-thread batch in one process
    alone, then in two processes at once (started together), in turn ``rounds`` times.

    Two processes share nothing but the hardware, so ``2 x alone / together`` is the
    speedup no threading of the same work can pass here; the 2-thread figure of
    :func:`many_runs` is read against it.
    """
    from pathlib import Path

    code = _CEILING_CHILD.format(
        here=str(Path(__file__).resolve().parent), runs=runs, duration=duration
    )

    def together(k: int) -> list[float]:
        ps = [
            subprocess.Popen(
                [sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                text=True,
            )
            for _ in range(k)
        ]  # fmt: skip
        for p in ps:  # all imported and compiled before any starts
            assert p.stdout is not None and p.stdout.readline().strip() == "ready"
        for p in ps:
            assert p.stdin is not None
            p.stdin.write("go\n")
            p.stdin.flush()
        return [float(p.communicate()[0].split()[-1]) for p in ps]

    alone, pair = [], []
    for _ in range(rounds):
        alone += together(1)
        pair.append(max(together(2)))
    ratios = [2 * a / b for a, b in zip(alone, pair, strict=True)]
    return {
        "runs": runs,
        "duration_s": duration,
        "alone_s": alone,
        "two_at_once_s": pair,
        "ceiling": float(np.median(ratios)),
        "ceilings": ratios,
    }


_CHILD = r"""
import json, resource, sys, time
sys.path.insert(0, {here!r})
import numpy as np
import pendgen
from targets import per_run_cases
n, duration = {runs}, {duration}
pendgen.simulate_many("rotary", "stsmc", {{"beta": [0.0] * 64}}, duration=1.0)
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
cases = per_run_cases(n)
t0 = time.perf_counter()
r = pendgen.simulate_many("rotary", "stsmc", cases, duration=duration)
t = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({{"before_kib": before, "peak_kib": peak, "time_s": t, "n": r.n,
                  "fell": int(r.fell.sum())}}))
"""


def peak_memory(*, runs: int, duration: float) -> dict:
    """Peak RSS of a metrics-only ``simulate_many`` batch of ``runs`` runs, in a child."""
    from pathlib import Path

    here = str(Path(__file__).resolve().parent)
    code = _CHILD.format(here=here, runs=runs, duration=duration)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"memory child failed:\n{r.stderr[-3000:]}")
    d = json.loads(r.stdout.splitlines()[-1])
    return {
        "runs": d["n"],
        "duration_s": duration,
        "fell": d["fell"],
        "time_s": d["time_s"],
        "peak_mib": d["peak_kib"] / 1024,
        "before_batch_mib": d["before_kib"] / 1024,
        "batch_mib": (d["peak_kib"] - d["before_kib"]) / 1024,
        "how": "child process, resource.getrusage(RUSAGE_SELF).ru_maxrss after the batch "
        "(and after loading, before it)",
    }
