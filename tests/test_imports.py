"""Imports flow one way (docs/architecture.md): no module imports from a higher layer, and no cycles.

Every import of src/rvhmpc is parsed with ``ast``, module-level and function-level alike (a lazy import
that goes upwards is still a back-edge). The top-level ``rvhmpc/__init__.py`` is a lazy facade over every
layer and is not a layer itself.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parent.parent / "src" / "rvhmpc"

#: Layer of each top-level module or subpackage of rvhmpc (docs/architecture.md).
LAYERS = {
    "errors": 0,
    "constants": 0,
    "config": 0,
    "types": 0,
    "rotations": 0,
    "sets": 1,
    "models": 2,
    "tube": 3,
    "mpc": 4,
    "control": 5,
    "platform": 6,
    "plants": 6,
    "mission": 7,
    "bridge": 8,
    "experiments": 8,
    "report": 9,
    "cli": 10,
}


def _modules() -> dict[str, Path]:
    out = {}
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(path: Path, module: str) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    pkg = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("rvhmpc")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")
                base = base[: len(base) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            if name.startswith("rvhmpc"):
                found.add(name)
                found |= {f"{name}.{a.name}" for a in node.names}
    return found


def _layer_key(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    graph = {}
    for name, path in mods.items():
        if name == "rvhmpc":
            continue
        targets = set()
        for imp in _imports(path, name):
            while imp and imp not in mods:  # "rvhmpc.x.y.Name" -> "rvhmpc.x.y"
                imp = imp.rsplit(".", 1)[0] if "." in imp else ""
            if imp and imp != name and imp != "rvhmpc":
                targets.add(imp)
        graph[name] = targets
    return graph


def test_every_module_has_a_layer():
    missing = sorted({_layer_key(m) for m in _modules() if m != "rvhmpc"} - set(LAYERS))
    assert not missing, f"add these to LAYERS (and docs/architecture.md): {missing}"


def test_no_import_from_a_higher_layer():
    bad = []
    for mod, targets in _graph().items():
        lm = LAYERS[_layer_key(mod)]
        for t in targets:
            lt = LAYERS[_layer_key(t)]
            if lt > lm:
                bad.append(f"{mod} (layer {lm}) imports {t} (layer {lt})")
    assert not bad, "back-edges:\n" + "\n".join(sorted(bad))


def test_no_import_cycles():
    graph = _graph()
    state: dict[str, int] = {}
    cycles = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                cycles.append(" -> ".join(stack[stack.index(nxt) :] + [nxt]))
            elif nxt not in state:
                visit(nxt, stack + [nxt])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    # A package's __init__ re-exporting its own submodules is not a cycle of the design.
    real = [
        c for c in cycles if len({p.split(".")[1] for p in c.split(" -> ")}) > 1 or _is_submodule_cycle(c)
    ]
    assert not real, "import cycles:\n" + "\n".join(real)


def _is_submodule_cycle(cycle: str) -> bool:
    """A cycle inside one package that does not go through the package's own __init__."""
    nodes = cycle.split(" -> ")
    pkg = ".".join(nodes[0].split(".")[:2])
    return pkg not in nodes


@pytest.mark.parametrize(
    "name",
    [
        "RobustVHMPC",
        "UAVController",
        "simulate",
        "run_landing",
        "LandingPilot",
        "LandingResult",
        "VehicleState",
        "load_config",
        "design_tubes",
    ],
)
def test_public_api(name):
    import rvhmpc

    assert name in rvhmpc.__all__ and getattr(rvhmpc, name) is not None
