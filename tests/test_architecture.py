"""The layout is the architecture: layers import downward only, and importing changes nothing.

- ``lint-imports`` checks the layer contract in ``pyproject.toml`` (commands > live > studies >
  media > missions > control > hardware > physics > base); a cycle or an upward import fails here.
- No module imports one of ours inside a function (the old way of dodging a cycle).
- Importing any module sets no environment variable and no matplotlib backend.
- A module over 500 lines says at its top why it is that long.
"""

from __future__ import annotations

import ast
import json
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "rhex_mj"
MODULES = sorted(PACKAGE.rglob("*.py"))
MAX_LINES = 500


def test_layer_contract_holds():
    lint = shutil.which("lint-imports") or str(Path(sys.executable).parent / "lint-imports")
    proc = subprocess.run([lint, "--config", str(ROOT / "pyproject.toml")], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert "1 kept, 0 broken" in proc.stdout


def function_level_imports(path: Path) -> list[str]:
    found = []
    tree = ast.parse(path.read_text(), filename=str(path))
    for fn in ast.walk(tree):
        if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        for node in ast.walk(fn):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("rhex_mj"):
                found.append(f"{path.relative_to(ROOT)}:{node.lineno} from {node.module}")
            elif isinstance(node, ast.Import):
                found += [f"{path.relative_to(ROOT)}:{node.lineno} import {a.name}"
                          for a in node.names if a.name.startswith("rhex_mj")]
    return found


def test_no_module_imports_ours_inside_a_function():
    found = [hit for path in MODULES for hit in function_level_imports(path)]
    assert not found, "imports inside functions:\n" + "\n".join(found)


def test_importing_a_module_changes_no_environment_and_no_backend():
    names = [".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
             for p in MODULES if p.name != "__main__.py"]
    probe = f"""
import json, os, sys, importlib
before = dict(os.environ)
import matplotlib
backend = matplotlib.get_backend.__module__ and matplotlib.rcParams._get_backend_or_none()
changed = {{}}
for name in {names!r}:
    importlib.import_module(name)
    now = dict(os.environ)
    diff = sorted(k for k in set(now) | set(before) if now.get(k) != before.get(k))
    b = matplotlib.rcParams._get_backend_or_none()
    if diff or b != backend:
        changed[name] = {{"env": diff, "backend": b}}
        before, backend = now, b
print(json.dumps(changed))
"""
    env = {k: v for k, v in __import__("os").environ.items() if k not in ("MUJOCO_GL", "MPLBACKEND", "PYOPENGL_PLATFORM")}
    proc = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    changed = json.loads(proc.stdout.strip().splitlines()[-1])
    assert not changed, f"importing these changed the environment or matplotlib's backend: {changed}"


def test_long_modules_say_why():
    long = []
    for path in MODULES:
        text = path.read_text()
        if text.count("\n") > MAX_LINES:
            doc = ast.get_docstring(ast.parse(text)) or ""
            if "long because" not in doc.lower():
                long.append(f"{path.relative_to(ROOT)} ({text.count(chr(10))} lines)")
    assert not long, ("over 500 lines with no 'long because ...' in the module docstring: "
                      + ", ".join(long))
