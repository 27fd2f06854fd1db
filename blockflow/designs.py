"""Sampled designs of a sweep: Monte Carlo, Latin hypercube and Sobol' samples of globals.

    sweep:
      mode: lhs                       # random (the default with random:) | lhs | sobol
      n: 200                          # runs
      seed: 7                         # the same seed gives the same samples (default 0)
      random:
        c:  normal 5 um 0.5 um        # normal MEAN SD    (also: normal 5 um +- 0.5 um)
        ps: uniform 7 MPa .. 9 MPa    # uniform LOW .. HIGH (also: uniform 7 .. 9 MPa)
        b:  lognormal 5e4 N*s/m 1e4 N*s/m   # lognormal MEAN SD of the value itself (> 0)

``random`` draws every value independently (numpy's ``default_rng(seed)``); ``lhs`` is a Latin
hypercube (``scipy.stats.qmc.LatinHypercube``: each parameter's range cut into ``n`` strata of
equal probability, one sample in each); ``sobol`` scrambled Sobol' points
(``scipy.stats.qmc.Sobol``, ``n`` a power of 2).  The unit points of ``lhs`` and ``sobol`` are
mapped through each distribution's inverse CDF.  Values are SI (``4 um`` is ``4e-06 m``); a
bare number beside a number with a unit takes that unit (``7 .. 9 MPa``); two bare numbers are
SI.  Each run is a :class:`~blockflow.sweep.RunSpec` labelled ``run0001`` ... whose overrides
are the SI values written exactly (``repr``), ``si`` holding the numbers.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from .errors import DiagramError, Location, Problem, suggest
from .loader import Node

if TYPE_CHECKING:
    import numpy as np

    from .sweep import RunSpec

DISTRIBUTIONS = ("uniform", "normal", "lognormal")
FORMS = {
    "uniform": "uniform LOW .. HIGH (uniform 7 MPa .. 9 MPa, uniform 7 .. 9 MPa)",
    "normal": "normal MEAN SD (normal 5 um 0.5 um, normal 5 um +- 0.5 um)",
    "lognormal": "lognormal MEAN SD, the mean and standard deviation of the value (> 0)",
}
_NUMBER = re.compile(r"^[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_OPERATORS = ("*", "/", "**", "^")


@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution, in SI: ``a, b`` are LOW, HIGH (uniform) or MEAN, SD."""

    name: str
    kind: str
    a: float
    b: float
    unit: str  # SI unit in pint's plain syntax ('' for a pure number)
    loc: Location

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """The values at probabilities ``u`` (the inverse CDF)."""
        import numpy as np
        from scipy.special import ndtri

        if self.kind == "uniform":
            return self.a + u * (self.b - self.a)
        if self.kind == "normal":
            return self.a + self.b * ndtri(u)
        mu, sigma = self.log_parameters()
        return np.exp(mu + sigma * ndtri(u))

    def cdf(self, x: np.ndarray) -> np.ndarray:
        """The probability of a value at most ``x`` (tests check strata with it)."""
        import numpy as np
        from scipy.special import ndtr

        x = np.asarray(x, dtype=float)
        if self.kind == "uniform":
            return (x - self.a) / (self.b - self.a)
        if self.kind == "normal":
            return ndtr((x - self.a) / self.b)
        mu, sigma = self.log_parameters()
        return ndtr((np.log(x) - mu) / sigma)

    def log_parameters(self) -> tuple[float, float]:
        """``(mu, sigma)`` of ``log(value)`` for a lognormal of mean ``a`` and deviation ``b``."""
        sigma2 = math.log1p((self.b / self.a) ** 2)
        return math.log(self.a) - sigma2 / 2, math.sqrt(sigma2)

    def text(self, value: float) -> str:
        """An override that gives exactly ``value``: ``5.123e-06 m``, ``0.7`` (pure number)."""
        v = repr(float(value))
        return f"{v} {self.unit}" if self.unit not in ("", "1") else v


@dataclass(frozen=True)
class SampledDesign:
    """The runs of a ``random:`` section: ``samples[k, j]`` is run k's value of
    ``distributions[j]`` (SI)."""

    mode: str
    n: int
    seed: int
    distributions: tuple[Distribution, ...]
    samples: np.ndarray

    def specs(self) -> list[RunSpec]:
        from .sweep import RunSpec

        width = len(str(self.n))
        out = []
        for k, row in enumerate(self.samples):
            si = {d.name: float(v) for d, v in zip(self.distributions, row, strict=True)}
            out.append(
                RunSpec(
                    f"run{k + 1:0{width}d}",
                    {d.name: d.text(si[d.name]) for d in self.distributions},
                    {d.name: d.loc for d in self.distributions},
                    si,
                )
            )
        return out


