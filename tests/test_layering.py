"""DESIGN section 5: dependencies point downward only."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

FORBIDDEN = {
    "sqkf": {"tasks", "analysis", "models", "mujoco", "dm_control", "dm_env", "matplotlib"},
    "tasks": {"analysis"},
    "models": {"sqkf", "tasks", "analysis"},
}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_package_imports_point_downward(package):
    offenders = []
    for path in sorted((ROOT / package).rglob("*.py")):
        bad = _imports(path) & FORBIDDEN[package]
        if bad:
            offenders.append(f"{path.relative_to(ROOT)} imports {sorted(bad)}")
    assert not offenders, "\n".join(offenders)


def test_filterpy_only_in_the_reference_estimator():
    users = [p.relative_to(ROOT).as_posix() for p in (ROOT / "sqkf").rglob("*.py") if "filterpy" in _imports(p)]
    assert len(users) <= 1, users
