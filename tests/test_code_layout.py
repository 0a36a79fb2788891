"""The code's layout, checked as a reader would: no import cycle between modules (imports inside
functions included), no function longer than a screen, the interface's input names spelled only
in the interface tables."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ROOT / "src"
LONGEST_FUNCTION_LINES = 100


def _module_name(path: Path, root: Path) -> str:
    parts = path.relative_to(root).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph(root: Path) -> dict[str, set[str]]:
    """Module → the modules under ``root`` it imports anywhere in its body (``from . import x``
    imports module ``x``, not the package)."""
    paths = {_module_name(p, root): p for p in root.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for module, path in paths.items():
        package = module if path.name == "__init__.py" else module.rpartition(".")[0]
        targets: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                targets.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    source = ".".join(base + ([node.module] if node.module else []))
                else:
                    source = node.module or ""
                submodules = {f"{source}.{alias.name}" for alias in node.names} & set(paths)
                targets.update(submodules or {source})
        graph[module] = {t for t in targets if t in paths and t != module}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycle_between_modules():
    assert cycles(import_graph(PACKAGES)) == []
    assert cycles(import_graph(ROOT / "fmu_src")) == []


def test_the_cycle_finder_finds_a_cycle_through_an_import_inside_a_function(tmp_path):
    package = tmp_path / "pkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "a.py").write_text("from .b import f\n")
    (package / "b.py").write_text("def f():\n    from . import a\n")
    (package / "c.py").write_text("from . import a\n")
    assert cycles(import_graph(tmp_path)) == [["pkg.a", "pkg.b"]]


def _functions(root: Path):
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                yield path, node


def test_no_function_is_longer_than_a_screen():
    long = [f"{path.relative_to(ROOT)}:{node.lineno} {node.name} ({node.end_lineno - node.lineno + 1} lines)"
            for root in (PACKAGES, ROOT / "fmu_src") for path, node in _functions(root)
            if node.end_lineno - node.lineno + 1 > LONGEST_FUNCTION_LINES]
    assert long == []


def _sensor_modules():
    """The estimator, the rigs and the plant's sensor model: every module that handles the sensor
    set (the plant's dynamics name their own states, some of which a sensor measures)."""
    yield from sorted((PACKAGES / "vehicle_estimator").rglob("*.py"))
    yield from sorted((PACKAGES / "vehicle_rigs").rglob("*.py"))
    yield PACKAGES / "vehicle_plant" / "sensors.py"


def test_input_names_are_spelled_only_in_the_interface_tables():
    """An input's name as a string literal outside ``vehicle_estimator.interface`` (and the plant's
    own interface table, which names its measurements after the estimator's inputs) is a second
    place to change when the interface changes."""
    from vehicle_estimator.interface import INPUT_NAMES

    names = set(INPUT_NAMES)
    found = []
    for path in _sensor_modules():
        if path.name == "interface.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Constant) and node.value in names:
                found.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.value!r}")
    assert found == []


def test_every_estimator_module_has_a_test_file_of_its_name():
    modules = sorted(p.stem for p in (PACKAGES / "vehicle_estimator").glob("*.py") if p.stem != "__init__")
    missing = [m for m in modules if not (ROOT / "tests" / "estimator" / f"test_{m}.py").is_file()]
    assert missing == []


def test_tests_are_grouped_by_what_they_test():
    """Block tests in tests/estimator, the plant's in tests/plant, the tooling's in tests/rigs, the
    FMUs' in tests/fmus; only repository-wide checks lie at the top."""
    top = sorted(p.name for p in (ROOT / "tests").glob("test_*.py"))
    assert top == ["test_code_layout.py", "test_documentation.py", "test_examples.py", "test_top_level.py"]
    for group in ("estimator", "plant", "rigs", "fmus"):
        assert list((ROOT / "tests" / group).glob("test_*.py")), group
    names = [p.name for p in (ROOT / "tests").rglob("test_*.py")]
    assert len(names) == len(set(names))  # pytest imports test modules by their file name


def test_no_block_step_takes_more_than_eight_arguments():
    """A block reads a typed view (an ``*Inputs`` record) rather than a long argument list."""
    wide = []
    for path in sorted((PACKAGES / "vehicle_estimator").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ClassDef):
                for f in node.body:
                    if isinstance(f, ast.FunctionDef) and f.name == "step":
                        n = len(f.args.args) - 1 + len(f.args.kwonlyargs)
                        if n > 8:
                            wide.append(f"{path.name}:{node.name}.step ({n})")
    assert wide == []
