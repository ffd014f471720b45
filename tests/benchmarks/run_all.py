"""Run every benchmark (``bench_*.py`` beside this file) and print one table.

Each benchmark module has ``main(quick: bool = False)`` that prints its own details and returns
rows ``(name, value, target)``. Timings are ratios against a baseline measured in the same
process, because these machines are noisy. ``make bench`` runs this; ``--quick`` runs every
benchmark in its quick mode (about 20 s each, every code path: what the test suite runs).

    python tests/benchmarks/run_all.py [--quick] [NAME ...]     # NAME: e.g. bench_cell
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="every benchmark in its quick mode (~20 s each)")
    parser.add_argument("names", nargs="*", help="benchmarks to run (default: every bench_*.py)")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(HERE))
    rows: list[tuple[str, str, str, str]] = []
    failed = 0
    for path in sorted(HERE.glob("bench_*.py")):
        name = path.stem
        if args.names and name not in args.names:
            continue
        print(f"\n=== {name}{' (quick)' if args.quick else ''} ===", flush=True)
        start = time.perf_counter()
        try:
            module = importlib.import_module(name)
            for row in module.main(quick=args.quick) or []:
                rows.append((name, *row))
        except Exception:
            failed += 1
            traceback.print_exc()
            rows.append((name, "FAILED (see above)", "", ""))
        print(f"=== {name}: {time.perf_counter() - start:.1f} s", flush=True)
    width = max((len(r[1]) for r in rows), default=20)
    print(f"\n{'benchmark':20s} {'measure':{width}s}  {'value':44s} target")
    for bench, measure, value, target in rows:
        print(f"{bench:20s} {measure:{width}s}  {value:44s} {target}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
