// Interchangeable objects (planner/search/symmetry.h): which objects are grouped, which are not and
// why, the pruning rule on untouched objects, and that searching with it loses neither plans nor
// makespan while generating fewer successors.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "planner/ground/grounder.h"
#include "planner/pddl/parser.h"
#include "planner/search/search.h"
#include "planner/search/symmetry.h"
#include "planner/validate/validator.h"
#include "reasoner/diagnostics.h"

namespace restock::planner {
namespace {

// Robots carry items from a dock to a place; `heavy` items need the crane, a domain constant.
const char* kCarry = R"(
(define (domain carry)
  (:requirements :strips :typing :durative-actions :negative-preconditions)
  (:types robot item place)
  (:constants crane - robot)
  (:predicates (at ?r - robot ?p - place) (item-at ?i - item ?p - place) (holding ?r - robot ?i - item)
               (empty ?r - robot) (heavy ?i - item) (done ?i - item))
  (:durative-action move
    :parameters (?r - robot ?from ?to - place)
    :duration (= ?duration 10)
    :condition (at start (at ?r ?from))
    :effect (and (at start (not (at ?r ?from))) (at end (at ?r ?to))))
  (:durative-action pick
    :parameters (?r - robot ?i - item ?p - place)
    :duration (= ?duration 2)
    :condition (and (at start (item-at ?i ?p)) (at start (empty ?r)) (over all (at ?r ?p)) (at start (not (heavy ?i))))
    :effect (and (at start (not (item-at ?i ?p))) (at start (not (empty ?r))) (at end (holding ?r ?i))))
  (:durative-action lift
    :parameters (?i - item ?p - place)
    :duration (= ?duration 4)
    :condition (and (at start (item-at ?i ?p)) (at start (empty crane)) (over all (at crane ?p)) (at start (heavy ?i)))
    :effect (and (at start (not (item-at ?i ?p))) (at start (not (empty crane))) (at end (holding crane ?i))))
  (:durative-action drop
    :parameters (?r - robot ?i - item ?p - place)
    :duration (= ?duration 2)
    :condition (and (at start (holding ?r ?i)) (over all (at ?r ?p)))
    :effect (and (at start (not (holding ?r ?i))) (at end (item-at ?i ?p)) (at end (empty ?r)) (at end (done ?i)))))
)";

struct Loaded {
  pddl::Domain domain;
  pddl::Problem problem;
  GroundTask task;
};

Loaded load(const std::string& problem_text, const char* domain_text = kCarry) {
  Loaded t;
  reasoner::Diagnostics diag;
  bool ok = pddl::parse_domain_string(domain_text, "domain.pddl", t.domain, diag) &&
            pddl::parse_problem_string(problem_text, "problem.pddl", t.problem, diag) &&
            pddl::check_domain(t.domain, diag) && pddl::check_problem(t.domain, t.problem, diag);
  EXPECT_TRUE(ok) << diag.format_all(false);
  auto task = ok ? ground(t.domain, t.problem, diag) : std::nullopt;
  EXPECT_TRUE(task.has_value()) << diag.format_all(false);
  if (task) t.task = std::move(*task);
  return t;
}

// A problem: `robots` at the dock, items a1.. at the dock, the goal that each is done (the given
// extra init facts and goals appended).
std::string problem(int robots, int items, const std::string& init = "", const std::string& goal = "") {
  std::string objects, facts = "(at crane dock) (empty crane) ", goals;
  for (int r = 1; r <= robots; ++r) {
    objects += " r" + std::to_string(r);
    facts += "(at r" + std::to_string(r) + " dock) (empty r" + std::to_string(r) + ") ";
  }
  objects += " - robot";
  for (int i = 1; i <= items; ++i) {
    objects += " a" + std::to_string(i);
    facts += "(item-at a" + std::to_string(i) + " dock) ";
    goals += "(done a" + std::to_string(i) + ") ";
  }
  return "(define (problem p) (:domain carry) (:objects" + objects + " - item dock shelf - place)\n(:init " + facts +
         init + ")\n(:goal (and " + goals + goal + ")))";
}

std::vector<std::vector<std::string>> sorted_groups(const ObjectSymmetry& s) {
  auto groups = s.groups();
  for (auto& g : groups) std::sort(g.begin(), g.end());
  std::sort(groups.begin(), groups.end());
  return groups;
}

using Groups = std::vector<std::vector<std::string>>;

TEST(Symmetry, IdenticalItemsAndRobotsAreGroupedConstantsAndPlacesAreNot) {
  Loaded t = load(problem(2, 3));
  ObjectSymmetry s(t.task);
  // The crane is a constant of the domain; dock and shelf differ (the items are at the dock).
  EXPECT_EQ(sorted_groups(s), (Groups{{"a1", "a2", "a3"}, {"r1", "r2"}}));
}

TEST(Symmetry, AnInitialFactTheGoalOrAStaticFactSetsAnObjectApart) {
  // a2 and a5 must also be at the shelf; a3 and a6 are heavy (static: only lift takes them).
  Loaded t = load(problem(1, 6, "(heavy a3) (heavy a6)", "(item-at a2 shelf) (item-at a5 shelf)"));
  ObjectSymmetry s(t.task);
  EXPECT_EQ(sorted_groups(s), (Groups{{"a1", "a4"}, {"a2", "a5"}, {"a3", "a6"}}));
  Loaded u = load(
      "(define (problem p) (:domain carry) (:objects r1 - robot a1 a2 - item dock shelf - place)\n"
      "(:init (at r1 dock) (empty r1) (item-at a1 dock) (item-at a2 shelf))\n"
      "(:goal (and (done a1) (done a2))))");
  EXPECT_TRUE(ObjectSymmetry(u.task).empty());
}

TEST(Symmetry, ANegatedOrDisjunctiveGoalSetsObjectsApartAsAConjunctionDoes) {
  auto with_goal = [](const std::string& goal) {
    return "(define (problem p) (:domain carry) (:objects r1 - robot a1 a2 a3 - item dock shelf - place)\n"
           "(:init (at crane dock) (empty crane) (at r1 dock) (empty r1) (item-at a1 dock) (item-at a2 dock)"
           " (item-at a3 dock))\n(:goal " +
           goal + "))";
  };
  // A goal of literals is compared by the literals that mention the two objects; a negated one
  // keeps its sign (a2 must not be done: apart from a1 and a3).
  Loaded t = load(with_goal("(and (done a1) (not (done a2)) (done a3))"));
  EXPECT_EQ(sorted_groups(ObjectSymmetry(t.task)), (Groups{{"a1", "a3"}}));
  // Any other goal by its whole text: the disjunction treats a1 and a2 alike, a3 apart.
  Loaded u = load(with_goal("(and (or (done a1) (done a2)) (done a3))"));
  EXPECT_EQ(sorted_groups(ObjectSymmetry(u.task)), (Groups{{"a1", "a2"}}));
}

TEST(Symmetry, TheSetUpStopsWhenItsTimeIsUp) {
  Loaded t = load(problem(2, 3));
  ObjectSymmetry s(t.task, [] { return true; });
  EXPECT_TRUE(s.empty());
  EXPECT_TRUE(s.gave_up());
  EXPECT_FALSE(ObjectSymmetry(t.task).gave_up());
}

TEST(Symmetry, ATimedLiteralOnOneObjectSetsItApart) {
  std::string p = problem(1, 3);
  p.insert(p.find(")\n(:goal"), " (at 50 (not (item-at a1 dock)))");
  Loaded t = load(p);
  EXPECT_EQ(sorted_groups(ObjectSymmetry(t.task)), (Groups{{"a2", "a3"}}));
}

TEST(Symmetry, AStaticDurationSetsAnObjectApart) {
  // The grounder folds static fluents into the actions: the comparison of actions sees them.
  const char* domain = R"(
(define (domain weigh)
  (:requirements :strips :typing :durative-actions :fluents)
  (:types item)
  (:predicates (waiting ?i - item) (weighed ?i - item))
  (:functions (mass ?i - item))
  (:durative-action weigh
    :parameters (?i - item)
    :duration (= ?duration (mass ?i))
    :condition (at start (waiting ?i))
    :effect (and (at start (not (waiting ?i))) (at end (weighed ?i)))))
)";
  Loaded t = load(
      "(define (problem w) (:domain weigh) (:objects a1 a2 a3 - item)\n"
      "(:init (waiting a1) (waiting a2) (waiting a3) (= (mass a1) 2) (= (mass a2) 3) (= (mass a3) 2))\n"
      "(:goal (and (weighed a1) (weighed a2) (weighed a3))))",
      domain);
  EXPECT_EQ(sorted_groups(ObjectSymmetry(t.task)), (Groups{{"a1", "a3"}}));
}

