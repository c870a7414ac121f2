"""Which proof units and which test files execute which function: measured on the unfaulted code, once.

A copy of the project gets a probe as the first statement of every function a fault is planted in (and at the top
of every module a module-level fault is planted in). Each proof unit and each test file then runs alone, in its own
process, with the probe recording the functions it executes, subprocesses included (the probe is installed by a
``sitecustomize`` on the copy's PYTHONPATH). One process per unit or file, so a module imported, a configuration
built or a fixture cached by one test file is never credited to another.

Why this selection is faithful: a fault changes only the body of its function (or its module's top level). A unit
or test file that never executes that function runs exactly the same code with the fault as without it, so it
passes with the fault as it does without; the units and files left out could not have caught it. A unit or test
file that fails on the unfaulted code cannot tell anything either; the campaign refuses to run while there is one.
"""
from __future__ import annotations

import ast
import copy
import functools
import hashlib
import json
import os
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

from proofs.faults.sites import find_node, replace_function, span

PROBE = '''\
"""Installed by proofs.faults.reach in a temporary copy only: records which functions run."""
import atexit
import builtins
import os

_out = os.environ.get("FAULTS_PROBE_OUT")
_label = os.environ.get("FAULTS_PROBE_LABEL", "")
_buffer = os.environ.get("FAULTS_PROBE_BUFFER") == "1"   # crosshair refuses file writes while it analyses
_seen = set()
_pending = []


def _write(lines):
    if _out and lines:
        with open(_out, "a", encoding="utf-8") as f:
            f.write("".join(lines))


def _probe(key):
    block = getattr(builtins, "__fault_block__", None)   # set by the drift check around each point's block
    seen = (key, block)
    if seen in _seen:
        return
    _seen.add(seen)
    line = _label + "\\t" + key + "\\t" + ("-" if block is None else str(block)) + "\\n"
    if _buffer:
        _pending.append(line)
    else:
        _write([line])


builtins.__fault_probe__ = _probe
atexit.register(lambda: _write(_pending))
'''


@functools.lru_cache(maxsize=64)
def _parsed(source: str) -> ast.Module:
    return ast.parse(source)


def probe_key(module: str, function: str, source: str) -> str:
    """The reach key of a fault's site: the function, or the module when the site is not inside a def."""
    if function:
        node = find_node(_parsed(source), function)
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            return f"{module}:{function}"
    return f"{module}:"


def _first_statement(body: list) -> int:
    """Index of the first statement after a docstring."""
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
            and isinstance(body[0].value.value, str):
        return 1
    return 0


def instrument(source: str, module: str, keys: set[str]) -> str:
    """The module with a probe call before the first statement of each function whose key is in ``keys`` (and at
    the top of the module if ``module:`` is). Lines are inserted, never changed."""
    tree = ast.parse(source)
    inserts: list[tuple[int, int, str]] = []   # (line before which to insert, indentation, key)
    for key in keys:
        mod, _, function = key.partition(":")
        if mod != module:
            continue
        if not function:
            body = tree.body
            i = _first_statement(body)
            while i < len(body) and isinstance(body[i], ast.ImportFrom) and body[i].module == "__future__":
                i += 1
            if i < len(body):
                inserts.append((body[i].lineno, 0, key))
            continue
        node = find_node(tree, function)
        i = _first_statement(node.body)
        if i < len(node.body):
            stmt = node.body[i]
        else:   # only a docstring: insert after it
            stmt = None
        line = stmt.lineno if stmt is not None else node.body[0].end_lineno + 1
        if stmt is not None and stmt.lineno == node.lineno:
            raise ValueError(f"{key}: a one-line def cannot be probed; write it on two lines")
        indent = stmt.col_offset if stmt is not None else node.body[0].col_offset
        inserts.append((line, indent, key))
    lines = source.splitlines(keepends=True)
    for line, indent, key in sorted(inserts, reverse=True):
        lines.insert(line - 1, " " * indent + f"__fault_probe__({key!r})\n")
    return "".join(lines)


