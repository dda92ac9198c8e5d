#!/usr/bin/env python3
"""End-to-end tests of `restock run` in simulation: the robot, the physics and the knowledge base.

Each case runs `restock run` on a store (the default one, or a copy changed by the case) and
checks what the physics says at the end (final_state.json), the log, the run folder and the exit.
usage: sim_test.py RESTOCK
"""
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import xml.dom.minidom

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TABLE_II = {"april_tag_cube_8": "shelf_table", "april_tag_cube_23": "bin_table",
            "april_tag_cube_15": "refrigerator_table", "april_tag_cube_24": "bin_table"}
results = []


def case(name):
    def wrap(fn):
        def run(*args):
            failures = []
            try:
                fn(failures, *args)
            except Exception as e:  # a case that crashes fails, the others still run
                failures.append(f"{type(e).__name__}: {e}")
            results.append((name, failures))
        return run
    return wrap


def restock_run(restock, out, *extra, store=None):
    args = [restock, "run", "--out", out, "-q"] + (["--store", store] if store else []) + list(extra)
    return subprocess.run(args, capture_output=True, text=True, timeout=600)


def store_copy(tmp, name, world_edit=None, products=None):
    store = os.path.join(tmp, name)
    shutil.copytree(os.path.join(ROOT, "rules", "default_store"), store)
    manifest = open(os.path.join(store, "store.yaml")).read()
    manifest = manifest.replace("[../../ontology]", f"[{os.path.join(ROOT, 'ontology')}]")
    manifest = manifest.replace("rules: [..]", f"rules: [{os.path.join(ROOT, 'rules')}]")
    open(os.path.join(store, "store.yaml"), "w").write(manifest)
    if world_edit:
        path = os.path.join(store, "world.yaml")
        text = world_edit(open(path).read())
        open(path, "w").write(text)
    if products is not None:
        open(os.path.join(store, "products.tsv"), "w").write("tag\tclass\tweight_kg\n" + products)
    return store


def final_state(out):
    return json.load(open(os.path.join(out, "final_state.json")))


def places(out):
    return {p["tag"]: p for p in final_state(out)["products"]}