TEST(Symmetry, OnlyTheFirstUntouchedObjectOfAGroupIsTried) {
  Loaded t = load(problem(2, 3));
  ObjectSymmetry s(t.task);
  auto action = [&](const std::string& label) {
    for (std::uint32_t a = 0; a < t.task.actions.size(); ++a)
      if (t.task.actions[a].label() == label) return a;
    ADD_FAILURE() << "no action " << label;
    return 0u;
  };
  ObjectSymmetry::Touched none = s.untouched();
  EXPECT_FALSE(s.redundant(action("(pick r1 a1 dock)"), none));
  EXPECT_TRUE(s.redundant(action("(pick r1 a2 dock)"), none));
  EXPECT_TRUE(s.redundant(action("(pick r2 a1 dock)"), none));  // r2 stands in for r1
  EXPECT_FALSE(s.redundant(action("(move r1 dock shelf)"), none));
  // Once r1 has picked a1, both are touched: a2 stands for the untouched items, r2 is on its own.
  ObjectSymmetry::Touched after = none;
  s.touch_action(action("(pick r1 a1 dock)"), after);
  EXPECT_FALSE(s.redundant(action("(pick r2 a2 dock)"), after));
  EXPECT_TRUE(s.redundant(action("(pick r2 a3 dock)"), after));
  EXPECT_FALSE(s.redundant(action("(move r2 dock shelf)"), after));
  EXPECT_FALSE(s.redundant(action("(drop r1 a1 shelf)"), after));
  // Orbit keys: the same up to untouched objects of a group.
  EXPECT_EQ(s.orbit_key(action("(pick r1 a2 dock)"), none), s.orbit_key(action("(pick r2 a3 dock)"), none));
  EXPECT_NE(s.orbit_key(action("(pick r1 a2 dock)"), none), s.orbit_key(action("(move r1 dock shelf)"), none));
  EXPECT_NE(s.orbit_key(action("(pick r1 a2 dock)"), none), s.orbit_key(action("(pick r1 a2 shelf)"), none));
  EXPECT_NE(s.orbit_key(action("(pick r1 a1 dock)"), after), s.orbit_key(action("(pick r1 a2 dock)"), after));
  EXPECT_EQ(s.orbit_key(action("(pick r2 a2 dock)"), after), s.orbit_key(action("(pick r2 a3 dock)"), after));
}

