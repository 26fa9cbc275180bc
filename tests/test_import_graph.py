"""The dependency rule of DESIGN.md, checked on the source: every import of every module points
down the graph motion -> contract -> loco3dfront / sampaug -> model -> pipelines, and no modules
import each other in a cycle. sampaug may use loco3dfront's 3D-FUTURE reader only."""

from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
LEVELS = {"motion": 0, "contract": 1, "loco3dfront": 2, "sampaug": 2, "model": 3, "pipelines": 4}
SAMPAUG_MAY_USE = {"loco3dfront.meshes", "loco3dfront.model_info"}


def _modules() -> dict[str, Path]:
    modules = {}
    for package in LEVELS:
        for path in sorted((REPO / package).rglob("*.py")):
            parts = path.relative_to(REPO).with_suffix("").parts
            modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return modules


def _imports(path: Path, top_level_only: bool = False) -> set[str]:
    """Modules of ours that `path` imports (anywhere, or only at module level)."""
    tree = ast.parse(path.read_text())
    nodes = tree.body if top_level_only else list(ast.walk(tree))
    names = set()
    for node in nodes:
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names |= {f"{node.module}.{alias.name}" for alias in node.names}
    return {n for n in names if n.split(".")[0] in LEVELS}


def test_every_import_points_down_the_graph():
    wrong = []
    for module, path in _modules().items():
        package = module.split(".")[0]
        for target in _imports(path):
            other = target.split(".")[0]
            if other == package:
                continue
            if LEVELS[other] > LEVELS[package]:
                wrong.append(f"{module} imports {target} (up the graph)")
            elif LEVELS[other] == LEVELS[package] and not (
                    package == "sampaug" and any(target.startswith(m) for m in SAMPAUG_MAY_USE)):
                wrong.append(f"{module} imports {target} (a sibling package)")
    assert not wrong, "\n".join(wrong)


def test_no_import_cycle_between_modules():
    modules = _modules()
    graph = {m: {t for t in _imports(p, top_level_only=True) if t in modules and t != m} for m, p in modules.items()}
    state: dict[str, int] = {}
    cycles = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycles.append(" -> ".join(stack[stack.index(nxt):] + [nxt]) if nxt in stack else f"{node} -> {nxt}")
            elif nxt not in state:
                visit(nxt, [*stack, nxt])
        state[node] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module, [module])
    assert not cycles, "\n".join(cycles)


def test_the_graph_test_sees_imports_inside_functions(tmp_path):
    bad = tmp_path / "m.py"
    bad.write_text("from pipelines.cli.main import main\n\ndef f():\n    import model.stages.train\n")
    assert _imports(bad) == {"pipelines.cli.main", "pipelines.cli.main.main", "model.stages.train"}
    assert _imports(bad, top_level_only=True) == {"pipelines.cli.main", "pipelines.cli.main.main"}