REACH_FORMAT = "statements+blocks 1"   # what a reach map holds; a map of another format is measured again

# --- statement reach ---------------------------------------------------------------------------------------------
# Besides its function, each statement of a faulted function has a probe of its own, keyed by the statement's first
# line in the unfaulted source ("kernel/step.py@107"). A fault changes the code inside some statements only
# (``changed_statements``); a unit that never executed any of them runs the same code with the fault as without,
# and in the drift check only the blocks of points that executed one of them can differ.


def statement_key(module: str, stmt: ast.stmt) -> str:
    return f"{module}@{stmt.lineno}"


def _statement_lists(node: ast.AST):
    """The statement lists a node owns directly: its bodies, its handlers' and its match cases' bodies."""
    for name in ("body", "orelse", "finalbody"):
        value = getattr(node, name, None)
        if isinstance(value, list) and value and isinstance(value[0], ast.stmt):
            yield node, name
    for owner in list(getattr(node, "handlers", None) or []) + list(getattr(node, "cases", None) or []):
        yield owner, "body"


def _probe_call(key: str) -> ast.stmt:
    return ast.Expr(ast.Call(ast.Name("__fault_probe__", ast.Load()), [ast.Constant(key)], []))


def _probe_statements(node: ast.AST, module: str, function_node: ast.AST) -> None:
    for owner, name in list(_statement_lists(node)):
        out = []
        for i, stmt in enumerate(getattr(owner, name)):
            docstring = (owner is function_node and name == "body" and i == 0 and isinstance(stmt, ast.Expr)
                         and isinstance(stmt.value, ast.Constant) and isinstance(stmt.value.value, str))
            if not docstring:
                out.append(_probe_call(statement_key(module, stmt)))
            out.append(stmt)
            _probe_statements(stmt, module, function_node)
        setattr(owner, name, out)


def instrument_statements(source: str, module: str, keys: set[str]) -> str:
    """The module with a probe before every statement of each function whose key is in ``keys`` (nested defs
    included), keyed by the statement's line in ``source``. The functions are rewritten from their syntax tree."""
    tree = ast.parse(source)
    nodes = []
    for key in keys:
        mod, _, function = key.partition(":")
        if mod == module and function:
            node = find_node(tree, function)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                nodes.append(node)
    spans = {id(n): span(n) for n in nodes}
    outermost = [n for n in nodes if not any(m is not n and spans[id(m)][0] <= spans[id(n)][0]
                                             and spans[id(n)][1] <= spans[id(m)][1] for m in nodes)]
    for node in sorted(outermost, key=lambda n: spans[id(n)][0], reverse=True):
        probed = copy.deepcopy(node)
        _probe_statements(probed, module, probed)
        ast.fix_missing_locations(probed)
        source = replace_function(source, node, probed)
    return source


def _same(a, b) -> bool:
    return ast.dump(a) == ast.dump(b)


def _differing(a_list: list, b_list: list) -> list | None:
    """The innermost statements of ``a_list`` (the unfaulted code) whose probes fire whenever the fault's code
    runs: a statement changed in place (or the differing statements inside it), a statement removed or replaced
    (control reaches the fault exactly where it reached that statement), or for code inserted, the statement it
    was inserted before. None when code is appended at the end of the list: no statement of the list marks it, so
    the owner's probe has to."""
    import difflib
    matcher = difflib.SequenceMatcher(a=[ast.dump(x) for x in a_list], b=[ast.dump(x) for x in b_list],
                                      autojunk=False)
    out = []
    for op, i1, i2, j1, j2 in matcher.get_opcodes():
        if op == "equal":
            continue
        if op == "replace" and i2 - i1 == j2 - j1:
            for a, b in zip(a_list[i1:i2], b_list[j1:j2]):
                inner = _inside(a, b)
                out += [a] if inner is None else inner
        elif op in ("replace", "delete"):
            out += a_list[i1:i2]
        elif i1 < len(a_list):        # insert before a_list[i1]
            out.append(a_list[i1])
        else:
            return None
    return out


