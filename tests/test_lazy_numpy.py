"""``blockflow.lazy_numpy``: numpy's f2py, ma and testing stay unexecuted through scipy's import
(which copies numpy's namespace) and are complete on first use.  In a fresh interpreter: this
test process has imported them all."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

PROBE = textwrap.dedent(
    """
    import json, sys
    from blockflow import lazy_numpy
    lazy_numpy.defer()
    import scipy.linalg, scipy.integrate  # what numba's BLAS check and the Python backend load
    executed = lambda: sorted(m for m in ("numpy.f2py.crackfortran", "numpy.ma.core",
                                          "numpy.testing._private.utils") if m in sys.modules)
    before = executed()
    import numpy as np
    masked = float(np.ma.masked_array([1.0, 2.0, 4.0], mask=[0, 1, 0]).sum())
    np.testing.assert_allclose(masked, 5.0)
    has_main = callable(np.f2py.run_main)
    import numpy.ma.core  # a submodule of a deferred package
    print(json.dumps([before, executed(), masked, has_main, np.ma.core.MaskedArray.__name__]))
    """
)


def test_deferred_submodules_load_on_first_use():
    r = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    before, after, masked, has_main, name = json.loads(r.stdout.strip().splitlines()[-1])
    assert before == []  # scipy's import executed none of them
    assert after == ["numpy.f2py.crackfortran", "numpy.ma.core", "numpy.testing._private.utils"]
    assert masked == 5.0 and has_main and name == "MaskedArray"
