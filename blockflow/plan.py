"""Run plans: what a compiled run of one diagram with one set of overrides needs, kept on disk so
that the next process with the same inputs skips loading the diagram (YAML, pint, networkx, the
block library's checks) and the Python start of the run.

A plan is written only after a run that ended well on the compiled backend, beside the compiled
models (``cache_dir()/plans/``), and holds: the flat model (plain data; the block classes by
reference), the compiled run's inputs (``compiled.backend.CompiledRun``: the start state after
the events at the start and the blocks' ``initialize``, the data vector, tolerances, the print
grid), the model module's text and key, the names a run records, the metrics, the files the run
read and the trace's size.  Running a plan integrates the model as a fresh run does, from the
same numbers: the trace is bit for bit the fresh run's (tests/test_plan.py).

Its key hashes everything that decides those contents: the diagram's path (as given and
absolute) and bytes, the overrides, ``$BLOCKFLOW_BACKEND``, the source of blockflow and of its
block library, the versions of Python and of the packages a run uses; the files the diagram
names (tables) are checked against their hashes when the plan is read.  So an edited diagram,
table or block file, or another numba, never meets an old plan.  A diagram that fails is never
planned: its errors come from the full load, located as always.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import pickle
import re
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: the layout of a plan file; a new layout gives new keys (old files are never read)
PLAN_FORMAT = 1
#: the packages whose versions enter the key (their installed dist-info folders)
DEPENDENCIES = (
    ("numpy", "numpy"),
    ("scipy", "scipy"),
    ("numba", "numba"),
    ("llvmlite", "llvmlite"),
    ("pint", "pint"),
    ("networkx", "networkx"),
    ("yaml", "PyYAML"),
)
#: environment variable that turns plans off (``0``): every run loads its diagram
PLANS_ENV = "BLOCKFLOW_PLANS"
#: the plans kept at most (the oldest go first: each is ~0.2 MB for fig11's 20 001 samples)
MAX_PLANS = 256


def enabled() -> bool:
    return os.environ.get(PLANS_ENV, "1").strip().lower() not in ("0", "no", "off", "false")


# ---- the key -------------------------------------------------------------------------------
def dist_version(package: str, dist: str) -> str | None:
    """The installed version of ``dist`` (the distribution providing ``package``) without
    importing it: the name of its ``.dist-info`` folder beside the package; None when absent."""
    import importlib.util

    try:
        spec = importlib.util.find_spec(package)
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.origin:
        return None
    site = Path(spec.origin).parent.parent
    pattern = re.compile(rf"{re.escape(dist)}-([^-]+)\.dist-info", re.IGNORECASE)
    try:
        found = sorted(m[1] for n in os.listdir(site) if (m := pattern.fullmatch(n)))
    except OSError:
        return None
    return found[0] if len(found) == 1 else None


def _source_roots() -> list[Path]:
    """blockflow's package folder and its block library's (installed apart: ``libraries/``)."""
    import importlib.util

    roots = [Path(__file__).resolve().parent]
    spec = importlib.util.find_spec("blockflow.libraries")
    if spec is not None and spec.submodule_search_locations:
        roots += [Path(p).resolve() for p in spec.submodule_search_locations]
    return list(dict.fromkeys(roots))


def source_stamp(roots: list[Path] | None = None) -> str:
    """A hash of every Python source of blockflow and of its block library (names and bytes):
    an edited block or engine file gives another stamp."""
    h = hashlib.sha256()
    for root in roots if roots is not None else _source_roots():
        for path in sorted(root.rglob("*.py")):
            h.update(path.relative_to(root).as_posix().encode())
            h.update(hashlib.sha256(path.read_bytes()).digest())
    return h.hexdigest()


@functools.cache
def _environment_stamp() -> str:
    """This process's blockflow sources and dependency versions (once per process)."""
    versions = {dist: dist_version(package, dist) for package, dist in DEPENDENCIES}
    return json.dumps([PLAN_FORMAT, sys.version, versions, source_stamp()])


