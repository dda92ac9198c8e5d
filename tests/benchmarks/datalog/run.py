#!/usr/bin/env python3
"""Datalog performance benchmark: restock's engine against Soufflé and clingo, side by side.

For each case PROGRAM:INSTANCE it generates the graph INSTANCE with the shared
gen_graphs.py (once, cached under --work), runs

    restock reason -j N SHARED/PROGRAM.dl -F WORK/INSTANCE
    SOUFFLE/PROGRAM-compiled -j N -F WORK/INSTANCE          (when present)
    SOUFFLE/souffle -j N -F WORK/INSTANCE SHARED/PROGRAM.dl  (when present)
    clingo SHARED/PROGRAM.lp WORK/INSTANCE/edge.lp

and compares the derived tuple counts (the `.printsize` lines of restock and
Soufflé, clingo's `size(PROGRAM,N)`, the published reference counts). Per run
it measures wall time, CPU time (user+sys of the child and anything it waited
for, from os.wait4) and peak RSS (ru_maxrss). With --repeat N the runs of the
tools interleave (round 1 of every tool, then round 2, ...) and the median,
min, max and spread (max/min) of N runs are reported. Soufflé is optional:
without it (--no-souffle, or its folder or a binary missing) its columns say
"not available" and the run still succeeds.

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
# Used as one more opinion, and as the only one with --no-clingo --no-souffle.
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
# Against Soufflé's compiled programs, on the cases where one ran.
TARGET_SOUFFLE_CPU_RATIO = 1.0  # restock CPU / Soufflé compiled CPU, at most
TARGET_SOUFFLE_RSS_RATIO = 1.2  # restock peak RSS / Soufflé compiled peak RSS, at most
TARGET_SPREAD = 1.2             # restock CPU max / min over the runs, below
SPREAD_MIN_REPEAT = 5           # the spread target is checked from this many runs on
SPREAD_NOTE_REPEAT = 3          # below this many runs the spread says little

# (key in the results, label in the output), in the order the runs of a round go.
TOOLS = [("restock", "restock"), ("souffle_compiled", "Soufflé compiled"),
         ("souffle_interpreter", "Soufflé interpreter"), ("clingo", "clingo")]
TOOL_LABEL = dict(TOOLS, restock_jobs="restock (--compare-jobs)")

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


def eqrel_case(restock, work, timeout, run_dir, jobs):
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
        cmd = [restock, "reason", "-j", str(jobs), str(folder / (name + ".dl")), "-F", str(folder)]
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


def min_or_none(values):
    values = [v for v in values if v is not None]
    return min(values) if values else None


def max_or_none(values):
    values = [v for v in values if v is not None]
    return max(values) if values else None


def spread_of(values):
    """max / min of two or more values; None for fewer, or a zero minimum."""
    values = [v for v in values if v is not None]
    if len(values) < 2 or min(values) <= 0:
        return None
    return max(values) / min(values)


class ToolRuns:
    """The runs of one tool on one case. run_once is called once per round, so that
    the rounds interleave the tools; after a failed run the tool is not run again."""

    def __init__(self, key, cmd, program, regex, ok_codes):
        self.key, self.label = key, TOOL_LABEL[key]
        self.cmd, self.program, self.regex, self.ok_codes = cmd, program, regex, ok_codes
        self.runs = []
        self.counts = set()
        self.error = None

    def run_once(self, i, repeat, timeout, cwd):
        log(f"  {self.label} run {i + 1}/{repeat}: {' '.join(self.cmd)}")
        r = run_measured(self.cmd, timeout, cwd)
        sizes = parse_sizes(self.regex, r["stdout"]) or parse_sizes(self.regex, r["stderr"])
        count = pick_count(sizes, self.program)
        run = {k: r[k] for k in ("rc", "timed_out", "wall", "cpu", "user", "sys", "maxrss_kb")}
        run["sizes"] = sizes
        self.runs.append(run)
        if r["timed_out"]:
            self.error = f"timeout after {timeout:g} s"
        elif r["rc"] not in self.ok_codes:
            self.error = f"exit code {r['rc']}"
        elif count is None:
            self.error = f"no tuple count for '{self.program}' in output"
        if self.error:
            log(f"  {self.label} FAILED: {self.error}")
            detail = (r["stderr"] + r["stdout"]).strip()
            if detail:
                log(tail(detail))
            return
        log(f"    {count} tuples, wall {r['wall']:.2f} s, CPU {r['cpu']:.2f} s, "
            f"peak {r['maxrss_kb'] / 1024:.0f} MB")
        self.counts.add(count)

    def summary(self):
        """dict with command, runs, error, count and the median / min / max / spread figures."""
        error = self.error
        if not error and len(self.counts) > 1:
            error = f"tuple count differs between runs: {sorted(self.counts)}"
        ok = error is None
        wall = [r["wall"] for r in self.runs] if ok else []
        cpu = [r["cpu"] for r in self.runs] if ok else []
        peak_mb = [r["maxrss_kb"] / 1024 for r in self.runs] if ok else []
        return {
            "command": self.cmd,
            "available": True,
            "runs": self.runs,
            "runs_ok": len(self.runs) - (1 if self.error else 0),
            "error": error,
            "count": next(iter(self.counts)) if ok else None,
            "wall": median_or_none(wall),
            "wall_min": min_or_none(wall),
            "wall_max": max_or_none(wall),
            "cpu": median_or_none(cpu),
            "cpu_min": min_or_none(cpu),
            "cpu_max": max_or_none(cpu),
            "cpu_spread": spread_of(cpu),
            "peak_mb": median_or_none(peak_mb),
            "peak_min_mb": min_or_none(peak_mb),
            "peak_max_mb": max_or_none(peak_mb),
        }


def unavailable_tool(reason):
    """The result of a tool that is not there (Soufflé): its cells say "not available"."""
    return {"command": None, "available": False, "reason": reason, "runs": [], "runs_ok": 0, "error": None,
            "count": None, "wall": None, "wall_min": None, "wall_max": None, "cpu": None,
            "cpu_min": None, "cpu_max": None, "cpu_spread": None, "peak_mb": None,
            "peak_min_mb": None, "peak_max_mb": None}


def usable(tool):
    """True for a tool that ran every round and gave a count."""
    return tool is not None and tool["available"] and tool["error"] is None and tool["count"] is not None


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


def probe(cmd, accept):
    """None if cmd starts and exits with a code in accept, else why not."""
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=30, stdin=subprocess.DEVNULL)
    except (OSError, subprocess.SubprocessError) as e:
        return f"{cmd[0]} does not run: {getattr(e, 'strerror', None) or e}"
    if r.returncode in accept:
        return None
    first = (r.stderr or r.stdout).strip().splitlines()
    return f"{cmd[0]} does not run (exit {r.returncode}{': ' + first[0] if first else ''})"


def find_souffle(folder, programs):
    """Soufflé's interpreter and compiled programs in folder.

    Returns (interpreter, compiled, reasons): interpreter is a path or None,
    compiled maps each program to a path or None, reasons maps "interpreter" and
    each program without a binary to why it is not available."""
    reasons = {}
    if not folder.is_dir():
        reasons["interpreter"] = f"folder {folder} not found"
        for prog in programs:
            reasons[prog] = reasons["interpreter"]
        return None, {prog: None for prog in programs}, reasons

    def check(path, cmd, accept):
        if not path.is_file():
            return None, f"{path} not found"
        if not os.access(path, os.X_OK):
            return None, f"{path} is not executable"
        why = probe(cmd, accept)
        return (None, why) if why else (str(path), None)

    interp = folder / "souffle"
    interpreter, why = check(interp, [str(interp), "--version"], {0})
    if why:
        reasons["interpreter"] = why
    compiled = {}
    for prog in programs:
        # A compiled program prints its usage and exits 1 on -h; 126 / 127 / a signal mean it cannot run.
        binary = folder / f"{prog}-compiled"
        compiled[prog], why = check(binary, [str(binary), "-h"], {0, 1})
        if why:
            reasons[prog] = why
    return interpreter, compiled, reasons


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
        description="Datalog benchmark: restock reason vs Soufflé and clingo on tc / sg graph programs.")
    ap.add_argument("--restock", default=str(PROJECT_ROOT / "build" / "restock"),
                    help="restock binary (default: PROJECT/build/restock)")
    ap.add_argument("--clingo", default="clingo", help="clingo binary (default: clingo on PATH)")
    ap.add_argument("--shared", default=os.environ.get(
                        "RESTOCK_SHARED", str(PROJECT_ROOT.parent / "shared" / "benchmarks" / "datalog")),
                    help="folder with gen_graphs.py and the *.dl / *.lp programs "
                         "(default: $RESTOCK_SHARED or PROJECT/../shared/benchmarks/datalog)")
    ap.add_argument("--souffle-dir", metavar="DIR",
                    help="Soufflé's interpreter 'souffle' and compiled programs PROGRAM-compiled "
                         "(default: SHARED/souffle); missing ones are reported as not available")
    ap.add_argument("--no-souffle", action="store_true", help="do not run Soufflé")
    ap.add_argument("--work", default=os.path.join(tempfile.gettempdir(),
                                                   f"restock-datalog-bench-{os.getuid()}"),
                    help="where graphs are generated and kept between invocations")
    ap.add_argument("--cases", default=DEFAULT_CASES,
                    help=f"comma list of PROGRAM:INSTANCE (default: {DEFAULT_CASES})")
    ap.add_argument("--large", action="store_true", help="also run " + ",".join(LARGE_CASES))
    ap.add_argument("--repeat", type=int, default=1,
                    help="runs per tool and case, interleaved; median, min, max and spread are reported "
                         f"(spread needs >= {SPREAD_NOTE_REPEAT}, its target >= {SPREAD_MIN_REPEAT}; default 1)")
    ap.add_argument("--compare-jobs", type=int, default=None, metavar="N",
                    help="also run restock with -j N, interleaved with the other runs, and report its "
                         "wall time against restock's own at --jobs (e.g. --compare-jobs 2)")
    ap.add_argument("--jobs", type=int, default=1, metavar="N",
                    help="threads: passed as -j N to restock and Soufflé (default 1; clingo runs one)")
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
        if args.jobs < 1:
            raise SetupError("--jobs must be at least 1")
        if args.compare_jobs is not None and (args.compare_jobs < 1 or args.compare_jobs == args.jobs):
            raise SetupError(f"--compare-jobs must be at least 1 and differ from --jobs ({args.jobs})")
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

    programs = sorted({prog for prog, _ in cases})
    souffle_dir = Path(args.souffle_dir).resolve() if args.souffle_dir else shared / "souffle"
    if args.no_souffle:
        souffle, souffle_compiled, souffle_missing = None, {}, {}
    else:
        souffle, souffle_compiled, souffle_missing = find_souffle(souffle_dir, programs)
        for what in ["interpreter"] + programs:
            if what in souffle_missing:
                name = "Soufflé interpreter" if what == "interpreter" else f"Soufflé compiled {what}"
                log(f"{name}: not available ({souffle_missing[what]})")
    if args.repeat < SPREAD_NOTE_REPEAT:
        log(f"note: {spread_note(args.repeat)}")

    run_dir = work / "run"   # cwd of the children, so stray output files land here
    run_dir.mkdir(exist_ok=True)
    floor_mb = launcher_floor_kb(run_dir) / 1024
    log(f"peak RSS floor of this launcher: {floor_mb:.1f} MB (peaks at or below it are upper bounds)")

    jobs = ["-j", str(args.jobs)]
    results = []
    for prog, inst in cases:
        graph = work / inst
        dl = str(shared / (prog + ".dl"))
        log(f"{prog} on {inst}")
        res = {"program": prog, "instance": inst, "reference_count": REFERENCE_COUNTS.get((prog, inst))}
        benches = [ToolRuns("restock", [restock, "reason"] + jobs + [dl, "-F", str(graph)],
                            prog, PRINTSIZE_RE, {0})]
        if args.compare_jobs is not None:
            benches.append(ToolRuns("restock_jobs", [restock, "reason", "-j", str(args.compare_jobs), dl,
                                                     "-F", str(graph)], prog, PRINTSIZE_RE, {0}))
        res["souffle_compiled"] = res["souffle_interpreter"] = res["clingo"] = None
        if not args.no_souffle:
            if souffle_compiled.get(prog):
                benches.append(ToolRuns("souffle_compiled", [souffle_compiled[prog]] + jobs + ["-F", str(graph)],
                                        prog, PRINTSIZE_RE, {0}))
            else:
                res["souffle_compiled"] = unavailable_tool(souffle_missing[prog])
            if souffle:
                benches.append(ToolRuns("souffle_interpreter", [souffle] + jobs + ["-F", str(graph), dl],
                                        prog, PRINTSIZE_RE, {0}))
            else:
                res["souffle_interpreter"] = unavailable_tool(souffle_missing["interpreter"])
        if clingo:
            benches.append(ToolRuns("clingo", [clingo, str(shared / (prog + ".lp")), str(graph / "edge.lp")],
                                    prog, CLINGO_SIZE_RE, CLINGO_OK_CODES))
        # Round i runs every tool once, so drift of the machine over the rounds affects all alike.
        for i in range(args.repeat):
            for b in benches:
                if b.error is None:
                    b.run_once(i, args.repeat, args.timeout, run_dir)
        for b in benches:
            res[b.key] = b.summary()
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
        "souffle_dir": None if args.no_souffle else str(souffle_dir),
        "souffle_interpreter": souffle,
        "souffle_compiled": souffle_compiled,
        "souffle_not_available": souffle_missing,
        "jobs": args.jobs,
        "compare_jobs": args.compare_jobs,
        "shared": str(shared),
        "work": str(work),
        "repeat": args.repeat,
        "timeout": args.timeout,
        "rss_floor_mb": round(floor_mb, 1),
    }
    targets = evaluate_targets(results, args.repeat, args.no_souffle)
    eqrel = eqrel_case(restock, work, args.timeout, run_dir, args.jobs) if args.eqrel else None
    if eqrel:
        meta["eqrel"] = eqrel

    jobs_table = render_jobs(results, meta)
    print(render_text(results, meta))
    if jobs_table:
        print()
        print(jobs_table)
    if eqrel:
        print(render_eqrel(eqrel))
    print()
    print(render_targets(targets))
    if args.markdown:
        print()
        print(render_markdown(results, meta))
        if jobs_table:
            print()
            print(render_jobs(results, meta, markdown=True))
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
    """Fills agree / ratios / bytes per tuple / ok / problem."""
    rs, sc, cl = res["restock"], res["souffle_compiled"], res["clingo"]
    for key, _ in TOOLS:
        tool = res[key]
        if tool is not None:
            tool["peak_at_floor"] = tool["peak_mb"] is not None and tool["peak_mb"] <= floor_mb * 1.05
    opinions = {}
    for key, label in TOOLS:
        if res[key] is not None and res[key]["count"] is not None:
            opinions[label] = res[key]["count"]
    if res["reference_count"] is not None:
        opinions["reference"] = res["reference_count"]
    # Agreement needs at least two opinions.
    res["agree"] = len(set(opinions.values())) == 1 if len(opinions) > 1 else None
    res["cpu_ratio"] = (cl["cpu"] / rs["cpu"]) if (usable(cl) and usable(rs) and rs["cpu"]) else None
    both = usable(rs) and usable(sc)
    res["souffle_cpu_ratio"] = rs["cpu"] / sc["cpu"] if both and sc["cpu"] else None
    res["souffle_rss_ratio"] = rs["peak_mb"] / sc["peak_mb"] if both and sc["peak_mb"] else None
    res["souffle_rss_at_floor"] = both and (rs["peak_at_floor"] or sc["peak_at_floor"])
    res["restock_bytes_per_tuple"] = (rs["peak_mb"] * 1024 * 1024 / rs["count"]
                                      if rs["count"] else None)
    res["clingo_bytes_per_tuple"] = (cl["peak_mb"] * 1024 * 1024 / cl["count"]
                                     if cl and cl["count"] else None)
    problems = []
    for key, label in TOOLS:
        if res[key] is not None and res[key]["error"]:
            problems.append(f"{label}: {res[key]['error']}")
    if res["agree"] is False:
        problems.append("tuple counts disagree: " + ", ".join(f"{k} {v}" for k, v in opinions.items()))
    res["ok"] = not problems
    res["problem"] = "; ".join(problems) or None


def evaluate_targets(results, repeat, no_souffle):
    checks = []
    not_checked = []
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
        sc = r["souffle_compiled"]
        if r["souffle_cpu_ratio"] is not None:
            v = r["souffle_cpu_ratio"]
            checks.append({"case": name,
                           "target": f"restock CPU / Soufflé compiled CPU <= {TARGET_SOUFFLE_CPU_RATIO:g}",
                           "value": round(v, 2), "met": v <= TARGET_SOUFFLE_CPU_RATIO})
        if r["souffle_rss_ratio"] is not None:
            v = r["souffle_rss_ratio"]
            approx = " (a peak at the launcher floor: approximate)" if r["souffle_rss_at_floor"] else ""
            checks.append({"case": name,
                           "target": f"restock peak RSS / Soufflé compiled peak RSS <= "
                                     f"{TARGET_SOUFFLE_RSS_RATIO:g}{approx}",
                           "value": round(v, 2), "met": v <= TARGET_SOUFFLE_RSS_RATIO})
        if usable(sc) and usable(r["restock"]):
            spread = r["restock"]["cpu_spread"]
            if repeat >= SPREAD_MIN_REPEAT and spread is not None:
                checks.append({"case": name, "target": f"restock CPU spread (max/min) < {TARGET_SPREAD:g}",
                               "value": round(spread, 2), "met": spread < TARGET_SPREAD})
        elif sc is not None and not sc["available"]:
            not_checked.append(f"{name}: Soufflé targets (Soufflé compiled not available)")
    if no_souffle and results:
        not_checked.append("Soufflé targets (--no-souffle)")
    elif repeat < SPREAD_MIN_REPEAT and any(usable(r["souffle_compiled"]) for r in results):
        not_checked.append(f"restock CPU spread < {TARGET_SPREAD:g} (needs --repeat >= {SPREAD_MIN_REPEAT})")
    for prog, inst in TARGET_MUST_COMPLETE:
        r = next((r for r in results if (r["program"], r["instance"]) == (prog, inst)), None)
        if r is not None:
            done = r["restock"]["error"] is None and r["agree"] is not False
            checks.append({"case": f"{prog}:{inst}", "target": "restock completes with the right count",
                           "value": "yes" if done else (r["restock"]["error"] or "wrong count"), "met": done})
    not_run = [f"{p}:{i}" for p, i in TARGET_MUST_COMPLETE
               if not any((r["program"], r["instance"]) == (p, i) for r in results)]
    return {"checks": checks, "not_checked": not_checked, "not_run": not_run,
            "met": all(c["met"] for c in checks) and not not_run}


# --------------------------------------------------------------------------- rendering

COLUMNS = ["program", "instance", "tuples restock", "agree",
           "restock CPU s", "restock spread", "restock peak MB", "restock B/tuple",
           "Soufflé comp. CPU s", "Soufflé comp. spread", "Soufflé comp. peak MB",
           "Soufflé interp. CPU s", "clingo CPU s",
           "restock/Soufflé comp. CPU", "restock/Soufflé comp. RSS", "clingo/restock CPU"]

DETAIL_COLUMNS = ["program", "instance", "tool", "runs", "tuples", "CPU median s", "CPU min s",
                  "CPU max s", "spread", "wall median s", "peak MB"]

NOT_AVAILABLE = "not available"


def fmt(v, spec, missing="-"):
    return missing if v is None else format(v, spec)


def peak(tool, value, spec):
    """A memory figure; '<=' marks one that sits at the launcher floor (an upper bound)."""
    text = fmt(value, spec)
    return "<=" + text if value is not None and tool.get("peak_at_floor") else text


def figure(tool, value, spec):
    """A tool's figure: '-' not run, 'not available', 'FAILED' / 'timeout', or the value."""
    if tool is None:
        return "-"
    if not tool["available"]:
        return NOT_AVAILABLE
    if tool["error"]:
        return "timeout" if tool["error"].startswith("timeout") else "FAILED"
    return fmt(value, spec)


