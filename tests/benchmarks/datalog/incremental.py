#!/usr/bin/env python3
"""Incremental update benchmark: single-edge asserts and retracts against evaluation from scratch.

For each case PROGRAM:INSTANCE it generates the graph (deterministic, as the shared
gen_graphs.py does, cached under --work), runs incremental_bench on it and prints, for inserts
and retracts, the median and 95th percentile update time (add or retract one fact, then
evaluate with change tracking on, as the REPL's :assert and :retract do), the median number of
facts changed, and the from-scratch time (fresh engine: read the facts, evaluate) with the ratio
scratch / median update.

Exit status: 0 all cases ran and the incremental results agree with evaluation from scratch;
1 a case failed or disagreed; 2 setup error. See README.md in this folder.
"""
import argparse
import json
import os
import random
import statistics
import subprocess
import sys
from pathlib import Path

SCRIPT_DIR = Path(__file__).resolve().parent
PROJECT_ROOT = SCRIPT_DIR.parent.parent.parent

# tc over a random graph: rand-N-M is M distinct random edges over N nodes, seed 42, no self
# loops (the shared gen_graphs.py's generator). rand-300-1000 derives 82,638 tc tuples,
# rand-1k-5k 986,046. chain-N is the path 0 -> 1 -> ... -> N-1: there retracting an edge removes
# many paths, and a new edge backwards makes a cycle of many more (the cost per changed fact).
TC = """.decl edge(x:number, y:number)
.input edge
.decl tc(x:number, y:number)
tc(x, y) :- edge(x, y).
tc(x, y) :- tc(x, z), edge(z, y).
"""

# Reachability with negation and aggregates above it: strata over a changing recursive relation.
REACH = """.decl edge(x:number, y:number)
.input edge
.decl node(x:number)
.decl tc(x:number, y:number)
.decl unreachable(x:number, y:number)
.decl reach_count(x:number, n:number)
node(x) :- edge(x, _).
node(y) :- edge(_, y).
tc(x, y) :- edge(x, y).
tc(x, y) :- tc(x, z), edge(z, y).
unreachable(x, y) :- node(x), node(y), !tc(x, y).
reach_count(x, n) :- node(x), n = count : { tc(x, _) }.
"""

PROGRAMS = {"tc": TC, "reach": REACH}
DEFAULT_CASES = "tc:rand-300-1000,reach:rand-300-1000,tc:rand-1k-5k,tc:chain-200"


def rand_graph(n, m, seed=42):
    rng = random.Random(seed)
    seen = set()
    edges = []
    while len(edges) < m:
        x = rng.randrange(n)
        y = rng.randrange(n)
        if x == y or (x, y) in seen:
            continue
        seen.add((x, y))
        edges.append((x, y))
    return edges


def parse_instance(name):
    """(nodes, edge list) of rand-N-M or chain-N."""

    def num(s):
        return int(s[:-1]) * 1000 if s.endswith("k") else int(s)

    parts = name.split("-")
    try:
        if len(parts) == 3 and parts[0] == "rand":
            return num(parts[1]), lambda: rand_graph(num(parts[1]), num(parts[2]))
        if len(parts) == 2 and parts[0] == "chain":
            n = num(parts[1])
            return n, lambda: [(i, i + 1) for i in range(n - 1)]
    except ValueError:
        pass
    raise ValueError(f"unknown instance '{name}' (expected rand-N-M or chain-N, e.g. rand-300-1000)")


def prepare(work, program, instance):
    nodes, edges = parse_instance(instance)
    d = work / instance
    facts = d / "edge.facts"
    if not facts.exists():
        d.mkdir(parents=True, exist_ok=True)
        tmp = d / "edge.facts.tmp"
        with open(tmp, "w") as f:
            f.writelines(f"{x}\t{y}\n" for x, y in edges())
        os.replace(tmp, facts)
    dl = work / f"{program}.dl"
    dl.write_text(PROGRAMS[program])
    return dl, d, nodes