def _diagram_part(h: Any, diagram: str) -> bool:
    """Hash the diagram's path (as given and absolute: messages and relative file names depend
    on it) and bytes into ``h``; False when it cannot be read (the full load reports it)."""
    from .loader import MAX_FILE_BYTES, read_bounded  # (numba imports yaml anyway)

    try:
        data = read_bounded(Path(diagram), MAX_FILE_BYTES)  # never a FIFO, a device, 1 GB
    except (OSError, ValueError):
        return False
    h.update(json.dumps([diagram, os.path.abspath(diagram), len(data)]).encode())
    h.update(data)
    return True


def default_backend() -> str:
    """The backend a run takes when neither the diagram nor an option names one."""
    from .compiled.backend import BACKEND_ENV

    return os.environ.get(BACKEND_ENV) or "auto"


def plan_key(diagram: str, overrides: dict[str, str], backend: str | None = None) -> str | None:
    """The key of a run of ``diagram`` (the path as given) with ``overrides`` whose backend,
    unless the diagram or the overrides name one, is ``backend`` (default: ``$BLOCKFLOW_BACKEND``,
    else auto); None when the diagram cannot be read."""
    h = hashlib.sha256(_environment_stamp().encode())
    if not _diagram_part(h, diagram):
        return None
    h.update(json.dumps(["run", sorted(overrides.items()), backend or default_backend()]).encode())
    return h.hexdigest()[:32]


def _file_hash(path: str | Path) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


# ---- the plan ------------------------------------------------------------------------------
@dataclass
class RunPlan:
    key: str
    name: str  # the diagram's name
    solver: str  # the experiment's (what ``blockflow run`` prints beside the method)
    flat: Any  # blockflow.flat.FlatModel
    run: Any  # blockflow.compiled.backend.CompiledRun
    code_text: str
    code_key: str
    owners: list[tuple[str, int, int]]
    table_blocks: list[str]
    table_width: int
    names: list[str]  # what a run records (``--show`` is checked against them)
    metrics: list[Any]  # blockflow.metrics.Metric, windows resolved
    trace_values: float  # samples x recorded values (``--max-values``)
    inputs: list[tuple[str, str | None]]  # the files the run read, with their sha256

    def fresh(self) -> bool:
        """The files the run read are unchanged."""
        return all(_file_hash(path) == digest for path, digest in self.inputs)

    def functions(self) -> Any:
        """The compiled model module (loaded from numba's cache; written first if the cache
        lost it): a sweep's parent loads it before its workers fork."""
        from .compiled.module import ModelCode, load

        return load(ModelCode(self.code_text, self.code_key, None, self.owners,
                              self.table_blocks, self.table_width))  # fmt: skip

    def simulate(self) -> Any | None:
        """The run's Trace; None when the compiled run did not end well (the full path then
        runs the diagram and reports what happened, located)."""
        from .compiled import rosenbrock
        from .errors import BlockflowError

        try:
            result, wall = self.run.integrate(self.functions())
            if result["status"] != rosenbrock.OK:
                return None
            return self.run.trace(self.flat, None, result, wall)
        except (BlockflowError, ArithmeticError, ValueError):
            return None


def _folder() -> Path:
    from .compiled import cache_dir

    return cache_dir() / "plans"


def _read(name: str, kind: type) -> Any | None:
    """The object pickled in ``plans/name`` if it is a ``kind``; None when absent, half-written
    by a crash, from another layout, or plans are off."""
    if not enabled():
        return None
    try:
        with open(_folder() / name, "rb") as fh:
            found = pickle.load(fh)
    except Exception:  # noqa: BLE001 - any unreadable file is no plan
        return None
    return found if isinstance(found, kind) else None