def ratio(v):
    return (fmt(v, ".2f") + "x") if v is not None else "-"


def row_cells(r):
    rs, sc, si, cl = (r[key] for key, _ in TOOLS)
    agree = {True: "yes", False: "NO", None: "-"}[r["agree"]]
    rss = ratio(r["souffle_rss_ratio"])
    if r["souffle_rss_ratio"] is not None and r["souffle_rss_at_floor"]:
        rss = "~" + rss
    return [
        r["program"], r["instance"], figure(rs, rs["count"], ","), agree,
        figure(rs, rs["cpu"], ".2f"), figure(rs, rs["cpu_spread"], ".2f"),
        peak(rs, rs["peak_mb"], ".0f") if usable(rs) else figure(rs, None, ".0f"),
        peak(rs, r["restock_bytes_per_tuple"], ".1f"),
        figure(sc, sc and sc["cpu"], ".2f"), figure(sc, sc and sc["cpu_spread"], ".2f"),
        peak(sc, sc["peak_mb"], ".0f") if usable(sc) else figure(sc, None, ".0f"),
        figure(si, si and si["cpu"], ".2f"), figure(cl, cl and cl["cpu"], ".2f"),
        ratio(r["souffle_cpu_ratio"]), rss, ratio(r["cpu_ratio"]),
    ]


