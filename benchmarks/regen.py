"""Derivation and regeneration time, by stage, from a clean cache.

Run as a separate process (``python benchmarks/regen.py OUT.json [--quick]``) so that no
SymPy derivation, registry build or compiled library of the parent is reused:
:func:`measure` spawns it with ``PENDGEN_GENERATED`` and ``PENDGEN_CACHE`` pointing at
fresh temporary folders. The worker

1. imports pendgen (timed: ``import``);
2. ``pendgen.build.regenerate.generate(tmp, timings=Timings())`` -- exactly what
   ``make regenerate`` does, into a temporary folder, never the repository's ``generated/``:
   ``derive`` (every model's Lagrangian mechanics in SymPy), ``translate`` (SymPy -> CasADi
   and the closed-loop construction, ``registry.build``), ``C generation`` (CasADi's code
   generator plus the gzipped serialized form, one stage in ``Timings.emit``);
3. ``pendgen.runtime.loader.compile_function`` for every function (the loader's ``CFLAGS``, one
   after the other as first loads would do) into the empty ``PENDGEN_CACHE``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["QUICK_NAMES", "measure", "worker"]

# The subset regenerated with --quick (the derivation of every model still runs).
QUICK_NAMES = [
    "rotary_plant_ode",
    "rotary_loop_plant",
    "rotary_inverse_map",
    "rotary_stsmc_controller",
]


def worker(out_json: Path, quick: bool) -> None:
    """The measurement itself (in a fresh process; see the module docstring)."""
    t0 = time.perf_counter()
    from pendgen.build import regenerate as rg
    from pendgen.runtime import loader

    t_import = time.perf_counter() - t0
    target = loader.generated_dir()  # PENDGEN_GENERATED: a fresh temporary folder
    target.mkdir(parents=True, exist_ok=True)
    timings = rg.Timings()
    t1 = time.perf_counter()
    manifest = rg.generate(target, names=QUICK_NAMES if quick else None, timings=timings)
    t_generate = time.perf_counter() - t1
    names = sorted(manifest["functions"])
    c_bytes = sum((target / f"{n}.c").stat().st_size for n in names)
    t2 = time.perf_counter()
    per_compile = {}
    for n in names:
        t = time.perf_counter()
        loader.compile_function(n)
        per_compile[n] = time.perf_counter() - t
    t_compile = time.perf_counter() - t2
    identical = None
    if not quick:
        committed = Path(rg.default_target())
        identical = not rg.compare(target, committed) if committed.is_dir() else None
    slowest = sorted(per_compile.items(), key=lambda kv: -kv[1])[:3]
    result = {
        "functions": len(names),
        "c_bytes": c_bytes,
        "import_s": t_import,
        "derive_s": timings.derive,
        "translate_s": timings.build,
        "c_generation_s": timings.emit,
        "generate_s": t_generate,
        "compile_s": t_compile,
        "compiled": loader.stats["compiled"],
        "slowest_compiles": [{"name": n, "s": s} for n, s in slowest],
        "slowest_builds": [
            {"name": n, "s": s}
            for n, s in sorted(timings.per_function.items(), key=lambda kv: -kv[1])[:3]
        ],
        "identical_to_committed": identical,
        "cflags": list(loader.CFLAGS),
    }
    out_json.write_text(json.dumps(result, indent=1))


def measure(quick: bool = False) -> dict:
    """Run :func:`worker` in a fresh interpreter with empty temporary folders."""
    with tempfile.TemporaryDirectory(prefix="pendgen-bench-regen-") as tmp:
        tmp_path = Path(tmp)
        env = dict(os.environ)
        env["PENDGEN_GENERATED"] = str(tmp_path / "generated")
        env["PENDGEN_CACHE"] = str(tmp_path / "cache")
        env.pop("PENDGEN_NO_COMPILE", None)
        out = tmp_path / "regen.json"
        cmd = [sys.executable, str(Path(__file__).resolve()), str(out)]
        if quick:
            cmd.append("--quick")
        t0 = time.perf_counter()
        subprocess.run(cmd, env=env, check=True)
        wall = time.perf_counter() - t0
        result = json.loads(out.read_text())
    result["process_wall_s"] = wall
    result["quick"] = quick
    return result


if __name__ == "__main__":
    worker(Path(sys.argv[1]), "--quick" in sys.argv[2:])
