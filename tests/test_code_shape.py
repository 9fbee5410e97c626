"""Every module of src/rvhmpc stays small: at most 500 lines, every function or method at most 80.

A function counts from its ``def`` line to its last line (docstring included, decorators not). A unit that
must stay longer says why in a comment of the fixed form ``# shape: long because <reason>``:

* a function: on the line of its ``def`` or of its first decorator, or on the line just above either;
* a module: in its header, i.e. anywhere before its first statement other than the docstring.

The checker itself is tested on small synthetic sources; the scan of the package is the last test.
"""

from __future__ import annotations

import ast
import io
import re
import tokenize
from dataclasses import dataclass
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "rvhmpc"
MAX_MODULE_LINES = 500
MAX_FUNCTION_LINES = 80
EXEMPTION = re.compile(r"#\s*shape:\s*long because\s+\S")


@dataclass(frozen=True)
class Offender:
    """A module or function over its limit."""

    path: str
    line: int
    name: str
    lines: int
    limit: int

    def __str__(self) -> str:
        return f"{self.path}:{self.line}  {self.name}  {self.lines} lines (limit {self.limit})"


def _exempt_lines(source: str) -> set[int]:
    """Line numbers (1-based) that carry a ``# shape: long because <reason>`` comment."""
    tokens = tokenize.generate_tokens(io.StringIO(source).readline)
    return {t.start[0] for t in tokens if t.type == tokenize.COMMENT and EXEMPTION.match(t.string)}


def _header_end(tree: ast.Module, n_lines: int) -> int:
    """Last line of the module header: the line before the first statement that is not the docstring."""
    body = tree.body
    first = body[0] if body else None
    if (
        isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
    ):
        body = body[1:]
    return body[0].lineno - 1 if body else n_lines


def _functions(tree: ast.Module) -> list[tuple[str, ast.FunctionDef | ast.AsyncFunctionDef]]:
    """Every function and method with its qualified name (``Class.method``, ``outer.inner``)."""
    found: list[tuple[str, ast.FunctionDef | ast.AsyncFunctionDef]] = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                found.append((prefix + child.name, child))
                visit(child, f"{prefix}{child.name}.")
            elif isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}{child.name}.")
            else:
                visit(child, prefix)

    visit(tree, "")
    return found


def module_offenders(source: str, path: str) -> list[Offender]:
    """The module and functions of ``source`` over their limits and without an exemption comment."""
    tree = ast.parse(source, filename=path)
    exempt = _exempt_lines(source)
    n_lines = len(source.splitlines())
    out: list[Offender] = []
    if n_lines > MAX_MODULE_LINES and not any(line <= _header_end(tree, n_lines) for line in exempt):
        out.append(Offender(path, 1, "<module>", n_lines, MAX_MODULE_LINES))
    for name, fn in _functions(tree):
        size = (fn.end_lineno or fn.lineno) - fn.lineno + 1
        first = fn.decorator_list[0].lineno if fn.decorator_list else fn.lineno
        marks = {fn.lineno, fn.lineno - 1, first, first - 1}
        if size > MAX_FUNCTION_LINES and not marks & exempt:
            out.append(Offender(path, fn.lineno, name, size, MAX_FUNCTION_LINES))
    return out


def package_offenders(root: Path, base: Path | None = None) -> list[Offender]:
    """Offenders of every ``*.py`` under ``root``, with paths relative to ``base`` (default: its parent)."""
    base = root.parent if base is None else base
    out: list[Offender] = []
    for file in sorted(root.rglob("*.py")):
        out.extend(module_offenders(file.read_text(encoding="utf-8"), str(file.relative_to(base))))
    return out


def report(offenders: list[Offender]) -> str:
    """The failure message: one offender per line, largest first."""
    lines = [str(o) for o in sorted(offenders, key=lambda o: -o.lines)]
    return (
        f"{len(offenders)} units over the size limits (split them, or say why with "
        f"'# shape: long because <reason>'):\n  " + "\n  ".join(lines)
    )


