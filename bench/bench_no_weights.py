"""A server without model weights: how long the first camera-masks request takes to say so.

    python bench/bench_no_weights.py [--runs 5]

Each run is a fresh Python process (as a freshly started `latte serve`) on the real KITTI
raw drive, which has no instance masks files, with an empty torchvision cache and no
weights variables.  It times the first ``POST .../segmentation {"source": "auto"}`` (frame
load included) through the app, checks the answer is the 503 that says how to get
weights, and that torch was never imported on the way.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

from common import REPO, real_frames

CHILD = r"""
import json, sys, time
from app import create_app
app = create_app({"DATA_DIR": sys.argv[1], "ANNOTATIONS_DIR": sys.argv[2]})
client = app.test_client()
start = time.perf_counter()
r = client.post(f"/api/frames/{sys.argv[3]}/{sys.argv[4]}/segmentation", json={"source": "auto"})
ms = (time.perf_counter() - start) * 1000
body = r.get_json()
print(json.dumps({"ms": ms, "status": r.status_code, "detail": body["detail"], "torch": "torch" in sys.modules}))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    frames = [(s, r) for s, r in real_frames() if s.layout == "kitti_raw"]
    if not frames:
        print("(no real KITTI raw frames found)")
        return
    seq = frames[0][0]
    env = {k: v for k, v in os.environ.items() if k not in ("LATTE_MASKRCNN_WEIGHTS", "LATTE_CLASSIFIER_WEIGHTS")}
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        env["TORCH_HOME"] = os.path.join(tmp, "torch")
        for run in range(args.runs):
            out = subprocess.run([sys.executable, "-c", CHILD, str(seq.root), os.path.join(tmp, f"a{run}"), seq.id,
                                  seq.frames[run].frame_id], env=env, cwd=REPO, capture_output=True, text=True,
                                 check=True)
            results.append(json.loads(out.stdout.strip().splitlines()[-1]))
    ms = statistics.median(r["ms"] for r in results)
    statuses = sorted({r["status"] for r in results})
    print(f"first 'auto' camera-masks request, no masks file and no weights, {args.runs} fresh servers")
    print(f"  answered {statuses} in {ms:8.1f} ms median (frame load included); "
          f"torch imported: {any(r['torch'] for r in results)}")
    print(f"  says: {results[0]['detail'][:160]}...")


if __name__ == "__main__":
    main()