def _lists_of(node: ast.AST) -> dict:
    """Every statement list a statement owns, keyed by what it is (empty ones included, so that a try's ``else``
    is never paired with another try's ``finally``): (field, -1) for bodies, (field, i) for handlers and cases."""
    out = {}
    for name in ("body", "orelse", "finalbody"):
        value = getattr(node, name, None)
        if isinstance(value, list) and (not value or isinstance(value[0], ast.stmt)):
            out[(name, -1)] = (node, name)
    for field in ("handlers", "cases"):
        for i, owner in enumerate(getattr(node, field, None) or []):
            out[(field, i)] = (owner, "body")
    return out


def _inside(a: ast.AST, b: ast.AST) -> list | None:
    """Where two differing statements differ: the innermost differing statements of their bodies, or None when
    the statement's own parts differ (its kind, test, targets, value, an except clause's type, a case's pattern)."""
    if type(a) is not type(b):
        return None
    lists_a, lists_b = _lists_of(a), _lists_of(b)
    if lists_a.keys() != lists_b.keys():
        return None
    for field in a._fields:
        if field not in ("body", "orelse", "finalbody", "handlers", "cases") \
                and not _same_field(getattr(a, field), getattr(b, field)):
            return None
    out = []
    for key in lists_a:
        (oa, na), (ob, nb) = lists_a[key], lists_b[key]
        if oa is not a and not _same_header(oa, ob):
            return None
        inner = _differing(getattr(oa, na), getattr(ob, nb))
        if inner is None:
            return None
        out += inner
    return out


def _scope(fn: ast.AST) -> tuple:
    """What the compiler decides for the whole function from its body: the names it binds or declares global or
    nonlocal, and whether it is a generator. A fault that changes these acts before any statement runs (a deleted
    ``yield`` makes a generator an ordinary function), so statement reach must not be used for it."""
    bound, declared, generator = set(), set(), False
    stack = list(ast.iter_child_nodes(fn))
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            bound.add(node.name)
            stack.extend(node.decorator_list)
            continue
        if isinstance(node, ast.Lambda):
            continue
        if isinstance(node, ast.Name) and isinstance(node.ctx, (ast.Store, ast.Del)):
            bound.add(node.id)
        elif isinstance(node, (ast.Global, ast.Nonlocal)):
            declared |= {(type(node).__name__, name) for name in node.names}
        elif isinstance(node, (ast.Yield, ast.YieldFrom)):
            generator = True
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            bound |= {alias.asname or alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ExceptHandler) and node.name:
            bound.add(node.name)
        stack.extend(ast.iter_child_nodes(node))
    return frozenset(bound), frozenset(declared), generator


def _same_field(x, y) -> bool:
    if isinstance(x, list) and isinstance(y, list):
        return len(x) == len(y) and all(_same_field(p, q) for p, q in zip(x, y))
    if isinstance(x, ast.AST) and isinstance(y, ast.AST):
        return _same(x, y)
    return x == y


def _same_header(a: ast.AST, b: ast.AST) -> bool:
    return all(_same_field(getattr(a, f), getattr(b, f)) for f in a._fields if f != "body")


def changed_statements(module: str, source: str, changed: str, function: str) -> set[str] | None:
    """The statement keys of the innermost statements of ``function`` that the fault changes (comparing the two
    syntax trees, so that a function written anew by a rewrite compares by its code, not its layout), or None when
    the change is not inside the function's body (its signature or decorators: the function's reach is used)."""
    if not function:
        return None
    try:
        before, after = find_node(ast.parse(source), function), find_node(ast.parse(changed), function)
    except Exception:
        return None
    if not isinstance(before, (ast.FunctionDef, ast.AsyncFunctionDef)) or type(before) is not type(after):
        return None
    if not all(_same_field(getattr(before, f), getattr(after, f)) for f in before._fields if f != "body"):
        return None
    if _scope(before) != _scope(after):
        return None
    inner = _differing(before.body, after.body)
    if not inner:
        return None
    return {statement_key(module, stmt) for stmt in inner}


