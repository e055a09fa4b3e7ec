"""Packaging: the data folders ship inside the wheel and are found by tsm_kg.resources."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tsm_kg import resources

ROOT = Path(__file__).resolve().parents[1]


def test_data_folders_found_from_checkout():
    for kind in resources.KINDS:
        assert resources.data_dir(kind).is_dir()
    with pytest.raises(ValueError, match="unknown data kind"):
        resources.data_dir("weights")


@pytest.mark.slow
def test_wheel_contains_data_folders(tmp_path):
    pytest.importorskip("hatchling")
    proc = subprocess.run(
        [sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", str(tmp_path), str(ROOT)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    (wheel,) = tmp_path.glob("tsm_kg-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for kind in resources.KINDS:
        shipped = {n for n in names if n.startswith(f"tsm_kg/_data/{kind}/")}
        expected = {
            f"tsm_kg/_data/{kind}/{p.relative_to(ROOT / kind).as_posix()}"
            for p in (ROOT / kind).rglob("*")
            if p.is_file() and "__pycache__" not in p.parts
        }
        assert expected, f"{kind}/ is empty in the checkout"
        assert expected <= shipped, sorted(expected - shipped)
    assert "tsm_kg/model/__init__.py" in names
