#!/usr/bin/env python3
"""Temporal planning benchmark: restock's planner on public PDDL 2.1 problems, beside POPF, OPTIC, TFD.

Suites (see README.md in this folder and the shared README it reads):

  ipc       the first --instances instances of each IPC domain under SHARED/ipc/ (domain.pddl, or
            domains/domain-K.pddl for instance-K)
  features  the six restock-features probes (twins, neg, disj, cond, num, til)
  scaled    the report's restock domain with gen_problem.py N R, N in 4,16,32,64, R in 1,2

For each problem it runs

    restock plan DOMAIN PROBLEM --time-limit S        (plan on stdout, progress on stderr)
    restock validate DOMAIN PROBLEM PLAN              ("Plan valid, makespan X" / "Plan invalid ...")

measuring the planner child's CPU time (user+sys, os.wait4), wall time and peak RSS. The planner is
limited to S CPU seconds by RLIMIT_CPU (plus one second of grace for printing the plan) and to 2 S of
wall time. The reference results of POPF, OPTIC and TFD are parsed from the shared README's tables.

Exit status: 0 when the benchmark ran (whatever the planner did: crashes, time-outs and invalid plans
are shown in the tables); 2 setup error (missing binary or files, bad option).
"""
import argparse
import datetime
import fnmatch
import json
import math
import os
import platform
import re
import resource
import shutil
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

SCRIPT_DIR = Path(__file__).resolve().parent
PROJECT_ROOT = SCRIPT_DIR.parent.parent.parent

FEATURES = ["twins", "neg", "disj", "cond", "num", "til"]
SCALED_N = [4, 16, 32, 64]
SCALED_ROBOTS = [1, 2]
ALL_SUITES = ["ipc", "features", "scaled"]
# Not in the default run: stores generated over the catalogue (gen_store.py), planned from their
# knowledge base as `restock plan --query` does, at delivery sizes.
STORE_SCALE_N = [100, 1000, 10000]
STORE_SCALE_ROBOTS = [1, 2, 3]
KNOWN_SUITES = ALL_SUITES + ["store-scale"]

CPU_GRACE_S = 1          # RLIMIT_CPU soft limit = ceil(S) + this (SIGXCPU), hard limit 2 s later (SIGKILL)
VALIDATE_MIN_TIMEOUT_S = 30

# restock's exit codes (README of the project)
RC_OK, RC_INPUT, RC_USAGE, RC_NO_PLAN, RC_TIMEOUT, RC_INVALID = 0, 1, 2, 4, 5, 6


class SetupError(Exception):
    pass


def log(msg):
    print(msg, file=sys.stderr, flush=True)


# --------------------------------------------------------------------------- reference results

REF_CELL_RE = re.compile(r"^\s*(\d+)\s*\((\d+)\)\s*/\s*(\d+)\s*$")       # "2 (1) / 5"
REF_SCALED_RE = re.compile(r"^\s*([0-9.]+)\s*s\s*,\s*([0-9.]+)\s*$")   # "0.03 s, 120.0"


def markdown_tables(text):
    """All pipe tables of a markdown text: list of (header cells, list of row cells)."""
    tables, cur = [], None
    for line in text.splitlines():
        s = line.strip()
        if s.startswith("|") and s.endswith("|"):
            cells = [c.strip() for c in s[1:-1].split("|")]
            if cur is None:
                cur = (cells, [])
                tables.append(cur)
            elif all(re.fullmatch(r":?-{3,}:?", c) for c in cells):
                continue
            else:
                cur[1].append(cells)
        else:
            cur = None
    return tables


def find_table(tables, first_header):
    for header, rows in tables:
        if header and header[0].lower() == first_header:
            return header, rows
    return None, []


def parse_references(readme):
    """Reference results from the shared README (measured with VAL, 60 s CPU, one process at a time).

    Returns dict with
      features: {feature: {planner: text}}                 e.g. {"neg": {"POPF": "no (crash)", ...}}
      scaled:   {(n, robots): {planner: (cpu_s, makespan)}}
      ipc:      {domain: {planner: (solved, valid, run)}}
      ipc_total:{planner: (solved, valid, run)}
    Planners are named POPF, OPTIC, TFD.
    """
    refs = {"features": {}, "scaled": {}, "ipc": {}, "ipc_total": {}, "warnings": []}
    try:
        text = readme.read_text()
    except OSError as e:
        refs["warnings"].append("cannot read reference results: %s" % e)
        return refs
    tables = markdown_tables(text)

    def planner_name(h):
        h = h.lower()
        if "popf" in h:
            return "POPF"
        if "optic" in h:
            return "OPTIC"
        if "tfd" in h or "fast downward" in h:
            return "TFD"
        return None

    header, rows = find_table(tables, "feature")
    for row in rows:
        refs["features"][row[0]] = {planner_name(h): c for h, c in zip(header[1:], row[1:]) if planner_name(h)}
    if not rows:
        refs["warnings"].append("no feature table in %s" % readme)

    header, rows = find_table(tables, "n products")
    for row in rows:
        try:
            n = int(row[0])
        except ValueError:
            continue
        for h, c in zip(header[1:], row[1:]):
            m_r = re.search(r"(\d+)\s*robot", h)
            m = REF_SCALED_RE.match(c)
            if planner_name(h) and m_r and m:
                refs["scaled"].setdefault((n, int(m_r.group(1))), {})[planner_name(h)] = (
                    float(m.group(1)), float(m.group(2)))
    if not rows:
        refs["warnings"].append("no scaled-problem table in %s" % readme)

    header, rows = find_table(tables, "domain")
    for row in rows:
        name = row[0].strip("* ")
        for h, c in zip(header[1:], row[1:]):
            m = REF_CELL_RE.match(c)
            if planner_name(h) and m:
                cell = tuple(int(g) for g in m.groups())
                if name.lower() == "total":
                    refs["ipc_total"][planner_name(h)] = cell
                else:
                    refs["ipc"].setdefault(name, {})[planner_name(h)] = cell
    if not rows:
        refs["warnings"].append("no IPC table in %s" % readme)
    return refs


