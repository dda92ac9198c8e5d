// The PDDL parser and its static checks: each construct into the right AST, each error at its exact
// line:col, golden domains printed back, and every shared benchmark domain and instance read cleanly.
#include <gtest/gtest.h>

#include <algorithm>
#include <ctime>
#include <filesystem>
#include <sstream>

#include "planner/pddl/parser.h"

namespace restock::planner::pddl {
namespace {

namespace fs = std::filesystem;
using reasoner::Diagnostics;
using reasoner::Severity;

// -- helpers ----------------------------------------------------------------------------------------

/// Every diagnostic as "file:line:col: severity: message", one per line, notes included.
std::string messages(const Diagnostics& diag) {
  std::string all = diag.format_all(false);
  if (!all.empty() && all.back() == '\n') all.pop_back();
  return all;
}

std::string errors_only(const Diagnostics& diag) {
  std::string out;
  for (const auto& d : diag.all()) {
    if (d.severity != Severity::Error) continue;
    if (!out.empty()) out += "\n";
    std::string line = diag.format(d, false);
    out += line.substr(0, line.find('\n'));
  }
  return out;
}

std::string warnings_only(const Diagnostics& diag) {
  std::string out;
  for (const auto& d : diag.all()) {
    if (d.severity != Severity::Warning) continue;
    if (!out.empty()) out += "\n";
    std::string line = diag.format(d, false);
    out += line.substr(0, line.find('\n'));
  }
  return out;
}

bool load_domain(const std::string& text, Domain& d, Diagnostics& diag) {
  return parse_domain_string(text, "d.pddl", d, diag) && check_domain(d, diag);
}

bool load_problem(const Domain& d, const std::string& text, Problem& p, Diagnostics& diag) {
  return parse_problem_string(text, "p.pddl", p, diag) && check_problem(d, p, diag);
}

/// The diagnostics of loading a domain text that should fail.
std::string domain_errors(const std::string& text) {
  Domain d;
  Diagnostics diag;
  EXPECT_FALSE(load_domain(text, d, diag));
  return errors_only(diag);
}

/// A small typed temporal domain the problem and error tests build on.
const char* const kStoreDomain = R"((define (domain store)
  (:requirements :strips :typing :durative-actions :numeric-fluents :negative-preconditions)
  (:types robot waypoint product - object fridge-product - product)
  (:constants home - waypoint)
  (:predicates (at ?r - robot ?w - waypoint) (holding ?r - robot ?p - product) (cold ?w - waypoint)
               (stored ?p - product) (free ?r - robot))
  (:functions (battery ?r - robot) (distance ?a ?b - waypoint))
  (:durative-action move
    :parameters (?r - robot ?from ?to - waypoint)
    :duration (= ?duration (distance ?from ?to))
    :condition (and (at start (at ?r ?from)) (at start (>= (battery ?r) 10)))
    :effect (and (at start (not (at ?r ?from))) (at end (at ?r ?to))
                 (at start (decrease (battery ?r) 10))))))";

std::string store_problem(const std::string& init, const std::string& goal) {
  return "(define (problem p1) (:domain store)\n"
         "  (:objects r1 - robot w1 w2 - waypoint milk - fridge-product bread - product)\n"
         "  (:init " +
         init +
         ")\n"
         "  (:goal " +
         goal + "))";
}

Domain store_domain() {
  Domain d;
  Diagnostics diag;
  EXPECT_TRUE(load_domain(kStoreDomain, d, diag)) << messages(diag);
  return d;
}

// -- a PDDL writer, for the golden tests ------------------------------------------------------------

std::string num_str(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

std::string typed(const std::vector<TypedName>& names) {
  std::string s;
  for (const TypedName& n : names) {
    if (!s.empty()) s += " ";
    s += n.name;
    if (n.types.size() == 1) {
      s += " - " + n.types[0];
    } else {
      s += " - (either";
      for (const std::string& t : n.types) s += " " + t;
      s += ")";
    }
  }
  return s;
}

std::string terms(const std::vector<Term>& args) {
  std::string s;
  for (const Term& t : args) s += " " + t.name;
  return s;
}

std::string atom(const Atom& a) { return "(" + a.predicate + terms(a.args) + ")"; }

std::string expr(const NumExpr& x) {
  using K = NumExpr::Kind;
  switch (x.kind) {
    case K::Number: return num_str(x.value);
    case K::Fluent: return "(" + x.function + terms(x.args) + ")";
    case K::Duration: return "?duration";
    case K::TotalTime: return "(total-time)";
    case K::Neg: return "(- " + expr(x.operands[0]) + ")";
    default: break;
  }
  const char* op = x.kind == K::Add ? "+" : x.kind == K::Sub ? "-" : x.kind == K::Mul ? "*" : "/";
  return std::string("(") + op + " " + expr(x.operands[0]) + " " + expr(x.operands[1]) + ")";
}

const char* op_str(CompareOp op) { return compare_op_text(op); }

std::string cond(const Condition& c) {
  using K = Condition::Kind;
  auto children = [&](const char* head) {
    std::string s = std::string("(") + head;
    for (const Condition& k : c.children) s += " " + cond(k);
    return s + ")";
  };
  switch (c.kind) {
    case K::True: return "()";
    case K::And: return children("and");
    case K::Or: return children("or");
    case K::Not: return children("not");
    case K::Imply: return children("imply");
    case K::Exists: return "(exists (" + typed(c.variables) + ") " + cond(c.children[0]) + ")";
    case K::Forall: return "(forall (" + typed(c.variables) + ") " + cond(c.children[0]) + ")";
    case K::Atom: return atom(c.atom);
    case K::Equals: return "(= " + c.left.name + " " + c.right.name + ")";
    case K::Compare: return std::string("(") + op_str(c.op) + " " + expr(c.lhs) + " " + expr(c.rhs) + ")";
    case K::AtStart: return children("at start");
    case K::OverAll: return children("over all");
    case K::AtEnd: return children("at end");
  }
  return "?";
}

std::string eff(const Effect& e) {
  using K = Effect::Kind;
  auto children = [&](const char* head) {
    std::string s = std::string("(") + head;
    for (const Effect& k : e.children) s += " " + eff(k);
    return s + ")";
  };
  auto numeric = [&](const char* head) {
    return std::string("(") + head + " " + atom(e.atom) + " " + expr(e.value) + ")";
  };
  switch (e.kind) {
    case K::And: return children("and");
    case K::Forall: return "(forall (" + typed(e.variables) + ") " + eff(e.children[0]) + ")";
    case K::When: return "(when " + cond(e.condition) + " " + eff(e.children[0]) + ")";
    case K::Add: return atom(e.atom);
    case K::Delete: return "(not " + atom(e.atom) + ")";
    case K::Assign: return numeric("assign");
    case K::Increase: return numeric("increase");
    case K::Decrease: return numeric("decrease");
    case K::ScaleUp: return numeric("scale-up");
    case K::ScaleDown: return numeric("scale-down");
    case K::AtStart: return children("at start");
    case K::AtEnd: return children("at end");
  }
  return "?";
}

std::string write(const Domain& d) {
  std::string s = "(define (domain " + d.name + ")\n(:requirements";
  for (const Requirement& r : d.requirements) s += " :" + r.name;
  s += ")\n(:types";
  for (const TypeDecl& t : d.types) {
    s += " " + t.name + " - ";
    if (t.parents.empty()) {
      s += "object";
    } else if (t.parents.size() == 1) {
      s += t.parents[0];
    } else {
      s += "(either";
      for (const std::string& p : t.parents) s += " " + p;
      s += ")";
    }
  }
  s += ")\n(:constants " + typed(d.constants) + ")\n(:predicates";
  for (const PredicateDecl& p : d.predicates)
    s += " (" + p.name + (p.params.empty() ? "" : " ") + typed(p.params) + ")";
  s += ")\n(:functions";
  for (const FunctionDecl& f : d.functions) {
    s += " (" + f.name + (f.params.empty() ? "" : " ") + typed(f.params) + ") - " + f.type;
  }
  s += ")\n";
  for (const DerivedPredicate& dp : d.derived) {
    s += "(:derived (" + dp.predicate + " " + typed(dp.params) + ") " + cond(dp.body) + ")\n";
  }
  for (const Action& a : d.actions) {
    s += std::string(a.durative ? "(:durative-action " : "(:action ") + a.name + " :parameters (" + typed(a.params) +
         ")";
    if (a.durative) {
      s += " :duration (and";
      for (const DurationConstraint& c : a.duration)
        s += std::string(" (") + op_str(c.op) + " ?duration " + expr(c.value) + ")";
      s += ")";
    }
    s += std::string(a.durative ? " :condition " : " :precondition ") + cond(a.condition) + " :effect " +
         eff(a.effect) + ")\n";
  }
  return s + ")";
}

std::string write(const Problem& p) {
  std::string s =
      "(define (problem " + p.name + ") (:domain " + p.domain_name + ")\n(:objects " + typed(p.objects) + ")\n(:init";
  for (const InitElement& x : p.init) {
    switch (x.kind) {
      case InitElement::Kind::Atom: s += " " + atom(x.atom); break;
      case InitElement::Kind::FluentValue: s += " (= " + atom(x.atom) + " " + num_str(x.value) + ")"; break;
      case InitElement::Kind::TimedLiteral:
        s += " (at " + num_str(x.value) + " " + (x.negated ? "(not " + atom(x.atom) + ")" : atom(x.atom)) + ")";
        break;
    }
  }
  s += ")\n(:goal " + cond(p.goal) + ")";
  if (p.metric)
    s += std::string("\n(:metric ") + (p.metric->minimize ? "minimize " : "maximize ") + expr(p.metric->expr) + ")";
  return s + ")";
}

// -- constructs into the AST ------------------------------------------------------------------------

TEST(PddlParser, DomainHeaderRequirementsAndLocations) {
  Domain d;
  Diagnostics diag;
  ASSERT_TRUE(load_domain("; a comment\n(define (domain Store-X)\n  (:requirements :STRIPS :typing))", d, diag))
      << messages(diag);
  EXPECT_EQ(d.name, "store-x");
  EXPECT_EQ(d.file, "d.pddl");
  EXPECT_EQ(d.location.str(), "d.pddl:2:17");
  ASSERT_EQ(d.requirements.size(), 2u);
  EXPECT_EQ(d.requirements[0].name, "strips");
  EXPECT_EQ(d.requirements[1].name, "typing");
  EXPECT_EQ(d.requirements[1].location.str(), "d.pddl:3:26");
  EXPECT_TRUE(diag.all().empty()) << messages(diag);
}

TEST(PddlParser, TypesParentsEitherRedeclarationAndBuiltinObject) {
  Domain d;
  Diagnostics diag;
  ASSERT_TRUE(load_domain(R"((define (domain t) (:requirements :typing)
    (:types hoist surface place area object - object
            container depot - place
            storearea transitarea - area
            area crate - surface
            box - (either container crate)
            kiln8 - kiln)))",
                          d, diag))
      << messages(diag);
  std::string summary;
  for (const TypeDecl& t : d.types) {
    summary += t.name + ":";
    for (const std::string& p : t.parents) summary += " " + p;
    summary += ";";
  }
  // `object` is built in; `area` is declared twice and gets both parents; `kiln` is implied by its use.
  EXPECT_EQ(summary,
            "hoist:;surface:;place:;area: surface;container: place;depot: place;storearea: area;transitarea: area;"
            "crate: surface;box: container crate;kiln8: kiln;");
}

