// Unit tests of the plan validator: valid plans and each way a plan can fail (conditions at start, at
// end and over all, goals, durations, mutex snaps, timed initial literals, numeric fluents,
// conditional effects, derived predicates), on small domains written here and on the report's
// restock domain.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "planner/pddl/parser.h"
#include "planner/plan.h"
#include "planner/validate/validator.h"
#include "reasoner/diagnostics.h"

namespace restock::planner {
namespace {

struct Task {
  pddl::Domain domain;
  pddl::Problem problem;
};

Task load(const std::string& domain_text, const std::string& problem_text, bool check = true) {
  Task t;
  reasoner::Diagnostics diag;
  bool ok = pddl::parse_domain_string(domain_text, "domain.pddl", t.domain, diag) &&
            pddl::parse_problem_string(problem_text, "problem.pddl", t.problem, diag);
  if (ok && check) ok = pddl::check_domain(t.domain, diag) && pddl::check_problem(t.domain, t.problem, diag);
  EXPECT_TRUE(ok) << diag.format_all(false);
  return t;
}

ValidationReport run(const Task& t, const std::string& plan_text, const ValidateOptions& options = {}) {
  Plan plan;
  reasoner::Diagnostics diag;
  EXPECT_TRUE(parse_plan_string(plan_text, "plan.txt", plan, diag)) << diag.format_all(false);
  return validate(t.domain, t.problem, plan, options);
}

std::string listed(const ValidationReport& r) {
  std::string out;
  for (const auto& e : r.errors) out += "  " + e + "\n";
  return out.empty() ? "  (no errors)\n" : out;
}

::testing::AssertionResult Valid(const ValidationReport& r) {
  if (r.valid && r.errors.empty()) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "expected a valid plan, got:\n" << listed(r);
}

/// The plan is invalid and its only error is `expected` (exactly).
::testing::AssertionResult FailsWith(const ValidationReport& r, const std::string& expected) {
  if (!r.valid && r.errors.size() == 1 && r.errors[0] == expected) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "expected the single error\n  " << expected << "\ngot:\n" << listed(r);
}

/// Some error contains `text`.
::testing::AssertionResult HasError(const ValidationReport& r, const std::string& text) {
  for (const auto& e : r.errors) {
    if (e.find(text) != std::string::npos) return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "expected an error containing\n  " << text << "\ngot:\n" << listed(r);
}

// ---------------------------------------------------------------------------------------------
// A robot picks an item at one place and drops it at another.

const char* kShop = R"(
(define (domain shop)
  (:requirements :strips :typing :durative-actions :timed-initial-literals :conditional-effects)
  (:types robot place item)
  (:predicates (at ?r - robot ?p - place) (on ?i - item ?p - place) (holding ?r - robot ?i - item)
               (free ?r - robot) (open ?p - place) (ready ?p - place) (wanted ?i - item ?p - place)
               (stored ?i - item))
  (:durative-action move
    :parameters (?r - robot ?from ?to - place)
    :duration (= ?duration 10)
    :condition (at start (at ?r ?from))
    :effect (and (at start (not (at ?r ?from))) (at end (at ?r ?to))))
  (:durative-action pick
    :parameters (?r - robot ?i - item ?p - place)
    :duration (= ?duration 5)
    :condition (and (at start (at ?r ?p)) (at start (ready ?p)) (at start (on ?i ?p)) (at start (free ?r))
                    (over all (at ?r ?p)))
    :effect (and (at start (not (on ?i ?p))) (at start (not (free ?r))) (at end (holding ?r ?i))))
  (:durative-action drop
    :parameters (?r - robot ?i - item ?p - place)
    :duration (= ?duration 5)
    :condition (and (at start (at ?r ?p)) (at start (holding ?r ?i)) (over all (at ?r ?p)) (at end (open ?p)))
    :effect (and (at start (not (holding ?r ?i))) (at end (on ?i ?p)) (at end (free ?r))
                 (when (at start (wanted ?i ?p)) (at end (stored ?i))))))
)";

std::string shop_problem(const std::string& init, const std::string& goal = "(on i b)") {
  return "(define (problem p) (:domain shop) (:objects r - robot a b - place i - item)\n"
         "  (:init (at r a) (on i a) (free r) " +
         init + ")\n  (:goal " + goal + "))";
}

const char* kShopPlan =
    "0.000: (pick r i a)  [5.000]\n"
    "5.001: (move r a b)  [10.000]\n"
    "15.002: (drop r i b)  [5.000]\n";

TEST(Validator, ValidPlanAndItsMakespan) {
  Task t = load(kShop, shop_problem("(ready a) (open b)"));
  ValidationReport r = run(t, kShopPlan);
  EXPECT_TRUE(Valid(r));
  EXPECT_NEAR(r.makespan, 20.002, 1e-9);
  EXPECT_EQ(r.summary(), "Plan valid, makespan 20.002\n");
}

TEST(Validator, StepsNeedNotBeListedInTimeOrder) {
  Task t = load(kShop, shop_problem("(ready a) (open b)"));
  EXPECT_TRUE(Valid(run(t, "15.002: (drop r i b) [5]\n0.000: (pick r i a) [5]\n5.001: (move r a b) [10]\n")));
}

TEST(Validator, AtStartConditionFails) {
  Task t = load(kShop, shop_problem("(ready a) (open b)"));
  ValidationReport r = run(t, "0.000: (move r a b) [10]\n10.001: (drop r i b) [5]\n");
  EXPECT_TRUE(FailsWith(r, "step 2 (10.001: (drop r i b)): at start condition (holding r i) does not hold"));
  EXPECT_NE(r.summary().find("Plan invalid (1 error):\n  step 2"), std::string::npos) << r.summary();
}

TEST(Validator, AtEndConditionFails) {
  Task t = load(kShop, shop_problem("(ready a)"));  // b is not open
  EXPECT_TRUE(
      FailsWith(run(t, kShopPlan), "step 3 (15.002: (drop r i b)): at end condition (open b) does not hold at 20.002"));
}

TEST(Validator, OverAllConditionBrokenInsideTheInterval) {
  Task t = load(kShop, shop_problem("(ready a) (open b)"));
  ValidationReport r = run(t, "0.000: (pick r i a) [5]\n2.000: (move r a b) [10]\n12.001: (drop r i b) [5]\n");
  EXPECT_TRUE(FailsWith(r,
                        "step 1 (0.000: (pick r i a)): over all condition (at r a) does not hold after the happening "
                        "at 2.000 (the start of step 2 (2.000: (move r a b)))"));
}

// The interval of an over all condition is open: a snap in the end's own happening may break it, as
// long as it does not interfere with the end snap itself.
TEST(Validator, OverAllConditionMayBreakAtTheEnd) {
  Task t = load(kShop, shop_problem("(ready a) (open b)"));
  EXPECT_TRUE(Valid(run(t, "0.000: (pick r i a) [5]\n5.000: (move r a b) [10]\n15.001: (drop r i b) [5]\n")));
}

TEST(Validator, GoalMissing) {
  Task t = load(kShop, shop_problem("(ready a) (open b)"));
  EXPECT_TRUE(FailsWith(run(t, "0.000: (pick r i a) [5]\n5.001: (move r a b) [10]\n"),
                        "goal (on i b) does not hold at the end of the plan (15.001)"));
}

TEST(Validator, EmptyPlanChecksTheGoalInTheInitialState) {
  Task t = load(kShop, shop_problem("(ready a)", "(on i a)"));
  ValidationReport r = run(t, "");
  EXPECT_TRUE(Valid(r));
  EXPECT_EQ(r.makespan, 0);
}

TEST(Validator, MutexWithoutEpsilon) {
  Task t = load(kShop, shop_problem("(ready a) (open b)"));
  // drop starts exactly when move ends: move's end adds what drop's start needs.
  ValidationReport r = run(t, "0.000: (pick r i a) [5]\n5.001: (move r a b) [10]\n15.001: (drop r i b) [5]\n");
  EXPECT_TRUE(FailsWith(r,
                        "steps 2 and 3 are mutex at 15.001: the end of step 2 (5.001: (move r a b)) adds (at r b), "
                        "which the start of step 3 (15.001: (drop r i b)) needs; they must be at least 0.001 apart"));
}

TEST(Validator, SnapsCloserThanEpsilonAreOneHappening) {
  Task t = load(kShop, shop_problem("(ready a) (open b)"));
  EXPECT_TRUE(HasError(run(t, "0.000: (pick r i a) [5]\n5.001: (move r a b) [10]\n15.0015: (drop r i b) [5]\n"),
                       "steps 2 and 3 are mutex at 15.001"));
  // A larger tolerance makes the usual 0.001 separation too small.
  ValidateOptions coarse;
  coarse.epsilon = 0.01;
  EXPECT_TRUE(HasError(run(t, kShopPlan, coarse), "they must be at least 0.01 apart"));
}

TEST(Validator, TimedLiteralMakesThePlanValid) {
  Task t = load(kShop, shop_problem("(open b) (at 3 (ready a))"));
  ValidationReport r = run(t, "3.001: (pick r i a) [5]\n8.002: (move r a b) [10]\n18.003: (drop r i b) [5]\n");
  EXPECT_TRUE(Valid(r));
  // Before the literal, a is not ready.
  EXPECT_TRUE(FailsWith(run(t, "1.000: (pick r i a) [5]\n6.001: (move r a b) [10]\n16.002: (drop r i b) [5]\n"),
                        "step 1 (1.000: (pick r i a)): at start condition (ready a) does not hold"));
}

TEST(Validator, TimedLiteralMakesThePlanInvalid) {
  Task t = load(kShop, shop_problem("(ready a) (open b) (at 12 (not (open b)))"));
  EXPECT_TRUE(
      FailsWith(run(t, kShopPlan), "step 3 (15.002: (drop r i b)): at end condition (open b) does not hold at 20.002"));
}

TEST(Validator, TimedLiteralIsMutexWithASnapAtItsTime) {
  Task t = load(kShop, shop_problem("(open b) (at 3 (ready a))"));
  EXPECT_TRUE(FailsWith(run(t, "3.000: (pick r i a) [5]\n8.001: (move r a b) [10]\n18.002: (drop r i b) [5]\n"),
                        "step 1 and the timed initial literal at 3.000 are mutex at 3.000: the timed initial "
                        "literal (at 3.000 (ready a)) adds (ready a), which the start of step 1 (3.000: (pick r i "
                        "a)) needs; they must be at least 0.001 apart"));
}

TEST(Validator, TimedLiteralAfterThePlanIsNotApplied) {
  Task t = load(kShop, shop_problem("(ready a) (open b) (at 100 (not (on i b)))"));
  ValidationReport r = run(t, kShopPlan);
  EXPECT_TRUE(Valid(r));
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("(at 100.000 (not (on i b))) comes after the plan's end"), std::string::npos);
}

TEST(Validator, ConditionalEffectDecidesTheGoal) {
  Task wanted = load(kShop, shop_problem("(ready a) (open b) (wanted i b)", "(stored i)"));
  EXPECT_TRUE(Valid(run(wanted, kShopPlan)));
  Task elsewhere = load(kShop, shop_problem("(ready a) (open b) (wanted i a)", "(stored i)"));
  EXPECT_TRUE(FailsWith(run(elsewhere, kShopPlan), "goal (stored i) does not hold at the end of the plan (20.002)"));
}

// `(when (at start c) (at end e))`: c is decided at the start, whatever happens to it later.
TEST(Validator, ConditionalEffectConditionIsEvaluatedAtItsMoment) {
  Task t = load(kShop, shop_problem("(ready a) (open b) (wanted i b) (at 17 (not (wanted i b)))", "(stored i)"));
  EXPECT_TRUE(Valid(run(t, kShopPlan)));
}

TEST(Validator, UnknownActionWrongArityWrongTypeUnknownObject) {
  Task t = load(kShop, shop_problem("(ready a) (open b)"));
  ValidationReport r = run(t,
                           "0.000: (fly r a b) [10]\n0.000: (move r a) [10]\n0.000: (move r i b) [10]\n"
                           "0.000: (move r a c) [10]\n");
  EXPECT_FALSE(r.valid);
  ASSERT_EQ(r.errors.size(), 4u) << listed(r);
  EXPECT_EQ(r.errors[0], "step 1 (0.000: (fly r a b)): the domain shop has no action named 'fly'");
  EXPECT_EQ(r.errors[1],
            "step 2 (0.000: (move r a)): move takes 3 arguments (?r - robot ?from ?to - place), the step gives 2");
  EXPECT_EQ(r.errors[2],
            "step 3 (0.000: (move r i b)): argument 2 'i' of move must be of type place (?from), it is item");
  EXPECT_EQ(r.errors[3], "step 4 (0.000: (move r a c)): argument 3 'c' is not an object of the problem or a constant");
}

TEST(Validator, WrongOrMissingDuration) {
  Task t = load(kShop, shop_problem("(ready a) (open b)"));
  EXPECT_TRUE(FailsWith(run(t, "0.000: (pick r i a) [5]\n5.001: (move r a b) [8]\n13.002: (drop r i b) [5]\n"),
                        "step 2 (5.001: (move r a b)): its duration 8.000 does not satisfy (= ?duration 10)"));
  EXPECT_TRUE(HasError(run(t, "0.000: (pick r i a)\n"),
                       "step 1 (0.000: (pick r i a)): pick is a durative action and the step gives no duration"));
  EXPECT_TRUE(HasError(run(t, "0.000: (pick r i a) [-5]\n"),
                       "step 1 (0.000: (pick r i a)): pick is a durative action and needs a duration of zero or more"));
  // Within the tolerance, as plans print three decimals.
  EXPECT_TRUE(Valid(run(t, "0.000: (pick r i a) [5.0004]\n5.001: (move r a b) [10]\n15.002: (drop r i b) [5]\n")));
}

TEST(Validator, ZeroDurationActionTakesEpsilon) {
  // (= ?duration 0) is met by the shortest duration a plan can give (epsilon), also when the
  // duration comes from subtracting two times and rounds a little above it.
  Task t = load(R"(
(define (domain flash)
  (:requirements :strips :durative-actions)
  (:predicates (done))
  (:durative-action flash :parameters () :duration (= ?duration 0) :condition (and) :effect (at end (done))))
)",
                "(define (problem p) (:domain flash) (:init) (:goal (done)))");
  EXPECT_TRUE(Valid(run(t, "116.002: (flash)  [0.001]\n")));
  PlanStep step;
  step.time = 116.002;
  step.action = "flash";
  step.duration = 116.003 - 116.002;
  Plan plan;
  plan.steps.push_back(step);
  ASSERT_GT(plan.steps[0].duration, 0.001);  // the rounding this test is about
  EXPECT_TRUE(Valid(validate(t.domain, t.problem, plan)));
  EXPECT_TRUE(HasError(run(t, "0.000: (flash)  [0.003]\n"), "does not satisfy (= ?duration 0)"));
  // As VAL: a zero duration is exactly what (= ?duration 0) asks for; start and end are one happening.
  EXPECT_TRUE(Valid(run(t, "116.002: (flash)  [0.000]\n")));
  EXPECT_TRUE(Valid(run(t, "116.002: (flash)  [0]\n")));
}