def detail_rows(results, repeat):
    rows = []
    for r in results:
        for key, label in TOOLS:
            t = r[key]
            if t is None:
                continue
            if not t["available"]:
                rows.append([r["program"], r["instance"], label, "-", NOT_AVAILABLE] + ["-"] * 6)
                continue
            rows.append([
                r["program"], r["instance"], label, f"{t['runs_ok']}/{repeat}",
                figure(t, t["count"], ","), fmt(t["cpu"], ".2f"), fmt(t["cpu_min"], ".2f"),
                fmt(t["cpu_max"], ".2f"), fmt(t["cpu_spread"], ".2f"), fmt(t["wall"], ".2f"),
                peak(t, t["peak_mb"], ".0f"),
            ])
    return rows


def header_line(meta):
    runs = f"median of {meta['repeat']} interleaved runs" if meta["repeat"] > 1 else "single runs"
    return (f"-j {meta['jobs']} for restock and Soufflé (clingo: one thread); {runs}; "
            f"CPU = user+sys; spread = max/min CPU over the runs")


def notes(results, meta):
    lines = []
    if meta["repeat"] < SPREAD_NOTE_REPEAT:
        lines.append("note: " + spread_note(meta["repeat"]))
    reasons = meta["souffle_not_available"]
    if "interpreter" in reasons:
        lines.append(f"Soufflé interpreter not available: {reasons['interpreter']}")
    for prog in sorted({r["program"] for r in results}):
        if prog in reasons:
            lines.append(f"Soufflé compiled {prog} not available: {reasons[prog]}")
    return lines


