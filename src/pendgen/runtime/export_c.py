"""One generated function as standalone C99 (``pendgen export-c NAME --out DIR``).

Its command line is :mod:`pendgen.cli.export_c`.

DIR receives

* ``NAME.c`` and ``NAME.h``: the committed C of ``generated/`` (verified against the
  manifest). CasADi's generated C is self-contained -- it includes only ``<math.h>``
  (checked here) and needs no CasADi runtime or library;
* ``main.c``: a small program that evaluates the function at numbers given on the command
  line (or, with none, read from stdin) and prints each output on one line as
  ``name v1 v2 ...`` with ``%.17g``;
* ``Makefile`` (``make`` builds ``./NAME``) and ``README.md`` (the entries of every input
  and output, and how to call the function from your own C).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from pendgen.core.errors import ArtifactError, InputError
from pendgen.runtime.loader import artifact

__all__ = ["ALLOWED_INCLUDES", "export", "main_c"]

# Headers the exported C may include: the C99 standard library, nothing else.
ALLOWED_INCLUDES = frozenset(
    {"math.h", "string.h", "stdio.h", "stdlib.h", "stddef.h", "float.h", "stdint.h"}
)
_INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]', re.M)


def _c_string(s: str) -> str:
    body = s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return f'"{body}"'


def _describe(name: str, entries: list[str], shape: list[int]) -> str:
    """One usage line: a vector's entries, or a matrix's row and column names."""
    rows, cols = shape
    if cols == 1:
        return f"  {name}: {' '.join(entries)}"
    row_names = [e.split(",", 1)[0] for e in entries[:rows]]
    col_names = [entries[j * rows].split(",", 1)[1] for j in range(cols)]
    return (
        f"  {name} [{rows}x{cols}, column-major]: rows {' '.join(row_names)}; "
        f"columns {' '.join(col_names)}"
    )


def main_c(name: str, entry: dict) -> str:
    """The source of ``main.c`` for function ``name`` with manifest entry ``entry``."""
    from pendgen.runtime.loader import expand_entries

    ins = {k: expand_entries(v) for k, v in entry["inputs"].items()}
    outs = {k: expand_entries(v) for k, v in entry["outputs"].items()}
    n_in = sum(len(v) for v in ins.values())
    n_out = sum(len(v) for v in outs.values())
    usage = [f"usage: {name} [{n_in} numbers | < file]", "inputs, in this order:"]
    for k, v in ins.items():
        usage.append(_describe(k, v, entry["shapes"][k]))
    usage.append("prints one line per output: name values... (%.17g)")
    for k, v in outs.items():
        usage.append(_describe(k, v, entry["shapes"][k]))
    usage_c = "\n".join(f"  {_c_string(line + chr(10))}" for line in usage)
    in_sizes = ", ".join(str(len(v)) for v in ins.values())
    out_sizes = ", ".join(str(len(v)) for v in outs.values())
    out_names = ", ".join(_c_string(k) for k in outs)
    return f"""/* main.c: evaluate {name} at numbers from the command line or stdin.
 * Written by `pendgen export-c {name}`; C99, needs only {name}.c/.h and libm.
 * Build: cc -std=c99 -O2 -o {name} main.c {name}.c -lm  (or: make)
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "{name}.h"

#define N_IN {len(ins)}
#define N_OUT {len(outs)}
#define N_IN_VALUES {n_in}
#define N_OUT_VALUES {n_out}

static const char *usage =
{usage_c};
static const int in_sizes[N_IN] = {{{in_sizes}}};
static const int out_sizes[N_OUT] = {{{out_sizes}}};
static const char *out_names[N_OUT] = {{{out_names}}};

static int parse(const char *text, double *value) {{
  char *end = NULL;
  *value = strtod(text, &end);
  return end != text && *end == '\\0';
}}

int main(int argc, char **argv) {{
  static double in[N_IN_VALUES + 1], out[N_OUT_VALUES + 1];
  static const casadi_real *arg[{name}_SZ_ARG + 1];
  static casadi_real *res[{name}_SZ_RES + 1];
  static casadi_int iw[{name}_SZ_IW + 1];
  static casadi_real w[{name}_SZ_W + 1];
  int n = 0, i, j, k, status;

  if (argc > 1 && (strcmp(argv[1], "-h") == 0 || strcmp(argv[1], "--help") == 0)) {{
    fputs(usage, stdout);
    return 0;
  }}
  if (argc > 1) {{
    for (i = 1; i < argc; ++i) {{
      if (n >= N_IN_VALUES) {{ n++; break; }}
      if (!parse(argv[i], &in[n])) {{
        fprintf(stderr, "{name}: not a number: %s\\n", argv[i]);
        return 2;
      }}
      n++;
    }}
  }} else {{
    char token[128];
    while (scanf("%127s", token) == 1) {{
      if (n >= N_IN_VALUES) {{ n++; break; }}
      if (!parse(token, &in[n])) {{
        fprintf(stderr, "{name}: not a number: %s\\n", token);
        return 2;
      }}
      n++;
    }}
  }}
  if (n != N_IN_VALUES) {{
    fprintf(stderr, "{name}: expected %d numbers, got %d%s\\n", N_IN_VALUES,
            n > N_IN_VALUES ? N_IN_VALUES + 1 : n, n > N_IN_VALUES ? " or more" : "");
    fputs(usage, stderr);
    return 2;
  }}
  for (i = 0, k = 0; i < N_IN; k += in_sizes[i], ++i) arg[i] = in + k;
  for (i = 0, k = 0; i < N_OUT; k += out_sizes[i], ++i) res[i] = out + k;

  {name}_incref();
  status = {name}(arg, res, iw, w, 0);
  {name}_decref();
  if (status != 0) {{
    fprintf(stderr, "{name}: evaluation failed (status %d)\\n", status);
    return 1;
  }}
  for (i = 0, k = 0; i < N_OUT; ++i) {{
    fputs(out_names[i], stdout);
    for (j = 0; j < out_sizes[i]; ++j, ++k) printf(" %.17g", out[k]);
    putchar('\\n');
  }}
  return 0;
}}
"""


def _makefile(name: str) -> str:
    return f"""# Builds ./{name} from main.c and the exported {name}.c (C99, libm only).
CC ?= cc
CFLAGS ?= -std=c99 -O2 -Wall

{name}: main.c {name}.c {name}.h
\t$(CC) $(CFLAGS) -o $@ main.c {name}.c -lm

clean:
\trm -f {name}

.PHONY: clean
"""


def _readme(name: str, entry: dict, manifest: dict) -> str:
    lines = [
        f"# {name} -- standalone C99",
        "",
        f"{entry['doc']}.",
        "",
        f"Generated by pendgen {manifest['pendgen_version']} with CasADi "
        f"{manifest['casadi_version']}; no CasADi runtime is needed, only a C99 compiler "
        "and libm.",
        "",
        f"Build and run: `make && ./{name} <numbers>` (or numbers on stdin); "
        f"`./{name} --help` lists the inputs.",
        "",
        "## Inputs and outputs (entries in order; matrices column-major, `row,col`)",
        "",
    ]
    for kind in ("inputs", "outputs"):
        for k, v in entry[kind].items():
            if isinstance(v, dict):  # a large matrix: rows x cols
                v = [f"rows {' '.join(v['rows'])}; columns {v['cols'][0]}..{v['cols'][-1]}"]
            shape = "x".join(map(str, entry["shapes"][k]))
            lines.append(f"- {kind[:-1]} `{k}` [{shape}]: {', '.join(v)}")
    lines += [
        "",
        "## From your own C",
        "",
        "```c",
        f'#include "{name}.h"',
        f"const casadi_real *arg[{name}_SZ_ARG] = {{{', '.join(entry['inputs'])}}};",
        f"casadi_real *res[{name}_SZ_RES] = {{{', '.join(entry['outputs'])}}};",
        f"casadi_int iw[{name}_SZ_IW + 1]; casadi_real w[{name}_SZ_W + 1];",
        f"int status = {name}(arg, res, iw, w, 0);  /* 0 on success */",
        "```",
        "",
    ]
    return "\n".join(lines)