TEST(Validator, ZeroDurationStepStartAndEndInOneHappening) {
  // The end's effects come with the start's; its at-end condition is read before the happening, and
  // the step is not left open, so no over-all condition is checked after it.
  Task t = load(R"(
(define (domain tick)
  (:requirements :strips :durative-actions)
  (:predicates (ready) (done) (later))
  (:durative-action tick :parameters () :duration (= ?duration 0)
    :condition (and (at start (ready)) (over all (ready)) (at end (ready)))
    :effect (and (at start (not (later))) (at end (done))))
  (:action unready :parameters () :precondition (done) :effect (not (ready))))
)",
                "(define (problem p) (:domain tick) (:init (ready)) (:goal (and (done) (not (ready)))))");
  EXPECT_TRUE(Valid(run(t, "1.000: (tick)  [0.000]\n1.001: (unready)\n")));
}

TEST(PlanReader, NumbersMustBeWholeNumbers) {
  // As VAL ("Bad plan description"): trailing text after a time or a duration is an error.
  for (const char* bad : {"0.000xyz: (tick)  [0.000]\n", "0.000: (tick)  [5.000abc]\n", "0.000: (tick)  [inf]\n",
                          "0.000: (tick)  [nan]\n", "1e400: (tick)\n", "0.000: (tick)  [1.0] extra\n",
                          "0.000: x (tick)\n", "0.000: (tick) x [1.0]\n"}) {
    Plan plan;
    reasoner::Diagnostics diag;
    EXPECT_FALSE(parse_plan_string(bad, "plan.txt", plan, diag)) << bad;
    EXPECT_NE(diag.format_all().find("plan.txt:1:"), std::string::npos) << bad;
  }
  Plan plan;
  reasoner::Diagnostics diag;
  EXPECT_TRUE(parse_plan_string(" 0.5 : ( tick a )  [ 2 ] ; comment\n", "plan.txt", plan, diag)) << diag.format_all();
  ASSERT_EQ(plan.steps.size(), 1u);
  EXPECT_DOUBLE_EQ(plan.steps[0].time, 0.5);
  EXPECT_DOUBLE_EQ(plan.steps[0].duration, 2.0);
}