TEST(PddlParser, ConstantsPredicatesAndGluedTypeDash) {
  Domain d;
  Diagnostics diag;
  // TPP writes `?g -goods`: the dash is the type separator even without a space.
  ASSERT_TRUE(load_domain(R"((define (domain t) (:requirements :typing)
    (:types goods market)
    (:constants m1 m2 - market g1)
    (:predicates (ready-to-load ?g -goods ?m - market) (nullary) (either-arg ?x - (either goods market)) (u ?a ?b))))",
                          d, diag))
      << messages(diag);
  EXPECT_EQ(typed(d.constants), "m1 - market m2 - market g1 - object");
  ASSERT_EQ(d.predicates.size(), 4u);
  EXPECT_EQ(typed(d.predicates[0].params), "?g - goods ?m - market");
  EXPECT_TRUE(d.predicates[1].params.empty());
  EXPECT_EQ(typed(d.predicates[2].params), "?x - (either goods market)");
  EXPECT_EQ(typed(d.predicates[3].params), "?a - object ?b - object");
  EXPECT_EQ(d.predicates[0].params[1].location.str(), "d.pddl:4:43");
}

TEST(PddlParser, FunctionsWithOptionalNumberType) {
  Domain d;
  Diagnostics diag;
  ASSERT_TRUE(load_domain(R"((define (domain t) (:requirements :typing :numeric-fluents) (:types c)
    (:functions (travel ?a - c ?b - c) - number (total-cost) - number (fuel ?x - c) (boarding-time))))",
                          d, diag))
      << messages(diag);
  ASSERT_EQ(d.functions.size(), 4u);
  EXPECT_EQ(d.functions[0].name, "travel");
  EXPECT_EQ(typed(d.functions[0].params), "?a - c ?b - c");
  EXPECT_EQ(d.functions[1].name, "total-cost");
  EXPECT_TRUE(d.functions[1].params.empty());
  for (const FunctionDecl& f : d.functions) EXPECT_EQ(f.type, "number");
}

TEST(PddlParser, InstantaneousActionConditionsAndEffects) {
  Domain d;
  Diagnostics diag;
  ASSERT_TRUE(load_domain(R"((define (domain t) (:requirements :adl)
    (:predicates (p ?x) (q ?x ?y) (r))
    (:action a :parameters (?x ?y)
      :precondition (and (p ?x) (not (q ?x ?y)) (or (r) (imply (p ?y) (q ?y ?x))) (not (= ?x ?y))
                         (exists (?z) (q ?x ?z)) (forall (?z - object) (p ?z)))
      :effect (and (r) (not (p ?x)) (forall (?z) (when (p ?z) (not (q ?z ?z))))))
    (:action b :parameters () :precondition () :effect ())))",
                          d, diag))
      << messages(diag);
  ASSERT_EQ(d.actions.size(), 2u);
  const Action& a = d.actions[0];
  EXPECT_FALSE(a.durative);
  EXPECT_EQ(typed(a.params), "?x - object ?y - object");
  EXPECT_EQ(cond(a.condition),
            "(and (p ?x) (not (q ?x ?y)) (or (r) (imply (p ?y) (q ?y ?x))) (not (= ?x ?y)) "
            "(exists (?z - object) (q ?x ?z)) (forall (?z - object) (p ?z)))");
  EXPECT_EQ(eff(a.effect), "(and (r) (not (p ?x)) (forall (?z - object) (when (p ?z) (not (q ?z ?z)))))");
  EXPECT_EQ(a.condition.children[1].kind, Condition::Kind::Not);
  EXPECT_EQ(a.condition.children[1].children[0].atom.args[1].name, "?y");
  EXPECT_TRUE(a.condition.children[1].children[0].atom.args[1].is_variable);
  EXPECT_EQ(a.condition.children[3].children[0].kind, Condition::Kind::Equals);
  EXPECT_EQ(d.actions[1].condition.kind, Condition::Kind::True);
  EXPECT_EQ(d.actions[1].effect.kind, Effect::Kind::And);
  EXPECT_TRUE(d.actions[1].effect.children.empty());
  EXPECT_TRUE(diag.all().empty()) << messages(diag);
}

