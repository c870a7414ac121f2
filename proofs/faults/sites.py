"""Faults and their code sites: where a fault goes, what it changes, and applying it to source text.

A fault is named by (module, function, what) and the requirement ids it attacks. Two forms:

* a *patch* (the hand-written faults of ``catalogue.toml``): a piece of code inside the function and its
  replacement. It is anchored on the code's structure, not on its text: ``old`` is parsed, and when it is one or
  more whole statements (a statement deleted or replaced) or an expression (a condition changed), the function's
  syntax tree must hold exactly one such run of statements, or one such expression, equal to it whatever the
  layout, comments or line numbers; the replacement is parsed the same way. Only a fragment that does not parse
  on its own (a line such as ``if x:``) is matched as exact text, which must occur exactly once;
* a *rewrite*: the n-th node of one kind inside the function (a statement, a comparison operator, an ``if``, an
  operand of ``and``/``or``), recorded with its source text; applying it re-finds the node and checks the text.

A site that is not there any more (the function was renamed or moved, the code changed, the node is different)
raises ``SiteNotFound`` naming the fault, its function and what is missing: a fault is never silently skipped.
"""
from __future__ import annotations

import ast
import dataclasses
import copy
import difflib
import textwrap
from dataclasses import dataclass, field

KINDS = {
    "delete": "statement deleted",
    "compare-shift": "comparison shifted (< <-> <=, > <-> >=: off by one)",
    "compare-flip": "comparison flipped (negated)",
    "force-true": "branch forced (if c -> if True)",
    "force-false": "branch forced (if c -> if False)",
    "drop-operand": "boolean operand dropped",
    "skip-for-kind": "check skipped for one claim kind",
    "threshold-swap": "threshold swapped for another",
    "patch": "other hand-written change",
}

SHIFT = {ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt}
FLIP = {ast.Lt: ast.GtE, ast.LtE: ast.Gt, ast.Gt: ast.LtE, ast.GtE: ast.Lt, ast.Eq: ast.NotEq, ast.NotEq: ast.Eq,
        ast.In: ast.NotIn, ast.NotIn: ast.In, ast.Is: ast.IsNot, ast.IsNot: ast.Is}
OP_TEXT = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!=", ast.In: "in",
           ast.NotIn: "not in", ast.Is: "is", ast.IsNot: "is not"}


class SiteNotFound(Exception):
    """The fault's site is not where the fault says (renamed, moved or changed code)."""


@dataclass(frozen=True)
class Fault:
    id: str
    module: str                 # path in the project, e.g. "kernel/abstract.py"
    function: str               # qualified name ("source_health", "Arbiter._clock"); "" = module level
    kind: str                   # a key of KINDS
    what: str                   # one line for people
    reqs: tuple[str, ...]
    origin: str = "hand"        # "hand" or "generated"
    old: str = ""               # patch: text found exactly once in the function
    new: str = ""
    op: str = ""                # rewrite: the generator's operator (a key of KINDS)
    index: int = -1             # rewrite: which node of that operator, in ast.walk order of the function
    target: str = ""            # rewrite: ast.unparse of that node when the fault was made
    detail: int = 0             # rewrite: which comparison operator / boolean operand inside the node
    why: str = ""
    equivalent: str = ""        # why no valid configuration can tell this fault from the code (argued), if so

    @property
    def site(self) -> str:
        return f"{self.module}::{self.function or '<module>'}"

    def apply(self, source: str) -> str:
        """The module's text with this fault in it; raises SiteNotFound, or SyntaxError for a bad patch."""
        try:
            changed = apply_patch(source, self) if self.op == "" else apply_rewrite(source, self)
        except SiteNotFound as exc:
            text = str(exc)
            text = text if text.startswith(f"{self.id}:") else f"{self.id}: {text}"
            raise SiteNotFound(text if self.module in text else f"{text} in {self.module}") from None
        if changed == source:
            raise SiteNotFound(f"{self.id}: the fault changes nothing at {self.site}")
        compile(changed, self.module, "exec")
        return changed