TEST(Symmetry, SearchWithPruningKeepsTheOptimalMakespanAndGeneratesLess) {
  // Weighted A* run to the end (weight 1 last) on both: the same best makespan, valid plans.
  Loaded t = load(problem(2, 3, "", "(item-at a1 shelf) (item-at a2 shelf) (item-at a3 shelf)"));
  SearchOptions o;
  o.time_limit_s = 30;
  o.patience_s = 30;
  SearchResult with = search(t.task, o);
  o.symmetry = false;
  SearchResult without = search(t.task, o);
  ASSERT_EQ(with.outcome, SearchOutcome::Solved);
  ASSERT_EQ(without.outcome, SearchOutcome::Solved);
  EXPECT_NEAR(with.makespan, without.makespan, 1e-9);
  EXPECT_GT(with.stats.symmetric_pruned, 0u);
  EXPECT_EQ(without.stats.symmetric_pruned, 0u);
  EXPECT_LT(with.stats.generated, without.stats.generated);
  for (const SearchResult* r : {&with, &without}) {
    ValidationReport report = validate(t.domain, t.problem, r->plan, ValidateOptions{});
    EXPECT_TRUE(report.valid) << report.summary();
  }
}

TEST(Symmetry, AnUnsolvableProblemIsStillProvedSo) {
  // Both robots would have to hold a1 at once: reachable in the relaxation, not in any plan. The
  // search space is exhausted with the robots and the items a2, a3 grouped.
  Loaded t = load(problem(2, 2, "", "(holding r1 a1) (holding r2 a1)"));
  EXPECT_EQ(sorted_groups(ObjectSymmetry(t.task)), (Groups{{"r1", "r2"}}));
  SearchOptions o;
  o.time_limit_s = 60;
  SearchResult r = search(t.task, o);
  EXPECT_EQ(r.outcome, SearchOutcome::Unsolvable);
  EXPECT_TRUE(r.exhausted);
  EXPECT_GT(r.stats.symmetric_pruned, 0u);
}

}  // namespace
}  // namespace restock::planner
