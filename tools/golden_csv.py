"""The command line shared by the CSV golden-vector generators (gen_golden_*.py).

Each generator supplies its header and a case generator; this writes them to --out with full
float64 precision (repr), atomically, so that a failed run never leaves a half-written file.
"""
from __future__ import annotations

import argparse
import csv
import os
from pathlib import Path
from typing import Callable, Iterable

import numpy as np


def main(name: str, description: str, header: Callable[[], list[str]],
         cases: Callable[[np.random.Generator], Iterable[list]], seed: int,
         argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--out", required=True, type=Path, help="CSV file to write")
    args = parser.parse_args(argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_name(args.out.name + ".tmp")
    rows = 0
    with tmp.open("w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(header())
        for row in cases(np.random.default_rng(seed)):
            w.writerow([v if isinstance(v, int) else repr(v) for v in row])
            rows += 1
    os.replace(tmp, args.out)
    print(f"{name}: {rows} cases -> {args.out}")
    return 0
