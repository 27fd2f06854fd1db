"""Issue 11's friction/viscosity study: fig11's hold error, simulated and predicted, in one command.

    python3 diagrams/experiments/friction_study/run_study.py [--out DIR] [--jobs N] [--no-figures]

Runs the three sweep files beside this script on fig11 (``blockflow sweep``, compiled backend,
``friction=events``: exact stick-slip on the piston), predicts every run with
``diagrams/experiments/hold_error.py`` from the same overrides, and writes per study a CSV, a
Markdown table and a figure (predicted against simulated) into ``./friction_study_out/``
(the current directory) unless told otherwise; the committed results are regenerated only on
purpose, with ``--out diagrams/experiments/friction_study/results``.

- ``grid``: supply 5/7/9 MPa x load 3/5/7 MPa x valve clearance 2/5/10 um x Fc 0.5/2 kN;
- ``friction``: Fc 0..5 kN x Fs = 1, 1.5, 2 Fc, at 5 and 9 MPa supply;
- ``viscosity``: ISO VG 46 oil at 20..100 C x piston clearance 0/10/20/30 um, Fc = 1 kN.

A run that fails is reported as failed with NaN (until 4ef47f9 the compiled integration
stalled at ``Fs = Fc`` in 11 of the 156 runs and such runs were repeated with ``Fs = 1.001 Fc``;
README.md).  A hold counts as settled when the piston's largest speed over the hold's
last 0.1 s is below 1e-8 m/s (stuck, or creeping by less than 1 nm over the window).
"""

from __future__ import annotations

import argparse
import csv
import math
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import hold_error as he  # noqa: E402  (beside this folder, not a package)

FIG11 = HERE.parent.parent / "fig11_signal_feedback.yaml"
#: every run: exact stick-slip; max_step 1 ms keeps the committed results comparable with the
#: runs before the Fs = Fc stall was fixed (4ef47f9), which it made rarer (README.md)
COMMON = {"friction": "events", "experiment.max_step": "1 ms"}
#: study -> the globals its sweep file varies (the table's leading columns)
STUDIES = {
    "grid": ("ps", "pL", "c", "Fc"),
    "friction": ("ps", "Fc", "Fs"),
    "viscosity": ("fluid.viscosity", "gap.c", "Fc"),
}
TEMPERATURES = [20, 30, 40, 50, 60, 70, 80, 90, 100]  # C, the viscosity sweep's values
SETTLED_SPEED = 1e-8  # m/s
UM = 1e6


