"""Code generation: derived SymPy expressions -> named CasADi functions -> ``generated/``.

* :mod:`~pendgen.codegen.translate` -- the SymPy -> CasADi expression-tree translator;
* :mod:`~pendgen.codegen.registry` -- the extensible table of generated functions
  (``register(name, builder, ...)``; providers such as ``pendgen.controllers_codegen``);
* :mod:`~pendgen.codegen.functions` -- the models' functions (ODE, mass, bias, energy, ...);
* :mod:`~pendgen.codegen.regenerate` -- ``pendgen regenerate``: C, headers, serialized
  functions and ``manifest.json``, reproducibly and atomically;
* :mod:`~pendgen.codegen.export_c` -- ``pendgen export-c``: standalone C99 of one function.

Loading the artifacts is :mod:`pendgen.loader` (``pendgen.load``).
"""
