"""The direction of imports between the packages (ARCHITECTURE.md), walked from the source."""

from __future__ import annotations

import ast

import pytest

# Which project packages each package may import. pc_host's lock-step harness (spm sim) is
# the one place allowed to reach dsp_node and hal; it lives in pc_host/lockstep/ when it exists.
ALLOWED = {
    "shared": {"shared"},
    "hal": {"shared", "hal"},
    "dsp_node": {"shared", "hal", "dsp_node"},
    "pc_host": {"shared", "pc_host"},
}
EXCEPTIONS = {"pc_host/lockstep": {"dsp_node", "hal"}}
PROJECT = set(ALLOWED)


def imported_packages(path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "import_module":
            if node.args and isinstance(node.args[0], ast.Constant):
                found.add(str(node.args[0].value).split(".")[0])
    return found & PROJECT


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_packages_import_only_downwards(repo_root, package):
    files = sorted((repo_root / package).rglob("*.py"))
    assert files, f"no modules found in {package}/"
    bad = []
    for path in files:
        rel = path.relative_to(repo_root).as_posix()
        allowed = set(ALLOWED[package])
        for prefix, extra in EXCEPTIONS.items():
            if rel.startswith(prefix + "/"):
                allowed |= extra
        for name in imported_packages(path) - allowed:
            bad.append(f"{rel} imports {name}")
    assert not bad, "imports against the architecture: " + "; ".join(bad)