# --------------------------------------------------------------------------- problems

def instance_number(path):
    m = re.search(r"(\d+)", path.stem)
    return int(m.group(1)) if m else 0


def ipc_problems(shared, globs, count, number_range=None):
    base = shared / "ipc"
    if not base.is_dir():
        raise SetupError("no IPC domains: %s is not a folder" % base)
    out = []
    for d in sorted(p for p in base.iterdir() if p.is_dir()):
        if globs and not any(fnmatch.fnmatch(d.name, g) for g in globs):
            continue
        instances = sorted((d / "instances").glob("instance-*.pddl"), key=instance_number)
        if number_range:
            instances = [i for i in instances if number_range[0] <= instance_number(i) <= number_range[1]]
        else:
            instances = instances[:count]
        for inst in instances:
            k = instance_number(inst)
            dom = d / "domains" / ("domain-%d.pddl" % k)
            if not dom.is_file():
                dom = d / "domain.pddl"
            out.append({"suite": "ipc", "group": d.name, "name": inst.stem,
                        "domain_file": str(dom), "problem_file": str(inst)})
    return out


def feature_problems(shared):
    base = shared / "restock-features"
    out = []
    for f in FEATURES:
        d = base / f
        if not d.is_dir():
            log("warning: no feature probe %s" % d)
            continue
        for inst in sorted((d / "instances").glob("*.pddl"), key=instance_number):
            out.append({"suite": "features", "group": f, "name": inst.stem,
                        "domain_file": str(d / "domain.pddl"), "problem_file": str(inst)})
    return out


def scaled_problems(shared, work):
    base = shared / "restock"
    gen = base / "gen_problem.py"
    if not gen.is_file():
        raise SetupError("no %s" % gen)
    pdir = work / "scaled-problems"
    pdir.mkdir(parents=True, exist_ok=True)
    out = []
    for robots in SCALED_ROBOTS:
        for n in SCALED_N:
            path = pdir / ("restock-%d-r%d.pddl" % (n, robots))
            res = subprocess.run([sys.executable, str(gen), str(n), str(robots)], capture_output=True, text=True)
            if res.returncode != 0:
                raise SetupError("gen_problem.py %d %d failed: %s" % (n, robots, res.stderr.strip()))
            path.write_text(res.stdout)
            out.append({"suite": "scaled", "group": "restock", "name": "N=%d R=%d" % (n, robots),
                        "n": n, "robots": robots, "domain_file": str(base / "domain.pddl"),
                        "problem_file": str(path)})
    return out


def store_scale_problems(work):
    gen = SCRIPT_DIR / "gen_store.py"
    sdir = work / "store-scale"
    sdir.mkdir(parents=True, exist_ok=True)
    out = []
    for n in STORE_SCALE_N:
        for robots in STORE_SCALE_ROBOTS:
            store = sdir / ("store-%d-r%d" % (n, robots))
            if store.exists():
                shutil.rmtree(store)
            res = subprocess.run([sys.executable, str(gen), str(n), str(robots), str(store)], capture_output=True,
                                 text=True)
            if res.returncode != 0:
                raise SetupError("gen_store.py %d %d failed: %s" % (n, robots, res.stderr.strip()))
            out.append({"suite": "store-scale", "group": "store", "name": "N=%d R=%d" % (n, robots), "n": n,
                        "robots": robots, "store_dir": str(store),
                        "domain_file": str(PROJECT_ROOT / "planner" / "domains" / "restock.pddl"),
                        "problem_file": str(store / "problem.pddl")})
    return out


# --------------------------------------------------------------------------- parsing restock's output

GROUNDED_RE = re.compile(r"grounded (\d+) actions \((\d+) lifted\), (\d+) atoms, (\d+) fluents in ([0-9.]+) s")
FOUND_RE = re.compile(r"(plan found|better plan): makespan ([0-9.]+) after ([0-9.]+) s")
SEARCH_RE = re.compile(r"expanded (\d+) states, evaluated (\d+), search ([0-9.]+) s \(first plan ([0-9.]+) s\)")
SEARCHING_RE = re.compile(r"^restock plan: (hill-climbing|best-first|improving|expanded)", re.M)
VALID_RE = re.compile(r"Plan valid, makespan ([0-9.eE+-]+)")
KNOWLEDGE_RE = re.compile(r"knowledge base of store '[^']*': (\d+) goals in ([0-9.]+) s")
BOUND_RE = re.compile(r"makespan bound ([0-9.]+), gap ([0-9.-]+)%")
MEMORY_RE = re.compile(r"bad_alloc|out of memory|cannot allocate|std::length_error", re.I)