def spread_note(repeat):
    return (f"--repeat {repeat}: the spread (max/min CPU over the runs) needs --repeat >= {SPREAD_NOTE_REPEAT} "
            f"to mean something, and its target is checked from --repeat {SPREAD_MIN_REPEAT} on")


def plain_table(columns, rows, left):
    rows = [columns] + rows
    widths = [max(len(row[i]) for row in rows) for i in range(len(columns))]
    lines = []
    for n, row in enumerate(rows):
        cells = [c.ljust(w) if i < left else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))]
        lines.append("  ".join(cells).rstrip())
        if n == 0:
            lines.append("  ".join("-" * w for w in widths))
    return lines


def render_jobs(results, meta, markdown=False):
    """With --compare-jobs: restock at --jobs against restock at --compare-jobs, wall and CPU."""
    n = meta.get("compare_jobs")
    if n is None:
        return ""
    j = meta["jobs"]
    cols = ["program", "instance", f"-j {j} wall s", f"-j {n} wall s", f"-j {n} wall spread",
            f"-j {n} CPU s", f"-j {n} peak MB", f"-j {j} wall / -j {n} wall", "agree"]
    rows = []
    for r in results:
        a, b = r["restock"], r.get("restock_jobs")
        if not usable(a) or not usable(b):
            rows.append([r["program"], r["instance"]] + ["-"] * 6 + ["-"])
            continue
        spread = b["wall_max"] / b["wall_min"] if b["wall_min"] else None
        rows.append([r["program"], r["instance"], fmt(a["wall"], ".2f"), fmt(b["wall"], ".2f"),
                     fmt(spread, ".2f"), fmt(b["cpu"], ".2f"), fmt(b["peak_mb"], ".0f"),
                     ratio(a["wall"] / b["wall"] if b["wall"] else None),
                     "yes" if a["count"] == b["count"] else "NO"])
    title = f"restock -j {j} against -j {n} (median wall time of the interleaved runs)"
    if markdown:
        return "\n".join([title + ".", ""] + markdown_table(cols, rows, 2, centre=("agree",)))
    return "\n".join([title] + plain_table(cols, rows, 2))


