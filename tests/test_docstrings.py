"""Every public library function documents its parameters in a numpydoc ``Parameters`` section.

The modules are read with :mod:`ast` (nothing is imported), so the check runs without the
optional dependencies (PySide6, pyqtgraph, torch). Every module of the package is checked,
the GUI (``surgpath.gui``) and the CLI (``surgpath.cli``) included. Exempt are properties,
``__dunder__`` methods, ``@overload`` stubs and, in ``surgpath.gui`` only, the Qt virtual
overrides: methods of a class in a GUI module whose name is one of :data:`QT_OVERRIDES`, the
Qt event handlers and virtuals that the GUI's widgets reimplement (``paintEvent``,
``mousePressEvent``, ``sizeHint``, ...). Qt calls them with the arguments its own
documentation defines (``event``), so a Parameters section would only repeat Qt's; they are
named one by one (not "every camelCase method"), so a new camelCase method of the GUI's own
is checked like any other until it is added to the list, and the list is checked against the
code (every name on it is overridden somewhere in the GUI). For every other public
top-level function, and every public method of a public class, that takes parameters besides
``self``/``cls``, the names documented in its ``Parameters`` section (the ``name : type`` or
``name1, name2 : type`` lines at the section's indentation) must be exactly its signature's
parameters, in order, with ``*args`` and ``**kwargs`` written as such. Every entry gives a
type, except ``*args``/``**kwargs``, which numpydoc writes without one.

Every public function and method (properties included, Qt overrides not) whose own body
returns a value (a ``return <expr>`` other than ``return None``; nested functions and lambdas
are not its body) has a ``Returns`` section, or a ``Yields`` section when it is a generator.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "surgpath"
QT_PACKAGE = "gui"
#: Qt virtual methods the GUI's classes reimplement: exempt there, and only there.
QT_OVERRIDES = frozenset(
    {
        "closeEvent",
        "dragEnterEvent",
        "dropEvent",
        "keyPressEvent",
        "mouseMoveEvent",
        "mousePressEvent",
        "mouseReleaseEvent",
        "paintEvent",
        "resizeEvent",
        "sizeHint",
        "wheelEvent",
    }
)
PROPERTY_DECORATORS = {"property", "cached_property", "setter", "getter", "deleter"}

_HEADER = re.compile(r"^\s*-{3,}\s*$")
_ENTRY = re.compile(r"^(?P<names>\*{0,2}\w+(?:\s*,\s*\*{0,2}\w+)*)(?P<type>\s+:\s+\S.*)?$")

FunctionNode = ast.FunctionDef | ast.AsyncFunctionDef


def library_modules() -> list[Path]:
    """The ``.py`` files of the package, every subpackage included."""
    return sorted(SRC.rglob("*.py"))


def is_qt_module(path: Path) -> bool:
    """Whether ``path`` is in the GUI package, where :data:`QT_OVERRIDES` are exempt."""
    return path.relative_to(SRC).parts[0] == QT_PACKAGE


def module_functions(path: Path, properties: bool = False):
    """:func:`public_functions` of the module at ``path`` (Qt overrides exempt in the GUI)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    return public_functions(tree, properties, qt_overrides=is_qt_module(path))


