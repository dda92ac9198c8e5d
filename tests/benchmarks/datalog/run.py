#!/usr/bin/env python3
"""Datalog performance benchmark: restock's engine against clingo, side by side.

For each case PROGRAM:INSTANCE it generates the graph INSTANCE with the shared
gen_graphs.py (once, cached under --work), runs

    restock reason SHARED/PROGRAM.dl -F WORK/INSTANCE
    clingo SHARED/PROGRAM.lp WORK/INSTANCE/edge.lp

and compares the derived tuple counts (restock's `.printsize` lines against
clingo's `size(PROGRAM,N)`). Per run it measures wall time, CPU time (user+sys
of the child and anything it waited for, from os.wait4) and peak RSS
(ru_maxrss). With --repeat N the medians of N runs are reported.

Exit status: 0 all runs succeeded and all counts agree; 1 a run failed, timed
out or counts disagree; 2 setup error (missing binary, bad option);
3 (only with --check-targets) the performance targets are not met.
See README.md in this folder.
"""
import argparse
import datetime
import json
import os
import platform
import re
import select
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SCRIPT_DIR = Path(__file__).resolve().parent
PROJECT_ROOT = SCRIPT_DIR.parent.parent.parent

DEFAULT_CASES = "tc:chain-2000,tc:rand-1k-5k,sg:btree-10,sg:rand-1k-5k"
LARGE_CASES = ["tc:rand-5k-20k"]

# Tuple counts published with the shared reference benchmark (its README).
# Used as a third opinion, and as the only one with --no-clingo.
REFERENCE_COUNTS = {
    ("tc", "chain-1000"): 499500,
    ("tc", "chain-2000"): 1999000,
    ("tc", "rand-1k-5k"): 986046,
    ("tc", "rand-5k-20k"): 24137526,
    ("sg", "rand-1k-5k"): 990038,
    ("sg", "rand-5k-20k"): 24206518,
    ("sg", "btree-10"): 1398101,
}

# Targets for the engine (see README.md).
TARGET_CPU_RATIO = 4.0          # clingo CPU / restock CPU, at least
TARGET_BYTES_PER_TUPLE = 40.0   # restock peak RSS / derived tuples, at most
TARGET_MUST_COMPLETE = [("tc", "rand-5k-20k")]

CLINGO_OK_CODES = {10, 30}      # 10 = satisfiable, 30 = satisfiable + search space exhausted

INSTANCE_RE = re.compile(r"^(chain-\d+|rand-\d+k?-\d+k?|btree-\d+)$")


class SetupError(Exception):
    pass


def log(msg):
    print(msg, file=sys.stderr, flush=True)


# --------------------------------------------------------------------------- running children

def run_measured(cmd, timeout, cwd):
    """Runs cmd, returns dict(rc, wall, cpu, maxrss_kb, stdout, stderr, timed_out).

    Uses os.wait4 on the child's pid so the rusage is that of this child only
    (including descendants it reaped itself). The child gets its own process
    group, which is killed on timeout.

    Linux counts the memory image a process had before exec in its ru_maxrss,
    so a child's peak RSS is never reported below what the forked copy of this
    script occupied (see launcher_floor_kb). preexec_fn makes subprocess use
    fork() rather than vfork(): the forked copy holds only this script's
    anonymous pages, a lower floor than vfork's (the whole parent peak).
    """
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=out, stderr=err, stdin=subprocess.DEVNULL,
                                cwd=cwd, preexec_fn=os.setsid)
        timed_out = False
        try:
            timed_out = not wait_exit(proc.pid, timeout)
            if timed_out:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            _, status, ru = os.wait4(proc.pid, 0)
        except BaseException:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
                os.wait4(proc.pid, 0)
            except (ProcessLookupError, ChildProcessError):
                pass
            proc.returncode = -9
            raise
        wall = time.perf_counter() - t0
        rc = os.waitstatus_to_exitcode(status)
        proc.returncode = rc  # already reaped; keep Popen from waiting again
        out.seek(0)
        err.seek(0)
        return {
            "rc": rc,
            "timed_out": timed_out,
            "wall": wall,
            "cpu": ru.ru_utime + ru.ru_stime,
            "user": ru.ru_utime,
            "sys": ru.ru_stime,
            "maxrss_kb": ru.ru_maxrss,  # Linux: kilobytes
            "stdout": out.read().decode(errors="replace"),
            "stderr": err.read().decode(errors="replace"),
        }


