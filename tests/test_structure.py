"""The library's shape: imports run one way, no cycles (counting every import), no command
importing another, no module that only re-exports, function bodies of a readable size (a
concept may be one long module; a docstring never counts against its function).

A walk over the package's syntax trees (no import of the code), so the limits hold for every
module, including ones no test imports.
"""

from __future__ import annotations

import pytest

import ast
import re
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "isocorrect"

MAX_FUNCTION_LINES = 80

# Functions still over the limit, or importing the project's own modules inside
# functions. The lists may only shrink: a test below fails when an entry is no longer needed,
# so the next change that fixes one removes it here.
LONG_FUNCTIONS: set[str] = set()
LAZY_IMPORTERS: set[str] = set()
COMMANDS_IMPORTING_COMMANDS: set[str] = set()


def _modules() -> dict[str, Path]:
    out = {}
    for p in sorted(PACKAGE.rglob("*.py")):
        rel = p.relative_to(PACKAGE.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _resolve(mod: str, node: ast.ImportFrom, is_pkg: bool) -> str:
    if not node.level:
        return node.module or ""
    base = mod.split(".")
    base = base if is_pkg else base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


_TYPE_ONLY: dict[str, set[str]] = {}


def _imports(mod: str, path: Path, known: set[str]) -> tuple[set[str], set[str]]:
    """(modules imported at module level, names imported inside functions) of one module;
    the imports under ``if TYPE_CHECKING:`` are kept in :data:`_TYPE_ONLY`."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    is_pkg = path.name == "__init__.py"
    top, lazy = set(), set()
    typed = _TYPE_ONLY.setdefault(mod, set())

    def targets(node) -> set[str]:
        if isinstance(node, ast.Import):
            return {a.name for a in node.names}
        full = _resolve(mod, node, is_pkg)
        names = {f"{full}.{a.name}" for a in node.names}
        return {n for n in names if n in known} | {full}

    def walk(node, in_func: bool, in_type_check: bool):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef) and child.name == "__getattr__" and is_pkg:
                continue  # a package's lazy re-export of its own modules
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                (typed if in_type_check else lazy if in_func else top).update(targets(child))
                continue
            tc = in_type_check or (isinstance(child, ast.If)
                                   and "TYPE_CHECKING" in ast.unparse(child.test))
            walk(child, in_func or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)),
                 tc)

    walk(tree, False, False)
    return top, lazy


def _graph():
    mods = _modules()
    known = set(mods)
    graph, lazy = {}, {}
    for m, p in mods.items():
        top, lz = _imports(m, p, known)
        graph[m] = {t for t in top if t in known and t != m}
        lazy[m] = lz
    return mods, graph, lazy


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def _is_package_reexport(graph, a: str, b: str) -> bool:
    """A package importing its own submodule (``__init__`` re-exports) is not a cycle."""
    return b.startswith(a + ".") or a.startswith(b + ".")


def test_no_import_cycles():
    _, graph, _ = _graph()
    pruned = {a: {b for b in bs if not _is_package_reexport(graph, a, b)}
              for a, bs in graph.items()}
    assert _cycles(pruned) == []


@pytest.mark.slow
def test_no_import_cycles_counting_every_import():
    """No cycle through any import: module level, inside functions (the command line's lazy
    ones too) and under ``TYPE_CHECKING``: a cycle hidden from the interpreter is still two
    modules that cannot be understood one without the other."""
    mods, graph, lazy = _graph()
    known = set(mods)

    def own(names):
        out = set()
        for n in names:  # a name imported from a module counts as that module
            while n and n not in known:
                n = n.rpartition(".")[0]
            if n:
                out.add(n)
        return out

    every = {m: own(graph[m] | lazy[m] | _TYPE_ONLY.get(m, set())) - {m} for m in graph}
    pruned = {a: {b for b in bs if not _is_package_reexport(every, a, b)}
              for a, bs in every.items()}
    assert _cycles(pruned) == []


def test_one_command_per_command_module():
    """Each ``*_cmd`` module registers one command (``app.command(...)`` once)."""
    mods, _, _ = _graph()
    many = {}
    for m, p in mods.items():
        if m.startswith("isocorrect.cli.") and m.endswith("_cmd"):
            n = p.read_text(encoding="utf-8").count("app.command(")
            if n != 1:
                many[m] = n
    assert many == {}


@pytest.mark.slow
def test_no_command_imports_another():
    """Each command is options → one library call → rendering: a ``*_cmd`` module imports
    the library and the command line's shared modules, never another command."""
    mods, graph, lazy = _graph()
    bad = {}
    for m in mods:
        if m.startswith("isocorrect.cli.") and m.endswith("_cmd"):
            others = {d for d in graph[m] | lazy[m] | _TYPE_ONLY.get(m, set())
                      if d.startswith("isocorrect.cli.") and d.split(".")[2].endswith("_cmd")
                      and not d.startswith(m)}
            if others:
                bad[m] = sorted(others)
    assert {m: v for m, v in bad.items() if m not in COMMANDS_IMPORTING_COMMANDS} == {}
    assert COMMANDS_IMPORTING_COMMANDS - set(bad) == set(), \
        "no longer imports a command: remove from COMMANDS_IMPORTING_COMMANDS"


def test_library_modules_import_at_the_top():
    """No function-level import of the project's own modules outside the command line (which
    imports lazily for start-up speed) and the packages' lazy ``__getattr__`` re-exports: an
    import hidden in a function hides a cycle. Optional dependencies may be imported late."""
    _, _, lazy = _graph()
    bad = {}
    for m, names in lazy.items():
        if m.startswith("isocorrect.cli") or m == "isocorrect.__main__":
            continue
        own = sorted(n for n in names if n.split(".")[0] == "isocorrect")
        if own:
            bad[m] = own
    assert {m: v for m, v in bad.items() if m not in LAZY_IMPORTERS} == {}
    assert LAZY_IMPORTERS - set(bad) == set(), "no longer lazy: remove from LAZY_IMPORTERS"


def _body_lines(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """A function's size: the lines of its body, without its signature and docstring (a
    docstring is never trimmed to fit)."""
    body = node.body
    if (body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
            and isinstance(body[0].value.value, str)):
        body = body[1:]
    if not body:
        return 0
    return node.end_lineno - body[0].lineno + 1


@pytest.mark.slow
def test_functions_are_short():
    mods, _, _ = _graph()
    long = {}
    for m, p in mods.items():
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = _body_lines(node)
                if n > MAX_FUNCTION_LINES and not m.startswith("isocorrect.cli"):
                    long[f"{m}.{node.name}"] = n
    assert {f: n for f, n in long.items() if f not in LONG_FUNCTIONS} == {}
    assert LONG_FUNCTIONS - set(long) == set(), "now short: remove from LONG_FUNCTIONS"


def test_the_layers_import_one_way():
    """cli → services → model → effects/io → geometry: the library never imports the CLI."""
    _, graph, lazy = _graph()
    for m in graph:
        if m.startswith("isocorrect.cli") or m == "isocorrect.__main__":
            continue
        for dep in graph[m] | lazy[m]:
            assert not dep.startswith("isocorrect.cli"), (m, dep)
    for m in graph:
        if m.startswith(("isocorrect.physics", "isocorrect.io")):
            for dep in graph[m] | lazy[m] | _TYPE_ONLY.get(m, set()):
                assert not dep.startswith(("isocorrect.correct", "isocorrect.diagnose",
                                           "isocorrect.calibrate", "isocorrect.batch",
                                           "isocorrect.study", "isocorrect.report")), (m, dep)


def test_the_correction_does_not_depend_on_diagnosis():
    """``apply`` (isocorrect.correct) uses the shared signal code, never the diagnosis
    package: neither at the top of a module nor inside a function."""
    _, graph, lazy = _graph()
    bad = {m: sorted(d for d in graph[m] | lazy[m] if d.startswith("isocorrect.diagnose"))
           for m in graph if m == "isocorrect.correct" or m.startswith("isocorrect.correct.")}
    assert {m: d for m, d in bad.items() if d} == {}
    assert "isocorrect.correct.pipeline" in bad  # the walk saw the package


#: A command-line option in a string (not a CSS custom property ``var(--ink)``/``--ink:``).
OPTION = re.compile(r"(?<!var\()(?<![\w`-])--[a-z][a-z0-9-]*(?![\w:(-])")
def _message_strings(tree: ast.AST) -> list[str]:
    """Every string constant of a module but its docstrings (f-strings' literal parts too)."""
    docs = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            first = node.body[0] if node.body else None
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                docs.add(id(first.value))
    return [n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)
            and isinstance(n.value, str) and id(n) not in docs]


def _naming_options(modules: dict[str, Path]) -> dict[str, list[str]]:
    """Module → the command-line options its message strings name (modules naming none left
    out); the command line (isocorrect.cli, __main__) is not asked."""
    naming = {}
    for m, p in modules.items():
        if m.startswith("isocorrect.cli") or m == "isocorrect.__main__":
            continue
        found = {f for text in _message_strings(ast.parse(p.read_text(encoding="utf-8")))
                 for f in OPTION.findall(text)}
        if found:
            naming[m] = sorted(found)
    return naming


def test_the_library_names_its_parameters_not_command_line_options():
    """A Python caller is told ``fs_hz``, not ``--fs``, in errors, warnings and notes alike:
    only the command line (isocorrect.cli) names options; docstrings may say how the
    command line spells a parameter."""
    assert _naming_options(_modules()) == {}


def test_the_option_check_finds_a_planted_option(tmp_path):
    planted = tmp_path / "planted.py"
    planted.write_text('"""Doc naming --fs is fine."""\n'
                       'def f(x):\n    """Also --fs here."""\n'
                       '    return [f"give --noise-nm {x}", "the `noise_nm` keyword"]\n')
    assert _naming_options({"isocorrect.planted": planted,
                            "isocorrect.cli.planted": planted}) == \
        {"isocorrect.planted": ["--noise-nm"]}


TESTS = Path(__file__).resolve().parent
# Folders of tests/ named after no package or top-level module: effects holds the checks of
# physics/effects/, simulate those of physics/simulation.py.
TEST_FOLDERS_BEYOND_PACKAGES = {"effects", "simulate"}


def test_tests_mirror_the_packages():
    """Tests sit in folders named after the package they check; only the whole-project checks
    (structure, README, docs links, bundled samples) stay at the top of tests/."""
    packages = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").is_file()}
    packages |= {p.stem for p in PACKAGE.glob("*.py")}
    folders = {p.name for p in TESTS.iterdir() if p.is_dir() and not p.name.startswith(("_", "."))}
    assert folders - packages - TEST_FOLDERS_BEYOND_PACKAGES == set()
    top = {p.name for p in TESTS.glob("test_*.py")}
    assert top == {"test_structure.py", "test_readme.py", "test_docs_links.py", "test_samples.py"}
    names = [p.name for p in TESTS.rglob("test_*.py")]
    assert len(names) == len(set(names)), "two test files share a name"


# -- warnings and notes are structured (isocorrect.messages) -----------------------------

#: A list that holds a library's warnings, notes or problems (``warnings``, ``est.notes``,
#: ``check_warns``, ``summary["notes"]``).
MESSAGE_LIST = re.compile(r"(^|_)(warnings|notes|problems|warns)$")
#: A function that returns such a list or one message (``gravity_warnings``, ``_hidden_note``).
MESSAGE_FUNCTION = re.compile(r"(^|_)(warnings?|notes?|problems?)$")
MAKERS = {"warning", "note", "problem", "prefixed"}


def _name_of(node) -> str:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return node.attr
    if isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant):
        return str(node.slice.value)  # summary["notes"]
    return ""


