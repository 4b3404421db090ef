"""The package's layout: no module imports a private name of another, and the modules'
imports (a function's lazy ones included) form no cycle."""

from __future__ import annotations

import ast
from pathlib import Path

import egm_py

PKG = Path(egm_py.__file__).parent


def modules() -> dict[str, Path]:
    out = {}
    for p in sorted(PKG.rglob("*.py")):
        parts = p.relative_to(PKG.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = p
    return out


def imports(path: Path, top_level_only: bool) -> list[tuple[str, str | None]]:
    """(module, name or None) of each import of a file."""
    tree = ast.parse(path.read_text())
    nodes = tree.body if top_level_only else list(ast.walk(tree))
    out = []
    for node in nodes:
        if isinstance(node, ast.Import):
            out += [(a.name, None) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out += [(node.module, a.name) for a in node.names]
    return out


def test_no_module_imports_a_private_name_of_another():
    bad = []
    for name, path in modules().items():
        for mod, item in imports(path, top_level_only=False):
            if not mod.startswith("egm_py"):
                continue
            if item is not None and item.startswith("_") and item != "__version__":
                bad.append(f"{name}: from {mod} import {item}")
            private = [p for p in mod.split(".")[1:] if p.startswith("_")]
            # The compiled core is private: only its public faces import it.
            if private and private != ["_egm"]:
                bad.append(f"{name}: import {mod}")
    assert bad == []


def test_scripts_import_no_private_name_of_the_package():
    scripts = sorted((Path(__file__).parent.parent / "scripts").rglob("*.py"))
    assert scripts, "no scripts found beside tests/"
    bad = []
    for path in scripts:
        for mod, item in imports(path, top_level_only=False):
            if not mod.startswith("egm_py"):
                continue
            names = mod.split(".")[1:] + ([item] if item else [])
            if any(n.startswith("_") and n != "__version__" for n in names):
                bad.append(f"{path.name}: {mod} {item or ''}".strip())
    assert bad == []


def test_only_the_public_faces_import_the_compiled_core():
    faces = {"egm_py", "egm_py.geometry", "egm_py.fusion", "egm_py.nav", "egm_py.sim"}
    faces |= {"egm_py.logs"}  # LaserLog's readers, re-exported by egm_py
    users = {
        name
        for name, path in modules().items()
        for mod, item in imports(path, top_level_only=False)
        if mod == "egm_py._egm" or (mod == "egm_py" and item == "_egm")
    }
    assert users <= faces, users - faces


def test_module_imports_have_no_cycle():
    mods = modules()
    graph = {}
    for name, path in mods.items():
        deps = set()
        for mod, item in imports(path, top_level_only=False):
            for cand in (f"{mod}.{item}" if item else None, mod):
                if cand in mods and cand != name:
                    deps.add(cand)
                    break
        # A package's __init__ is imported with its submodules: a submodule that imports the
        # package itself is no cycle of ideas, only of files.
        graph[name] = {d for d in deps if not name.startswith(d + ".")}
    state: dict[str, int] = {}

    def visit(n, stack):
        state[n] = 1
        for d in graph[n]:
            if state.get(d) == 1:
                raise AssertionError(" -> ".join([*stack, n, d]))
            if d not in state:
                visit(d, [*stack, n])
        state[n] = 2

    for n in graph:
        if n not in state:
            visit(n, [])


def test_only_the_plots_package_imports_matplotlib():
    users = sorted(
        name
        for name, path in modules().items()
        for mod, _item in imports(path, top_level_only=False)
        if mod.split(".")[0] == "matplotlib"
    )
    assert users, "no module draws: the check reads the wrong files"
    assert [u for u in users if u != "egm_py.plots" and not u.startswith("egm_py.plots.")] == []