TEST(PddlParser, EqualityOfTermsVersusNumericComparison) {
  Domain d;
  Diagnostics diag;
  ASSERT_TRUE(load_domain(R"((define (domain t) (:requirements :equality :numeric-fluents)
    (:constants c) (:predicates (p ?x)) (:functions (f ?x) (g))
    (:action a :parameters (?x ?y)
      :precondition (and (= ?x ?y) (= ?x c) (= (f ?x) 3) (= g 2) (< (g) (f c)) (>= 1 (- (g))) (> g -1.5) (<= 2 2)))))",
                          d, diag))
      << messages(diag);
  const Condition& c = d.actions[0].condition;
  ASSERT_EQ(c.children.size(), 8u);
  EXPECT_EQ(c.children[0].kind, Condition::Kind::Equals);
  EXPECT_EQ(c.children[0].left.name, "?x");
  EXPECT_EQ(c.children[1].kind, Condition::Kind::Equals);
  EXPECT_FALSE(c.children[1].right.is_variable);
  EXPECT_EQ(c.children[2].kind, Condition::Kind::Compare);
  EXPECT_EQ(c.children[2].op, CompareOp::Eq);
  // `g` is a 0-ary function, so `(= g 2)` compares numbers (zenotravel writes fluents bare).
  EXPECT_EQ(c.children[3].kind, Condition::Kind::Compare);
  EXPECT_EQ(c.children[3].lhs.kind, NumExpr::Kind::Fluent);
  EXPECT_EQ(c.children[3].lhs.function, "g");
  EXPECT_EQ(cond(c),
            "(and (= ?x ?y) (= ?x c) (= (f ?x) 3) (= (g) 2) (< (g) (f c)) (>= 1 (- (g))) (> (g) -1.5) (<= 2 2))");
}

TEST(PddlParser, NumericExpressionsFoldToBinary) {
  Domain d;
  Diagnostics diag;
  ASSERT_TRUE(load_domain(R"((define (domain t) (:requirements :durative-actions :numeric-fluents)
    (:functions (f) (h ?x))
    (:durative-action a :parameters (?x)
      :duration (= ?duration (/ (- 80 (h ?x)) (+ (f) 1 .5 2e1)))
      :condition (at start (> (* 2 (f) ?duration) (- (h ?x))))
      :effect (at end (increase (f) (* ?duration (h ?x)))))))",
                          d, diag))
      << messages(diag);
  const Action& a = d.actions[0];
  ASSERT_EQ(a.duration.size(), 1u);
  EXPECT_EQ(expr(a.duration[0].value), "(/ (- 80 (h ?x)) (+ (+ (+ (f) 1) 0.5) 20))");
  const NumExpr& lhs = a.condition.children[0].lhs;
  EXPECT_EQ(lhs.kind, NumExpr::Kind::Mul);
  ASSERT_EQ(lhs.operands.size(), 2u);
  EXPECT_EQ(lhs.operands[1].kind, NumExpr::Kind::Duration);
  EXPECT_EQ(a.condition.children[0].rhs.kind, NumExpr::Kind::Neg);
  EXPECT_EQ(eff(a.effect), "(at end (increase (f) (* ?duration (h ?x))))");
}

TEST(PddlParser, DurativeActionFixedDuration) {
  Domain d = store_domain();
  ASSERT_EQ(d.actions.size(), 1u);
  const Action& a = d.actions[0];
  EXPECT_TRUE(a.durative);
  EXPECT_EQ(a.name, "move");
  EXPECT_EQ(a.location.str(), "d.pddl:8:21");
  ASSERT_EQ(a.duration.size(), 1u);
  EXPECT_EQ(a.duration[0].op, CompareOp::Eq);
  EXPECT_EQ(expr(a.duration[0].value), "(distance ?from ?to)");
  EXPECT_EQ(a.duration[0].location.str(), "d.pddl:10:15");
  EXPECT_EQ(cond(a.condition), "(and (at start (at ?r ?from)) (at start (>= (battery ?r) 10)))");
  EXPECT_EQ(eff(a.effect),
            "(and (at start (not (at ?r ?from))) (at end (at ?r ?to)) (at start (decrease (battery ?r) 10)))");
}

TEST(PddlParser, DurationInequalities) {
  Domain d;
  Diagnostics diag;
  ASSERT_TRUE(
      load_domain(R"((define (domain t) (:requirements :durative-actions :duration-inequalities :numeric-fluents)
    (:functions (cap))
    (:durative-action a :parameters ()
      :duration (and (>= ?duration 1) (at start (<= ?duration (cap))))
      :condition () :effect ())))",
                  d, diag))
      << messages(diag);
  const Action& a = d.actions[0];
  ASSERT_EQ(a.duration.size(), 2u);
  EXPECT_EQ(a.duration[0].op, CompareOp::Ge);
  EXPECT_EQ(a.duration[0].value.value, 1);
  EXPECT_EQ(a.duration[1].op, CompareOp::Le);
  EXPECT_EQ(a.duration[1].value.function, "cap");
  EXPECT_TRUE(diag.all().empty()) << messages(diag);
}

TEST(PddlParser, TimeSpecifiersInsideAndAndForall) {
  Domain d;
  Diagnostics diag;
  ASSERT_TRUE(load_domain(R"((define (domain t) (:requirements :typing :adl :durative-actions)
    (:types truck area) (:predicates (free ?a - area ?t - truck) (closer ?a ?b - area) (busy ?t - truck))
    (:durative-action load :parameters (?t - truck ?a1 - area)
      :duration (= ?duration 1)
      :condition (and (at start (free ?a1 ?t))
                      (over all (forall (?a2 - area) (imply (closer ?a2 ?a1) (free ?a2 ?t))))
                      (forall (?a2 - area) (at end (free ?a2 ?t))))
      :effect (and (at start (busy ?t)) (forall (?a - area) (at end (not (free ?a ?t))))))))",
                          d, diag))
      << messages(diag);
  const Condition& c = d.actions[0].condition;
  ASSERT_EQ(c.children.size(), 3u);
  EXPECT_EQ(c.children[0].kind, Condition::Kind::AtStart);
  EXPECT_EQ(c.children[1].kind, Condition::Kind::OverAll);
  EXPECT_EQ(c.children[1].children[0].kind, Condition::Kind::Forall);
  EXPECT_EQ(c.children[2].kind, Condition::Kind::Forall);
  EXPECT_EQ(c.children[2].children[0].kind, Condition::Kind::AtEnd);
  EXPECT_EQ(eff(d.actions[0].effect), "(and (at start (busy ?t)) (forall (?a - area) (at end (not (free ?a ?t)))))");
}

TEST(PddlParser, PredicateNamedAtIsNotATimeSpecifier) {
  // Trucks and storage have a predicate `at`; `(at start ...)` needs a list as its third item.
  Domain d;
  Diagnostics diag;
  ASSERT_TRUE(load_domain(R"((define (domain t) (:requirements :typing :durative-actions)
    (:types thing place) (:constants start end - place) (:predicates (at ?x - thing ?p - place))
    (:durative-action go :parameters (?x - thing ?p - place)
      :duration (= ?duration 1)
      :condition (and (at start (at ?x start)) (over all (at ?x ?p)))
      :effect (and (at start (not (at ?x start))) (at end (at ?x end))))))",
                          d, diag))
      << messages(diag);
  const Condition& c = d.actions[0].condition;
  EXPECT_EQ(c.children[0].kind, Condition::Kind::AtStart);
  EXPECT_EQ(c.children[0].children[0].kind, Condition::Kind::Atom);
  EXPECT_EQ(c.children[0].children[0].atom.predicate, "at");
  EXPECT_EQ(c.children[0].children[0].atom.args[1].name, "start");
  EXPECT_EQ(c.children[1].children[0].atom.predicate, "at");
  EXPECT_EQ(eff(d.actions[0].effect), "(and (at start (not (at ?x start))) (at end (at ?x end)))");
}