@case("seed: every product rests on its Table II table, decided by the physics, twice the same")
def seed(failures, restock, tmp):
    outs = [os.path.join(tmp, "seed1"), os.path.join(tmp, "seed2")]
    for out in outs:
        proc = restock_run(restock, out)
        if proc.returncode != 0:
            failures.append(f"exit {proc.returncode}: {proc.stderr}")
            return
    state = final_state(outs[0])
    if not state["completed"]:
        failures.append("final_state.json says not completed")
    for tag, table in TABLE_II.items():
        p = places(outs[0])[tag]
        if p["table"] != table or not p["resting"]:
            failures.append(f"{tag}: on {p['table']} (resting {p['resting']}), expected at rest on {table}")
        if abs(p["z"] - 0.75) > 0.005:
            failures.append(f"{tag}: centre at z {p['z']}, not at the table top's height plus half a cube")
    if final_state(outs[0])["products"] != final_state(outs[1])["products"]:
        failures.append("two runs end in different final states")
    summary = json.load(open(os.path.join(outs[0], "summary.json")))
    actions = summary["execution"]["actions"]
    if len(actions) != len(summary["plan"]["steps"]):
        failures.append(f"{len(actions)} actions executed for {len(summary['plan']['steps'])} planned")
    for a in actions:
        if a["outcome"] != "ok":
            failures.append(f"{a['action']}: {a['outcome']}")
        if abs(a["duration"] - a["planned_duration"]) > 0.1 * a["planned_duration"]:
            failures.append(f"{a['action']}: executed in {a['duration']:.3f} s, planned {a['planned_duration']:.3f} s")
    if summary["execution"]["max_tcp_error_m"] > 0.002:
        failures.append(f"the gripper came within {summary['execution']['max_tcp_error_m']:.4f} m of its targets, not 2 mm")
    log = open(os.path.join(outs[0], "log.txt")).read()
    for tag in TABLE_II:
        if not re.search(rf"weighed '{tag}': \d\.\d+ kg", log):
            failures.append(f"log.txt has no weighing of {tag}")
    rows = open(os.path.join(outs[0], "trajectory.csv")).read().splitlines()
    if len(rows) < 100 or not rows[0].startswith("time_s\t"):
        failures.append(f"trajectory.csv has {len(rows)} lines")
    frames = os.listdir(os.path.join(outs[0], "frames"))
    maps = [f for f in frames if f.startswith("map_") and f.endswith(".png")]
    if len(maps) != len(actions) + 3:
        failures.append(f"{len(maps)} map frames for {len(actions)} actions (expected one per action, after looking, "
                        "at the start and the end)")
    # Perception: the robot found the four products by looking, and every pick grasped a pose seen.
    looking = summary["looking"]
    seen = {g["tag"]: g for g in looking["seen"]}
    if sorted(seen) != sorted(TABLE_II) or looking["not_seen"]:
        failures.append(f"looking saw {sorted(seen)}, not seen {looking['not_seen']}")
    for tag, g in seen.items():
        if g["table"] != "stock_table" or not g["listed"] or g["error_m"] > 0.005:
            failures.append(f"{tag} seen on {g['table']} with an error of {g['error_m']:.4f} m")
    if not looking["frames"] or not all(os.path.isfile(os.path.join(outs[0], f)) for f in looking["frames"]):
        failures.append(f"looking frames {looking['frames']} are not in the run folder")
    picks = [a for a in actions if a["action"].startswith("(pick")]
    for a in picks:
        if not 0 <= a.get("perception_error_m", -1) < 0.005:
            failures.append(f"{a['action']}: perception error {a.get('perception_error_m')}")
    video = os.path.join(outs[0], "frames", "camera.avi")
    if not os.path.isfile(video) or open(video, "rb").read(4) != b"RIFF" or os.path.getsize(video) < 100000:
        failures.append("frames/camera.avi is not an AVI of the run")
    looks = [f for f in frames if f.startswith("look_") and f.endswith(".png")]
    if len(looks) < len(looking["frames"]) + len(picks):
        failures.append(f"{len(looks)} camera frames for {len(looking['frames'])} looks and {len(picks)} picks")
    for tag in TABLE_II:
        if not re.search(rf"sees '{tag}' at \([-\d., ]+\), \d\.\d mm from where it is", log):
            failures.append(f"log.txt has no perceived pose of {tag} at its pick")
        if f"the grasp of '{tag}' holds" not in log:
            failures.append(f"log.txt does not say the grasp of {tag} held")
    svg = xml.dom.minidom.parse(os.path.join(outs[0], "gantt.svg"))
    executed = [r for r in svg.getElementsByTagName("rect") if r.getAttribute("class") == "executed"]
    if len(executed) != len(actions):
        failures.append(f"gantt.svg has {len(executed)} executed bars for {len(actions)} actions")


@case("weighing: the light yoghurt is weighed, re-derived to the bin and the rest replanned")
def weighing(failures, restock, tmp):
    out = os.path.join(tmp, "light")
    proc = restock_run(restock, out, "--scenario", os.path.join(ROOT, "tests", "scenarios", "light_yoghurt.yaml"))
    if proc.returncode != 0:
        failures.append(f"exit {proc.returncode}: {proc.stderr}")
        return
    p = places(out)["april_tag_cube_15"]
    if p["table"] != "bin_table" or not p["resting"]:
        failures.append(f"april_tag_cube_15 ended on {p['table']}, expected the bin")
    log = open(os.path.join(out, "log.txt")).read()
    for pattern in [r"weighed 'april_tag_cube_15': 0\.[56]\d\d kg \(listed 1\.000 kg\)",
                    r"'april_tag_cube_15' now goes to 'bin_table' instead of 'refrigerator_table'",
                    r"replan 1: 'april_tag_cube_15' weighs"]:
        if not re.search(pattern, log):
            failures.append(f"log.txt lacks /{pattern}/")
    if final_state(out)["replans"] != 1:
        failures.append(f"{final_state(out)['replans']} replans, expected 1")


