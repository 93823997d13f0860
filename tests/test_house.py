"""The package's import graph, read from the source with ``ast`` (every ``import`` of an
``srbm`` module, at module level or inside a function): no cycles, and the work rooms
(``srbm.rl``, ``srbm.env``, ``srbm.to``, ``srbm.viz``) import nothing from the edge
(``srbm.tasks``, ``srbm.app``)."""

from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

from conftest import REPO

PACKAGE = REPO / "srbm"
WORK_ROOMS = ("srbm.rl", "srbm.env", "srbm.to", "srbm.viz")
EDGE = ("srbm.tasks", "srbm.app")


def modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(REPO).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def import_graph() -> dict[str, set[str]]:
    """Module -> the srbm modules it imports (``from a.b import c``: ``a.b.c`` if that is a
    module, else ``a.b``)."""
    mods = modules()

    def known(name: str) -> str:
        while name not in mods and "." in name:
            name = name.rsplit(".", 1)[0]
        return name

    graph: dict[str, set[str]] = {m: set() for m in mods}
    for name, path in mods.items():
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                targets = [known(a.name) for a in node.names if a.name.split(".")[0] == "srbm"]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:       # relative: from the module's own package upwards
                    base = ".".join(package.split(".")[:len(package.split(".")) - node.level + 1]
                                    + ([base] if base else []))
                if base.split(".")[0] != "srbm":
                    continue
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else known(base) for a in node.names]
            else:
                continue
            graph[name].update(t for t in targets if t != name)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iteratively)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        top = stack.pop()
                        on_stack.discard(top)
                        component.append(top)
                        if top == node:
                            break
                    if len(component) > 1:
                        found.append(sorted(component))
            elif child not in index:
                index[child] = low[child] = len(index)
                stack.append(child)
                on_stack.add(child)
                work.append((child, iter(sorted(graph.get(child, ())))))
            elif child in on_stack:
                low[node] = min(low[node], index[child])
    return found


def test_the_graph_reader_sees_imports_and_cycles():
    graph = import_graph()
    assert "srbm.rl.trainer" in graph["srbm.tasks.train"]           # a function-level import
    assert "srbm.errors" in graph["srbm.rl.ablation"]               # a module-level one
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycles():
    """A submodule's import of its own package (a registry in ``__init__`` that the package's
    modules register into) is no cycle: Python has begun importing the package before the
    submodule runs. Every other loop is."""
    graph = import_graph()
    without_parents = {m: {t for t in targets if not m.startswith(t + ".")} for m, targets in graph.items()}
    assert cycles(without_parents) == []


def inside(module: str, rooms: tuple[str, ...]) -> bool:
    return any(module == r or module.startswith(r + ".") for r in rooms)


def test_work_rooms_import_nothing_from_the_edge():
    upward = {m: sorted(t for t in targets if inside(t, EDGE))
              for m, targets in import_graph().items() if inside(m, WORK_ROOMS)}
    assert {m: t for m, t in upward.items() if t} == {}


def test_the_nlp_layer_imports_nothing_from_the_config_module():
    """srbm.config registers srbm.to's schemas (constraint terms, maneuvers, the solver's), so the
    arrow runs one way: srbm.to reads plain data and imports nothing from srbm.config."""
    back = {m: sorted(t for t in targets if t == "srbm.config")
            for m, targets in import_graph().items() if inside(m, ("srbm.to",))}
    assert {m: t for m, t in back.items() if t} == {}


# ---------------------------------------------------------------------- robot part names
ROBOT_PART_NAMES = re.compile(r"cassie|left-foot|hip-roll", re.IGNORECASE)
ROBOT_DESCRIPTION_LOADER = "srbm.robot_model"   # where the default robot's name may live