TEST(PddlParser, ConditionalEffectsInDurativeActionsStoredAsWritten) {
  Domain d;
  Diagnostics diag;
  ASSERT_TRUE(load_domain(R"((define (domain t) (:requirements :durative-actions :conditional-effects)
    (:predicates (p) (q) (r))
    (:durative-action a :parameters ()
      :duration (= ?duration 5)
      :condition (at start (p))
      :effect (and (at end (when (q) (r)))
                   (at end (when (at start (q)) (not (r))))
                   (when (and (at start (p)) (over all (q))) (at end (r)))
                   (at start (when (p) (and (q) (not (p)))))))))",
                          d, diag))
      << messages(diag);
  const Effect& e = d.actions[0].effect;
  ASSERT_EQ(e.children.size(), 4u);
  EXPECT_EQ(e.children[0].kind, Effect::Kind::AtEnd);
  EXPECT_EQ(e.children[0].children[0].kind, Effect::Kind::When);
  EXPECT_EQ(e.children[2].kind, Effect::Kind::When);
  EXPECT_EQ(e.children[2].condition.children[1].kind, Condition::Kind::OverAll);
  EXPECT_EQ(eff(e),
            "(and (at end (when (q) (r))) (at end (when (at start (q)) (not (r)))) "
            "(when (and (at start (p)) (over all (q))) (at end (r))) (at start (when (p) (and (q) (not (p))))))");
  EXPECT_TRUE(diag.all().empty()) << messages(diag);
}

TEST(PddlParser, NumericEffectsAllFiveAndBareFluents) {
  Domain d;
  Diagnostics diag;
  ASSERT_TRUE(load_domain(R"((define (domain t) (:requirements :numeric-fluents)
    (:functions (f ?x) (total-fuel-used))
    (:action a :parameters (?x)
      :precondition (> total-fuel-used 0)
      :effect (and (assign (f ?x) 0) (increase total-fuel-used (f ?x)) (decrease (f ?x) 1)
                   (scale-up (f ?x) 2) (scale-down (total-fuel-used) 2)))))",
                          d, diag))
      << messages(diag);
  const Effect& e = d.actions[0].effect;
  ASSERT_EQ(e.children.size(), 5u);
  EXPECT_EQ(e.children[0].kind, Effect::Kind::Assign);
  EXPECT_EQ(e.children[1].kind, Effect::Kind::Increase);
  EXPECT_EQ(e.children[1].atom.predicate, "total-fuel-used");
  EXPECT_TRUE(e.children[1].atom.args.empty());
  EXPECT_EQ(e.children[2].kind, Effect::Kind::Decrease);
  EXPECT_EQ(e.children[3].kind, Effect::Kind::ScaleUp);
  EXPECT_EQ(e.children[4].kind, Effect::Kind::ScaleDown);
  EXPECT_EQ(e.children[0].atom.args[0].name, "?x");
  EXPECT_EQ(expr(e.children[1].value), "(f ?x)");
}

TEST(PddlParser, DerivedPredicates) {
  Domain d;
  Diagnostics diag;
  ASSERT_TRUE(load_domain(R"((define (domain t) (:requirements :typing :derived-predicates :existential-preconditions)
    (:types n) (:predicates (edge ?a ?b - n) (reach ?a ?b - n))
    (:derived (reach ?a ?b - n) (or (edge ?a ?b) (exists (?c - n) (and (edge ?a ?c) (reach ?c ?b)))))
    (:action a :parameters (?x - n) :precondition (reach ?x ?x) :effect (edge ?x ?x))))",
                          d, diag))
      << messages(diag);
  ASSERT_EQ(d.derived.size(), 1u);
  EXPECT_EQ(d.derived[0].predicate, "reach");
  EXPECT_EQ(typed(d.derived[0].params), "?a - n ?b - n");
  EXPECT_EQ(cond(d.derived[0].body), "(or (edge ?a ?b) (exists (?c - n) (and (edge ?a ?c) (reach ?c ?b))))");
  EXPECT_EQ(d.derived[0].location.str(), "d.pddl:3:16");
}

TEST(PddlParser, ProblemSections) {
  Domain d = store_domain();
  Problem p;
  Diagnostics diag;
  ASSERT_TRUE(load_problem(d, R"((define (problem P1) (:domain STORE)
  (:requirements :timed-initial-literals)
  (:objects r1 - robot w1 w2 - waypoint milk - fridge-product)
  (:init (at r1 home) (= (battery r1) 60.5) (= (distance w1 w2) 10)
         (at 10.5 (cold w1)) (at 20 (not (cold w1))))
  (:goal (and (stored milk) (at r1 home)))
  (:metric minimize (+ (total-time) (* 2 (battery r1)))))
)",
                           p, diag))
      << messages(diag);
  EXPECT_EQ(p.name, "p1");
  EXPECT_EQ(p.domain_name, "store");
  EXPECT_EQ(p.domain_location.str(), "p.pddl:1:31");
  ASSERT_EQ(p.requirements.size(), 1u);
  EXPECT_EQ(typed(p.objects), "r1 - robot w1 - waypoint w2 - waypoint milk - fridge-product");
  ASSERT_EQ(p.init.size(), 5u);
  EXPECT_EQ(p.init[0].kind, InitElement::Kind::Atom);
  EXPECT_EQ(atom(p.init[0].atom), "(at r1 home)");
  EXPECT_EQ(p.init[1].kind, InitElement::Kind::FluentValue);
  EXPECT_EQ(atom(p.init[1].atom), "(battery r1)");
  EXPECT_EQ(p.init[1].value, 60.5);
  EXPECT_EQ(p.init[3].kind, InitElement::Kind::TimedLiteral);
  EXPECT_EQ(p.init[3].value, 10.5);
  EXPECT_FALSE(p.init[3].negated);
  EXPECT_EQ(p.init[4].kind, InitElement::Kind::TimedLiteral);
  EXPECT_TRUE(p.init[4].negated);
  EXPECT_EQ(atom(p.init[4].atom), "(cold w1)");
  EXPECT_EQ(p.init[4].location.str(), "p.pddl:5:30");
  EXPECT_EQ(cond(p.goal), "(and (stored milk) (at r1 home))");
  ASSERT_TRUE(p.metric.has_value());
  EXPECT_TRUE(p.metric->minimize);
  EXPECT_EQ(expr(p.metric->expr), "(+ (total-time) (* 2 (battery r1)))");
  EXPECT_TRUE(diag.all().empty()) << messages(diag);
}

TEST(PddlParser, MetricForms) {
  Domain d = store_domain();
  for (const char* metric :
       {"(:metric minimize total-time)", "(:metric minimize (total-time))", "(:metric maximize (- (battery r1)))"}) {
    Problem p;
    Diagnostics diag;
    std::string text = store_problem("", "(and)");
    text.insert(text.size() - 1, metric);
    ASSERT_TRUE(load_problem(d, text, p, diag)) << metric << "\n" << messages(diag);
    ASSERT_TRUE(p.metric.has_value());
    EXPECT_EQ(p.metric->minimize, metric[10] == 'i') << metric;
  }
}

TEST(PddlParser, CaseCommentsAndCrlf) {
  Domain d;
  Diagnostics diag;
  ASSERT_TRUE(
      load_domain("(DEFINE (DOMAIN Upper) ; comment (with parens\r\n"
                  "  (:REQUIREMENTS :Typing)\r\n  (:TYPES Robot)\r\n"
                  "  (:PREDICATES (Free ?R - ROBOT)) ;; (:action hidden)\r\n"
                  "  (:ACTION Go :PARAMETERS (?R - Robot) :PRECONDITION (FREE ?r) :EFFECT (NOT (Free ?R))))",
                  d, diag))
      << messages(diag);
  EXPECT_EQ(d.name, "upper");
  EXPECT_EQ(d.types[0].name, "robot");
  EXPECT_EQ(d.predicates[0].name, "free");
  EXPECT_EQ(d.actions[0].name, "go");
  EXPECT_EQ(cond(d.actions[0].condition), "(free ?r)");
  EXPECT_EQ(d.actions[0].condition.atom.location.str(), "d.pddl:5:55");
}

