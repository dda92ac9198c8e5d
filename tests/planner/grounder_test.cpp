// Unit tests of the grounder: relaxed reachability decides which actions exist, static facts and
// equality are simplified away, ADL conditions (negation, disjunction, quantifiers over typed
// objects, implication), conditional effects, numeric fluents, durative actions, timed initial
// literals, derived predicates and unreachable goals; and the relaxed exploration's Datalog
// program runs on restock's reasoner.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>

#include "planner/ground/grounder.h"
#include "planner/pddl/parser.h"
#include "planner/task.h"
#include "reasoner/diagnostics.h"
#include "reasoner/engine.h"

namespace restock::planner {
namespace {

struct Loaded {
  pddl::Domain domain;
  pddl::Problem problem;
};

Loaded load(const std::string& domain_text, const std::string& problem_text) {
  Loaded t;
  reasoner::Diagnostics diag;
  bool ok = pddl::parse_domain_string(domain_text, "domain.pddl", t.domain, diag) &&
            pddl::parse_problem_string(problem_text, "problem.pddl", t.problem, diag) &&
            pddl::check_domain(t.domain, diag) && pddl::check_problem(t.domain, t.problem, diag);
  EXPECT_TRUE(ok) << diag.format_all(false);
  return t;
}

GroundTask ground_ok(const std::string& domain_text, const std::string& problem_text) {
  Loaded t = load(domain_text, problem_text);
  reasoner::Diagnostics diag;
  auto task = ground(t.domain, t.problem, diag);
  EXPECT_TRUE(task.has_value()) << diag.format_all(false);
  EXPECT_FALSE(diag.has_errors()) << diag.format_all(false);
  return task ? std::move(*task) : GroundTask{};
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// restock's clean domain with fixed durations, as the search tests reason about exact makespans.
std::string fixtures_dir() { return std::string(RESTOCK_SOURCE_DIR) + "/tests/planner/fixtures/fixed-durations-"; }

// --- rendering ground structures, so that tests can compare them as text ----------------------

std::string show(const NumTerm& t, const GroundTask& task) {
  std::ostringstream out;
  switch (t.kind) {
    case NumTerm::Kind::Const: out << t.value; return out.str();
    case NumTerm::Kind::Fluent: return task.fluent_names.at(t.fluent);
    case NumTerm::Kind::Duration: return "?duration";
    case NumTerm::Kind::Neg: return "(- " + show(t.operands.at(0), task) + ")";
    default: break;
  }
  const char* op = t.kind == NumTerm::Kind::Add   ? "+"
                   : t.kind == NumTerm::Kind::Sub ? "-"
                   : t.kind == NumTerm::Kind::Mul ? "*"
                                                  : "/";
  return std::string("(") + op + " " + show(t.operands.at(0), task) + " " + show(t.operands.at(1), task) + ")";
}

std::string show(const Formula& f, const GroundTask& task) {
  switch (f.kind) {
    case Formula::Kind::True: return "true";
    case Formula::Kind::False: return "false";
    case Formula::Kind::Atom: return task.atom_names.at(f.atom);
    case Formula::Kind::NotAtom: return "(not " + task.atom_names.at(f.atom) + ")";
    case Formula::Kind::And:
    case Formula::Kind::Or: {
      std::string out = f.kind == Formula::Kind::And ? "(and" : "(or";
      for (const auto& c : f.children) out += " " + show(c, task);
      return out + ")";
    }
    case Formula::Kind::Compare: {
      const char* ops[] = {"<", "<=", "=", ">=", ">"};
      return std::string("(") + ops[static_cast<int>(f.op)] + " " + show(f.lhs, task) + " " + show(f.rhs, task) + ")";
    }
  }
  return "?";
}

std::string show_atoms(const std::vector<AtomId>& atoms, const GroundTask& task) {
  std::vector<std::string> names;
  for (auto a : atoms) names.push_back(task.atom_names.at(a));
  std::sort(names.begin(), names.end());
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : " ") + n;
  return out;
}

std::set<std::string> labels(const GroundTask& task) {
  std::set<std::string> out;
  for (const auto& a : task.actions) out.insert(a.label());
  return out;
}

const GroundAction* action(const GroundTask& task, const std::string& label) {
  for (const auto& a : task.actions)
    if (a.label() == label) return &a;
  return nullptr;
}

bool has_atom(const GroundTask& task, const std::string& name) {
  return std::find(task.atom_names.begin(), task.atom_names.end(), name) != task.atom_names.end();
}

AtomId atom(const GroundTask& task, const std::string& name) {
  auto it = std::find(task.atom_names.begin(), task.atom_names.end(), name);
  EXPECT_NE(it, task.atom_names.end()) << "no atom " << name;
  return static_cast<AtomId>(it - task.atom_names.begin());
}

/// Whether a formula mentions an atom whose name starts with `prefix` (e.g. "(road ").
bool mentions(const Formula& f, const GroundTask& task, const std::string& prefix) {
  if ((f.kind == Formula::Kind::Atom || f.kind == Formula::Kind::NotAtom) &&
      task.atom_names.at(f.atom).rfind(prefix, 0) == 0)
    return true;
  for (const auto& c : f.children)
    if (mentions(c, task, prefix)) return true;
  return false;
}

// ---------------------------------------------------------------------------------------------
// Reachability

const char* kRoads = R"(
(define (domain roads)
  (:requirements :strips :typing :negative-preconditions)
  (:types place)
  (:predicates (at ?p - place) (road ?a ?b - place) (visited ?p - place) (key) (door-open) (inside))
  (:action drive
    :parameters (?a ?b - place)
    :precondition (and (at ?a) (road ?a ?b))
    :effect (and (not (at ?a)) (at ?b) (visited ?b)))
  (:action open-door
    :parameters ()
    :precondition (key)
    :effect (door-open))
  (:action enter
    :parameters ()
    :precondition (door-open)
    :effect (inside)))
)";

TEST(Grounder, StaticPreconditionFalseInInitLeavesTheActionOut) {
  GroundTask task = ground_ok(kRoads,
                              "(define (problem p) (:domain roads) (:objects a b c d - place)\n"
                              "  (:init (at a) (road a b) (road b c) (road d a))\n"
                              "  (:goal (at c)))");
  // Only the roads out of reachable places: (drive d a) needs (at d), which nothing adds.
  std::set<std::string> drives;
  for (const auto& a : task.actions)
    if (a.name == "drive") drives.insert(a.label());
  EXPECT_EQ(drives, (std::set<std::string>{"(drive a b)", "(drive b c)"}));
  EXPECT_FALSE(has_atom(task, "(at d)"));
  EXPECT_TRUE(has_atom(task, "(at c)"));
}

TEST(Grounder, ActionNeedingAnAtomNoActionAddsIsAbsent) {
  GroundTask task = ground_ok(kRoads,
                              "(define (problem p) (:domain roads) (:objects a - place)\n"
                              "  (:init (at a)) (:goal (inside)))");
  // (key) is neither in init nor added by anything: open-door, and enter after it, never apply.
  EXPECT_EQ(action(task, "(open-door)"), nullptr);
  EXPECT_EQ(action(task, "(enter)"), nullptr);
  EXPECT_TRUE(task.actions.empty()) << task.actions.size() << " actions";
  // ... and with the key, the chain open-door -> enter is reachable.
  GroundTask with_key = ground_ok(kRoads,
                                  "(define (problem p) (:domain roads) (:objects a - place)\n"
                                  "  (:init (at a) (key)) (:goal (inside)))");
  EXPECT_EQ(labels(with_key), (std::set<std::string>{"(open-door)", "(enter)"}));
  ASSERT_NE(action(with_key, "(enter)"), nullptr);
  EXPECT_EQ(show(action(with_key, "(enter)")->start.condition, with_key), "(door-open)");
  // (key) never changes: open-door's precondition is simply true.
  EXPECT_EQ(show(action(with_key, "(open-door)")->start.condition, with_key), "true");
}

TEST(Grounder, StaticPredicatesAreSimplifiedAway) {
  GroundTask task = ground_ok(kRoads,
                              "(define (problem p) (:domain roads) (:objects a b c - place)\n"
                              "  (:init (at a) (road a b) (road b c) (road c a))\n"
                              "  (:goal (visited a)))");
  ASSERT_EQ(task.actions.size(), 3u);
  for (const auto& a : task.actions) {
    EXPECT_FALSE(mentions(a.start.condition, task, "(road ")) << a.label() << ": " << show(a.start.condition, task);
    EXPECT_EQ(show(a.start.condition, task), "(at " + a.args[0] + ")") << a.label();
  }
  for (const auto& name : task.atom_names) EXPECT_EQ(name.rfind("(road ", 0), std::string::npos) << name;
  const GroundAction* d = action(task, "(drive a b)");
  ASSERT_NE(d, nullptr);
  ASSERT_FALSE(d->start.effects.empty());
  EXPECT_EQ(show_atoms(d->start.effects[0].add, task), "(at b) (visited b)");
  EXPECT_EQ(show_atoms(d->start.effects[0].del, task), "(at a)");
  EXPECT_TRUE(task.init[atom(task, "(at a)")]);
  EXPECT_FALSE(task.init[atom(task, "(at b)")]);
}

const char* kLocks = R"(
(define (domain locks)
  (:requirements :strips :typing :negative-preconditions)
  (:types door)
  (:predicates (locked ?d - door) (open ?d - door) (jammed ?d - door))
  (:action unlock :parameters (?d - door) :precondition (locked ?d) :effect (not (locked ?d)))
  (:action open
    :parameters (?d - door)
    :precondition (and (not (locked ?d)) (not (jammed ?d)))
    :effect (open ?d)))
)";

