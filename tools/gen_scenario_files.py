"""Write the paper's seven scenarios as scenario files (scenarios/fig5.json ... fig12.json).

    .venv/bin/python tools/gen_scenario_files.py [OUT_DIR]

The files are committed; tests/python/test_scenario_file.py regenerates them and compares them
byte for byte, and checks that each loads back to its built-in scenario field for field.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from mpic_ref import scenario_file, scenarios  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def main(out_dir: Path = REPO / "scenarios") -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, sc in scenarios.SCENARIOS.items():
        scenario_file.dump(sc, out_dir / f"{name}.json")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else REPO / "scenarios")
