"""The import direction of ARCHITECTURE.md, as a test: nothing imports a layer above its own.

Every import counts, function-local ones included, so an upward dependency cannot hide inside a
function. The layers, bottom up:

    jaus_codec                    stands alone (imports nothing of ipd)
    ipd.core                      pure domain: profile, frames, filters, perception, control laws
    ipd.hardware, ipd.trees       on the core; neither imports the other
    ipd.service                   the controller, the one closed loop, the UDP node, the trace
    ipd.observe, ipd.ocu, ipd.lab on the service; none imports another
    ipd.cli                       on everything; nothing imports it
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: package -> the folder it lives in (pyproject's package-dir)
FOLDERS = {
    "jaus_codec": ROOT / "jaus_codec",
    "ipd.core": ROOT / "src/ipd/core",
    "ipd.hardware": ROOT / "hardware",
    "ipd.trees": ROOT / "trees",
    "ipd.service": ROOT / "src/ipd/service",
    "ipd.observe": ROOT / "src/ipd/observe",
    "ipd.ocu": ROOT / "src/ipd/ocu",
    "ipd.lab": ROOT / "src/ipd/lab",
    "ipd.cli": ROOT / "src/ipd/cli",
}

#: package -> the packages it may import (its own is always allowed)
ALLOWED: dict[str, set[str]] = {
    "jaus_codec": set(),
    "ipd.core": set(),
    "ipd.hardware": {"ipd.core"},
    "ipd.trees": {"ipd.core"},
    "ipd.service": {"jaus_codec", "ipd.core", "ipd.hardware", "ipd.trees"},
    "ipd.observe": {"jaus_codec", "ipd.core", "ipd.hardware", "ipd.trees", "ipd.service"},
    "ipd.ocu": {"jaus_codec", "ipd.core", "ipd.service"},
    "ipd.lab": {"jaus_codec", "ipd.core", "ipd.hardware", "ipd.trees", "ipd.service"},
    "ipd.cli": set(FOLDERS) - {"ipd.cli"},
}


def layer_of(module: str) -> str | None:
    """The layer a dotted module name belongs to (``ipd`` itself, the bare package, has none)."""
    for package in sorted(FOLDERS, key=len, reverse=True):
        if module == package or module.startswith(package + "."):
            return package
    return None


def imported_modules(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(), filename=str(path))
    found: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.extend((node.lineno, alias.name) for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.append((node.lineno, node.module))
            if node.module == "ipd":  # from ipd import core
                found.extend((node.lineno, f"ipd.{alias.name}") for alias in node.names)
    return found


def upward_imports(package: str) -> list[str]:
    bad = []
    for path in sorted(FOLDERS[package].rglob("*.py")):
        for line, module in imported_modules(path):
            target = layer_of(module)
            if target is None or target == package:
                continue
            if target not in ALLOWED[package]:
                bad.append(f"{path.relative_to(ROOT)}:{line} imports {module} ({package} -> {target})")
    return bad


@pytest.mark.parametrize("package", sorted(FOLDERS))
def test_no_upward_import(package: str) -> None:
    assert upward_imports(package) == []


def test_the_bare_package_imports_no_layer() -> None:
    assert [m for _, m in imported_modules(ROOT / "src/ipd/__init__.py") if m.startswith("ipd")] == []


def test_the_checker_sees_an_upward_import(tmp_path: Path) -> None:
    """The rule catches a function-local import of a higher layer (so the test above can fail)."""
    source = tmp_path / "x.py"
    source.write_text("def f():\n    from ipd.cli.sim import parse_slip\n")
    ((line, module),) = imported_modules(source)
    assert (line, layer_of(module)) == (2, "ipd.cli")
    assert "ipd.cli" not in ALLOWED["ipd.lab"]


def test_every_package_folder_is_mapped() -> None:
    """A new subpackage of src/ipd must be given a layer here."""
    subpackages = {p.name for p in (ROOT / "src/ipd").iterdir() if (p / "__init__.py").exists()}
    assert {f"ipd.{name}" for name in subpackages} <= set(FOLDERS)