# --- finding a function ---------------------------------------------------------------------------------------
def find_node(tree: ast.Module, qualname: str) -> ast.AST:
    """The def or class named by a dotted qualified name ("Arbiter._clock"); "" is the module itself."""
    if not qualname:
        return tree
    node: ast.AST = tree
    for part in qualname.split("."):
        body = getattr(node, "body", [])
        hits = [n for n in body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))
                and n.name == part]
        if len(hits) != 1:
            if hits:
                raise SiteNotFound(f"function {qualname!r}: defined twice")
            names = [n.name for n in body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))]
            near = difflib.get_close_matches(part, names, n=3)
            raise SiteNotFound(f"function {qualname!r}: not found" + (f" (near: {', '.join(near)})" if near else ""))
        node = hits[0]
    return node


def span(node: ast.AST) -> tuple[int, int]:
    """First and last line (1-based) of a def or class, decorators included."""
    first = min([node.lineno] + [d.lineno for d in getattr(node, "decorator_list", [])])
    return first, node.end_lineno


def functions(source: str) -> list[str]:
    """Qualified names of every def in a module (methods as Class.method), in source order."""
    out = []

    def visit(body, prefix):
        for n in body:
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)):
                out.append(prefix + n.name)
            elif isinstance(n, ast.ClassDef):
                visit(n.body, prefix + n.name + ".")
    visit(ast.parse(source).body, "")
    return out


# --- patches ----------------------------------------------------------------------------------------------------
_NO_POSITIONS = dict(annotate_fields=True, include_attributes=False)


def _same(a: ast.AST, b: ast.AST) -> bool:
    """Equal syntax trees, positions aside (the cheap type test first: dumping every subtree is slow)."""
    return type(a) is type(b) and ast.dump(a, **_NO_POSITIONS) == ast.dump(b, **_NO_POSITIONS)


def _code(text: str) -> list[ast.stmt] | None:
    """The statements of a fault's ``old`` or ``new`` text (its indentation removed), or None if it is only a
    fragment (a line such as ``if x:``)."""
    try:
        return ast.parse(textwrap.dedent(text).strip("\n")).body
    except SyntaxError:
        return None


def _all_statement_lists(fn: ast.AST):
    if fn_is_module := isinstance(fn, ast.Module):
        yield fn, "body"
    for owner, name in _statement_lists(fn):
        if not (fn_is_module and owner is fn):
            yield owner, name


def _statement_runs(fn: ast.AST, wanted: list[ast.stmt]) -> list[tuple[list, int]]:
    """Every (statement list, start) inside the function where the statements ``wanted`` stand in a row."""
    out = []
    for owner, name in _all_statement_lists(fn):
        body = getattr(owner, name)
        for i in range(len(body) - len(wanted) + 1):
            if all(_same(body[i + k], w) for k, w in enumerate(wanted)):
                out.append((body, i))
    return out


def _expressions(fn: ast.AST, wanted: ast.expr) -> list[tuple[ast.AST, str, int | None]]:
    """Every (parent, field, index) inside the function holding an expression equal to ``wanted``."""
    out = []
    for parent in ast.walk(fn):
        for name, value in ast.iter_fields(parent):
            if isinstance(value, ast.expr) and _same(value, wanted):
                out.append((parent, name, None))
            elif isinstance(value, list):
                out += [(parent, name, i) for i, v in enumerate(value) if isinstance(v, ast.expr) and _same(v, wanted)]
    return out


def _unparse_into(source: str, tree: ast.Module, node: ast.AST) -> str:
    """The module's text with the (changed) def or class ``node`` written in place; the whole module when the site
    is its top level."""
    if node is tree:
        return ast.unparse(tree) + "\n"
    return replace_function(source, node, node)


