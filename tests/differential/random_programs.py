#!/usr/bin/env python3
"""Differential test: random stratified Datalog programs, restock vs. clingo.

Each seed deterministically yields one stratified Datalog program (EDB facts,
IDB rules with recursion, mutual recursion, stratified negation, comparisons,
constants, wildcards, repeated variables, facts for IDB relations).  The
program is written twice, in restock's Souffle-compatible syntax and in
clingo's ASP syntax.  A stratified program has exactly one answer set, which
must equal the set of tuples restock derives, relation by relation.

Standard library only.  See README.md beside this file.
"""

import argparse
import json
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor, FIRST_COMPLETED, wait
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Set, Tuple

# ---------------------------------------------------------------------------
# Program representation
#
# Term:    ('v', 'X') variable | ('c', 3) number constant | ('_',) wildcard
# Atom:    (relation name, tuple of terms)
# Literal: ('pos', atom) | ('neg', atom) | ('cmp', op, term, term)
# ---------------------------------------------------------------------------

VARS = ["X", "Y", "Z", "W", "V", "U"]
MAX_VARS_PER_RULE = 5
ATTR_NAMES = ["a", "b", "c"]


@dataclass
class Rel:
    name: str
    arity: int
    edb: bool
    stratum: int  # -1 for EDB relations


@dataclass
class Rule:
    head: tuple
    body: list


@dataclass
class Program:
    seed: int
    rels: List[Rel]
    facts: Dict[str, List[tuple]]
    rules: List[Rule]

    def rel(self, name: str) -> Rel:
        for r in self.rels:
            if r.name == name:
                return r
        raise KeyError(name)

    def idbs(self) -> List[Rel]:
        return [r for r in self.rels if not r.edb]

    def copy(self) -> "Program":
        return Program(
            self.seed,
            [Rel(r.name, r.arity, r.edb, r.stratum) for r in self.rels],
            {k: list(v) for k, v in self.facts.items()},
            [Rule(r.head, list(r.body)) for r in self.rules],
        )


def term_vars(terms) -> List[str]:
    return [t[1] for t in terms if t[0] == "v"]


def lit_vars(lit) -> List[str]:
    if lit[0] in ("pos", "neg"):
        return term_vars(lit[1][1])
    return term_vars([lit[2], lit[3]])


# ---------------------------------------------------------------------------
# Generator
# ---------------------------------------------------------------------------


def weighted(rng: random.Random, table):
    """table: list of (value, weight)."""
    total = sum(w for _, w in table)
    x = rng.random() * total
    for v, w in table:
        x -= w
        if x < 0:
            return v
    return table[-1][0]


def random_tuples(rng: random.Random, arity: int, dom: Tuple[int, int], n: int) -> List[tuple]:
    n = min(n, (dom[1] - dom[0] + 1) ** arity)
    seen = set()
    out = []
    while len(out) < n:
        t = tuple(rng.randint(*dom) for _ in range(arity))
        if t not in seen:
            seen.add(t)
            out.append(t)
    return out


def chain_body(rng, rec: Rel, base: Rel) -> Tuple[list, List[str]]:
    """Positive body `base(X,Z,...), rec(Z,Y,...)`-like: one shared variable.

    Gives transitive-closure-shaped rules whose recursion runs many rounds.
    Returns the body and the variables the head should prefer (those not
    used for the link), in order.
    """
    names = iter(VARS)
    rec_args = [("v", next(names)) for _ in range(rec.arity)]
    link = rng.choice(rec_args)
    base_args = [("v", next(names)) for _ in range(base.arity - 1)]
    base_args.insert(rng.randrange(base.arity), link)
    prefer = [t[1] for t in base_args + rec_args if t != link]
    body = [("pos", (base.name, tuple(base_args))), ("pos", (rec.name, tuple(rec_args)))]
    rng.shuffle(body)
    return body, prefer


