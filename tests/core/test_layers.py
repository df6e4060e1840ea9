"""The layering contract (pyproject.toml, [tool.importlinter]), checked by import-linter.

Three contracts over every import grimp sees, at module level and inside functions: stillwave's
layers (no import runs back up), no cycles between stillwave's modules or packages, and no import
of stillwave_train, tests or bench from the program. `lint-imports --no-cache` in the repository
root runs the same check.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
LINT = "import sys; from importlinter.cli import lint_imports_command; sys.exit(lint_imports_command())"


def lint_imports(root: Path = REPO) -> tuple[int, str]:
    """Run import-linter (the dev extra) on ``root``, a folder holding pyproject.toml and src/
    -> (exit code, report)."""
    path = [str(root / "src")] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else [])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(path), "COLUMNS": "200", "NO_COLOR": "1", "TERM": "dumb"}
    r = subprocess.run([sys.executable, "-c", LINT, "--no-cache", "--no-logo"], cwd=root, env=env,
                       capture_output=True, text=True, timeout=120)
    return r.returncode, r.stdout + r.stderr


def broken(report: str) -> str:
    """The report's "Broken contracts" part (what to fix), or all of it when there is none."""
    _, sep, tail = report.partition("Broken contracts")
    return (sep + tail).strip() if sep else report.strip()


def module_cycles(package: str = "stillwave") -> list[str]:
    """Each set of modules that import each other round in a circle (a strongly connected
    component of more than one module of grimp's graph), with the imports that close it."""
    import grimp
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    g = grimp.build_graph(package)
    mods = sorted(g.modules)
    at = {m: i for i, m in enumerate(mods)}
    edges = [(at[a], at[b]) for a in mods for b in g.find_modules_directly_imported_by(a)]
    r, c = zip(*edges) if edges else ((), ())
    n, label = connected_components(coo_matrix(([1] * len(r), (r, c)), shape=(len(mods),) * 2), connection="strong")
    out = []
    for k in range(n):
        comp = [m for m, lab in zip(mods, label) if lab == k]
        if len(comp) > 1:
            lines = [f"  {a} -> {b} (l.{d['line_number']}: {d['line_contents']})" for a in comp
                     for b in sorted(g.find_modules_directly_imported_by(a)) if b in comp
                     for d in g.get_import_details(importer=a, imported=b)]
            out.append(" <-> ".join(comp) + ":\n" + "\n".join(lines))
    return out


def test_the_layering_contract_holds():
    code, report = lint_imports()
    if code != 0:
        cycles = module_cycles()
        more = "\n\nmodules that import each other:\n" + "\n".join(cycles) if cycles else ""
        pytest.fail(f"the layering contract is broken (pyproject.toml, [tool.importlinter]):\n{broken(report)}{more}",
                    pytrace=False)
    assert "3 kept, 0 broken" in report, report


@pytest.fixture
def copy(tmp_path) -> Path:
    """A copy of pyproject.toml and src/ (Python files only) to break on purpose."""
    shutil.copy(REPO / "pyproject.toml", tmp_path / "pyproject.toml")
    shutil.copytree(REPO / "src", tmp_path / "src", ignore=lambda d, names: [
        n for n in names if not (n.endswith(".py") or (Path(d) / n).is_dir()) or n in ("__pycache__",)
        or n.endswith(".egg-info")])
    return tmp_path


def _append(path: Path, line: str) -> None:
    path.write_text(path.read_text() + f"\n\ndef _broken():\n    {line}\n")


@pytest.mark.parametrize("module, line, expected", [
    # an import that runs back up, inside a function
    ("stillwave/scene.py", "from .fit import energy", "stillwave.scene is not allowed to import stillwave.fit"),
    # two stages of one layer
    ("stillwave/segment/stage.py", "from ..reflect import stage",
     "stillwave.segment is not allowed to import stillwave.reflect"),
    # a cycle inside a package (its modules are in no layer)
    ("stillwave/render/balls.py", "from . import frames", "No cycles are allowed in stillwave.render"),
    # the training code
    ("stillwave/masks.py", "import stillwave_train", "stillwave.masks -> stillwave_train"),
    # the benchmarks and the tests
    ("stillwave/io.py", "import bench._common", "stillwave.io -> bench"),
    ("stillwave/io.py", "from tests import conftest", "stillwave.io -> tests"),
])
def test_the_contract_catches_a_broken_layer(copy, module, line, expected):
    _append(copy / "src" / module, line)
    code, report = lint_imports(copy)
    assert code != 0 and expected in report, report
