#!/usr/bin/env python3
"""`restock run` on tags that are not PDDL names: ',', '"', a non-ASCII letter, a byte order mark,
upper case, and one whose PDDL identifier would collide with another tag's.

The problem must use safe, unique PDDL identifiers (listed in its comments) and the plan file must
validate against it; every other output (placements, the plan printed, summary.json, log.txt,
final_state.json, gantt.svg) keeps the tags as the product list writes them, and the simulated robot
brings each product to its table.
usage: names_test.py RESTOCK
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
TAGS = {  # tag -> (class, weight, table)
    "cube,1": ("hagelslag", "0.5", "shelf_table"),
    'cube"2': ("yoghurt", "1.0", "refrigerator_table"),
    "K\u00e4se": ("hagelslag", "0.1", "bin_table"),
    "\ufeffcube_4": ("yoghurt", "0.5", "bin_table"),
    "cube_1": ("hagelslag", "0.5", "shelf_table"),
    "Cube_6": ("yoghurt", "1.0", "refrigerator_table"),
}
PDDL_NAME = re.compile(r"^[a-z][a-z0-9_-]*$")


def main():
    restock = os.path.abspath(sys.argv[1])
    work = tempfile.mkdtemp(prefix="restock-names-")
    failures = []

    def check(condition, message):
        if not condition:
            failures.append(message)

    try:
        with open(os.path.join(work, "store.yaml"), "w", encoding="utf-8") as f:
            f.write(f"name: odd names\nknowledge:\n  ontology: [{ROOT}/ontology]\n  rules: [{ROOT}/rules]\n"
                    f"world: world.yaml\nproducts: products.tsv\n")
        # The default world, and an AprilTag id for each product (YAML double-quoted keys).
        world = open(os.path.join(ROOT, "rules", "default_store", "world.yaml"), encoding="utf-8").read()
        world += "\ntags:\n" + "".join(
            '  "%s": %d\n' % (tag.replace("\\", "\\\\").replace('"', '\\"').replace("\ufeff", "\\uFEFF"), i + 1)
            for i, tag in enumerate(TAGS))
        with open(os.path.join(work, "world.yaml"), "w", encoding="utf-8") as f:
            f.write(world)
        with open(os.path.join(work, "products.tsv"), "w", encoding="utf-8") as f:
            f.write("tag\tclass\tweight_kg\n")
            for tag, (cls, kg, _) in TAGS.items():
                f.write(f"{tag}\t{cls}\t{kg}\n")
        out = os.path.join(work, "out")
        proc = subprocess.run([restock, "run", "--store", work, "--out", out], capture_output=True, text=True,
                              timeout=600)
        check(proc.returncode == 0, f"exit {proc.returncode}\n{proc.stderr}")
        for tag, (_, _, table) in TAGS.items():
            check(re.search(rf"^\s+{re.escape(tag)}\s.*\s{table}\s", proc.stdout, re.M),
                  f"no placement line for {tag!r} -> {table}")
            check(f" {tag} {table} " in proc.stdout, f"the printed plan does not place {tag!r} on {table}")
        problem = open(os.path.join(out, "problem.pddl"), encoding="utf-8").read()
        objects = re.search(r"\(:objects(.*?)\)\s*\(:init", problem, re.S).group(1)
        names = [w for w in objects.split() if w != "-"]
        check(all(PDDL_NAME.match(n) for n in names), f"objects that are not PDDL names: {names}")
        check(len(names) == len(set(names)), f"objects named twice: {names}")
        for tag in TAGS:
            if not PDDL_NAME.match(tag):
                check(f"is '{tag}'" in problem, f"problem.pddl does not say which identifier is {tag!r}")
        val = subprocess.run([restock, "validate", os.path.join(out, "domain.pddl"), os.path.join(out, "problem.pddl"),
                              os.path.join(out, "plan.txt")], capture_output=True, text=True)
        check(val.returncode == 0 and val.stdout.startswith("Plan valid"), f"plan.txt does not validate: {val.stdout}")
        summary = json.load(open(os.path.join(out, "summary.json"), encoding="utf-8"))
        check(sorted(p["tag"] for p in summary["products"]) == sorted(TAGS), f"summary tags: {summary['products']}")
        placed = {s["args"][1]: s["args"][2] for s in summary["plan"]["steps"] if s["action"] == "place"}
        check(placed == {t: v[2] for t, v in TAGS.items()}, f"summary's place steps: {placed}")
        final = json.load(open(os.path.join(out, "final_state.json"), encoding="utf-8"))
        rest = {p["tag"]: p["table"] for p in final["products"]}
        check(rest == {t: v[2] for t, v in TAGS.items()}, f"final state: {rest}")
        log = open(os.path.join(out, "log.txt"), encoding="utf-8").read()
        check('cube"2' in log and "K\u00e4se" in log, "log.txt lacks the tags as written")
        svg = open(os.path.join(out, "gantt.svg"), encoding="utf-8").read()
        xml.dom.minidom.parseString(svg.encode("utf-8"))
        check("K\u00e4se" in svg, "gantt.svg lacks 'K\u00e4se'")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    if failures:
        print("FAIL names_test:\n  " + "\n  ".join(failures))
        sys.exit(1)
    print("ok names_test")


if __name__ == "__main__":
    main()
