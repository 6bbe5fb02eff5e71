"""``pendgen export-c --target dsp``: the controller side of one sample as one C99 step.

The export of ``(system, controller)`` is a folder with

* ``<prefix>.c``: CasADi's C code generator output of the committed
  ``<system>_<controller>_dsp_step`` (deserialized from ``generated/``; ``casadi_real`` is
  ``double`` or ``float``) followed by a generated wrapper: the ``const`` default
  configuration (nominal parameters, gains, encoder constants, from the TOML files),
  ``<prefix>_init``, ``<prefix>_step`` and ``<prefix>_step_disturbed``;
* ``<prefix>.h``: the API -- ``<prefix>_state`` (controller memory and CasADi's work
  array: no heap, no globals, any number of instances), ``<prefix>_config``;
* ``Makefile``: ``make`` builds ``lib<prefix>.a`` with ``-std=c99 -Wall -Wextra``,
  ``make shared`` a shared library, ``make stack`` prints gcc's ``-fstack-usage``;
* ``README.md``: the operation count of one step, state and stack sizes, how to retune.

The one edit to CasADi's text: ``(void)`` casts of the work arguments its generated
functions do not use (they all share one signature), so that ``-Wextra`` has nothing to say.
This module never imports SymPy; the configuration values come from the caller
(:func:`config_vector`).
"""

from __future__ import annotations

import collections
import gzip
import os
import re
import subprocess
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from pendgen.core import registry
from pendgen.core.errors import ArtifactError, InputError
from pendgen.core.gains import load_gains
from pendgen.core.outputs import staged_folder
from pendgen.core.params import Parameters, load_params
from pendgen.core.scenarios import load_scenario
from pendgen.runtime.gains import gain_names, gain_vector
from pendgen.runtime.loader import artifact, signature

__all__ = [
    "PRECISIONS",
    "DspExport",
    "prefix_of",
    "op_count",
    "dsp_c_code",
    "export_dsp",
    "config_vector",
]

PRECISIONS = {"double": "double", "single": "float"}
_REAL_SIZE = {"double": 8, "float": 4}
KIND = "dsp_step"
_NON_ARITHMETIC = frozenset(
    getattr(ca, n)
    for n in (
        "OP_INPUT", "OP_OUTPUT", "OP_CONST", "OP_PARAMETER", "OP_GETNONZEROS",
        "OP_GETNONZEROS_PARAM", "OP_SETNONZEROS", "OP_ADDNONZEROS", "OP_VERTCAT",
        "OP_HORZCAT", "OP_DIAGCAT", "OP_VERTSPLIT", "OP_HORZSPLIT", "OP_DIAGSPLIT",
        "OP_RESHAPE", "OP_TRANSPOSE", "OP_ASSIGN", "OP_SUBREF", "OP_SUBASSIGN",
        "OP_PROJECT", "OP_CALL",
    )
    if hasattr(ca, n)
)  # fmt: skip
# CasADi's internal functions and its release hook, whose arguments go partly unused.
_SIGNATURE = re.compile(
    r"^(static int casadi_f\d+\(const casadi_real\*\* arg, .*int mem\) \{)$", re.M
)
_RELEASE = re.compile(r"^(CASADI_SYMBOL_EXPORT void \w+_release\(int mem\) \{)$", re.M)


@dataclass(frozen=True)
class DspExport:
    """What :func:`export_dsp` wrote.

    Attributes
    ----------
    out : Path
        The folder.
    prefix : str
        C prefix of the API (``pendgen_rotary_stsmc``).
    function : str
        The generated CasADi function it contains.
    files : list of Path
    precision : str
        ``"double"`` or ``"single"``.
    ops : int
        Arithmetic operations of one step (CasADi's count, see :func:`op_count`).
    state_bytes : int
        ``sizeof(<prefix>_state)`` on a target with 8-byte pointers and ``long long``.
    stack_bytes : dict or None
        gcc ``-fstack-usage`` figures (``chain``, ``bound``), None without gcc.
    """

    out: Path
    prefix: str
    function: str
    files: list[Path]
    precision: str
    ops: int
    state_bytes: int
    stack_bytes: dict | None


