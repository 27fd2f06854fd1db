"""The result of a run: time vector, every kept variable with its unit, what produced it.

numpy is imported inside the functions that need it: ``import blockflow`` (which exports
:class:`Trace`) and the command line's ``--help`` start without it.
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import tempfile
import zipfile
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import BlockflowError
from .unit_text import pretty

if TYPE_CHECKING:
    import numpy as np

#: a run whose trace would hold more values (samples x recorded variables) is refused before it
#: starts; raise it with ``blockflow run --max-values N`` or ``blockflow.run(..., max_values=N)``
MAX_TRACE_VALUES = 10**8
#: result formats by suffix
TRACE_SUFFIXES = (".npz", ".csv")
#: the date every NPZ member carries (zip's earliest): identical runs give identical bytes
_ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)
#: the NPZ layout ``to_npz`` writes (1: arrays ``v0..vN``; 2: one array per variable name)
NPZ_FORMAT = 2


@dataclass
class Trace:
    """Samples at the print interval (plus event instants), right-continuous at events.

    ``values[name]`` is a float array aligned with ``t``; ``units[name]`` its SI unit in pint's
    short pretty form (``m³/s``, ``N·s/m``; ``1`` for a dimensionless one): units given in the
    plain syntax (``m**3/s``, ``''``; results written by earlier versions) are normalised to it
    (``blockflow.unit_text.pretty``).  ``status`` is 0 on success; ``stats`` holds solver
    statistics.
    """

    t: np.ndarray
    values: dict[str, np.ndarray]
    units: dict[str, str]
    diagram: dict[str, Any] = field(default_factory=dict)
    parameters: dict[str, float] = field(default_factory=dict)
    stats: dict[str, Any] = field(default_factory=dict)
    status: int = 0
    message: str = "the run reached the end time"
    name: str = ""

    def __post_init__(self) -> None:
        self.units = {n: pretty(str(u)) for n, u in self.units.items()}

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.values[name]
        except KeyError:
            from .errors import suggest

            hint = suggest(name, self.values)
            raise KeyError(
                f"{name!r} is not in this trace" + (f"; {hint}" if hint else "")
            ) from None

    def __contains__(self, name: str) -> bool:
        return name in self.values

    @property
    def names(self) -> list[str]:
        return list(self.values)

    def final(self, name: str) -> float:
        return float(self.values[name][-1])

    def sample(self, name: str, times: np.ndarray) -> np.ndarray:
        """Values at ``times``: exact at recorded instants, linear in between."""
        import numpy as np

        return np.interp(times, self.t, self.values[name])

    # ---- display ---------------------------------------------------------------------------
    def __repr__(self) -> str:
        span = f"t = {self.t[0]:g} .. {self.t[-1]:g} s" if len(self.t) else "no samples"
        name = self.name if len(self.name) <= 60 else self.name[:57] + "..."
        state = "ok" if self.status == 0 else f"status {self.status}"
        n = len(self.values)
        return (
            f"<Trace {name!r}: {span}, {len(self.t)} samples, "
            f"{n} variable{'' if n == 1 else 's'}, {state}>"
        )

    def _repr_html_(self) -> str:
        """A notebook table: variable, unit, final value (no arrays)."""
        from html import escape

        rows = "".join(
            f"<tr><td>{escape(n)}</td><td>{escape(self.units.get(n, ''))}</td>"
            f"<td>{float(v[-1]) if len(v) else float('nan'):.6g}</td></tr>"
            for n, v in self.values.items()
        )
        return (
            f"<p>{escape(repr(self))}</p><table><thead><tr><th>variable</th><th>unit</th>"
            f"<th>final value</th></tr></thead><tbody>{rows}</tbody></table>"
        )

    def to_pandas(self) -> Any:
        """A ``pandas.DataFrame``: one column per variable, indexed by ``t`` (named
        ``'t [s]'``); the units in ``df.attrs['units']``.  Needs pandas (not a dependency)."""
        try:
            import pandas as pd
        except ImportError:
            raise BlockflowError(
                "Trace.to_pandas needs pandas, which is not installed: pip install pandas"
            ) from None
        df = pd.DataFrame(dict(self.values), index=pd.Index(self.t, name="t [s]"))
        df.attrs["units"] = dict(self.units)
        df.attrs["name"] = self.name
        return df

    # ---- export ----------------------------------------------------------------------------
    def to_npz(self, path: str | Path, *, wall_time: bool = False, compress: bool = True) -> None:
        """NPZ readable by ``np.load`` alone: ``t`` and one array per variable under its own
        name (``np.load(path)['piston.x']``), and ``meta``, a string array holding JSON (name,
        units, diagram, parameters, stats, status, message, names: ``json.loads(str(f['meta']))``).
        Deflate-compressed at level 1 (``compress=False``: stored), written atomically, with
        fixed member dates: identical runs give identical bytes.  Level 1 against
        ``np.savez_compressed``'s 6: fig11's trace in 32 ms instead of 94 ms, 1.10 MB against
        1.08 MB (a sweep writes one per run).
        ``stats['wall_time']`` only when asked for (it varies run to run)."""
        with atomic_output(path) as tmp, open(tmp, "wb") as fh:
            self.write_npz(fh, wall_time=wall_time, compress=compress)

    def write_npz(self, file: Any, *, wall_time: bool = False, compress: bool = True) -> None:
        """:meth:`to_npz` into an open binary file (a sweep's worker compresses a trace into
        memory and the client writes the bytes)."""
        import numpy as np

        stats = dict(self.stats)
        if not wall_time:
            stats.pop("wall_time", None)
        meta = {
            "format": NPZ_FORMAT,
            "name": self.name,
            "units": self.units,
            "diagram": self.diagram,
            "parameters": self.parameters,
            "stats": stats,
            "status": self.status,
            "message": self.message,
            "names": self.names,
        }
        reserved = [n for n in self.names if n in ("t", "meta")]
        if reserved:
            raise BlockflowError(f"variable name {reserved[0]!r} is reserved in an NPZ file")
        arrays = {"t": self.t, "meta": np.array(json.dumps(meta, default=str))}
        arrays.update(self.values)
        method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
        with zipfile.ZipFile(file, "w", method) as zf:
            for key, val in arrays.items():
                info = zipfile.ZipInfo(f"{key}.npy", date_time=_ZIP_EPOCH)
                info.external_attr = 0o644 << 16
                info.compress_type = method
                _compress_level(info, NPZ_DEFLATE_LEVEL)
                with zf.open(info, "w", force_zip64=True) as fh:
                    np.lib.format.write_array(fh, np.asanyarray(val), allow_pickle=False)

    def to_csv(self, path: str | Path) -> None:
        """UTF-8 text; the header names each column with its unit, ``piston.x [m]``,
        ``pa.q [m³/s]``, ``lag.y [1]`` (time first, ``time [s]``)."""
        header = ["time [s]"] + [f"{n} [{self.units.get(n) or '1'}]" for n in self.names]
        with atomic_output(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            cols = [self.t] + list(self.values.values())
            for row in zip(*cols, strict=True):
                w.writerow([repr(float(x)) for x in row])

    def to_rerun(self, path: str | Path, views: list[dict[str, Any]] | None = None) -> Path:
        """Write a Rerun recording (``.rrd``): every variable on the ``sim_time`` timeline; views
        ``[{title:, variables: [...]}]``, else the diagram's ``views:``, else one per quantity."""
        from .rerun_export import trace_to_rerun

        return trace_to_rerun(self, path, views)

    def save(self, path: str | Path, *, wall_time: bool = False) -> None:
        path = Path(path)
        if path.suffix == ".csv":
            self.to_csv(path)
        elif path.suffix == ".npz":
            self.to_npz(path, wall_time=wall_time)
        else:
            raise ValueError(f"{path}: unknown result format; expected .npz or .csv")

    @classmethod
    def load(cls, path: str | Path) -> Trace:
        """Read a result written by :meth:`save`.

        ``.csv``: the header's ``name [unit]`` columns (time first); no metadata, the name is
        the file's stem.  ``.npz``: this version's layout (one array per variable under its own
        name, ``meta`` JSON with ``"format": 2``) and the first one (arrays ``v0 .. vN`` in the
        order of ``meta['names']``), with units, diagram, parameters, stats, status and
        message.  Arrays come back exactly as written (bit for bit); no pickle is ever read.
        """
        path = Path(path)
        try:
            return cls._load_csv(path) if path.suffix == ".csv" else cls._load_npz(path)
        except (
            OSError,
            KeyError,
            ValueError,
            IndexError,
            TypeError,
            csv.Error,
            zipfile.BadZipFile,
        ) as exc:
            # bad JSON is a ValueError; a missing array a KeyError
            raise BlockflowError(
                f"{path}: not a readable blockflow result ({type(exc).__name__}: {exc}); "
                "expected a file written by 'blockflow run -o' (.npz or .csv)"
            ) from None

    @classmethod
    def _load_npz(cls, path: Path) -> Trace:
        import numpy as np

        with np.load(path, allow_pickle=False) as f:
            meta = json.loads(str(f["meta"]))
            if meta.get("format", 1) >= 2:
                values = {n: f[n] for n in meta["names"]}
            else:  # format 1: v0..vN
                values = {n: f[f"v{k}"] for k, n in enumerate(meta["names"])}
            return cls(
                f["t"],
                values,
                meta["units"],
                meta["diagram"],
                meta["parameters"],
                meta["stats"],
                meta["status"],
                meta["message"],
                meta["name"],
            )

    @classmethod
    def _load_csv(cls, path: Path) -> Trace:
        import numpy as np

        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
        header, data = rows[0], np.array(rows[1:], dtype=float).reshape(-1, len(rows[0]))
        names, units = [], {}
        for h in header[1:]:
            name, _, unit = h.partition(" [")
            names.append(name)
            units[name] = unit.removesuffix("]")  # '' (no unit: earlier files) reads as '1'
        values = {n: data[:, k + 1] for k, n in enumerate(names)}
        return cls(data[:, 0], values, units, name=path.stem)


