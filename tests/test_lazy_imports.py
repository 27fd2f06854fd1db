"""Start-up stays quick: the CLI and ``import blockflow`` load no scipy, pint or networkx until a
command needs them (issue 9).  Each check runs in a fresh interpreter: this test process has
imported everything already.  A new top-level import of a heavy package in ``blockflow/__init__``,
``cli`` or a module they import makes these fail; import it inside the function that uses it."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("scipy", "pint", "networkx")


def loaded_after(code: str) -> list[str]:
    """The heavy packages in ``sys.modules`` after running ``code`` in a fresh interpreter."""
    probe = textwrap.dedent(code) + textwrap.dedent(
        f"""
        import json, sys
        sys.stdout = sys.__stdout__
        print(json.dumps(sorted({{m.split(".")[0] for m in sys.modules}} & set({HEAVY!r}))))
        """
    )
    r = subprocess.run(
        [sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_import_cli_loads_no_heavy_package():
    assert loaded_after("import blockflow.cli") == []


def test_import_blockflow_loads_no_heavy_package():
    assert loaded_after("import blockflow, blockflow.errors") == []


@pytest.mark.parametrize("argv", [["--help"], ["run", "--help"], ["check", "--help"]])
def test_help_loads_no_heavy_package(argv):
    code = f"""
        import contextlib, io, sys
        import blockflow.cli
        with contextlib.redirect_stdout(io.StringIO()):
            try:
                blockflow.cli.main({argv!r})
            except SystemExit as exc:
                assert exc.code == 0, exc.code
        """
    assert loaded_after(code) == []


def test_public_names_still_load_on_use():
    """Lazy names resolve to the same objects as the modules that define them."""
    code = """
        import blockflow
        from blockflow import Block, Diagram, compile_diagram, load_diagram, simulate
        from blockflow.block import Block as B
        from blockflow.solve import simulate as s
        assert Block is B and simulate is s
        assert set(blockflow.__all__) <= set(dir(blockflow))
        for name in blockflow.__all__:
            getattr(blockflow, name)
        try:
            blockflow.no_such_name
        except AttributeError:
            pass
        else:
            raise AssertionError("no AttributeError")
        """
    assert set(loaded_after(code)) == set(HEAVY)  # the solver needs them all: loaded on use
