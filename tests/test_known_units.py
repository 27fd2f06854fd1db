"""The block library's unit declarations are checked without importing pint once pint has
accepted them (``units.check_unit``: the units it accepted, remembered in the user's cache per
pint version and ``units.py`` source); a unit pint does not know still fails, warm or cold.
Each check runs in a fresh interpreter with a cache folder of the test's own."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PROBE = """
import json, sys
from blockflow.registry import registry
blocks = registry()
problem = None
try:
    from blockflow.units import check_unit
    check_unit(sys.argv[1])
except Exception as exc:
    problem = type(exc).__name__
print(json.dumps([len(blocks), "pint" in sys.modules, problem]))
"""


def probe(cache: Path, unit: str) -> tuple[int, bool, str | None]:
    env = {**os.environ, "XDG_CACHE_HOME": str(cache)}
    r = subprocess.run(
        [sys.executable, "-c", PROBE, unit],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    n, pint_loaded, problem = json.loads(r.stdout.strip().splitlines()[-1])
    return n, pint_loaded, problem


def test_a_warm_library_import_needs_no_pint_and_a_wrong_unit_still_fails(tmp_path):
    n, cold_pint, ok = probe(tmp_path, "MPa")
    assert n > 50 and cold_pint and ok is None  # the first process asked pint about every unit
    files = list((tmp_path / "blockflow").glob("pint-*/known-units-*.txt"))
    assert len(files) == 1
    known = set(files[0].read_text().split())
    assert {"m", "Pa", "m**3/s"} & known  # units the library declares
    n2, warm_pint, ok = probe(tmp_path, "MPa")
    assert n2 == n and not warm_pint and ok is None
    # a unit pint does not know goes to pint (loaded for it), which refuses it, warm as cold
    _, asked, problem = probe(tmp_path, "MPaa")
    assert asked and problem is not None
    assert "MPaa" not in files[0].read_text().split()