def launcher_floor_kb(cwd):
    """Peak RSS reported for a trivial child: the lower bound of every peak measured here."""
    true = shutil.which("true") or "/bin/true"
    return max(run_measured([true], 30, cwd)["maxrss_kb"] for _ in range(3))


def wait_exit(pid, timeout):
    """Blocks until pid has exited (without reaping it) or timeout; True if it exited."""
    if hasattr(os, "pidfd_open"):
        try:
            fd = os.pidfd_open(pid)
        except OSError:
            fd = None
        if fd is not None:
            try:
                ready, _, _ = select.select([fd], [], [], timeout)
                return bool(ready)
            finally:
                os.close(fd)
    # Fallback: poll with waitid(WNOWAIT) so that the child stays unreaped.
    deadline = time.monotonic() + timeout
    delay = 0.001
    while True:
        info = os.waitid(os.P_PID, pid, os.WEXITED | os.WNOHANG | os.WNOWAIT)
        if info is not None:
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(delay)
        delay = min(delay * 2, 0.05)


def tail(text, lines=8):
    rows = text.strip().splitlines()
    return "\n".join("    " + r for r in rows[-lines:])


# --------------------------------------------------------------------------- output parsing

PRINTSIZE_RE = re.compile(r"^\s*([A-Za-z_][\w.]*)\t\s*(\d+)\s*$", re.M)
CLINGO_SIZE_RE = re.compile(r"\bsize\(\s*([A-Za-z_]\w*)\s*,\s*(\d+)\s*\)")


def parse_sizes(regex, text):
    return {name: int(n) for name, n in regex.findall(text)}


def pick_count(sizes, program):
    if program in sizes:
        return sizes[program]
    if len(sizes) == 1:
        return next(iter(sizes.values()))
    return None


# --------------------------------------------------------------------------- graphs

def load_known_instances(gen):
    """Instance names gen_graphs.py knows, or None if it cannot be read."""
    try:
        import importlib.util
        spec = importlib.util.spec_from_file_location("restock_bench_gen_graphs", gen)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return set(mod.INSTANCES)
    except Exception:
        return None


def ensure_graphs(gen, work, names):
    work.mkdir(parents=True, exist_ok=True)
    missing = [n for n in names
               if not ((work / n / "edge.facts").is_file() and (work / n / "edge.lp").is_file())]
    if not missing:
        return
    log(f"generating {', '.join(missing)} in {work}")
    # Generate into a scratch folder, then move into place, so an interrupted
    # generation never leaves a half-written instance that looks complete.
    scratch = Path(tempfile.mkdtemp(prefix=".gen-", dir=work))
    try:
        r = subprocess.run([sys.executable, str(gen), str(scratch)] + missing,
                           capture_output=True, text=True)
        if r.returncode != 0:
            raise SetupError(f"gen_graphs.py failed (exit {r.returncode}):\n{tail(r.stderr + r.stdout)}")
        for line in r.stdout.strip().splitlines():
            log("  " + line)
        for n in missing:
            dest = work / n
            if dest.exists():
                shutil.rmtree(dest)
            os.replace(scratch / n, dest)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


# --------------------------------------------------------------------------- eqrel case

EQREL_ELEMENTS = 1_000_000
EQREL_CLASSES = 1_000

EQREL_BASE = """.decl e(x: number, y: number)
.input e
.printsize e
"""
EQREL_PROGRAM = EQREL_BASE + """.decl eq(x: number, y: number) eqrel
eq(X, Y) :- e(X, Y).
.decl class_root(x: number)
class_root(X) :- e(X, _), X < %d, eq(X, X).
.printsize eq
.printsize class_root
""" % EQREL_CLASSES


