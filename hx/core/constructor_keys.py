"""The keyword parameters with a default that a class is made with, read from its modules' source.

Start-up validation asks this of the class behind a config node (``+model.foo=1``: does the model's
class take ``foo``?). Importing the class to inspect its signature would import torch; the classes a
contract registers (hx.core.contracts) are read from their source instead, with :mod:`ast`: the
class's ``__init__``, and its bases' where an ``__init__`` passes ``**kwargs`` on (or has none), the
way Python's method resolution walks them for single inheritance. A base the source cannot resolve
to hx's own code (``nn.Module``) ends the walk with None, and the caller inspects the imported class.
``tests/test_contracts.py`` holds the source's answer equal to the imported signature's for every
registered class.
"""
from __future__ import annotations

import ast
import importlib.util
import inspect
from functools import cache
from pathlib import Path

#: bases that end the walk without adding a parameter
_ROOTS = {"object", "Generic", "ABC", "Protocol"}


def constructor_keys(cls: type) -> set[str]:
    """The keyword parameters with a default that ``cls`` is made with (its constructor's, its bases'
    where a constructor passes ``**kwargs`` on) and the mappings it declares (``NESTED``). A contract
    (``IMPLEMENTATION``) is answered for its implementation, from the source where it can be.
    Parameters without a default are the run's to pass (spaces, dims), not the config's."""
    names = set(getattr(cls, "NESTED", {}))
    implementation = vars(cls).get("IMPLEMENTATION")
    if implementation:
        module, _, name = implementation.rpartition(".")
        found = source_keys(module, name)
        if found is not None:
            return names | found
        from hydra.utils import get_class

        cls = get_class(implementation)
    return names | signature_keys(cls)


def signature_keys(cls: type) -> set[str]:
    """:func:`constructor_keys` of an imported class, from :func:`inspect.signature`."""
    names: set[str] = set()
    for klass in cls.__mro__:
        init = vars(klass).get("__init__")
        if init is None or klass is object:
            continue
        params = inspect.signature(init).parameters.values()
        names |= {p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
                  and p.default is not p.empty}
        if not any(p.kind is p.VAR_KEYWORD for p in params):
            break
    return names


def source_keys(module: str, name: str) -> set[str] | None:
    """:func:`constructor_keys` of class ``name`` of ``module`` read from source, without importing
    the module; None where the source does not settle it (a base outside hx's own code)."""
    found = _resolve(module, name)
    if found is None:
        return None
    names: set[str] = set()
    return None if _walk(*found, names) == "unknown" else names


def _walk(module: str, node: ast.ClassDef, names: set[str]) -> str:
    """Add the parameters of ``node``'s constructor chain to ``names``, depth first through its bases
    (Python's order for single inheritance): ``"stop"`` where an ``__init__`` takes no ``**kwargs``,
    ``"open"`` where the chain ran out with keywords still passed on, ``"unknown"`` where it reached
    a base it cannot read while it still passed them on."""
    if _is_dataclass(node):  # its generated __init__ takes its fields and its dataclass bases'
        return "stop" if _fields(module, node, names) else "unknown"
    init = next((s for s in node.body if isinstance(s, ast.FunctionDef) and s.name == "__init__"), None)
    if init is not None:
        args = init.args
        positional = args.posonlyargs + args.args
        with_default = positional[len(positional) - len(args.defaults):] if args.defaults else []
        names |= {a.arg for a in with_default if a not in args.posonlyargs}
        names |= {a.arg for a, d in zip(args.kwonlyargs, args.kw_defaults, strict=True) if d is not None}
        if args.kwarg is None:
            return "stop"
    for found in _bases(module, node):
        if found is None:
            return "unknown"
        ended = _walk(*found, names)
        if ended != "open":
            return ended
    return "open"


def _bases(module: str, node: ast.ClassDef) -> list[tuple[str, ast.ClassDef] | None]:
    """``node``'s bases in order, the roots left out, each resolved to hx's source (None where not)."""
    found = []
    for base in node.bases:
        named = base.value if isinstance(base, ast.Subscript) else base  # Generic[T] -> Generic
        if isinstance(named, ast.Name) and named.id in _ROOTS:
            continue
        found.append(_resolve(module, named.id) if isinstance(named, ast.Name) else None)
    return found


def _is_dataclass(node: ast.ClassDef) -> bool:
    for decorator in node.decorator_list:
        named = decorator.func if isinstance(decorator, ast.Call) else decorator
        if (isinstance(named, ast.Name) and named.id == "dataclass") or \
                (isinstance(named, ast.Attribute) and named.attr == "dataclass"):
            return True
    return False


def _fields(module: str, node: ast.ClassDef, names: set[str]) -> bool:
    """Add the fields with a default of dataclass ``node`` and of its dataclass bases; False where a
    base cannot be read."""
    for found in _bases(module, node):
        if found is None:
            return False
        if _is_dataclass(found[1]) and not _fields(*found, names):
            return False
    for stmt in node.body:
        if isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name) and stmt.value is not None \
                and "ClassVar" not in ast.unparse(stmt.annotation):
            names.add(stmt.target.id)
    return True


@cache
def _tree(module: str) -> ast.Module | None:
    try:
        spec = importlib.util.find_spec(module)
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.origin or not spec.origin.endswith(".py") or not module.startswith("hx."):
        return None
    return ast.parse(Path(spec.origin).read_text())


def _resolve(module: str, name: str) -> tuple[str, ast.ClassDef] | None:
    """The class that ``name`` means in ``module``: defined there, or imported from hx's own code."""
    tree = _tree(module)
    if tree is None:
        return None
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and node.name == name:
            return module, node
        if isinstance(node, ast.ImportFrom):
            for alias in node.names:
                if (alias.asname or alias.name) == name:
                    source = _absolute(module, node)
                    return _resolve(source, alias.name) if source else None
    return None


def _absolute(module: str, node: ast.ImportFrom) -> str | None:
    if not node.level:
        return node.module
    package = module.rsplit(".", node.level)[0]
    return f"{package}.{node.module}" if node.module else package