TEST(Validator, KeepGoingReportsEveryError) {
  Task t = load(kShop, shop_problem("(ready a)"));
  const char* plan = "0.000: (move r a b) [10]\n10.001: (drop r i b) [5]\n";
  EXPECT_EQ(run(t, plan).errors.size(), 1u);
  ValidateOptions all;
  all.keep_going = true;
  ValidationReport r = run(t, plan, all);
  EXPECT_TRUE(HasError(r, "at start condition (holding r i) does not hold"));
  EXPECT_TRUE(HasError(r, "at end condition (open b) does not hold at 15.001"));
  // The effects were applied anyway, so the goal holds.
  EXPECT_EQ(r.errors.size(), 2u) << listed(r);
}

TEST(Validator, TraceListsHappeningsAndEffects) {
  Task t = load(kShop, shop_problem("(ready a) (open b)"));
  ValidateOptions verbose;
  verbose.trace = true;
  ValidationReport r = run(t, kShopPlan, verbose);
  ASSERT_TRUE(Valid(r));
  ASSERT_GE(r.trace.size(), 4u);
  EXPECT_EQ(r.trace[0], "0.000: the start of step 1 (0.000: (pick r i a))");
  EXPECT_EQ(r.trace[1], "  - (free r)");
  EXPECT_EQ(r.trace[2], "  - (on i a)");
}