def module_name(path: Path) -> str:
    """``surgpath.a.b`` for ``src/surgpath/a/b.py`` (a package's ``__init__`` is the package)."""
    parts = ("surgpath", *path.relative_to(SRC).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _decorator_name(dec: ast.expr) -> str:
    if isinstance(dec, ast.Call):
        dec = dec.func
    if isinstance(dec, ast.Attribute):
        return dec.attr
    if isinstance(dec, ast.Name):
        return dec.id
    return ""


def _exempt(fn: FunctionNode, in_class: bool) -> bool:
    if fn.name.startswith("_"):  # private and __dunder__
        return True
    decorators = {_decorator_name(d) for d in fn.decorator_list}
    if "overload" in decorators:
        return True
    return in_class and bool(decorators & PROPERTY_DECORATORS)


def signature_names(fn: FunctionNode) -> list[str]:
    """The parameters in signature order, ``*args``/``**kwargs`` starred, less self/cls."""
    a = fn.args
    names = [p.arg for p in (*a.posonlyargs, *a.args)]
    if a.vararg is not None:
        names.append("*" + a.vararg.arg)
    names += [p.arg for p in a.kwonlyargs]
    if a.kwarg is not None:
        names.append("**" + a.kwarg.arg)
    return [n for n in names if n not in ("self", "cls")]


def public_functions(tree: ast.Module, properties: bool = False, qt_overrides: bool = False):
    """``(qualified name, node)`` for every public function and public method to check.

    Properties are left out unless ``properties`` (the Returns check documents them too);
    with ``qt_overrides`` (a GUI module), so are methods named in :data:`QT_OVERRIDES`.
    """

    def exempt(fn: FunctionNode, in_class: bool) -> bool:
        if qt_overrides and in_class and fn.name in QT_OVERRIDES:
            return True
        return _exempt(fn, in_class=in_class and not properties) or (
            properties and _exempt(fn, in_class=False)
        )

    for node in tree.body:
        if isinstance(node, FunctionNode) and not exempt(node, in_class=False):
            yield node.name, node
        elif isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
            for item in node.body:
                if isinstance(item, FunctionNode) and not exempt(item, in_class=True):
                    yield f"{node.name}.{item.name}", item


def documented_parameters(doc: str | None) -> tuple[list[str], list[str], list[str]] | None:
    """``(names, untyped, malformed)`` of the docstring's ``Parameters`` section, None if none.

    The section runs from its dashed underline to the next section header (a line over a
    dashed underline) or the end; entries are its lines at the section's own indentation.
    ``untyped`` are the entries (other than ``*args``/``**kwargs``) with no ``: type``;
    ``malformed`` the lines at that indentation that are not entries at all.
    """
    if not doc:
        return None
    lines = doc.expandtabs().splitlines()
    start = None
    for i in range(len(lines) - 1):
        if lines[i].strip() == "Parameters" and _HEADER.match(lines[i + 1]):
            start = i
            break
    if start is None:
        return None
    indent = len(lines[start]) - len(lines[start].lstrip())
    names: list[str] = []
    untyped: list[str] = []
    malformed: list[str] = []
    i = start + 2
    while i < len(lines):
        line = lines[i]
        if i + 1 < len(lines) and line.strip() and _HEADER.match(lines[i + 1]):
            break  # the next section
        if line.strip() and len(line) - len(line.lstrip()) == indent:
            m = _ENTRY.match(line.strip())
            if m:
                names += [n.strip() for n in m.group("names").split(",")]
                if m.group("type") is None and not line.strip().startswith("*"):
                    untyped.append(line.strip())  # only *args/**kwargs may go untyped
            else:
                malformed.append(line.strip())
        i += 1
    return names, untyped, malformed


def problem(fn: FunctionNode) -> str | None:
    """What is wrong with ``fn``'s Parameters section, or None when it matches."""
    expected = signature_names(fn)
    if not expected:
        return None
    found = documented_parameters(ast.get_docstring(fn))
    if found is None:
        return "no Parameters section" if ast.get_docstring(fn) else "no docstring"
    names, untyped, malformed = found
    if names == expected and not untyped and not malformed:
        return None
    notes = []
    missing = [n for n in expected if n not in names]
    extra = [n for n in names if n not in expected]
    if missing:
        notes.append("missing " + ", ".join(missing))
    if extra:
        notes.append("extra " + ", ".join(extra))
    if not missing and not extra and names != expected:
        notes.append(f"order {', '.join(names)}; signature order {', '.join(expected)}")
    if untyped:
        notes.append("no `: type` on " + " | ".join(untyped))
    if malformed:
        notes.append("lines not of the form `name : type`: " + " | ".join(malformed))
    return "; ".join(notes)


def section_headers(doc: str | None) -> set[str]:
    """The numpydoc section names of ``doc`` (each line over a dashed underline)."""
    lines = (doc or "").expandtabs().splitlines()
    return {
        lines[i].strip()
        for i in range(len(lines) - 1)
        if lines[i].strip() and _HEADER.match(lines[i + 1])
    }


def returns_and_yields(fn: FunctionNode) -> tuple[bool, bool]:
    """Whether ``fn``'s own body has a ``return <expr>`` (not ``return None``), and a yield.

    Nested functions, lambdas and classes are other bodies and are not looked into.
    """
    returns = yields = False
    stack: list[ast.AST] = list(fn.body)
    while stack:
        node = stack.pop()
        if isinstance(node, (*FunctionNode.__args__, ast.Lambda, ast.ClassDef)):
            continue
        if isinstance(node, ast.Return) and node.value is not None:
            value = node.value
            returns |= not (isinstance(value, ast.Constant) and value.value is None)
        elif isinstance(node, (ast.Yield, ast.YieldFrom)):
            yields = True
        stack.extend(ast.iter_child_nodes(node))
    return returns, yields


def returns_problem(fn: FunctionNode) -> str | None:
    """What ``fn`` lacks for what it returns or yields, or None when it is documented."""
    returns, yields = returns_and_yields(fn)
    if not (returns or yields):
        return None
    doc = ast.get_docstring(fn)
    if not doc:
        return "no docstring"
    need = "Yields" if yields else "Returns"
    return None if need in section_headers(doc) else f"no {need} section"


def test_the_walk_sees_the_library():
    modules = library_modules()
    checked = [fn for path in modules for _, fn in module_functions(path) if signature_names(fn)]
    # a walk that silently found nothing (a moved source tree) would pass the check below
    assert len(modules) >= 60
    assert len(checked) >= 300


@pytest.mark.parametrize(("package", "n_modules", "n_checked"), [("gui", 15, 50), ("cli", 10, 25)])
def test_the_walk_sees_the_gui_and_the_cli(package, n_modules, n_checked):
    # they were once exempt: a walk that left them out again would pass the checks below
    modules = [p for p in library_modules() if p.relative_to(SRC).parts[0] == package]
    checked = [fn for path in modules for _, fn in module_functions(path) if signature_names(fn)]
    assert len(modules) >= n_modules
    assert len(checked) >= n_checked


def test_the_qt_overrides_are_overridden_in_the_gui():
    # every exempt name is one the GUI reimplements (no stale or speculative entries)
    defined = {
        item.name
        for path in library_modules()
        if is_qt_module(path)
        for node in ast.parse(path.read_text(encoding="utf-8")).body
        if isinstance(node, ast.ClassDef)
        for item in node.body
        if isinstance(item, FunctionNode)
    }
    assert sorted(QT_OVERRIDES - defined) == []


def test_the_qt_exemption_is_for_gui_methods_only():
    source = (
        "class W:\n"
        "    def paintEvent(self, event): pass\n"
        "    def sizeHint(self):\n        return 1\n"
        "    def setValue(self, v): pass\n"
        "def paintEvent(event): pass\n"
    )
    tree = ast.parse(source)
    in_gui = [name for name, fn in public_functions(tree, qt_overrides=True) if problem(fn)]
    elsewhere = [name for name, fn in public_functions(tree) if problem(fn)]
    returns = [name for name, fn in public_functions(tree, True, True) if returns_problem(fn)]
    assert in_gui == ["W.setValue", "paintEvent"]
    assert elsewhere == ["W.paintEvent", "W.setValue", "paintEvent"]
    assert returns == []
    assert [n for n, fn in public_functions(tree, True) if returns_problem(fn)] == ["W.sizeHint"]


def test_public_functions_document_their_parameters():
    offenders = []
    for path in library_modules():
        for qualname, fn in module_functions(path):
            why = problem(fn)
            if why:
                offenders.append(f"{module_name(path)}:{qualname} (line {fn.lineno}): {why}")
    if offenders:
        pytest.fail(
            f"{len(offenders)} public functions lack a matching numpydoc Parameters section:\n"
            + "\n".join(offenders),
            pytrace=False,
        )


def test_public_functions_document_what_they_return():
    offenders = []
    for path in library_modules():
        for qualname, fn in module_functions(path, properties=True):
            why = returns_problem(fn)
            if why:
                offenders.append(f"{module_name(path)}:{qualname} (line {fn.lineno}): {why}")
    if offenders:
        pytest.fail(
            f"{len(offenders)} public functions return a value without a numpydoc Returns"
            " (or Yields) section:\n" + "\n".join(offenders),
            pytrace=False,
        )


def test_the_walk_sees_what_the_library_returns():
    returning = [
        fn
        for path in library_modules()
        for _, fn in module_functions(path, properties=True)
        if any(returns_and_yields(fn))
    ]
    assert len(returning) >= 200


_RET = '\n\n    Returns\n    -------\n    int\n        One.\n    """\n'


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ('def f():\n    """S."""\n    return 1\n', "no Returns section"),
        ('def f():\n    """S.' + _RET + "    return 1\n", None),
        ("def f():\n    return 1\n", "no docstring"),
        ('def f():\n    """S."""\n    return None\n', None),
        ('def f():\n    """S."""\n    if x:\n        return\n    g()\n', None),
        (
            'def f():\n    """S."""\n    for x in y:\n        if x:\n            return x\n',
            "no Returns section",
        ),
        ('def f():\n    """S."""\n    def g():\n        return 1\n    g()\n', None),
        ('def f():\n    """S."""\n    h(lambda: 1)\n', None),
        ('def f():\n    """S."""\n    yield 1\n', "no Yields section"),
        ('def f():\n    """S.' + _RET + "    yield 1\n", "no Yields section"),
        ('def f():\n    """S.\n\n    Yields\n    ------\n    int\n    """\n    yield 1\n', None),
        (
            'def f():\n    """S.\n\n    Returns the sum.\n    """\n    return 1 + 2\n',
            "no Returns section",
        ),
        ('def f():\n    """S."""\n    return (yield 1)\n', "no Yields section"),
    ],
)
def test_the_returns_check(source, expected):
    fn = ast.parse(source).body[0]
    assert returns_problem(fn) == expected