TEST(Grounder, NegativePreconditionsBecomeNotAtomOrFoldAway) {
  GroundTask task = ground_ok(kLocks,
                              "(define (problem p) (:domain locks) (:objects d1 d2 d3 - door)\n"
                              "  (:init (locked d1) (jammed d3)) (:goal (open d1)))");
  // (locked ?d) changes: a NotAtom; (jammed ?d) is static: decided now.
  const GroundAction* o1 = action(task, "(open d1)");
  ASSERT_NE(o1, nullptr);
  ASSERT_EQ(o1->start.condition.kind, Formula::Kind::NotAtom) << show(o1->start.condition, task);
  EXPECT_EQ(task.atom_names[o1->start.condition.atom], "(locked d1)");
  // d2 was never locked and nothing locks it: (locked d2) is false in every state.
  const GroundAction* o2 = action(task, "(open d2)");
  ASSERT_NE(o2, nullptr);
  EXPECT_EQ(show(o2->start.condition, task), "true");
  // d3 is jammed: opening it is impossible.
  EXPECT_EQ(action(task, "(open d3)"), nullptr);
  EXPECT_EQ(labels(task), (std::set<std::string>{"(unlock d1)", "(open d1)", "(open d2)"}));
  // The relaxation counts a negative condition as true.
  EXPECT_EQ(o1->start.relaxed_condition, (std::vector<std::vector<AtomId>>{{}}));
}

// ---------------------------------------------------------------------------------------------
// ADL conditions

const char* kAdl = R"(
(define (domain adl)
  (:requirements :adl)
  (:types vehicle - object truck car - vehicle person place crate box - object)
  (:predicates (at ?x - object ?p - place) (p ?x - object) (q ?x - object) (s ?x - object)
               (flag ?x - object) (done ?x - object) (pair ?x ?y - object) (link ?x ?y - place) (ping))
  (:action set-p :parameters (?x - object) :precondition (s ?x) :effect (p ?x))
  (:action set-q :parameters (?x - object) :precondition (s ?x) :effect (q ?x))
  (:action either-pq
    :parameters (?x - object)
    :precondition (or (p ?x) (q ?x))
    :effect (done ?x))
  (:action any-vehicle
    :parameters (?l - place)
    :precondition (exists (?v - vehicle) (at ?v ?l))
    :effect (flag ?l))
  (:action all-packed
    :parameters (?l - place)
    :precondition (forall (?c - (either crate box)) (p ?c))
    :effect (done ?l))
  (:action implied
    :parameters (?x - object)
    :precondition (imply (p ?x) (q ?x))
    :effect (flag ?x))
  (:action implied-static
    :parameters (?x - place)
    :precondition (and (s ?x) (imply (s ?x) (q ?x)))
    :effect (flag ?x))
  (:action same
    :parameters (?x ?y - place)
    :precondition (= ?x ?y)
    :effect (pair ?x ?y))
  (:action different
    :parameters (?x ?y - place)
    :precondition (and (not (= ?x ?y)) (link ?x ?y))
    :effect (pair ?x ?y))
  (:action tag :parameters (?x - (either truck crate)) :precondition (s ?x) :effect (flag ?x))
  (:action honk :parameters (?v - vehicle) :precondition (s ?v) :effect (flag ?v))
  (:action anything :parameters () :effect (ping)))
)";