// Durative actions with forall and when effects, ?duration in a condition, and an over all
// condition the step's own start breaks.
const char* kLights = R"(
(define (domain lights)
  (:requirements :typing :durative-actions :conditional-effects :universal-preconditions :numeric-fluents)
  (:types lamp)
  (:predicates (on ?l - lamp) (seen ?l - lamp) (power))
  (:functions (budget))
  (:durative-action survey
    :parameters ()
    :duration (<= ?duration 10)
    :condition (and (at start (<= ?duration (budget))) (over all (power)))
    :effect (forall (?l - lamp) (when (at end (on ?l)) (at end (seen ?l)))))
  (:durative-action flicker
    :parameters ()
    :duration (= ?duration 2)
    :condition (over all (power))
    :effect (and (at start (not (power))) (at end (power)))))
)";

const char* kLightsProblem = R"(
(define (problem p) (:domain lights) (:objects l1 l2 - lamp)
  (:init (power) (on l1) (= (budget) 4) (at 2 (on l2)))
  (:goal (and (seen l1) (seen l2))))
)";

TEST(Validator, ForallOfConditionalEffectsAndDurationInACondition) {
  Task t = load(kLights, kLightsProblem);
  EXPECT_TRUE(Valid(run(t, "0.000: (survey) [3]\n")));
  // l2 is switched on at 2, after a survey that ends at 1.5 has looked.
  EXPECT_TRUE(
      FailsWith(run(t, "0.000: (survey) [1.5]\n"), "goal (seen l2) does not hold at the end of the plan (1.500)"));
  EXPECT_TRUE(FailsWith(run(t, "0.000: (survey) [5]\n"),
                        "step 1 (0.000: (survey)): at start condition (<= ?duration (budget)) does not hold "
                        "[?duration = 5, (budget) = 4]"));
}

