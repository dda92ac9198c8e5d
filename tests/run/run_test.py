#!/usr/bin/env python3
"""End-to-end test of `restock run`: on the default store, and on a store with a fifth table.

Checks the placement table printed, the plan (validated again with `restock validate`), and the
run folder: problem.pddl, domain.pddl, plan.txt, summary.json, gantt.svg (which must parse as XML
and have one bar per plan action).
usage: run_test.py RESTOCK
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
failures = []


def check(condition, message):
    if not condition:
        failures.append(message)
    return condition


def run_store(restock, store, out, expected_rows, expected_goals):
    args = [restock, "run", "--out", out] + (["--store", store] if store else [])
    proc = subprocess.run(args, capture_output=True, text=True, timeout=300)
    name = store or "default"
    if not check(proc.returncode == 0, f"{name}: exit {proc.returncode}\n{proc.stderr}"):
        return
    # The placement table: one line per product with its table and reason.
    for product, table, reason in expected_rows:
        pattern = re.compile(rf"^\s+{re.escape(product)}\s.*\s{re.escape(table)}\s+{re.escape(reason)}\s*$", re.M)
        check(pattern.search(proc.stdout), f"{name}: no placement line for {product} -> {table} ({reason})")
    for f in ("problem.pddl", "domain.pddl", "plan.txt", "summary.json", "gantt.svg"):
        check(os.path.isfile(os.path.join(out, f)), f"{name}: run folder lacks {f}")
    if failures:
        return
    plan_lines = [l for l in open(os.path.join(out, "plan.txt")) if l.strip()]
    val = subprocess.run([restock, "validate", os.path.join(out, "domain.pddl"), os.path.join(out, "problem.pddl"),
                          os.path.join(out, "plan.txt")], capture_output=True, text=True)
    check(val.returncode == 0 and val.stdout.startswith("Plan valid"), f"{name}: plan does not validate: {val.stdout}")
    summary = json.load(open(os.path.join(out, "summary.json")))
    check(summary["plan"]["valid"] is True, f"{name}: summary says the plan is not valid")
    check(len(summary["plan"]["steps"]) == len(plan_lines), f"{name}: summary has {len(summary['plan']['steps'])} steps, plan.txt {len(plan_lines)}")
    check(len(summary["products"]) == len(expected_rows), f"{name}: summary lists {len(summary['products'])} products")
    goals = sorted((p["tag"], p["table"]) for p in summary["products"] if p["planned"])
    check(goals == sorted(expected_goals), f"{name}: planned {goals}, expected {sorted(expected_goals)}")
    # Every goal's place action is in the plan.
    for product, table in expected_goals:
        check(any(f"(place " in l and f" {product} {table} " in l for l in plan_lines), f"{name}: no place of {product} on {table}")
    svg = xml.dom.minidom.parse(os.path.join(out, "gantt.svg"))
    bars = [r for r in svg.getElementsByTagName("rect") if r.getAttribute("class") == "bar"]
    check(len(bars) == len(plan_lines), f"{name}: gantt.svg has {len(bars)} bars for {len(plan_lines)} plan actions")


def main():
    restock = os.path.abspath(sys.argv[1])
    tmp = tempfile.mkdtemp(prefix="restock-run-test-")
    try:
        default_rows = [
            ("april_tag_cube_15", "refrigerator_table", "full and perishable: refrigerated table"),
            ("april_tag_cube_23", "bin_table", "not full: bin"),
            ("april_tag_cube_24", "bin_table", "not full: bin"),
            ("april_tag_cube_8", "shelf_table", "full and not perishable: shelf"),
        ]
        run_store(restock, None, os.path.join(tmp, "default"), default_rows, [(p, t) for p, t, _ in default_rows])
        # A second store: the default one with a fifth table (a freezer) and frozen products.
        store = os.path.join(tmp, "five")
        shutil.copytree(os.path.join(ROOT, "rules", "default_store"), store)
        manifest = open(os.path.join(store, "store.yaml")).read()
        manifest = manifest.replace("[../../ontology]", f"[{os.path.join(ROOT, 'ontology')}]")
        manifest = manifest.replace("rules: [..]", f"rules: [{os.path.join(ROOT, 'rules')}]")
        open(os.path.join(store, "store.yaml"), "w").write(manifest)
        world = open(os.path.join(store, "world.yaml")).read()
        world = world.replace("tables:\n", "  wp_table_5: {x: 0.0, y: 2.0, yaw: 1.5708}\ntables:\n")
        world = world.replace("delivery_table:", "  - {name: freezer_table, kind: freezer, waypoint: wp_table_5, label: Freezer}\ndelivery_table:")
        # peas_1 and pizza_1 would both carry tag 1: the world gives them their own.
        world += "tags: {peas_1: 31, pizza_1: 32}\n"
        open(os.path.join(store, "world.yaml"), "w").write(world)
        with open(os.path.join(store, "products.tsv"), "a") as f:
            f.write("peas_1\tfrozen_peas\t0.75\npizza_1\tfrozen_pizza\t0.1\n")
        five_rows = default_rows + [("peas_1", "freezer_table", "full and frozen: freezer"),
                                    ("pizza_1", "bin_table", "not full: bin")]
        run_store(restock, store, os.path.join(tmp, "five-out"), five_rows, [(p, t) for p, t, _ in five_rows])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if failures:
        print("run: " + "\nrun: ".join(failures))
        print(f"run: 0 passed, {len(failures)} failed")
        return 1
    print("run: 2 passed, 0 failed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