# ---------------------------------------------------------------- the checker on synthetic sources
def _function(n_lines: int, name: str = "f", indent: str = "") -> str:
    """Source of a function of exactly ``n_lines`` lines (def, docstring, body)."""
    body = [f'{indent}    """Doc."""'] + [f"{indent}    x = {i}" for i in range(n_lines - 2)]
    return "\n".join([f"{indent}def {name}():", *body]) + "\n"


@pytest.mark.parametrize(("size", "flagged"), [(80, False), (81, True)])
def test_function_limit_is_80_lines_def_to_end(size: int, flagged: bool) -> None:
    src = _function(size)
    assert len(src.splitlines()) == size
    found = module_offenders(src, "m.py")
    assert [(o.name, o.lines) for o in found] == ([("f", 81)] if flagged else [])


def test_decorators_do_not_count_and_methods_are_qualified() -> None:
    src = "class C:\n    @staticmethod\n    @other\n" + _function(80, "g", indent="    ")
    assert module_offenders(src, "m.py") == []
    src = "class C:\n" + _function(81, "g", indent="    ")
    assert [(o.name, o.line, o.lines) for o in module_offenders(src, "m.py")] == [("C.g", 2, 81)]
    nested = "def outer():\n" + _function(81, "inner", indent="    ")
    assert {o.name for o in module_offenders(nested, "m.py")} == {"outer", "outer.inner"}


@pytest.mark.parametrize(
    ("prefix", "suffix", "exempt"),
    [
        ("", "  # shape: long because a numba kernel inlines its loops", True),
        ("# shape: long because one LP per facet, unrolled for clarity\n", "", True),
        ("# shape: long because the decorator line counts too\n@dec\n", "", True),
        ("#shape:long because tight spacing is fine\n", "", True),
        ("# shape: long because\n", "", False),  # no reason given
        ("# shape: long because two lines above\n\n", "", False),
        ("# shape: short\n", "", False),
        ('X = "# shape: long because inside a string"\n', "", False),
    ],
)
def test_function_exemption_comment(prefix: str, suffix: str, exempt: bool) -> None:
    lines = _function(90).splitlines()
    lines[0] += suffix
    found = module_offenders(prefix + "\n".join(lines) + "\n", "m.py")
    assert (found == []) is exempt


def test_module_limit_and_header_exemption() -> None:
    body = "".join(f"x{i} = {i}\n" for i in range(499))
    assert module_offenders('"""Doc."""\n' + body, "m.py") == []
    long = '"""Doc."""\n' + body + "y = 0\n"
    assert [(o.name, o.lines) for o in module_offenders(long, "m.py")] == [("<module>", 501)]
    header = "# shape: long because the generated tables of eq. 11 live here\n"
    assert module_offenders(header + long, "m.py") == []
    after_doc = '"""Doc."""\n' + header + body + "y = 0\n"
    assert module_offenders(after_doc, "m.py") == []
    in_body = '"""Doc."""\nimport os\n' + header + body
    assert [o.name for o in module_offenders(in_body, "m.py")] == ["<module>"]


def test_report_lists_every_offender_with_its_size(tmp_path: Path) -> None:
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "a.py").write_text(_function(95, "big") + _function(10, "small"))
    (pkg / "sub" / "b.py").write_text("".join(f"x{i} = {i}\n" for i in range(520)) + _function(82, "h"))
    found = package_offenders(pkg)
    assert {(o.path, o.name, o.lines) for o in found} == {
        ("pkg/a.py", "big", 95),
        ("pkg/sub/b.py", "<module>", 602),
        ("pkg/sub/b.py", "h", 82),
    }
    msg = report(found)
    assert msg.startswith("3 units over the size limits")
    assert msg.index("<module>  602 lines") < msg.index("big  95 lines") < msg.index("h  82 lines")


def test_scan_sees_the_whole_package() -> None:
    files = {str(p.relative_to(SRC)) for p in SRC.rglob("*.py")}
    assert {"__init__.py", "cli/__init__.py", "sets/polytope.py", "sets/algebra.py"} <= files
    assert len(files) > 20


# ---------------------------------------------------------------- the package
def test_every_module_and_function_is_small() -> None:
    found = package_offenders(SRC, base=SRC.parents[1])
    assert not found, report(found)