TEST(Validator, OverAllConditionBrokenByTheStepsOwnStart) {
  Task t = load(kLights, kLightsProblem);
  EXPECT_TRUE(FailsWith(run(t, "0.000: (flicker) [2]\n"),
                        "step 1 (0.000: (flicker)): over all condition (power) does not hold after the happening at "
                        "0.000 (the start of step 1 (0.000: (flicker)))"));
}

// ---------------------------------------------------------------------------------------------
// Numeric fluents: a battery, distances as durations, a metric.

const char* kRover = R"(
(define (domain rover)
  (:requirements :typing :durative-actions :numeric-fluents :duration-inequalities)
  (:types robot place)
  (:predicates (at ?r - robot ?p - place) (dock ?p - place))
  (:functions (battery ?r - robot) (distance ?a ?b - place) (used))
  (:durative-action drive
    :parameters (?r - robot ?from ?to - place)
    :duration (= ?duration (distance ?from ?to))
    :condition (and (at start (at ?r ?from)) (at start (>= (battery ?r) (distance ?from ?to))))
    :effect (and (at start (not (at ?r ?from))) (at start (decrease (battery ?r) (distance ?from ?to)))
                 (at end (at ?r ?to)) (at end (increase (used) ?duration))))
  (:durative-action charge
    :parameters (?r - robot ?p - place)
    :duration (<= ?duration 20)
    :condition (and (at start (dock ?p)) (over all (at ?r ?p)))
    :effect (at end (increase (battery ?r) (* 2 ?duration))))
  (:action reset :parameters () :precondition (and) :effect (assign (used) 0)))
)";

const char* kRoverProblem = R"(
(define (problem trip) (:domain rover)
  (:objects r1 r2 - robot a b c - place)
  (:init (at r1 a) (at r2 b) (dock a) (= (battery r1) 10) (= (battery r2) 10) (= (used) 0)
         (= (distance a b) 6) (= (distance b c) 7) (= (distance b a) 6))
  (:goal (at r1 c))
  (:metric minimize (used)))
)";

TEST(Validator, NumericConditionOnTheBattery) {
  Task t = load(kRover, kRoverProblem);
  EXPECT_TRUE(FailsWith(run(t, "0.000: (drive r1 a b) [6]\n6.001: (drive r1 b c) [7]\n"),
                        "step 2 (6.001: (drive r1 b c)): at start condition (>= (battery r1) (distance b c)) does "
                        "not hold [(battery r1) = 4, (distance b c) = 7]"));
  ValidationReport r = run(t, "0.000: (charge r1 a) [5]\n5.001: (drive r1 a b) [6]\n11.002: (drive r1 b c) [7]\n");
  EXPECT_TRUE(Valid(r));
  ASSERT_TRUE(r.metric.has_value());
  EXPECT_DOUBLE_EQ(*r.metric, 13);
  EXPECT_EQ(r.summary(), "Plan valid, makespan 18.002, metric 13\n");
}

TEST(Validator, DurationFromFluentsAndInequalities) {
  Task t = load(kRover, kRoverProblem);
  EXPECT_TRUE(HasError(run(t, "0.000: (drive r1 a b) [5]\n"),
                       "step 1 (0.000: (drive r1 a b)): its duration 5.000 does not satisfy (= ?duration (distance a "
                       "b)) [the bound is 6]"));
  EXPECT_TRUE(HasError(run(t, "0.000: (charge r1 a) [25]\n"),
                       "step 1 (0.000: (charge r1 a)): its duration 25.000 does not satisfy (<= ?duration 20)"));
  EXPECT_TRUE(HasError(run(t, "0.000: (drive r1 a c) [5]\n"),
                       "step 1 (0.000: (drive r1 a c)): the duration constraint (= ?duration (distance a c)) is "
                       "undefined [(distance a c) is undefined]"));
}

