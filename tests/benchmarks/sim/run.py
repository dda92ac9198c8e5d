#!/usr/bin/env python3
"""Simulation benchmark: the real-time factor of `restock run` (simulated seconds per wall second).

Runs, in one invocation on one machine:
  seed      the default store (the report's four products, one robot), each integrator named,
            --runs times each: median and spread (max/min) of the real-time factor;
  outputs   the seed with the run folder's pictures (maps, camera frames, camera.avi at 2 fps),
            as `restock run` writes them by default;
  drift     the seed with odometry drift (tests/scenarios/drift.yaml), with and without
            localization: the largest and mean distance of a placed product from its slot, products
            dropped, the base's belief error before and after localizing;
  store30   a generated store of 30 products (classes drawn from the catalogue, a third of them
            light) with two robots, once: whether every goal was reached, simulated and wall time.
The seed, drift and store30 rows run the physics without pictures (--no-maps --no-frames
--video-fps 0), so the real-time factor is the simulation's and the perception's.
Prints one table; --json FILE also writes the figures for a script to compare runs side by side.
usage: run.py [--restock build/restock] [--runs 3] [--integrators rk-merson,rk3,...] [--json FILE]
"""
import argparse
import json
import os
import random
import shutil
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
CLASSES = {"yoghurt": 1.0, "milk": 1.0, "butter": 0.25, "cheese": 0.5, "hagelslag": 0.5, "jam": 0.45,
           "pasta": 0.5, "rice": 1.0, "coffee": 0.25, "cereal": 0.375}


def run(restock, out, *extra, outputs=False):
    """One `restock run`; its frames, camera.avi and maps only with `outputs` (the physics alone otherwise)."""
    quiet = [] if outputs else ["--no-maps", "--no-frames", "--video-fps", "0"]
    proc = subprocess.run([restock, "run", "--out", out, "-q"] + quiet + list(extra), capture_output=True,
                          text=True, timeout=3600)
    summary = json.load(open(os.path.join(out, "summary.json"))) if os.path.exists(
        os.path.join(out, "summary.json")) else {}
    execution = summary.get("execution", {})
    return proc.returncode, execution


def store30(tmp):
    store = os.path.join(tmp, "store30")
    shutil.copytree(os.path.join(ROOT, "rules", "default_store"), store)
    manifest = open(os.path.join(store, "store.yaml")).read()
    manifest = manifest.replace("[../../ontology]", f"[{os.path.join(ROOT, 'ontology')}]")
    manifest = manifest.replace("rules: [..]", f"rules: [{os.path.join(ROOT, 'rules')}]")
    open(os.path.join(store, "store.yaml"), "w").write(manifest.replace("name: default", "name: store30"))
    world = open(os.path.join(store, "world.yaml")).read()
    world = world.replace("  - {name: robot1, start: wp0}", "  - {name: robot1, start: wp0}\n  - {name: robot2, start: wp0}")
    open(os.path.join(store, "world.yaml"), "w").write(world)
    rng = random.Random(30)
    rows = ["tag\tclass\tweight_kg"]
    for i in range(30):
        cls = rng.choice(sorted(CLASSES))
        weight = CLASSES[cls] * (rng.uniform(0.3, 0.8) if i % 3 == 0 else rng.uniform(0.98, 1.02))
        rows.append(f"april_tag_cube_{100 + i}\t{cls}\t{weight:.3f}")
    open(os.path.join(store, "products.tsv"), "w").write("\n".join(rows) + "\n")
    return store


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--restock", default=os.path.join(ROOT, "build", "restock"))
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--integrators", default="rk-merson,rk3,rk-feldberg,semi-explicit-euler2,cpodes")
    ap.add_argument("--json")
    args = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="restock-sim-bench-")
    figures = {}
    try:
        print(f"{'case':<10} {'integrator':<22} {'ok':>3} {'sim s':>8} {'wall s':>8} {'RTF med':>8} {'spread':>7} {'replans':>7}")
        for integrator in args.integrators.split(","):
            rtf, sim, wall, ok = [], 0, [], True
            for i in range(args.runs):
                code, e = run(args.restock, os.path.join(tmp, f"seed-{integrator}-{i}"), "--integrator", integrator)
                ok = ok and code == 0 and e.get("completed", False)
                if e:
                    rtf.append(e["real_time_factor"])
                    sim = e["sim_seconds"]
                    wall.append(e["wall_seconds"])
            med = statistics.median(rtf) if rtf else 0
            spread = max(rtf) / min(rtf) if rtf and min(rtf) > 0 else 0
            figures[f"seed/{integrator}"] = {"completed": ok, "sim_s": sim, "wall_s": wall, "rtf": rtf}
            print(f"{'seed':<10} {integrator:<22} {'yes' if ok else 'no':>3} {sim:8.1f} "
                  f"{statistics.median(wall) if wall else 0:8.2f} {med:8.1f} {spread:7.2f} {'':>7}")
        rtf = []
        for i in range(args.runs):
            code, e = run(args.restock, os.path.join(tmp, f"outputs-{i}"), outputs=True)
            if e:
                rtf.append(e["real_time_factor"])
        figures["outputs"] = {"rtf": rtf}
        print(f"{'outputs':<10} {'semi-explicit-euler2':<22} {'':>3} {'':>8} {'':>8} "
              f"{statistics.median(rtf) if rtf else 0:8.1f} {max(rtf) / min(rtf) if rtf else 0:7.2f}")
        print(f"\n{'drift':<26} {'exit':>4} {'max off slot mm':>16} {'mean mm':>8} {'dropped':>7} "
              f"{'belief before mm':>16} {'after mm':>8}")
        for name in ("drift", "drift_no_localization"):
            out = os.path.join(tmp, name)
            code, e = run(args.restock, out, "--scenario", os.path.join(ROOT, "tests", "scenarios", name + ".yaml"))
            products = json.load(open(os.path.join(out, "final_state.json")))["products"]
            off = [p["slot_error_m"] for p in products if "slot_error_m" in p]
            dropped = sum(1 for p in products if p["table"] in ("floor", "unknown"))
            figures[name] = {"exit": code, "slot_error_m": off, "dropped": dropped,
                             "belief_before_m": e.get("max_belief_error_before_m"),
                             "belief_after_m": e.get("max_belief_error_after_m")}
            print(f"{name:<26} {code:>4} {1000 * max(off, default=0):16.1f} "
                  f"{1000 * statistics.mean(off) if off else 0:8.1f} {dropped:>7} "
                  f"{1000 * e.get('max_belief_error_before_m', 0):16.1f} {1000 * e.get('max_belief_error_after_m', 0):8.1f}")
        print()
        store = store30(tmp)
        code, e = run(args.restock, os.path.join(tmp, "store30-out"), "--store", store)
        ok = code == 0 and e.get("completed", False)
        figures["store30"] = {"completed": ok, "exit": code, **{k: e.get(k) for k in
                                        ("sim_seconds", "wall_seconds", "real_time_factor", "replans")}}
        print(f"{'store30':<10} {'(default)':<22} {'yes' if ok else 'no':>3} {e.get('sim_seconds', 0):8.1f} "
              f"{e.get('wall_seconds', 0):8.2f} {e.get('real_time_factor', 0):8.1f} {'':>7} {e.get('replans', 0):>7}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if args.json:
        json.dump(figures, open(args.json, "w"), indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