def prefix_of(system: str, controller: str) -> str:
    """The C prefix of a DSP export: ``pendgen_<system>_<controller>``."""
    return "pendgen_" + registry.function_name(system, controller, KIND).removesuffix("_" + KIND)


def op_count(f: ca.Function) -> int:
    """Arithmetic operations of one evaluation of ``f``.

    SX: its arithmetic instructions; MX: each elementwise operation counts its entries, a
    linear solve one, a call the callee's count. Data movement is not counted.
    """
    if f.is_a("SXFunction"):
        ops = collections.Counter(f.instruction_id(k) for k in range(f.n_instructions()))
        return sum(v for k, v in ops.items() if k not in _NON_ARITHMETIC)
    total = 0
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        if op == ca.OP_CALL:
            total += op_count(f.instruction_MX(k).which_function())
        elif op == ca.OP_SOLVE:
            total += 1
        elif op not in _NON_ARITHMETIC:
            total += f.instruction_MX(k).nnz()
    return total


def _load_function(name: str) -> tuple[ca.Function, dict, dict]:
    a = artifact(name, "casadi")  # hashes and derivation sources checked
    path, data, entry, manifest = a.path, a.data, a.entry, a.manifest
    try:
        f = ca.Function.deserialize(gzip.decompress(data).decode())
    except (OSError, EOFError, UnicodeDecodeError, RuntimeError) as exc:
        raise ArtifactError(f"{path} cannot be deserialized ({exc})") from None
    return f, entry, manifest


def dsp_c_code(f: ca.Function, real: str) -> str:
    """CasADi's C of ``f`` with ``casadi_real = real``, unused work arguments cast to void."""
    with tempfile.TemporaryDirectory(prefix="pendgen-dsp-") as work:
        cg = ca.CodeGenerator(
            f"{f.name()}.c", {"with_header": False, "casadi_real": real, "with_mem": False}
        )
        cg.add(f)
        cg.generate(work + os.sep)
        text = (Path(work) / f"{f.name()}.c").read_text()
    text = _SIGNATURE.sub(r"\1\n  (void)arg; (void)res; (void)iw; (void)w; (void)mem;", text)
    return _RELEASE.sub(r"\1\n  (void)mem;", text)


def _c_number(v: float) -> str:
    text = repr(float(v))
    return text if any(ch in text for ch in ".en") else text + ".0"