TEST(Validator, NumericEffectsCommuteOrConflict) {
  Task t = load(kRover, R"((define (problem two) (:domain rover) (:objects r1 r2 - robot a b c - place)
    (:init (at r1 a) (at r2 b) (= (battery r1) 10) (= (battery r2) 10) (= (used) 0)
           (= (distance a b) 6) (= (distance b a) 6))
    (:goal (and (at r1 b) (at r2 a) (= (used) 12)))))");
  // Both ends increase (used) at 6: increases commute.
  EXPECT_TRUE(Valid(run(t, "0.000: (drive r1 a b) [6]\n0.000: (drive r2 b a) [6]\n")));
  // An assignment does not commute with them.
  EXPECT_TRUE(HasError(run(t, "0.000: (drive r1 a b) [6]\n6.000: (reset)\n"),
                       "steps 1 and 2 are mutex at 6.000: the end of step 1 (0.000: (drive r1 a b)) and step 2 "
                       "(6.000: (reset)) both change (used) in ways that do not commute"));
  // A numeric condition reads what another snap of the happening changes.
  EXPECT_TRUE(HasError(run(t, "0.000: (drive r1 a b) [6]\n0.000: (drive r1 a b) [6]\n"), "are mutex at 0.000"));
}

// ---------------------------------------------------------------------------------------------
// ADL: instantaneous actions with disjunction, equality with a constant, quantifiers, forall and
// when effects.

const char* kPack = R"(
(define (domain pack)
  (:requirements :adl)
  (:types item box)
  (:constants crate - box)
  (:predicates (in ?i - item ?b - box) (wanted ?i - item) (closed ?b - box) (lost ?i - item) (labelled ?b - box))
  (:action put :parameters (?i - item ?b - box)
    :precondition (and (not (closed ?b)) (or (wanted ?i) (= ?b crate)))
    :effect (in ?i ?b))
  (:action close :parameters (?b - box)
    :precondition (and (not (closed ?b)) (forall (?i - item) (imply (wanted ?i) (in ?i ?b))))
    :effect (and (closed ?b) (forall (?i - item) (when (not (in ?i ?b)) (lost ?i)))))
  (:action relabel :parameters (?b - box)
    :precondition (exists (?i - item) (in ?i ?b))
    :effect (and (not (labelled ?b)) (labelled ?b))))
)";

const char* kPackProblem = R"(
(define (problem p) (:domain pack) (:objects x y z - item bag - box)
  (:init (wanted x) (wanted y))
  (:goal (and (closed bag) (labelled bag) (lost z) (not (lost x)))))
)";

TEST(Validator, AdlConditionsAndEffects) {
  Task t = load(kPack, kPackProblem);
  EXPECT_TRUE(Valid(run(t, "0: (put x bag)\n1: (put y bag)\n2: (close bag)\n3: (relabel bag)\n")));
  // Closing before y is in: the forall's counterexample is named.
  EXPECT_TRUE(FailsWith(run(t, "0: (put x bag)\n1: (close bag)\n"),
                        "step 2 (1.000: (close bag)): precondition (forall (?i - item) (imply (wanted ?i) (in ?i "
                        "bag))) does not hold [fails for ?i = y: (in y bag)]"));
  // z is not wanted, so only the constant crate takes it.
  EXPECT_TRUE(Valid(run(t, "0: (put z crate)\n1: (put x bag)\n2: (put y bag)\n3: (close bag)\n4: (relabel bag)\n")));
  EXPECT_TRUE(FailsWith(run(t, "0: (put z bag)\n"),
                        "step 1 (0.000: (put z bag)): precondition (or (wanted z) (= bag crate)) does not hold"));
}

TEST(Validator, InstantaneousActionsInOneHappening) {
  Task t = load(kPack, kPackProblem);
  // Independent puts may share a time; a put and the close that needs it may not.
  EXPECT_TRUE(Valid(run(t, "0: (put x bag)\n0: (put y bag)\n1: (close bag)\n2: (relabel bag)\n")));
  EXPECT_TRUE(HasError(run(t, "0: (put x bag)\n1: (put y bag)\n1: (close bag)\n"),
                       "steps 2 and 3 are mutex at 1.000: step 2 (1.000: (put y bag)) adds (in y bag), which step 3 "
                       "(1.000: (close bag)) needs"));
}

TEST(Validator, DurationOnAnInstantaneousActionIsAWarning) {
  Task t = load(kPack, kPackProblem);
  ValidationReport r = run(t, "0: (put x bag) [2]\n1: (put y bag)\n2: (close bag)\n3: (relabel bag)\n");
  EXPECT_TRUE(Valid(r));
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_EQ(r.warnings[0], "step 1 (0.000: (put x bag)): put is instantaneous; the duration 2.000 is ignored");
}

// ---------------------------------------------------------------------------------------------
// Derived predicates: recursion, negation of a lower stratum, mutex through them.

const char* kGraph = R"(
(define (domain graph)
  (:requirements :typing :derived-predicates :negative-preconditions :existential-preconditions)
  (:types node robot)
  (:predicates (link ?x ?y - node) (at ?r - robot ?x - node) (reach ?x ?y - node) (dead-end ?x - node)
               (visited ?x - node))
  (:derived (reach ?x ?y - node) (or (link ?x ?y) (exists (?z - node) (and (link ?x ?z) (reach ?z ?y)))))
  (:derived (dead-end ?x - node) (not (exists (?y - node) (reach ?x ?y))))
  (:action jump :parameters (?r - robot ?from ?to - node)
    :precondition (and (at ?r ?from) (reach ?from ?to))
    :effect (and (not (at ?r ?from)) (at ?r ?to) (visited ?to)))
  (:action cut :parameters (?x ?y - node)
    :precondition (link ?x ?y)
    :effect (not (link ?x ?y))))
)";

