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


def test_python_dash_m():
    out = subprocess.run([sys.executable, "-m", "burnbake", "--version"], capture_output=True,
                         text=True)
    assert out.returncode == 0 and out.stdout.strip() == f"burnbake, version {burnbake.__version__}"


def test_typed_and_licensed():
    assert (importlib.resources.files("burnbake") / "py.typed").is_file()
    meta = importlib.metadata.metadata("burnbake")
    assert meta["License-Expression"] == "MIT"
    assert any(str(f).endswith("LICENSE") for f in importlib.metadata.files("burnbake") or ())
    assert "Typing :: Typed" in meta.get_all("Classifier")