TEST(PddlParser, NegativeInitFactIsIgnoredWithAWarning) {
  Domain d = store_domain();
  Problem p;
  Diagnostics diag;
  ASSERT_TRUE(load_problem(d, store_problem("(free r1) (not (free r1))", "(free r1)"), p, diag)) << messages(diag);
  EXPECT_EQ(p.init.size(), 1u);
  EXPECT_EQ(warnings_only(diag), "p.pddl:3:20: warning: negative fact in :init ignored: facts not listed are false");
}

TEST(PddlParser, ObjectRedeclaredWithAnotherTypeHasBoth) {
  // Temporal machine shop: `kiln0 - kiln8` and `kiln0 - kiln20`.
  Domain d;
  Problem p;
  Diagnostics diag;
  ASSERT_TRUE(load_domain(R"((define (domain k) (:requirements :typing)
    (:types kiln8 kiln20 - kiln) (:predicates (small ?k - kiln8) (big ?k - kiln20))))",
                          d, diag));
  ASSERT_TRUE(load_problem(d, R"((define (problem k1) (:domain k)
    (:objects kiln0 - kiln8
              kiln0 - kiln20)
    (:init (small kiln0) (big kiln0)) (:goal (and))))",
                           p, diag))
      << messages(diag);
  ASSERT_EQ(p.objects.size(), 1u);
  EXPECT_EQ(typed(p.objects), "kiln0 - (either kiln8 kiln20)");
  EXPECT_EQ(warnings_only(diag),
            "p.pddl:3:15: warning: object 'kiln0' declared again with type 'kiln20': it has all the types it is "
            "declared with");
}

// -- errors, each at its line:col -------------------------------------------------------------------

TEST(PddlErrors, MissingCloseParenthesisPointsAtTheUnclosedDefineAndTheSwallowedSection) {
  Domain d;
  Diagnostics diag;
  EXPECT_FALSE(parse_domain_string(R"((define (domain t)
  (:predicates (p)
  (:action a :parameters () :precondition (p) :effect (not (p))))
)",
                                   "d.pddl", d, diag));
  EXPECT_EQ(messages(diag),
            "d.pddl:1:1: error: unbalanced parentheses: this '(' is never closed\n"
            "d.pddl:3:3: note: this section starts inside another one; a ')' is probably missing before it");
}

TEST(PddlErrors, ExtraCloseParenthesis) {
  Domain d;
  Diagnostics diag;
  EXPECT_FALSE(parse_domain_string("(define (domain t)\n  (:predicates (p)))\n)", "d.pddl", d, diag));
  EXPECT_EQ(messages(diag),
            "d.pddl:3:1: error: unexpected text after the end of '(define ...)'; one file holds one domain or problem");
  Diagnostics diag2;
  EXPECT_FALSE(parse_domain_string(") (define (domain t))", "d.pddl", d, diag2));
  EXPECT_EQ(messages(diag2), "d.pddl:1:1: error: unexpected ')': no '(' is open here");
}

TEST(PddlErrors, EmptyFileAndNotADefine) {
  Domain d;
  Diagnostics diag;
  EXPECT_FALSE(parse_domain_string("; nothing\n", "d.pddl", d, diag));
  EXPECT_EQ(messages(diag), "d.pddl:2:1: error: empty file: expected '(define ...)'");
  Diagnostics diag2;
  EXPECT_FALSE(parse_domain_string("(define (problem t))", "d.pddl", d, diag2));
  EXPECT_EQ(messages(diag2),
            "d.pddl:1:9: error: expected '(define (domain NAME) ...)', found '(problem ...)' after 'define'");
}

TEST(PddlErrors, NumbersOutOfRangeAndNestingTooDeep) {
  EXPECT_EQ(domain_errors("(define (domain t) (:requirements :durative-actions)\n"
                          "  (:durative-action a :duration (= ?duration 1e999)))"),
            "d.pddl:2:46: error: number '1e999' is out of range");
  EXPECT_EQ(domain_errors("(define (domain t) (:predicates " + std::string(600, '(') + std::string(600, ')') + "))"),
            "d.pddl:1:531: error: parentheses nested too deeply");
}

TEST(PddlErrors, UnknownSection) {
  EXPECT_EQ(domain_errors("(define (domain t)\n  (:predicates (p))\n  (:foo bar))"),
            "d.pddl:3:4: error: unknown section ':foo' in domain 't'");
  Domain d = store_domain();
  Problem p;
  Diagnostics diag;
  EXPECT_FALSE(load_problem(d, "(define (problem p) (:domain store) (:goal (and)) (:situation s))", p, diag));
  EXPECT_EQ(errors_only(diag), "p.pddl:1:52: error: unknown section ':situation' in problem 'p'");
}

TEST(PddlErrors, UnexpectedTokens) {
  EXPECT_EQ(domain_errors("(define (domain t) (:predicates (p ?x) ?y))"),
            "d.pddl:1:40: error: expected a predicate like '(name ?x - type)', found '?y'");
  EXPECT_EQ(domain_errors("(define (domain t) (:predicates (p x)))"),
            "d.pddl:1:36: error: expected a variable like ?x in the parameters of 'p', found 'x'");
  EXPECT_EQ(domain_errors("(define (domain t) (:requirements :durative-actions)\n"
                          "  (:durative-action a :parameters () :duration (= ?duration 1)\n"
                          "     :precondition ()))"),
            "d.pddl:3:6: error: unexpected ':precondition' in durative action 'a' (durative actions use ':condition')");
  EXPECT_EQ(domain_errors("(define (domain t) (:predicates (p)) (:action a :effect (or (p))))"),
            "d.pddl:1:58: error: 'or' is a condition, not an effect");
  EXPECT_EQ(domain_errors("(define (domain t) (:predicates (p)) (:action a :precondition (not (p) (p))))"),
            "d.pddl:1:63: error: 'not' takes one condition, given 2");
  EXPECT_EQ(domain_errors("(define (domain t) (:predicates (p ?x - )))"),
            "d.pddl:1:39: error: missing type after '-' in the parameters of 'p'");
}

TEST(PddlErrors, UndefinedType) {
  EXPECT_EQ(domain_errors("(define (domain t) (:requirements :typing) (:types a)\n"
                          "  (:predicates (p ?x - a ?y - b)))"),
            "d.pddl:2:26: error: undefined type 'b'");
  Domain d = store_domain();
  Problem p;
  Diagnostics diag;
  EXPECT_FALSE(
      load_problem(d, "(define (problem p) (:domain store)\n (:objects x - shelf) (:init) (:goal (and)))", p, diag));
  EXPECT_EQ(errors_only(diag), "p.pddl:2:12: error: undefined type 'shelf'");
}

TEST(PddlErrors, UndefinedPredicateAndFunctionAndArity) {
  EXPECT_EQ(domain_errors("(define (domain t) (:requirements :numeric-fluents) (:predicates (p ?x)) (:functions (f))\n"
                          "  (:action a :parameters (?x)\n"
                          "    :precondition (and (q ?x) (p) (f) (> (p ?x) 1))\n"
                          "    :effect (increase (g) 1)))"),
            "d.pddl:3:25: error: undefined predicate 'q'\n"
            "d.pddl:3:32: error: predicate 'p' takes 1 argument, given 0\n"
            "d.pddl:3:36: error: 'f' is a function, not a predicate\n"
            "d.pddl:3:43: error: 'p' is a predicate, not a function\n"
            "d.pddl:4:24: error: undefined function 'g'");
}