def percentile(values, p):
    s = sorted(values)
    if not s:
        return float("nan")
    k = (len(s) - 1) * p / 100.0
    lo = int(k)
    hi = min(lo + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (k - lo)


def fmt_ms(v):
    if v < 0.1:
        return f"{v * 1000:.0f} us"
    if v < 10:
        return f"{v:.2f} ms"
    return f"{v:.0f} ms"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bench", default=str(PROJECT_ROOT / "build" / "tests" / "incremental_bench"),
                    help="the incremental_bench binary")
    ap.add_argument("--work", default=f"/tmp/restock-incremental-bench-{os.getuid()}")
    ap.add_argument("--cases", default=DEFAULT_CASES, help="comma list of PROGRAM:INSTANCE (programs: tc, reach)")
    ap.add_argument("--ops", type=int, default=100,
                    help="rounds per case; each round times 2 inserts and 2 retracts")
    ap.add_argument("--scratch", type=int, default=3, help="from-scratch runs per case (median)")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--markdown", action="store_true", help="print the table as markdown")
    ap.add_argument("--json", help="also write the raw figures here")
    args = ap.parse_args()

    bench = Path(args.bench)
    if not bench.exists():
        print(f"incremental_bench not found at {bench} (build the target incremental_bench)", file=sys.stderr)
        return 2
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    rows, raw, status = [], {}, 0
    for case in args.cases.split(","):
        program, _, instance = case.partition(":")
        if program not in PROGRAMS:
            print(f"unknown program '{program}' in case '{case}'", file=sys.stderr)
            return 2
        try:
            dl, facts, nodes = prepare(work, program, instance)
        except ValueError as e:
            print(e, file=sys.stderr)
            return 2
        print(f"{case}: running {args.ops} rounds ...", file=sys.stderr, flush=True)
        proc = subprocess.run([str(bench), str(dl), str(facts), "edge", str(nodes), "--ops", str(args.ops),
                               "--scratch", str(args.scratch), "--seed", str(args.seed)],
                              capture_output=True, text=True)
        if proc.returncode not in (0, 1) or not proc.stdout.strip():
            print(f"{case}: incremental_bench failed ({proc.returncode})\n{proc.stderr}", file=sys.stderr)
            status = 1
            continue
        r = json.loads(proc.stdout)
        raw[case] = r
        if not r["agrees"]:
            print(f"{case}: the incremental result differs from evaluation from scratch", file=sys.stderr)
            status = 1
        scratch = statistics.median(r["scratch_ms"])
        for kind in ("insert", "retract"):
            ms = [s[0] for s in r[kind]]
            ch = [s[1] for s in r[kind]]
            med = statistics.median(ms)
            quiet = [s[0] for s in r[kind] if s[1] <= 1]
            # In proportion to what changes: time per changed fact, over the updates that change many.
            per_fact = [s[0] * 1000 / s[1] for s in r[kind] if s[1] >= 10]
            rows.append({
                "case": case, "tuples": r["tuples"], "op": kind, "n": len(ms), "median_ms": med,
                "p95_ms": percentile(ms, 95), "max_ms": max(ms), "changes": statistics.median(ch),
                "quiet_median_ms": statistics.median(quiet) if quiet else None, "quiet_n": len(quiet),
                "us_per_fact": statistics.median(per_fact) if per_fact else None, "many_n": len(per_fact),
                "max_changes": max(ch),
                "scratch_ms": scratch, "ratio": scratch / med if med > 0 else float("inf"),
                "agrees": r["agrees"],
            })

    head = ["case", "tuples", "update", "n", "median", "p95", "max", "facts changed (median, max)",
            "median, the fact alone changed (n)", "per fact changed, >= 10 changed (n)", "from scratch",
            "scratch / median"]
    table = []
    for x in rows:
        quiet = f"{fmt_ms(x['quiet_median_ms'])} ({x['quiet_n']})" if x["quiet_median_ms"] is not None else "-"
        many = f"{x['us_per_fact']:.1f} us ({x['many_n']})" if x["us_per_fact"] is not None else "-"
        table.append([x["case"], f"{x['tuples']:,}", x["op"], str(x["n"]), fmt_ms(x["median_ms"]),
                      fmt_ms(x["p95_ms"]), fmt_ms(x["max_ms"]), f"{x['changes']:g}, {x['max_changes']}", quiet,
                      many, fmt_ms(x["scratch_ms"]), f"{x['ratio']:,.0f}x"])
    if args.markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for t in table:
            print("| " + " | ".join(t) + " |")
    else:
        widths = [max(len(h), *(len(t[i]) for t in table)) if table else len(h) for i, h in enumerate(head)]
        print("  ".join(h.ljust(w) for h, w in zip(head, widths)))
        for t in table:
            print("  ".join(c.ljust(w) for c, w in zip(t, widths)))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": rows, "raw": raw}, f, indent=1)
    return status


if __name__ == "__main__":
    sys.exit(main())