@case("two robots work at once and place every product")
def two_robots(failures, restock, tmp):
    store = store_copy(tmp, "two", lambda w: w.replace("  - {name: robot1, start: wp0}",
                                                         "  - {name: robot1, start: wp0}\n  - {name: robot2, start: wp0}"))
    out = os.path.join(tmp, "two-out")
    proc = restock_run(restock, out, store=store)
    if proc.returncode != 0:
        failures.append(f"exit {proc.returncode}: {proc.stderr}")
        return
    for tag, table in TABLE_II.items():
        if places(out)[tag]["table"] != table:
            failures.append(f"{tag} on {places(out)[tag]['table']}, expected {table}")
    actions = json.load(open(os.path.join(out, "summary.json")))["execution"]["actions"]
    robots = {a["robot"] for a in actions if a["action"].startswith("(place")}
    if robots != {"robot1", "robot2"}:
        failures.append(f"places done by {robots}")
    overlap = any(a["robot"] == "robot1" and b["robot"] == "robot2" and a["start"] < b["start"] + b["duration"]
                  and b["start"] < a["start"] + a["duration"] for a in actions for b in actions)
    if not overlap:
        failures.append("no action of robot1 overlaps one of robot2")


@case("a full table: the bin holds one product, the second stays with 'table full'")
def full_table(failures, restock, tmp):
    store = store_copy(tmp, "full", lambda w: w.replace(
        "{name: bin_table,          kind: bin,          waypoint: wp_table_3, label: Bin table}",
        "{name: bin_table, kind: bin, waypoint: wp_table_3, label: Bin table, depth: 0.1, width: 0.1}"))
    out = os.path.join(tmp, "full-out")
    proc = restock_run(restock, out, store=store)
    if proc.returncode != 0:
        failures.append(f"exit {proc.returncode}: {proc.stderr}")
        return
    if not re.search(r"\(stays\)\s+table full: 'bin_table' has no free slot left", proc.stdout):
        failures.append(f"no 'table full' in the placements: {proc.stdout}")
    on = places(out)
    in_bin = [t for t in ("april_tag_cube_23", "april_tag_cube_24") if on[t]["table"] == "bin_table"]
    stays = [t for t in ("april_tag_cube_23", "april_tag_cube_24") if on[t]["table"] == "stock_table"]
    if len(in_bin) != 1 or len(stays) != 1:
        failures.append(f"bin products: {[(t, on[t]['table']) for t in on]}")


@case("a missing product: not found on the stock table, reported, the rest placed")
def missing(failures, restock, tmp):
    scenario = os.path.join(tmp, "missing.yaml")
    open(scenario, "w").write("missing: [april_tag_cube_8]\n")
    out = os.path.join(tmp, "missing-out")
    proc = restock_run(restock, out, "--scenario", scenario)
    if proc.returncode != 0:
        failures.append(f"exit {proc.returncode}: {proc.stderr}")
        return
    log = open(os.path.join(out, "log.txt")).read()
    if "'april_tag_cube_8' is listed but not on 'stock_table'" not in log:
        failures.append("the log does not say the product was not seen")
    if "not seen: 'april_tag_cube_8'" not in proc.stdout or not re.search(
            r"april_tag_cube_8 .*\(stays\)\s+listed, but not seen on the delivery table", proc.stdout):
        failures.append(f"the output does not report april_tag_cube_8 as not seen: {proc.stdout}")
    if json.load(open(os.path.join(out, "summary.json")))["looking"]["views"] < 10:
        failures.append("the robot did not look around before reporting the product not seen")
    on = places(out)
    if on["april_tag_cube_8"]["table"] != "missing":
        failures.append(f"april_tag_cube_8: {on['april_tag_cube_8']['table']}")
    for tag in ("april_tag_cube_23", "april_tag_cube_15", "april_tag_cube_24"):
        if on[tag]["table"] != TABLE_II[tag]:
            failures.append(f"{tag} on {on[tag]['table']}")


@case("an unlisted cube on the stock table: seen, reported for inspection and left there")
def unlisted(failures, restock, tmp):
    scenario = os.path.join(tmp, "unlisted.yaml")
    open(scenario, "w").write("unlisted: [april_tag_cube_42]\n")
    out = os.path.join(tmp, "unlisted-out")
    proc = restock_run(restock, out, "--scenario", scenario)
    if proc.returncode != 0:
        failures.append(f"exit {proc.returncode}: {proc.stderr}")
        return
    if not re.search(r"april_tag_cube_42\s+stock_table\s+\d+\s.*\sno\s", proc.stdout):
        failures.append(f"the look does not list april_tag_cube_42 as seen and unlisted: {proc.stdout}")
    if not re.search(r"april_tag_cube_42 .*\(stays\)\s+needs inspection: tag is not in the product list",
                     proc.stdout):
        failures.append(f"april_tag_cube_42 is not reported for inspection: {proc.stdout}")
    on = places(out)
    if on["april_tag_cube_42"]["table"] != "stock_table":
        failures.append(f"april_tag_cube_42 moved to {on['april_tag_cube_42']['table']}")
    for tag, table in TABLE_II.items():
        if on[tag]["table"] != table:
            failures.append(f"{tag} on {on[tag]['table']}, expected {table}")


