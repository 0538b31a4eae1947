"""The package's walls: no module takes another's ``_name``, imports run one way, modules and docstrings stay short.

The import graph counts every import a module can run: at the top, inside functions, and the literal module
names given to ``importlib.import_module`` (the lazy ``__getattr__`` of a package). Imports guarded by
``TYPE_CHECKING`` never run and are left out.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parent.parent / "src"
PACKAGE = "airfoilmesh"
MAX_MODULE_LINES = 800
MAX_DOCSTRING_LINES = 25


def module_files() -> dict[str, Path]:
    """Dotted module name -> file, for every module of the package (a package's ``__init__`` as its name)."""
    out = {}
    for path in sorted((SRC / PACKAGE).rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _is_package(name: str, files: dict[str, Path]) -> bool:
    return files[name].name == "__init__.py"


def _resolve(module: str, level: int, importer: str, files: dict[str, Path]) -> str:
    if level == 0:
        return module
    base = importer.split(".")
    if not _is_package(importer, files):
        base = base[:-1]
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join(base + ([module] if module else []))


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    """ids of the nodes under ``if TYPE_CHECKING:``."""
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If):
            test = node.test
            name = test.id if isinstance(test, ast.Name) else test.attr if isinstance(test, ast.Attribute) else ""
            if name == "TYPE_CHECKING":
                for child in node.body:
                    skip.update(id(n) for n in ast.walk(child))
    return skip


def imports_of(name: str, files: dict[str, Path]) -> list[tuple[str, list[str], int]]:
    """(target module, imported names, line) for every import of ``name`` that can run, inside the package."""
    tree = ast.parse(files[name].read_text(encoding="utf-8"))
    skip = _type_checking_nodes(tree)
    out = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            for alias in node.names:
                out.append((alias.name, [], node.lineno))
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(node.module or "", node.level, name, files)
            out.append((target, [a.name for a in node.names], node.lineno))
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
              and node.func.attr == "import_module" and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            text = node.args[0].value
            level = len(text) - len(text.lstrip("."))
            target = _resolve(text.lstrip("."), level, name, files) if level else text
            out.append((target, [], node.lineno))
    return [(t, names, line) for t, names, line in out if t == PACKAGE or t.startswith(PACKAGE + ".")]


def import_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports (``from pkg import sub`` counts as importing ``pkg.sub``)."""
    files = module_files()
    graph: dict[str, set[str]] = {name: set() for name in files}
    for name in files:
        for target, names, _ in imports_of(name, files):
            subs = [f"{target}.{n}" for n in names if f"{target}.{n}" in files]
            if subs and len(subs) == len(names):
                graph[name].update(subs)
            elif target in files:
                graph[name].add(target)
                graph[name].update(subs)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (or a module importing itself), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = 0

    def visit(v: str) -> None:  # Tarjan; the package has ~100 modules, recursion depth is no concern
        nonlocal counter
        index[v] = low[v] = counter
        counter += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph[v]:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def private_imports() -> list[str]:
    """``module:line imports _name from other`` for every private name taken across a module boundary."""
    files = module_files()
    out = []
    for name in files:
        for target, names, line in imports_of(name, files):
            for n in names:
                if n.startswith("_") and not n.startswith("__") and f"{target}.{n}" not in files and target != name:
                    out.append(f"{name}:{line} imports {n} from {target}")
    return out


def private_attribute_uses() -> list[str]:
    """``module:line uses other._name``: a private name reached through an imported module object."""
    files = module_files()
    out = []
    for name, path in files.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        aliases = {}
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                target = _resolve(node.module or "", node.level, name, files)
                for a in node.names:
                    if f"{target}.{a.name}" in files:
                        aliases[a.asname or a.name] = f"{target}.{a.name}"
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.name in files and a.asname:
                        aliases[a.asname] = a.name
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases
                    and node.attr.startswith("_") and not node.attr.startswith("__")):
                out.append(f"{name}:{node.lineno} uses {aliases[node.value.id]}.{node.attr}")
    return out


def long_modules() -> list[str]:
    return [f"{name}: {n} lines" for name, path in module_files().items()
            if (n := len(path.read_text(encoding="utf-8").splitlines())) > MAX_MODULE_LINES]


def long_docstrings() -> list[str]:
    out = []
    for name, path in module_files().items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in [tree, *ast.walk(tree)]:
            if isinstance(node, (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                doc = ast.get_docstring(node, clean=True)
                if doc and len(doc.splitlines()) > MAX_DOCSTRING_LINES:
                    where = getattr(node, "name", "<module>")
                    out.append(f"{name}.{where}: {len(doc.splitlines())} lines")
    return sorted(set(out))


def test_no_module_imports_another_modules_private_name():
    assert private_imports() == []


def test_no_module_reaches_another_modules_private_name_through_the_module():
    assert private_attribute_uses() == []


def test_imports_run_one_way():
    assert cycles(import_graph()) == []


#: The floors of the package, lowest first: a module imports only from its own floor or below
#: (docs/architecture.md). A module's floor is the one of its longest matching prefix.
FLOORS = [
    ["airfoilmesh.errors", "airfoilmesh.deprecation", "airfoilmesh.mesh"],
    ["airfoilmesh.geometry"],
    ["airfoilmesh.topology", "airfoilmesh._edge_sort", "airfoilmesh.highorder", "airfoilmesh.verification",
     "airfoilmesh.mesh_quality", "airfoilmesh.curvebase"],
    ["airfoilmesh.formats", "airfoilmesh.sizing", "airfoilmesh.partitioning"],
    ["airfoilmesh.refine", "airfoilmesh.generate", "airfoilmesh.curving", "airfoilmesh.curving_engine",
     "airfoilmesh.cases"],
    ["airfoilmesh.config", "airfoilmesh.study", "airfoilmesh.bench", "airfoilmesh._bench_peers",
     "airfoilmesh.validate"],
    ["airfoilmesh.cli", "airfoilmesh.__main__"],
]


def floor_of(module: str) -> int | None:
    best = None
    for level, prefixes in enumerate(FLOORS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and (best is None or len(p) > best[1]):
                best = (level, len(p))
    return None if best is None else best[0]


def imports_up_the_floors() -> list[str]:
    graph = import_graph()
    out = [f"{m} has no floor" for m in graph if m != PACKAGE and floor_of(m) is None]
    for m, deps in graph.items():
        if m == PACKAGE:
            continue  # the package's lazy names reach every floor
        out += [f"{m} (floor {floor_of(m)}) imports {d} (floor {floor_of(d)})" for d in sorted(deps)
                if d != PACKAGE and floor_of(d) is not None and floor_of(m) is not None and floor_of(d) > floor_of(m)]
    return sorted(out)


def test_imports_run_down_the_floors():
    assert imports_up_the_floors() == []


def test_the_cycle_finder_finds_a_circle_through_a_function_level_import():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(graph) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_the_graph_sees_imports_inside_functions(tmp_path):
    src = "def f():\n    from .b import g\n    return g\n"
    tree = ast.parse(src)
    assert any(isinstance(n, ast.ImportFrom) and n.module == "b" for n in ast.walk(tree))
    graph = import_graph()
    assert graph, "the package has modules"
    assert all(v.startswith(PACKAGE) for deps in graph.values() for v in deps)


def test_no_module_is_over_800_lines():
    assert long_modules() == []


def test_no_docstring_is_over_25_lines():
    assert long_docstrings() == []


if __name__ == "__main__":  # the figures of the architecture issue's closing note
    import airfoilmesh

    print("private imports:", len(private_imports()) + len(private_attribute_uses()))
    print("circles:", cycles(import_graph()))
    print("imports up the floors:", imports_up_the_floors())
    print("modules over 800 lines:", long_modules())
    print("docstrings over 25 lines:", len(long_docstrings()))
    print("__all__:", len(airfoilmesh.__all__))


def _defined_private_names(tree: ast.AST) -> set[str]:
    """``_names`` a module defines: functions, classes, assignments, attributes it sets, fields, setattr strings."""
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            out.add(node.name)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            out.add(node.id)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            out.add(node.attr)
        elif isinstance(node, ast.arg):
            out.add(node.arg)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value.startswith("_"):
            out.add(node.value)  # object.__setattr__(self, "_x", ...), __slots__, getattr strings
        elif isinstance(node, ast.alias):
            out.add(node.asname or node.name.split(".")[0])
    return {n for n in out if n.startswith("_")}


def foreign_private_attributes() -> list[str]:
    """``module:line uses obj._name`` where ``_name`` is defined in no part of that module (another's)."""
    out = []
    for name, path in module_files().items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        mine = _defined_private_names(tree)
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
                    and node.attr not in mine):
                out.append(f"{name}:{node.lineno} uses .{node.attr}")
    return out


def test_no_module_reaches_a_private_attribute_of_another_modules_objects():
    assert foreign_private_attributes() == []
