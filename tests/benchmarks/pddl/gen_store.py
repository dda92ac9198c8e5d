#!/usr/bin/env python3
"""Writes a store folder of N products (classes drawn from the catalogue, a third of them light)
and R robots, laid out like rules/default_store/, for planning benchmarks at scale.

    gen_store.py N R OUTDIR
    restock plan --query 'store_in(P, T)' --store OUTDIR --write-problem problem.pddl --first

The problem for the clean domain is written by restock from the store's knowledge, durations and
capacities included ((travel-time ?from ?to), (pick-time), (place-time), (free-slots ?t)). Table
tops here are 12 m x 10 m: 12,000 slots each (product 0.06 m, gap 0.04 m), so 10,000 products
fit on the stock table and none is unplaceable ("table full").
"""
import os
import random
import shutil
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
CLASSES = {"yoghurt": 1.0, "milk": 1.0, "butter": 0.25, "cheese": 0.5, "hagelslag": 0.5, "jam": 0.45,
           "pasta": 0.5, "rice": 1.0, "coffee": 0.25, "cereal": 0.375}
TABLE_TOP = "depth: 12.0, width: 10.0"


def main():
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    n, robots, out = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    shutil.copytree(os.path.join(ROOT, "rules", "default_store"), out, dirs_exist_ok=True)
    manifest = open(os.path.join(out, "store.yaml")).read()
    manifest = manifest.replace("[../../ontology]", "[%s]" % os.path.join(ROOT, "ontology"))
    manifest = manifest.replace("rules: [..]", "rules: [%s]" % os.path.join(ROOT, "rules"))
    open(os.path.join(out, "store.yaml"), "w").write(manifest)
    world = open(os.path.join(out, "world.yaml")).read()
    for label in ["Stock table", "Refrigerator table", "Bin table", "Shelf table"]:
        world = world.replace("label: %s}" % label, "label: %s, %s}" % (label, TABLE_TOP))
    world = world.replace("  - {name: robot1, start: wp0}",
                          "\n".join("  - {name: robot%d, start: wp0}" % (i + 1) for i in range(robots)))
    open(os.path.join(out, "world.yaml"), "w").write(world)
    rng = random.Random(n * 10 + robots)
    rows = ["tag\tclass\tweight_kg"]
    for i in range(n):
        cls = rng.choice(sorted(CLASSES))
        weight = CLASSES[cls] * (rng.uniform(0.3, 0.8) if i % 3 == 0 else rng.uniform(0.98, 1.02))
        rows.append("april_tag_cube_%d\t%s\t%.3f" % (100 + i, cls, weight))
    open(os.path.join(out, "products.tsv"), "w").write("\n".join(rows) + "\n")


if __name__ == "__main__":
    main()