def _structural_patch(source: str, fault: "Fault") -> str | None:
    """The fault applied by syntax tree, or None when ``old`` is only a text fragment."""
    wanted = _code(fault.old)
    if not wanted:
        return None
    tree = ast.parse(source)
    node = find_node(tree, fault.function)
    where = fault.site
    is_expression = len(wanted) == 1 and isinstance(wanted[0], ast.Expr)
    runs = _statement_runs(node, wanted)
    if is_expression and not runs:
        hits = _expressions(node, wanted[0].value)
        if len(hits) != 1:
            raise SiteNotFound(f"fault site not found: the expression `{ast.unparse(wanted[0].value)[:100]}` occurs "
                               f"{len(hits)} times in {where} (it must occur exactly once)")
        replacement = _code(fault.new)
        if not (replacement and len(replacement) == 1 and isinstance(replacement[0], ast.Expr)):
            raise SiteNotFound(f"the replacement of an expression must be an expression: {fault.new!r}")
        parent, name, index = hits[0]
        if index is None:
            setattr(parent, name, replacement[0].value)
        else:
            getattr(parent, name)[index] = replacement[0].value
        return _unparse_into(source, tree, node)
    if len(runs) != 1:
        first = ast.unparse(wanted[0]).splitlines()[0][:100]
        raise SiteNotFound(f"fault site not found: the statement{'s' if len(wanted) > 1 else ''} `{first}`"
                           f"{' ...' if len(wanted) > 1 else ''} occur{'' if len(wanted) > 1 else 's'} {len(runs)} "
                           f"times in {where} (it must occur exactly once)")
    body, start = runs[0]
    replacement = _code(fault.new) if fault.new.strip() else []
    if replacement is None:
        raise SiteNotFound(f"the replacement of statements must be statements: {fault.new!r}")
    body[start:start + len(wanted)] = replacement
    if not body:
        body.append(ast.Pass())
    return _unparse_into(source, tree, node)


def apply_patch(source: str, fault: Fault) -> str:
    """Structure first; the exact text when ``old`` is a fragment, or a part of a larger node (some operands of
    an ``and``, a keyword argument) that the tree does not hold on its own."""
    try:
        structural = _structural_patch(source, fault)
    except SiteNotFound as exc:
        try:
            return _text_patch(source, fault)
        except SiteNotFound:
            try:
                find_node(ast.parse(source), fault.function)
            except SiteNotFound:
                raise exc from None          # the function itself is gone: the nearest names say enough
            raise SiteNotFound(str(exc) + _moved_to(source, fault)) from None
    if structural is not None:
        return structural
    return _text_patch(source, fault)


def _moved_to(source: str, fault: Fault) -> str:
    """Where else in the module the fault's code stands now, as a hint for the error ("" if nowhere)."""
    wanted = _code(fault.old)
    if not wanted:
        return ""
    tree = ast.parse(source)
    found = []
    for name in functions(source):
        if name == fault.function:
            continue
        node = find_node(tree, name)
        if _statement_runs(node, wanted) or (len(wanted) == 1 and isinstance(wanted[0], ast.Expr)
                                              and _expressions(node, wanted[0].value)):
            found.append(name)
    return f"; it is now in {', '.join(found)} (move the fault there)" if found else ""


def _text_patch(source: str, fault: Fault) -> str:
    tree = ast.parse(source)
    node = find_node(tree, fault.function)
    lines = source.splitlines(keepends=True)
    first, last = (1, len(lines)) if node is tree else span(node)
    segment = "".join(lines[first - 1:last])
    found = segment.count(fault.old)
    if found != 1:
        raise SiteNotFound(f"{fault.id}: fault site not found: the text {fault.old!r} occurs {found} times in "
                           f"{fault.site} (it must occur exactly once)")
    return "".join(lines[:first - 1]) + segment.replace(fault.old, fault.new) + "".join(lines[last:])


