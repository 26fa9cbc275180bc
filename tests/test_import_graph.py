"""The dependency rule of DESIGN.md, checked on the source: every import of every module points
down the graph motion -> contract -> loco3dfront / sampaug -> model -> pipelines, and no modules
import each other in a cycle. sampaug may use loco3dfront's 3D-FUTURE reader only.

Inside `model` and `pipelines` the sub-packages have layers of their own (`SUBLAYERS`, as their
`__init__` docstrings say): an import points to a lower layer or inside its own sub-package;
`model.nav` and `model.body` never import each other; only `pipelines.cli` parses arguments.
No module name repeats its folder (`model/body/body_data.py` is `model/body/data.py`)."""

from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
LEVELS = {"motion": 0, "contract": 1, "loco3dfront": 2, "sampaug": 2, "model": 3, "pipelines": 4}
SAMPAUG_MAY_USE = {"loco3dfront.meshes", "loco3dfront.model_info"}
SUBLAYERS = {
    "model": {"model.core": 0, "model.synthetic": 0, "model.nav": 1, "model.body": 1, "model.evaluator": 2,
              "model.stages": 2},
    "pipelines": {"pipelines.checks": 0, "pipelines.progress": 0, "pipelines.jobs": 0, "pipelines.build": 1, "pipelines.train": 2,
                  "pipelines.generation": 2, "pipelines.viewer": 2, "pipelines.evaluation": 3, "pipelines.bench": 3,
                  "pipelines.cli": 4, "pipelines.__main__": 5},
}
# Sideways or upward imports a sub-package may make (the evaluator embeds the body's motions).
SUBLAYER_MAY_USE = {"model.evaluator": {"model.body.data"}}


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


def _sub_package(module: str) -> str | None:
    layers = SUBLAYERS.get(module.split(".")[0], {})
    return next((name for name in layers if module == name or module.startswith(name + ".")), None)


def test_inside_model_and_pipelines_imports_point_down_their_layers():
    wrong = []
    for module, path in _modules().items():
        own = _sub_package(module)
        if own is None:
            continue
        layers = SUBLAYERS[module.split(".")[0]]
        for target in _imports(path):
            other = _sub_package(target) if target.split(".")[0] == module.split(".")[0] else None
            if other is None or other == own or target in SUBLAYER_MAY_USE.get(own, set()):
                continue
            if other not in layers or layers[other] >= layers[own]:
                wrong.append(f"{module} imports {target} ({own} may not use {other})")
    assert not wrong, "\n".join(wrong)


def test_every_module_of_model_and_pipelines_is_in_a_layer():
    packages = ("model", "pipelines")
    assert [m for m in _modules() if m.split(".")[0] in packages and m not in packages and _sub_package(m) is None] == []


def test_only_the_command_line_parses_arguments():
    parsing = sorted(m for m, path in _modules().items() if "argparse" in _all_imports(path))
    assert "pipelines.cli.main" in parsing
    assert [m for m in parsing if not m.startswith("pipelines.cli.")] == []


def test_no_module_name_repeats_its_folder():
    repeated = [str(path.relative_to(REPO)) for path in _modules().values()
                if path.stem == path.parent.name or path.stem.startswith(path.parent.name + "_")]
    assert repeated == []


def _all_imports(path: Path) -> set[str]:
    """Every module `path` imports, ours or not (top-level names)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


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