def eqrel_case(restock, work, timeout, run_dir):
    """An equivalence of EQREL_ELEMENTS elements closing into EQREL_CLASSES classes: element i
    is paired with i + EQREL_CLASSES (about 10^6 pairs), so the closure has
    EQREL_CLASSES * (EQREL_ELEMENTS / EQREL_CLASSES)^2 = 10^9 pairs. Memory per element is the peak
    RSS of the run with the eqrel minus that of the same input without it, over the elements."""
    folder = work / "eqrel-1m-1k"
    facts = folder / "e.facts"
    if not facts.is_file():
        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / "e.facts.tmp"
        with open(tmp, "w") as f:
            for i in range(EQREL_ELEMENTS - EQREL_CLASSES):
                f.write(f"{i}\t{i + EQREL_CLASSES}\n")
        os.replace(tmp, facts)
    (folder / "base.dl").write_text(EQREL_BASE)
    (folder / "eqrel.dl").write_text(EQREL_PROGRAM)
    per_class = EQREL_ELEMENTS // EQREL_CLASSES
    expected = {"e": EQREL_ELEMENTS - EQREL_CLASSES, "eq": EQREL_CLASSES * per_class * per_class,
                "class_root": EQREL_CLASSES}
    runs = {}
    for name in ("base", "eqrel"):
        cmd = [restock, "reason", str(folder / (name + ".dl")), "-F", str(folder)]
        log(f"  restock eqrel case ({name}): {' '.join(cmd)}")
        runs[name] = run_measured(cmd, timeout, run_dir)
    r = runs["eqrel"]
    sizes = parse_sizes(PRINTSIZE_RE, r["stdout"])
    ok = r["rc"] == 0 and not r["timed_out"] and all(sizes.get(k) == v for k, v in expected.items())
    extra_kb = r["maxrss_kb"] - runs["base"]["maxrss_kb"]
    return {
        "elements": EQREL_ELEMENTS, "classes": EQREL_CLASSES, "pairs_in": expected["e"],
        "closure_pairs": sizes.get("eq"), "expected_closure_pairs": expected["eq"], "ok": ok,
        "wall": r["wall"], "cpu": r["cpu"], "maxrss_mb": r["maxrss_kb"] / 1024,
        "base_maxrss_mb": runs["base"]["maxrss_kb"] / 1024,
        "bytes_per_element": extra_kb * 1024 / EQREL_ELEMENTS,
    }


def render_eqrel(e):
    return (f"eqrel: {e['elements']} elements, {e['pairs_in']} pairs in, {e['classes']} classes, "
            f"closure {e['closure_pairs']} pairs (expected {e['expected_closure_pairs']}): "
            f"{'ok' if e['ok'] else 'WRONG'}; wall {e['wall']:.2f} s, CPU {e['cpu']:.2f} s, "
            f"peak RSS {e['maxrss_mb']:.1f} MB ({e['base_maxrss_mb']:.1f} MB without the eqrel), "
            f"{e['bytes_per_element']:.1f} bytes per element")


# --------------------------------------------------------------------------- benchmark

def median_or_none(values):
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def bench_tool(tool, cmd, program, repeat, timeout, cwd, regex, ok_codes):
    """Runs one tool `repeat` times. Returns dict with runs, medians, count, error."""
    runs = []
    counts = set()
    error = None
    for i in range(repeat):
        log(f"  {tool} run {i + 1}/{repeat}: {' '.join(cmd)}")
        r = run_measured(cmd, timeout, cwd)
        sizes = parse_sizes(regex, r["stdout"]) or parse_sizes(regex, r["stderr"])
        count = pick_count(sizes, program)
        run = {k: r[k] for k in ("rc", "timed_out", "wall", "cpu", "user", "sys", "maxrss_kb")}
        run["sizes"] = sizes
        runs.append(run)
        if r["timed_out"]:
            error = f"timeout after {timeout:g} s"
        elif r["rc"] not in ok_codes:
            error = f"exit code {r['rc']}"
        elif count is None:
            error = f"no tuple count for '{program}' in output"
        if error:
            log(f"  {tool} FAILED: {error}")
            detail = (r["stderr"] + r["stdout"]).strip()
            if detail:
                log(tail(detail))
            break
        log(f"    {count} tuples, wall {r['wall']:.2f} s, CPU {r['cpu']:.2f} s, "
            f"peak {r['maxrss_kb'] / 1024:.0f} MB")
        counts.add(count)
    if not error and len(counts) > 1:
        error = f"tuple count differs between runs: {sorted(counts)}"
    ok = error is None
    return {
        "command": cmd,
        "runs": runs,
        "error": error,
        "count": next(iter(counts)) if ok else None,
        "wall": median_or_none([r["wall"] for r in runs]) if ok else None,
        "cpu": median_or_none([r["cpu"] for r in runs]) if ok else None,
        "peak_mb": median_or_none([r["maxrss_kb"] / 1024 for r in runs]) if ok else None,
    }


def tool_version(cmd):
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=30)
        first = (r.stdout or r.stderr).strip().splitlines()
        return first[0] if first else None
    except (OSError, subprocess.SubprocessError):
        return None


