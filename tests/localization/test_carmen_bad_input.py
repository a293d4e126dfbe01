"""A CARMEN log that is truncated, empty, binary or malformed is a CarmenError naming file and line."""

from __future__ import annotations

import gzip
from pathlib import Path

import pytest

from amrdock.localization.carmen import read_carmen
from amrdock.localization.errors import CarmenError

FLASER = "FLASER 5 1.0 2.0 81.91 3.0 4.0 1.5 2.5 0.5 10.0 20.0 0.3 1000.25 host 1000.26\n"


def _error(path: Path) -> CarmenError:
    with pytest.raises(CarmenError) as info:
        read_carmen(path)
    return info.value


def test_truncated_gzip(tmp_path: Path) -> None:
    p = tmp_path / "run.log.gz"
    p.write_bytes(gzip.compress((FLASER * 2000).encode())[:300])
    err = _error(p)
    assert err.file == str(p) and err.rule == "the gzip stream ends early: the file is truncated"


def test_not_gzip(tmp_path: Path) -> None:
    p = tmp_path / "run.log.gz"
    p.write_text(FLASER)
    err = _error(p)
    assert err.file == str(p) and err.rule.startswith("cannot read: Not a gzipped file")


@pytest.mark.parametrize("data", [b"", b"# only a comment\nPARAM a 1\n", bytes(range(256)) * 4])
def test_no_laser_record_is_an_error(tmp_path: Path, data: bytes) -> None:
    p = tmp_path / "run.clf"
    p.write_bytes(data)
    err = _error(p)
    assert err.file == str(p)
    assert err.rule.startswith("no laser record (FLASER or ROBOTLASER1) in ")
    assert err.rule.endswith("line(s): empty, or not a CARMEN log")


@pytest.mark.parametrize(
    ("line", "rule"),
    [
        ("FLASER nan 1 2", "FLASER: the number of readings must be a non-negative integer (got 'nan')"),
        ("FLASER inf 1 2", "FLASER: the number of readings must be a non-negative integer (got 'inf')"),
        ("ROBOTLASER1 0 0 3.1 0.01 50 0.01 0 -3 1 2 3", "ROBOTLASER1: the number of readings must be"),
    ],
)
def test_bad_counts(tmp_path: Path, line: str, rule: str) -> None:
    p = tmp_path / "run.clf"
    p.write_text(FLASER + line + "\n")
    err = _error(p)
    assert (err.file, err.line) == (str(p), 2) and err.rule.startswith(rule)


def test_a_folder_is_not_a_log(tmp_path: Path) -> None:
    assert _error(tmp_path).rule == "is a folder, not a log file"