def export(name: str, out: Path) -> list[Path]:
    """Write the standalone C of ``name`` into folder ``out``; return the files written.

    Raises
    ------
    InputError
        Unknown ``name``; ``out`` cannot be created or written.
    ArtifactError
        Stale or corrupt ``generated/`` files, or C that includes non-standard headers.
    """
    c, h = artifact(name, "c"), artifact(name, "h")  # hashes and sources checked
    entry, manifest = c.entry, c.manifest
    c_path, c_data, h_path, h_data = c.path, c.data, h.path, h.data
    for path, data in ((c_path, c_data), (h_path, h_data)):
        for inc in _INCLUDE.findall(data.decode("utf-8", "replace")):
            if inc not in ALLOWED_INCLUDES and inc != h_path.name:
                raise ArtifactError(f"{path} includes <{inc}>: not standalone C99")
    out = Path(out)
    files = {
        out / c_path.name: c_data,
        out / h_path.name: h_data,
        out / "main.c": main_c(name, entry).encode(),
        out / "Makefile": _makefile(name).encode(),
        out / "README.md": _readme(name, entry, manifest).encode(),
    }
    try:
        out.mkdir(parents=True, exist_ok=True)
        if not os.access(out, os.W_OK):
            raise PermissionError(13, "Permission denied")
        for path, data in files.items():
            tmp = path.with_name(f".{path.name}.tmp")
            tmp.write_bytes(data)
            os.replace(tmp, path)
    except OSError as exc:
        raise InputError(f"cannot write {out}: {exc.strerror or exc}") from None
    return list(files)
