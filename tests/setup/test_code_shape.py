"""The package keeps small modules and short functions: none over the limits below, so a
unit that starts doing several jobs is split before it grows, not after. The RFT kernels
included: numba inlines their per-face and per-foot pieces (``njit(inline="always")``), so
they are split like any other code at no cost in speed.
"""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "lunarexp"
MAX_MODULE_LINES = 450
MAX_FUNCTION_LINES = 80


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        yield path.relative_to(PACKAGE).as_posix(), path.read_text(encoding="utf-8")


def _function_lengths(source: str):
    """(qualified name, lines from ``def`` to the last line of its body) of every function,
    methods and nested functions included."""
    found = []

    def visit(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                name = f"{prefix}{child.name}"
                if not isinstance(child, ast.ClassDef):
                    found.append((name, child.end_lineno - child.lineno + 1))
                visit(child, f"{name}.")
            else:
                visit(child, prefix)

    visit(ast.parse(source), "")
    return found


def test_no_module_is_longer_than_the_limit():
    long = {
        name: len(src.splitlines())
        for name, src in _modules()
        if len(src.splitlines()) > MAX_MODULE_LINES
    }
    assert not long, f"modules over {MAX_MODULE_LINES} lines (split them by job): {long}"


def test_no_function_is_longer_than_the_limit():
    long = {
        f"{name}:{func}": n
        for name, src in _modules()
        for func, n in _function_lengths(src)
        if n > MAX_FUNCTION_LINES
    }
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines (split them): {long}"


def test_the_length_of_a_function_counts_from_def_to_its_last_line():
    src = "class A:\n    def f(self):\n        x = 1\n\n        return x\n\n\ndef g():\n    pass\n"
    assert _function_lengths(src) == [("A.f", 4), ("g", 2)]