def _plain_texts(node) -> list[ast.AST]:
    """The parts of an expression that make a warning as a bare string (a literal, an
    f-string, a concatenation, ``.format``) instead of with isocorrect.messages."""
    if isinstance(node, ast.Constant):  # "" is "nothing to say", not a message
        return [node] if isinstance(node.value, str) and node.value else []
    if isinstance(node, ast.JoinedStr):
        return [node]
    if isinstance(node, ast.BinOp):  # text + text is a bare string; list + list is not
        if _is_text(node):
            return [node]
        return _plain_texts(node.left) + _plain_texts(node.right)
    if isinstance(node, ast.Call):
        name = _name_of(node.func)
        return [node] if name in ("format", "str", "join") else []
    if isinstance(node, ast.IfExp):
        return _plain_texts(node.body) + _plain_texts(node.orelse)
    if isinstance(node, (ast.List, ast.Tuple, ast.Set)):
        return [p for e in node.elts for p in _plain_texts(e)]
    if isinstance(node, (ast.ListComp, ast.GeneratorExp, ast.SetComp)):
        return _plain_texts(node.elt)
    if isinstance(node, ast.Starred):
        return _plain_texts(node.value)
    return []


def _is_text(node) -> bool:
    """Whether an expression is built from string literals (``"a" + x``, ``f"{x}" % y``)."""
    if isinstance(node, ast.JoinedStr):
        return True
    if isinstance(node, ast.Constant):
        return isinstance(node.value, str)
    if isinstance(node, ast.BinOp):
        return _is_text(node.left) or _is_text(node.right)
    if isinstance(node, ast.IfExp):
        return _is_text(node.body) or _is_text(node.orelse)
    return False


