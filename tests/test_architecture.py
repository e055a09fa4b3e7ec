"""The layers of docs/architecture.md hold: import-linter's contracts in pyproject.toml, and no cycles."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_import_contracts_are_kept():
    exe = Path(sys.executable).with_name("lint-imports")
    done = subprocess.run([str(exe), "--no-cache"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
    assert "BROKEN" not in done.stdout and done.stdout.count("KEPT") >= 5


def test_every_package_is_in_a_layer():
    # a new top-level module or package must be placed in the layers contract, or nothing checks it
    import tomllib

    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    layers = config["tool"]["importlinter"]["contracts"][0]["layers"]
    named = {m.strip().removeprefix("tsm_kg.") for layer in layers for m in layer.replace(":", "|").split("|")}
    here = {p.stem for p in (ROOT / "tsm_kg").glob("*.py") if p.stem != "__init__"}
    here |= {p.name for p in (ROOT / "tsm_kg").iterdir() if (p / "__init__.py").is_file()}
    assert here - named == set()


def test_tests_mirror_the_package():
    # every test folder names a subpackage of tsm_kg (tests/<pkg>/ for tsm_kg/<pkg>/)
    packages = {p.name for p in (ROOT / "tsm_kg").iterdir() if (p / "__init__.py").is_file()}
    folders = {p.name for p in (ROOT / "tests").iterdir() if p.is_dir() and p.name not in ("data", "__pycache__", "fuzz")}
    assert folders <= packages, folders - packages