def gen_rule(rng, head: Rel, required: List[Rel], pos_pool: List[Rel],
             neg_pool: List[Rel], dom: Tuple[int, int], chain_pool: Optional[List[Rel]] = None) -> Rule:
    body = []
    prefer: List[str] = []
    bases = [r for r in (chain_pool or []) if r.arity >= 2]
    if len(required) == 1 and bases and rng.random() < 0.5:
        body, prefer = chain_body(rng, required[0], rng.choice(bases))
        if rng.random() < 0.25:
            # an extra filter atom over the chain's variables
            r = rng.choice(pos_pool)
            vs = [t[1] for l in body for t in l[1][1]]
            body.append(("pos", (r.name, tuple(("v", rng.choice(vs)) if rng.random() < 0.8
                                               else ("_",) for _ in range(r.arity)))))
    else:
        n_pos = max(len(required), weighted(rng, [(1, 3), (2, 5), (3, 3)]))
        pos_rels = list(required)
        while len(pos_rels) < n_pos:
            pos_rels.append(rng.choice(pos_pool))
        rng.shuffle(pos_rels)

        used_vars: List[str] = []
        for r in pos_rels:
            args = []
            earlier = list(used_vars)  # variables of earlier atoms: reusing one is a join
            for _ in range(r.arity):
                x = rng.random()
                if x < 0.89:
                    if x < 0.42 and earlier:
                        v = rng.choice(earlier)  # join with an earlier atom
                    elif 0.42 <= x < 0.47 and used_vars:
                        v = rng.choice(used_vars)  # may repeat within the atom
                    elif len(used_vars) < MAX_VARS_PER_RULE:
                        v = VARS[len(used_vars)]
                        used_vars.append(v)
                    else:
                        v = rng.choice(used_vars)
                    args.append(("v", v))
                elif x < 0.95 or not used_vars:
                    args.append(("c", rng.randint(*dom)))
                else:
                    args.append(("_",))
            # Occasionally force a repeated variable inside one atom: r(X,X).
            if r.arity >= 2 and args[0][0] == "v" and rng.random() < 0.10:
                args[rng.randint(1, r.arity - 1)] = args[0]
            body.append(("pos", (r.name, tuple(args))))

    bound = []
    for lit in body:
        for v in lit_vars(lit):
            if v not in bound:
                bound.append(v)

    # Head: mostly distinct bound variables, sometimes constants or repeats.
    head_args = []
    fresh = list(bound)
    rng.shuffle(fresh)
    fresh = [v for v in fresh if v not in prefer] + prefer[::-1]  # pop() takes from the end
    for _ in range(head.arity):
        x = rng.random()
        if bound and x < 0.80 and fresh:
            head_args.append(("v", fresh.pop()))
        elif bound and x < 0.90:
            head_args.append(("v", rng.choice(bound)))
        else:
            head_args.append(("c", rng.randint(*dom)))

    # Negated atoms: only relations of strictly lower strata; every variable
    # in them is bound by a positive atom.
    if neg_pool:
        n_neg = weighted(rng, [(0, 5), (1, 4), (2, 1)])
        for _ in range(n_neg):
            r = rng.choice(neg_pool)
            args = []
            for _ in range(r.arity):
                x = rng.random()
                if bound and x < 0.70:
                    args.append(("v", rng.choice(bound)))
                elif x < 0.85:
                    args.append(("c", rng.randint(*dom)))
                else:
                    args.append(("_",))
            body.append(("neg", (r.name, tuple(args))))

    # Comparisons over bound variables and constants.
    if bound:
        n_cmp = weighted(rng, [(0, 5), (1, 4), (2, 1)])
        for _ in range(n_cmp):
            op = weighted(rng, [("<", 3), ("<=", 2), (">", 2), (">=", 2), ("!=", 3), ("=", 1)])
            lhs = ("v", rng.choice(bound))
            if len(bound) > 1 and rng.random() < 0.55:
                rhs = ("v", rng.choice([v for v in bound if v != lhs[1]]))
            else:
                rhs = ("c", rng.randint(*dom))
            if rng.random() < 0.2:
                lhs, rhs = rhs, lhs
            body.append(("cmp", op, lhs, rhs))

    rng.shuffle(body)
    return Rule((head.name, tuple(head_args)), body)


