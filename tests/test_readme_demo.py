"""The README's demo summary is what `scripts/demo` prints today.

The README ("What the demo shows") quotes the summary block of a full demo run. This test runs the full
demo (not --quick: the README shows the full sequence) as `scripts/demo` does and compares the quoted
block line by line with the real one: the same labels in the same order; every word the same; every
integer equal; every measured float equal to the README's to its printed precision (4 significant
digits: relative 1e-3; the run is on simulated time and lock-stepped, so it repeats to the last digit
on one machine). Two values depend on the run and are checked by form only: the bag directory
(`runs/<UTC time>`) and the wall time (`<s> s`).
"""

from __future__ import annotations

import math
import os
import re
import subprocess
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
EXE = ROOT / ".venv" / "bin" / "sst_demo"
LABEL_WIDTH = 24
"""The summary's label column (demo_script.render)."""
REL_TOL = 1e-3
BY_FORM = {"bag": re.compile(r"runs/\d{8}T\d{6}Z"), "wall time": re.compile(r"\d+(\.\d+)? s")}
NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def readme_summary(text: str) -> list[str]:
    """The lines of the code block that follows 'prints a summary:' in the README."""
    after = text.split("prints a summary:", 1)[1]
    block = after.split("```", 2)[1]
    return [line for line in block.splitlines()[1:] if line.strip()]


def printed_summary(stdout: str) -> list[str]:
    """The summary lines of a demo run: after the rule under 'SST closed-loop demo: summary'."""
    lines = stdout.split("SST closed-loop demo: summary", 1)[1].splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("----"))
    return [line for line in lines[start + 1:] if line.strip()]


def split(line: str) -> tuple[str, str]:
    return line[:LABEL_WIDTH].strip(), line[LABEL_WIDTH:].strip()


def same_value(quoted: str, real: str) -> bool:
    """Words equal, integers equal, floats within REL_TOL."""
    if NUMBER.sub("#", quoted) != NUMBER.sub("#", real):
        return False
    for a, b in zip(NUMBER.findall(quoted), NUMBER.findall(real), strict=True):
        if re.fullmatch(r"[-+]?\d+", a) and re.fullmatch(r"[-+]?\d+", b):
            if int(a) != int(b):
                return False
        elif not math.isclose(float(a), float(b), rel_tol=REL_TOL, abs_tol=0.0):
            return False
    return True


def test_same_value_rules():
    assert same_value("max 3.319e-06 rad (560 samples)", "max 3.3191e-06 rad (560 samples)")
    assert not same_value("max 3.319e-06 rad (560 samples)", "max 3.419e-06 rad (560 samples)")
    assert not same_value("nan: 2, unreachable: 4", "nan: 1, unreachable: 2")
    assert not same_value("loop closed", "FAILED: no command")
    assert not same_value("max 1.0 rad", "max 1.0 rad ...")


def test_readme_summary_is_what_the_demo_prints(tmp_path):
    quoted = readme_summary((ROOT / "README.md").read_text())
    proc = subprocess.run([str(EXE)], capture_output=True, text=True, timeout=300, cwd=tmp_path,
                          env=dict(os.environ, PYTHONUNBUFFERED="1"))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    real = printed_summary(proc.stdout)
    assert [split(line)[0] for line in quoted] == [split(line)[0] for line in real], (quoted, real)
    for q_line, r_line in zip(quoted, real, strict=True):
        label, q_value = split(q_line)
        _, r_value = split(r_line)
        if label in BY_FORM:
            assert BY_FORM[label].fullmatch(q_value) and BY_FORM[label].fullmatch(r_value), (q_line, r_line)
        else:
            assert same_value(q_value, r_value), f"README: {q_line!r}\ndemo:   {r_line!r}"