const char* kAdlProblem = R"(
(define (problem p) (:domain adl)
  (:objects t1 - truck c1 - car alice - person l1 l2 - place k1 - crate b1 - box)
  (:init (s t1) (s c1) (s alice) (s k1) (s b1) (s l1)
         (at t1 l1) (at c1 l1) (at alice l2)
         (link l1 l2) (link l2 l2))
  (:goal (done t1)))
)";

TEST(Grounder, DisjunctionIsAnOrWithOneRelaxedAlternativePerDisjunct) {
  GroundTask task = ground_ok(kAdl, kAdlProblem);
  const GroundAction* a = action(task, "(either-pq t1)");
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(show(a->start.condition, task), "(or (p t1) (q t1))");
  std::vector<std::vector<AtomId>> expected = {{atom(task, "(p t1)")}, {atom(task, "(q t1)")}};
  std::sort(expected.begin(), expected.end());
  auto relaxed = a->start.relaxed_condition;
  std::sort(relaxed.begin(), relaxed.end());
  EXPECT_EQ(relaxed, expected);
}

TEST(Grounder, ExistsRangesOverSubtypesOnly) {
  GroundTask task = ground_ok(kAdl, kAdlProblem);
  // vehicles are t1 (truck) and c1 (car), not alice (person).
  const GroundAction* l1 = action(task, "(any-vehicle l1)");
  ASSERT_NE(l1, nullptr);
  // (at ...) is static here (no action changes it): at l1 there is a vehicle, so the condition is true.
  EXPECT_EQ(show(l1->start.condition, task), "true");
  // At l2 there is only a person: the action is not grounded at all.
  EXPECT_EQ(action(task, "(any-vehicle l2)"), nullptr);
}

const char* kMoving = R"(
(define (domain moving)
  (:requirements :adl)
  (:types vehicle - object truck car - vehicle person place - object)
  (:predicates (at ?x - object ?p - place) (flag ?p - place))
  (:action go :parameters (?x - object ?a ?b - place) :precondition (at ?x ?a) :effect (and (not (at ?x ?a)) (at ?x ?b)))
  (:action any-vehicle
    :parameters (?l - place)
    :precondition (exists (?v - vehicle) (at ?v ?l))
    :effect (flag ?l)))
)";

TEST(Grounder, ExistsOverAChangingPredicateBecomesAnOrOverTheTypesObjects) {
  GroundTask task = ground_ok(kMoving,
                              "(define (problem p) (:domain moving)\n"
                              "  (:objects t1 - truck c1 - car alice - person l1 l2 - place)\n"
                              "  (:init (at t1 l1) (at c1 l2) (at alice l1)) (:goal (flag l2)))");
  const GroundAction* a = action(task, "(any-vehicle l2)");
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(show(a->start.condition, task), "(or (at c1 l2) (at t1 l2))");
  EXPECT_FALSE(mentions(a->start.condition, task, "(at alice")) << show(a->start.condition, task);
  EXPECT_EQ(a->start.relaxed_condition.size(), 2u);
}

TEST(Grounder, ParametersRangeOverSubtypesAndEitherTypes) {
  GroundTask task = ground_ok(kAdl, kAdlProblem);
  std::set<std::string> tag, honk;
  for (const auto& a : task.actions) {
    if (a.name == "tag") tag.insert(a.label());
    if (a.name == "honk") honk.insert(a.label());
  }
  EXPECT_EQ(tag, (std::set<std::string>{"(tag k1)", "(tag t1)"}));
  EXPECT_EQ(honk, (std::set<std::string>{"(honk c1)", "(honk t1)"}));
  // Without parameters or precondition: grounded once, unconditionally.
  const GroundAction* any = action(task, "(anything)");
  ASSERT_NE(any, nullptr);
  EXPECT_EQ(show(any->start.condition, task), "true");
  // set-p applies to every object with (s ?x), whatever its type.
  for (const char* o : {"t1", "c1", "alice", "k1", "b1", "l1"})
    EXPECT_NE(action(task, std::string("(set-p ") + o + ")"), nullptr) << o;
  EXPECT_EQ(action(task, "(set-p l2)"), nullptr);
}

TEST(Grounder, ForallOverEitherTypeIsAnAndOverBothTypes) {
  GroundTask task = ground_ok(kAdl, kAdlProblem);
  const GroundAction* a = action(task, "(all-packed l1)");
  ASSERT_NE(a, nullptr);
  // crates and boxes: k1 and b1; not the truck, the car or the person.
  EXPECT_EQ(show(a->start.condition, task), "(and (p b1) (p k1))");
}

TEST(Grounder, ImplicationIsNotAntecedentOrConsequent) {
  GroundTask task = ground_ok(kAdl, kAdlProblem);
  const GroundAction* a = action(task, "(implied t1)");
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(show(a->start.condition, task), "(or (not (p t1)) (q t1))");
  // With a static antecedent that holds, the implication is its consequent.
  const GroundAction* b = action(task, "(implied-static l1)");
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(show(b->start.condition, task), "(q l1)");
  // Static antecedent false (l2 has no (s l2)), and (s l2) is also required: not grounded.
  EXPECT_EQ(action(task, "(implied-static l2)"), nullptr);
}