def described_part_names() -> tuple[set[str], set[str]]:
    """``(robot names, part names)`` of every description in conf/robot/*.yaml: the robot's
    name and the file's stem, and every body, joint and site its model block names."""
    import yaml

    robots, parts = set(), set()
    for path in sorted((REPO / "conf" / "robot").glob("*.yaml")):
        model = (yaml.safe_load(path.read_text()) or {}).get("model")
        if not model:
            continue
        robots |= {path.stem.lower(), str(model.get("name", path.stem)).lower()}
        for key in ("base_body", "motors", "passive_joints", "held_joints", "spring_joints", "foot_bodies",
                    "fall_bodies", "foot_sites"):
            value = model.get(key) or []
            parts |= {value} if isinstance(value, str) else set(value)
        for members in (model.get("joint_groups") or {}).values():
            parts |= set(members)
        for name, site in (model.get("sites") or {}).items():
            parts |= {name, site["body"]}
    return robots, parts


def names_a_robot_part(token: str, robots: set[str], parts: set[str]) -> bool:
    """A code token that quotes a described part (``"left_knee_joint"``), or holds a robot's
    name as a word (``cassie_env``, ``"h1"``), or matches the original pattern. (A bare name
    such as a variable ``pelvis`` is code's own word, not a part, and so is a bare name too short
    to tell from a symbol: ``h1``, a height, is an identifier; ``"h1"`` is the robot.)"""
    if ROBOT_PART_NAMES.search(token):
        return True
    quoted = token[:1] in "'\""
    text = token.strip("'\"").lower() if quoted else token.lower()
    if quoted and text in parts:
        return True
    words = set(re.split(r"[^a-z0-9]+", text))
    return bool(words & (robots if quoted else {r for r in robots if len(r) > 3}))


def code_without_docs(source: str) -> list[tuple[int, str]]:
    """``(line, text)`` of every token of ``source`` that is code: comments and docstrings (a
    module's, class's or function's first statement, a string) dropped, strings in code kept."""
    docstrings = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) \
                    and isinstance(first.value.value, str):
                docstrings.add((first.lineno, first.col_offset))
    out = []
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT or (tok.type == tokenize.STRING and tok.start in docstrings):
            continue
        out.append((tok.start[0], tok.string))
    return out


def robot_part_names_in_code() -> dict[str, list[str]]:
    robots, parts = described_part_names()
    found = {}
    for name, path in modules().items():
        if name == ROBOT_DESCRIPTION_LOADER:
            continue
        hits = [f"{line}: {text}" for line, text in code_without_docs(path.read_text())
                if names_a_robot_part(text, robots, parts)]
        if hits:
            found[name] = hits
    return found


def test_the_part_name_reader_skips_docs_and_sees_code():
    source = ('"""Cassie\'s docstring."""\n# a comment naming left-foot\n'
              'def f():\n    """hip-roll in a docstring"""\n    return "left-foot"  # cassie\n'
              'NAME = "cassie-pelvis"\n')
    hits = [(line, text) for line, text in code_without_docs(source) if ROBOT_PART_NAMES.search(text)]
    assert hits == [(5, '"left-foot"'), (6, '"cassie-pelvis"')]


def test_part_names_come_from_every_description():
    """The pattern is built from conf/robot/*.yaml: the H1's parts and name are caught as
    Cassie's are, and a generic word is not."""
    robots, parts = described_part_names()
    assert {"cassie", "h1"} <= robots and {"left_knee_joint", "left-foot-pt", "torso_link"} <= parts
    caught = [t for t in ('"left_knee_joint"', "cassie_env", '"H1"', "'torso_link'", '"h1_env"', "pelvis_height",
                          "pelvis", "h1", '"left"', "knee")
              if names_a_robot_part(t, robots, parts)]
    assert caught == ['"left_knee_joint"', "cassie_env", '"H1"', "'torso_link'", '"h1_env"']


def test_no_module_names_a_robot_part():
    """The robot description (conf/robot/<name>.yaml's model block, srbm.robot_model) is the one
    place that names a robot's parts; code reads them from it (issue 27)."""
    assert robot_part_names_in_code() == {}