# --- rewrites: the generated faults -------------------------------------------------------------------------------
def _statement_lists(fn: ast.AST):
    """(owner, field) of every statement list inside the function, the function's own body included."""
    for node in ast.walk(fn):
        for name in ("body", "orelse", "finalbody"):
            value = getattr(node, name, None)
            if isinstance(value, list) and value and isinstance(value[0], ast.stmt):
                if node is not fn and isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                    continue     # a nested def is its own function
                yield node, name


def _is_docstring(owner, name, stmt) -> bool:
    return (name == "body" and isinstance(owner, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))
            and owner.body and owner.body[0] is stmt and isinstance(stmt, ast.Expr)
            and isinstance(stmt.value, ast.Constant) and isinstance(stmt.value.value, str))


def candidates(fn: ast.AST, op: str) -> list:
    """The nodes of one operator inside a function, in a fixed order: (node, owner list info, detail)."""
    out = []
    if op == "delete":
        for owner, name in _statement_lists(fn):
            for stmt in getattr(owner, name):
                if not isinstance(stmt, (ast.Pass, ast.Global, ast.Nonlocal)) and not _is_docstring(owner, name, stmt):
                    out.append((stmt, (owner, name), 0))
    elif op in ("compare-shift", "compare-flip"):
        table = SHIFT if op == "compare-shift" else FLIP
        for node in ast.walk(fn):
            if isinstance(node, ast.Compare):
                for i, o in enumerate(node.ops):
                    if type(o) in table:
                        out.append((node, None, i))
    elif op in ("force-true", "force-false"):
        out = [(n, None, 0) for n in ast.walk(fn) if isinstance(n, (ast.If, ast.IfExp, ast.While)) and
               not (isinstance(n.test, ast.Constant))]
        if op == "force-true":    # forcing a loop's condition True never ends it: only branches
            out = [c for c in out if not isinstance(c[0], ast.While)]
    elif op == "drop-operand":
        for node in ast.walk(fn):
            if isinstance(node, ast.BoolOp):
                out += [(node, None, i) for i in range(len(node.values))]
    return out


def describe(node, op: str, detail: int) -> str:
    text = ast.unparse(node)
    short = text if len(text) <= 90 else text[:87] + "..."
    if op == "delete":
        return f"delete `{short.splitlines()[0]}`" + (" (and its block)" if "\n" in text else "")
    if op in ("compare-shift", "compare-flip"):
        table = SHIFT if op == "compare-shift" else FLIP
        o = type(node.ops[detail])
        return f"`{OP_TEXT[o]}` -> `{OP_TEXT[table[o]]}` in `{short}`"
    if op in ("force-true", "force-false"):
        return f"force `{ast.unparse(node.test)[:80]}` {'True' if op == 'force-true' else 'False'}"
    if op == "drop-operand":
        return f"drop `{ast.unparse(node.values[detail])[:60]}` from `{short}`"
    raise ValueError(op)


class _Replace(ast.NodeTransformer):
    def __init__(self, old, new):
        self.old, self.new = old, new

    def visit(self, node):
        if node is self.old:
            return self.new
        return super().visit(node)


def rewrite(fn: ast.AST, op: str, index: int, detail: int) -> ast.AST:
    """A copy of the function with the operator applied to its index-th candidate node."""
    fn = copy.deepcopy(fn)
    found = candidates(fn, op)
    if index >= len(found):
        raise SiteNotFound(f"{op} #{index}: the function has only {len(found)} such nodes")
    node, owner, detail = found[index][0], found[index][1], detail
    if op == "delete":
        body = getattr(owner[0], owner[1])
        body.remove(node)
        if not body:
            body.append(ast.Pass())
        return fn
    if op in ("compare-shift", "compare-flip"):
        table = SHIFT if op == "compare-shift" else FLIP
        node.ops[detail] = table[type(node.ops[detail])]()
        return fn
    if op in ("force-true", "force-false"):
        node.test = ast.Constant(op == "force-true")
        return fn
    if op == "drop-operand":
        rest = [v for i, v in enumerate(node.values) if i != detail]
        replacement = rest[0] if len(rest) == 1 else ast.BoolOp(node.op, rest)
        return _Replace(node, replacement).visit(fn)
    raise ValueError(op)


