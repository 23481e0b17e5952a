"""The installed package: imported from site-packages (not a PYTHONPATH
copy of the source tree), with the workspace's version, its metadata, the
typing marker and a stub that lists exactly the native module's functions."""
import ast
import importlib.metadata as md
import inspect
import pathlib
import re
import sys

import gearscope

ROOT = pathlib.Path(__file__).resolve().parents[2]


def workspace_version():
    text = (ROOT / "Cargo.toml").read_text()
    block = text.split("[workspace.package]", 1)[1].split("\n[", 1)[0]
    return re.search(r'^version\s*=\s*"([^"]+)"', block, re.M).group(1)


def test_imported_from_the_installed_package_not_the_source_tree():
    where = pathlib.Path(gearscope.__file__).resolve()
    assert "site-packages" in where.parts, where
    assert ROOT / "crates" not in where.parents, where
    assert pathlib.Path(gearscope._core.__file__).resolve().parent == where.parent


def test_version_is_the_workspace_version():
    assert gearscope.__version__ == workspace_version()
    assert md.version("gearscope") == gearscope.__version__


def test_metadata():
    meta = md.metadata("gearscope")
    assert meta["Name"] == "gearscope"
    assert "mrDMD" in meta["Summary"] or "multi-resolution" in meta["Summary"]
    licence = meta.get("License-Expression") or meta.get("License")
    assert licence == "MIT OR Apache-2.0", licence
    classifiers = meta.get_all("Classifier")
    assert "Programming Language :: Rust" in classifiers
    assert "Typing :: Typed" in classifiers
    assert "pip install" in meta.get_payload()  # the package README is the long description
    assert any(r.startswith("numpy") for r in md.requires("gearscope"))


def test_typing_marker_and_stub_are_installed():
    pkg = pathlib.Path(gearscope.__file__).parent
    assert (pkg / "py.typed").is_file()
    assert (pkg / "_core.pyi").is_file()


def test_stub_lists_exactly_the_native_functions_with_their_parameters():
    pkg = pathlib.Path(gearscope.__file__).parent
    tree = ast.parse((pkg / "_core.pyi").read_text())
    stub = {f.name: f for f in tree.body if isinstance(f, ast.FunctionDef)}
    native = {n: f for n, f in vars(gearscope._core).items()
              if callable(f) and not n.startswith("_")}
    assert set(stub) == set(native), (set(stub) ^ set(native))
    for name, fn in native.items():
        sig = inspect.signature(fn)
        args = stub[name].args
        assert [a.arg for a in args.args] == list(sig.parameters), name
        # the same parameters have defaults
        with_default = [p for p, v in sig.parameters.items() if v.default is not inspect._empty]
        assert len(args.defaults) == len(with_default), name


def test_public_api_needs_no_core():
    for name in ["detect", "DetectionResult", "Event", "LevelSummary", "TimeDelayMrDMD",
                 "TimeDelayFit", "gearsim", "sigproc", "detection"]:
        assert name in gearscope.__all__
        assert hasattr(gearscope, name)
    assert "_core" not in gearscope.__all__
    assert sys.modules["gearscope.pipeline"].detect is gearscope.detect
