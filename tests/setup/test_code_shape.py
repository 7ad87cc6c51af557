"""The package keeps small modules and short functions: none over the limits below, so a
unit that starts doing several jobs is split before it grows, not after. The RFT kernels
included: numba inlines their per-face and per-foot pieces (``njit(inline="always")``), so
they are split like any other code at no cost in speed.

Size is counted in statements, not physical lines: ``ruff format`` puts each argument of a
long call on its own line, so the same code measures up to 1.7x longer formatted (the
argparse builder of cli/tune.py: 26 statements, 138 lines; trainer.train: 53 statements,
75 lines). A module counts the lines that start a statement; a function the statements
in its body, nested ones included.
"""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "lunarexp"
MAX_MODULE_STATEMENTS = 260
MAX_FUNCTION_STATEMENTS = 60


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        yield path.relative_to(PACKAGE).as_posix(), path.read_text(encoding="utf-8")


def _statement_lines(source: str) -> int:
    """How many lines start a statement."""
    return len({n.lineno for n in ast.walk(ast.parse(source)) if isinstance(n, ast.stmt)})


def _function_lengths(source: str):
    """(qualified name, statements in its body, nested ones included) of every function,
    methods and nested functions included."""
    found = []

    def visit(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                name = f"{prefix}{child.name}"
                if not isinstance(child, ast.ClassDef):
                    body = sum(isinstance(n, ast.stmt) for n in ast.walk(child)) - 1
                    found.append((name, body))
                visit(child, f"{name}.")
            else:
                visit(child, prefix)

    visit(ast.parse(source), "")
    return found


def test_no_module_is_longer_than_the_limit():
    long = {
        name: n for name, src in _modules() if (n := _statement_lines(src)) > MAX_MODULE_STATEMENTS
    }
    assert not long, f"modules over {MAX_MODULE_STATEMENTS} statements (split them by job): {long}"


def test_no_function_is_longer_than_the_limit():
    long = {
        f"{name}:{func}": n
        for name, src in _modules()
        for func, n in _function_lengths(src)
        if n > MAX_FUNCTION_STATEMENTS
    }
    assert not long, f"functions over {MAX_FUNCTION_STATEMENTS} statements (split them): {long}"


def test_the_length_of_a_function_counts_its_statements_not_its_lines():
    src = (
        "class A:\n    def f(self):\n        x = g(\n            1,\n            2,\n        )\n"
        "\n        if x:\n            return x\n\n\ndef g():\n    pass\n"
    )
    assert _function_lengths(src) == [("A.f", 3), ("g", 1)]
    assert _statement_lines(src) == 7