#: what reading a damaged or foreign result file raises (bad JSON is a ValueError, a missing
#: array a KeyError, a truncated zip a BadZipFile)
_UNREADABLE = (OSError, KeyError, ValueError, IndexError, TypeError, csv.Error, zipfile.BadZipFile)


# ---- writing results safely ------------------------------------------------------------------
@contextlib.contextmanager
def atomic_output(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success it replaces ``path`` in one step
    (``os.replace``), on any exception or Ctrl-C it is removed: ``path`` is either its old self
    or complete, never truncated."""
    path = Path(path)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent or ".")
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a result is an ordinary file
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _identity(path: Path) -> tuple[Path, tuple[int, int] | None]:
    try:
        st = path.stat()
        ino = (st.st_dev, st.st_ino)
    except OSError:
        ino = None
    return path.resolve(), ino


def check_output(
    path: str | Path | None,
    suffixes: Iterable[str],
    inputs: Iterable[str | Path] = (),
    option: str = "-o",
) -> Path | None:
    """Refuse an output path before any work: empty, another suffix, a folder, a missing or
    unwritable folder, or the same file as one of ``inputs`` (resolved path or same inode:
    symlinks and hard links count).  Returns the path (None for None)."""
    if path is None:
        return None
    suffixes = tuple(suffixes)
    want = " or ".join(suffixes)
    text = str(path)
    if not text.strip():
        raise BlockflowError(f"{option}: empty file name; expected a {want} file")
    if "\0" in text:
        raise BlockflowError(f"{option} {text!r}: a file name cannot hold a NUL character")
    out = Path(text)
    if out.suffix not in suffixes:
        raise BlockflowError(
            f"{option} {text}: unknown format {out.suffix or '(no suffix)'!r}; expected {want}"
        )
    if out.is_dir():
        raise BlockflowError(f"{option} {text}: is a folder; expected a {want} file")
    if out.exists() and not out.is_file():
        raise BlockflowError(f"{option} {text}: not a regular file")
    folder = out.parent
    if not folder.is_dir():
        raise BlockflowError(f"{option} {text}: no such folder {str(folder)!r}; create it first")
    try:  # os.access says yes to root everywhere; a real file says whether it can be made
        fd, probe = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".probe", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise BlockflowError(
            f"{option} {text}: cannot write into the folder {str(folder)!r}: {exc.strerror or exc}"
        ) from None
    same_as(out, inputs, option)
    return out


def same_as(out: Path, inputs: Iterable[str | Path], option: str) -> None:
    """Raise when ``out`` is one of ``inputs`` (by resolved path or inode)."""
    where, ino = _identity(out)
    for item in inputs:
        other, other_ino = _identity(Path(item))
        if where == other or (ino is not None and ino == other_ino):
            raise BlockflowError(
                f"{option} {out}: is an input of this run ({item}); it would be overwritten "
                "with results; choose another file"
            )


def trace_size(model: Any, exp: Any = None) -> tuple[int, int]:
    """(samples, values) a run of ``model`` would record: the print grid plus the time events
    by the time vector, the states and the recorded outputs (an estimate before the run)."""
    exp = exp or model.diagram.experiment
    span = (exp.t_end - exp.t_start) / exp.print_interval
    samples = (int(span) if math.isfinite(span) else 2**62) + 2 + len(model.time_events)
    per_sample = 1 + model.n_states + len(model.record_vars)
    return samples, samples * per_sample


def check_trace_size(model: Any, limit: int | float | None = MAX_TRACE_VALUES) -> None:
    """Refuse a run whose trace would exceed ``limit`` values (None: no limit)."""
    if limit is None:
        return
    samples, values = trace_size(model)
    if values > limit:
        exp = model.diagram.experiment
        raise BlockflowError(
            f"{model.diagram.file}: the trace would hold ~{samples:.3g} samples x "
            f"{values // samples} recorded values = {values:.3g} values ({_bytes(8 * values)}), "
            f"over the limit of {limit:.3g} ({_bytes(8 * limit)}); the print grid is "
            f"(t_end - t_start) / print_interval = ({exp.t_end:g} - {exp.t_start:g}) / "
            f"{exp.print_interval:g} s: lengthen experiment.print_interval, keep fewer outputs, "
            f"or raise the limit with --max-values N"
        )


def _bytes(n: float) -> str:
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("kiB", 2**10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


#: zlib's level for the traces' members (see :meth:`Trace.to_npz`)
NPZ_DEFLATE_LEVEL = 1


def _compress_level(info: zipfile.ZipInfo, level: int) -> None:
    """The deflate level of one member (``ZipInfo.compress_level`` from Python 3.13 on)."""
    try:
        info.compress_level = level  # type: ignore[attr-defined]
    except AttributeError:
        info._compresslevel = level  # type: ignore[attr-defined]
