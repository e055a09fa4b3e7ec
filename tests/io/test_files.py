"""io/files: regular files only, bounded sizes, bounded JSON and YAML nesting and alias expansion."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest

from tsm_kg.errors import ConfigError, FormatError
from tsm_kg.io import files


def test_reads_a_regular_file_and_drops_a_bom(tmp_path: Path) -> None:
    p = tmp_path / "a.txt"
    p.write_bytes(b"\xef\xbb\xbfh\xc3\xa9llo")
    assert files.read_text(p, "text") == "héllo"
    assert files.read_bytes(p, "text") == b"\xef\xbb\xbfh\xc3\xa9llo"


def test_missing_file_uses_the_callers_words(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"none.yaml: build configuration not found\Z"):
        files.read_text(tmp_path / "none.yaml", "build configuration", error=ConfigError,
                        missing="build configuration not found")
    with pytest.raises(FormatError, match=r"none.json: no such truth file\Z"):
        files.read_json(tmp_path / "none.json", "truth file")


def test_a_fifo_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    result: list[str] = []

    def read() -> None:
        try:
            files.read_json(fifo, "tsm.json")
        except FormatError as exc:
            result.append(str(exc))

    worker = threading.Thread(target=read, daemon=True)
    worker.start()
    worker.join(10)
    assert not worker.is_alive(), "reading a FIFO blocked"
    assert result == [f"{fifo}: cannot read tsm.json: a FIFO, not a regular file"]


@pytest.mark.parametrize(("path", "kind"), [("/dev/zero", "a device"), ("/dev/null", "a device")])
def test_devices_are_refused(path: str, kind: str) -> None:
    with pytest.raises(FormatError, match=rf"{path}: cannot read map YAML: {kind}, not a regular file"):
        files.read_text(path, "map YAML")


def test_a_folder_is_refused(tmp_path: Path) -> None:
    with pytest.raises(FormatError, match="cannot read labels.tsv: a folder, not a regular file"):
        files.read_text(tmp_path, "labels.tsv")


def test_size_limit_reads_no_more_than_the_limit(tmp_path: Path) -> None:
    p = tmp_path / "big.csv"
    p.write_bytes(b"x" * 1025)
    with pytest.raises(FormatError, match=r"big.csv: log is larger than the limit of 1 KiB \(docs/limits.md\)"):
        files.read_bytes(p, "log", limit=1024)
    assert files.read_bytes(p, "log", limit=1025) == b"x" * 1025


def test_proc_files_report_size_zero_but_are_bounded() -> None:
    # /proc/self/maps says st_size 0; the read is still capped by the limit, not by stat
    with pytest.raises(FormatError, match="larger than the limit of 16 bytes"):
        files.read_bytes("/proc/self/maps", "maps", limit=16)


def test_not_utf8(tmp_path: Path) -> None:
    p = tmp_path / "t.yaml"
    p.write_bytes(b"map: \xff\n")
    with pytest.raises(FormatError, match=r"t.yaml: topology is not UTF-8 text \(byte 5\)"):
        files.read_yaml(p, "topology")


# --------------------------------------------------------------------------- JSON


@pytest.mark.parametrize("depth", [101, 5000, 200_000])
def test_json_deeper_than_100_is_one_error(depth: int) -> None:
    with pytest.raises(FormatError, match=r"^x.json: JSON nested deeper than 100 levels$"):
        files.loads_json("[" * depth + "]" * depth, "x.json")


def test_json_at_100_levels_is_read() -> None:
    assert files.loads_json("[" * 100 + "]" * 100, "x.json") == eval("[" * 100 + "]" * 100)
    assert files.loads_json('{"a":' * 99 + "{}" + "}" * 99, "x.json")["a"]["a"]["a"] is not None


@pytest.mark.parametrize("text", ["[NaN]", '{"x": Infinity}', "-Infinity"])
def test_json_nan_and_infinity_are_not_json(text: str) -> None:
    with pytest.raises(FormatError, match=r"x.json: not valid JSON: .*Infinity|NaN.* is not a JSON number"):
        files.loads_json(text, "x.json")


def test_json_huge_integer_is_an_error_not_a_traceback() -> None:
    with pytest.raises(FormatError, match="x.json: not valid JSON: Exceeds the limit"):
        files.loads_json("[" + "9" * 5000 + "]", "x.json")


# --------------------------------------------------------------------------- YAML


def test_yaml_depth() -> None:
    assert files.loads_yaml("[" * 100 + "]" * 100, "t.yaml") == eval("[" * 100 + "]" * 100)
    for depth in (101, 3000):
        with pytest.raises(FormatError, match=r"^t.yaml: YAML nested deeper than 100 levels$"):
            files.loads_yaml("[" * depth + "]" * depth, "t.yaml")


def test_yaml_alias_bomb_is_priced_before_it_is_built() -> None:
    # nine levels of ten aliases each: 10^9 nodes once expanded, 100 nodes as written
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 10):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]")
    with pytest.raises(FormatError, match=r"t.yaml: YAML expands to more than 1,000,000 nodes \(aliases\?\)"):
        files.loads_yaml("\n".join(lines), "t.yaml")
    # a few aliases are fine
    assert files.loads_yaml("a: &a [1, 2]\nb: *a\n", "t.yaml") == {"a": [1, 2], "b": [1, 2]}


def test_yaml_recursive_alias() -> None:
    with pytest.raises(FormatError, match="t.yaml: YAML holds a recursive alias"):
        files.loads_yaml("&a [*a]", "t.yaml")


@pytest.mark.parametrize("text", ["a: 2001-02-30\n", "a: [unclosed\n", "a: !!python/object:os.system x\n"])
def test_yaml_errors_are_format_errors(text: str) -> None:
    with pytest.raises(FormatError, match="t.yaml: not valid YAML"):
        files.loads_yaml(text, "t.yaml")


def test_check_depth_counts_containers_only() -> None:
    files.check_depth({"a": [1, {"b": "deep"}]}, "x", limit=3)
    with pytest.raises(FormatError):
        files.check_depth({"a": [1, {"b": []}]}, "x", limit=3)


def test_yaml_token_limit_is_checked_before_parsing() -> None:
    text = "x: [" + "1," * 300_000 + "]"
    with pytest.raises(FormatError, match=r"t.yaml: YAML of about 300,002 items is larger than the limit of 250,000"):
        files.loads_yaml(text, "t.yaml")


def test_pure_python_yaml_refuses_deep_brackets_before_parsing(monkeypatch: pytest.MonkeyPatch) -> None:
    import yaml

    monkeypatch.delattr(yaml, "CSafeLoader", raising=False)
    with pytest.raises(FormatError, match=r"^t.yaml: YAML nested deeper than 100 levels$"):
        files.loads_yaml("[" * 50_000, "t.yaml")
    assert files.loads_yaml("a: [1, {b: 2}]", "t.yaml") == {"a": [1, {"b": 2}]}