def generate(seed: int, large: bool = False) -> Program:
    """large: bigger value range, more facts, relations and rules (slower)."""
    rng = random.Random(seed)
    hi = rng.choice([9, 14, 19] if large else [3, 5, 7, 9])
    # values are lo..hi; a quarter of the programs also use negative numbers
    lo = -rng.randint(1, 3) if rng.random() < 0.25 else 0
    dom = (lo, hi)

    rels: List[Rel] = []
    facts: Dict[str, List[tuple]] = {}
    n_edb = rng.randint(2, 5 if large else 4)
    for i in range(n_edb):
        r = Rel("e%d" % (i + 1), rng.randint(1, 3), True, -1)
        rels.append(r)
        facts[r.name] = random_tuples(rng, r.arity, dom, rng.randint(20, 80) if large else rng.randint(5, 25))
    edbs = list(rels)

    n_idb = rng.randint(5, 10) if large else rng.randint(3, 7)
    n_strata = rng.randint(1, min(4, n_idb))
    strata = list(range(n_strata)) + [rng.randrange(n_strata) for _ in range(n_idb - n_strata)]
    rng.shuffle(strata)  # names are not in stratum order
    idbs = []
    for i in range(n_idb):
        r = Rel("r%d" % (i + 1), rng.randint(1, 3), False, strata[i])
        idbs.append(r)
    rels.extend(idbs)

    rules: List[Rule] = []
    for s in range(n_strata):
        members = [r for r in idbs if r.stratum == s]
        lower = edbs + [r for r in idbs if r.stratum < s]
        same_or_lower = lower + members
        for k, r in enumerate(members):
            plans = [[]]  # base rule: only lower relations
            if len(members) >= 2:
                # mutual recursion: r1 -> r2 -> ... -> r1 within the stratum
                plans.append([members[(k + 1) % len(members)]])
            elif rng.random() < 0.75:
                plans.append([r])  # self recursion
                if r.arity >= 2 and rng.random() < 0.3:
                    plans.append([r, r])  # non-linear recursion
            n_rules = rng.randint(1, 4 if large else 3)
            while len(plans) < n_rules:
                plans.append(None)  # free rule
            for plan in plans:
                if plan is None:
                    rules.append(gen_rule(rng, r, [], same_or_lower, lower, dom))
                elif not plan:
                    rules.append(gen_rule(rng, r, [], lower, lower, dom))
                else:
                    rules.append(gen_rule(rng, r, plan, same_or_lower, lower, dom,
                                          chain_pool=same_or_lower))
            if rng.random() < 0.3:
                facts[r.name] = random_tuples(rng, r.arity, dom, rng.randint(1, 3))
    rng.shuffle(rules)
    prog = Program(seed, rels, facts, rules)
    err = validate(prog)
    if err:
        raise AssertionError("generator produced an invalid program (seed %d): %s" % (seed, err))
    return prog


def validate(prog: Program) -> Optional[str]:
    """Checks safety and stratification against the assigned strata."""
    for rule in prog.rules:
        hname, hargs = rule.head
        h = prog.rel(hname)
        if h.edb:
            return "rule for EDB relation %s" % hname
        if len(hargs) != h.arity or any(t[0] == "_" for t in hargs):
            return "bad head %s" % render_atom(rule.head)
        bound = set()
        for lit in rule.body:
            if lit[0] == "pos":
                bound.update(lit_vars(lit))
        if not any(lit[0] == "pos" for lit in rule.body):
            return "rule without a positive atom"
        for v in term_vars(hargs):
            if v not in bound:
                return "unsafe head variable %s" % v
        for lit in rule.body:
            for v in lit_vars(lit):
                if v not in bound:
                    return "unbound variable %s in %s" % (v, render_lit(lit, "dl"))
            if lit[0] in ("pos", "neg"):
                r = prog.rel(lit[1][0])
                if len(lit[1][1]) != r.arity:
                    return "arity mismatch in %s" % render_lit(lit, "dl")
                if lit[0] == "pos" and r.stratum > h.stratum:
                    return "positive atom %s of higher stratum" % r.name
                if lit[0] == "neg" and r.stratum >= h.stratum:
                    return "negated atom %s not of strictly lower stratum" % r.name
    for name, tuples in prog.facts.items():
        r = prog.rel(name)
        if any(len(t) != r.arity for t in tuples):
            return "fact arity mismatch for %s" % name
    return None


# ---------------------------------------------------------------------------
# Rendering
# ---------------------------------------------------------------------------


def render_term(t) -> str:
    if t[0] == "v":
        return t[1]
    if t[0] == "c":
        return str(t[1])
    return "_"


def render_atom(atom) -> str:
    return "%s(%s)" % (atom[0], ",".join(render_term(t) for t in atom[1]))


def render_lit(lit, syntax: str) -> str:
    if lit[0] == "pos":
        return render_atom(lit[1])
    if lit[0] == "neg":
        return ("!" if syntax == "dl" else "not ") + render_atom(lit[1])
    return "%s %s %s" % (render_term(lit[2]), lit[1], render_term(lit[3]))