TEST(PddlErrors, UnboundVariable) {
  EXPECT_EQ(domain_errors("(define (domain t) (:predicates (p ?x) (q ?x ?y))\n"
                          "  (:action a :parameters (?x)\n"
                          "    :precondition (and (p ?y) (forall (?z) (q ?x ?z)))\n"
                          "    :effect (and (p ?z) (forall (?w) (p ?w)))))"),
            "d.pddl:3:27: error: variable '?y' is not bound by the parameters of action 'a' or a quantifier\n"
            "d.pddl:4:21: error: variable '?z' is not bound by the parameters of action 'a' or a quantifier");
  Domain d = store_domain();
  Problem p;
  Diagnostics diag;
  EXPECT_FALSE(load_problem(d, store_problem("", "(stored ?p)"), p, diag));
  EXPECT_EQ(errors_only(diag),
            "p.pddl:4:18: error: variable '?p' is not bound by a quantifier (goals have no parameters)");
}

TEST(PddlErrors, UndefinedConstantAndObject) {
  EXPECT_EQ(domain_errors("(define (domain t) (:constants c) (:predicates (p ?x))\n"
                          "  (:action a :parameters () :precondition (p c) :effect (p d)))"),
            "d.pddl:2:60: error: undefined constant 'd'");
  Domain d = store_domain();
  Problem p;
  Diagnostics diag;
  EXPECT_FALSE(load_problem(d, store_problem("(free r2) (= (battery r9) 3)", "(stored butter)"), p, diag));
  EXPECT_EQ(errors_only(diag),
            "p.pddl:3:16: error: undefined object 'r2'\n"
            "p.pddl:3:32: error: undefined object 'r9'\n"
            "p.pddl:4:18: error: undefined object 'butter'");
}

TEST(PddlErrors, Duplicates) {
  EXPECT_EQ(domain_errors("(define (domain t) (:predicates (p) (q)\n (p ?x))\n"
                          " (:action a :effect (q)) (:action a :effect (q)))"),
            "d.pddl:2:3: error: duplicate predicate 'p'\n"
            "d.pddl:3:35: error: duplicate action 'a'");
  Domain d = store_domain();
  Problem p;
  Diagnostics diag;
  EXPECT_FALSE(load_problem(
      d, "(define (problem p) (:domain store)\n (:objects r1 r2 - robot\n  r1 - robot) (:goal (and)))", p, diag));
  EXPECT_EQ(messages(diag),
            "p.pddl:3:3: error: duplicate object 'r1'\n"
            "p.pddl:2:12: note: previous declaration here");
}

TEST(PddlErrors, ProblemForAnotherDomain) {
  Domain d = store_domain();
  Problem p;
  Diagnostics diag;
  EXPECT_FALSE(load_problem(d, "(define (problem p)\n  (:domain shop)\n  (:goal (and)))", p, diag));
  EXPECT_EQ(messages(diag),
            "p.pddl:2:12: error: problem 'p' is for domain 'shop', but the domain is 'store'\n"
            "d.pddl:1:17: note: domain 'store' is declared here");
}

TEST(PddlErrors, ObjectOfTheWrongTypeInInitAndGoal) {
  Domain d = store_domain();
  Problem p;
  Diagnostics diag;
  // milk is a fridge-product, a product: fine for `stored`; w1 is not a robot.
  EXPECT_FALSE(load_problem(
      d, store_problem("(at w1 w2) (holding r1 milk) (= (battery milk) 1)", "(and (stored milk) (stored r1))"), p,
      diag));
  EXPECT_EQ(
      errors_only(diag),
      "p.pddl:3:14: error: argument 1 of predicate 'at' must be of type 'robot', but 'w1' is 'waypoint'\n"
      "p.pddl:3:51: error: argument 1 of function 'battery' must be of type 'robot', but 'milk' is 'fridge-product'\n"
      "p.pddl:4:37: error: argument 1 of predicate 'stored' must be of type 'product', but 'r1' is 'robot'");
}

TEST(PddlErrors, ConstantOfTheWrongTypeInAnAction) {
  EXPECT_EQ(
      domain_errors("(define (domain t) (:requirements :typing) (:types a b) (:constants ca - a)\n"
                    "  (:predicates (p ?x - b)) (:action x :parameters (?y - b) :precondition (p ?y) :effect (p ca)))"),
      "d.pddl:2:92: error: argument 1 of predicate 'p' must be of type 'b', but 'ca' is 'a'");
}

TEST(PddlErrors, NumericConstructsNeedNumericFluents) {
  EXPECT_EQ(domain_errors("(define (domain t) (:requirements :strips) (:functions (f)) (:predicates (p))\n"
                          "  (:action a :precondition (> (f) 1) :effect (increase (f) 1)))"),
            "d.pddl:2:28: error: numeric condition used without ':numeric-fluents' in :requirements");
  // Reported once per missing requirement, at its first use.
}

TEST(PddlErrors, StaticDurationFunctionsNeedNoNumericFluents) {
  // The IPC-2008 STRIPS temporal tracks (elevator) use functions in durations only.
  Domain d;
  Problem p;
  Diagnostics diag;
  ASSERT_TRUE(load_domain(R"((define (domain e) (:requirements :typing :durative-actions) (:types n)
    (:predicates (at ?a - n)) (:functions (travel ?a ?b - n) - number)
    (:durative-action go :parameters (?a ?b - n) :duration (= ?duration (travel ?a ?b))
      :condition (at start (at ?a)) :effect (and (at start (not (at ?a))) (at end (at ?b))))))",
                          d, diag))
      << messages(diag);
  ASSERT_TRUE(load_problem(d,
                           "(define (problem e1) (:domain e) (:objects n0 n1 - n)\n"
                           "  (:init (at n0) (= (travel n0 n1) 12)) (:goal (at n1)) (:metric minimize (total-time)))",
                           p, diag))
      << messages(diag);
  EXPECT_TRUE(diag.all().empty()) << messages(diag);
}

TEST(PddlErrors, UnsupportedAndUnknownRequirements) {
  EXPECT_EQ(domain_errors("(define (domain t)\n  (:requirements :strips :preferences :object-fluents :time :frobs))"),
            "d.pddl:2:26: error: requirement ':preferences' is not supported by restock\n"
            "d.pddl:2:39: error: requirement ':object-fluents' is not supported by restock\n"
            "d.pddl:2:55: error: requirement ':time' is not supported by restock\n"
            "d.pddl:2:61: error: unknown requirement ':frobs'");
}

TEST(PddlErrors, UnsupportedConstructsAreNamed) {
  EXPECT_EQ(domain_errors("(define (domain t) (:predicates (p))\n  (:action a :precondition (preference p1 (p))))"),
            "d.pddl:2:29: error: preferences (PDDL 3) are not supported by restock (requirement ':preferences')");
  EXPECT_EQ(domain_errors("(define (domain t) (:constraints (always (p))))"),
            "d.pddl:1:21: error: ':constraints' (PDDL 3) is not supported by restock (requirement ':constraints')");
  EXPECT_EQ(domain_errors("(define (domain t) (:process fill))"),
            "d.pddl:1:21: error: ':process' (PDDL+) is not supported by restock (requirement ':processes')");
  EXPECT_EQ(
      domain_errors("(define (domain t) (:requirements :durative-actions :numeric-fluents) (:functions (v))\n"
                    "  (:durative-action a :parameters () :duration (>= ?duration 0) :condition ()\n"
                    "   :effect (increase (v) (* #t 2))))"),
      "d.pddl:3:29: error: continuous effects (#t) are not supported by restock (requirement ':continuous-effects')");
  EXPECT_EQ(domain_errors("(define (domain t) (:requirements :numeric-fluents) (:types c)\n"
                          "  (:functions (loc ?x) - c))"),
            "d.pddl:2:16: error: function 'loc' has type 'c': object fluents are not supported by restock "
            "(requirement ':object-fluents')");
  Domain d = store_domain();
  Problem p;
  Diagnostics diag;
  EXPECT_FALSE(load_problem(d, store_problem("(at 5 (= (battery r1) 3))", "(and)"), p, diag));
  EXPECT_EQ(errors_only(diag),
            "p.pddl:3:16: error: timed initial fluents '(at T (= (f) V))' are not supported by restock (PDDL 2.1 has "
            "timed literals only)");
  Diagnostics diag2;
  EXPECT_FALSE(load_problem(d, store_problem("(= (battery r1) w1)", "(and)"), p, diag2));
  EXPECT_EQ(errors_only(diag2),
            "p.pddl:3:26: error: 'battery' is given the object 'w1': object fluents are not supported by restock "
            "(requirement ':object-fluents')");
}