def resolve_executable(path, what, hint):
    p = shutil.which(path) if os.sep not in path else (path if os.access(path, os.X_OK) else None)
    if not p:
        state = "is not executable" if os.path.isfile(path) else "not found"
        raise SetupError(f"{what} {state}: {path}\n  {hint}")
    return os.path.abspath(p)


def parse_cases(text, large):
    cases = []
    for item in [c.strip() for c in text.split(",") if c.strip()] + (LARGE_CASES if large else []):
        if item.count(":") != 1:
            raise SetupError(f"bad case '{item}': expected PROGRAM:INSTANCE, e.g. tc:chain-2000")
        prog, inst = item.split(":")
        if (prog, inst) not in cases:
            cases.append((prog, inst))
    if not cases:
        raise SetupError("no cases given")
    return cases


def main(argv=None):
    ap = argparse.ArgumentParser(
        description="Datalog benchmark: restock reason vs clingo on tc / sg graph programs.")
    ap.add_argument("--restock", default=str(PROJECT_ROOT / "build" / "restock"),
                    help="restock binary (default: PROJECT/build/restock)")
    ap.add_argument("--clingo", default="clingo", help="clingo binary (default: clingo on PATH)")
    ap.add_argument("--shared", default=os.environ.get(
                        "RESTOCK_SHARED", str(PROJECT_ROOT.parent / "shared" / "benchmarks" / "datalog")),
                    help="folder with gen_graphs.py and the *.dl / *.lp programs "
                         "(default: $RESTOCK_SHARED or PROJECT/../shared/benchmarks/datalog)")
    ap.add_argument("--work", default=os.path.join(tempfile.gettempdir(),
                                                   f"restock-datalog-bench-{os.getuid()}"),
                    help="where graphs are generated and kept between invocations")
    ap.add_argument("--cases", default=DEFAULT_CASES,
                    help=f"comma list of PROGRAM:INSTANCE (default: {DEFAULT_CASES})")
    ap.add_argument("--large", action="store_true", help="also run " + ",".join(LARGE_CASES))
    ap.add_argument("--repeat", type=int, default=1, help="runs per tool and case; medians are reported")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per child run (default 600)")
    ap.add_argument("--no-clingo", action="store_true", help="do not run clingo")
    ap.add_argument("--json", metavar="FILE", help="also write machine-readable results to FILE")
    ap.add_argument("--markdown", action="store_true", help="also print the table as markdown")
    ap.add_argument("--eqrel", action="store_true",
                    help="also run the eqrel case (10^6 pairs closing into 10^3 classes; restock only)")
    ap.add_argument("--check-targets", action="store_true",
                    help="exit 3 if the performance targets in README.md are not met")
    args = ap.parse_args(argv)

    try:
        if args.repeat < 1:
            raise SetupError("--repeat must be at least 1")
        if args.timeout <= 0:
            raise SetupError("--timeout must be positive")
        cases = parse_cases(args.cases, args.large)
        shared = Path(args.shared).resolve()
        gen = shared / "gen_graphs.py"
        if not gen.is_file():
            raise SetupError(f"{gen} not found: pass --shared DIR or set RESTOCK_SHARED")
        known = load_known_instances(gen)
        for prog, inst in cases:
            for ext in (".dl",) + (() if args.no_clingo else (".lp",)):
                if not (shared / (prog + ext)).is_file():
                    raise SetupError(f"program {shared / (prog + ext)} not found (case {prog}:{inst})")
            if known is not None and inst not in known:
                raise SetupError(f"unknown instance '{inst}'; gen_graphs.py knows: {', '.join(sorted(known))}")
            if known is None and not INSTANCE_RE.match(inst):
                raise SetupError(f"unknown instance '{inst}'")
        restock = resolve_executable(
            args.restock, "restock binary",
            "build it first (./setup.sh, or cmake --build build) or pass --restock PATH")
        clingo = None
        if not args.no_clingo:
            clingo = resolve_executable(
                args.clingo, "clingo",
                "install it (Debian package 'gringo', see ./setup.sh), pass --clingo PATH, "
                "or run with --no-clingo")
        work = Path(args.work).resolve()
        ensure_graphs(gen, work, sorted({inst for _, inst in cases}))
    except SetupError as e:
        log(f"error: {e}")
        return 2

    run_dir = work / "run"   # cwd of the children, so stray output files land here
    run_dir.mkdir(exist_ok=True)
    floor_mb = launcher_floor_kb(run_dir) / 1024
    log(f"peak RSS floor of this launcher: {floor_mb:.1f} MB (peaks at or below it are upper bounds)")

    results = []
    for prog, inst in cases:
        graph = work / inst
        log(f"{prog} on {inst}")
        res = {"program": prog, "instance": inst, "reference_count": REFERENCE_COUNTS.get((prog, inst))}
        res["restock"] = bench_tool("restock", [restock, "reason", str(shared / (prog + ".dl")), "-F", str(graph)],
                                    prog, args.repeat, args.timeout, run_dir, PRINTSIZE_RE, {0})
        if clingo:
            res["clingo"] = bench_tool("clingo", [clingo, str(shared / (prog + ".lp")), str(graph / "edge.lp")],
                                       prog, args.repeat, args.timeout, run_dir, CLINGO_SIZE_RE,
                                       CLINGO_OK_CODES)
        else:
            res["clingo"] = None
        finish_case(res, floor_mb)
        results.append(res)

    meta = {
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "host": platform.node(),
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
        "restock": restock,
        "clingo": clingo,
        "clingo_version": tool_version([clingo, "--version"]) if clingo else None,
        "shared": str(shared),
        "work": str(work),
        "repeat": args.repeat,
        "timeout": args.timeout,
        "rss_floor_mb": round(floor_mb, 1),
    }
    targets = evaluate_targets(results)
    eqrel = eqrel_case(restock, work, args.timeout, run_dir) if args.eqrel else None
    if eqrel:
        meta["eqrel"] = eqrel

    print(render_text(results))
    if eqrel:
        print(render_eqrel(eqrel))
    print()
    print(render_targets(targets))
    if args.markdown:
        print()
        print(render_markdown(results, meta))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"meta": meta, "results": results, "targets": targets}, f, indent=2)
            f.write("\n")
        log(f"wrote {args.json}")

    failed = [r for r in results if not r["ok"]]
    if eqrel and not eqrel["ok"]:
        log("FAILED: the eqrel case")
        return 1
    if failed:
        log("FAILED: " + ", ".join(f"{r['program']}:{r['instance']} ({r['problem']})" for r in failed))
        return 1
    if args.check_targets and not targets["met"]:
        log("performance targets not met")
        return 3
    return 0


