"""Run every benchmark (functions named bench_* in bench/bench_*.py), print figures and write
outputs/bench/results.json. Performance lives here, not in timed tests (DESIGN.md section 9)."""

from __future__ import annotations

import importlib.util
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # the benches import bench.common (shared helpers)


def main(selected: list[str]) -> None:
    results = {}
    for path in sorted(HERE.glob("bench_*.py")):
        spec = importlib.util.spec_from_file_location(path.stem, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        for name in dir(module):
            if name.startswith("bench_") and callable(getattr(module, name)):
                if selected and name not in selected:
                    continue
                print(f"== {name}")
                start = time.perf_counter()
                figures = getattr(module, name)()
                figures["wall_seconds"] = round(time.perf_counter() - start, 2)
                results[name] = figures
    out = Path("outputs/bench/results.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    # A run of selected benchmarks updates their entries and keeps the others.
    previous = json.loads(out.read_text()) if selected and out.exists() else {}
    out.write_text(json.dumps(previous | results, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1:])