def parse_stderr(text):
    info = {"grounded": None, "plans": [], "search": None}
    m = GROUNDED_RE.search(text)
    if m:
        info["grounded"] = {"actions": int(m.group(1)), "lifted": int(m.group(2)), "atoms": int(m.group(3)),
                            "fluents": int(m.group(4)), "seconds": float(m.group(5))}
    for kind, mk, t in FOUND_RE.findall(text):
        info["plans"].append({"makespan": float(mk), "after_s": float(t), "first": kind == "plan found"})
    # restock prints its grounding line before or after the search, depending on the version: a
    # progress line also tells that the search had started.
    info["searching"] = bool(info["grounded"] or info["plans"] or SEARCHING_RE.search(text))
    m = SEARCH_RE.search(text)
    if m:
        info["search"] = {"expanded": int(m.group(1)), "evaluated": int(m.group(2)),
                          "seconds": float(m.group(3)), "first_plan_s": float(m.group(4))}
    m = KNOWLEDGE_RE.search(text)
    info["knowledge"] = {"goals": int(m.group(1)), "seconds": float(m.group(2))} if m else None
    m = BOUND_RE.search(text)
    info["bound"] = {"makespan": float(m.group(1)), "gap_percent": float(m.group(2))} if m else None
    return info


def first_message(text):
    """The most telling line of restock's stderr for a failed run (an error, else the last line)."""
    lines = [l.strip() for l in text.splitlines() if l.strip()]
    for l in lines:
        if re.search(r"error|unsupported|not supported|cannot|terminate|what\(\)|assert", l, re.I):
            return l[:200]
    return lines[-1][:200] if lines else ""


# --------------------------------------------------------------------------- running

def make_preexec(cpu_limit_s, mem_limit_mb):
    soft = int(math.ceil(cpu_limit_s)) + CPU_GRACE_S

    def preexec():
        os.setsid()
        resource.setrlimit(resource.RLIMIT_CPU, (soft, soft + 2))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
        if mem_limit_mb:
            b = int(mem_limit_mb) * 1024 * 1024
            resource.setrlimit(resource.RLIMIT_AS, (b, b))
    return preexec