TEST(PddlErrors, AtEndDurationConstraintIsRefused) {
  EXPECT_EQ(domain_errors(
                "(define (domain t) (:requirements :durative-actions :duration-inequalities)\n"
                "  (:durative-action a :parameters () :duration (at end (<= ?duration 4)) :condition () :effect ()))"),
            "d.pddl:2:48: error: duration constraints '(at end ...)' are not supported by restock (in durative action "
            "'a')");
}

TEST(PddlErrors, SloppyRequirementsAreWarnings) {
  Domain d;
  Diagnostics diag;
  ASSERT_TRUE(load_domain(R"((define (domain t) (:requirements :strips)
    (:types r) (:predicates (p ?x - r) (q ?x - r))
    (:durative-action a :parameters (?x ?y - r) :duration (= ?duration 1)
      :condition (and (at start (not (p ?x))) (at start (not (= ?x ?y))) (at start (or (p ?x) (q ?y))))
      :effect (and (at end (when (p ?y) (q ?x)))))))",
                          d, diag))
      << messages(diag);
  EXPECT_EQ(warnings_only(diag),
            "d.pddl:2:13: warning: ':types' used without ':typing' in :requirements\n"
            "d.pddl:3:23: warning: durative action 'a' used without ':durative-actions' in :requirements\n"
            "d.pddl:4:33: warning: negative condition used without ':negative-preconditions' in :requirements\n"
            "d.pddl:4:62: warning: '=' used without ':equality' in :requirements\n"
            "d.pddl:4:84: warning: 'or' used without ':disjunctive-preconditions' in :requirements\n"
            "d.pddl:5:28: warning: 'when' used without ':conditional-effects' in :requirements");
}

TEST(PddlErrors, AdlQuantifiedAndFluentsImplyTheirParts) {
  for (const char* reqs :
       {":adl :durative-actions :fluents",
        ":typing :negative-preconditions :disjunctive-preconditions :equality :quantified-preconditions "
        ":conditional-effects :durative-actions :numeric-fluents"}) {
    Domain d;
    Diagnostics diag;
    std::string text = std::string("(define (domain t) (:requirements ") + reqs + R"()
      (:types r) (:predicates (p ?x - r)) (:functions (f))
      (:durative-action a :parameters (?x ?y - r) :duration (= ?duration 1)
        :condition (and (at start (not (p ?x))) (at start (not (= ?x ?y))) (at start (or (p ?x) (> (f) 1)))
                        (at start (exists (?z - r) (p ?z))) (at start (forall (?z - r) (imply (p ?z) (p ?x)))))
        :effect (and (forall (?z - r) (at end (when (p ?y) (p ?z)))) (at end (increase (f) 1))))))";
    ASSERT_TRUE(load_domain(text, d, diag)) << messages(diag);
    EXPECT_TRUE(diag.all().empty()) << reqs << "\n" << messages(diag);
  }
}

TEST(PddlErrors, TimeSpecifiersWhereTheyBelong) {
  EXPECT_EQ(domain_errors("(define (domain t) (:requirements :durative-actions) (:predicates (p) (q))\n"
                          "  (:durative-action a :parameters () :duration (= ?duration 1)\n"
                          "    :condition (and (p) (at start (at end (q))))\n"
                          "    :effect (and (q) (at end (not (p)))))\n"
                          "  (:action b :precondition (at start (p)) :effect (at end (q))))"),
            "d.pddl:3:21: error: condition of durative action 'a' is not inside '(at start ...)', '(over all ...)' or "
            "'(at end ...)'\n"
            "d.pddl:3:35: error: '(at end ...)' inside another time specifier in durative action 'a'\n"
            "d.pddl:4:18: error: effect of durative action 'a' is not inside '(at start ...)', '(over all ...)' or "
            "'(at end ...)'\n"
            "d.pddl:5:28: error: '(at start ...)' in action 'b'; time specifiers belong to durative actions\n"
            "d.pddl:5:51: error: '(at end ...)' in action 'b'; time specifiers belong to durative actions");
  EXPECT_EQ(domain_errors("(define (domain t) (:predicates (p))\n"
                          "  (:action a :effect (at end (p))))"),
            "d.pddl:2:22: error: '(at end ...)' in action 'a'; time specifiers belong to durative actions");
  EXPECT_EQ(
      domain_errors("(define (domain t) (:requirements :durative-actions) (:predicates (p))\n"
                    "  (:durative-action a :duration (= ?duration 1) :effect (over all (p))))"),
      "d.pddl:2:57: error: '(over all ...)' is for conditions; effects happen '(at start ...)' or '(at end ...)'");
}

TEST(PddlErrors, DurationAndTotalTimeWhereTheyBelong) {
  EXPECT_EQ(
      domain_errors(
          "(define (domain t) (:requirements :durative-actions :numeric-fluents) (:functions (f))\n"
          "  (:durative-action a :duration (= ?duration (* 2 ?duration)) :condition (at start (> (f) total-time)))\n"
          "  (:action b :effect (increase (f) ?duration)))"),
      "d.pddl:2:51: error: ?duration cannot appear in its own duration constraint\n"
      "d.pddl:2:91: error: total-time is only defined in :metric\n"
      "d.pddl:3:36: error: ?duration is only defined in durative actions");
}

TEST(PddlErrors, DerivedPredicateRules) {
  EXPECT_EQ(domain_errors("(define (domain t) (:requirements :derived-predicates) (:predicates (p ?x) (d ?x))\n"
                          "  (:derived (d ?x) (p ?x)) (:derived (e ?x) (p ?x)) (:derived (p ?x ?y) (p ?y))\n"
                          "  (:action a :parameters (?x) :effect (d ?x)))"),
            "d.pddl:2:39: error: derived predicate 'e' is not declared in :predicates\n"
            "d.pddl:2:64: error: derived predicate 'p' has 2 parameters, but :predicates declares 1\n"
            "d.pddl:3:40: error: derived predicate 'd' cannot be changed by an effect");
  EXPECT_EQ(domain_errors("(define (domain t) (:predicates (p ?x) (d ?x))\n  (:derived (d ?x) (p ?x)))"),
            "d.pddl:2:14: error: derived predicate 'd' used without ':derived-predicates' in :requirements");
}

TEST(PddlErrors, MissingFile) {
  Domain d;
  Diagnostics diag;
  EXPECT_FALSE(parse_domain_file("/nonexistent/domain.pddl", d, diag));
  EXPECT_EQ(messages(diag), "/nonexistent/domain.pddl: error: cannot open PDDL file");
}

TEST(PddlErrors, MessagesQuoteTheSourceLine) {
  Domain d;
  Diagnostics diag;
  EXPECT_FALSE(load_domain("(define (domain t)\n\t(:predicates (p ?x - thing)))", d, diag));
  EXPECT_EQ(diag.format_all(),
            "d.pddl:2:18: error: undefined type 'thing'\n  \t(:predicates (p ?x - thing)))\n  \t                ^\n");
}

TEST(PddlErrors, SeveralFluentValuesWarnAndTheLaterCounts) {
  Domain d = store_domain();
  Problem p;
  Diagnostics diag;
  ASSERT_TRUE(load_problem(d, store_problem("(= (battery r1) 2)\n (= (battery r1) 4)", "(and)"), p, diag))
      << messages(diag);
  EXPECT_EQ(warnings_only(diag),
            "p.pddl:4:2: warning: fluent '(battery r1)' is given a second value in :init; the later value 4 replaces 2 "
            "(given at line 3)");
}

// -- golden domains ---------------------------------------------------------------------------------

