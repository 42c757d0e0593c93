"""Imports go one way, app -> latte: every latte module, read as source (lazy imports inside
functions too) and imported, never reaches Flask or the web app."""

import ast
import pkgutil
import subprocess
import sys
from pathlib import Path

import latte

FORBIDDEN = ("app", "flask", "werkzeug", "jinja2")
MODULES = sorted(m.name for m in pkgutil.walk_packages(latte.__path__, "latte."))


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module)
    return names


def test_every_latte_module_is_walked():
    files = {p for p in Path(latte.__path__[0]).rglob("*.py")}
    assert len(MODULES) + 1 == len(files)  # + latte/__init__.py itself
    assert {"latte.oneclick.policy", "latte.fusion.camera", "latte.segmentation.maskrcnn", "latte.tracking.propagate",
            "latte.exchange", "latte.prelabel", "latte.cli", "latte.frame"} <= set(MODULES)


def test_no_latte_module_imports_the_web_layer_even_lazily():
    bad = {}
    for path in Path(latte.__path__[0]).rglob("*.py"):
        hits = {n for n in _imports(path) if n.split(".")[0] in FORBIDDEN}
        if hits:
            bad[str(path)] = sorted(hits)
    assert bad == {}


def test_importing_every_latte_module_loads_no_flask():
    code = ("import sys\n" + "".join(f"import {m}\n" for m in MODULES)
            + f"print(sorted(m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_cli_help_works_without_starting_anything():
    out = subprocess.run([sys.executable, "-m", "app", "serve", "--help"], capture_output=True, text=True)
    assert out.returncode == 0 and "--annotations" in out.stdout and "127.0.0.1" in out.stdout


def test_the_app_starts_without_torch(synthetic_root):
    """torch and torchvision (seconds to import) load when a model is first asked for, not at start-up."""
    code = ("import sys\nfrom app import create_app\n"
            f"create_app({{'DATA_DIR': {str(synthetic_root)!r}, 'ANNOTATIONS_DIR': '/nonexistent'}})\n"
            "print('torch' in sys.modules, 'torchvision' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False False"


def _module_imports() -> dict[str, set[str]]:
    """Each latte module's imports of other latte modules (lazy ones too): a package's name for its
    ``__init__``, ``from a import b`` counted as an import of ``a.b`` where that is a module."""
    root = Path(latte.__path__[0])
    names = {}
    for path in root.rglob("*.py"):
        parts = path.relative_to(root.parent).with_suffix("").parts
        names[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    graph = {}
    for name, path in names.items():
        out = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                out |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                out |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
        graph[name] = {m for m in out if m in names and m != name}
    return graph


def test_no_latte_module_imports_itself_round_a_cycle():
    graph = _module_imports()
    # Depth-first search for a back edge; a package's __init__ importing its own submodules is no cycle
    # unless a submodule imports the package's __init__ back.
    state: dict[str, int] = {}
    cycles = []

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycles.append(path[path.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt, path + [nxt])
        state[node] = 2

    for start in sorted(graph):
        if start not in state:
            visit(start, [start])
    assert cycles == []


def test_no_module_of_the_library_or_the_page_runs_past_about_400_lines():
    repo = Path(latte.__path__[0]).parent
    files = [*Path(latte.__path__[0]).rglob("*.py"), *(repo / "app" / "static" / "js").rglob("*.js")]
    long = {str(p.relative_to(repo)): n for p in files if (n := len(p.read_text().splitlines())) > 410}
    assert long == {}
    # The page's main.js only composes: the panels and controllers hold the logic
    assert len((repo / "app" / "static" / "js" / "main.js").read_text().splitlines()) <= 160