def render_text(results, meta):
    lines = [header_line(meta)]
    lines += plain_table(COLUMNS, [row_cells(r) for r in results], 2)
    lines.append("")
    lines += plain_table(DETAIL_COLUMNS, detail_rows(results, meta["repeat"]), 3)
    lines += notes(results, meta)
    for r in results:
        if r["problem"]:
            lines.append(f"! {r['program']}:{r['instance']}: {r['problem']}")
    return "\n".join(lines)


def render_targets(targets):
    lines = ["targets:"]
    for c in targets["checks"]:
        lines.append(f"  [{'ok' if c['met'] else 'MISSED'}] {c['case']}: {c['target']} (got {c['value']})")
    for text in targets["not_checked"]:
        lines.append(f"  [not checked] {text}")
    for name in targets["not_run"]:
        lines.append(f"  [not run] {name}: restock completes (use --large)")
    lines.append("  all met" if targets["met"] else "  not all met")
    return "\n".join(lines)


def markdown_table(columns, rows, left, centre=()):
    align = ["---" if i < left else (":---:" if columns[i] in centre else "---:") for i in range(len(columns))]
    lines = ["| " + " | ".join(columns) + " |", "|" + "|".join(align) + "|"]
    for row in rows:
        lines.append("| " + " | ".join(row) + " |")
    return lines


def render_markdown(results, meta):
    lines = [header_line(meta) + ".", ""]
    lines += markdown_table(COLUMNS, [row_cells(r) for r in results], 2, centre=("agree",))
    lines.append("")
    lines += markdown_table(DETAIL_COLUMNS, detail_rows(results, meta["repeat"]), 3)
    note = (f"{meta['date']}, {meta['host']}, {meta['cpus']} CPUs; "
            f"{meta['clingo_version'] or 'clingo not run'}; "
            f"Soufflé {'from ' + meta['souffle_dir'] if meta['souffle_dir'] else 'not run'}; "
            f"{'median of ' + str(meta['repeat']) + ' runs' if meta['repeat'] > 1 else 'single runs'}; "
            f"CPU = user+sys, peak = max RSS (MB = 2^20 bytes; launcher floor {meta['rss_floor_mb']} MB).")
    lines += ["", note]
    for text in notes(results, meta):
        lines.append(f"- {text}")
    for r in results:
        if r["problem"]:
            lines.append(f"- **{r['program']}:{r['instance']}**: {r['problem']}")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