def finish_case(res, floor_mb):
    """Fills agree / ratio / bytes per tuple / ok / problem."""
    rs, cl = res["restock"], res["clingo"]
    for tool in (rs, cl):
        if tool is not None:
            tool["peak_at_floor"] = tool["peak_mb"] is not None and tool["peak_mb"] <= floor_mb * 1.05
    opinions = {}
    if rs["count"] is not None:
        opinions["restock"] = rs["count"]
    if cl and cl["count"] is not None:
        opinions["clingo"] = cl["count"]
    if res["reference_count"] is not None:
        opinions["reference"] = res["reference_count"]
    # Agreement needs restock's count and at least one other opinion.
    if "restock" in opinions and len(opinions) > 1:
        res["agree"] = len(set(opinions.values())) == 1
    else:
        res["agree"] = None
    res["cpu_ratio"] = (cl["cpu"] / rs["cpu"]) if (cl and cl["cpu"] is not None and rs["cpu"]) else None
    res["restock_bytes_per_tuple"] = (rs["peak_mb"] * 1024 * 1024 / rs["count"]
                                      if rs["count"] else None)
    res["clingo_bytes_per_tuple"] = (cl["peak_mb"] * 1024 * 1024 / cl["count"]
                                     if cl and cl["count"] else None)
    problems = []
    if rs["error"]:
        problems.append("restock: " + rs["error"])
    if cl and cl["error"]:
        problems.append("clingo: " + cl["error"])
    if res["agree"] is False:
        problems.append("tuple counts disagree: " + ", ".join(f"{k} {v}" for k, v in opinions.items()))
    res["ok"] = not problems
    res["problem"] = "; ".join(problems) or None


