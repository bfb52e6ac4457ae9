"""The house's dependency direction (README "Layout"): what each package may import.

- ``tiqf`` is pure numpy/scipy: it loads neither mujoco nor trimesh nor the other packages;
- ``envs`` never imports ``agents`` or ``tiqf``;
- the agent side (``agents`` without ``agents.harness``) never imports ``envs`` or ``mujoco``,
  not even inside a function: a robot runs it without the simulator;
- the harness (``agents.harness``) may import all three;
- no import cycles between the project's modules, counting imports inside functions too.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("envs", "tiqf", "agents")


def _loaded_after(statement: str) -> set[str]:
    """Top-level names of the modules loaded by a fresh interpreter after ``statement``."""
    code = f"import sys, json; {statement}; print(json.dumps(sorted(sys.modules)))"
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout
    return set(json.loads(out))


@pytest.mark.parametrize(
    "statement, forbidden",
    [
        ("import tiqf", {"mujoco", "trimesh", "envs", "agents", "dm_control", "gymnasium"}),
        ("import envs", {"agents", "tiqf"}),
        ("import agents", {"mujoco", "envs", "dm_control", "agents.harness"}),
        ("import agents.config", {"mujoco", "envs", "dm_control"}),
    ],
)
@pytest.mark.slow
def test_import_loads_only_what_its_side_may(statement, forbidden):
    assert forbidden.isdisjoint(_loaded_after(statement)), statement


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def _imports(path: Path, name: str, known: set[str]) -> set[str]:
    """Project modules ``path`` imports anywhere (module level or inside functions)."""
    out = set()
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1])
                base = f"{base}.{node.module}" if node.module else base
            targets = [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        for t in targets:
            while t and t not in known:
                t = t.rpartition(".")[0]
            if t and t != name:
                out.add(t)
    return out


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    return {name: _imports(path, name, set(mods)) for name, path in mods.items()}


def _foreign(path: Path) -> set[str]:
    """Top-level names of everything ``path`` imports anywhere."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names.add(node.module.split(".")[0])
    return names


def test_agent_side_never_imports_the_simulator_even_lazily():
    for name, path in _modules().items():
        if name.startswith("agents") and not name.startswith("agents.harness"):
            assert {"envs", "mujoco", "dm_control"}.isdisjoint(_foreign(path)), name
        if name.startswith("tiqf"):
            assert {"envs", "agents", "mujoco", "trimesh"}.isdisjoint(_foreign(path)), name
        if name.startswith("envs"):
            assert {"agents", "tiqf"}.isdisjoint(_foreign(path)), name


def test_no_import_cycles():
    graph = _graph()
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            if nxt.startswith(node + "."):  # a package importing its own submodules: not a cycle
                continue
            if state.get(nxt) == 1:
                cycle = path[path.index(nxt) :] + [nxt] if nxt in path else [node, nxt]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt, [*path, nxt])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])


def test_every_file_under_400_lines_and_every_function_under_80():
    """The house rule: one concept per module, small functions (scripts and tests included)."""
    too_long = []
    for folder in (*PACKAGES, "scripts", "tests", "docs"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            text = path.read_text()
            if len(text.splitlines()) >= 400:
                too_long.append(f"{path.relative_to(ROOT)}: {len(text.splitlines())} lines")
            for node in ast.walk(ast.parse(text)):
                if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                    n = node.end_lineno - node.lineno + 1
                    if n > 80:
                        too_long.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name}: {n}")
    assert not too_long, too_long