TEST(Grounder, EqualityAndInequalityDecideWhichPairsAreGrounded) {
  GroundTask task = ground_ok(kAdl, kAdlProblem);
  std::set<std::string> same, different;
  for (const auto& a : task.actions) {
    if (a.name == "same") same.insert(a.label());
    if (a.name == "different") different.insert(a.label());
  }
  EXPECT_EQ(same, (std::set<std::string>{"(same l1 l1)", "(same l2 l2)"}));
  // (link l2 l2) holds but (not (= l2 l2)) does not.
  EXPECT_EQ(different, (std::set<std::string>{"(different l1 l2)"}));
  for (const auto& a : task.actions) {
    if (a.name == "same" || a.name == "different") {
      EXPECT_EQ(show(a.start.condition, task), "true") << a.label();
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Effects

const char* kSwitches = R"(
(define (domain switches)
  (:requirements :strips :typing :conditional-effects :negative-preconditions)
  (:types lamp)
  (:predicates (ok ?l - lamp) (on ?l - lamp) (wired ?l - lamp) (broken ?l - lamp) (power) (flipped))
  (:action repair :parameters (?l - lamp) :precondition (broken ?l) :effect (ok ?l))
  (:action flip
    :parameters ()
    :precondition (power)
    :effect (and (flipped)
                 (forall (?l - lamp) (when (and (ok ?l) (wired ?l)) (on ?l)))
                 (when (power) (not (power))))))
)";

TEST(Grounder, ConditionalEffectsBecomeEffectGroupsWithConditions) {
  GroundTask task = ground_ok(kSwitches,
                              "(define (problem p) (:domain switches) (:objects l1 l2 l3 - lamp)\n"
                              "  (:init (power) (broken l1) (ok l2) (wired l1) (wired l2))\n"
                              "  (:goal (on l1)))");
  const GroundAction* flip = action(task, "(flip)");
  ASSERT_NE(flip, nullptr);
  std::vector<std::string> groups;
  for (const auto& g : flip->start.effects)
    groups.push_back(show(g.condition, task) + " => +[" + show_atoms(g.add, task) + "] -[" + show_atoms(g.del, task) +
                     "]");
  std::sort(groups.begin(), groups.end());
  // l1: (ok l1) changes (repair), (wired l1) static true -> condition (ok l1).
  // l2: (ok l2) holds and nothing deletes it... but ok is changed by repair, so it stays an atom.
  // l3: not wired -> the conditional effect is dropped.
  // (when (power) (not (power))): (power) changes, so it stays conditional.
  std::vector<std::string> expected = {"(ok l1) => +[(on l1)] -[]", "(ok l2) => +[(on l2)] -[]",
                                       "(power) => +[] -[(power)]", "true => +[(flipped)] -[]"};
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(groups, expected);
  // The unconditional group reads nothing of the conditions; the snap reads all of them.
  EXPECT_TRUE(std::find(flip->start.reads.begin(), flip->start.reads.end(), atom(task, "(ok l1)")) !=
              flip->start.reads.end());
  EXPECT_TRUE(std::find(flip->start.writes.begin(), flip->start.writes.end(), atom(task, "(on l2)")) !=
              flip->start.writes.end());
}

// ---------------------------------------------------------------------------------------------
// Numeric fluents

const char* kBattery = R"(
(define (domain battery)
  (:requirements :strips :typing :numeric-fluents :durative-actions)
  (:types robot place)
  (:predicates (at ?r - robot ?p - place))
  (:functions (battery ?r - robot) (distance ?a ?b - place) (speed ?r - robot) (odometer ?r - robot))
  (:durative-action move
    :parameters (?r - robot ?a ?b - place)
    :duration (= ?duration (/ (distance ?a ?b) (speed ?r)))
    :condition (and (at start (at ?r ?a)) (at start (>= (battery ?r) (distance ?a ?b)))
                    (at start (> (distance ?a ?b) 0)))
    :effect (and (at start (not (at ?r ?a))) (at end (at ?r ?b))
                 (at end (decrease (battery ?r) (distance ?a ?b)))
                 (at end (increase (odometer ?r) (* 2 ?duration))))))
)";

TEST(Grounder, StaticFunctionsFoldToConstantsChangingOnesAreFluents) {
  GroundTask task = ground_ok(kBattery,
                              "(define (problem p) (:domain battery) (:objects r1 r2 - robot a b - place)\n"
                              "  (:init (at r1 a) (at r2 a) (= (battery r1) 50) (= (battery r2) 5)\n"
                              "         (= (speed r1) 2) (= (speed r2) 1) (= (distance a b) 10) (= (distance b a) 10)\n"
                              "         (= (distance a a) 0) (= (distance b b) 0) (= (odometer r1) 0))\n"
                              "  (:goal (at r1 b)))");
  // (distance a a) = 0 fails (> (distance ?a ?b) 0): no move in place.
  EXPECT_EQ(action(task, "(move r1 a a)"), nullptr);
  const GroundAction* m = action(task, "(move r1 a b)");
  ASSERT_NE(m, nullptr);
  EXPECT_TRUE(m->durative);
  // distance and speed never change: folded; battery changes: a fluent compared with 10.
  EXPECT_EQ(show(m->start.condition, task), "(and (at r1 a) (>= (battery r1) 10))");
  ASSERT_EQ(m->duration.size(), 1u);
  EXPECT_EQ(m->duration[0].first, pddl::CompareOp::Eq);
  EXPECT_EQ(m->duration[0].second.kind, NumTerm::Kind::Const);
  EXPECT_DOUBLE_EQ(m->duration[0].second.value, 5.0);
  const GroundAction* m2 = action(task, "(move r2 a b)");
  ASSERT_NE(m2, nullptr);
  EXPECT_DOUBLE_EQ(m2->duration[0].second.value, 10.0);
  // Fluents: battery of both robots and the odometers, with their initial values.
  auto fluent = [&](const std::string& name) -> double {
    auto it = std::find(task.fluent_names.begin(), task.fluent_names.end(), name);
    EXPECT_NE(it, task.fluent_names.end()) << "no fluent " << name;
    if (it == task.fluent_names.end()) return -1;
    return task.init_fluents.at(static_cast<std::size_t>(it - task.fluent_names.begin()));
  };
  EXPECT_DOUBLE_EQ(fluent("(battery r1)"), 50);
  EXPECT_DOUBLE_EQ(fluent("(battery r2)"), 5);
  EXPECT_DOUBLE_EQ(fluent("(odometer r1)"), 0);
  EXPECT_TRUE(std::isnan(fluent("(odometer r2)")));  // undefined
  for (const auto& name : task.fluent_names) {
    EXPECT_EQ(name.rfind("(distance", 0), std::string::npos) << name;
    EXPECT_EQ(name.rfind("(speed", 0), std::string::npos) << name;
  }
  // The end effects: decrease battery by the constant 10; increase odometer by 2 * ?duration.
  std::vector<std::string> numeric;
  for (const auto& g : m->end.effects)
    for (const auto& n : g.numeric)
      numeric.push_back(std::to_string(static_cast<int>(n.kind)) + " " + task.fluent_names.at(n.fluent) + " " +
                        show(n.value, task));
  std::sort(numeric.begin(), numeric.end());
  std::vector<std::string> expected = {
      std::to_string(static_cast<int>(NumericEffect::Kind::Decrease)) + " (battery r1) 10",
      std::to_string(static_cast<int>(NumericEffect::Kind::Increase)) + " (odometer r1) (* 2 ?duration)"};
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(numeric, expected);
  EXPECT_TRUE(m->start.effects.empty() || m->start.effects[0].numeric.empty());
  // The start reads the battery fluent; the end writes both.
  EXPECT_EQ(m->start.fluent_reads.size(), 1u);
  EXPECT_EQ(m->end.fluent_writes.size(), 2u);
}

TEST(Grounder, UndefinedStaticFunctionIsNaNAndComparisonsWithItFail) {
  GroundTask task = ground_ok(kBattery,
                              "(define (problem p) (:domain battery) (:objects r1 - robot a b c - place)\n"
                              "  (:init (at r1 a) (= (battery r1) 50) (= (speed r1) 1) (= (distance a b) 10))\n"
                              "  (:goal (at r1 b)))");
  // (distance a c) is undefined: (> (distance a c) 0) is false, so there is no (move r1 a c).
  EXPECT_NE(action(task, "(move r1 a b)"), nullptr);
  EXPECT_EQ(action(task, "(move r1 a c)"), nullptr);
}

const char* kUndefinedDuration = R"(
(define (domain undef)
  (:requirements :strips :numeric-fluents :durative-actions)
  (:predicates (done))
  (:functions (length) (level))
  (:durative-action work
    :parameters ()
    :duration (= ?duration (length))
    :condition (at start (>= (level) 0))
    :effect (and (at end (done)) (at end (increase (level) 1)))))
)";