def _header(prefix: str, fn: ca.Function, entry: dict, real: str, cfg_names: list[str]) -> str:
    P = prefix.upper()
    counts = entry["inputs"]["counts"]
    mem = entry["inputs"]["mem"]
    enum = ",\n".join(f"  {P}_CFG_{n} = {i}" for i, n in enumerate(cfg_names))
    cnt = "\n".join(f" *   counts[{i}]  {n}" for i, n in enumerate(counts))
    return f"""/* {prefix}.h -- the 1 kHz controller side of pendgen's {entry["doc"].split(":")[0]}.
 * Written by `pendgen export-c --target dsp`; C99, no heap, no globals, libm only.
 * Encoder counts (int32, zero at switch-on with the pendulum held upright):
{cnt}
 * Voltages out: volts[0..2] = u1 u2 u3 [V], saturated at +-V_max.
 */
#ifndef {P}_H
#define {P}_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {{
#endif

typedef {real} {prefix}_real;

#define {P}_N_COUNTS {len(counts)}
#define {P}_N_MEM {len(mem)}
#define {P}_N_CONFIG {len(cfg_names)}
#define {P}_SZ_IW {fn.sz_iw()}
#define {P}_SZ_W {fn.sz_w()}

/* Index of each configuration entry (nominal parameters [SI], gains, encoder constants). */
enum {{
{enum}
}};

typedef struct {{
  {prefix}_real v[{P}_N_CONFIG];
}} {prefix}_config;

/* One controller instance: its memory ({", ".join(mem)}) and CasADi's work array. */
typedef struct {{
  const {prefix}_config *cfg;
  {prefix}_real mem[{P}_N_MEM];
  long long iw[{P}_SZ_IW + 1];
  {prefix}_real w[{P}_SZ_W + 1];
}} {prefix}_state;

/* The configuration the export was made with (from the TOML parameter and gain files). */
extern const {prefix}_config {prefix}_default_config;

/* Reset st (memory zero, first sample not yet read); cfg NULL: the default configuration. */
void {prefix}_init({prefix}_state *st, const {prefix}_config *cfg);

/* One sample: counts in, saturated voltages out. Returns 0; 1 when the result is not finite
 * (volts set to 0, memory not advanced); -1 for a NULL pointer. */
int {prefix}_step({prefix}_state *st, const int32_t counts[], {prefix}_real volts[3]);

/* The same with d_w = [Fx, Fy, tau] added to the command before the inverse voltage map:
 * for software-in-the-loop tests of the simulation's matched disturbance; the robot
 * calls {prefix}_step (d_w = 0). */
int {prefix}_step_disturbed({prefix}_state *st, const int32_t counts[],
                      const {prefix}_real d_w[3], {prefix}_real volts[3]);

/* sizeof({prefix}_state), for callers that allocate it opaquely (ctypes, other languages). */
size_t {prefix}_state_size(void);

#ifdef __cplusplus
}} /* extern "C" */
#endif

#endif /* {P}_H */
"""


def _wrapper(prefix: str, fn: ca.Function, cfg: Mapping[str, float], source: str) -> str:
    P = prefix.upper()
    name = fn.name()
    rows = ",\n".join(f"  {_c_number(v)} /* {k} */" for k, v in cfg.items())
    return f"""
/* ---- {prefix}: the wrapper (written by pendgen export-c --target dsp) ---- */
#include <string.h>
#include "{prefix}.h"

/* {source} */
const {prefix}_config {prefix}_default_config = {{{{
{rows}
}}}};

void {prefix}_init({prefix}_state *st, const {prefix}_config *cfg) {{
  if (!st) return;
  memset(st, 0, sizeof(*st));
  st->cfg = cfg ? cfg : &{prefix}_default_config;
}}

int {prefix}_step_disturbed({prefix}_state *st, const int32_t counts[],
                      const {prefix}_real d_w[3], {prefix}_real volts[3]) {{
  const casadi_real *arg[{fn.sz_arg()}];
  casadi_real *res[{fn.sz_res()}];
  casadi_real cnt[{P}_N_COUNTS], mem_next[{P}_N_MEM], v[3];
  int i, finite = 1;
  if (!st || !st->cfg || !counts || !d_w || !volts) return -1;
  for (i = 0; i < {P}_N_COUNTS; ++i) cnt[i] = (casadi_real)counts[i];
  for (i = 0; i < {fn.sz_arg()}; ++i) arg[i] = 0;
  for (i = 0; i < {fn.sz_res()}; ++i) res[i] = 0;
  arg[0] = cnt;
  arg[1] = st->mem;
  arg[2] = st->cfg->v;
  arg[3] = d_w;
  res[0] = v;
  res[1] = mem_next;
  if ({name}(arg, res, (casadi_int *)st->iw, st->w, 0) != 0) finite = 0;
  for (i = 0; i < 3; ++i) finite = finite && isfinite(v[i]);
  for (i = 0; i < {P}_N_MEM; ++i) finite = finite && isfinite(mem_next[i]);
  if (!finite) {{
    for (i = 0; i < 3; ++i) volts[i] = 0;
    return 1;
  }}
  memcpy(st->mem, mem_next, sizeof(mem_next));
  for (i = 0; i < 3; ++i) volts[i] = v[i];
  return 0;
}}

int {prefix}_step({prefix}_state *st, const int32_t counts[], {prefix}_real volts[3]) {{
  static const {prefix}_real zero[3] = {{0, 0, 0}};  /* const: shared by every instance */
  return {prefix}_step_disturbed(st, counts, zero, volts);
}}

size_t {prefix}_state_size(void) {{ return sizeof({prefix}_state); }}
"""