class Child:
    """One running process: stdout/stderr to files, reaped with os.wait4, killed after a wall timeout."""

    def __init__(self, cmd, out_path, err_path, cpu_limit_s, wall_timeout_s, mem_limit_mb):
        self.cmd = cmd
        self.out_path, self.err_path = out_path, err_path
        with open(out_path, "wb") as out, open(err_path, "wb") as err:
            self.t0 = time.monotonic()
            self.proc = subprocess.Popen(cmd, stdout=out, stderr=err, stdin=subprocess.DEVNULL,
                                         preexec_fn=make_preexec(cpu_limit_s, mem_limit_mb))
        self.deadline = self.t0 + wall_timeout_s
        self.killed_wall = False
        self.result = None

    def poll(self):
        """Returns the result dict once the child has exited, else None (kills it past its deadline)."""
        if self.result is not None:
            return self.result
        pid, status, ru = os.wait4(self.proc.pid, os.WNOHANG)
        if pid == 0:
            if time.monotonic() > self.deadline and not self.killed_wall:
                self.killed_wall = True
                try:
                    os.killpg(self.proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            return None
        wall = time.monotonic() - self.t0
        rc = os.waitstatus_to_exitcode(status)
        self.proc.returncode = rc  # reaped here; keep Popen from waiting again
        try:  # the planner is single-process, but kill any straggler of its group
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        self.result = {"rc": rc, "signal": -rc if rc < 0 else None, "wall_s": wall,
                       "cpu_s": ru.ru_utime + ru.ru_stime, "peak_mb": ru.ru_maxrss / 1024.0,
                       "killed_wall": self.killed_wall}
        return self.result

    def kill(self):
        if self.result is None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            os.wait4(self.proc.pid, 0)
            self.proc.returncode = -9
            self.result = {"rc": -9}


class Job:
    """plan, then validate, for one problem."""

    def __init__(self, problem, args, work):
        self.p = problem
        self.args = args
        slug = re.sub(r"[^A-Za-z0-9_.-]+", "_", "%s__%s__%s" % (problem["suite"], problem["group"], problem["name"]))
        self.base = work / "runs" / slug
        self.phase = "pending"
        self.child = None
        self.record = None

    def start(self):
        a = self.args
        if "store_dir" in self.p:
            cmd = [a.restock, "plan", "--query", "store_in(P, T)", "--store", self.p["store_dir"],
                   "--write-problem", self.p["problem_file"], "--time-limit", "%g" % a.time_limit]
        else:
            cmd = [a.restock, "plan", self.p["domain_file"], self.p["problem_file"], "--time-limit",
                   "%g" % a.time_limit]
        if a.first:
            cmd.append("--first")
        self.child = Child(cmd, self.base.with_suffix(".plan"), self.base.with_suffix(".err"),
                           a.time_limit, a.wall_factor * a.time_limit, a.memory_limit)
        self.phase = "plan"

    def step(self):
        """Advances the job; True when it is done."""
        res = self.child.poll()
        if res is None:
            return False
        if self.phase == "plan":
            self.plan_result = res
            if res["rc"] == RC_OK:
                a = self.args
                cmd = [a.restock, "validate", self.p["domain_file"], self.p["problem_file"],
                       str(self.base.with_suffix(".plan"))]
                vt = max(VALIDATE_MIN_TIMEOUT_S, 2 * a.time_limit)
                self.child = Child(cmd, self.base.with_suffix(".val"), self.base.with_suffix(".valerr"),
                                   vt, vt, a.memory_limit)
                self.phase = "validate"
                return False
            self.finish(None)
            return True
        self.finish(res)
        return True

    def finish(self, val):
        a = self.args
        r = self.plan_result
        err = read_text(self.base.with_suffix(".err"))
        info = parse_stderr(err)
        rec = dict(self.p)
        rec.update({"rc": r["rc"], "signal": r["signal"], "cpu_s": r["cpu_s"], "wall_s": r["wall_s"],
                    "peak_mb": r["peak_mb"], "grounded": info["grounded"], "plans": info["plans"],
                    "search": info["search"], "knowledge": info["knowledge"], "bound": info["bound"],
                    "plan_file": str(self.base.with_suffix(".plan")),
                    "stderr_file": str(self.base.with_suffix(".err")), "message": "",
                    "solved": False, "valid": False, "makespan": None, "validate": None})
        # Time to the first plan: grounding time + the planner's "plan found ... after T s" (its search
        # clock: wall time of a single-threaded process, which is its CPU time when it has a core).
        first = next((x for x in info["plans"] if x["first"]), None)
        g = info["grounded"]["seconds"] if info["grounded"] else 0.0
        k = info["knowledge"]["seconds"] if info["knowledge"] else 0.0
        rec["first_plan_s"] = k + g + first["after_s"] if first else None
        rec["best_planner_makespan"] = info["plans"][-1]["makespan"] if info["plans"] else None
        rec["status"] = classify(r, err, info, a.time_limit)
        if rec["status"] != "solved":
            rec["message"] = first_message(err)
        if r["rc"] == RC_OK:
            rec["solved"] = True
            vtext = read_text(self.base.with_suffix(".val")) + read_text(self.base.with_suffix(".valerr"))
            rec["validate"] = {"rc": val["rc"], "output": vtext[:4000]}
            m = VALID_RE.search(vtext)
            if val["rc"] == 0 and m:
                rec["valid"] = True
                rec["makespan"] = float(m.group(1))
            elif val["rc"] == RC_INVALID:
                rec["status"] = "INVALID"
                rec["message"] = " / ".join(l.strip() for l in vtext.strip().splitlines()[:3])[:300]
            else:
                rec["status"] = "validate failed (%s)" % describe_rc(val)
                rec["message"] = first_message(vtext)
        self.record = rec
        self.phase = "done"


def describe_rc(res):
    if res.get("killed_wall"):
        return "wall time-out"
    if res["rc"] < 0:
        try:
            return signal.Signals(-res["rc"]).name
        except ValueError:
            return "signal %d" % -res["rc"]
    return "exit %d" % res["rc"]


def classify(r, err, info, limit):
    """A short label for the planner run: solved, time-out (...), crash (SIG...), input error, ..."""
    rc = r["rc"]
    # The phase is known when stderr says so: a progress line or the grounding line printed before the
    # search (the current restock prints its grounding line only at the end, so a run killed in the
    # first two seconds of its search cannot be told from one killed while grounding).
    phase = "search" if info["searching"] else "before search?"
    found = next((x for x in info["plans"] if x["first"]), None)
    note = "; plan found at %.1f s, not printed" % found["after_s"] if found else ""
    if rc == RC_OK:
        return "solved"
    if r["killed_wall"]:
        return "time-out (wall %g s, %s%s)" % (2 * limit, phase, note)
    if rc < 0:
        sig = -rc
        if sig in (signal.SIGXCPU, signal.SIGKILL) and r["cpu_s"] >= limit:
            return "time-out (CPU, %s%s)" % (phase, note)
        if MEMORY_RE.search(err):
            return "out of memory (%s)" % phase
        try:
            name = signal.Signals(sig).name
        except ValueError:
            name = "signal %d" % sig
        return "crash (%s, %s)" % (name, phase)
    if MEMORY_RE.search(err):
        return "out of memory (%s)" % phase
    if rc == RC_TIMEOUT:
        return "time-out (%s)" % phase
    if rc == RC_NO_PLAN:
        return "no plan"
    if rc == RC_INPUT:
        return "input error"
    if rc == RC_INVALID:
        return "INVALID (planner's own check)"
    return "exit %d" % rc


def read_text(path):
    try:
        return Path(path).read_text(errors="replace")
    except OSError:
        return ""


def run_all(problems, args, work):
    (work / "runs").mkdir(parents=True, exist_ok=True)
    jobs = [Job(p, args, work) for p in problems]
    pending = list(jobs)
    running = []
    done = 0
    total = len(jobs)
    try:
        while pending or running:
            while pending and len(running) < args.jobs:
                j = pending.pop(0)
                j.start()
                running.append(j)
            progressed = False
            for j in list(running):
                if j.step():
                    running.remove(j)
                    done += 1
                    progressed = True
                    log("[%d/%d] %s %s: %s" % (done, total, j.p["group"], j.p["name"], short_result(j.record)))
            if not progressed:
                time.sleep(0.02)
    except BaseException:
        for j in running:
            if j.child:
                j.child.kill()
        raise
    return [j.record for j in jobs]


def short_result(rec):
    s = rec["status"]
    if rec["valid"]:
        s += ", valid, makespan %g" % rec["makespan"]
    s += ", %.2f s CPU, %.0f MB" % (rec["cpu_s"], rec["peak_mb"])
    if rec["message"] and not rec["valid"]:
        s += " -- " + rec["message"]
    return s


# --------------------------------------------------------------------------- summaries

def median(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else None


def fmt_num(x, digits=2):
    if x is None:
        return "–"
    return "%.*f" % (digits, x)


def ref_cell(cell):
    return "%d (%d) / %d" % cell if cell else "–"


def outcome_counts(recs):
    """'2 time-out (search), 1 input error' for the runs that did not give a valid plan."""
    counts = {}
    for r in recs:
        if not r["valid"]:
            key = re.sub(r"; plan found at [0-9.]+ s, not printed", "; plan found, not printed", r["status"])
            counts[key] = counts.get(key, 0) + 1
    return ", ".join("%d %s" % (n, k) for k, n in sorted(counts.items(), key=lambda kv: -kv[1]))


def group_by(recs, key):
    out = {}
    for r in recs:
        out.setdefault(r[key], []).append(r)
    return out


def ipc_table(recs, refs):
    header = ["domain", "restock solved (valid) / run", "median first plan s", "median CPU s",
              "median makespan", "max peak MB", "failures", "POPF", "OPTIC", "TFD"]
    rows = []
    for dom, rs in group_by(recs, "group").items():
        ok = [r for r in rs if r["valid"]]
        ref = refs["ipc"].get(dom, {})
        rows.append([dom, "%d (%d) / %d" % (sum(r["solved"] for r in rs), len(ok), len(rs)),
                     fmt_num(median([r["first_plan_s"] for r in ok])),
                     fmt_num(median([r["cpu_s"] for r in ok])),
                     fmt_num(median([r["makespan"] for r in ok]), 3),
                     "%.0f" % max(r["peak_mb"] for r in rs),
                     outcome_counts(rs) or "–",
                     ref_cell(ref.get("POPF")), ref_cell(ref.get("OPTIC")), ref_cell(ref.get("TFD"))])
    return header, rows


SIZE_BUCKET = 5  # instances per column of the coverage-by-size table


def ipc_size_table(recs):
    """Valid plans per domain and instance bucket (instance numbers grow with size in the IPC sets)."""
    buckets = sorted(set((instance_number(Path(r["problem_file"])) - 1) // SIZE_BUCKET for r in recs))
    names = ["%d-%d" % (b * SIZE_BUCKET + 1, (b + 1) * SIZE_BUCKET) for b in buckets]
    header = ["domain"] + ["instances " + n for n in names] + ["all"]
    rows = []
    totals = {b: [0, 0] for b in buckets}
    for dom, rs in sorted(group_by(recs, "group").items()):
        row = [dom]
        for b in buckets:
            inb = [r for r in rs if (instance_number(Path(r["problem_file"])) - 1) // SIZE_BUCKET == b]
            v = sum(r["valid"] for r in inb)
            totals[b][0] += v
            totals[b][1] += len(inb)
            row.append("%d / %d" % (v, len(inb)) if inb else "–")
        v = sum(r["valid"] for r in rs)
        row.append("%d / %d" % (v, len(rs)))
        rows.append(row)
    all_v = sum(t[0] for t in totals.values())
    all_n = sum(t[1] for t in totals.values())
    rows.append(["all"] + ["%d / %d" % tuple(totals[b]) for b in buckets] +
                ["%d / %d (%.0f%%)" % (all_v, all_n, 100.0 * all_v / all_n if all_n else 0.0)])
    return header, rows


def ipc_totals(recs, refs):
    """Coverage lines: all domains run, and the domains with reference results."""
    lines = []
    solved = sum(r["solved"] for r in recs)
    valid = sum(r["valid"] for r in recs)
    doms = sorted(set(r["group"] for r in recs))
    lines.append("restock, all %d domains run: %d (%d) / %d" % (len(doms), solved, valid, len(recs)))
    with_ref = [d for d in doms if d in refs["ipc"]]
    if with_ref:
        rr = [r for r in recs if r["group"] in with_ref]
        parts = ["restock %d (%d) / %d" % (sum(r["solved"] for r in rr), sum(r["valid"] for r in rr), len(rr))]
        for planner in ("POPF", "OPTIC", "TFD"):
            cells = [refs["ipc"][d].get(planner) for d in with_ref]
            if all(cells):
                parts.append("%s %s" % (planner, ref_cell(tuple(sum(c[i] for c in cells) for i in range(3)))))
        lines.append("on the %d domains with reference results: %s" % (len(with_ref), ", ".join(parts)))
    if refs["ipc_total"]:
        lines.append("reference totals in the shared README: " + ", ".join(
            "%s %s" % (k, ref_cell(v)) for k, v in refs["ipc_total"].items()))
    return lines


def feature_table(recs, refs):
    header = ["feature", "restock", "makespan", "CPU s", "POPF", "OPTIC", "TFD"]
    rows = []
    for r in recs:
        if r["valid"]:
            verdict = "yes"
        elif r["solved"]:
            verdict = "no (%s)" % r["status"]
        else:
            verdict = "no (%s%s)" % (r["status"], ": " + r["message"] if r["message"] else "")
        ref = refs["features"].get(r["group"], {})
        name = r["group"] if r["name"] == "instance-1" else "%s %s" % (r["group"], r["name"])
        rows.append([name, verdict, fmt_num(r["makespan"], 3), fmt_num(r["cpu_s"]),
                     ref.get("POPF", "–"), ref.get("OPTIC", "–"), ref.get("TFD", "–")])
    return header, rows


def scaled_table(recs, refs):
    header = ["N", "robots", "restock", "first plan s", "s to POPF's makespan", "CPU s", "makespan",
              "POPF CPU s, makespan", "OPTIC CPU s, makespan", "restock vs POPF makespan"]
    rows = []
    for r in sorted(recs, key=lambda r: (r["robots"], r["n"])):
        ref = refs["scaled"].get((r["n"], r["robots"]), {})
        popf = ref.get("POPF")
        optic = ref.get("OPTIC")
        status = "valid" if r["valid"] else r["status"]
        cmp_ = "–"
        if r["valid"] and popf:
            # The reference makespans are given to 0.1: compare at that precision (epsilon gaps of
            # 0.001 per step are not a difference).
            diff = round(r["makespan"], 1) - popf[1]
            if diff > 0.05:
                cmp_ = "**WORSE** (+%.1f)" % diff
            elif diff < -0.05:
                cmp_ = "better (%.1f)" % diff
            else:
                cmp_ = "equal"
        elif popf:
            cmp_ = "no plan"
        # When the planner's progress lines first report a plan as short as POPF's (at 0.1).
        to_popf = None
        if r["valid"] and popf:
            g = r["grounded"]["seconds"] if r.get("grounded") else 0.0
            hit = next((x for x in r.get("plans") or [] if round(x["makespan"], 1) - popf[1] <= 0.05), None)
            to_popf = g + hit["after_s"] if hit else None
        rows.append([str(r["n"]), str(r["robots"]), status, fmt_num(r["first_plan_s"]), fmt_num(to_popf),
                     fmt_num(r["cpu_s"]), fmt_num(r["makespan"], 3),
                     "%.2f s, %.1f" % popf if popf else "–", "%.2f s, %.1f" % optic if optic else "–", cmp_])
    return header, rows


def store_scale_table(recs):
    header = ["products", "robots", "status", "knowledge s", "grounding s", "first plan s", "makespan", "bound",
              "gap %", "CPU s", "peak MB"]
    rows = []
    for r in sorted(recs, key=lambda r: (r["n"], r["robots"])):
        g = r["grounded"]["seconds"] if r.get("grounded") else None
        k = r["knowledge"]["seconds"] if r.get("knowledge") else None
        b = r.get("bound") or {}
        gap = None
        if r["valid"] and b.get("makespan"):
            gap = 100.0 * (r["makespan"] / b["makespan"] - 1.0)
        rows.append([str(r["n"]), str(r["robots"]), "valid" if r["valid"] else r["status"], fmt_num(k), fmt_num(g),
                     fmt_num(r["first_plan_s"]), fmt_num(r["makespan"], 3), fmt_num(b.get("makespan"), 3),
                     fmt_num(gap, 1), fmt_num(r["cpu_s"]), "%.0f" % r["peak_mb"]])
    return header, rows


def failure_lines(recs):
    """One line per run without a valid plan: where, what, and the log file."""
    out = []
    for r in recs:
        if r["valid"]:
            continue
        out.append("%s %s: %s%s [%.1f s CPU, %.0f MB] %s" % (
            r["group"], r["name"], r["status"], " -- " + r["message"] if r["message"] else "",
            r["cpu_s"], r["peak_mb"], r["stderr_file"]))
    return out


def render_text(header, rows):
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows)]
    line = lambda cells: "  ".join(str(c).ljust(w) for c, w in zip(cells, widths)).rstrip()
    return "\n".join([line(header), line(["-" * w for w in widths])] + [line(r) for r in rows])


def render_markdown(header, rows):
    esc = lambda c: str(c).replace("|", "\\|")
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(esc(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def build_report(records, refs, args, meta, markdown):
    render = render_markdown if markdown else render_text
    h = (lambda t: "### " + t) if markdown else (lambda t: "== " + t)
    parts = []
    parts.append("restock %s (%s), %g s CPU per problem%s, -j %d%s, %s" % (
        meta["restock_version"], meta["git"], args.time_limit,
        " (first plans: coverage as with improvement, makespans of the first plan)" if meta.get("first") else "",
        args.jobs,
        "" if args.jobs == 1 else " (reference figures are for one run at a time; this run shared the cores)",
        meta["date"]))
    by_suite = group_by(records, "suite")
    if "features" in by_suite:
        parts += ["", h("Feature probes (solved and valid)"), render(*feature_table(by_suite["features"], refs))]
    if "scaled" in by_suite:
        parts += ["", h("Scaled restock problems (gen_problem.py N R)"), render(*scaled_table(by_suite["scaled"], refs)),
                  "", "first plan s: grounding + the planner's clock at its first plan; s to POPF's makespan: the same "
                  "for the first plan at least as short as POPF's; CPU s: the whole run "
                  "(anytime improvement included); makespan: of the printed (best) plan, from restock validate."]
    if "store-scale" in by_suite:
        parts += ["", h("Stores over the catalogue (gen_store.py N R, restock plan --query 'store_in(P, T)')"),
                  render(*store_scale_table(by_suite["store-scale"])), "",
                  "first plan s: knowledge base + grounding + the search's clock at its first plan (all CPU); "
                  "bound: the store's makespan bound (planner/store_bound.h); gap: makespan over bound; "
                  "CPU s: the whole process, improvement and validation included."]
    if "ipc" in by_suite:
        which = ("instances %s" % args.instance_range) if getattr(args, "instance_range", None) else (
            "first %d instances" % args.instances)
        parts += ["", h("IPC sample (%s per domain)" % which),
                  render(*ipc_table(by_suite["ipc"], refs)), ""]
        tot = ipc_totals(by_suite["ipc"], refs)
        parts += [("- " if markdown else "") + t for t in tot]
        if any(instance_number(Path(r["problem_file"])) > SIZE_BUCKET for r in by_suite["ipc"]):
            parts += ["", h("IPC coverage by instance size (valid plans / run)"), render(*ipc_size_table(by_suite["ipc"]))]
        parts += ["", "Medians over the runs with a valid plan. Reference: POPF, OPTIC, TFD at 60 s CPU, "
                  "checked with VAL (shared README)."]
    touts = [r for r in records if r["status"].startswith("time-out")]
    if touts:
        note = ("", "Time-outs: %d runs, on median %.1f s CPU (%.1f s wall) of the %g s limit: restock's "
                "--time-limit is on CPU time, grounding included%s." % (
                    len(touts), median([r["cpu_s"] for r in touts]), median([r["wall_s"] for r in touts]),
                    args.time_limit, "; load average %s at the start, %s at the end" % (
                        meta.get("loadavg_start", "?"), meta.get("loadavg_end", "?"))
                    if meta.get("loadavg_start") else ""))
        parts += list(note)
    fails = failure_lines(records)
    if fails:
        parts += ["", h("Runs without a valid plan")]
        parts += [("- " if markdown else "") + (f.replace("|", "\\|") if markdown else f) for f in fails]
    return "\n".join(parts) + "\n"


# --------------------------------------------------------------------------- main

def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--restock", default=str(PROJECT_ROOT / "build" / "restock"), help="binary under test")
    ap.add_argument("--shared", default=os.environ.get("RESTOCK_SHARED",
                                                       str(PROJECT_ROOT.parent / "shared" / "benchmarks" / "pddl")),
                    help="shared benchmark folder (default $RESTOCK_SHARED, else ../shared/benchmarks/pddl)")
    ap.add_argument("--time-limit", type=float, default=60.0, help="CPU seconds per problem (default 60)")
    ap.add_argument("--first", action="store_true",
                    help="stop each run at its first plan (restock plan --first): the same coverage in less time, "
                         "makespans before improvement")
    ap.add_argument("--suites", default=",".join(ALL_SUITES),
                    help="comma list of ipc,features,scaled (the default) and store-scale")
    ap.add_argument("--domains", default=None, help="IPC domains: comma list of globs on the folder name")
    ap.add_argument("--instances", type=int, default=5, help="instances per IPC domain (default 5)")
    ap.add_argument("--wall-factor", type=float, default=2.0,
                    help="wall-clock limit per run as a multiple of --time-limit (default 2; more on a loaded "
                         "machine, where a run gets less than a core)")
    ap.add_argument("--instance-range", default=None, metavar="A-B",
                    help="IPC instances numbered A to B instead of the first --instances (e.g. 6-20 or 1-20)")
    ap.add_argument("-j", "--jobs", type=int, default=1, help="parallel runs (default 1; figures are for -j 1)")
    ap.add_argument("--memory-limit", type=int, default=8192,
                    help="address-space limit per run in MB (RLIMIT_AS; 0 = none; default 8192)")
    ap.add_argument("--work", default=None, help="plans and logs (default /tmp/restock-pddl-bench-UID)")
    ap.add_argument("--json", default=None, metavar="FILE", help="write every run's figures as JSON")
    ap.add_argument("--markdown", nargs="?", const="-", default=None, metavar="FILE",
                    help="also write the tables as markdown, to FILE or (without FILE) to standard output")
    ap.add_argument("--report", default=None, metavar="FILE",
                    help="do not run: print the tables of a --json FILE of an earlier run again (FILE,FILE,...: "
                         "several runs as one)")
    args = ap.parse_args(argv)
    if args.report:
        return reprint(args)

    try:
        suites = [s.strip() for s in args.suites.split(",") if s.strip()]
        bad = [s for s in suites if s not in KNOWN_SUITES]
        if bad:
            raise SetupError("unknown suite %s (use %s)" % (",".join(bad), ",".join(KNOWN_SUITES)))
        if args.time_limit <= 0 or args.jobs < 1 or args.instances < 1 or args.wall_factor < 1:
            raise SetupError("--time-limit, -j and --instances must be positive, --wall-factor at least 1")
        restock = shutil.which(args.restock) if os.sep not in args.restock else args.restock
        if not restock or not os.access(restock, os.X_OK):
            raise SetupError("restock binary not found or not executable: %s" % args.restock)
        args.restock = str(Path(restock).resolve())
        shared = Path(args.shared).resolve()
        if not (shared / "README.md").is_file():
            raise SetupError("shared benchmark folder not found: %s (set --shared or RESTOCK_SHARED)" % shared)
        work = Path(args.work or "/tmp/restock-pddl-bench-%d" % os.getuid())
        work.mkdir(parents=True, exist_ok=True)

        refs = parse_references(shared / "README.md")
        for w in refs["warnings"]:
            log("warning: " + w)
        globs = [g.strip() for g in args.domains.split(",")] if args.domains else None
        problems = []
        if "features" in suites:
            problems += feature_problems(shared)
        if "scaled" in suites:
            problems += scaled_problems(shared, work)
        if "store-scale" in suites:
            problems += store_scale_problems(work)
        if "ipc" in suites:
            number_range = None
            if args.instance_range:
                m = re.fullmatch(r"(\d+)-(\d+)", args.instance_range)
                if not m or int(m.group(1)) > int(m.group(2)):
                    raise SetupError("--instance-range wants A-B with A <= B, not %s" % args.instance_range)
                number_range = (int(m.group(1)), int(m.group(2)))
            problems += ipc_problems(shared, globs, args.instances, number_range)
        if not problems:
            raise SetupError("no problems selected")
    except SetupError as e:
        log("run.py: " + str(e))
        return 2

    meta = {"date": datetime.datetime.now().isoformat(timespec="seconds"),
            "restock": args.restock, "restock_version": version_of(args.restock), "git": git_rev(),
            "host": platform.node(), "cpus": os.cpu_count(), "python": platform.python_version(),
            "time_limit_s": args.time_limit, "first": args.first, "jobs": args.jobs, "memory_limit_mb": args.memory_limit,
            "instances": args.instances, "instance_range": args.instance_range, "suites": suites, "domains": args.domains, "shared": str(shared),
            "work": str(work)}
    log("restock %s (%s): %d problems, %g s CPU each, -j %d, logs in %s" % (
        meta["restock_version"], meta["git"], len(problems), args.time_limit, args.jobs, work / "runs"))
    t0 = time.monotonic()
    meta["loadavg_start"] = "%.1f" % os.getloadavg()[0]
    records = run_all(problems, args, work)
    meta["elapsed_s"] = time.monotonic() - t0
    meta["loadavg_end"] = "%.1f" % os.getloadavg()[0]

    print_reports(records, refs, args, meta)
    if args.json:
        refs_json = {"features": refs["features"],
                     "scaled": {"%d,%d" % k: v for k, v in refs["scaled"].items()},
                     "ipc": refs["ipc"], "ipc_total": refs["ipc_total"]}
        Path(args.json).write_text(json.dumps({"meta": meta, "runs": records, "references": refs_json}, indent=1))
        log("JSON written to %s" % args.json)
    return 0


def reprint(args):
    """--report: the tables of a saved run, with the reference results read again from the shared README."""
    # Several saved runs (a comma list: parts of a long benchmark run in turn) print as one.
    meta, records = None, []
    for path in args.report.split(","):
        try:
            data = json.loads(Path(path).read_text())
            meta = meta or data["meta"]
            records += data["runs"]
        except (OSError, ValueError, KeyError) as e:
            log("run.py: cannot read %s: %s" % (path, e))
            return 2
    shared = Path(os.environ.get("RESTOCK_SHARED", meta.get("shared", args.shared)))
    if "--shared" in sys.argv:
        shared = Path(args.shared)
    refs = parse_references(shared / "README.md")
    for w in refs["warnings"]:
        log("warning: " + w)
    args.time_limit, args.jobs, args.instances = meta["time_limit_s"], meta["jobs"], meta["instances"]
    args.instance_range = meta.get("instance_range")
    print_reports(records, refs, args, meta)
    return 0


def print_reports(records, refs, args, meta):
    sys.stdout.write(build_report(records, refs, args, meta, markdown=False))
    if args.markdown:
        md = build_report(records, refs, args, meta, markdown=True)
        if args.markdown == "-":
            sys.stdout.write("\n" + md)
        else:
            Path(args.markdown).write_text(md)
            log("markdown written to %s" % args.markdown)


def version_of(restock):
    try:
        res = subprocess.run([restock, "--version"], capture_output=True, text=True, timeout=10)
        return res.stdout.strip().split()[-1] if res.stdout.strip() else "?"
    except (OSError, subprocess.TimeoutExpired):
        return "?"


def git_rev():
    try:
        res = subprocess.run(["git", "-C", str(PROJECT_ROOT), "describe", "--always", "--dirty"],
                             capture_output=True, text=True, timeout=10)
        return res.stdout.strip() or "?"
    except (OSError, subprocess.TimeoutExpired):
        return "?"


if __name__ == "__main__":
    sys.exit(main())