def test_the_returns_check_covers_properties():
    source = (
        "class C:\n"
        '    @property\n    def p(self):\n        """P."""\n        return 1\n'
        '    @p.setter\n    def p(self, v):\n        """Set."""\n        self._p = v\n'
        '    def __len__(self):\n        """N."""\n        return 0\n'
        '    def _private(self):\n        """X."""\n        return 0\n'
        '    def m(self):\n        """M."""\n        return 2\n'
        'def g():\n    """G."""\n    return 3\n'
        'class _Hidden:\n    def m(self):\n        """H."""\n        return 4\n'
    )
    flagged = [
        name
        for name, fn in public_functions(ast.parse(source), properties=True)
        if returns_problem(fn)
    ]
    assert flagged == ["C.p", "C.m", "g"]


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        (
            'def f(a, b):\n    """S.\n\n    Parameters\n    ----------\n    a : int\n'
            '    b : int\n    """\n',
            None,
        ),
        (
            'def f(a, b):\n    """S.\n\n    Parameters\n    ----------\n    a, b : int\n'
            '        Both.\n\n    Returns\n    -------\n    x : int\n    """\n',
            None,
        ),
        (
            'def f(a, *args, k=1, **kwargs):\n    """S.\n\n    Parameters\n    ----------\n'
            '    a : int\n    *args : int\n    k : int\n    **kwargs\n        More.\n    """\n',
            None,
        ),
        (
            'def f(a, b):\n    """S.\n\n    Parameters\n    ----------\n    a, b\n'
            '        As in g.\n    """\n',
            "no `: type` on a, b",
        ),
        (
            'def f(a):\n    """S.\n\n    Parameters\n    ----------\n    a : int\n'
            '    The a.\n    """\n',
            "lines not of the form `name : type`: The a.",
        ),
        ('def f(a, b):\n    """S."""\n', "no Parameters section"),
        ("def f(a):\n    pass\n", "no docstring"),
        (
            'def f(a, b):\n    """S.\n\n    Parameters\n    ----------\n    b : int\n'
            '    a : int\n    """\n',
            "order b, a; signature order a, b",
        ),
        (
            'def f(a):\n    """S.\n\n    Parameters\n    ----------\n    a : int\n'
            '    c : int\n\n    Returns\n    -------\n    b : int\n    """\n',
            "extra c",
        ),
        (
            'def f(a, b):\n    """S.\n\n    Parameters\n    ----------\n    a : int\n'
            '        b : not an entry\n    """\n',
            "missing b",
        ),
    ],
)
def test_the_parameters_check(source, expected):
    fn = ast.parse(source).body[0]
    assert problem(fn) == expected


def test_exemptions():
    source = (
        "from typing import overload\n"
        "class C:\n"
        "    @property\n    def p(self): pass\n"
        "    @p.setter\n    def p(self, v): pass\n"
        "    def __init__(self, x): pass\n"
        "    def m(self): pass\n"
        "    @classmethod\n    def make(cls): pass\n"
        "    def _private(self, x): pass\n"
        "    def checked(self, x): pass\n"
        "@overload\ndef g(x: int) -> int: ...\n"
        "def g(x): pass\n"
        "class _Hidden:\n    def m(self, x): pass\n"
    )
    flagged = [name for name, fn in public_functions(ast.parse(source)) if problem(fn)]
    assert flagged == ["C.checked", "g"]