# The campaign's own files: what they change cannot change what the proofs and the tests execute.
NOT_HASHED = ("proofs/faults/", "tests/proofs/test_faults", "docs/FAULTS.md")


def tree_hash(root: str, paths: list[str], extra: str = "") -> str:
    h = hashlib.sha256(extra.encode())
    for top in sorted(paths):
        full = os.path.join(root, top)
        files = [full] if os.path.isfile(full) else sorted(
            os.path.join(d, f) for d, dirs, fs in os.walk(full) for f in fs
            if "__pycache__" not in d and not f.endswith(".pyc"))
        for f in sorted(files):
            rel = os.path.relpath(f, root).replace(os.sep, "/")
            if rel.startswith(NOT_HASHED) or "/.hypothesis/" in f"/{rel}":
                continue
            h.update(rel.encode())
            with open(f, "rb") as fh:
                h.update(hashlib.sha256(fh.read()).digest())
    return h.hexdigest()[:16]


def copy_tree(root: str, dest: str, paths: list[str]) -> None:
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".hypothesis", ".pytest_cache")
    for top in paths:
        src = os.path.join(root, top)
        if os.path.isdir(src):
            shutil.copytree(src, os.path.join(dest, top), ignore=ignore)
        elif os.path.exists(src):
            shutil.copy2(src, os.path.join(dest, top))


def environment(copy: str, **extra) -> dict:
    env = dict(os.environ, PYTHONPATH=copy, PYTHONDONTWRITEBYTECODE="1", **extra)
    env.pop("MUTANT_UNDER_TEST", None)
    return env


def test_files(root: str, project: dict) -> list[str]:
    exclude = {os.path.normpath(p) for p in project.get("exclude_tests", [])}
    out = []
    for top in project.get("tests", ["tests"]):
        full = os.path.join(root, top)
        if os.path.isfile(full):
            out.append(top)
            continue
        for d, _, files in os.walk(full):
            for f in files:
                if f.startswith("test_") and f.endswith(".py"):
                    rel = os.path.relpath(os.path.join(d, f), root)
                    if os.path.normpath(rel) not in exclude:
                        out.append(rel)
    return sorted(out)


def command(template: list[str]) -> list[str]:
    return [sys.executable if part == "{python}" else part for part in template]


def list_units(copy: str, project: dict) -> list[str]:
    p = subprocess.run(command(project["proof_units"]) + ["--list"], cwd=copy, env=environment(copy),
                       capture_output=True, text=True, timeout=300)
    if p.returncode != 0:
        raise RuntimeError(f"listing the proof units failed: {p.stderr[-800:]}")
    return [line.strip() for line in p.stdout.splitlines() if line.strip()]


def pytest_command(files: list[str], stop_first: bool = True) -> list[str]:
    return [sys.executable, "-m", "pytest", *(["-x"] if stop_first else []), "-q", "-p", "no:cacheprovider",
            "-o", "addopts=", *files]


def _run_labelled(copy: str, label: str, cmd: list[str], out: str, timeout: float, buffer: bool = False) -> dict:
    env = environment(copy, FAULTS_PROBE_OUT=out, FAULTS_PROBE_LABEL=label,
                      **({"FAULTS_PROBE_BUFFER": "1"} if buffer else {}))
    t0 = time.perf_counter()
    try:
        rc = subprocess.run(cmd, cwd=copy, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            timeout=timeout).returncode
    except subprocess.TimeoutExpired:
        rc = "timeout"
    return {"rc": rc, "seconds": round(time.perf_counter() - t0, 2)}