def apply_rewrite(source: str, fault: Fault) -> str:
    tree = ast.parse(source)
    fn = find_node(tree, fault.function)
    found = candidates(fn, fault.op)
    if fault.index >= len(found) or ast.unparse(found[fault.index][0]) != fault.target \
            or found[fault.index][2] != fault.detail:
        raise SiteNotFound(f"{fault.id}: fault site not found: {fault.op} #{fault.index} of {fault.site} is no "
                           f"longer `{fault.target[:80]}`")
    new_fn = rewrite(fn, fault.op, fault.index, fault.detail)
    return replace_function(source, fn, new_fn)


def replace_function(source: str, old: ast.AST, new: ast.AST) -> str:
    lines = source.splitlines(keepends=True)
    first, last = span(old)
    indent = " " * old.col_offset
    text = "".join(indent + line if line.strip() else line for line in ast.unparse(new).splitlines(keepends=True))
    return "".join(lines[:first - 1]) + text + "\n" + "".join(lines[last:])


OPERATORS = ("delete", "compare-shift", "compare-flip", "force-true", "force-false", "drop-operand")
# The default set: every statement deleted, and every comparison changed once: an ordering shifted by one
# (< <-> <=, > <-> >=), an (in)equality, membership or identity test flipped. "all" adds the flipped orderings,
# both forced directions of every branch and every boolean operand dropped (about 1.6 times as many faults).
DEFAULT_OPERATORS = ("delete", "compare")


def _wanted(op: str, node, detail: int, operators) -> bool:
    if "all" in operators or op in operators:
        return True
    if "compare" in operators and op == "compare-shift":
        return True
    if "compare" in operators and op == "compare-flip":
        return type(node.ops[detail]) not in SHIFT
    return False


def generate(module: str, source: str, function: str, reqs: tuple[str, ...],
             operators=DEFAULT_OPERATORS) -> list[Fault]:
    """The generated faults of one function (``operators``: see DEFAULT_OPERATORS). Each changes the function:
    a statement removed, an operator replaced by another, a condition replaced by a constant, an operand
    removed; none of these can leave the code as it was."""
    tree = ast.parse(source)
    fn = find_node(tree, function)
    out = []
    for op in OPERATORS:
        for index, (node, _, detail) in enumerate(candidates(fn, op)):
            if not _wanted(op, node, detail, operators):
                continue
            out.append(Fault(id=generated_id(module, function, op, index), module=module, function=function, kind=op,
                             what=describe(node, op, detail), reqs=reqs, origin="generated", op=op, index=index,
                             target=ast.unparse(node), detail=detail))
    return out