TEST(Grounder, UndefinedValuesAreNaN) {
  // (level) changes, so it is a fluent with an undefined initial value; (length) never changes and
  // has no value, so the duration is undefined: the action is left out and recorded.
  GroundTask task = ground_ok(kUndefinedDuration, "(define (problem p) (:domain undef) (:init) (:goal (done)))");
  EXPECT_TRUE(task.actions.empty());
  ASSERT_EQ(task.left_out.size(), 1u);
  EXPECT_EQ(task.left_out[0].action, "work");
  EXPECT_FALSE(task.left_out[0].model_error);
  EXPECT_EQ(task.left_out[0].groundings, 1u);
  EXPECT_EQ(task.left_out[0].where.line, 8u);
  EXPECT_EQ(
      task.left_out[0].examples,
      std::vector<std::string>{"(work): its duration (= ?duration (length)) is undefined [(length) is undefined]"});
  ASSERT_EQ(task.fluent_names, std::vector<std::string>{"(level)"});
  ASSERT_EQ(task.init_fluents.size(), 1u);
  EXPECT_TRUE(std::isnan(task.init_fluents[0]));
}

// Durations the problem fixes and no duration can meet: the groundings are left out, each kind with
// its reason; the others stay.
TEST(Grounder, DurationsNoneCanMeetAreLeftOut) {
  const char* domain = R"(
(define (domain d)
  (:requirements :typing :durative-actions :numeric-fluents :duration-inequalities)
  (:types place)
  (:predicates (at ?p - place))
  (:functions (dist ?a ?b - place))
  (:durative-action go
    :parameters (?a ?b - place)
    :duration (= ?duration (/ 10 (dist ?a ?b)))
    :condition (at start (at ?a))
    :effect (and (at start (not (at ?a))) (at end (at ?b))))
  (:durative-action back
    :parameters (?a ?b - place)
    :duration (= ?duration (- (dist ?a ?b) 6))
    :condition (at start (at ?a))
    :effect (and (at start (not (at ?a))) (at end (at ?b))))
  (:durative-action wait
    :parameters (?a - place)
    :duration (and (>= ?duration 5) (<= ?duration 2))
    :condition (at start (at ?a))
    :effect (at end (at ?a))))
)";
  GroundTask task = ground_ok(domain,
                              "(define (problem p) (:domain d) (:objects x y - place) (:init (at x) (= (dist x y) 5) "
                              "(= (dist y x) 0)) (:goal (at y)))");
  std::vector<std::string> kept;
  for (const auto& a : task.actions) kept.push_back(a.label());
  EXPECT_EQ(kept, std::vector<std::string>{"(go x y)"});
  ASSERT_EQ(task.left_out.size(), 5u);  // go and back also for (x, x) and (y, y): undefined
  auto find = [&](const std::string& action, bool model_error) -> const LeftOutActions* {
    for (const auto& l : task.left_out)
      if (l.action == action && l.model_error == model_error) return &l;
    return nullptr;
  };
  const LeftOutActions* go_zero = find("go", true);
  ASSERT_NE(go_zero, nullptr);
  EXPECT_EQ(go_zero->examples, std::vector<std::string>{"(go y x): its duration (= ?duration (/ 10 (dist y x))) is "
                                                        "undefined (a division by zero) [(dist y x) = 0]"});
  const LeftOutActions* go_undefined = find("go", false);
  ASSERT_NE(go_undefined, nullptr);
  EXPECT_EQ(go_undefined->groundings, 2u);  // (go x x), (go y y)
  const LeftOutActions* back = find("back", true);
  ASSERT_NE(back, nullptr);
  EXPECT_EQ(back->groundings, 2u);  // (back x y) -1 and (back y x) -6
  EXPECT_EQ(back->examples.front(), "(back x y): its duration (= ?duration (- (dist x y) 6)) is negative [-1]");
  const LeftOutActions* wait = find("wait", true);
  ASSERT_NE(wait, nullptr);
  EXPECT_EQ(wait->groundings, 2u);
  EXPECT_EQ(wait->examples.front(),
            "(wait x): its duration constraints cannot all hold (the last is (<= ?duration 2))");
}