def measure(root: str, project: dict, keys: set[str], modules: set[str], workers: int = 2,
            timeout: float = 1800, log=print, tests: bool = True, only_units: list[str] | None = None) -> dict:
    """Run every proof unit (or ``only_units``) and every candidate test file once on an instrumented copy; return
    the reach map: per unit and file, the probed functions it executed ("reached") and the probed statements with
    the blocks of drift-check points they ran in ("stmts")."""
    import tempfile
    with tempfile.TemporaryDirectory(prefix="faults-reach-") as tmp:
        copy = os.path.join(tmp, "project")
        os.makedirs(copy)
        copy_tree(root, copy, project["copy"])
        for module in sorted(modules):
            path = os.path.join(copy, module)
            with open(path, encoding="utf-8") as f:
                text = f.read()
            with open(path, "w", encoding="utf-8") as f:
                f.write(instrument(instrument_statements(text, module, keys), module, keys))
        with open(os.path.join(copy, "sitecustomize.py"), "w", encoding="utf-8") as f:
            f.write(PROBE)
        out = os.path.join(tmp, "reached.tsv")
        units = list_units(copy, project) if only_units is None else list(only_units)
        files = test_files(copy, project) if tests else []
        jobs = [("unit", u, command(project["proof_units"]) + [u]) for u in units]
        jobs += [("test", f, pytest_command([f], stop_first=False)) for f in files]
        log(f"reach: {len(units)} proof units and {len(files)} test files, each alone, {workers} at a time")
        results: dict = {"unit": {}, "test": {}}

        def run(job):
            kind, label, cmd = job
            r = _run_labelled(copy, label, cmd, out, timeout, buffer=label == "CROSSHAIR")
            log(f"reach: {kind} {label}: rc={r['rc']} {r['seconds']}s")
            return kind, label, r
        with ThreadPoolExecutor(max_workers=workers) as pool:
            for kind, label, r in pool.map(run, jobs):
                results[kind][label] = dict(r, reached=[], stmts={})
        if os.path.exists(out):
            with open(out, encoding="utf-8") as f:
                for line in f:
                    label, key, block = (line.rstrip("\n").split("\t") + ["-"])[:3]
                    for kind in ("unit", "test"):
                        if label not in results[kind]:
                            continue
                        entry = results[kind][label]
                        if "@" in key:       # a statement, with the drift check's block of points ("-": outside)
                            entry["stmts"].setdefault(key, set()).add(block)
                        elif key not in entry["reached"]:
                            entry["reached"].append(key)
        # crosshair analyses in a process that ends without running atexit handlers, so its probe records
        # nothing: credit the unit with every probed function of every module the contracts import (a superset).
        if "CROSSHAIR" in results["unit"]:
            users = {m for m in modules if "proofs.contracts" in importers(module_graph(copy, project["copy"]), m)}
            results["unit"]["CROSSHAIR"]["reached"] = sorted(k for k in keys if k.partition(":")[0] in users)
            results["unit"]["CROSSHAIR"]["static"] = True
            results["unit"]["CROSSHAIR"]["stmts"] = None     # unknown: the function's reach decides
        for kind in ("unit", "test"):
            for r in results[kind].values():
                r["reached"].sort()
                if r["stmts"] is not None:
                    r["stmts"] = {k: sorted(v, key=lambda b: (b != "-", int(b) if b != "-" else 0))
                                  for k, v in sorted(r["stmts"].items())}
        return {"units": results["unit"], "tests": results["test"] if tests else None, "unit_order": units}