def _bare_messages(tree: ast.AST) -> list[int]:
    """Lines where a module puts a bare string into a list of warnings, notes or problems:
    ``warnings.append(f"...")``, ``notes = ["..."]``, ``Result(warnings=[...])``."""
    bad = []
    for node in ast.walk(tree):
        values = []
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                and node.func.attr in ("append", "extend", "insert") \
                and MESSAGE_LIST.search(_name_of(node.func.value)):
            values = node.args[-1:]
        elif isinstance(node, ast.Call):
            values = [k.value for k in node.keywords if k.arg and MESSAGE_LIST.search(k.arg)]
        elif isinstance(node, (ast.Assign, ast.AnnAssign)) and node.value is not None:
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(MESSAGE_LIST.search(_name_of(t)) for t in targets):
                values = [node.value]
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) \
                and MESSAGE_FUNCTION.search(node.name):
            values = [r.value for r in ast.walk(node)
                      if isinstance(r, ast.Return) and r.value is not None]
        bad += [getattr(p, "lineno", node.lineno) for v in values for p in _plain_texts(v)]
    return bad


def _library_bare_messages(modules: dict[str, Path]) -> dict[str, list[int]]:
    out = {}
    for m, p in modules.items():
        if m.startswith("isocorrect.cli") or m == "isocorrect.__main__":
            continue
        lines = _bare_messages(ast.parse(p.read_text(encoding="utf-8")))
        if lines:
            out[m] = sorted(set(lines))
    return out