const char* kGraphProblem = R"(
(define (problem g) (:domain graph) (:objects n1 n2 n3 n4 - node bot - robot)
  (:init (at bot n1) (link n1 n2) (link n2 n3) (link n3 n4))
  (:goal (and (at bot n4) (dead-end n4))))
)";

TEST(Validator, DerivedPredicateByRecursion) {
  Task t = load(kGraph, kGraphProblem);
  EXPECT_TRUE(Valid(run(t, "0: (jump bot n1 n4)\n")));
  EXPECT_TRUE(FailsWith(run(t, "0: (jump bot n1 n3)\n1: (jump bot n3 n1)\n"),
                        "step 2 (1.000: (jump bot n3 n1)): precondition (reach n3 n1) does not hold"));
  // Cutting n2-n3 first leaves n4 out of reach; the derived atoms follow the state.
  EXPECT_TRUE(HasError(run(t, "0: (cut n2 n3)\n1: (jump bot n1 n4)\n"), "precondition (reach n1 n4) does not hold"));
}

TEST(Validator, DerivedPredicateWithNegationInTheGoal) {
  Task t = load(kGraph, R"((define (problem g) (:domain graph) (:objects n1 n2 n3 n4 - node bot - robot)
    (:init (at bot n1) (link n1 n2) (link n2 n3) (link n3 n4))
    (:goal (dead-end n3))))");
  EXPECT_TRUE(FailsWith(run(t, ""), "goal (dead-end n3) does not hold at the end of the plan (0.000)"));
  EXPECT_TRUE(Valid(run(t, "0: (cut n3 n4)\n")));
}

TEST(Validator, MutexThroughADerivedPredicate) {
  Task t = load(kGraph, kGraphProblem);
  // jump reads (reach n1 n4), which depends on every link; the cut at the same time changes one.
  EXPECT_TRUE(HasError(run(t, "0: (jump bot n1 n4)\n0: (cut n1 n2)\n"),
                       "steps 1 and 2 are mutex at 0.000: step 2 (0.000: (cut n1 n2)) deletes (link n1 n2), which "
                       "step 1 (0.000: (jump bot n1 n4)) needs"));
}

TEST(Validator, UnstratifiedDerivedPredicatesAreReported) {
  Task t = load(R"((define (domain loop) (:requirements :derived-predicates :negative-preconditions)
      (:predicates (p) (q))
      (:derived (p) (not (q)))
      (:derived (q) (not (p)))))",
                "(define (problem l) (:domain loop) (:init) (:goal (p)))", false);
  ValidationReport r = run(t, "");
  EXPECT_FALSE(r.valid);
  EXPECT_TRUE(HasError(r, "the derived predicates are not stratified"));
}

// ---------------------------------------------------------------------------------------------
// The report's domain and problem (POPF style), with a hand-written plan.

std::string benchmarks_dir() {
  if (const char* dir = std::getenv("RESTOCK_PDDL_BENCHMARKS")) return dir;
  return "/work/shared/benchmarks/pddl";
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

class ValidatorRestock : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string dir = benchmarks_dir() + "/restock";
    if (!std::filesystem::exists(dir + "/domain.pddl")) GTEST_SKIP() << "no " << dir << "/domain.pddl";
    task_ = load(read_text(dir + "/domain.pddl"), read_text(dir + "/problem.pddl"));
  }
  Task task_;
};

// Move, pick, move, place per product, each step 0.001 after the one it depends on.
const char* kRestockPlan =
    "0.000: (move robot1 wp0 wp_table_1)  [10.000]\n"
    "10.001: (pick robot1 april_tag_cube_8 wp_table_1)  [5.000]\n"
    "15.002: (move robot1 wp_table_1 wp_table_4)  [10.000]\n"
    "25.003: (place robot1 april_tag_cube_8 wp_table_4)  [5.000]\n"
    "30.004: (move robot1 wp_table_4 wp_table_1)  [10.000]\n"
    "40.005: (pick robot1 april_tag_cube_23 wp_table_1)  [5.000]\n"
    "45.006: (move robot1 wp_table_1 wp_table_3)  [10.000]\n"
    "55.007: (place1 robot1 april_tag_cube_23 wp_table_3)  [5.000]\n"
    "60.008: (move robot1 wp_table_3 wp_table_1)  [10.000]\n"
    "70.009: (pick robot1 april_tag_cube_15 wp_table_1)  [5.000]\n"
    "75.010: (move robot1 wp_table_1 wp_table_2)  [10.000]\n"
    "85.011: (place2 robot1 april_tag_cube_15 wp_table_2)  [5.000]\n"
    "90.012: (move robot1 wp_table_2 wp_table_1)  [10.000]\n"
    "100.013: (pick robot1 april_tag_cube_24 wp_table_1)  [5.000]\n"
    "105.014: (move robot1 wp_table_1 wp_table_3)  [10.000]\n"
    "115.015: (place1 robot1 april_tag_cube_24 wp_table_3)  [5.000]\n";

