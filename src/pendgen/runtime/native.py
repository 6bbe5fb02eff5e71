"""A compiled generated function called straight through ``ctypes``, without the GIL.

CasADi's own call (``Function.buffer`` and its trigger) keeps Python's global interpreter
lock for the whole evaluation, so Python threads calling it take turns. ``ctypes`` lets
the lock go for the duration of a foreign call: threads that each call the compiled
function on their own memory run at once, and each can take the next piece of work as
soon as its last is done (no barrier between calls, unlike CasADi's thread map).

The machine code is the one :func:`pendgen.runtime.loader.load` loads through
``casadi.external``: the same library file, the same entry point, so the same bits.
Only functions loaded as compiled C have a library; :func:`native` returns None for the
others (the virtual machine, no compiler).
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import casadi as ca
import numpy as np

from pendgen.runtime.loader import library_of

__all__ = ["Caller", "NativeFunction", "check_port", "native"]

_REAL_P = ctypes.POINTER(ctypes.c_double)
_INT = ctypes.c_longlong  # casadi_int of the generated C (``long long int``)


def check_port(name: str, a: np.ndarray, n: int) -> None:
    """Raise ``ValueError`` unless ``a`` can be the memory of a port of ``n`` values.

    C-contiguous float64, exactly ``n`` values: what the generated C reads or writes
    through a bare pointer (here and through CasADi's ``Function.buffer``).
    """
    if a.dtype != np.float64 or not a.flags.c_contiguous or a.size != n:
        raise ValueError(f"{name}: need {n} contiguous float64 values")


class NativeFunction:
    """The C entry point of one compiled generated function, with its sizes.

    Parameters
    ----------
    fun : casadi.Function
        The function as loaded (for its name and the sizes of its ports).
    library : Path
        The shared library it was loaded from.
    """

    def __init__(self, fun: ca.Function, library: Path) -> None:
        name = fun.name()
        lib = ctypes.CDLL(str(library))  # CDLL: calls release the GIL
        self.name = name
        self.nnz_in = [fun.nnz_in(i) for i in range(fun.n_in())]
        self.nnz_out = [fun.nnz_out(i) for i in range(fun.n_out())]
        sizes = [_INT() for _ in range(4)]
        work = getattr(lib, f"{name}_work")
        if work(*map(ctypes.byref, sizes)):
            raise RuntimeError(f"{name}_work failed")
        self.sz_arg, self.sz_res, self.sz_iw, self.sz_w = (int(s.value) for s in sizes)
        self._eval = getattr(lib, name)
        self._eval.argtypes = [
            ctypes.POINTER(_REAL_P),
            ctypes.POINTER(_REAL_P),
            ctypes.c_void_p,
            _REAL_P,
            ctypes.c_int,
        ]
        self._eval.restype = ctypes.c_int
        self._checkout = getattr(lib, f"{name}_checkout")
        self._checkout.restype = ctypes.c_int
        self._release = getattr(lib, f"{name}_release")
        self._release.argtypes = [ctypes.c_int]
        self._lib = lib  # the library stays loaded while this object lives

    def caller(self) -> Caller:
        """A caller with memory of its own: one per thread."""
        return Caller(self)


class Caller:
    """One thread's call of a :class:`NativeFunction` on NumPy memory.

    Set the ports with :meth:`arg` and :meth:`res` (C-contiguous float64 arrays of the
    port's size, kept alive here), then call. Not thread-safe: a thread, a caller.
    """

    def __init__(self, fn: NativeFunction) -> None:
        self._fn = fn
        self._arg = (_REAL_P * max(fn.sz_arg, 1))()
        self._res = (_REAL_P * max(fn.sz_res, 1))()
        self._w = np.empty(max(fn.sz_w, 1))
        self._iw = np.empty(max(fn.sz_iw, 1), dtype=np.int64)
        self._w_p = self._w.ctypes.data_as(_REAL_P)
        self._iw_p = self._iw.ctypes.data
        self._held: dict = {}
        self._mem = fn._checkout()
        if self._mem < 0:
            raise RuntimeError(f"{fn.name}_checkout failed")

    def _ptr(self, a: np.ndarray, n: int) -> ctypes._Pointer:
        check_port(self._fn.name, a, n)
        return a.ctypes.data_as(_REAL_P)

    def arg(self, i: int, a: np.ndarray) -> None:
        """Input ``i`` is read from ``a``."""
        self._held["a", i] = a
        self._arg[i] = self._ptr(a, self._fn.nnz_in[i])

    def res(self, i: int, a: np.ndarray) -> None:
        """Output ``i`` is written into ``a``."""
        self._held["r", i] = a
        self._res[i] = self._ptr(a, self._fn.nnz_out[i])

    def __call__(self) -> None:
        """Evaluate once (the GIL is let go meanwhile)."""
        if self._fn._eval(self._arg, self._res, self._iw_p, self._w_p, self._mem):
            raise RuntimeError(f"{self._fn.name} failed")

    def __del__(self) -> None:
        """Give the function's memory back."""
        fn = getattr(self, "_fn", None)
        if fn is not None and getattr(self, "_mem", -1) >= 0:
            fn._release(self._mem)


_natives: dict[Path, NativeFunction] = {}


def native(fun: ca.Function) -> NativeFunction | None:
    """The C entry point of ``fun`` if it was loaded as compiled C, else None.

    Parameters
    ----------
    fun : casadi.Function
        A function returned by :func:`pendgen.runtime.loader.load`.
    """
    library = library_of(fun)
    if library is None:
        return None
    hit = _natives.get(library)
    if hit is None or hit.name != fun.name():
        hit = _natives[library] = NativeFunction(fun, library)
    return hit