def _bad(msg: str, loc: Location, expected: str, got: str, hint: str | None = None) -> Problem:
    return Problem("sweep.invalid", "sweep", msg, loc, expected, got, hint)


def is_sampled(node: Node | None) -> bool:
    """Whether a ``sweep:`` section declares a sampled design."""
    if node is None or not node.is_map:
        return False
    mode = node.get("mode")
    from .sweep import SAMPLED_MODES

    return "random" in node.value or (mode is not None and mode.value in SAMPLED_MODES)


def _integer(node: Node | None, key: str, low: int, default: int | None) -> tuple[int | None, str]:
    if node is None:
        return default, ""
    v = node.value
    if isinstance(v, bool) or not isinstance(v, int) or v < low:
        return None, f"'{key}' must be an integer of at least {low}"
    return v, ""


def sampled_design(node: Node, max_runs: int) -> SampledDesign:
    """The design of a ``sweep:`` node with a ``random:`` section (the keys of the section are
    checked by ``sweep.sweep_specs``); every problem located, all at once."""

    from .sweep import SAMPLED_MODES

    problems: list[Problem] = []
    mode_node = node.get("mode")
    mode = "random" if mode_node is None else mode_node.value
    if mode not in SAMPLED_MODES:
        problems.append(
            _bad(
                f"mode {mode!r} does not sample a 'random:' section",
                mode_node.loc if mode_node is not None else node.loc,
                " | ".join(SAMPLED_MODES),
                repr(mode),
                "mode: random (Monte Carlo), lhs (Latin hypercube) or sobol; grid, zip and "
                "sets take 'values:' or 'sets:'",
            )
        )
    for key in ("values", "sets"):
        if key in node.value:
            problems.append(
                _bad(
                    f"'random' and {key!r} exclude each other",
                    node.key_locs.get(key, node.loc),
                    "one of them",
                    "both",
                    "a sampled design varies only the globals under random:; fix the others "
                    "with --set NAME=VALUE",
                )
            )
    n_node, seed_node = node.get("n"), node.get("seed")
    n, n_msg = _integer(n_node, "n", 1, None)
    if n_node is None:
        problems.append(_bad("a sampled design needs 'n'", node.loc, "n: 1000 (runs)", "no n"))
    elif n is None:
        problems.append(_bad(n_msg, n_node.loc, "a number of runs (n: 1000)", repr(n_node.value)))
    elif n > max_runs:
        problems.append(
            _bad(
                f"n: {n:,} runs, over the limit of {max_runs:,}",
                n_node.loc,
                f"at most {max_runs:,} runs",
                f"{n:,}",
                "a smaller n, or raise the limit with --max-runs N",
            )
        )
    elif mode == "sobol" and n & (n - 1):
        lo = 1 << (n.bit_length() - 1)
        problems.append(
            _bad(
                "Sobol' points need n a power of 2 (their balance is lost otherwise)",
                n_node.loc,
                "n: 2**k",
                str(n),
                f"n: {lo} or n: {2 * lo}, or mode: lhs for any n",
            )
        )
    seed, seed_msg = _integer(seed_node, "seed", 0, 0)
    if seed is None:
        expected = "an integer >= 0 (seed: 42)"
        problems.append(_bad(seed_msg, seed_node.loc, expected, repr(seed_node.value)))
    section = node.value.get("random")
    dists: list[Distribution] = []
    if section is None or not section.is_map or not section.value:
        problems.append(
            _bad(
                "'random' must map globals to distributions",
                section.loc if section is not None else node.loc,
                "random: {c: normal 5 um 0.5 um, ps: uniform 7 MPa .. 9 MPa}",
                repr(section.plain()) if section is not None else "nothing",
            )
        )
    else:
        for name, dnode in section.value.items():
            d = distribution(name, dnode, problems)
            if d is not None:
                dists.append(d)
    if problems:
        raise DiagramError(problems)
    assert n is not None and seed is not None
    return SampledDesign(mode, n, seed, tuple(dists), _sample(mode, n, seed, dists))


def _sample(mode: str, n: int, seed: int, dists: list[Distribution]) -> np.ndarray:
    import numpy as np

    rng = np.random.default_rng(seed)
    if mode == "random":
        out = np.empty((n, len(dists)))
        for j, d in enumerate(dists):  # one generator, column after column: reproducible
            if d.kind == "uniform":
                out[:, j] = rng.uniform(d.a, d.b, n)
            elif d.kind == "normal":
                out[:, j] = rng.normal(d.a, d.b, n)
            else:
                out[:, j] = rng.lognormal(*d.log_parameters(), n)
        return out
    from scipy.stats import qmc

    engine = (
        qmc.LatinHypercube(len(dists), rng=rng)
        if mode == "lhs"
        else qmc.Sobol(len(dists), scramble=True, rng=rng)
    )
    # a point on 0 or 1 would map to an infinite normal value
    u = np.clip(engine.random(n), 2.0**-53, 1.0 - 2.0**-53)
    return np.column_stack([d.ppf(u[:, j]) for j, d in enumerate(dists)])