// ---------------------------------------------------------------------------------------------
// Durative actions

const char* kDurative = R"(
(define (domain dur)
  (:requirements :strips :typing :durative-actions :duration-inequalities :negative-preconditions :numeric-fluents)
  (:types robot place)
  (:predicates (at ?r - robot ?p - place) (clear ?p - place) (busy ?r - robot) (charged ?r - robot)
               (arrived ?r - robot))
  (:functions (reach ?r - robot))
  (:durative-action go
    :parameters (?r - robot ?a ?b - place)
    :duration (and (>= ?duration 2) (<= ?duration (reach ?r)))
    :condition (and (at start (at ?r ?a)) (at start (not (busy ?r))) (over all (clear ?b)) (at end (charged ?r)))
    :effect (and (at start (not (at ?r ?a))) (at start (busy ?r))
                 (at end (at ?r ?b)) (at end (not (busy ?r))) (at end (arrived ?r))))
  (:durative-action charge
    :parameters (?r - robot)
    :duration (= ?duration 3)
    :condition (at start (busy ?r))
    :effect (and (at end (charged ?r)) (at end (decrease (reach ?r) 1))))
  (:durative-action block
    :parameters (?p - place)
    :duration (= ?duration 1)
    :condition (at start (clear ?p))
    :effect (at end (not (clear ?p)))))
)";

TEST(Grounder, DurativeActionsSplitIntoStartInvariantAndEnd) {
  GroundTask task = ground_ok(kDurative,
                              "(define (problem p) (:domain dur) (:objects r - robot a b - place)\n"
                              "  (:init (at r a) (clear b) (= (reach r) 10)) (:goal (arrived r)))");
  const GroundAction* go = action(task, "(go r a b)");
  ASSERT_NE(go, nullptr);
  EXPECT_TRUE(go->durative);
  EXPECT_EQ(show(go->start.condition, task), "(and (at r a) (not (busy r)))");
  EXPECT_EQ(show(go->invariant, task), "(clear b)");
  EXPECT_EQ(show(go->end.condition, task), "(charged r)");
  EXPECT_EQ(show_atoms(go->invariant_atoms, task), "(clear b)");
  // Start and end effects.
  ASSERT_EQ(go->start.effects.size(), 1u);
  EXPECT_EQ(show_atoms(go->start.effects[0].add, task), "(busy r)");
  EXPECT_EQ(show_atoms(go->start.effects[0].del, task), "(at r a)");
  ASSERT_EQ(go->end.effects.size(), 1u);
  EXPECT_EQ(show_atoms(go->end.effects[0].add, task), "(arrived r) (at r b)");
  EXPECT_EQ(show_atoms(go->end.effects[0].del, task), "(busy r)");
  // Both snaps read the invariant's atom (for ordering what breaks it).
  auto reads = [&](const Snap& s, const std::string& name) {
    return std::find(s.reads.begin(), s.reads.end(), atom(task, name)) != s.reads.end();
  };
  EXPECT_TRUE(reads(go->start, "(clear b)"));
  EXPECT_TRUE(reads(go->end, "(clear b)"));
  EXPECT_TRUE(reads(go->end, "(charged r)"));
  // The at-end condition (charged r) is not in the start's relaxed condition; the invariant is.
  ASSERT_EQ(go->start.relaxed_condition.size(), 1u);
  std::vector<AtomId> expected = {atom(task, "(at r a)"), atom(task, "(clear b)")};
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(go->start.relaxed_condition[0], expected);
  // (go r a a) would need (clear a), which is never true: absent.
  EXPECT_EQ(action(task, "(go r a a)"), nullptr);
}

TEST(Grounder, DurationConstraintsKeepTheirOperatorsAndTerms) {
  GroundTask task = ground_ok(kDurative,
                              "(define (problem p) (:domain dur) (:objects r - robot a b - place)\n"
                              "  (:init (at r a) (clear b) (= (reach r) 10)) (:goal (arrived r)))");
  const GroundAction* go = action(task, "(go r a b)");
  ASSERT_NE(go, nullptr);
  ASSERT_EQ(go->duration.size(), 2u);
  std::vector<std::string> d;
  for (const auto& [op, term] : go->duration)
    d.push_back(std::to_string(static_cast<int>(op)) + " " + show(term, task));
  std::sort(d.begin(), d.end());
  std::vector<std::string> expected = {std::to_string(static_cast<int>(pddl::CompareOp::Ge)) + " 2",
                                       std::to_string(static_cast<int>(pddl::CompareOp::Le)) + " (reach r)"};
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(d, expected);
  const GroundAction* charge = action(task, "(charge r)");
  ASSERT_NE(charge, nullptr);
  ASSERT_EQ(charge->duration.size(), 1u);
  EXPECT_EQ(charge->duration[0].first, pddl::CompareOp::Eq);
  EXPECT_EQ(show(charge->duration[0].second, task), "3");
  // The start of go reads (reach r), which its duration uses and charge's end writes.
  ASSERT_EQ(task.fluent_names, std::vector<std::string>{"(reach r)"});
  EXPECT_EQ(go->start.fluent_reads, std::vector<FluentId>{0});
  EXPECT_EQ(charge->end.fluent_writes, std::vector<FluentId>{0});
}