def _makefile(prefix: str) -> str:
    return f"""# Builds lib{prefix}.a (C99, libm only). `make shared`: lib{prefix}.so; `make stack`:
# gcc's stack usage of every function of the step (-fstack-usage).
CC ?= cc
AR ?= ar
CFLAGS ?= -O2
WARN := -std=c99 -Wall -Wextra
# IEEE arithmetic as written: no fused multiply-add contraction (gcc's default in -std=c99
# mode anyway, even with -march=native; clang's default is "on"), no -ffast-math.
FP := -ffp-contract=off

lib{prefix}.a: {prefix}.o
\t$(AR) rcs $@ {prefix}.o

{prefix}.o: {prefix}.c {prefix}.h
\t$(CC) $(WARN) $(FP) $(CFLAGS) -c -o $@ {prefix}.c

shared: lib{prefix}.so

lib{prefix}.so: {prefix}.c {prefix}.h
\t$(CC) $(WARN) $(FP) $(CFLAGS) -fPIC -shared -o $@ {prefix}.c -lm

stack: {prefix}.c {prefix}.h
\t$(CC) $(WARN) $(FP) $(CFLAGS) -fstack-usage -c -o stack.o {prefix}.c && cat stack.su

clean:
\trm -f {prefix}.o lib{prefix}.a lib{prefix}.so stack.o stack.su

.PHONY: shared stack clean
"""


