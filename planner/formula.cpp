#include "planner/formula.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace restock::planner {

double numeric_effect(NumericEffect::Kind kind, double old, double value) {
  switch (kind) {
    case NumericEffect::Kind::Assign: return value;
    case NumericEffect::Kind::Increase: return old + value;
    case NumericEffect::Kind::Decrease: return old - value;
    case NumericEffect::Kind::ScaleUp: return old * value;
    case NumericEffect::Kind::ScaleDown: return value == 0 ? std::nan("") : old / value;
  }
  return std::nan("");
}

double evaluate(const NumTerm& t, const StateView& s) {
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  switch (t.kind) {
    case NumTerm::Kind::Const: return t.value;
    case NumTerm::Kind::Fluent: return t.fluent < s.fluents.size() ? s.fluents[t.fluent] : nan;
    case NumTerm::Kind::Duration: return s.duration;
    case NumTerm::Kind::Neg: return -evaluate(t.operands[0], s);
    case NumTerm::Kind::Add: return evaluate(t.operands[0], s) + evaluate(t.operands[1], s);
    case NumTerm::Kind::Sub: return evaluate(t.operands[0], s) - evaluate(t.operands[1], s);
    case NumTerm::Kind::Mul: return evaluate(t.operands[0], s) * evaluate(t.operands[1], s);
    case NumTerm::Kind::Div: {
      double d = evaluate(t.operands[1], s);
      if (d == 0) return nan;
      return evaluate(t.operands[0], s) / d;
    }
  }
  return nan;
}

bool compare(pddl::CompareOp op, double a, double b) {
  if (std::isnan(a) || std::isnan(b)) return false;
  constexpr double tol = 1e-9;
  switch (op) {
    case pddl::CompareOp::Lt: return a < b - tol;
    case pddl::CompareOp::Le: return a <= b + tol;
    case pddl::CompareOp::Eq: return std::fabs(a - b) <= tol;
    case pddl::CompareOp::Ge: return a >= b - tol;
    case pddl::CompareOp::Gt: return a > b + tol;
  }
  return false;
}

bool holds(const Formula& f, const StateView& s) {
  switch (f.kind) {
    case Formula::Kind::True: return true;
    case Formula::Kind::False: return false;
    case Formula::Kind::Atom: return s.atoms[f.atom];
    case Formula::Kind::NotAtom: return !s.atoms[f.atom];
    case Formula::Kind::And:
      for (const auto& c : f.children)
        if (!holds(c, s)) return false;
      return true;
    case Formula::Kind::Or:
      for (const auto& c : f.children)
        if (holds(c, s)) return true;
      return false;
    case Formula::Kind::Compare: return compare(f.op, evaluate(f.lhs, s), evaluate(f.rhs, s));
  }
  return false;
}

void apply_axioms(const GroundTask& task, std::vector<bool>& atoms, const std::vector<double>& fluents) {
  if (task.axioms.empty()) return;
  for (const auto& a : task.axioms) atoms[a.head] = false;
  std::size_t begin = 0;
  while (begin < task.axioms.size()) {
    std::size_t end = begin;
    while (end < task.axioms.size() && task.axioms[end].stratum == task.axioms[begin].stratum) ++end;
    bool changed = true;
    while (changed) {
      changed = false;
      StateView view{atoms, fluents};
      for (std::size_t i = begin; i < end; ++i) {
        const Axiom& a = task.axioms[i];
        if (!atoms[a.head] && holds(a.body, view)) {
          atoms[a.head] = true;
          changed = true;
        }
      }
    }
    begin = end;
  }
}

namespace {

constexpr std::size_t kMaxAlternatives = 64;

std::vector<std::vector<AtomId>> dnf(const Formula& g) {
  std::vector<std::vector<AtomId>> r;
  switch (g.kind) {
    case Formula::Kind::True:
    case Formula::Kind::NotAtom:
    case Formula::Kind::Compare: r.push_back({}); return r;
    case Formula::Kind::False: return r;
    case Formula::Kind::Atom: r.push_back({g.atom}); return r;
    case Formula::Kind::Or:
      for (const auto& c : g.children) {
        auto part = dnf(c);
        r.insert(r.end(), part.begin(), part.end());
        if (r.size() > kMaxAlternatives) return {{}};
      }
      return r;
    case Formula::Kind::And: {
      r.push_back({});
      for (const auto& c : g.children) {
        auto part = dnf(c);
        if (r.size() * part.size() > kMaxAlternatives) continue;  // over-approximate: skip it
        std::vector<std::vector<AtomId>> next;
        for (const auto& x : r)
          for (const auto& y : part) {
            auto z = x;
            z.insert(z.end(), y.begin(), y.end());
            next.push_back(std::move(z));
          }
        r = std::move(next);
      }
      return r;
    }
  }
  return r;
}

}  // namespace

std::vector<std::vector<AtomId>> relaxed_alternatives(const Formula& f) {
  auto out = dnf(f);
  for (auto& alt : out) {
    std::sort(alt.begin(), alt.end());
    alt.erase(std::unique(alt.begin(), alt.end()), alt.end());
  }
  return out;
}

void conjuncts(const Formula& f, std::vector<const Formula*>& out) {
  if (f.kind != Formula::Kind::And) {
    out.push_back(&f);
    return;
  }
  for (const auto& c : f.children) conjuncts(c, out);
}

void formula_atoms(const Formula& f, std::vector<AtomId>& out) {
  if (f.kind == Formula::Kind::Atom || f.kind == Formula::Kind::NotAtom) out.push_back(f.atom);
  for (const auto& c : f.children) formula_atoms(c, out);
}

void term_fluents(const NumTerm& t, std::vector<FluentId>& out) {
  if (t.kind == NumTerm::Kind::Fluent) out.push_back(t.fluent);
  for (const auto& o : t.operands) term_fluents(o, out);
}

void formula_fluents(const Formula& f, std::vector<FluentId>& out) {
  if (f.kind == Formula::Kind::Compare) {
    term_fluents(f.lhs, out);
    term_fluents(f.rhs, out);
  }
  for (const auto& c : f.children) formula_fluents(c, out);
}

}  // namespace restock::planner
