"""numpy's submodules that nothing of a run uses, imported on their first use instead of when
scipy loads.

scipy (1.15 on) copies numpy's namespace for its array API layer (``array_api_compat.numpy``:
every name of ``dir(numpy)``), which imports numpy's lazily loaded submodules with it:
``numpy.f2py`` alone takes ~95 ms, ``numpy.ma`` and ``numpy.testing`` ~25 ms more, in every
process that imports scipy.linalg (numba does, for its BLAS check) or scipy.integrate.  A run
uses none of them (numba's typeof of an array reads ``numpy.ma.MaskedArray``: a compiled run
loads ``numpy.ma`` all the same, at its first call).  :func:`defer` registers them as modules
that execute on their first attribute access (``importlib.util.LazyLoader``): code that uses
them gets them, complete, when it first does.
"""

from __future__ import annotations

import importlib.util
import sys

#: the submodules deferred: the costly ones scipy's copy of numpy's namespace imports
DEFERRED = ("f2py", "ma", "testing")


def defer(names: tuple[str, ...] = DEFERRED) -> None:
    """Before scipy's first import: each of ``numpy.<name>`` not yet imported becomes a lazy
    module (nothing when numpy or the submodule is absent or already loaded)."""
    if any(m == "scipy" or m.startswith("scipy.") for m in sys.modules):
        return  # too late to save anything; leave numpy as it is
    import numpy

    for name in names:
        full = f"numpy.{name}"
        if full in sys.modules:
            continue
        try:
            spec = importlib.util.find_spec(full)
        except (ImportError, ValueError):
            continue
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            continue
        loader = importlib.util.LazyLoader(spec.loader)
        spec.loader = loader
        module = importlib.util.module_from_spec(spec)
        sys.modules[full] = module
        loader.exec_module(module)  # executes nothing yet: on first attribute access
        # numpy's own __getattr__ would import it again: the attribute is set, as an import sets it
        setattr(numpy, name, module)