def _state_bytes(fn: ca.Function, n_mem: int, real_size: int) -> int:
    # cfg pointer, mem, iw (long long), w; every member 8-byte aligned on a 64-bit target.
    size = 8 + n_mem * real_size
    size = -(-size // 8) * 8 + 8 * (fn.sz_iw() + 1) + real_size * (fn.sz_w() + 1)
    return -(-size // 8) * 8


def _stack_usage(prefix: str, name: str, src: Path) -> dict | None:
    """Gcc ``-fstack-usage`` of the step: the main call chain and a bound (every frame)."""
    from pendgen.runtime.loader import compiler

    cc = compiler()
    if cc is None:
        return None
    with tempfile.TemporaryDirectory(prefix="pendgen-su-") as work:
        obj = Path(work) / f"{prefix}.o"
        proc = subprocess.run(
            [cc, "-std=c99", "-O2", "-fstack-usage", "-c", "-o", str(obj), str(src)],
            capture_output=True,
            text=True,
            cwd=work,
        )
        su = obj.with_suffix(".su")
        if proc.returncode != 0 or not su.is_file():
            return None
        frames = {}
        for line in su.read_text().splitlines():
            where, size, *_ = line.split("\t")
            frames[where.rsplit(":", 1)[-1]] = int(size)
    chain_names = [f"{prefix}_step", f"{prefix}_step_disturbed", name, f"{name}_f0"]
    chain = sum(frames.get(n, 0) for n in chain_names)
    callees = [v for k, v in frames.items() if k not in chain_names]
    return {
        "chain": chain + (max(callees) if callees else 0),
        "bound": sum(frames.values()),
        "frames": frames,
    }


def _readme(exp: dict) -> str:
    su = exp["stack"]
    if su is None:
        stack = "not measured (no C compiler at export time); `make stack` prints it."
    else:
        stack = (
            f"{su['chain']} bytes on the main call chain (`{exp['prefix']}_step` -> CasADi's "
            f"entry -> its largest callee), at most {su['bound']} bytes (every frame of the "
            f"file added up); measured with gcc -O2 -fstack-usage at export; `make stack` "
            f"prints it for your compiler."
        )
    cfg = "\n".join(f"| {i} | `{k}` | {v!r} |" for i, (k, v) in enumerate(exp["cfg"].items()))
    return f"""# {exp["prefix"]} -- the 1 kHz controller side as one C99 step

`{exp["system"]}` pendulum, `{exp["controller"]}` controller, `{exp["precision"]}`
precision (`{exp["prefix"]}_real` = `{exp["real"]}`). Generated by pendgen
{exp["pendgen_version"]} from `{exp["function"]}` in `generated/` (CasADi
{exp["casadi_version"]}); C99, no heap, no globals, no dependency but libm.

One call of `{exp["prefix"]}_step` does what pendgen's `encoders` closed loop does between
two samples: pendulum angle(s) and wheel angles from the encoder counts, rates by backward
differences through a first-order low-pass (f_cut), the pose by dead reckoning through the
derived wheel kinematics, the controller (with its memory), the inverse voltage map (23)
and the saturation at +-V_max.

```c
#include "{exp["prefix"]}.h"
static {exp["prefix"]}_state ctl;            /* one per controller instance */
{exp["prefix"]}_init(&ctl, NULL);            /* NULL: the default configuration below */
/* every 1 ms: */
int32_t counts[{len(exp["counts"])}];  /* {", ".join(exp["counts"])} */
{exp["prefix"]}_real volts[3];
if ({exp["prefix"]}_step(&ctl, counts, volts) != 0) {{ /* not finite: volts are 0 */ }}
```

Build: `make` (lib{exp["prefix"]}.a, `-std=c99 -Wall -Wextra`), `make shared`, `make stack`.

The step computes its voltages with the same operations, in the same order, as pendgen's
simulated loop (one shared CasADi function): compiled with IEEE double arithmetic as
written, it reproduces `pendgen.simulate(..., sensors="encoders")` bit for bit (`make sil`
in pendgen checks it over 10 s of every scenario). Keep it that way on the target: no
`-ffast-math`, no fused multiply-add contraction (the Makefile passes
`-ffp-contract=off`; for another compiler, its equivalent).

## Cost of one step

- operations: {exp["ops"]} arithmetic operations (CasADi's count of the step and the
  controller-side function it calls, the dead reckoning's two 3x3 solves written out;
  data movement not counted)
- state: `sizeof({exp["prefix"]}_state)` = {exp["state_bytes"]} bytes on a 64-bit target
  (memory: {len(exp["mem"])} reals, CasADi work array: {exp["sz_w"]} reals)
- stack: {stack}

## Configuration (`{exp["prefix"]}_default_config`)

{exp["source"]}

| index | entry | value |
| --- | --- | --- |
{cfg}

## Retuning

Do not edit the numbers above: change the parameter or gain TOML file and export again,
`pendgen export-c --target dsp --system {exp["system"]} --controller {exp["controller"]}
--out DIR --force [--params FILE] [--gains FILE]` (a change of the controller's structure
is `pendgen regenerate` first). A second configuration can also be passed to
`{exp["prefix"]}_init` at run time (same entries, in this order).
"""


def _check_target(out: Path, force: bool) -> None:
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise InputError(f"{out}: folder exists and is not empty (use --force to replace it)")


def config_vector(
    system: str,
    controller: str,
    *,
    params: str | Path | Parameters | Mapping | None = None,
    gains: str | Path | Mapping | None = None,
) -> dict[str, float]:
    """The ``cfg`` entries of the DSP step, by name and in order, as the simulator has them.

    Parameters
    ----------
    system, controller : str
        Registered names.
    params : path, dict or Parameters, optional
        The controller's nominal parameters (:func:`pendgen.core.params.load_params`).
    gains : path or dict, optional
        The gain file (:func:`pendgen.core.gains.load_gains`); the LQR gain is computed from
        it and ``params`` as in the simulation (:func:`pendgen.runtime.gains.gain_vector`).

    Returns
    -------
    dict
        Nominal parameters (with ``V_max``), gains (with ``Ts``) and the encoder constants of
        the packaged scenarios (``f_cut``, ``pend_counts``, ``motor_counts``).
    """
    registry.check_names(system, [controller])
    names = signature(registry.function_name(system, controller, KIND))["inputs"]["cfg"]
    P = params if isinstance(params, Parameters) else load_params(system, params)
    G = load_gains(system, gains)
    c = load_scenario(system, "nominal")["c"]
    g = gain_vector(system, controller, G, P, Ts=c["Ts"])
    values = {**P.values, **c, **dict(zip(gain_names(system, controller), g, strict=True))}
    return {n: float(values[n]) for n in names}


def export_dsp(
    system: str,
    controller: str,
    out: str | Path,
    *,
    config: Mapping[str, float],
    precision: str = "double",
    force: bool = False,
    source: str = "",
) -> DspExport:
    """Write the DSP step of ``(system, controller)`` into folder ``out``.

    Parameters
    ----------
    system, controller : str
        Registered names.
    out : path
        The folder; written in a staging folder next to it and renamed into place.
    config : mapping
        The configuration entries by name, in the function's ``cfg`` order
        (:func:`config_vector`).
    precision : {"double", "single"}
    force : bool
        Replace an existing non-empty folder.
    source : str
        Where the configuration came from (one line, for the C comment and the README).

    Returns
    -------
    DspExport

    Raises
    ------
    InputError
        Unknown names or precision, an existing non-empty ``out`` without ``force``, a
        configuration whose entries differ from the function's, an unwritable ``out``.
    ArtifactError
        Stale or corrupt ``generated/``.
    """
    registry.check_names(system, [controller])
    real = PRECISIONS.get(precision)
    if real is None:
        raise InputError(f"unknown precision {precision!r}; expected double or single")
    out = Path(out)
    _check_target(out, force)
    name = registry.function_name(system, controller, KIND)
    fn, entry, manifest = _load_function(name)
    names = list(entry["inputs"]["cfg"])
    if list(config) != names:
        raise InputError(f"configuration entries {list(config)} differ from {name}'s {names}")
    prefix = prefix_of(system, controller)
    src = source or "configuration given to export_dsp"
    code = dsp_c_code(fn, real) + _wrapper(prefix, fn, config, src)
    header = _header(prefix, fn, entry, real, names)
    files = {
        f"{prefix}.c": code,
        f"{prefix}.h": header,
        "Makefile": _makefile(prefix),
    }
    with staged_folder(out, command="export-c --target dsp", force=True) as staging:
        try:
            for fname, text in files.items():
                (staging / fname).write_text(text)
            info = {
                "prefix": prefix,
                "system": system,
                "controller": controller,
                "precision": precision,
                "real": real,
                "function": name,
                "pendgen_version": manifest.get("pendgen_version", "?"),
                "casadi_version": manifest.get("casadi_version", "?"),
                "ops": op_count(fn),
                "state_bytes": _state_bytes(fn, len(entry["inputs"]["mem"]), _REAL_SIZE[real]),
                "stack": _stack_usage(prefix, name, staging / f"{prefix}.c"),
                "cfg": dict(config),
                "counts": list(entry["inputs"]["counts"]),
                "mem": list(entry["inputs"]["mem"]),
                "sz_w": fn.sz_w(),
                "source": src,
            }
            (staging / "README.md").write_text(_readme(info))
            os.chmod(staging, 0o755)
        except OSError as exc:
            raise InputError(f"cannot write {out}: {exc.strerror or exc}") from None
    return DspExport(
        out=out,
        prefix=prefix,
        function=name,
        files=[out / f for f in (*files, "README.md")],
        precision=precision,
        ops=info["ops"],
        state_bytes=info["state_bytes"],
        stack_bytes=info["stack"],
    )