# ---- one distribution ------------------------------------------------------------------------
def distribution(name: str, node: Node, problems: list[Problem]) -> Distribution | None:
    """``name: kind ARGS`` read from ``node`` (its problems appended, located at the node)."""
    text = node.value if isinstance(node.value, str) else None
    if text is None:
        problems.append(
            _bad(
                f"{name!r}: a distribution is written as text",
                node.loc,
                "uniform LOW .. HIGH | normal MEAN SD | lognormal MEAN SD",
                repr(node.plain()),
            )
        )
        return None
    kind, _, rest = text.strip().partition(" ")
    if kind not in DISTRIBUTIONS:
        problems.append(
            _bad(
                f"{name!r}: unknown distribution {kind!r}",
                node.loc,
                " | ".join(DISTRIBUTIONS),
                repr(text),
                suggest(kind, DISTRIBUTIONS),
            )
        )
        return None
    try:
        parts = split_values(kind, rest)
        a, b, unit = pair_si(parts)
    except ValueError as exc:  # a UnitProblem too (a ValueError), with its hint
        hint = getattr(exc, "hint", None)
        problems.append(_bad(f"{name!r}: {exc}", node.loc, FORMS[kind], repr(text), hint))
        return None
    what = None
    if kind == "uniform" and not a < b:
        what, expected = "LOW must be below HIGH", "uniform LOW .. HIGH with LOW < HIGH"
    elif kind != "uniform" and not b > 0:
        what, expected = "the standard deviation must be > 0", f"{kind} MEAN SD with SD > 0"
    elif kind == "lognormal" and not a > 0:
        what, expected = "a lognormal value is positive: its mean must be > 0", "MEAN > 0"
    if what:
        hint = "a fixed value goes in --set NAME=VALUE" if kind != "uniform" and b == 0 else None
        problems.append(_bad(f"{name!r}: {what}", node.loc, expected, repr(text), hint))
        return None
    return Distribution(name, kind, a, b, unit, node.loc)


def split_values(kind: str, rest: str) -> list[str]:
    """The two values of ``rest``: around ``..`` (uniform), ``+-``/``±``/``,`` (normal,
    lognormal), else where the second number starts (``5 um 0.5 um``)."""
    seps = ("..",) if kind == "uniform" else ("+-", "±", ",")
    for sep in seps:
        if sep in rest:
            parts = [p.strip() for p in rest.split(sep)]
            if len(parts) != 2 or not all(parts):
                raise ValueError(f"two values around {sep!r}")
            return parts
    if kind == "uniform":
        raise ValueError("LOW and HIGH are separated by '..'")
    words = rest.split()
    for k in range(1, len(words)):
        if _NUMBER.match(words[k]) and not words[k - 1].endswith(_OPERATORS):
            return [" ".join(words[:k]), " ".join(words[k:])]
    raise ValueError("two values, MEAN and SD")


def pair_si(parts: list[str]) -> tuple[float, float, str]:
    """Both values in SI and their SI unit; a bare number takes the other's unit."""
    from .signal_units import spelling
    from .units import quantity

    qa, qb = (quantity(p) for p in parts)  # a UnitProblem names what it cannot read
    bare_a, bare_b = (is_bare_number(q, p) for q, p in zip((qa, qb), parts, strict=True))
    if bare_a and not bare_b:
        qa = qa.magnitude * qb.units
    elif bare_b and not bare_a:
        qb = qb.magnitude * qa.units
    if qa.dimensionality != qb.dimensionality:
        raise ValueError(f"{parts[0]} and {parts[1]} have different dimensions")
    if not (qa._is_multiplicative and qb._is_multiplicative):
        raise ValueError("a temperature with an offset (degC, degF): write it in K")
    sa, sb = qa.to_base_units(), qb.to_base_units()
    a, b = float(sa.magnitude), float(sb.to(sa.units).magnitude)
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError("values must be finite")
    unit = "" if sa.dimensionless and not _is_angle(sa) else spelling(sa.units)
    return a, b, "" if unit == "1" else unit


def is_bare_number(q: Any, text: str) -> bool:
    return bool(_NUMBER.fullmatch(text.strip())) and q.dimensionless


def _is_angle(q: Any) -> bool:
    return "radian" in str(q.units)