TEST(PddlGolden, StoreDomainAndProblem) {
  Domain d = store_domain();
  EXPECT_EQ(write(d), R"((define (domain store)
(:requirements :strips :typing :durative-actions :numeric-fluents :negative-preconditions)
(:types robot - object waypoint - object product - object fridge-product - product)
(:constants home - waypoint)
(:predicates (at ?r - robot ?w - waypoint) (holding ?r - robot ?p - product) (cold ?w - waypoint) (stored ?p - product) (free ?r - robot))
(:functions (battery ?r - robot) - number (distance ?a - waypoint ?b - waypoint) - number)
(:durative-action move :parameters (?r - robot ?from - waypoint ?to - waypoint) :duration (and (= ?duration (distance ?from ?to))) :condition (and (at start (at ?r ?from)) (at start (>= (battery ?r) 10))) :effect (and (at start (not (at ?r ?from))) (at end (at ?r ?to)) (at start (decrease (battery ?r) 10))))
))");
  Problem p;
  Diagnostics diag;
  ASSERT_TRUE(load_problem(
      d, store_problem("(at r1 w1) (= (battery r1) 80) (at 30 (cold w2))", "(and (stored milk) (not (free r1)))"), p,
      diag))
      << messages(diag);
  EXPECT_EQ(write(p), R"((define (problem p1) (:domain store)
(:objects r1 - robot w1 - waypoint w2 - waypoint milk - fridge-product bread - product)
(:init (at r1 w1) (= (battery r1) 80) (at 30 (cold w2)))
(:goal (and (stored milk) (not (free r1))))))");
}

fs::path benchmark_root() { return fs::path(RESTOCK_SOURCE_DIR) / ".." / "shared" / "benchmarks" / "pddl"; }

TEST(PddlGolden, RestockFeatureDomains) {
  fs::path root = benchmark_root() / "restock-features";
  if (!fs::exists(root)) GTEST_SKIP() << "no shared benchmarks at " << root;
  Domain cond_domain, disj_domain;
  Diagnostics diag;
  ASSERT_TRUE(parse_domain_file((root / "cond" / "domain.pddl").string(), cond_domain, diag)) << messages(diag);
  ASSERT_TRUE(parse_domain_file((root / "disj" / "domain.pddl").string(), disj_domain, diag)) << messages(diag);
  const Action& place = cond_domain.actions.back();
  EXPECT_EQ(place.name, "place");
  EXPECT_EQ(eff(place.effect),
            "(and (at start (not (can_move ?r))) (at end (not (is_holding ?r ?o))) (at end (not (not_free ?r))) "
            "(at end (free ?r)) (at end (object-at ?o ?wp)) (at end (can_move ?r)) "
            "(when (and (at start (shelf_table ?wp)) (at start (is_full ?o)) (at start (is_not_refrigerated ?o))) (at "
            "end (stored ?o))) "
            "(when (and (at start (bin_table ?wp)) (at start (is_not_full ?o))) (at end (stored ?o))) "
            "(when (and (at start (refrigerated_table ?wp)) (at start (is_full ?o)) (at start (is_refrigerated ?o))) "
            "(at end (stored ?o))))");
  EXPECT_EQ(
      cond(disj_domain.actions.back().condition),
      "(and (at start (is_holding ?r ?o)) (at start (not (free ?r))) (at start (can_move ?r)) (over all (robot-at ?r "
      "?wp)) "
      "(at start (or (and (shelf_table ?wp) (is_full ?o) (not (is_refrigerated ?o))) "
      "(and (bin_table ?wp) (not (is_full ?o))) (and (refrigerated_table ?wp) (is_full ?o) (is_refrigerated ?o)))))");
  // `(:types waypoint robot object)`: object is built in and not listed again.
  EXPECT_EQ(cond_domain.types.size(), 2u);
}

TEST(PddlGolden, WrittenDomainsReadBackTheSame) {
  // Printing, reading the print and printing again changes nothing: no construct is dropped.
  fs::path root = benchmark_root();
  if (!fs::exists(root)) GTEST_SKIP() << "no shared benchmarks at " << root;
  std::vector<fs::path> domains;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    if (entry.path().extension() == ".pddl" && entry.path().filename().string().rfind("domain", 0) == 0) {
      domains.push_back(entry.path());
    }
  }
  ASSERT_GT(domains.size(), 50u);
  for (const fs::path& path : domains) {
    Domain first, second;
    Diagnostics diag;
    ASSERT_TRUE(parse_domain_file(path.string(), first, diag)) << messages(diag);
    std::string once = write(first);
    ASSERT_TRUE(parse_domain_string(once, path.string() + ".written", second, diag)) << messages(diag) << once;
    EXPECT_EQ(write(second), once) << path;
  }
}

// -- the shared benchmark folder --------------------------------------------------------------------

struct BenchmarkCase {
  fs::path domain, problem;
};

/// Every domain with its instances: `domain.pddl` or `domains/domain-K.pddl` for `instances/instance-K.pddl`,
/// plus restock's own `domain.pddl` + `problem.pddl`.
std::vector<BenchmarkCase> benchmark_cases(const fs::path& root) {
  std::vector<BenchmarkCase> cases;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    if (!entry.is_directory()) continue;
    const fs::path& dir = entry.path();
    if (fs::exists(dir / "problem.pddl") && fs::exists(dir / "domain.pddl")) {
      cases.push_back({dir / "domain.pddl", dir / "problem.pddl"});
    }
    if (!fs::exists(dir / "instances")) continue;
    for (const auto& inst : fs::directory_iterator(dir / "instances")) {
      std::string stem = inst.path().stem().string();  // instance-K
      std::string k = stem.substr(stem.find('-') + 1);
      fs::path domain =
          fs::exists(dir / "domain.pddl") ? dir / "domain.pddl" : dir / "domains" / ("domain-" + k + ".pddl");
      cases.push_back({domain, inst.path()});
    }
  }
  std::sort(cases.begin(), cases.end(),
            [](const BenchmarkCase& a, const BenchmarkCase& b) { return a.problem < b.problem; });
  return cases;
}

TEST(PddlBenchmarks, EveryDomainAndInstanceParsesAndChecksCleanly) {
  fs::path root = benchmark_root();
  if (!fs::exists(root)) GTEST_SKIP() << "no shared benchmarks at " << root;
  std::vector<BenchmarkCase> cases = benchmark_cases(root);
  ASSERT_GT(cases.size(), 1000u);
  std::size_t checked = 0;
  for (const BenchmarkCase& c : cases) {
    Domain d;
    Problem p;
    Diagnostics diag;
    bool ok = parse_domain_file(c.domain.string(), d, diag) && check_domain(d, diag) &&
              parse_problem_file(c.problem.string(), p, diag) && check_problem(d, p, diag);
    EXPECT_TRUE(ok && !diag.has_errors()) << c.problem << "\n" << messages(diag);
    ++checked;
  }
  EXPECT_EQ(checked, cases.size());
}

TEST(PddlBenchmarks, LargestInstanceParsesWellUnderASecond) {
  fs::path root = benchmark_root();
  if (!fs::exists(root)) GTEST_SKIP() << "no shared benchmarks at " << root;
  BenchmarkCase largest;
  std::uintmax_t size = 0;
  for (const BenchmarkCase& c : benchmark_cases(root)) {
    if (fs::file_size(c.problem) > size) {
      size = fs::file_size(c.problem);
      largest = c;
    }
  }
  Domain d;
  Problem p;
  Diagnostics diag;
  // CPU time: a loaded machine stretches the wall clock, not the work.
  std::clock_t start = std::clock();
  ASSERT_TRUE(parse_domain_file(largest.domain.string(), d, diag) && check_domain(d, diag) &&
              parse_problem_file(largest.problem.string(), p, diag) && check_problem(d, p, diag))
      << messages(diag);
  double seconds = static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC;
  EXPECT_LT(seconds, 0.25) << largest.problem << " (" << size << " bytes)";
  EXPECT_GT(p.init.size(), 1000u);
}

}  // namespace
}  // namespace restock::planner::pddl
