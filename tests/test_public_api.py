"""The packages' public names: each package and subpackage exports its entry points lazily
(lazy_loader), every exported name resolves, none hides a submodule, and importing a package
loads none of the heavy libraries until a name is used."""

from __future__ import annotations

import importlib
import subprocess
import sys
import types
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = sorted(".".join(p.parent.relative_to(ROOT).parts) for top in ("cell", "weldmap")
                  for p in (ROOT / top).glob("**/__init__.py") if "weights" not in p.parts)


@pytest.mark.parametrize("package", PACKAGES)
def test_every_exported_name_resolves_and_hides_no_submodule(package):
    module = importlib.import_module(package)
    exported = getattr(module, "__all__", [])
    assert exported, f"{package} exports nothing: its __init__ should name its entry points"
    submodules = {p.stem for p in (ROOT / package.replace(".", "/")).glob("*.py")} | {
        p.parent.name for p in (ROOT / package.replace(".", "/")).glob("*/__init__.py")}
    assert not set(exported) & submodules, f"{package} exports names of its own submodules"
    for name in exported:
        value = getattr(module, name)
        assert not isinstance(value, types.ModuleType), f"{package}.{name} is a module"
        assert name in dir(module)


def test_an_unknown_name_is_an_attribute_error():
    import weldmap
    with pytest.raises(AttributeError, match="reconstrct"):
        weldmap.reconstrct


def test_the_stages_are_the_packages_names():
    import cell
    import weldmap
    from weldmap.localization import localize
    from weldmap.reconstruction import reconstruct
    from weldmap.segmentation import segment
    assert (weldmap.reconstruct, weldmap.segment, weldmap.localize) == (reconstruct, segment, localize)
    assert callable(weldmap.plan_scan) and callable(cell.run_episode)


def test_importing_the_packages_loads_no_heavy_library():
    code = ("import sys, cell, weldmap, weldmap.io, cell.sweep, weldmap.seg; "
            "print(' '.join(m for m in ('torch', 'pycolmap', 'mujoco', 'ray', 'open3d', 'rerun') if m in sys.modules))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert loaded.stdout.strip() == "", f"imported on `import cell, weldmap`: {loaded.stdout}"