def sweep(study: str, sweeps: Path, jobs: int) -> list[dict[str, str]]:
    """``blockflow sweep`` of one study's file, metrics only; the rows of its summary.csv."""
    folder = sweeps / study
    cmd = [sys.executable, "-m", "blockflow", "sweep", str(FIG11)]
    cmd += ["--sweep-file", str(HERE / f"{study}.sweep.yaml"), "--backend", "compiled"]
    cmd += ["--no-traces", "--jobs", str(jobs), "--out", str(folder)]
    for name, value in COMMON.items():
        cmd += ["--set", f"{name}={value}"]
    print(f"{study}: {shlex.join(['blockflow', *cmd[3:]])}", file=sys.stderr)
    # a failed run makes the sweep exit 1 after writing the summary of every run: read it anyway
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "sweep.log", "w") as log:
        subprocess.run(cmd, check=False, stdout=log, stderr=subprocess.STDOUT)
    with open(folder / "summary.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def temperature_of(viscosity_si: float) -> float:
    """The sweep's temperature whose Walther viscosity this is (the file's values are checked)."""
    for t in TEMPERATURES:
        if abs(viscosity_si / he.iso_vg46_viscosity(t) - 1.0) < 1e-3:
            return float(t)
    raise ValueError(
        f"viscosity.sweep.yaml: {viscosity_si * 1e6:.5g} mm^2/s is no ISO VG 46 value of "
        f"{TEMPERATURES} C (hold_error.iso_vg46_viscosity): the file has drifted"
    )


def compare(study: str, rows: list[dict[str, str]]) -> list[dict[str, object]]:
    """One table row per run: the globals, the prediction, the simulation, their differences."""
    from blockflow.diagram import load_diagram

    table = []
    for r in rows:
        given = {k: r[k] for k in STUDIES[study]}
        d = load_diagram(str(FIG11), {**COMMON, **given})
        pr = he.problem_from_diagram(d)
        p = he.predict(pr)
        status = r["status"]
        if status == "ok":
            sim = {m: float(r[f"{m} [{u}]"]) for m, u in METRIC_UNITS.items()}
        else:
            status = "failed"
            sim = dict.fromkeys(METRIC_UNITS, math.nan)
        line: dict[str, object] = {
            "ps_MPa": pr.ps / 1e6,
            "pL_MPa": d.globals["pL"] / 1e6,
            "c_um": pr.c * UM,
            "Fc_kN": pr.Fc / 1e3,
            "Fs_kN": pr.Fs / 1e3,
        }
        if study == "viscosity":
            gap = d.instances["gap"].params
            line |= {
                "T_C": temperature_of(gap["nu"]),
                "nu_mm2s": gap["nu"] * 1e6,
                "gap_c_um": gap["c"] * UM,
                "g_m3_per_s_Pa": pr.g,
            }
        moving = [m for m in ("ext", "ret") if not sim[f"v_{m}"] < SETTLED_SPEED]
        line |= {
            "status": status,
            "settled": "yes" if not moving else "no: " + " ".join(moving),
            "x_bal_um": p.x_bal * UM,
            "Kp_MPa_per_um": p.Kp * 1e-12,
            "band_um": p.band * UM,
            "pred_ext_um": p.ext * UM,
            "sim_ext_um": sim["e_ext"] * UM,
            "pred_ret_um": p.ret * UM,
            "sim_ret_um": sim["e_ret"] * UM,
            "d_ext_um": (sim["e_ext"] - p.ext) * UM,
            "d_ret_um": (sim["e_ret"] - p.ret) * UM,
            "band_lo_um": p.band_lo * UM,
            "band_hi_um": p.band_hi * UM,
        }
        table.append(line)
    return table


METRIC_UNITS = {"e_ext": "m", "e_ret": "m", "v_ext": "m/s", "v_ret": "m/s"}
#: the Markdown table's columns per study (the CSV has them all)
MD_COLUMNS = {
    "grid": ["ps_MPa", "pL_MPa", "c_um", "Fc_kN"],
    "friction": ["ps_MPa", "Fc_kN", "Fs_kN"],
    "viscosity": ["T_C", "nu_mm2s", "gap_c_um"],
}
MD_COMMON = ["x_bal_um", "band_um", "pred_ext_um", "sim_ext_um", "d_ext_um", "pred_ret_um"]
MD_COMMON += ["sim_ret_um", "d_ret_um", "band_lo_um", "band_hi_um", "status", "settled"]


def agreement(table: list[dict[str, object]]) -> str:
    """Runs with Fs = Fc: the largest |simulated - predicted| over the settled ones; runs with
    Fs > Fc: how many rest inside the stiction band [band_lo, band_hi]; what was left out."""
    done = [r for r in table if r["settled"] == "yes" and r["status"] != "failed"]
    coulomb = [r for r in done if r["Fs_kN"] == r["Fc_kN"]]

    def worst(rows, m):
        return max((abs(float(r[f"d_{m}_um"])) for r in rows), default=math.nan)

    text = (
        f"{len(table)} runs; over the {len(coulomb)} settled ones with Fs = Fc the largest "
        f"|simulated - predicted| is {worst(coulomb, 'ext'):.2g} um after the extension and "
        f"{worst(coulomb, 'ret'):.2g} um after the retraction"
    )
    stiction = [r for r in done if r not in coulomb]
    if stiction:
        slack = 1e-3  # um: a rest at a band edge, within the integration tolerance
        inside = sum(
            float(r["band_lo_um"]) - slack
            <= float(r[f"sim_{m}_um"])
            <= float(r["band_hi_um"]) + slack
            for r in stiction
            for m in ("ext", "ret")
        )
        text += (
            f"; of the {2 * len(stiction)} rests of the {len(stiction)} settled runs with "
            f"Fs > Fc, {inside} lie inside the stiction band x(p_bal -/+ Fs/A1)"
        )
    left = len(table) - len(done)
    if left:
        text += f"; {left} not settled or failed (listed with their status)"
    return text + "."


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.4g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.3e}"
    return str(v)