TEST_F(ValidatorRestock, HandWrittenPlanIsValid) {
  ValidationReport r = run(task_, kRestockPlan);
  EXPECT_TRUE(Valid(r));
  EXPECT_NEAR(r.makespan, 120.015, 1e-9);
  ASSERT_TRUE(r.metric.has_value());  // minimize (total-time)
  EXPECT_NEAR(*r.metric, 120.015, 1e-9);
}

TEST_F(ValidatorRestock, ProductOnTheWrongTable) {
  // cube 8 is full: it belongs on the shelf, not in the bin.
  std::string plan = kRestockPlan;
  plan.replace(plan.find("(move robot1 wp_table_1 wp_table_4)"), 35, "(move robot1 wp_table_1 wp_table_3)");
  plan.replace(plan.find("(place robot1 april_tag_cube_8 wp_table_4)"), 42,
               "(place1 robot1 april_tag_cube_8 wp_table_3)");
  EXPECT_TRUE(FailsWith(run(task_, plan),
                        "step 4 (25.003: (place1 robot1 april_tag_cube_8 wp_table_3)): at start condition "
                        "(is_not_full april_tag_cube_8) does not hold"));
}

TEST_F(ValidatorRestock, PickWithoutEpsilonAfterTheMove) {
  std::string plan = kRestockPlan;
  plan.replace(plan.find("10.001: (pick"), 6, "10.000");
  EXPECT_TRUE(HasError(run(task_, plan),
                       "steps 1 and 2 are mutex at 10.000: the end of step 1 (0.000: (move robot1 wp0 wp_table_1)) "
                       "adds (can_move robot1), which the start of step 2 (10.000: (pick robot1 april_tag_cube_8 "
                       "wp_table_1)) needs"));
}

TEST_F(ValidatorRestock, MovingWhilePicking) {
  std::string plan = kRestockPlan;
  plan.replace(plan.find("15.002: (move robot1 wp_table_1 wp_table_4)"), 6, "12.000");
  EXPECT_TRUE(HasError(run(task_, plan),
                       "step 3 (12.000: (move robot1 wp_table_1 wp_table_4)): at start condition (can_move robot1) "
                       "does not hold"));
}

// The numeric feature variant: a battery of 60, 10 per move, a charge at the wp0 constant.
TEST(ValidatorRestockFeatures, BatteryRunsOutUnlessCharged) {
  std::string dir = benchmarks_dir() + "/restock-features/num";
  if (!std::filesystem::exists(dir + "/domain.pddl")) GTEST_SKIP() << "no " << dir << "/domain.pddl";
  Task t = load(read_text(dir + "/domain.pddl"), read_text(dir + "/instances/instance-1.pddl"));
  // The plain plan needs eight moves.
  EXPECT_TRUE(FailsWith(run(t, kRestockPlan),
                        "step 13 (90.012: (move robot1 wp_table_2 wp_table_1)): at start condition (>= (battery "
                        "robot1) 10) does not hold [(battery robot1) = 0]"));
  const char* charged =
      "0.000: (move robot1 wp0 wp_table_1)  [10.000]\n"
      "10.001: (pick robot1 april_tag_cube_8 wp_table_1)  [5.000]\n"
      "15.002: (move robot1 wp_table_1 wp_table_4)  [10.000]\n"
      "25.003: (place robot1 april_tag_cube_8 wp_table_4)  [5.000]\n"
      "30.004: (move robot1 wp_table_4 wp_table_1)  [10.000]\n"
      "40.005: (pick robot1 april_tag_cube_23 wp_table_1)  [5.000]\n"
      "45.006: (move robot1 wp_table_1 wp_table_3)  [10.000]\n"
      "55.007: (place1 robot1 april_tag_cube_23 wp_table_3)  [5.000]\n"
      "60.008: (move robot1 wp_table_3 wp0)  [10.000]\n"
      "70.009: (charge robot1)  [20.000]\n"
      "90.010: (move robot1 wp0 wp_table_1)  [10.000]\n"
      "100.011: (pick robot1 april_tag_cube_15 wp_table_1)  [5.000]\n"
      "105.012: (move robot1 wp_table_1 wp_table_2)  [10.000]\n"
      "115.013: (place2 robot1 april_tag_cube_15 wp_table_2)  [5.000]\n"
      "120.014: (move robot1 wp_table_2 wp_table_1)  [10.000]\n"
      "130.015: (pick robot1 april_tag_cube_24 wp_table_1)  [5.000]\n"
      "135.016: (move robot1 wp_table_1 wp_table_3)  [10.000]\n"
      "145.017: (place1 robot1 april_tag_cube_24 wp_table_3)  [5.000]\n";
  EXPECT_TRUE(Valid(run(t, charged)));
}

}  // namespace
}  // namespace restock::planner
