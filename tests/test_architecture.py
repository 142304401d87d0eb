"""
The package's layers, read from its source with ``ast``: imports run one way (the algorithm at the bottom, the
command line on top), and the pieces that were once copied between modules have one definition each.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = "sb3_trpo_replay"
PACKAGE_DIR = Path(__file__).resolve().parent.parent / PACKAGE


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE_DIR.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(path): path for path in sorted(PACKAGE_DIR.rglob("*.py"))}
TREES = {name: ast.parse(path.read_text(), filename=str(path)) for name, path in MODULES.items()}


def imported_modules(name: str) -> set[str]:
    """
    :param name: a module of the package
    :return: the package's modules it imports, anywhere in the file (functions and ``TYPE_CHECKING`` blocks too)
    """
    found: set[str] = set()
    is_package = MODULES[name].name == "__init__.py"
    for node in ast.walk(TREES[name]):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")[: len(name.split(".")) - node.level + (1 if is_package else 0)]
                origin = ".".join([*base, *([node.module] if node.module else [])])
            else:
                origin = node.module or ""
            # `from package import submodule` imports the submodule
            targets = [f"{origin}.{alias.name}" if f"{origin}.{alias.name}" in MODULES else origin for alias in node.names]
        else:
            continue
        for target in targets:
            while target and target not in MODULES:
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


GRAPH = {name: imported_modules(name) for name in MODULES}


def test_the_graph_is_read():
    assert "sb3_trpo_replay.hyperparams" in GRAPH["sb3_trpo_replay.benchmark.suites"]
    assert "sb3_trpo_replay.cli.zoo" in GRAPH["sb3_trpo_replay.cli.main"]
    assert "sb3_trpo_replay.atomic" in GRAPH["sb3_trpo_replay.saved_models"]


def test_nothing_imports_the_command_line():
    """The command line is the top layer: no module of benchmark/ (nor any other but ``__main__``) imports it."""
    for name, imports in GRAPH.items():
        if name in (f"{PACKAGE}.cli", f"{PACKAGE}.__main__") or name.startswith(f"{PACKAGE}.cli."):
            continue
        command_line = sorted(target for target in imports if target.startswith(f"{PACKAGE}.cli"))
        assert not command_line, f"{name} imports the command line: {command_line}"


def test_no_import_cycle():
    """No two modules import each other, directly or through others."""
    state: dict[str, str] = {}
    path: list[str] = []

    def visit(name: str) -> None:
        state[name] = "open"
        path.append(name)
        for target in sorted(GRAPH[name]):
            if state.get(target) == "open":
                cycle = [*path[path.index(target) :], target]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if target not in state:
                visit(target)
        path.pop()
        state[name] = "done"

    for name in sorted(GRAPH):
        if name not in state:
            visit(name)


def test_the_algorithm_modules_import_only_the_algorithm_and_atomic_writes():
    # (retired: what loading a file saved with a retired option needs; it imports nothing)
    names = ("distributions", "policies", "buffers", "kfac", "trpo_replay", "retired", "returns", "objectives")
    names = (*names, "collection", "critic", "saved_models")
    algorithm = {f"{PACKAGE}.{name}" for name in names}
    for name in algorithm:
        assert GRAPH[name] <= algorithm | {f"{PACKAGE}.atomic"}, (name, GRAPH[name])
    assert GRAPH[f"{PACKAGE}.atomic"] == set()
    assert GRAPH[f"{PACKAGE}.hyperparams"] == set() and GRAPH[f"{PACKAGE}.retired"] == set()


def test_the_algorithm_uses_the_returns_and_objectives_which_import_nothing_above_them():
    assert {f"{PACKAGE}.returns", f"{PACKAGE}.objectives"} <= GRAPH[f"{PACKAGE}.trpo_replay"]
    assert GRAPH[f"{PACKAGE}.returns"] == set()
    assert GRAPH[f"{PACKAGE}.objectives"] <= {f"{PACKAGE}.distributions"}


def _definitions() -> list[tuple[str, str]]:
    """(module, name) of every function and class of the package."""
    return [
        (module, node.name)
        for module, tree in TREES.items()
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef)
    ]


def test_one_definition_of_the_algorithm_name():
    assigned = [
        (module, target.id)
        for module, tree in TREES.items()
        for node in ast.walk(tree)
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Constant) and node.value.value == "trpo_replay"
        for target in node.targets
        if isinstance(target, ast.Name)
    ]
    assert assigned == [(f"{PACKAGE}.hyperparams", "ALGO_NAME")]


def test_one_integer_parser():
    parsers = [(module, name) for module, name in _definitions() if name.lstrip("_") in ("as_int", "as_positive_int")]
    assert parsers == [(f"{PACKAGE}.hyperparams", "as_int")]
    # Nothing else turns a float into an int after checking it is whole
    for module, tree in TREES.items():
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and node.attr == "is_integer":
                raise AssertionError(f"{module} parses integers itself (.is_integer())")


def test_one_atomic_json_writer():
    definitions = _definitions()
    assert [d for d in definitions if d[1] == "write_json_atomic"] == [(f"{PACKAGE}.atomic", "write_json_atomic")]
    assert [d for d in definitions if d[1] in ("json_safe", "_yaml_safe")] == [(f"{PACKAGE}.atomic", "json_safe")]
    # Every rename over a file is atomic_path's
    for module, tree in TREES.items():
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and node.attr in ("replace", "rename") and isinstance(node.value, ast.Name):
                if node.value.id == "os":
                    assert module == f"{PACKAGE}.atomic", f"{module} renames files itself (os.{node.attr})"


def test_the_algorithm_class_stays_lean():
    """Issue 29: ``TRPOReplay`` at most 450 lines (its constructor's arguments wait for the evaluation: paper8_plan.md)."""
    tree = TREES[f"{PACKAGE}.trpo_replay"]
    (cls,) = [node for node in tree.body if isinstance(node, ast.ClassDef) and node.name == "TRPOReplay"]
    assert cls.end_lineno is not None and cls.end_lineno - cls.lineno + 1 <= 450