// ---------------------------------------------------------------------------------------------
// Timed initial literals

const char* kShop = R"(
(define (domain shop)
  (:requirements :strips :durative-actions :timed-initial-literals)
  (:predicates (open) (lights) (sold) (delivered))
  (:durative-action sell
    :parameters ()
    :duration (= ?duration 2)
    :condition (over all (open))
    :effect (at end (sold)))
  (:action deliver :parameters () :precondition (lights) :effect (delivered)))
)";

TEST(Grounder, TimedInitialLiteralsAreSortedByTimeAndMakeTheirAtomsReachable) {
  GroundTask task = ground_ok(kShop,
                              "(define (problem p) (:domain shop)\n"
                              "  (:init (at 30 (not (open))) (at 20 (open)) (at 5 (lights)) (at 40 (not (lights))))\n"
                              "  (:goal (sold)))");
  ASSERT_EQ(task.tils.size(), 4u);
  std::vector<std::string> tils;
  for (const auto& t : task.tils) {
    std::ostringstream s;
    s << t.time << (t.add ? " +" : " -") << task.atom_names.at(t.atom);
    tils.push_back(s.str());
  }
  EXPECT_EQ(tils, (std::vector<std::string>{"5 +(lights)", "20 +(open)", "30 -(open)", "40 -(lights)"}));
  // (open) and (lights) hold only thanks to timed literals: not static, not initially true.
  EXPECT_FALSE(task.init[atom(task, "(open)")]);
  EXPECT_FALSE(task.init[atom(task, "(lights)")]);
  const GroundAction* sell = action(task, "(sell)");
  ASSERT_NE(sell, nullptr);
  EXPECT_EQ(show(sell->invariant, task), "(open)");
  const GroundAction* deliver = action(task, "(deliver)");
  ASSERT_NE(deliver, nullptr);
  EXPECT_EQ(show(deliver->start.condition, task), "(lights)");
}

// ---------------------------------------------------------------------------------------------
// Derived predicates

const char* kDerived = R"(
(define (domain derived)
  (:requirements :strips :typing :derived-predicates :negative-preconditions)
  (:types node)
  (:constants n1 n2 n3 - node)
  (:predicates (edge ?a ?b - node) (lit ?n - node) (reach ?a ?b - node) (dark ?n - node) (all-dark) (goal-ok))
  (:action light :parameters (?n - node) :precondition (not (lit ?n)) :effect (lit ?n))
  (:derived (reach ?a ?b - node) (edge ?a ?b))
  (:derived (reach ?a ?b - node) (exists (?c - node) (and (reach ?a ?c) (edge ?c ?b))))
  (:derived (dark ?n - node) (not (lit ?n)))
  (:derived (goal-ok) (and (reach n1 n3) (not (dark n3)))))
)";

TEST(Grounder, DerivedPredicatesBecomeAxiomsInStrata) {
  GroundTask task = ground_ok(kDerived,
                              "(define (problem p) (:domain derived)\n"
                              "  (:init (edge n1 n2) (edge n2 n3)) (:goal (goal-ok)))");
  ASSERT_FALSE(task.axioms.empty());
  std::map<std::string, int> stratum;  // predicate -> stratum (all its axioms agree)
  for (const auto& ax : task.axioms) {
    std::string name = task.atom_names.at(ax.head);
    std::string pred = name.substr(1, name.find_first_of(" )") - 1);
    auto [it, fresh] = stratum.emplace(pred, ax.stratum);
    EXPECT_EQ(it->second, ax.stratum) << name;
    EXPECT_TRUE(task.derived.at(ax.head)) << name;
  }
  ASSERT_TRUE(stratum.count("reach") && stratum.count("dark") && stratum.count("goal-ok"));
  // goal-ok negates dark: a higher stratum.
  EXPECT_GT(stratum["goal-ok"], stratum["dark"]);
  EXPECT_GE(stratum["goal-ok"], stratum["reach"]);
  for (std::size_t i = 1; i < task.axioms.size(); ++i) EXPECT_LE(task.axioms[i - 1].stratum, task.axioms[i].stratum);
  // reach is over static edges: the reachable pairs only.
  EXPECT_TRUE(has_atom(task, "(reach n1 n3)"));
  EXPECT_FALSE(has_atom(task, "(reach n3 n1)"));
  EXPECT_FALSE(task.derived.at(atom(task, "(lit n1)")));
  // The goal is the derived atom itself.
  EXPECT_EQ(show(task.goal, task), "(goal-ok)");
  // (dark n3) :- (not (lit n3)).
  bool found = false;
  for (const auto& ax : task.axioms)
    if (task.atom_names[ax.head] == "(dark n3)") {
      found = true;
      EXPECT_EQ(show(ax.body, task), "(not (lit n3))");
    }
  EXPECT_TRUE(found);
}

TEST(Grounder, UnstratifiableDerivedPredicatesAreAnError) {
  Loaded t = load(R"(
(define (domain loop)
  (:requirements :strips :derived-predicates :negative-preconditions)
  (:predicates (p) (q) (base))
  (:action a :parameters () :precondition (base) :effect (not (base)))
  (:derived (p) (not (q)))
  (:derived (q) (not (p))))
)",
                  "(define (problem l) (:domain loop) (:init (base)) (:goal (p)))");
  reasoner::Diagnostics diag;
  auto task = ground(t.domain, t.problem, diag);
  EXPECT_FALSE(task.has_value());
  EXPECT_TRUE(diag.has_errors());
  EXPECT_NE(diag.format_all(false).find("stratified"), std::string::npos) << diag.format_all(false);
}

// ---------------------------------------------------------------------------------------------
// Goals