@dataclass
class Catalogue:
    """catalogue.toml as read: the project settings, requirement -> functions, and the hand-written faults."""

    project: dict
    requirements: dict[str, list[str]]
    hand: list[Fault] = field(default_factory=list)
    # generated fault id -> (the node's text and the function's code hash when it was argued, why it is equivalent)
    equivalent: dict[str, tuple[str, str, str]] = field(default_factory=dict)

    def argue(self, faults: list[Fault], sources: dict[str, str]) -> list[Fault]:
        """The generated faults with their [[equivalent]] argument attached. An argument holds for the code it was
        made on: the fault's node (``target``) and its whole function (``function_sha256``, ``function_hash`` of
        the function's syntax tree; an argument that also rests on other code names it in ``why``). A fault that
        is gone, or whose node or function has changed since, is an error: argue again."""
        by_id = {f.id: f for f in faults if f.origin == "generated"}
        made = {(f.module, f.function, f.op) for f in by_id.values()}
        out = list(faults)
        for fid, (target, digest, why) in sorted(self.equivalent.items()):
            fault = by_id.get(fid)
            if fault is None and not any(fid == generated_id(module, function, op, fid.rpartition("#")[2])
                                         for module, function, op in made):
                continue          # that operator or function is not in this run
            if fault is None:
                raise SiteNotFound(f"[[equivalent]] {fid}: no such generated fault (the function changed: argue again)")
            if fault.target != target:
                raise SiteNotFound(f"[[equivalent]] {fid}: argued for `{target[:80]}`, the node is now "
                                   f"`{fault.target[:80]}` (argue again)")
            now = function_hash(sources[fault.module], fault.function)
            if now != digest:
                raise SiteNotFound(f"[[equivalent]] {fid}: the function changed since it was argued (function_sha256 "
                                   f"{digest}, now {now}): argue again")
            out[out.index(fault)] = dataclasses.replace(fault, equivalent=why)
        return out

    def functions_of(self, req: str) -> list[tuple[str, str]]:
        return [tuple(entry.split(":", 1)) for entry in self.requirements.get(req, [])]

    def reqs_of(self) -> dict[tuple[str, str], tuple[str, ...]]:
        """(module, function) -> the requirement ids it discharges, in the registry's order."""
        out: dict[tuple[str, str], list[str]] = {}
        for req, entries in self.requirements.items():
            for entry in entries:
                module, _, function = entry.partition(":")
                out.setdefault((module, function), [])
                if req not in out[(module, function)]:
                    out[(module, function)].append(req)
        return {k: tuple(v) for k, v in out.items()}


def generated_id(module: str, function: str, op: str, index) -> str:
    return f"{module.removesuffix('.py').replace('/', '.')}.{function}:{op}#{index}"


def function_hash(source: str, function: str) -> str:
    """16 hex digits of the SHA-256 of the function's syntax tree (layout and comments left out)."""
    import hashlib
    return hashlib.sha256(ast.dump(find_node(ast.parse(source), function)).encode()).hexdigest()[:16]


def load_catalogue(path: str) -> Catalogue:
    import tomllib
    with open(path, "rb") as f:
        data = tomllib.load(f)
    hand = []
    seen = set()
    for i, raw in enumerate(data.get("fault", [])):
        missing = {"id", "req", "kind", "module", "function", "old", "new", "what"} - set(raw)
        if missing:
            raise ValueError(f"{path}: fault #{i} lacks {sorted(missing)}")
        if raw["kind"] not in KINDS:
            raise ValueError(f"{path}: fault {raw['id']}: unknown kind {raw['kind']!r}")
        if raw["id"] in seen:
            raise ValueError(f"{path}: fault id {raw['id']!r} repeated")
        seen.add(raw["id"])
        reqs = (raw["req"],) if isinstance(raw["req"], str) else tuple(raw["req"])
        hand.append(Fault(id=raw["id"], module=raw["module"], function=raw["function"], kind=raw["kind"],
                          what=raw["what"], reqs=reqs, old=raw["old"], new=raw["new"], why=raw.get("why", ""),
                          equivalent=raw.get("equivalent", "").strip()))
    for entries in data.get("requirements", {}).values():
        for entry in entries:
            if ":" not in entry:
                raise ValueError(f"{path}: requirement entry {entry!r} must be 'module.py:function'")
    equivalent = {}
    for i, raw in enumerate(data.get("equivalent", [])):
        missing = {"id", "target", "function_sha256", "why"} - set(raw)
        if missing or not str(raw.get("why", "")).strip():
            raise ValueError(f"{path}: [[equivalent]] #{i} lacks {sorted(missing) or ['why']}")
        if raw["id"] in equivalent:
            raise ValueError(f"{path}: [[equivalent]] {raw['id']!r} repeated")
        equivalent[raw["id"]] = (raw["target"], raw["function_sha256"], raw["why"].strip())
    return Catalogue(data.get("project", {}), data.get("requirements", {}), hand, equivalent)
