"""``sst-analyze``: reports on the SST (and 3-RRR) models, reproducing the papers.

The CLI is assembled from section modules so each library reports for itself:

* ``PAPER_SECTIONS``: modules with ``compute(progress: bool) -> dict`` (JSON-ready
  keys added to ``sst-analyze paper --json``) and ``render(results: dict) -> str``
  (the human-readable table beside the published numbers).
* ``COMMAND_MODULES``: modules with ``register(subparsers)`` adding subcommands
  (``ik``, ``fk``, ``workspace``, ``kci-map``, ``ksi-map``, ``compare``, ...).

A listed module that does not exist yet is skipped; any other import error is raised. The options
the subcommands share are added by :func:`add_output_args` (``--json``, ``--no-progress``) and
:func:`add_parallel_args` (``--jobs``, ``--scheduler``); their figures go through :mod:`.plotting`.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import sys
from collections.abc import Sequence
from types import ModuleType
from typing import Any

from sst_msgs_py.console import quiet_broken_pipe

PAPER_SECTIONS = [
    "sst_bringup.analyze.paper_kinematics",
    "sst_bringup.analyze.paper_stiffness",
    "sst_bringup.analyze.paper_fem",
    "sst_bringup.analyze.paper_rrr",
]
COMMAND_MODULES = [
    "sst_bringup.analyze.kinematics_commands",
    "sst_bringup.analyze.stiffness_commands",
    "sst_bringup.analyze.fem_commands",
    "sst_bringup.analyze.rrr_commands",
    "sst_bringup.analyze.design_commands",
    "sst_bringup.analyze.calibration_commands",
]


def _optional_modules(names: Sequence[str]) -> list[ModuleType]:
    mods = []
    for name in names:
        try:
            mods.append(importlib.import_module(name))
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
    return mods


def json_safe(value: Any) -> Any:
    """Convert numpy scalars/arrays to plain JSON types; NaN and Inf become ``None``."""
    try:
        import numpy as np
    except ImportError:  # pragma: no cover - numpy is a hard dependency
        np = None
    if np is not None and isinstance(value, np.ndarray):
        return [json_safe(v) for v in value.tolist()]
    if np is not None and isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    return value


def emit_json(obj: dict) -> None:
    """Write exactly one JSON object to stdout (strict: no NaN)."""
    sys.stdout.write(json.dumps(json_safe(obj), indent=2, allow_nan=False) + "\n")
    sys.stdout.flush()


def _bounded_int(text: str, lo: int, expected: str, bound: str) -> int:
    """``text`` as an integer >= ``lo``, else an argparse usage error naming what was expected."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
    if value < lo:
        raise argparse.ArgumentTypeError(f"must be {bound}, got {value}")
    return value


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1 (a budget, a count), else a clear usage error."""
    return _bounded_int(text, 1, "a positive integer", "a positive integer (>= 1)")


def non_negative_int(text: str) -> int:
    """argparse type: an integer >= 0 (0 switches a stage off), else a clear usage error."""
    return _bounded_int(text, 0, "an integer >= 0", "an integer >= 0")


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0 (a step, a duration), else a clear usage error."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def add_output_args(p: argparse.ArgumentParser, *, json: bool = True, progress: bool = True, json_note: str = "") -> None:
    """The output options every subcommand shares: ``--json`` (one JSON object on stdout, :func:`emit_json`;
    ``json_note`` appended to its help) and ``--no-progress`` (no tqdm bars on stderr)."""
    if json:
        p.add_argument("--json", action="store_true", help="write one JSON object to stdout" + json_note)
    if progress:
        p.add_argument("--no-progress", action="store_true", help="no progress bars on stderr")


def add_parallel_args(p: argparse.ArgumentParser) -> None:
    """``--jobs`` (local worker processes) and ``--scheduler`` (a Dask cluster) of the design atlases."""
    p.add_argument("--jobs", type=int, default=None, help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on a Dask cluster at this scheduler address (tcp://host:8786) instead of locally")


def _cmd_paper(args: argparse.Namespace) -> int:
    sections = _optional_modules(PAPER_SECTIONS)
    results: dict[str, Any] = {}
    progress = not args.no_progress
    for mod in sections:
        results.update(mod.compute(progress=progress))
    if args.json:
        emit_json(results)
    else:
        print("sst-analyze paper: published numbers beside this implementation's\n")
        for mod in sections:
            print(mod.render(results))
            print()
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sst-analyze",
        description="Reports on the SST spherical parallel manipulator: kinematics, workspace, "
        "conditioning, stiffness, and the reproduction of the published numbers.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("paper", help="every published number beside ours")
    add_output_args(p)
    p.set_defaults(func=_cmd_paper)
    for mod in _optional_modules(COMMAND_MODULES):
        mod.register(sub)
    return parser


@quiet_broken_pipe
def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("sst-analyze: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # stdout closed by its reader: quiet_broken_pipe ends the command
        raise
    except (ValueError, OSError) as exc:
        print(f"sst-analyze: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
