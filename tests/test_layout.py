"""The house (issue 17): the package reads as the pipeline, floors import only downward, no room
is over 600 lines and no function over 120, and a checkout runs as it is."""

from __future__ import annotations

import ast
import pathlib
import subprocess
import sys
import zipfile

import pytest

REPO = pathlib.Path(__file__).resolve().parent.parent
PACKAGE = REPO / "burnbake"
# the floors, lowest first: a module imports only from its own floor or those below it
FLOORS = ("base", "physics", "inputs", "model", "backends", "outputs", "preview", "run", "tools")
MAX_FILE_LINES = 600
MAX_FUNCTION_LINES = 120
# a kernel longer than that must be one chain of the model's formulas and say so
CHAIN_NOTE = "one chain of the model's formulas"


def _modules():
    """(dotted name, path) of every module of the package as the source tree has it."""
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(REPO).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        yield ".".join(parts), path


def _imports(name: str, path: pathlib.Path):
    """(line, imported module, at module level?) for every burnbake import of a module."""
    tree = ast.parse(path.read_text())
    top = set(map(id, tree.body))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path}:{node.lineno}: relative import"
            targets = [node.module or ""]
            if node.module == "burnbake" or node.module and node.module.count(".") == 1:
                # `from burnbake.base import errors`: a module of that package
                targets = [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        else:
            continue
        for t in targets:
            if t.startswith("burnbake"):
                yield node.lineno, t, id(node) in top


def _floor(module: str) -> int | None:
    parts = module.split(".")
    if len(parts) < 2 or parts[1] not in FLOORS:
        return None  # the package itself (its lazy public names), cli/, presets/
    return FLOORS.index(parts[1])


def test_the_top_reads_as_the_pipeline():
    entries = sorted(p.name for p in PACKAGE.iterdir() if p.name != "__pycache__")
    assert len(entries) <= 12, entries
    assert set(FLOORS) <= set(entries)
    for folder in ("cli", "presets", "examples", "tests"):
        assert (REPO / folder).is_dir()


def test_imports_run_down_the_floors():
    upward = []
    for name, path in _modules():
        here = _floor(name)
        for line, target, _ in _imports(name, path):
            there = _floor(target)
            if here is not None and there is not None and there > here:
                upward.append(f"{path.relative_to(REPO)}:{line}: {name} -> {target}")
            if here is not None and there is None and target != "burnbake":
                upward.append(f"{path.relative_to(REPO)}:{line}: {name} -> {target} (the top)")
    assert not upward, "\n".join(upward)


def test_no_import_circle():
    graph = {name: {t for _, t, top in _imports(name, path) if top} for name, path in _modules()}
    modules = set(graph)

    def resolve(t):  # `from burnbake.x import name`: the module x when name is not one
        while t and t not in modules:
            t = t.rpartition(".")[0]
        return t

    edges = {m: {resolve(t) for t in ts} - {m, "", "burnbake"} for m, ts in graph.items()}
    state, stack, circles = {}, [], []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for n in sorted(edges.get(m, ())):
            if state.get(n) == 1:
                circles.append(" -> ".join(stack[stack.index(n):] + [n]))
            elif n not in state:
                visit(n)
        stack.pop()
        state[m] = 2

    for m in sorted(edges):
        if m not in state:
            visit(m)
    assert not circles, "\n".join(circles)


def test_rooms_are_small():
    big = [f"{p.relative_to(REPO)}: {n} lines"
           for _, p in _modules() if (n := len(p.read_text().splitlines())) > MAX_FILE_LINES]
    assert not big, "\n".join(big)


def test_functions_are_short():
    long = []
    for _, path in _modules():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                doc = ast.get_docstring(node) or ""
                if n > MAX_FUNCTION_LINES and CHAIN_NOTE not in " ".join(doc.lower().split()):
                    long.append(f"{path.relative_to(REPO)}:{node.lineno}: {node.name} {n} lines")
    assert not long, "\n".join(long)


def test_python_dash_m_from_the_checkout():
    """From the repository's root the source tree's burnbake/ comes first on sys.path."""
    code = "import burnbake, sys; print(burnbake.__file__)"
    where = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True,
                           text=True, check=True).stdout.strip()
    assert pathlib.Path(where).resolve() == (PACKAGE / "__init__.py").resolve()
    run = subprocess.run([sys.executable, "-m", "burnbake", "--version"], cwd=REPO,
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith("burnbake, version ")
    # the presets and the CLI's modules are found beside the package
    code = ("import burnbake.presets, burnbake.cli.main; from burnbake import load_preset; "
            "print(load_preset('wood').name)")
    run = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.strip() == "wood", run.stderr


def test_pytest_collects_from_the_checkout():
    run = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q",
                          "-p", "no:cacheprovider", "tests/test_layout.py"],
                         cwd=REPO, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "test_the_top_reads_as_the_pipeline" in run.stdout


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    run = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                          str(out), str(REPO)], capture_output=True, text=True)
    if run.returncode != 0:
        pytest.fail(f"pip wheel failed: {run.stderr[-2000:]}")
    (found,) = out.glob("burnbake-*.whl")
    return found


def test_the_wheel_holds_every_module_and_runs(wheel, tmp_path):
    names = set(zipfile.ZipFile(wheel).namelist())
    # every file of the package (modules, and data such as shaders and py.typed)
    expected = {str(p.relative_to(REPO)) for p in PACKAGE.rglob("*")
                if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"
                and not p.name.endswith((".nbi", ".nbc"))}
    expected |= {f"burnbake/cli/{p.name}" for p in (REPO / "cli").glob("*.py")}
    expected |= {f"burnbake/presets/{p.name}" for p in (REPO / "presets").glob("*.yaml")}
    assert expected <= names, sorted(expected - names)
    # pure Python: the wheel imports from the zip itself, away from the checkout
    code = (f"import sys; sys.path.insert(0, {str(wheel)!r}); import burnbake; "
            "assert burnbake.__file__.startswith(sys.path[0]), burnbake.__file__; "
            "from burnbake.cli.main import main; main(['--version'])")
    run = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True)
    assert run.returncode == 0 and run.stdout.startswith("burnbake, version "), run.stderr


def test_an_editable_install_runs(tmp_path):
    """`pip install -e .` (into a folder of its own): the package and its cli/ and presets/
    are found from anywhere through setuptools' editable finder."""
    target = tmp_path / "site"
    run = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q",
                          "--target", str(target), "-e", str(REPO)],
                         capture_output=True, text=True)
    if run.returncode != 0:
        pytest.fail(f"pip install -e failed: {run.stderr[-2000:]}")
    # the editable finder first: where a copy is installed too (CI installs the wheel), the
    # path finder would otherwise find that copy before setuptools' finder is asked
    code = (f"import site, sys; sys.path[:] = [p for p in sys.path if 'burnbake' not in p]; "
            f"site.addsitedir({str(target)!r}); "
            "sys.meta_path.sort(key=lambda f: 'editable' not in repr(f).lower()); "
            "import burnbake, burnbake.cli.main as m; from burnbake import load_preset; "
            "print(burnbake.__file__); print(load_preset('paper').name); m.main(['--version'])")
    run = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True)
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert pathlib.Path(lines[0]).resolve() == (PACKAGE / "__init__.py").resolve()
    assert lines[1] == "paper" and lines[2].startswith("burnbake, version ")
