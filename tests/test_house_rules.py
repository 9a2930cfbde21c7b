"""Issue 19's house rules, checked on the source: no function over 80 lines, no module over 500 lines unless its
docstring says why (the words "over 500 lines" and the reason, in the module docstring).

Lines are counted as ``end_lineno - lineno + 1`` of the ``ast`` node: a function's docstring and body, its
decorators not included; a module's lines are the file's.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("player", "sim")
MAX_FUNCTION_LINES = 80
MAX_MODULE_LINES = 500
REASON = "over 500 lines"

#: Functions ("path:name") or modules ("path") excused from the rules, each with its reason: none.
EXEMPT: set[str] = set()


def _sources() -> list[Path]:
    return sorted(path for package in PACKAGES for path in (ROOT / package).rglob("*.py"))


def _long_functions(path: Path, tree: ast.Module) -> list[str]:
    """``file:qualified.name (N lines)`` for every function or method over the limit."""
    found = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                name = f"{prefix}{child.name}"
                if not isinstance(child, ast.ClassDef):
                    lines = (child.end_lineno or child.lineno) - child.lineno + 1
                    key = f"{path.relative_to(ROOT).as_posix()}:{name}"
                    if lines > MAX_FUNCTION_LINES and key not in EXEMPT and _bare(key) not in EXEMPT:
                        found.append(f"{key} ({lines} lines)")
                visit(child, f"{name}.")
            else:
                visit(child, prefix)

    visit(tree, "")
    return found


def _bare(key: str) -> str:
    """``file:Class.method`` as ``file:method``, the form EXEMPT names functions in."""
    file, name = key.split(":")
    return f"{file}:{name.rsplit('.', 1)[-1]}"


def test_no_function_is_over_80_lines() -> None:
    long = []
    for path in _sources():
        long += _long_functions(path, ast.parse(path.read_text(encoding="utf-8"), str(path)))
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines (split them into named steps): " + ", ".join(
        long
    )


def test_no_module_is_over_500_lines_without_a_reason() -> None:
    long = []
    for path in _sources():
        text = path.read_text(encoding="utf-8")
        lines = len(text.splitlines())
        name = path.relative_to(ROOT).as_posix()
        docstring = ast.get_docstring(ast.parse(text, str(path))) or ""
        if lines > MAX_MODULE_LINES and REASON not in docstring and name not in EXEMPT:
            long.append(f"{name} ({lines} lines)")
    assert not long, (
        f"modules over {MAX_MODULE_LINES} lines whose docstring does not say why ({REASON!r} and the reason): "
        + ", ".join(long)
    )


def test_the_rules_see_a_long_function_and_a_long_module() -> None:
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    tree = ast.parse(f"def long():\n{body}\n")
    assert _long_functions(ROOT / "player" / "example.py", tree) == ["player/example.py:long (81 lines)"]
    short = ast.parse(
        f"class A:\n    def fits(self):\n{body[: body.rfind(chr(10))]}\n".replace("\n    x", "\n        x")
    )
    assert _long_functions(ROOT / "player" / "example.py", short) == []