def render(prog: Program, syntax: str) -> str:
    """syntax: 'dl' (restock / Souffle) or 'lp' (clingo)."""
    out = []
    if syntax == "dl":
        out.append("// differential test program, seed %d" % prog.seed)
        for r in prog.rels:
            attrs = ", ".join("%s:number" % ATTR_NAMES[i] for i in range(r.arity))
            out.append(".decl %s(%s)" % (r.name, attrs))
        for r in prog.idbs():
            out.append(".output %s" % r.name)
    else:
        out.append("% differential test program, seed " + str(prog.seed))
    for r in prog.rels:
        for t in prog.facts.get(r.name, []):
            out.append("%s(%s)." % (r.name, ",".join(str(v) for v in t)))
    for rule in prog.rules:
        body = ", ".join(render_lit(l, syntax) for l in rule.body)
        out.append("%s :- %s." % (render_atom(rule.head), body))
    if syntax == "lp":
        for r in prog.idbs():
            out.append("#show %s/%d." % (r.name, r.arity))
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------------------
# Running the two engines
# ---------------------------------------------------------------------------

Result = Dict[str, Set[tuple]]


class EngineError(Exception):
    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind  # 'crash', 'timeout', 'output', 'clingo'
        self.message = message


def norm_value(tok: str):
    tok = tok.strip()
    try:
        return int(tok)
    except ValueError:
        return tok


ATOM_RE = re.compile(r"^([a-z][A-Za-z0-9_]*)(?:\((.*)\))?$")


