"""Run every benchmark and print its figures: ``make bench``."""

import runpy
from pathlib import Path

import common

HERE = Path(__file__).parent
BENCHES = ("bench_speed.py", "ground_quality.py", "oneclick_quality.py", "bench_tracking.py", "bench_fusion.py",
           "bench_segmentation.py", "bench_no_weights.py", "bench_synth_coco.py", "bench_retraining.py",
           "bench_page.py", "bench_long_drive.py", "bench_proposals.py", "bench_raw_reference.py", "bench_effort.py",
           "bench_poses.py", "bench_ego_tracking.py", "bench_server.py", "bench_ray.py", "effort_real.py",
           "sensor_beams.py", "ground_vs_patchwork.py", "bench_learning.py", "bench_learning_speed.py",
           "occlusion_real.py", "page_start.py", "point_labels.py")
for name in BENCHES:
    common.start(Path(name).stem)
    print(f"\n== {name} ==")
    runpy.run_path(str(HERE / name), run_name="__main__")
