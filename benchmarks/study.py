"""Study runner throughput: ``pendgen.sim.study.run_study`` on 1 and 2 local workers
against :func:`pendgen.simulate_many` in one process, the per-task scheduling cost, and an
estimate of a 10^6-run study on 64 cores.

The work is the Monte Carlo task of :mod:`pendgen.sim.robustness` (rotary, stsmc, nominal
scenario, 1 s runs, the pendulum length drawn within +-20 %), cut into tasks of
:data:`pendgen.sim.study.TASK_RUNS` runs. Per-task overhead is measured on a running
LocalCluster of 2 workers with no-op tasks (``submit`` -> result, 2 workers busy) and, for
the driver's share, with ``run_study(scheduler="sync")`` on no-op tasks (hashing and the
atomic task file).
"""

from __future__ import annotations

import logging
import math
import os
import tempfile
import time

import numpy as np

from pendgen.core.gains import load_gains
from pendgen.core.params import load_params
from pendgen.core.registry import check_names
from pendgen.sim.batch import simulate_many
from pendgen.sim.robustness import monte_carlo_task
from pendgen.sim.study import TASK_RUNS, run_study, split_runs

__all__ = ["noop_task", "measure"]


def noop_task(task: dict, seed) -> dict:
    """A task that does nothing: what scheduling and storing cost alone."""
    return {"i": task["i"]}


def _tasks(n: int, duration: float) -> tuple[list[dict], np.ndarray]:
    P = load_params("rotary")
    rng = np.random.default_rng(0)
    lengths = P["l"] * rng.uniform(0.8, 1.2, n)
    common = {
        "system": "rotary",
        "controller": "stsmc",
        "scenario": "nominal",
        "duration": duration,
        "params": {k: P[k] for k in check_names("rotary").param_keys},
        "gains": load_gains("rotary"),
    }
    tasks = [common | {"drawn": {"l": lengths[r].tolist()}} for r in split_runs(n)]
    return tasks, lengths


def _noop_overhead(n_tasks: int) -> dict:
    from dask.distributed import Client, LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None,
        silence_logs=logging.ERROR,
    ) as cluster, Client(cluster) as client:  # fmt: skip
        client.gather(client.map(noop_task, [{"i": -k} for k in range(20)], [None] * 20))
        t0 = time.perf_counter()
        futs = [client.submit(noop_task, {"i": k}, None, key=f"noop-{k}") for k in range(n_tasks)]
        client.gather(futs)
        batch = (time.perf_counter() - t0) / n_tasks
        lat = []
        for k in range(20):
            t0 = time.perf_counter()
            client.submit(noop_task, {"i": k}, None, key=f"rt-{k}").result()
            lat.append(time.perf_counter() - t0)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_study(noop_task, [{"i": k} for k in range(n_tasks)], out=tmp, scheduler="sync",
                  quiet=True)  # fmt: skip
        store = (time.perf_counter() - t0) / n_tasks
    return {
        "per_task_2_workers_s": batch,
        "round_trip_s": float(np.median(lat)),
        "driver_store_s": store,
    }