def evaluate_targets(results):
    checks = []
    for r in results:
        name = f"{r['program']}:{r['instance']}"
        if r["agree"] is False:
            continue  # wrong answers do not count as fast
        if r["cpu_ratio"] is not None:
            checks.append({"case": name, "target": f"clingo CPU / restock CPU >= {TARGET_CPU_RATIO:g}",
                           "value": round(r["cpu_ratio"], 2), "met": r["cpu_ratio"] >= TARGET_CPU_RATIO})
        if r["restock_bytes_per_tuple"] is not None:
            b = r["restock_bytes_per_tuple"]
            bound = " (upper bound: peak at launcher floor)" if r["restock"].get("peak_at_floor") else ""
            checks.append({"case": name, "target": f"restock bytes per tuple <= {TARGET_BYTES_PER_TUPLE:g}{bound}",
                           "value": round(b, 1), "met": b <= TARGET_BYTES_PER_TUPLE})
    for prog, inst in TARGET_MUST_COMPLETE:
        r = next((r for r in results if (r["program"], r["instance"]) == (prog, inst)), None)
        if r is not None:
            done = r["restock"]["error"] is None and r["agree"] is not False
            checks.append({"case": f"{prog}:{inst}", "target": "restock completes with the right count",
                           "value": "yes" if done else (r["restock"]["error"] or "wrong count"), "met": done})
    not_run = [f"{p}:{i}" for p, i in TARGET_MUST_COMPLETE
               if not any((r["program"], r["instance"]) == (p, i) for r in results)]
    return {"checks": checks, "not_run": not_run, "met": all(c["met"] for c in checks) and not not_run}


# --------------------------------------------------------------------------- rendering

COLUMNS = ["program", "instance", "tuples restock", "tuples clingo", "agree",
           "restock wall s", "restock CPU s", "restock peak MB", "restock B/tuple",
           "clingo wall s", "clingo CPU s", "clingo peak MB", "clingo/restock CPU"]


def fmt(v, spec, missing="-"):
    return missing if v is None else format(v, spec)


def peak(tool, value, spec):
    """A memory figure; '<=' marks one that sits at the launcher floor (an upper bound)."""
    text = fmt(value, spec)
    return "<=" + text if value is not None and tool.get("peak_at_floor") else text


def row_cells(r):
    rs, cl = r["restock"], r["clingo"]

    def count(tool):
        if tool is None:
            return "-"
        if tool["error"]:
            return "timeout" if tool["error"].startswith("timeout") else "FAILED"
        return f"{tool['count']:,}"

    agree = {True: "yes", False: "NO", None: "-"}[r["agree"]]
    return [
        r["program"], r["instance"], count(rs), count(cl), agree,
        fmt(rs["wall"], ".2f"), fmt(rs["cpu"], ".2f"), peak(rs, rs["peak_mb"], ".0f"),
        peak(rs, r["restock_bytes_per_tuple"], ".1f"),
        fmt(cl and cl["wall"], ".2f"), fmt(cl and cl["cpu"], ".2f"), peak(cl, cl and cl["peak_mb"], ".0f"),
        (fmt(r["cpu_ratio"], ".2f") + "x") if r["cpu_ratio"] is not None else "-",
    ]


def render_text(results):
    rows = [COLUMNS] + [row_cells(r) for r in results]
    widths = [max(len(row[i]) for row in rows) for i in range(len(COLUMNS))]
    lines = []
    for n, row in enumerate(rows):
        cells = [c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))]
        lines.append("  ".join(cells).rstrip())
        if n == 0:
            lines.append("  ".join("-" * w for w in widths))
    for r in results:
        if r["problem"]:
            lines.append(f"! {r['program']}:{r['instance']}: {r['problem']}")
    return "\n".join(lines)


def render_targets(targets):
    lines = ["targets:"]
    for c in targets["checks"]:
        lines.append(f"  [{'ok' if c['met'] else 'MISSED'}] {c['case']}: {c['target']} (got {c['value']})")
    for name in targets["not_run"]:
        lines.append(f"  [not run] {name}: restock completes (use --large)")
    lines.append("  all met" if targets["met"] else "  not all met")
    return "\n".join(lines)


def render_markdown(results, meta):
    lines = ["| " + " | ".join(COLUMNS) + " |",
             "|" + "|".join(["---", "---", "---:", "---:", ":---:"] + ["---:"] * (len(COLUMNS) - 5)) + "|"]
    for r in results:
        lines.append("| " + " | ".join(row_cells(r)) + " |")
    note = (f"{meta['date']}, {meta['host']}, {meta['cpus']} CPUs; "
            f"{meta['clingo_version'] or 'clingo not run'}; "
            f"{'median of ' + str(meta['repeat']) + ' runs' if meta['repeat'] > 1 else 'single runs'}; "
            f"CPU = user+sys, peak = max RSS (MB = 2^20 bytes; launcher floor {meta['rss_floor_mb']} MB).")
    lines += ["", note]
    for r in results:
        if r["problem"]:
            lines.append(f"- **{r['program']}:{r['instance']}**: {r['problem']}")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