def write_tables(study: str, table: list[dict[str, object]], out: Path) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    with open(out / f"{study}.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(table[0]))
        w.writeheader()
        w.writerows(table)
    cols = MD_COLUMNS[study] + MD_COMMON
    md = [
        f"# {study}: hold error e = x_m - x_p, predicted (hold_error.py) and simulated (fig11, "
        "compiled, friction: events)",
        "",
        agreement(table),
        "",
        "Simulated: the mean of e over the last 0.1 s of each hold; band: Fc/(A1 Kp); "
        "band_lo/hi: the rests x(p_bal -/+ Fs/A1) that bound any stuck piston.",
        "",
        "| " + " | ".join(cols) + " |",
        "|" + "---|" * len(cols),
    ]
    md += ["| " + " | ".join(_fmt(r[c]) for c in cols) + " |" for r in table]
    (out / f"{study}.md").write_text("\n".join(md) + "\n")
    return out / f"{study}.md"


def _column(table, key, where=lambda r: True):
    return [float(r[key]) for r in table if where(r)]


def figure_grid(table, plt, path: Path) -> None:
    """Predicted against simulated, both moves; the settled runs filled, the others hollow."""
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.6))
    for move, marker, color in (("ext", "o", "tab:red"), ("ret", "s", "tab:blue")):
        for settled in (True, False):

            def pick(r, settled=settled):
                return (r["settled"] == "yes") == settled and r["status"] != "failed"

            pred = _column(table, f"pred_{move}_um", pick)
            sim = _column(table, f"sim_{move}_um", pick)
            label = f"{'extension' if move == 'ext' else 'retraction'}" + (
                "" if settled else " (not settled)"
            )
            face = color if settled else "none"
            ax.scatter(pred, sim, marker=marker, facecolors=face, edgecolors=color, label=label)
            ax2.scatter(
                pred,
                [s - p for s, p in zip(sim, pred, strict=True)],
                marker=marker,
                facecolors=face,
                edgecolors=color,
            )
    lim = [0, max(_column(table, "pred_ext_um")) * 1.05]
    ax.plot(lim, lim, "k-", lw=0.8, label="simulated = predicted")
    ax.set(xlabel="predicted e [um]", ylabel="simulated e [um]")
    ax.set_title("fig11, ps 5-9 MPa, pL 3-7 MPa, c 2-10 um, Fc 0.5/2 kN", fontsize=9)
    ax.legend(fontsize=8)
    ax2.axhline(0, color="k", lw=0.8)
    ax2.set_yscale("symlog", linthresh=1e-4)
    ax2.set(xlabel="predicted e [um]", ylabel="simulated - predicted [um]")
    ax2.set_title("difference (linear within +-1e-4 um)", fontsize=9)
    for a in (ax, ax2):
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_friction(table, plt, path: Path) -> None:
    """Error against Fc per supply: predicted lines, simulated markers per Fs/Fc."""
    supplies = sorted({float(r["ps_MPa"]) for r in table})
    fig, axes = plt.subplots(1, len(supplies), figsize=(5.5 * len(supplies), 4.4), squeeze=False)
    for ax, ps in zip(axes[0], supplies, strict=True):
        rows = [r for r in table if float(r["ps_MPa"]) == ps]
        base = sorted((r for r in rows if r["Fs_kN"] == r["Fc_kN"]), key=lambda r: r["Fc_kN"])
        fc = _column(base, "Fc_kN")
        ax.plot(fc, _column(base, "pred_ext_um"), "r-", label="predicted, extension")
        ax.plot(fc, _column(base, "pred_ret_um"), "b-", label="predicted, retraction")
        x_bal = float(base[0]["x_bal_um"])
        band = [float(r["band_um"]) for r in base]
        ax.plot(fc, [x_bal + b for b in band], "r:", lw=0.8, label="x_bal +- Fc/(A1 Kp)")
        ax.plot(fc, [x_bal - b for b in band], "b:", lw=0.8)
        wide = sorted(
            (r for r in rows if abs(float(r["Fs_kN"]) - 2 * float(r["Fc_kN"])) < 1e-9),
            key=lambda r: r["Fc_kN"],
        )
        ax.fill_between(
            _column(wide, "Fc_kN"),
            _column(wide, "band_lo_um"),
            _column(wide, "band_hi_um"),
            color="0.85",
            label="stiction band x(p_bal -/+ Fs/A1), Fs = 2 Fc",
        )
        for ratio, marker in ((1.0, "o"), (1.5, "^"), (2.0, "s")):

            def pick(r, ratio=ratio):
                fc_, fs_ = float(r["Fc_kN"]), float(r["Fs_kN"])
                return fc_ > 0 and abs(fs_ - ratio * fc_) < 1e-9 * max(fs_, 1.0)

            for move, color in (("ext", "r"), ("ret", "b")):
                ax.plot(
                    _column(rows, "Fc_kN", pick),
                    _column(rows, f"sim_{move}_um", pick),
                    marker,
                    color=color,
                    mfc="none",
                    ms=6 if ratio == 1.0 else 4,
                    label=f"simulated, Fs = {ratio:g} Fc" if move == "ext" else None,
                )
        ax.set(xlabel="piston Coulomb friction Fc [kN]", ylabel="hold error e = x_m - x_p [um]")
        ax.set_title(f"supply {ps:g} MPa, load 3 MPa, c = 5 um", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_viscosity(table, plt, path: Path) -> None:
    """Error against oil temperature per piston clearance: predicted lines, simulated markers."""
    fig, ax = plt.subplots(figsize=(7.5, 4.6))
    clearances = sorted({float(r["gap_c_um"]) for r in table})
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    temps = [TEMPERATURES[0] + 0.5 * k for k in range(2 * (TEMPERATURES[-1] - TEMPERATURES[0]) + 1)]
    for cp, color in zip(clearances, colors, strict=False):
        rows = sorted((r for r in table if float(r["gap_c_um"]) == cp), key=lambda r: r["T_C"])
        t = _column(rows, "T_C")
        label = "sealed piston" if cp == 0 else f"piston clearance {cp:g} um"
        curves = [predicted_at(cp * 1e-6, float(rows[0]["Fc_kN"]) * 1e3, tc) for tc in temps]
        ax.plot(temps, [e * UM for e, _ in curves], "-", color=color, label=label)
        ax.plot(temps, [r * UM for _, r in curves], "--", color=color)
        ax.plot(t, _column(rows, "sim_ext_um"), "o", color=color, mfc="none")
        ax.plot(t, _column(rows, "sim_ret_um"), "s", color=color, mfc="none")
    ax.set(xlabel="oil temperature [C] (ISO VG 46, ASTM D341)", ylabel="hold error e [um]")
    ax.set_title(
        "Fc = 1 kN; lines predicted (solid: extension, dashed: retraction), markers simulated",
        fontsize=9,
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def predicted_at(gap_c: float, fc: float, t_celsius: float) -> tuple[float, float]:
    """hold_error's (ext, ret) for fig11 with this piston clearance, Fc and oil temperature."""
    from dataclasses import replace

    from blockflow.diagram import load_diagram

    key = (gap_c, fc)
    if key not in _BASE:
        d = load_diagram(str(FIG11), {**COMMON, "gap.c": f"{gap_c} m", "Fc": f"{fc} N"})
        _BASE[key] = (he.problem_from_diagram(d), d.instances["gap"].params)
    pr, gap = _BASE[key]
    mu = gap["rho"] * he.iso_vg46_viscosity(t_celsius)
    g = he.piston_leak_conductance(gap["D"], gap_c, gap["L"], mu, gap["ecc"]) if gap_c else 0.0
    p = he.predict(replace(pr, g=g))
    return p.ext, p.ret


_BASE: dict = {}

FIGURES = {"grid": figure_grid, "friction": figure_friction, "viscosity": figure_viscosity}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="friction_study_out")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--studies", default=",".join(STUDIES), help="comma-separated subset")
    ap.add_argument(
        "--sweeps", help="keep the sweeps' folders (summary.csv, sweep.log) here (default: none)"
    )
    a = ap.parse_args(argv)
    out = Path(a.out)
    studies = [s.strip() for s in a.studies.split(",") if s.strip()]
    unknown = [s for s in studies if s not in STUDIES]
    if unknown:
        print(f"error: unknown {unknown}; choose from {', '.join(STUDIES)}", file=sys.stderr)
        return 2
    plt = None
    if not a.no_figures:
        try:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ImportError:
            print("matplotlib missing: pip install -e '.[plot]' for the figures", file=sys.stderr)
    with tempfile.TemporaryDirectory() as tmp:
        sweeps = Path(a.sweeps) if a.sweeps else Path(tmp)
        for study in studies:
            table = compare(study, sweep(study, sweeps, a.jobs))
            md = write_tables(study, table, out)
            print(f"{md}: {agreement(table)}")
            if plt is not None:
                FIGURES[study](table, plt, out / f"{study}.png")
                print(f"wrote {out / f'{study}.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
