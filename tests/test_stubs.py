"""The type stubs (python/egm_py/_egm.pyi) match the compiled module: every public name,
class, method, property and parameter of the one is in the other, with the same defaults.
A method added in Rust without its stub, or a stub with a typo, fails here."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import egm_py
import pytest
from egm_py import _egm

STUB = Path(egm_py.__file__).with_name("_egm.pyi")
#: Protocol methods compared both ways (other dunders are PyO3's or object's).
PROTOCOL = {"__init__", "__len__", "__iter__", "__getitem__", "__mul__", "__rmul__"}


def _public(name: str) -> bool:
    return not name.startswith("_") or name in PROTOCOL or name == "__version__"


def _stub_params(fn: ast.FunctionDef) -> list[tuple[str, str, object]]:
    """(name, kind, default) of a stub function's parameters, without self."""
    a = fn.args
    out = []
    pos = a.posonlyargs + a.args
    defaults = [None] * (len(pos) - len(a.defaults)) + list(a.defaults)
    for arg, d in zip(pos, defaults, strict=True):
        out.append((arg.arg, "positional", _literal(d)))
    for arg, d in zip(a.kwonlyargs, a.kw_defaults, strict=True):
        out.append((arg.arg, "keyword", _literal(d)))
    if out and out[0][0] in ("self", "cls"):
        out = out[1:]
    return out


def _literal(node: ast.expr | None) -> object:
    if node is None:
        return inspect.Parameter.empty
    try:
        return ast.literal_eval(node)
    except ValueError:
        return ...


def _runtime_params(obj) -> list[tuple[str, str, object]] | None:
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return None
    out = []
    for p in sig.parameters.values():
        if p.name in ("self", "cls", "$self", "$cls"):
            continue
        kind = "keyword" if p.kind is p.KEYWORD_ONLY else "positional"
        out.append((p.name, kind, p.default))
    return out


def _same_params(stub, runtime) -> bool:
    if [(n, k) for n, k, _ in stub] != [(n, k) for n, k, _ in runtime]:
        return False
    for (_, _, sd), (_, _, rd) in zip(stub, runtime, strict=True):
        if (sd is inspect.Parameter.empty) != (rd is inspect.Parameter.empty):
            return False
        if sd is not ... and rd is not ... and sd is not inspect.Parameter.empty:
            if sd != rd and not (isinstance(rd, str) and rd == repr(sd)):
                return False
    return True


def _stub_tree():
    tree = ast.parse(STUB.read_text())
    names, classes, functions = set(), {}, {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            classes[node.name] = node
        elif isinstance(node, ast.FunctionDef):
            functions[node.name] = node
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
        elif isinstance(node, ast.Assign):
            names.update(t.id for t in node.targets if isinstance(t, ast.Name))
    names |= set(classes) | set(functions)
    return {n for n in names if _public(n)}, classes, functions


def _members(cls_node: ast.ClassDef) -> dict[str, tuple[str, ast.FunctionDef]]:
    out = {}
    for node in cls_node.body:
        if isinstance(node, ast.FunctionDef) and _public(node.name):
            decos = {d.id for d in node.decorator_list if isinstance(d, ast.Name)}
            kind = (
                "property"
                if "property" in decos
                else "static"
                if "staticmethod" in decos
                else "method"
            )
            out[node.name] = (kind, node)
    return out


def _runtime_kind(cls, name: str) -> str:
    raw = inspect.getattr_static(cls, name)
    if isinstance(raw, staticmethod) or type(raw).__name__ == "builtin_function_or_method":
        return "static"
    if type(raw).__name__ == "getset_descriptor" or isinstance(raw, property):
        return "property"
    return "method"


def test_every_public_name_is_in_the_stub_and_back():
    names, _, _ = _stub_tree()
    runtime = {n for n in dir(_egm) if _public(n) and not n.startswith("__") or n == "__version__"}
    assert sorted(runtime - names) == [], "compiled but not in _egm.pyi"
    assert sorted(names - runtime) == [], "in _egm.pyi but not compiled"


def test_functions_have_the_stubs_parameters():
    _, _, functions = _stub_tree()
    for name, node in functions.items():
        rt = _runtime_params(getattr(_egm, name))
        assert rt is not None, f"{name}: no text signature"
        assert _same_params(_stub_params(node), rt), (name, _stub_params(node), rt)


@pytest.mark.parametrize("cls_name", sorted(_stub_tree()[1]))
def test_classes_have_the_stubs_members_and_parameters(cls_name):
    cls = getattr(_egm, cls_name)
    if issubclass(cls, BaseException):
        return
    members = _members(_stub_tree()[1][cls_name])
    runtime = {n for n in vars(cls) if _public(n)}
    if cls.__text_signature__ is not None:  # PyO3 puts #[new]'s signature on the class
        runtime.add("__init__")
    assert sorted(runtime - set(members)) == [], f"{cls_name}: compiled, not in the stub"
    assert sorted(set(members) - runtime) == [], f"{cls_name}: in the stub, not compiled"
    for name, (kind, node) in members.items():
        if name == "__init__":
            rt = _runtime_params(cls)
        else:
            assert _runtime_kind(cls, name) == kind, (cls_name, name, kind)
            if kind == "property" or name.startswith("__"):
                continue  # protocol slots carry Python's own (self, value, /) signature
            rt = _runtime_params(getattr(cls, name))
        assert rt is not None, f"{cls_name}.{name}: no text signature"
        assert _same_params(_stub_params(node), rt), (cls_name, name, _stub_params(node), rt)


def test_a_typo_in_the_stub_would_fail():
    """The comparison itself: a renamed parameter and a missing default are told apart."""
    fn = ast.parse("def f(a: int, b: float = 0.5, *, c: str = 'x') -> None: ...").body[0]
    stub = _stub_params(fn)
    assert _same_params(
        stub,
        [
            ("a", "positional", inspect.Parameter.empty),
            ("b", "positional", 0.5),
            ("c", "keyword", "x"),
        ],
    )
    assert not _same_params(
        stub,
        [
            ("a", "positional", inspect.Parameter.empty),
            ("bb", "positional", 0.5),
            ("c", "keyword", "x"),
        ],
    )
    assert not _same_params(
        stub,
        [
            ("a", "positional", inspect.Parameter.empty),
            ("b", "positional", inspect.Parameter.empty),
            ("c", "keyword", "x"),
        ],
    )
    assert not _same_params(
        stub,
        [
            ("a", "positional", inspect.Parameter.empty),
            ("b", "positional", 0.25),
            ("c", "keyword", "x"),
        ],
    )
