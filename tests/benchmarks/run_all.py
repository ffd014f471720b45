"""Run every benchmark (``bench_*.py`` beside this file) and print one table.

Each benchmark module has ``main()`` that prints its own details and returns rows
``(name, value, target)``. Timings are ratios against a baseline measured in the same
process, because these machines are noisy. ``make bench`` runs this.
"""

from __future__ import annotations

import importlib
import sys
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main() -> int:
    sys.path.insert(0, str(HERE))
    rows: list[tuple[str, str, str, str]] = []
    failed = 0
    for path in sorted(HERE.glob("bench_*.py")):
        name = path.stem
        print(f"\n=== {name} ===", flush=True)
        try:
            module = importlib.import_module(name)
            for row in module.main() or []:
                rows.append((name, *row))
        except Exception:
            failed += 1
            traceback.print_exc()
            rows.append((name, "FAILED (see above)", "", ""))
    width = max((len(r[1]) for r in rows), default=20)
    print(f"\n{'benchmark':18s} {'measure':{width}s}  {'value':44s} target")
    for bench, measure, value, target in rows:
        print(f"{bench:18s} {measure:{width}s}  {value:44s} {target}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