def test_the_library_warns_with_structured_messages():
    """Every warning, note and problem is made by isocorrect.messages (a code, the keywords
    it concerns, a value), never put into its list as a bare string."""
    assert _library_bare_messages(_modules()) == {}


def test_the_message_check_finds_bare_strings(tmp_path):
    planted = tmp_path / "planted.py"
    planted.write_text(
        "def f(x, warnings, est):\n"
        "    warnings.append(f'bad {x}')\n"
        "    est.notes.extend(['also bad', warning('ok.code', 'fine')])\n"
        "    notes = ['bad' + x]\n"
        "    warnings.append(warning('ok.code', f'fine {x}'))\n"
        "    summary['notes'].append('bad: ' + x)\n"
        "    warnings = list(warnings) + [w for w in est.notes]\n"
        "    return Result(warnings=[w.prefixed('a: ') for w in warnings], notes=x)\n"
        "def unit_warning(x):\n"
        "    return f'bad {x}' if x else None\n")
    assert _library_bare_messages({"isocorrect.planted": planted}) == \
        {"isocorrect.planted": [2, 3, 4, 6, 10]}


CODE = re.compile(r"^[a-z0-9_]+(\.[a-z0-9_]+)+$")


def _message_codes(modules: dict[str, Path]) -> dict[str, list[str]]:
    """Code → the modules that make a message with it (``warning("code", ...)``)."""
    codes: dict[str, list[str]] = {}
    for m, p in modules.items():
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and _name_of(node.func) in ("warning", "note",
                                                                        "problem"):
                first = node.args[0] if node.args else None
                assert isinstance(first, ast.Constant) and isinstance(first.value, str), \
                    f"{m}:{node.lineno}: a message's code is a literal string"
                codes.setdefault(first.value, []).append(m)
    return codes


