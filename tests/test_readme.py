"""The README's library example runs as written and prints what it says."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parent.parent / "README.md"


def _example() -> str:
    text = README.read_text()
    section = text[text.index("## Use it as a library") :]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_readme_example_is_short():
    lines = [ln for ln in _example().splitlines() if ln.strip()]
    assert 5 <= len(lines) <= 14


def test_readme_example_runs(tmp_path):
    pytest.importorskip("rotorpy")
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.run(
        [sys.executable, "-c", _example()], capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    first, second = proc.stdout.strip().splitlines()[-2:]
    N, status = first.split()[:2]
    assert 1 <= int(N) <= 30 and status == "optimal"
    outcome, error = second.split()
    assert outcome == "landed" and float(error) <= 0.25


def test_readme_has_no_placeholders():
    """Every section is written out: no all-caps token such as ``SOME_SECTION`` or ``TODO`` left in."""
    text = re.sub(r"`[^`\n]*`", "", README.read_text())  # code spans name real things (PX4's COM_OF_LOSS_T)
    assert not re.findall(r"\b[A-Z]{3,}_[A-Z_]{3,}\b|\bTODO\b|\bTBD\b", text)
