"""Benchmark: fig11 in blockflow against the shared hand-written scipy reference, one process.

    python3 tests/benchmark_fig11.py [--repeat 7] [--detailed]

For the ramp and the staircase input it
1. runs the reference (``digital_cylinder.simulate``, LSODA, rtol 1e-8: its own CLI setting) and
   blockflow's fig11 (LSODA, rtol 1e-8, atol = rtol x nominal = the reference's atol) alternately,
   ``--repeat`` times each, and takes the median wall time of the solve (model set-up and
   compilation excluded on both sides);
2. checks that both are "the same work" (benchmark.md): piston displacement on the 0.1 ms grid
   within 0.05 um of a tight reference (DOP853, rtol 1e-10) everywhere;
3. prints the ratio blockflow / reference.  Two blockflow rows: recording the variables the
   reference produces (x_m, x_p, v, p1: the same work), and recording every output the diagram
   keeps (valve areas, flows, forces too: more work than the reference does).
``--detailed`` also times diagrams/detailed_screw_feedback.yaml relative to fig11.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from paper_reference import (  # noqa: E402
    FIG11,
    REFERENCE,
    ROOT,
    on_grid,
    reference_module,
    reference_params,
    reference_trace,
)

import blockflow  # noqa: E402
from blockflow.errors import Location  # noqa: E402

SAME_WORK = ("command.y", "piston.x", "piston.v", "cap.p")
CASE = ("9 MPa", "3 MPa", "400 Hz")
TOL = 0.05e-6


def compiled(path: Path, form: str, keep: tuple[str, ...] | None):
    d = blockflow.load_diagram(path, {"form": form})
    if keep is not None:
        d.outputs = [(name, Location("benchmark")) for name in keep]
    return blockflow.compile_diagram(d)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--detailed", action="store_true", help="also time the detailed model")
    a = ap.parse_args()
    if not REFERENCE.is_file():
        print(
            f"{REFERENCE} not found: this benchmark times blockflow against the shared "
            "hand-written reference model, which a plain clone does not have",
            file=sys.stderr,
        )
        return 2
    dc = reference_module()
    print(
        f"case: ps={CASE[0]}, pL={CASE[1]}, f={CASE[2]}; LSODA rtol 1e-8; "
        f"median of {a.repeat} runs each"
    )
    print(
        f"{'input':<10} {'reference':>10} {'blockflow':>10} {'ratio':>6} "
        f"{'bf (all outputs)':>17} {'ratio':>6}  {'max err ref':>12} {'max err bf':>11}"
    )
    ok = True
    fig11_walls = {}
    for form in ("ramp", "staircase"):
        p = reference_params(*CASE, form)
        same = compiled(FIG11, form, SAME_WORK)
        full = compiled(FIG11, form, None)
        ref_w, bf_w, full_w = [], [], []
        for _ in range(a.repeat):
            ref_w.append(dc.simulate(p, method="LSODA", rtol=1e-8)["wall"])
            bf_w.append(blockflow.simulate(same).stats["wall_time"])
            full_w.append(blockflow.simulate(full).stats["wall_time"])
        # the same work? both against the tight reference on the 0.1 ms grid
        grid, x_tight = reference_trace(*CASE, form, method="DOP853", rtol=1e-10)
        _, x_ref = reference_trace(*CASE, form)
        tr = blockflow.simulate(same)
        x_bf = on_grid(tr.t, tr["piston.x"], grid)
        e_ref = float(np.max(np.abs(x_ref - x_tight)))
        e_bf = float(np.max(np.abs(x_bf - x_tight)))
        ok &= e_ref < TOL and e_bf < TOL
        r, b, f = (statistics.median(w) for w in (ref_w, bf_w, full_w))
        fig11_walls[form] = b
        print(
            f"{form:<10} {r:>9.3f}s {b:>9.3f}s {b / r:>6.2f} {f:>16.3f}s {f / r:>6.2f}  "
            f"{e_ref * 1e6:>9.2e}um {e_bf * 1e6:>8.2e}um"
        )
    print(
        f"accuracy criterion (both within {TOL * 1e6:g} um of DOP853 rtol 1e-10): "
        f"{'passed' if ok else 'FAILED'}"
    )
    if a.detailed:
        path = ROOT / "diagrams" / "detailed_screw_feedback.yaml"
        for form in ("ramp", "staircase"):
            m = compiled(path, form, SAME_WORK)
            w = statistics.median(
                blockflow.simulate(m).stats["wall_time"] for _ in range(max(1, a.repeat // 3))
            )
            print(f"detailed model, {form}: {w:.3f} s = {w / fig11_walls[form]:.1f} x fig11")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