def run_clingo(prog: Program, workdir: str, clingo: str, timeout: float) -> Result:
    path = os.path.join(workdir, "prog.lp")
    with open(path, "w") as f:
        f.write(render(prog, "lp"))
    try:
        p = subprocess.run([clingo, path, "-n", "0", "--outf=2"], capture_output=True,
                           text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise EngineError("clingo", "clingo timed out after %.0fs" % timeout)
    # clingo exit codes: 10 SAT, 20 UNSAT, 30 SAT+exhausted; 1/65+ are errors.
    try:
        doc = json.loads(p.stdout)
    except ValueError:
        raise EngineError("clingo", "clingo exit %d, no JSON output:\n%s%s"
                          % (p.returncode, p.stdout[-2000:], p.stderr[-2000:]))
    if doc.get("Result") != "SATISFIABLE":
        raise EngineError("clingo", "clingo result %r:\n%s" % (doc.get("Result"), p.stderr[-2000:]))
    witnesses = [w for call in doc.get("Call", []) for w in call.get("Witnesses", [])]
    if len(witnesses) != 1:
        raise EngineError("clingo", "clingo found %d answer sets, expected exactly 1" % len(witnesses))
    res: Result = {r.name: set() for r in prog.idbs()}
    for s in witnesses[0].get("Value", []):
        m = ATOM_RE.match(s)
        if not m or m.group(1) not in res:
            raise EngineError("clingo", "unexpected atom in answer set: %r" % s)
        args = m.group(2)
        res[m.group(1)].add(tuple(norm_value(a) for a in args.split(",")) if args else ())
    return res


def run_restock(prog: Program, workdir: str, restock: str, timeout: float) -> Result:
    path = os.path.join(workdir, "prog.dl")
    outdir = os.path.join(workdir, "out")
    if os.path.isdir(outdir):
        shutil.rmtree(outdir)
    os.makedirs(outdir)
    with open(path, "w") as f:
        f.write(render(prog, "dl"))
    try:
        p = subprocess.run([restock, "reason", path, "-D", outdir], capture_output=True,
                           text=True, timeout=timeout, cwd=workdir)
    except subprocess.TimeoutExpired:
        raise EngineError("timeout", "restock timed out after %.0fs" % timeout)
    if p.returncode != 0:
        raise EngineError("crash", "restock exited with status %d; stderr:\n%s"
                          % (p.returncode, p.stderr[-4000:]))
    res: Result = {}
    for r in prog.idbs():
        csv = os.path.join(outdir, r.name + ".csv")
        if not os.path.isfile(csv):
            raise EngineError("output", "restock wrote no %s.csv (an empty relation must give an "
                                        "empty file)" % r.name)
        rows = set()
        with open(csv) as f:
            for line in f:
                line = line.rstrip("\r\n")
                if line == "":
                    continue
                rows.add(tuple(norm_value(v) for v in line.split("\t")))
        res[r.name] = rows
    return res


# ---------------------------------------------------------------------------
# Incremental updates (--updates N): the same programs, then N random asserts and retracts of
# input facts in restock's REPL. After each one the REPL's relations must be clingo's answer for
# the program with the facts as they are then, and its change list exactly the difference.
# ---------------------------------------------------------------------------

REPL_ATOM_RE = re.compile(r"^([a-z][A-Za-z0-9_]*)\((.*)\)$")


def parse_repl_atom(text: str):
    m = REPL_ATOM_RE.match(text.strip())
    if not m:
        return None
    args = m.group(2)
    return m.group(1), tuple(norm_value(a) for a in args.split(",")) if args.strip() else ()


def update_ops(prog: Program, rng: random.Random, n: int) -> List[tuple]:
    """n random updates, as ('assert' | 'retract', relation, tuple): asserts of random tuples into
    relations that take input facts (EDB ones, and IDB ones that have facts), retracts of current
    input facts."""
    values = [v for ts in prog.facts.values() for t in ts for v in t] or [0, 5]
    lo, hi = min(values), max(values)
    facts = {name: set(ts) for name, ts in prog.facts.items()}
    inputs = [r for r in prog.rels if r.edb or r.name in prog.facts]
    ops = []
    for _ in range(n):
        current = sorted((name, t) for name, ts in facts.items() for t in ts)
        if current and rng.random() < 0.45:
            name, t = rng.choice(current)
            facts[name].discard(t)
            ops.append(("retract", name, t))
        else:
            r = rng.choice(inputs)
            t = tuple(rng.randint(lo, hi) for _ in range(r.arity))
            facts.setdefault(r.name, set()).add(t)
            ops.append(("assert", r.name, t))
    return ops


def repl_blocks(stdout: str) -> List[Tuple[str, List[str]]]:
    """The REPL's output as (command, lines of its answer), one per '?- ' prompt."""
    blocks: List[Tuple[str, List[str]]] = []
    for line in stdout.splitlines():
        if line.startswith("?- "):
            blocks.append((line[3:].strip(), []))
        elif blocks:
            blocks[-1][1].append(line)
    return blocks


def check_updates(prog: Program, args, workdir: str) -> "Optional[Outcome]":
    """None if every update agrees; else the failure."""
    rng = random.Random(prog.seed * 7919 + 17)
    ops = update_ops(prog, rng, args.updates)
    idbs = [r.name for r in prog.idbs()]
    script = [":facts %s" % r for r in idbs]
    for op, name, t in ops:
        script.append(":%s %s(%s)." % (op, name, ", ".join(str(v) for v in t)))
        script.extend(":facts %s" % r for r in idbs)
    path = os.path.join(workdir, "prog.dl")
    with open(path, "w") as f:
        f.write(render(prog, "dl"))
    try:
        p = subprocess.run([args.restock, "repl", path], input="\n".join(script) + "\n", capture_output=True,
                           text=True, timeout=args.timeout * (1 + len(ops)), cwd=workdir)
    except subprocess.TimeoutExpired:
        return Outcome(prog.seed, "timeout", "restock repl timed out")
    if p.returncode != 0:
        return Outcome(prog.seed, "crash", "restock repl exited with status %d; stderr:\n%s"
                       % (p.returncode, p.stderr[-4000:]))
    errors = [l for l in p.stderr.splitlines() if ": error:" in l or l.startswith("error:")]
    if errors:
        return Outcome(prog.seed, "crash", "restock repl reported errors:\n" + "\n".join(errors[:10]))
    blocks = repl_blocks(p.stdout)
    if len(blocks) != len(script):
        return Outcome(prog.seed, "output", "expected %d REPL answers, got %d" % (len(script), len(blocks)))

    state = prog.copy()
    facts = {name: set(ts) for name, ts in prog.facts.items()}
    history: List[str] = []
    previous = None  # every relation's tuples at the previous step
    b = 0
    for step in range(len(ops) + 1):
        change_lines = None
        if step > 0:
            op, name, t = ops[step - 1]
            history.append(("+" if op == "assert" else "-") + "%s(%s)" % (name, ",".join(str(v) for v in t)))
            if op == "assert":
                facts.setdefault(name, set()).add(t)
            else:
                facts[name].discard(t)
            change_lines = blocks[b][1]
            b += 1
        state.facts = {name: sorted(ts) for name, ts in facts.items()}
        try:
            expected = run_clingo(state, workdir, args.clingo, args.timeout)
        except EngineError as e:
            return Outcome(prog.seed, e.kind, e.message)
        got: Result = {}
        for r in idbs:
            rows = set()
            for line in blocks[b][1]:
                atom = parse_repl_atom(line.rstrip(".")) if line.endswith(").") else None
                if atom:
                    rows.add(atom[1])
            got[r] = rows
            b += 1
        where = "after updates %s" % " ".join(history) if history else "before any update"
        diffs = compare(state, expected, got)
        if diffs:
            return Outcome(prog.seed, "mismatch", where, diffs)
        full = dict(expected)
        for r in prog.rels:
            if r.edb:
                full[r.name] = set(facts.get(r.name, ()))
        if change_lines is not None:
            added, removed = set(), set()
            for line in change_lines[1:]:
                if line == "no fact changed":
                    continue
                sign, _, text = line.partition(" ")
                atom = parse_repl_atom(text)
                if sign not in ("+", "-") or atom is None:
                    return Outcome(prog.seed, "output", "%s: unexpected change line %r" % (where, line))
                (added if sign == "+" else removed).add(atom)
            want_added = {(n, t) for n, ts in full.items() for t in ts - previous.get(n, set())}
            want_removed = {(n, t) for n, ts in previous.items() for t in ts - full.get(n, set())}
            if added != want_added or removed != want_removed:
                fmt = lambda xs: " ".join(sorted("%s(%s)" % (n, ",".join(map(str, t))) for n, t in xs)) or "-"
                return Outcome(prog.seed, "mismatch", where, [
                    "change list: + %s; - %s" % (fmt(added), fmt(removed)),
                    "expected:    + %s; - %s" % (fmt(want_added), fmt(want_removed))])
        previous = full
    return None


@dataclass
class Outcome:
    seed: int
    kind: str  # 'pass', 'mismatch', 'crash', 'timeout', 'output', 'clingo', 'harness'
    detail: str = ""
    diffs: List[str] = field(default_factory=list)


def compare(prog: Program, expected: Result, got: Result, limit: int = 20) -> List[str]:
    only_clingo, only_restock = [], []
    for r in prog.idbs():
        e, g = expected.get(r.name, set()), got.get(r.name, set())
        for t in sorted(e - g, key=repr):
            only_clingo.append("%s(%s)" % (r.name, ",".join(map(str, t))))
        for t in sorted(g - e, key=repr):
            only_restock.append("%s(%s)" % (r.name, ",".join(map(str, t))))
    lines = []
    for label, items in (("missing in restock (clingo derives it)", only_clingo),
                         ("extra in restock (clingo does not derive it)", only_restock)):
        if items:
            lines.append("  %s: %d tuple(s)" % (label, len(items)))
            for it in items[:limit]:
                lines.append("    " + it)
            if len(items) > limit:
                lines.append("    ... %d more" % (len(items) - limit))
    return lines


def check(prog: Program, args) -> Outcome:
    workdir = tempfile.mkdtemp(prefix="restock-diff-")
    try:
        try:
            expected = run_clingo(prog, workdir, args.clingo, args.timeout)
        except EngineError as e:
            return Outcome(prog.seed, e.kind, e.message)
        try:
            got = run_restock(prog, workdir, args.restock, args.timeout)
        except EngineError as e:
            return Outcome(prog.seed, e.kind, e.message)
        diffs = compare(prog, expected, got)
        if diffs:
            return Outcome(prog.seed, "mismatch", "", diffs)
        if args.updates:
            failed = check_updates(prog, args, workdir)
            if failed:
                return failed
        return Outcome(prog.seed, "pass", "%d tuples" % sum(len(v) for v in expected.values()))
    finally:
        shutil.rmtree(workdir, ignore_errors=True)


# ---------------------------------------------------------------------------
# Shrinking a failing program to a small reproduction
# ---------------------------------------------------------------------------


def prune(prog: Program) -> Program:
    """Drops relations that no rule or fact mentions."""
    used = set(prog.facts.keys())
    for rule in prog.rules:
        used.add(rule.head[0])
        for lit in rule.body:
            if lit[0] in ("pos", "neg"):
                used.add(lit[1][0])
    p = prog.copy()
    p.rels = [r for r in p.rels if r.name in used]
    p.facts = {k: v for k, v in p.facts.items() if v}
    return p


def shrink(prog: Program, kind: str, args, deadline: float) -> Program:
    def fails(cand: Program) -> bool:
        if validate(cand) or not cand.idbs():
            return False
        return check(cand, args).kind == kind

    best = prog
    changed = True
    while changed and time.time() < deadline:
        changed = False
        # 1. whole rules
        i = 0
        while i < len(best.rules) and time.time() < deadline:
            cand = best.copy()
            del cand.rules[i]
            cand = prune(cand)
            if fails(cand):
                best, changed = cand, True
            else:
                i += 1
        # 2. facts, in halves first, then one at a time
        for name in sorted(best.facts):
            chunk = max(1, len(best.facts.get(name, [])) // 2)
            while chunk >= 1 and time.time() < deadline:
                j = 0
                while j < len(best.facts.get(name, [])) and time.time() < deadline:
                    cand = best.copy()
                    del cand.facts[name][j:j + chunk]
                    cand = prune(cand)
                    if fails(cand):
                        best, changed = cand, True
                    else:
                        j += chunk
                chunk //= 2
        # 3. body literals
        for ri in range(len(best.rules)):
            li = 0
            while ri < len(best.rules) and li < len(best.rules[ri].body) and time.time() < deadline:
                cand = best.copy()
                del cand.rules[ri].body[li]
                cand = prune(cand)
                if fails(cand):
                    best, changed = cand, True
                else:
                    li += 1
        # 4. whole IDB relations (their rules, facts and every use)
        for r in list(best.idbs()):
            if time.time() >= deadline:
                break
            cand = best.copy()
            cand.rules = [ru for ru in cand.rules if ru.head[0] != r.name and
                          all(l[0] == "cmp" or l[1][0] != r.name for l in ru.body)]
            cand.facts.pop(r.name, None)
            cand = prune(cand)
            if len(cand.rels) < len(best.rels) and fails(cand):
                best, changed = cand, True
    return best


# ---------------------------------------------------------------------------
# Driver
# ---------------------------------------------------------------------------


def parse_seeds(spec: str) -> List[int]:
    seeds = []
    for part in spec.split(","):
        part = part.strip()
        if not part:
            continue
        if "-" in part:
            a, b = part.split("-", 1)
            a, b = int(a), int(b)
            if b < a:
                raise argparse.ArgumentTypeError("empty seed range %r" % part)
            seeds.extend(range(a, b + 1))
        else:
            seeds.append(int(part))
    if not seeds:
        raise argparse.ArgumentTypeError("no seeds in %r" % spec)
    return seeds


def report_failure(out: Outcome, prog: Program, keep: Optional[str]) -> str:
    lines = ["", "=== seed %d: %s ===" % (out.seed, out.kind.upper())]
    if out.detail:
        lines.append(out.detail.rstrip())
    lines.extend(out.diffs)
    if prog is None:
        return "\n".join(lines)
    lines.append("--- program (restock syntax), seed %d ---" % out.seed)
    lines.append(render(prog, "dl").rstrip())
    lines.append("--- end of program ---")
    if keep:
        os.makedirs(keep, exist_ok=True)
        base = os.path.join(keep, "seed-%d" % out.seed)
        with open(base + ".dl", "w") as f:
            f.write(render(prog, "dl"))
        with open(base + ".lp", "w") as f:
            f.write(render(prog, "lp"))
        with open(base + ".txt", "w") as f:
            f.write("\n".join(lines[1:]) + "\n")
        lines.append("(kept as %s.dl / .lp / .txt)" % base)
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--restock", default=os.environ.get("RESTOCK"),
                    help="restock binary (default: $RESTOCK)")
    ap.add_argument("--clingo", default="clingo", help="clingo binary (default: clingo on PATH)")
    ap.add_argument("--seeds", type=parse_seeds, default=parse_seeds("1-300"),
                    help="seeds, e.g. 1-300 or 5,7,10-20 (default 1-300)")
    ap.add_argument("--count", type=int, default=None,
                    help="run at most this many programs (the first COUNT seeds)")
    ap.add_argument("--time-budget", type=float, default=60.0,
                    help="stop starting new programs after this many seconds (default 60; 0 = none)")
    ap.add_argument("--timeout", type=float, default=20.0,
                    help="per-run timeout in seconds for each engine (default 20)")
    ap.add_argument("--keep", metavar="DIR", help="save failing (and shrunk) programs here")
    ap.add_argument("-j", "--jobs", type=int, default=max(1, min(4, os.cpu_count() or 1)),
                    help="programs checked in parallel (default: min(4, cpus))")
    ap.add_argument("--shrink", type=int, default=3, metavar="N",
                    help="shrink the first N failures to small reproductions (default 3; 0 = off)")
    ap.add_argument("--shrink-time", type=float, default=30.0,
                    help="seconds spent shrinking one failure (default 30)")
    ap.add_argument("--emit", type=int, metavar="SEED",
                    help="print the program for SEED and exit (no engines are run)")
    ap.add_argument("--syntax", choices=["dl", "lp"], default="dl",
                    help="syntax for --emit: dl (restock) or lp (clingo)")
    ap.add_argument("--large", action="store_true",
                    help="bigger programs (values 0..19, up to 80 facts per relation, up to 10 IDB "
                         "relations); a different program per seed")
    ap.add_argument("--updates", type=int, default=0, metavar="N",
                    help="then N random asserts and retracts in restock's REPL, each checked against "
                         "clingo (relations and change list); default 0")
    ap.add_argument("-v", "--verbose", action="store_true", help="print every seed's outcome")
    args = ap.parse_args(argv)

    if args.emit is not None:
        sys.stdout.write(render(generate(args.emit, args.large), args.syntax))
        return 0

    if not args.restock:
        ap.error("--restock PATH (or RESTOCK in the environment) is required")
    for label, exe in (("restock", args.restock), ("clingo", args.clingo)):
        if not (os.path.isfile(exe) and os.access(exe, os.X_OK)) and shutil.which(exe) is None:
            print("differential: %s not found: %s" % (label, exe), file=sys.stderr)
            print("differential: 0 passed, 0 failed")
            return 2
    args.restock = os.path.abspath(args.restock) if os.path.exists(args.restock) else args.restock

    seeds = args.seeds[:args.count] if args.count is not None else args.seeds
    start = time.time()
    passed, failures = 0, []  # failures: list of (Outcome, Program)
    not_started = 0

    def task(seed):
        try:
            prog = generate(seed, args.large)
            return check(prog, args), prog
        except Exception:  # a bug in this harness: report it, keep going
            import traceback
            return Outcome(seed, "harness", traceback.format_exc()), None

    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        pending = set()
        it = iter(seeds)
        exhausted = False
        while True:
            while not exhausted and len(pending) < max(1, args.jobs):
                over = args.time_budget > 0 and time.time() - start > args.time_budget
                if over:
                    exhausted = True
                    break
                try:
                    seed = next(it)
                except StopIteration:
                    exhausted = True
                    break
                pending.add(pool.submit(task, seed))
            if not pending:
                break
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in sorted(done, key=lambda f: f.result()[0].seed):
                out, prog = fut.result()
                if out.kind == "pass":
                    passed += 1
                    if args.verbose:
                        print("seed %d: pass (%s)" % (out.seed, out.detail), flush=True)
                else:
                    failures.append((out, prog))
                    print(report_failure(out, prog, args.keep), flush=True)
        not_started = len(seeds) - passed - len(failures)

    # Shrink the first few failures (in seed order) into small reproductions.
    failures.sort(key=lambda f: f[0].seed)
    for out, prog in failures[:max(0, args.shrink)]:
        if out.kind in ("clingo", "harness"):
            continue  # a generator problem, not an engine one
        small = shrink(prog, out.kind, args, time.time() + args.shrink_time)
        res = check(small, args)
        print("\n=== seed %d: shrunk reproduction (%d rules, %d facts) ==="
              % (out.seed, len(small.rules), sum(len(v) for v in small.facts.values())))
        if res.detail:
            print(res.detail.rstrip())
        for line in res.diffs:
            print(line)
        print(render(small, "dl").rstrip())
        if args.keep:
            base = os.path.join(args.keep, "seed-%d.min" % out.seed)
            with open(base + ".dl", "w") as f:
                f.write(render(small, "dl"))
            with open(base + ".lp", "w") as f:
                f.write(render(small, "lp"))

    elapsed = time.time() - start
    if not_started:
        print("differential: time budget of %.0fs reached, %d seed(s) not run"
              % (args.time_budget, not_started))
    if failures:
        kinds = {}
        for out, _ in failures:
            kinds[out.kind] = kinds.get(out.kind, 0) + 1
        print("differential: failing seeds: %s (%s)" % (
            " ".join(str(o.seed) for o, _ in failures),
            ", ".join("%s %d" % kv for kv in sorted(kinds.items()))))
    print("differential: ran in %.1fs" % elapsed)
    print("differential: %d passed, %d failed" % (passed, len(failures)))
    if failures:
        return 1
    if passed == 0:
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
