#!/usr/bin/env python3
"""Perception benchmark: render + detect rate, pose error over random views, detection rate
against distance and blur (perception_bench), for this build and optionally a reference build,
side by side in one invocation on one machine, with the ratios.

usage: run.py [--bench build/tests/perception_bench] [--reference OTHER/perception_bench]
              [--views 100] [--frames 200] [--runs 3] [--json FILE]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))


def measure(bench, args, runs):
    """The bench's figures; the frame rate as the median of `runs` runs (and its spread)."""
    results = []
    for _ in range(runs):
        with tempfile.NamedTemporaryFile(suffix=".json") as f:
            subprocess.run([bench, "--views", str(args.views), "--frames", str(args.frames), "--json", f.name],
                           check=True, capture_output=True, text=True, timeout=1800)
            results.append(json.load(open(f.name)))
    fps = [r["fps"]["fps_cpu"] for r in results]
    out = results[0]
    out["fps"]["fps_cpu_median"] = statistics.median(fps)
    out["fps"]["fps_cpu_spread"] = max(fps) / min(fps)
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bench", default=os.path.join(ROOT, "build", "tests", "perception_bench"))
    p.add_argument("--reference")
    p.add_argument("--views", type=int, default=100)
    p.add_argument("--frames", type=int, default=200)
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--json")
    args = p.parse_args()
    builds = {"this": measure(args.bench, args, args.runs)}
    if args.reference:
        builds["reference"] = measure(args.reference, args, args.runs)
    names = list(builds)
    header = f"{'figure':34}" + "".join(f"{n:>14}" for n in names) + ("   ratio" if len(names) == 2 else "")
    print(header)

    def row(label, get, fmt="{:14.2f}"):
        values = [get(builds[n]) for n in names]
        line = f"{label:34}" + "".join(fmt.format(v) for v in values)
        if len(values) == 2 and values[1]:
            line += f"   {values[0] / values[1]:.2f}"
        print(line)

    row("render + detect fps (CPU, median)", lambda b: b["fps"]["fps_cpu_median"])
    row("  spread over runs (max/min)", lambda b: b["fps"]["fps_cpu_spread"])
    row("  render ms a frame", lambda b: b["fps"]["render_ms"])
    row("  detect ms a frame", lambda b: b["fps"]["detect_ms"])
    for bin_ in ("0.5-1.0", "1.0-1.25", "1.25-1.75", "1.75-2.0", "all"):
        row(f"pose error median mm, {bin_} m", lambda b, k=bin_: b["pose_error"][k]["median_mm"])
    for key in builds["this"]["detection_rate"]:
        row(f"detection rate {key}", lambda b, k=key: b["detection_rate"][k])
    if args.json:
        json.dump(builds, open(args.json, "w"), indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
