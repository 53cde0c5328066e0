"""The import graph keeps the architecture: each subpackage imports only those below it, there
is no circle, and the backpack (controllers/) imports nothing of the world."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from cyborgsim.constants import REPO_ROOT

# Bottom to top; a module may import its own subpackage and any earlier one (cyborgsim/__init__
# lists what each holds). controllers/ is the backpack, beside the world: the world may import it.
LAYERS = ("constants", "schema", "body", "worlds", "sensors", "scenario", "analysis", "runs",
          "training", "studies", "bench", "cli", "__main__")
FORBIDDEN_ON_BOARD = ("cyborgsim", "mujoco", "dm_control")


def _modules(package: str) -> dict[str, Path]:
    out = {}
    for f in sorted((REPO_ROOT / package).rglob("*.py")):
        name = ".".join(f.relative_to(REPO_ROOT).with_suffix("").parts)
        out[name.removesuffix(".__init__")] = f
    return out


def _imports(name: str, f: Path) -> set[str]:
    """Every module ``name`` imports (absolute names, relative imports resolved)."""
    pkg = name if f.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join([*parts, base] if base else parts)
            found.add(base)
            found.update(f"{base}.{a.name}" for a in node.names)
    return found


def _graph() -> dict[str, set[str]]:
    mods = {**_modules("cyborgsim"), **_modules("controllers")}
    return {n: {t for t in _imports(n, f) if t in mods and t != n} for n, f in mods.items()}


def _layer(module: str) -> int:
    part = module.split(".")[1] if module.count(".") else ""
    return LAYERS.index(part) if part in LAYERS else -1


@pytest.mark.parametrize("path", sorted((REPO_ROOT / "controllers").rglob("*.py")),
                         ids=lambda p: p.name)
def test_backpack_imports_nothing_of_the_world(path: Path) -> None:
    name = ".".join(path.relative_to(REPO_ROOT).with_suffix("").parts)
    bad = sorted(t for t in _imports(name, path) if t.split(".")[0] in FORBIDDEN_ON_BOARD)
    assert not bad, f"{path.name} imports {bad}"


def test_every_module_belongs_to_a_layer() -> None:
    loose = [m for m in _graph() if m.startswith("cyborgsim.") and _layer(m) < 0]
    assert not loose, f"modules outside the layers {LAYERS}: {loose}"


def test_no_upward_import() -> None:
    graph = _graph()
    upward = sorted(f"{m} -> {t}" for m, targets in graph.items() if m.startswith("cyborgsim.")
                    for t in targets if t.startswith("cyborgsim.") and _layer(t) > _layer(m))
    assert not upward, "imports against the layers:\n" + "\n".join(upward)


def test_no_import_circle() -> None:
    graph = _graph()
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for t in sorted(graph[m]):
            if state.get(t) == 1:
                return [*stack[stack.index(t):], t]
            if t not in state and (cycle := visit(t)):
                return cycle
        stack.pop()
        state[m] = 2
        return None

    cycles = [cycle for m in sorted(graph) if m not in state and (cycle := visit(m))]
    assert not cycles, "import circle: " + " -> ".join(cycles[0])