def _write(name: str, obj: Any) -> None:
    """Pickle ``obj`` into ``plans/name`` atomically (readers see the old file or the new one);
    nothing when it does not pickle or the cache cannot be written: a plan is an optimisation,
    and a run never fails for want of one."""
    try:
        data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    except (pickle.PicklingError, TypeError, AttributeError):
        return
    folder = _folder()
    tmp = None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".plan-", suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, folder / name)
        tmp = None
    except OSError:
        pass
    finally:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
    _prune(folder)


def _prune(folder: Path, keep: int | None = None) -> None:
    """Delete the least recently written plans beyond ``keep`` (default MAX_PLANS)."""
    keep = MAX_PLANS if keep is None else keep
    try:
        entries = [e for e in os.scandir(folder) if e.name.endswith(".pickle")]
        if len(entries) <= keep:
            return
        entries.sort(key=lambda e: e.stat().st_mtime, reverse=True)
        for e in entries[keep:]:
            os.unlink(e.path)
    except OSError:  # another process pruned first
        pass


def find(diagram: str, overrides: dict[str, str], backend: str | None = None) -> RunPlan | None:
    """The plan of this run, if one was written for exactly these inputs and the files it read
    are unchanged; None otherwise."""
    key = plan_key(diagram, overrides, backend) if enabled() else None
    plan = _read(f"p_{key}.pickle", RunPlan) if key else None
    if plan is None or plan.key != key or not plan.fresh():
        return None
    return plan


def save(diagram: str, overrides: dict[str, str], model: Any, names: list[str],
         metrics: list[Any], inputs: list[Path], trace: Any,
         backend: str | None = None) -> None:  # fmt: skip
    """Keep the plan of a run that ended well on the compiled backend (nothing for another
    backend).  ``metrics``: the diagram's own, for this run's globals."""
    run = getattr(model, "_compiled_run", None)
    compiled = getattr(model, "_compiled", None)
    if not enabled() or run is None or compiled is None:
        return
    if trace.stats.get("backend") != "compiled":
        return
    key = plan_key(diagram, overrides, backend)
    if key is None:
        return
    from .trace import trace_size

    code = compiled.code
    plan = RunPlan(
        key,
        model.flat.name,
        model.diagram.experiment.solver,
        model.flat,
        run,
        code.text,
        code.key,
        list(code.owners),
        list(code.table_blocks),
        code.table_width,
        list(names),
        list(metrics),
        float(trace_size(model)[1]),
        [(str(p), _file_hash(p)) for p in inputs if str(p) != diagram],
    )
    _write(f"p_{key}.pickle", plan)


# ---- a sweep's checks ----------------------------------------------------------------------
@dataclass
class SweepCheck:
    """What ``blockflow sweep`` found before its runs, for the same diagram, sweep and options:
    every run's metrics (windows resolved) and the files the runs read, with their hashes."""

    key: str
    metrics: list[Any]
    inputs: list[tuple[str, str | None]]

    def fresh(self) -> bool:
        return all(_file_hash(path) == digest for path, digest in self.inputs)


def check_key(diagram: str, source: str, specs: list[Any], checked: list[int],
              options: list[Any]) -> str | None:  # fmt: skip
    """The key of a sweep's checks: the diagram, the sweep file (``source``, the diagram's own
    section when it is the diagram), every run's label and overrides, the runs checked, the
    options that decide the checks (limits, the metrics file), the default backend."""
    h = hashlib.sha256(_environment_stamp().encode())
    if not _diagram_part(h, diagram) or not _diagram_part(h, source):
        return None
    runs = [[s.label, sorted(s.overrides.items())] for s in specs]
    h.update(json.dumps(["sweep", runs, checked, options, default_backend()]).encode())
    return h.hexdigest()[:32]


def find_check(key: str | None) -> SweepCheck | None:
    found = _read(f"s_{key}.pickle", SweepCheck) if key else None
    return found if found is not None and found.key == key and found.fresh() else None


def save_check(key: str | None, metrics: list[Any], inputs: list[Path]) -> None:
    if key and enabled():
        _write(
            f"s_{key}.pickle", SweepCheck(key, metrics, [(str(p), _file_hash(p)) for p in inputs])
        )