def measure(runs: int = 1024, duration: float = 1.0, noop_tasks: int = 400) -> dict:
    """Throughputs, overheads and the 10^6-run estimate (a dict, also for results.json)."""
    tasks, lengths = _tasks(runs, duration)
    res: dict = {
        "runs": runs,
        "duration_s": duration,
        "task_runs": TASK_RUNS,
        "tasks": len(tasks),
        "load_before": " ".join(f"{x:.1f}" for x in os.getloadavg()),
    }
    P = load_params("rotary")
    ref = None
    for threads, key in ((1, "one_process_1_thread"), (None, "one_process_2_threads")):
        t0 = time.perf_counter()
        b = simulate_many("rotary", "stsmc", {"l": lengths}, duration=duration, params=P,
                          nominal_params=P, threads=threads)  # fmt: skip
        dt = time.perf_counter() - t0
        res[key] = {"wall_s": dt, "runs_per_s": runs / dt}
        ref = b.fell if ref is None else ref
    t_task = TASK_RUNS / res["one_process_1_thread"]["runs_per_s"]
    for w in (1, 2):
        with tempfile.TemporaryDirectory() as tmp:
            st = run_study(monte_carlo_task, tasks, out=tmp, scheduler=f"local:{w}", quiet=True)
        fell = np.array([x for r in st.results for x in r["balanced"]]) == 0
        res[f"local_{w}"] = {
            "wall_s": st.wall_time,
            "runs_per_s": runs / st.wall_time,
            "agrees": bool(np.array_equal(fell, ref)),
        }
    oh = _noop_overhead(noop_tasks)
    res["overhead"] = oh
    per_task = 2 * oh["per_task_2_workers_s"] + oh["driver_store_s"]  # core-seconds per task
    res["overhead"]["per_task_core_s"] = per_task
    res["overhead"]["task_compute_s"] = t_task
    res["overhead"]["percent_of_task"] = 100 * per_task / t_task
    # 10^6 runs of this kind on 64 cores: the compute spread over the cores, each task's
    # overhead on its core, the driver's serial share (scheduler + store per task) as a
    # floor, plus one task of tail
    r_core = res["one_process_1_thread"]["runs_per_s"]
    n6, cores = 10**6, 64
    n_tasks = math.ceil(n6 / TASK_RUNS)
    compute = n6 / (cores * r_core)
    spread = compute + n_tasks * per_task / cores
    serial = n_tasks * (oh["per_task_2_workers_s"] + oh["driver_store_s"])
    res["estimate_1e6_on_64"] = {
        "tasks": n_tasks,
        "runs_per_core_s": r_core,
        "compute_s": compute,
        "driver_serial_s": serial,
        "wall_s": max(spread, serial) + t_task,
    }
    return res


def markdown(r: dict) -> str:
    """The section of results.md."""
    o, e = r["overhead"], r["estimate_1e6_on_64"]
    rows = [
        ("`simulate_many`, one process, 1 thread", r["one_process_1_thread"], "--"),
        ("`simulate_many`, one process, 2 threads", r["one_process_2_threads"], "--"),
        ("`run_study`, local, 1 worker", r["local_1"], r["local_1"]["agrees"]),
        ("`run_study`, local, 2 workers", r["local_2"], r["local_2"]["agrees"]),
    ]
    lines = [
        f"**5. Study runner** ({r['runs']} runs x {r['duration_s']:g} s, rotary/stsmc, "
        f"{r['tasks']} tasks of {r['task_runs']} runs; study times include the LocalCluster "
        f"start; load before: {r['load_before']})",
        "",
        "| how | wall | runs/s | same `fell` as one process |",
        "| --- | --- | --- | --- |",
    ]
    for name, v, ok in rows:
        lines.append(f"| {name} | {v['wall_s']:.2f} s | {v['runs_per_s']:.0f} | {ok} |")
    lines += [
        "",
        f"Per-task overhead: {1e3 * o['per_task_2_workers_s']:.2f} ms per no-op task with 2 "
        f"workers busy ({1e3 * o['round_trip_s']:.1f} ms one round trip), "
        f"{1e3 * o['driver_store_s']:.2f} ms to hash and store a task file; "
        f"{1e3 * o['per_task_core_s']:.1f} core-ms per task = {o['percent_of_task']:.2f} % of "
        f"a {o['task_compute_s']:.1f} s task. Estimate for 10^6 such runs on 64 cores: "
        f"{e['tasks']} tasks, {e['compute_s']:.0f} s of compute per core at "
        f"{e['runs_per_core_s']:.0f} runs/s/core, driver serial share "
        f"{e['driver_serial_s']:.0f} s: "
        f"about {e['wall_s'] / 60:.1f} min.",
        "",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    import json

    out = measure()
    print(json.dumps(out, indent=1))
    print(markdown(out))
