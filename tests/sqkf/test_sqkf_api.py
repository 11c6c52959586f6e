"""The package's public names and its import boundaries."""

from __future__ import annotations

import ast
from pathlib import Path

import sqkf


def test_all_names_resolve() -> None:
    assert len(sqkf.__all__) == len(set(sqkf.__all__))
    for name in sqkf.__all__:
        assert getattr(sqkf, name) is not None, name


def test_imports_stay_inside_numpy_scipy() -> None:
    # numba compiles the per-step paths; its llvmlite is for the kernel modules only.
    allowed = {"numpy", "scipy", "numba", "sqkf", "__future__"}
    stdlib = {"abc", "bisect", "collections", "contextlib", "ctypes", "dataclasses", "itertools", "json", "math",
              "operator", "os", "pathlib", "stat", "tempfile", "typing", "zipfile"}
    for path in Path(sqkf.__file__).parent.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import | ast.ImportFrom):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                for n in names:
                    top = n.split(".")[0]
                    if top == "llvmlite":
                        assert path.name.endswith("_kernels.py"), path
                        continue
                    if top == "filterpy":
                        assert path.name == "kalman_reference.py", path  # lazily, in the reference only
                        continue
                    assert top in allowed | stdlib, f"{path.name} imports {n}"