@case("a narrow camera: products out of the first view are found by looking around")
def look_around(failures, restock, tmp):
    def narrow(world):
        return world + "robot_model: {camera_info: narrow.yaml}\n"
    store = store_copy(tmp, "narrow", narrow)
    camera = open(os.path.join(ROOT, "simulator", "robots", "head_camera.yaml")).read()
    camera = camera.replace("[525.0, 0.0, 320.0, 0.0, 525.0, 240.0", "[1600.0, 0.0, 320.0, 0.0, 1600.0, 240.0")
    open(os.path.join(store, "narrow.yaml"), "w").write(camera)
    out = os.path.join(tmp, "narrow-out")
    proc = restock_run(restock, out, store=store)
    if proc.returncode != 0:
        failures.append(f"exit {proc.returncode}: {proc.stderr}")
        return
    looking = json.load(open(os.path.join(out, "summary.json")))["looking"]
    if looking["views"] < 2 or looking["not_seen"] or len(looking["seen"]) != 4:
        failures.append(f"{looking['views']} views, seen {[g['tag'] for g in looking['seen']]}")
    for tag, table in TABLE_II.items():
        if places(out)[tag]["table"] != table:
            failures.append(f"{tag} on {places(out)[tag]['table']}, expected {table}")


@case("an occluded product: hidden by a board, found from a step aside, picked where it was seen")
def occluded(failures, restock, tmp):
    scenario = os.path.join(tmp, "board.yaml")
    open(scenario, "w").write("obstacles:\n  - {table: stock_table, x: -0.19, y: -0.05, size: [0.01, 0.08, 0.15]}\n")
    png = os.path.join(tmp, "board.png")
    proc = subprocess.run([restock, "look", "--out", png, "--scenario", scenario], capture_output=True, text=True)
    if proc.returncode != 0 or "april_tag_cube_8" in proc.stdout or "3 products seen" not in proc.stdout:
        failures.append(f"from the waypoint the board should hide april_tag_cube_8 alone: {proc.stdout}{proc.stderr}")
    out = os.path.join(tmp, "board-out")
    proc = restock_run(restock, out, "--scenario", scenario)
    if proc.returncode != 0:
        failures.append(f"exit {proc.returncode}: {proc.stderr}")
        return
    looking = json.load(open(os.path.join(out, "summary.json")))["looking"]
    if looking["not_seen"] or "april_tag_cube_8" not in [g["tag"] for g in looking["seen"]] or looking["views"] < 2:
        failures.append(f"looking: {looking['views']} views, not seen {looking['not_seen']}")
    log = open(os.path.join(out, "log.txt")).read()
    for pattern in [r"steps 0\.50 m to the left to look again", r"'april_tag_cube_8' is not in view from here",
                    r"the grasp of 'april_tag_cube_8' holds"]:
        if not re.search(pattern, log):
            failures.append(f"log.txt lacks /{pattern}/")
    if places(out)["april_tag_cube_8"]["table"] != "shelf_table":
        failures.append(f"april_tag_cube_8 on {places(out)['april_tag_cube_8']['table']}")


