"""Run every benchmark and print its figures: ``make bench``."""

import runpy
from pathlib import Path

HERE = Path(__file__).parent
for name in ("bench_speed.py", "ground_quality.py", "oneclick_quality.py", "bench_tracking.py", "bench_fusion.py",
             "bench_page.py"):
    print(f"\n== {name} ==")
    runpy.run_path(str(HERE / name), run_name="__main__")
