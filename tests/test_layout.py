"""The package's shape (docs/architecture.md): no import cycle among module-level imports,
no oversized module, no module-level mutable containers, and the library never imports the CLI."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "astral"
MAX_LINES = 550        # "a module past ~500 lines wants splitting" (design guide), with a margin


def _modname(path):
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path):
    """astral modules a module imports, at module level or deferred inside functions (a deferred
    import that closes a cycle is a cycle all the same: it only hides it from the interpreter)."""
    tree = ast.parse(path.read_text())
    me = _modname(path)
    pkg = me if path.name == "__init__.py" else me.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("astral")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")
                base = base[:len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.startswith("astral"):
                out.add(mod)
                out |= {f"{mod}.{a.name}" for a in node.names}
    return out


def test_no_import_cycle():
    mods = {_modname(p): p for p in PKG.rglob("*.py")}
    graph = {m: {d for d in _imports(p) if d in mods and d != m} for m, p in mods.items()}
    # a package's __init__ importing its own submodules is the normal re-export, not a cycle
    for m in graph:
        graph[m] = {d for d in graph[m] if not (d.startswith(m + ".") and mods[m].name == "__init__.py")}
    state, stack = {}, []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for d in sorted(graph[m]):
            if state.get(d) == "open":
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(d):] + [d]))
            if d not in state:
                visit(d)
        stack.pop()
        state[m] = "done"
    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_module_sizes():
    big = {str(p.relative_to(ROOT)): n for p in PKG.rglob("*.py")
           if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not big, f"modules over {MAX_LINES} lines: {big}"


def test_no_module_level_mutable_state_and_no_cli_import_from_the_library():
    for p in PKG.rglob("*.py"):
        tree = ast.parse(p.read_text())
        for node in tree.body:
            if isinstance(node, (ast.Assign, ast.AnnAssign)) and isinstance(node.value, (ast.Dict, ast.List, ast.Set)):
                names = [t.id for t in (node.targets if isinstance(node, ast.Assign) else [node.target])
                         if isinstance(t, ast.Name) and t.id != "__all__"]
                # constant tables are spelled in capitals and never mutated; anything else is state
                assert all(n.isupper() or n.lstrip("_").isupper() for n in names), (p, names)
        if "cli" not in p.relative_to(PKG).parts:
            for node in ast.walk(tree):
                if isinstance(node, ast.ImportFrom) and node.module and "cli" in node.module.split("."):
                    raise AssertionError(f"{p} imports the CLI")


def test_a_scan_worker_imports_no_table_library():
    """What a scan worker imports to solve (the optimizer, the scan engine, the propagators) leaves
    pandas out: it never builds a table, and pandas was 0.34 s of each worker's start-up
    (python -X importtime), paid by every pool or LocalCluster worker before its first chunk."""
    import subprocess
    import sys
    code = ("import sys, astral.optimize, astral.scan, astral.propagate, astral.scan.executors; "
            "print(sorted(m for m in ('pandas', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"