def test_every_message_code_is_documented():
    """docs/messages.md lists each code the library uses, once, and no code it does not."""
    codes = _message_codes({m: p for m, p in _modules().items() if m != "isocorrect.messages"})
    assert codes, "the walk found no message"
    assert [c for c in codes if not CODE.match(c)] == []
    doc = (PACKAGE.parent / "docs" / "messages.md").read_text(encoding="utf-8")
    doc = doc.split("## Codes")[1]
    listed = re.findall(r"^\| `([a-z0-9_.]+)` \|", doc, flags=re.M)
    assert len(listed) == len(set(listed)), "a code is listed twice"
    assert sorted(set(codes) - set(listed)) == [], "used but not in docs/messages.md"
    assert sorted(set(listed) - set(codes)) == [], "in docs/messages.md but not used"


#: Standard-library modules and the Python version that brought them.
_STDLIB_SINCE = {"tomllib": (3, 11), "zoneinfo": (3, 9), "graphlib": (3, 9)}


def test_the_python_floor_is_true(root):
    """Every standard-library module the package imports exists at the floor
    ``requires-python`` states (tomllib needs 3.11: a 3.10 floor failed every command that
    reads a C3D or a channel map)."""
    import ast
    import tomllib

    spec = tomllib.loads((root / "pyproject.toml").read_text())["project"]["requires-python"]
    floor = tuple(int(x) for x in re.match(r">=\s*(\d+)\.(\d+)", spec).groups())
    needs = {}
    for path in (root / "isocorrect").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module] if isinstance(node, ast.ImportFrom) and node.module
                     else [])
            for name in names:
                top = name.split(".")[0]
                if top in _STDLIB_SINCE:
                    needs.setdefault(top, []).append(path.relative_to(root).as_posix())
    too_new = {m: p for m, p in needs.items() if _STDLIB_SINCE[m] > floor}
    assert not too_new, f"requires-python {spec} but these need newer: {too_new}"
    assert "tomllib" in needs  # the check sees the imports it is about


def test_no_module_only_re_exports(root):
    """A module holds code: one whose body is only a docstring, imports and ``__all__`` (a shim
    that keeps an old import path alive) is not kept; packages' ``__init__`` may gather names."""
    import ast

    shims = []
    for path in (root / "isocorrect").rglob("*.py"):
        if path.name in ("__init__.py", "__main__.py"):
            continue
        body = ast.parse(path.read_text(encoding="utf-8")).body
        rest = [n for n in body
                if not (isinstance(n, (ast.Import, ast.ImportFrom))
                        or (isinstance(n, ast.Expr) and isinstance(n.value, ast.Constant))
                        or (isinstance(n, ast.Assign)
                            and [getattr(t, "id", None) for t in n.targets] == ["__all__"]))]
        if body and not rest:
            shims.append(path.relative_to(root).as_posix())
    assert shims == []


def test_no_private_name_crosses_modules():
    """A private name (``_x``) is used only in its own module: never imported from another
    module, nor read through a module alias (``F._pyplot``). A private module (``_common``)
    serves its own package only."""
    mods = _modules()
    known = set(mods)
    bad = []
    for m, p in mods.items():
        tree = ast.parse(p.read_text(encoding="utf-8"))
        is_pkg = p.name == "__init__.py"
        package = m if is_pkg else m.rpartition(".")[0]
        aliases = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                full = _resolve(m, node, is_pkg)
                if not full.startswith("isocorrect"):
                    continue
                private_module = any(part.startswith("_") and not part.startswith("__")
                                     for part in full.split(".")[1:])
                parent = full.rpartition(".")[0]
                if private_module and not (m == parent or m.startswith(parent + ".")):
                    bad.append(f"{m}: from {full}")
                for a in node.names:
                    if f"{full}.{a.name}" in known:
                        aliases.add(a.asname or a.name)
                        if a.name.startswith("_") and not f"{full}.{a.name}".startswith(
                                package + "."):
                            bad.append(f"{m}: module {full}.{a.name}")
                    elif a.name.startswith("_") and not a.name.startswith("__"):
                        bad.append(f"{m}: {a.name} from {full}")
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.name.startswith("isocorrect") and a.asname:
                        aliases.add(a.asname)
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in aliases and node.attr.startswith("_")
                    and not node.attr.startswith("__")):
                bad.append(f"{m}: {node.value.id}.{node.attr}")
    assert bad == [], "\n".join(bad)