def load_or_measure(root: str, project: dict, keys: set[str], modules: set[str], cache_dir: str, workers: int,
                    log=print, tests: bool = True) -> dict:
    """The reach map kept for this tree and these probes, or a new measurement (without the test files when
    ``tests`` is False; a map with them serves that case too)."""
    digest = tree_hash(root, project["copy"], REACH_FORMAT + "\n" + "\n".join(sorted(keys)))
    path = os.path.join(cache_dir, f"reach-{digest}.json")
    if not tests and not os.path.exists(path) and os.path.exists(path[:-5] + "-proofs.json"):
        path = path[:-5] + "-proofs.json"
    if not tests and os.path.exists(path):
        with open(path, encoding="utf-8") as f:
            return dict(json.load(f), tests=None)
    if os.path.exists(path):
        with open(path, encoding="utf-8") as f:
            log(f"reach: measured before for this tree ({os.path.relpath(path, root)})")
            return json.load(f)
    t0 = time.perf_counter()
    result = measure(root, project, keys, modules, workers, log=log, tests=tests)
    result["hash"], result["seconds"] = digest, round(time.perf_counter() - t0, 1)
    if not tests:
        path = path[:-5] + "-proofs.json"
    os.makedirs(cache_dir, exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        json.dump(result, f, indent=1, sort_keys=True)
    log(f"reach: measured in {result['seconds']:.0f}s, kept in {os.path.relpath(path, root)}")
    return result


# --- static reach: which files can import a module at all -----------------------------------------------------------
def module_graph(root: str, paths: list[str]) -> dict[str, set[str]]:
    """module name -> the project modules it imports (any ``import`` or ``from ... import`` anywhere in the file,
    a package's ``__init__`` included, and any string constant that names a project module: a test that starts
    ``python -m workcell`` in a subprocess depends on ``workcell``)."""
    files = {}
    for top in paths:
        full = os.path.join(root, top)
        if not os.path.isdir(full):
            continue
        for d, dirs, fs in os.walk(full):
            dirs[:] = [x for x in dirs if x != "__pycache__" and not x.startswith(".")]
            for f in fs:
                if f.endswith(".py"):
                    rel = os.path.relpath(os.path.join(d, f), root).replace(os.sep, "/")
                    name = rel[:-3].replace("/", ".").removesuffix(".__init__")
                    files[name] = os.path.join(d, f)
    known = set(files)
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        with open(path, encoding="utf-8") as fh:
            try:
                tree = ast.parse(fh.read())
            except SyntaxError:
                tree = ast.Module(body=[], type_ignores=[])
        package = name if path.endswith("__init__.py") else name.rpartition(".")[0]
        deps: set[str] = set()
        for node in ast.walk(tree):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parts = package.split(".")
                    parent = ".".join(parts[:len(parts) - node.level + 1])
                    base = f"{parent}.{base}".strip(".") if base else parent
                targets = [base] + [f"{base}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in known:
                targets = [node.value]
            for t in targets:
                parts = t.split(".")
                deps.update(".".join(parts[:i]) for i in range(1, len(parts) + 1) if ".".join(parts[:i]) in known)
        graph[name] = deps - {name}
    return graph


def importers(graph: dict[str, set[str]], module_path: str) -> set[str]:
    """Every module that imports ``module_path`` (a file path in the project), directly or not, and itself."""
    target = module_path[:-3].replace("/", ".").removesuffix(".__init__")
    users, frontier = {target}, [target]
    reverse: dict[str, set[str]] = {}
    for m, deps in graph.items():
        for d in deps:
            reverse.setdefault(d, set()).add(m)
    while frontier:
        for m in reverse.get(frontier.pop(), ()):
            if m not in users:
                users.add(m)
                frontier.append(m)
    return users


def static_test_files(root: str, project: dict, module_path: str, graph: dict | None = None) -> list[str]:
    """The candidate test files that can reach ``module_path``: those that import it, directly or through any
    project module, or whose directory's conftest.py does. A superset of the files that execute a function in it,
    found without running anything. Ordered: the kernel and model tests first (small and aimed at the code), then
    by file size."""
    graph = graph if graph is not None else module_graph(root, project["copy"])
    users = importers(graph, module_path)
    out = []
    for rel in test_files(root, project):
        name = rel[:-3].replace(os.sep, ".").replace("/", ".")
        parts = name.split(".")
        conftests = {".".join(parts[:i] + ["conftest"]) for i in range(1, len(parts))}
        if name in users or conftests & users:
            out.append(rel)
    rank = {"tests/kernel/": 0, "tests/models/": 1, "tests/proofs/": 2}
    return sorted(out, key=lambda r: (next((v for k, v in rank.items() if r.startswith(k)), 3),
                                      os.path.getsize(os.path.join(root, r)), r))
