"""The compiled backend: the model's generated code and the integrator, compiled by numba.

numba is an optional dependency (``pip install 'blockflow[compiled]'``).  Importing this package
does not import numba; :func:`cache_dir` decides where numba keeps compiled code, and must be
applied (:func:`configure_numba_cache`) before numba is imported, because numba reads
``NUMBA_CACHE_DIR`` once, at its own import.
"""

from __future__ import annotations

import os
from pathlib import Path

#: environment variable naming the cache folder of compiled models (and of numba's own cache)
CACHE_ENV = "BLOCKFLOW_CACHE_DIR"


def cache_dir() -> Path:
    """Where compiled code is kept: ``$BLOCKFLOW_CACHE_DIR``, else ``$XDG_CACHE_HOME/blockflow``,
    else ``~/.cache/blockflow``; where that cannot be written (a read-only home), a folder of
    this user's in the temporary directory.  Never inside the repository."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    for folder in (base / "blockflow", _temporary()):
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError:
            continue
        if os.access(folder, os.W_OK):
            return folder
    return _temporary()


def _temporary() -> Path:
    import tempfile

    user = os.getuid() if hasattr(os, "getuid") else os.environ.get("USERNAME", "user")
    return Path(tempfile.gettempdir()) / f"blockflow-cache-{user}"


def configure_numba_cache() -> Path:
    """Point numba's on-disk cache at ``cache_dir()/numba`` (unless the user set
    ``NUMBA_CACHE_DIR`` themselves); call before the first ``import numba``.  Also defers
    numpy's submodules that numba's import of scipy.linalg would load for nothing
    (:mod:`blockflow.lazy_numpy`: ~80 ms of every compiled run's start)."""
    import sys

    from ..lazy_numpy import defer

    defer()
    path = cache_dir() / "numba"
    if "NUMBA_CACHE_DIR" not in os.environ:
        os.environ["NUMBA_CACHE_DIR"] = str(path)
        config = sys.modules.get("numba.core.config")
        if config is not None:  # numba was imported first (a test, a notebook): tell it now
            config.reload_config()
    return Path(os.environ["NUMBA_CACHE_DIR"])


def numba_available() -> bool:
    """True when numba can be imported (the ``compiled`` extra is installed)."""
    configure_numba_cache()
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True
