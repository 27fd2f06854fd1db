"""Signature lines vs function lines in a libraries/ tree (issue 10's boilerplate count).

    python3 tests/count_signature_lines.py [LIBRARIES_DIR]

Not a test.  A function's lines: from its ``def`` (decorators excluded) to its last line
(``end_lineno``), blank lines and docstring included.  Its signature lines: every physical line
of the ``def`` statement, from the ``def`` to the line before its first statement (a docstring
is the first statement).  Counted for every function and method in every ``*.py`` under the
folder, and apart for the methods of classes (the block functions and their bases').
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path


def count(root: Path) -> dict[str, list[int]]:
    """``{"all" | "methods": [functions, function lines, signature lines]}``."""
    totals = {"all": [0, 0, 0], "methods": [0, 0, 0]}
    for path in sorted(root.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        methods = {
            id(node)
            for cls in ast.walk(tree)
            if isinstance(cls, ast.ClassDef)
            for node in cls.body
            if isinstance(node, ast.FunctionDef)
        }
        for node in ast.walk(tree):
            if not isinstance(node, ast.FunctionDef):
                continue
            lines = node.end_lineno - node.lineno + 1  # type: ignore[operator]
            signature = node.body[0].lineno - node.lineno
            for key in ("all", "methods") if id(node) in methods else ("all",):
                totals[key][0] += 1
                totals[key][1] += lines
                totals[key][2] += signature
    return totals


def main() -> int:
    default = Path(__file__).resolve().parents[1] / "libraries"
    root = Path(sys.argv[1]) if len(sys.argv) > 1 else default
    for key, (n, lines, signature) in count(root).items():
        share = 100.0 * signature / lines if lines else 0.0
        print(
            f"{key:<8} functions {n:4}  function lines {lines:5}  "
            f"signature lines {signature:4} ({share:.1f} %)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