TEST(Grounder, UnreachableGoalsAreListedWithTheReason) {
  GroundTask task = ground_ok(kRoads,
                              "(define (problem p) (:domain roads) (:objects a b c - place)\n"
                              "  (:init (at a) (road a b)) (:goal (and (at b) (at c) (road c a) (inside))))");
  std::map<std::string, std::string> why(task.unreachable_goals.begin(), task.unreachable_goals.end());
  EXPECT_EQ(why.size(), 3u);
  EXPECT_FALSE(why.count("(at b)"));  // reachable
  ASSERT_TRUE(why.count("(at c)"));
  EXPECT_NE(why["(at c)"].find("drive"), std::string::npos) << why["(at c)"];
  EXPECT_NE(why["(at c)"].find("never apply"), std::string::npos) << why["(at c)"];
  ASSERT_TRUE(why.count("(road c a)"));
  EXPECT_NE(why["(road c a)"].find("no action adds 'road'"), std::string::npos) << why["(road c a)"];
  ASSERT_TRUE(why.count("(inside)"));  // enter adds it, but enter never applies
  EXPECT_NE(why["(inside)"].find("enter"), std::string::npos) << why["(inside)"];
  EXPECT_EQ(task.goal.kind, Formula::Kind::False);
  // A reachable goal: nothing listed.
  GroundTask ok = ground_ok(kRoads,
                            "(define (problem p) (:domain roads) (:objects a b - place)\n"
                            "  (:init (at a) (road a b)) (:goal (and (at b) (visited b))))");
  EXPECT_TRUE(ok.unreachable_goals.empty());
  EXPECT_EQ(show(ok.goal, ok), "(and (at b) (visited b))");
}

// ---------------------------------------------------------------------------------------------
// The relaxed exploration's Datalog program

void expect_program_evaluates(const Loaded& t, std::size_t expected_ground_actions) {
  std::string program = relaxed_program(t.domain, t.problem);
  ASSERT_FALSE(program.empty());
  reasoner::Engine engine;
  engine.set_warnings(false);
  ASSERT_TRUE(engine.load_string(program, "<relaxed>")) << engine.diagnostics().format_all(false) << "\n" << program;
  ASSERT_TRUE(engine.evaluate()) << engine.diagnostics().format_all(false) << "\n" << program;
  EXPECT_FALSE(engine.diagnostics().has_errors()) << engine.diagnostics().format_all(false);
  // One relation per lifted action ("a<k>"): its tuples are the reachable groundings, at least
  // as many as survive simplification.
  std::size_t tuples = 0;
  for (std::size_t k = 0; k < t.domain.actions.size(); ++k) tuples += engine.tuples("a" + std::to_string(k)).size();
  EXPECT_GE(tuples, expected_ground_actions);
}

TEST(Grounder, RelaxedProgramRunsOnTheReasoner) {
  for (auto [domain, problem] : {std::pair<const char*, const char*>{kAdl, kAdlProblem}}) {
    Loaded t = load(domain, problem);
    reasoner::Diagnostics diag;
    auto task = ground(t.domain, t.problem, diag);
    ASSERT_TRUE(task.has_value()) << diag.format_all(false);
    expect_program_evaluates(t, task->actions.size());
  }
  Loaded derived = load(kDerived,
                        "(define (problem p) (:domain derived)\n"
                        "  (:init (edge n1 n2) (edge n2 n3)) (:goal (goal-ok)))");
  expect_program_evaluates(derived, 3);
  Loaded shop =
      load(kShop, "(define (problem p) (:domain shop) (:init (at 20 (open)) (at 5 (lights))) (:goal (sold)))");
  expect_program_evaluates(shop, 2);
  Loaded switches = load(kSwitches,
                         "(define (problem p) (:domain switches) (:objects l1 l2 - lamp)\n"
                         "  (:init (power) (broken l1) (wired l1)) (:goal (on l1)))");
  expect_program_evaluates(switches, 2);
}

TEST(Grounder, RestockDomainGroundsTheReachableMovesPicksAndPlaces) {
  Loaded t = load(read_text(fixtures_dir() + "restock.pddl"), read_text(fixtures_dir() + "restock-problem.pddl"));
  reasoner::Diagnostics diag;
  GroundingStats stats;
  auto task = ground(t.domain, t.problem, diag, &stats);
  ASSERT_TRUE(task.has_value()) << diag.format_all(false);
  expect_program_evaluates(t, task->actions.size());
  std::map<std::string, int> count;
  for (const auto& a : task->actions) ++count[a.name];
  // 5 waypoints: 5 x 5 moves (the domain allows staying put); picks of each of the 4 products
  // from the stock table and from the table it belongs on (where a place puts it); places only
  // where a product's table is.
  EXPECT_EQ(count["move"], 25);
  EXPECT_EQ(count["pick"], 8);
  EXPECT_NE(action(*task, "(pick robot1 april_tag_cube_8 shelf_table wp_table_4)"), nullptr);
  EXPECT_EQ(action(*task, "(pick robot1 april_tag_cube_8 bin_table wp_table_3)"), nullptr);
  EXPECT_EQ(count["place"], 4);
  EXPECT_NE(action(*task, "(pick robot1 april_tag_cube_8 stock_table wp_table_1)"), nullptr);
  EXPECT_EQ(action(*task, "(pick robot1 april_tag_cube_8 stock_table wp_table_2)"), nullptr);
  EXPECT_NE(action(*task, "(place robot1 april_tag_cube_8 shelf_table wp_table_4)"), nullptr);
  EXPECT_EQ(action(*task, "(place robot1 april_tag_cube_8 bin_table wp_table_3)"), nullptr);
  // table-at and store-in are static: no atoms, no conditions on them.
  for (const auto& name : task->atom_names) {
    EXPECT_EQ(name.rfind("(table-at", 0), std::string::npos) << name;
    EXPECT_EQ(name.rfind("(store-in", 0), std::string::npos) << name;
  }
  const GroundAction* place = action(*task, "(place robot1 april_tag_cube_8 shelf_table wp_table_4)");
  ASSERT_NE(place, nullptr);
  EXPECT_EQ(show(place->start.condition, *task), "(holding robot1 april_tag_cube_8)");
  EXPECT_EQ(show(place->invariant, *task), "(robot-at robot1 wp_table_4)");
  EXPECT_TRUE(task->unreachable_goals.empty());
  EXPECT_EQ(stats.ground_actions, task->actions.size());
  EXPECT_EQ(stats.lifted_actions, 3u);
}

}  // namespace
}  // namespace restock::planner
