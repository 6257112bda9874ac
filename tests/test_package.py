"""The package as installed: the public API, `python -m burnbake`, the typing marker, metadata."""

import importlib.metadata
import importlib.resources
import subprocess
import sys

import burnbake


def test_public_api_is_listed_and_resolves():
    assert set(burnbake.__all__) <= set(dir(burnbake))  # lazy names included
    for name in burnbake.__all__:
        assert getattr(burnbake, name) is not None, name
    assert callable(burnbake.bake) and issubclass(burnbake.InputError, burnbake.BurnbakeError)


def test_import_stays_cheap():
    """`import burnbake` loads neither numba nor USD (the CLI's --help stays fast)."""
    code = "import sys, burnbake; print(sorted({'numba', 'pxr'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_python_dash_m(tmp_path):
    # cwd away from the checkout: `-m` puts the working directory first on sys.path, and the
    # source tree's burnbake/ has no cli/ inside it (setuptools maps cli/ there at install)
    out = subprocess.run([sys.executable, "-m", "burnbake", "--version"], capture_output=True,
                         text=True, cwd=tmp_path)
    assert out.returncode == 0 and out.stdout.strip() == f"burnbake, version {burnbake.__version__}"


def test_typed_and_licensed():
    assert (importlib.resources.files("burnbake") / "py.typed").is_file()
    meta = importlib.metadata.metadata("burnbake")
    assert meta["License-Expression"] == "MIT"
    assert any(str(f).endswith("LICENSE") for f in importlib.metadata.files("burnbake") or ())
    assert "Typing :: Typed" in meta.get_all("Classifier")


def test_the_suite_reads_only_meshes_the_repository_ships():
    # a fresh clone runs every test: each real mesh a test reads is in tests/data with its
    # licence, and no test reaches for ../shared (whose bunny and chair may not be
    # redistributed) or names either of them as a file to read
    import re
    from pathlib import Path

    import test_bake
    import test_mesh

    tests = Path(__file__).resolve().parent
    licences = (tests / "data" / "LICENSES.md").read_text()
    named = set(test_mesh.SHARED) | set(test_bake.SHARED) - {"chair"}  # chair: made by conftest
    outside = "/".join(("shared", "models"))
    for source in sorted(tests.glob("*.py")):
        text = source.read_text()
        assert outside not in text and "_".join(("chair", "model")) not in text, source.name
        named |= set(re.findall(r'(?:models_dir|MODELS|shipped)\s*/\s*"([^"]+)"', text))
        named |= set(re.findall(r'loaded\("([^"]+)"\)', text))
    assert {"rabbit.obj", "torus.STL", "Duck.glb", "CesiumMilkTruck.glb"} <= named
    assert "bunny.ply" not in named
    for name in named:
        assert (tests / "data" / name).is_file() and f"| {name} |" in licences, name