@case("odometry drift: localization by the tables' landmarks keeps every placement within a centimetre")
def drift(failures, restock, tmp):
    out = os.path.join(tmp, "drift")
    proc = restock_run(restock, out, "--scenario", os.path.join(ROOT, "tests", "scenarios", "drift.yaml"))
    if proc.returncode != 0:
        failures.append(f"with localization: exit {proc.returncode}: {proc.stderr}")
        return
    execution = json.load(open(os.path.join(out, "summary.json")))["execution"]
    if execution["localizations"] < 4 or execution["max_belief_error_after_m"] > 0.01:
        failures.append(f"{execution['localizations']} localizations, the belief within "
                        f"{execution['max_belief_error_after_m']:.4f} m after them")
    if execution["max_belief_error_before_m"] < 0.02:
        failures.append(f"the drift drifted only {execution['max_belief_error_before_m']:.4f} m")
    for tag, table in TABLE_II.items():
        p = places(out)[tag]
        if p["table"] != table or not 0 <= p.get("slot_error_m", -1) < 0.01:
            failures.append(f"{tag} on {p['table']}, {p.get('slot_error_m')} m from its slot")
    out = os.path.join(tmp, "drift-off")
    proc = restock_run(restock, out, "--scenario", os.path.join(ROOT, "tests", "scenarios", "drift_no_localization.yaml"))
    worst = max((p.get("slot_error_m", 1.0) for p in final_state(out)["products"]), default=0)
    if worst < 0.05:
        failures.append(f"without localization the worst placement is {worst:.4f} m off: the drift shows nothing")


@case("restock look: one annotated view from a waypoint, the products seen listed")
def look(failures, restock, tmp):
    png = os.path.join(tmp, "look.png")
    proc = subprocess.run([restock, "look", "--out", png], capture_output=True, text=True, timeout=120)
    if proc.returncode != 0:
        failures.append(f"exit {proc.returncode}: {proc.stderr}")
        return
    if not os.path.isfile(png) or open(png, "rb").read(8) != b"\x89PNG\r\n\x1a\n":
        failures.append("no PNG written")
    for tag in TABLE_II:
        if not re.search(rf"^\s+{tag}\s+stock_table\s+\d\s.*\syes\s+\d\.\d\s*$", proc.stdout, re.M):
            failures.append(f"{tag} not listed as seen on the stock table: {proc.stdout}")
    proc = subprocess.run([restock, "look", "--waypoint", "nowhere", "--out", png], capture_output=True, text=True)
    if proc.returncode != 2 or "unknown waypoint 'nowhere'" not in proc.stderr:
        failures.append(f"unknown waypoint: exit {proc.returncode}: {proc.stderr}")


@case("bad robot and world files get a clear error and exit 1")
def bad_files(failures, restock, tmp):
    store = store_copy(tmp, "badrobot", lambda w: w + "robot_model: {file: no_such_robot.urdf}\n")
    proc = restock_run(restock, os.path.join(tmp, "badrobot-out"), store=store)
    if proc.returncode != 1 or "no_such_robot.urdf" not in proc.stderr:
        failures.append(f"missing robot file: exit {proc.returncode}: {proc.stderr}")
    store = store_copy(tmp, "far", lambda w: w.replace(
        "{name: shelf_table,        kind: shelf,        waypoint: wp_table_4, label: Shelf table}",
        "{name: shelf_table, kind: shelf, waypoint: wp_table_4, label: Shelf table, pose: {x: -3.5, y: 1.0, yaw: 3.14159}}"))
    proc = restock_run(restock, os.path.join(tmp, "far-out"), store=store)
    if proc.returncode != 1 or not re.search(r"table 'shelf_table': its farthest slot is \d\.\d\d m from waypoint "
                                             r"'wp_table_4', beyond the arm's reach of \d\.\d\d m", proc.stderr):
        failures.append(f"table out of reach: exit {proc.returncode}: {proc.stderr}")
    store = store_copy(tmp, "badgeom", lambda w: w + "geometry: {product_size: -1}\n")
    proc = restock_run(restock, os.path.join(tmp, "badgeom-out"), store=store)
    if proc.returncode != 1 or "'product_size' of 'geometry' must be positive" not in proc.stderr:
        failures.append(f"negative product size: exit {proc.returncode}: {proc.stderr}")


def main():
    restock = os.path.abspath(sys.argv[1])
    tmp = tempfile.mkdtemp(prefix="restock-sim-test-")
    try:
        for fn in (seed, weighing, two_robots, full_table, missing, unlisted, look_around, occluded, drift, look,
                   bad_files):
            fn(restock, tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    failed = 0
    for name, failures in results:
        print(("PASS " if not failures else "FAIL ") + name)
        for f in failures:
            print("     " + f)
        failed += bool(failures)
    print(f"sim: {len(results) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
