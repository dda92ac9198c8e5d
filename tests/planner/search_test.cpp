// Unit tests of the temporal search: every plan found is checked by the validator (which shares no
// code with the search) and, where it is determined, its makespan. Small domains cover sequential
// and required concurrency, negative and disjunctive preconditions, conditional effects, numeric
// fluents, timed initial literals, derived predicates, unsolvable problems and time-outs; then
// anytime improvement, epsilon separation, and the restock domains.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>

#include "planner/ground/grounder.h"
#include "planner/pddl/parser.h"
#include "planner/plan.h"
#include "planner/search/heuristic.h"
#include "planner/search/search.h"
#include "planner/task.h"
#include "planner/validate/validator.h"
#include "reasoner/diagnostics.h"

namespace restock::planner {
namespace {

struct Problem {
  pddl::Domain domain;
  pddl::Problem problem;
  GroundTask task;
  bool ok = false;
};

Problem load(const std::string& domain_text, const std::string& problem_text) {
  Problem t;
  reasoner::Diagnostics diag;
  bool ok = pddl::parse_domain_string(domain_text, "domain.pddl", t.domain, diag) &&
            pddl::parse_problem_string(problem_text, "problem.pddl", t.problem, diag) &&
            pddl::check_domain(t.domain, diag) && pddl::check_problem(t.domain, t.problem, diag);
  EXPECT_TRUE(ok) << diag.format_all(false);
  if (!ok) return t;
  auto task = ground(t.domain, t.problem, diag);
  EXPECT_TRUE(task.has_value()) << diag.format_all(false);
  if (!task) return t;
  t.task = std::move(*task);
  t.ok = true;
  return t;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string domains_dir() { return std::string(RESTOCK_SOURCE_DIR) + "/planner/domains/"; }
// restock's clean domain with fixed durations, as the search tests reason about exact makespans.
std::string fixtures_dir() { return std::string(RESTOCK_SOURCE_DIR) + "/tests/planner/fixtures/fixed-durations-"; }

SearchOptions first_plan(double time_limit = 5.0) {
  SearchOptions o;
  o.anytime = false;
  o.time_limit_s = time_limit;
  return o;
}

/// Time limits are on CPU time: so are the tests' measurements of them.
double cpu_seconds_since(std::clock_t t0) { return static_cast<double>(std::clock() - t0) / CLOCKS_PER_SEC; }

/// Anytime search with short improvement rounds, so that the test stays fast.
SearchOptions improving(double time_limit = 2.0) {
  SearchOptions o;
  o.anytime = true;
  o.time_limit_s = time_limit;
  o.patience_s = 0.05;
  return o;
}

// --- a plan checked by the validator --------------------------------------------------------

::testing::AssertionResult ValidPlan(const Problem& t, const SearchResult& r, double epsilon = 0.001) {
  if (r.outcome != SearchOutcome::Solved)
    return ::testing::AssertionFailure() << "no plan (outcome " << static_cast<int>(r.outcome) << ")";
  ValidateOptions vo;
  vo.epsilon = epsilon;
  ValidationReport report = validate(t.domain, t.problem, r.plan, vo);
  if (!report.valid)
    return ::testing::AssertionFailure() << "the plan found does not validate:\n"
                                         << report.summary() << format_plan(r.plan);
  if (std::fabs(report.makespan - r.makespan) > 1e-6)
    return ::testing::AssertionFailure() << "search reports makespan " << r.makespan << ", the validator "
                                         << report.makespan << "\n"
                                         << format_plan(r.plan);
  return ::testing::AssertionSuccess();
}

std::string label(const PlanStep& s) {
  std::string out = "(" + s.action;
  for (const auto& a : s.args) out += " " + a;
  return out + ")";
}

const PlanStep* step(const Plan& plan, const std::string& l) {
  for (const auto& s : plan.steps)
    if (label(s) == l) return &s;
  return nullptr;
}

std::map<std::string, int> count_by_name(const Plan& plan) {
  std::map<std::string, int> out;
  for (const auto& s : plan.steps) ++out[s.action];
  return out;
}

// --- epsilon separation ----------------------------------------------------------------------

bool intersects(const std::vector<std::uint32_t>& a, const std::vector<std::uint32_t>& b) {
  for (auto x : a)
    if (std::find(b.begin(), b.end(), x) != b.end()) return true;
  return false;
}

bool interfere(const Snap& a, const Snap& b) {
  return intersects(a.reads, b.writes) || intersects(a.writes, b.reads) || intersects(a.writes, b.writes) ||
         intersects(a.fluent_reads, b.fluent_writes) || intersects(a.fluent_writes, b.fluent_reads) ||
         intersects(a.fluent_writes, b.fluent_writes);
}

struct TimedSnap {
  double time;
  const Snap* snap;
  std::string what;
};

std::vector<TimedSnap> snaps_of(const GroundTask& task, const Plan& plan) {
  std::vector<TimedSnap> out;
  for (const auto& s : plan.steps) {
    const GroundAction* a = nullptr;
    for (const auto& g : task.actions)
      if (g.label() == label(s)) a = &g;
    EXPECT_NE(a, nullptr) << label(s);
    if (!a) continue;
    out.push_back({s.time, &a->start, "start of " + label(s)});
    if (a->durative) out.push_back({s.time + s.duration, &a->end, "end of " + label(s)});
  }
  return out;
}

/// Snaps that interfere are at least epsilon apart. Returns how many pairs of distinct snaps
/// share a time (those that do not interfere).
int ExpectEpsilonSeparated(const GroundTask& task, const Plan& plan, double eps) {
  auto snaps = snaps_of(task, plan);
  int simultaneous = 0;
  for (std::size_t i = 0; i < snaps.size(); ++i)
    for (std::size_t j = i + 1; j < snaps.size(); ++j) {
      double gap = std::fabs(snaps[i].time - snaps[j].time);
      if (interfere(*snaps[i].snap, *snaps[j].snap)) {
        EXPECT_GE(gap, eps - 1e-9) << snaps[i].what << " at " << snaps[i].time << " and " << snaps[j].what << " at "
                                   << snaps[j].time << " interfere";
      } else if (gap < 1e-9) {
        ++simultaneous;
      }
    }
  return simultaneous;
}

// ---------------------------------------------------------------------------------------------
// Instantaneous STRIPS

const char* kBlocks = R"(
(define (domain blocks)
  (:requirements :strips :typing)
  (:types block)
  (:predicates (on ?x ?y - block) (ontable ?x - block) (clear ?x - block) (handempty) (holding ?x - block))
  (:action pick-up :parameters (?x - block)
    :precondition (and (clear ?x) (ontable ?x) (handempty))
    :effect (and (not (ontable ?x)) (not (clear ?x)) (not (handempty)) (holding ?x)))
  (:action put-down :parameters (?x - block)
    :precondition (holding ?x)
    :effect (and (not (holding ?x)) (clear ?x) (handempty) (ontable ?x)))
  (:action stack :parameters (?x ?y - block)
    :precondition (and (holding ?x) (clear ?y))
    :effect (and (not (holding ?x)) (not (clear ?y)) (clear ?x) (handempty) (on ?x ?y)))
  (:action unstack :parameters (?x ?y - block)
    :precondition (and (on ?x ?y) (clear ?x) (handempty))
    :effect (and (holding ?x) (clear ?y) (not (clear ?x)) (not (handempty)) (not (on ?x ?y)))))
)";

TEST(Search, InstantaneousStripsPlanIsValid) {
  // Sussman's anomaly: c on a; goal a on b on c.
  Problem t = load(kBlocks,
                   "(define (problem sussman) (:domain blocks) (:objects a b c - block)\n"
                   "  (:init (on c a) (ontable a) (ontable b) (clear c) (clear b) (handempty))\n"
                   "  (:goal (and (on a b) (on b c))))");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan());
  ASSERT_TRUE(ValidPlan(t, r));
  EXPECT_GE(r.plan.steps.size(), 6u);
  for (const auto& s : r.plan.steps) EXPECT_EQ(s.duration, 0) << label(s);
  // Every step depends on the one before (the hand): 0, 0.001, 0.002, ...
  std::vector<double> times;
  for (const auto& s : r.plan.steps) times.push_back(s.time);
  std::sort(times.begin(), times.end());
  for (std::size_t i = 0; i < times.size(); ++i) EXPECT_NEAR(times[i], 0.001 * static_cast<double>(i), 1e-9);
  ExpectEpsilonSeparated(t.task, r.plan, 0.001);
}

TEST(Search, GoalTrueInitiallyGivesTheEmptyPlan) {
  Problem t = load(kBlocks,
                   "(define (problem done) (:domain blocks) (:objects a b - block)\n"
                   "  (:init (on a b) (ontable b) (clear a) (handempty)) (:goal (on a b)))");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan());
  ASSERT_TRUE(ValidPlan(t, r));
  EXPECT_TRUE(r.plan.steps.empty());
  EXPECT_EQ(r.makespan, 0);
}

// ---------------------------------------------------------------------------------------------
// Durative actions

const char* kRoute = R"(
(define (domain route)
  (:requirements :strips :typing :durative-actions)
  (:types place)
  (:predicates (at ?p - place) (road ?a ?b - place))
  (:durative-action drive
    :parameters (?a ?b - place)
    :duration (= ?duration 10)
    :condition (and (at start (at ?a)) (at start (road ?a ?b)))
    :effect (and (at start (not (at ?a))) (at end (at ?b)))))
)";

TEST(Search, SequentialDurativeChainMakespanIsDurationsPlusEpsilons) {
  Problem t = load(kRoute,
                   "(define (problem p) (:domain route) (:objects a b c d - place)\n"
                   "  (:init (at a) (road a b) (road b c) (road c d)) (:goal (at d)))");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan());
  ASSERT_TRUE(ValidPlan(t, r));
  ASSERT_EQ(r.plan.steps.size(), 3u);
  EXPECT_NEAR(r.makespan, 30.002, 1e-9);
  const PlanStep* second = step(r.plan, "(drive b c)");
  ASSERT_NE(second, nullptr);
  EXPECT_NEAR(second->time, 10.001, 1e-9);
  EXPECT_NEAR(second->duration, 10, 1e-9);
}

const char* kWindow = R"(
(define (domain window)
  (:requirements :strips :durative-actions)
  (:predicates (window) (done) (flagged))
  (:durative-action hold-open
    :parameters ()
    :duration (= ?duration 10)
    :condition (at start (not (done)))
    :effect (and (at start (window)) (at end (not (window)))))
  (:durative-action work
    :parameters ()
    :duration (= ?duration 3)
    :condition (and (at start (window)) (over all (window)))
    :effect (at end (done)))
  (:action flag :parameters () :precondition (window) :effect (flagged)))
)";

TEST(Search, RequiredConcurrencyDurativeInsideDurative) {
  // work needs the window hold-open adds at start and deletes at end: it must run inside it.
  Problem t = load(kWindow, "(define (problem p) (:domain window) (:init) (:goal (done)))");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan());
  ASSERT_TRUE(ValidPlan(t, r));
  const PlanStep* a = step(r.plan, "(hold-open)");
  const PlanStep* b = step(r.plan, "(work)");
  ASSERT_NE(a, nullptr);
  ASSERT_NE(b, nullptr);
  EXPECT_GE(b->time, a->time + 0.001 - 1e-9);
  EXPECT_LE(b->time + b->duration, a->time + a->duration - 0.001 + 1e-9);
  EXPECT_NEAR(r.makespan, a->time + 10, 1e-9);
  EXPECT_NEAR(r.makespan, 10, 1e-9);
}

TEST(Search, RequiredConcurrencyInstantInsideDurative) {
  Problem t = load(kWindow, "(define (problem p) (:domain window) (:init) (:goal (flagged)))");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan());
  ASSERT_TRUE(ValidPlan(t, r));
  const PlanStep* a = step(r.plan, "(hold-open)");
  const PlanStep* f = step(r.plan, "(flag)");
  ASSERT_NE(a, nullptr);
  ASSERT_NE(f, nullptr);
  EXPECT_GT(f->time, a->time);
  EXPECT_LT(f->time, a->time + a->duration);
  EXPECT_NEAR(r.makespan, 10, 1e-9);
}

// Required concurrency at scale: a candle burns 5 s, soldering a wire takes 2 s by its light and
// both hands, so each candle serves two wires and no more, and there are just enough candles. A
// solder started too late for the candle's light to last has no completion: pruning it when it is
// generated (the candle's end must follow it) keeps the search linear; without that, hill-climbing
// burned through candles and best-first search took seconds at 8 candles and minutes at 12.
const char* kCandles = R"(
(define (domain candles)
  (:requirements :typing :durative-actions)
  (:types candle wire)
  (:predicates (hands-free) (unlit ?c - candle) (burning ?c - candle) (soldered ?w - wire))
  (:durative-action light
    :parameters (?c - candle)
    :duration (= ?duration 5)
    :condition (at start (unlit ?c))
    :effect (and (at start (not (unlit ?c))) (at start (burning ?c)) (at end (not (burning ?c)))))
  (:durative-action solder
    :parameters (?w - wire ?c - candle)
    :duration (= ?duration 2)
    :condition (and (at start (hands-free)) (over all (burning ?c)))
    :effect (and (at start (not (hands-free))) (at end (soldered ?w)) (at end (hands-free)))))
)";

std::string candle_problem(int candles, int wires) {
  std::string objects, init = "(hands-free)", goal;
  for (int i = 0; i < candles; ++i) {
    objects += " c" + std::to_string(i);
    init += " (unlit c" + std::to_string(i) + ")";
  }
  objects += " - candle";
  for (int i = 0; i < wires; ++i) {
    objects += " w" + std::to_string(i);
    goal += " (soldered w" + std::to_string(i) + ")";
  }
  return "(define (problem p) (:domain candles) (:objects" + objects + " - wire) (:init " + init + ") (:goal (and" +
         goal + ")))";
}

TEST(Search, RequiredConcurrencyScalesWhenEveryCandleMustServeTwoWires) {
  for (int candles : {4, 12, 24}) {
    Problem t = load(kCandles, candle_problem(candles, 2 * candles - 1));
    ASSERT_TRUE(t.ok);
    std::clock_t started = std::clock();
    SearchResult r = search(t.task, first_plan(10.0));
    double cpu = static_cast<double>(std::clock() - started) / CLOCKS_PER_SEC;
    ASSERT_TRUE(ValidPlan(t, r)) << candles << " candles";
    // Two wires per candle, one after the other: 4 s of work and the epsilons per candle.
    EXPECT_LT(r.makespan, 4.0 * candles + 0.01 * candles) << format_plan(r.plan);
    EXPECT_LT(cpu, 1.0) << candles << " candles";
  }
}

// A camera stays calibrated over each image and loses its calibration at the image's end: two
// images taken at once can never both end.
const char* kCamera = R"(
(define (domain camera)
  (:requirements :strips :typing :durative-actions)
  (:types objective)
  (:predicates (calibrated) (have ?o - objective))
  (:durative-action calibrate
    :parameters () :duration (= ?duration 2)
    :condition (at start (not (calibrated)))
    :effect (at end (calibrated)))
  (:durative-action take-image
    :parameters (?o - objective) :duration (= ?duration 5)
    :condition (over all (calibrated))
    :effect (and (at end (have ?o)) (at end (not (calibrated))))))
)";

std::string camera_problem(int objectives) {
  std::string objects, goal;
  for (int i = 0; i < objectives; ++i) {
    objects += " o" + std::to_string(i);
    goal += " (have o" + std::to_string(i) + ")";
  }
  return "(define (problem p) (:domain camera) (:objects" + objects + " - objective) (:init) (:goal (and" + goal +
         ")))";
}

TEST(Search, RunningActionsThatCannotAllEndAreNotStarted) {
  // Each image needs a calibration of its own; starting a second image during the first leaves
  // ends that no order allows, and the search does not go there.
  for (int objectives : {3, 8}) {
    Problem t = load(kCamera, camera_problem(objectives));
    ASSERT_TRUE(t.ok);
    SearchResult r = search(t.task, first_plan(10.0));
    ASSERT_TRUE(ValidPlan(t, r)) << objectives << " objectives";
    EXPECT_EQ(r.plan.steps.size(), 2u * objectives) << format_plan(r.plan);
    // Four steps per image and a few alternatives (starting images at once generated twice as many).
    EXPECT_LE(r.stats.generated, 5u * objectives) << objectives << " objectives";
  }
}

// ---------------------------------------------------------------------------------------------
// The temporal relaxed planning graph heuristic

const char* kDeadline = R"(
(define (domain deadline)
  (:requirements :strips :durative-actions :timed-initial-literals)
  (:predicates (open) (slow-ok) (done))
  (:durative-action quick
    :parameters () :duration (= ?duration 10)
    :condition (and (at start (open)) (at end (open)))
    :effect (at end (done)))
  (:durative-action slow
    :parameters () :duration (= ?duration 30)
    :condition (at start (slow-ok))
    :effect (at end (done))))
)";

Problem load_files(const std::string& domain, const std::string& problem);  // planner/domains/ files

int h_of_initial_state(const GroundTask& task, std::vector<std::uint32_t>* helpful = nullptr) {
  RelaxedPlanHeuristic h(task, 0.001);
  std::vector<bool> atoms = task.init;
  return h.evaluate(atoms, task.init_fluents, {}, 0, 0.0, helpful);
}

TEST(Heuristic, AFactATimedLiteralDeletesServesOnlyUntilThen) {
  // (open) closes at 5 for good; quick needs it at its end, 10 later: only slow can reach the goal.
  Problem t = load(kDeadline,
                   "(define (problem p) (:domain deadline) (:init (open) (slow-ok) (at 5 (not (open))))"
                   " (:goal (done)))");
  ASSERT_TRUE(t.ok);
  std::vector<std::uint32_t> helpful;
  EXPECT_EQ(h_of_initial_state(t.task, &helpful), 2);  // slow's start and end
  ASSERT_EQ(helpful.size(), 1u);
  EXPECT_EQ(t.task.actions[helpful[0] / 2].name, "slow");
  // Without slow, the relaxation sees that nothing reaches the goal.
  Problem u =
      load(kDeadline, "(define (problem p) (:domain deadline) (:init (open) (at 5 (not (open)))) (:goal (done)))");
  ASSERT_TRUE(u.ok);
  EXPECT_EQ(h_of_initial_state(u.task), RelaxedPlanHeuristic::kDeadEnd);
  // A window that opens again later has no deadline.
  Problem w = load(kDeadline,
                   "(define (problem p) (:domain deadline) (:init (open) (at 5 (not (open))) (at 20 (open)))"
                   " (:goal (done)))");
  ASSERT_TRUE(w.ok);
  EXPECT_EQ(h_of_initial_state(w.task), 2);
}

// The report's POPF-style store with a second robot: `can_move ?r` is a lock (every action deletes
// it at start and adds it back at end).
std::string popf_store_with_two_robots() {
  std::string text = read_text(domains_dir() + "restock-popf-problem.pddl");
  auto replace = [&](const std::string& from, const std::string& to) {
    auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) text.replace(at, from.size(), to);
  };
  replace("robot1 - robot", "robot1 robot2 - robot");
  replace("(can_move robot1)", "(can_move robot1) (robot-at robot2 wp0) (free robot2) (can_move robot2)");
  return text;
}

TEST(Heuristic, WorkSpreadsOverAgentsAndTheEstimateSeesIt) {
  // Two robots, four products: the relaxed plan gives each robot work (its helpful snaps start
  // both robots), and the time it estimates is no more than with one robot.
  std::string domain = read_text(domains_dir() + "restock-popf.pddl");
  Problem one = load(domain, read_text(domains_dir() + "restock-popf-problem.pddl"));
  Problem two = load(domain, popf_store_with_two_robots());
  ASSERT_TRUE(one.ok && two.ok);
  RelaxedPlanHeuristic h1(one.task, 0.001), h2(two.task, 0.001);
  std::vector<bool> a1 = one.task.init, a2 = two.task.init;
  std::vector<std::uint32_t> helpful;
  ASSERT_NE(h1.evaluate(a1, one.task.init_fluents, {}, 0, 0.0, nullptr), RelaxedPlanHeuristic::kDeadEnd);
  ASSERT_NE(h2.evaluate(a2, two.task.init_fluents, {}, 0, 0.0, &helpful), RelaxedPlanHeuristic::kDeadEnd);
  ASSERT_TRUE(h2.has_locks());
  std::set<std::string> robots;
  for (auto snap : helpful) robots.insert(two.task.actions[snap / 2].args.at(0));
  EXPECT_EQ(robots, (std::set<std::string>{"robot1", "robot2"}));
  EXPECT_GT(h1.remaining_time(), 0);
  EXPECT_LE(h2.remaining_time(), h1.remaining_time());
}

TEST(Heuristic, ARunningActionEndsWhenItsRemainingTimeHasPassed) {
  Problem t = load(kDeadline, "(define (problem p) (:domain deadline) (:init (open)) (:goal (done)))");
  ASSERT_TRUE(t.ok);
  std::uint32_t quick = 0;
  while (t.task.actions[quick].name != "quick") ++quick;
  RelaxedPlanHeuristic h(t.task, 0.001);
  std::vector<bool> atoms = t.task.init;
  EXPECT_EQ(h.evaluate(atoms, t.task.init_fluents, {{quick, 4.0}}, 0, 6.0, nullptr), 1);  // its end
  EXPECT_NEAR(h.remaining_time(), 4.0, 1e-9);
}

const char* kStretch = R"(
(define (domain stretch)
  (:requirements :strips :durative-actions :duration-inequalities)
  (:predicates (done))
  (:durative-action work
    :parameters ()
    :duration (and (>= ?duration 2) (<= ?duration 5))
    :condition (at start (not (done)))
    :effect (at end (done))))
)";

TEST(Search, DurationInequalitiesTakeTheShortestDuration) {
  Problem t = load(kStretch, "(define (problem p) (:domain stretch) (:init) (:goal (done)))");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan());
  ASSERT_TRUE(ValidPlan(t, r));
  ASSERT_EQ(r.plan.steps.size(), 1u);
  EXPECT_NEAR(r.plan.steps[0].duration, 2, 1e-9);
  EXPECT_NEAR(r.makespan, 2, 1e-9);
}

// The only plans stretch wait beyond its minimum: its end needs what prepare, started after it,
// adds 10 later.
const char* kLate = R"(
(define (domain late)
  (:requirements :strips :durative-actions :duration-inequalities)
  (:predicates (started) (ready) (done))
  (:durative-action wait
    :parameters ()
    :duration (>= ?duration 2)
    :condition (at end (ready))
    :effect (and (at start (started)) (at end (done))))
  (:durative-action prepare
    :parameters ()
    :duration (= ?duration 10)
    :condition (at start (started))
    :effect (at end (ready))))
)";

TEST(Search, DurationInequalityStretchedToFitAConcurrentAction) {
  Problem t = load(kLate, "(define (problem p) (:domain late) (:init) (:goal (done)))");
  ASSERT_TRUE(t.ok);
  // A plan exists (the validator agrees) ...
  {
    Plan plan;
    reasoner::Diagnostics diag;
    ASSERT_TRUE(parse_plan_string("0.000: (wait) [10.002]\n0.001: (prepare) [10.000]\n", "plan", plan, diag));
    ValidationReport report = validate(t.domain, t.problem, plan);
    ASSERT_TRUE(report.valid) << report.summary();
  }
  // ... so the search must not claim there is none.
  SearchResult r = search(t.task, first_plan(1.0));
  EXPECT_FALSE(r.outcome == SearchOutcome::Unsolvable && r.exhausted) << "claims no plan exists";
  ASSERT_TRUE(ValidPlan(t, r));
  EXPECT_NEAR(r.makespan, 10.002, 1e-9);
}

// ---------------------------------------------------------------------------------------------
// ADL: negative and disjunctive preconditions, conditional effects

const char* kDoor = R"(
(define (domain door)
  (:requirements :strips :negative-preconditions :disjunctive-preconditions)
  (:predicates (locked) (open) (has-key) (has-card) (inside))
  (:action lock :parameters () :precondition (not (locked)) :effect (locked))
  (:action unlock :parameters () :precondition (locked) :effect (not (locked)))
  (:action open-door :parameters () :precondition (not (locked)) :effect (open))
  (:action get-key :parameters () :precondition (not (has-key)) :effect (has-key))
  (:action enter :parameters () :precondition (and (open) (or (has-key) (has-card))) :effect (inside)))
)";

TEST(Search, NegativePreconditions) {
  Problem t = load(kDoor, "(define (problem p) (:domain door) (:init (locked) (has-card)) (:goal (open)))");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan());
  ASSERT_TRUE(ValidPlan(t, r));
  const PlanStep* u = step(r.plan, "(unlock)");
  const PlanStep* o = step(r.plan, "(open-door)");
  ASSERT_NE(u, nullptr);
  ASSERT_NE(o, nullptr);
  EXPECT_GE(o->time, u->time + 0.001 - 1e-9);
  EXPECT_EQ(r.plan.steps.size(), 2u);
  EXPECT_NEAR(r.makespan, 0.001, 1e-9);
}

TEST(Search, DisjunctivePreconditions) {
  // The card is enough: no key needed.
  Problem t = load(kDoor, "(define (problem p) (:domain door) (:init (has-card)) (:goal (inside)))");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan());
  ASSERT_TRUE(ValidPlan(t, r));
  EXPECT_EQ(step(r.plan, "(get-key)"), nullptr) << format_plan(r.plan);
  EXPECT_EQ(r.plan.steps.size(), 2u) << format_plan(r.plan);
  // Neither key nor card: the key it is.
  Problem u = load(kDoor, "(define (problem p) (:domain door) (:init) (:goal (inside)))");
  ASSERT_TRUE(u.ok);
  SearchResult s = search(u.task, first_plan());
  ASSERT_TRUE(ValidPlan(u, s));
  ASSERT_NE(step(s.plan, "(get-key)"), nullptr) << format_plan(s.plan);
}

const char* kLamp = R"(
(define (domain lamp)
  (:requirements :strips :conditional-effects :negative-preconditions)
  (:predicates (ok) (broken) (light) (flipped))
  (:action repair :parameters () :precondition (broken) :effect (and (ok) (not (broken))))
  (:action flip :parameters () :precondition (not (flipped))
    :effect (and (flipped) (when (ok) (light))))
  (:action reset :parameters () :precondition (flipped) :effect (not (flipped))))
)";

TEST(Search, ConditionalEffects) {
  Problem t = load(kLamp, "(define (problem p) (:domain lamp) (:init (broken)) (:goal (light)))");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan());
  ASSERT_TRUE(ValidPlan(t, r));
  const PlanStep* repair = step(r.plan, "(repair)");
  ASSERT_NE(repair, nullptr) << format_plan(r.plan);
  // The flip that lights the lamp comes after the repair.
  bool lit_after_repair = false;
  for (const auto& s : r.plan.steps)
    if (s.action == "flip" && s.time >= repair->time + 0.001 - 1e-9) lit_after_repair = true;
  EXPECT_TRUE(lit_after_repair) << format_plan(r.plan);
}

// `(when (at start c) (at end e))`: the condition is checked at the start, the effect happens at
// the end (PDDL 2.1), even when the action itself deletes c at start.
const char* kStartCondition = R"(
(define (domain startcond)
  (:requirements :strips :durative-actions :conditional-effects)
  (:predicates (fresh) (served))
  (:durative-action serve
    :parameters ()
    :duration (= ?duration 4)
    :condition (at start (fresh))
    :effect (and (at start (not (fresh)))
                 (when (at start (fresh)) (at end (served))))))
)";

TEST(Search, ConditionalEffectWithAtStartConditionAndAtEndEffect) {
  Problem t = load(kStartCondition, "(define (problem p) (:domain startcond) (:init (fresh)) (:goal (served)))");
  ASSERT_TRUE(t.ok);
  // The validator's semantics: starting serve while fresh serves at the end.
  {
    Plan plan;
    reasoner::Diagnostics diag;
    ASSERT_TRUE(parse_plan_string("0.000: (serve) [4.000]\n", "plan", plan, diag));
    ValidationReport report = validate(t.domain, t.problem, plan);
    ASSERT_TRUE(report.valid) << report.summary();
  }
  SearchResult r = search(t.task, first_plan(1.0));
  ASSERT_TRUE(ValidPlan(t, r));
  EXPECT_NEAR(r.makespan, 4, 1e-9);
}

// ---------------------------------------------------------------------------------------------
// Numeric fluents

const char* kBattery = R"(
(define (domain battery)
  (:requirements :strips :typing :durative-actions :numeric-fluents)
  (:types place)
  (:predicates (at ?p - place) (link ?a ?b - place) (charger ?p - place))
  (:functions (battery) (cost ?a ?b - place))
  (:durative-action move
    :parameters (?a ?b - place)
    :duration (= ?duration 5)
    :condition (and (at start (at ?a)) (at start (link ?a ?b)) (at start (>= (battery) (cost ?a ?b))))
    :effect (and (at start (not (at ?a))) (at start (decrease (battery) (cost ?a ?b))) (at end (at ?b))))
  (:durative-action recharge
    :parameters (?p - place)
    :duration (= ?duration 4)
    :condition (and (at start (charger ?p)) (over all (at ?p)))
    :effect (at end (assign (battery) 30))))
)";

const char* kBatteryProblem = R"(
(define (problem p) (:domain battery) (:objects w0 w1 w2 w3 - place)
  (:init (at w0) (link w0 w1) (link w1 w2) (link w2 w3) (charger w1)
         (= (battery) 25) (= (cost w0 w1) 10) (= (cost w1 w2) 10) (= (cost w2 w3) 10))
  (:goal (at w3)))
)";

TEST(Search, NumericBatteryForcesARecharge) {
  Problem t = load(kBattery, kBatteryProblem);
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan());
  ASSERT_TRUE(ValidPlan(t, r));
  const PlanStep* charge = step(r.plan, "(recharge w1)");
  ASSERT_NE(charge, nullptr) << format_plan(r.plan);
  const PlanStep* last = step(r.plan, "(move w2 w3)");
  ASSERT_NE(last, nullptr);
  EXPECT_GT(last->time, charge->time + charge->duration);
  // move, recharge, move, move: 5 + 4 + 5 + 5 and three epsilons.
  SearchResult best = search(t.task, improving());
  ASSERT_TRUE(ValidPlan(t, best));
  EXPECT_NEAR(best.makespan, 19.003, 1e-9) << format_plan(best.plan);
}

TEST(Search, NumericBatteryWithoutChargerIsUnsolvable) {
  std::string problem = kBatteryProblem;
  problem.replace(problem.find("(charger w1)"), 12, "");
  Problem t = load(kBattery, problem);
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan(2.0));
  EXPECT_EQ(r.outcome, SearchOutcome::Unsolvable);
  EXPECT_TRUE(r.exhausted);
}

// A step that drains the battery must not happen while an action needing the charge over all runs,
// even when the search applies it after that action's end.
const char* kDrain = R"(
(define (domain drain)
  (:requirements :strips :durative-actions :numeric-fluents)
  (:predicates (scanned))
  (:functions (battery))
  (:durative-action scan
    :parameters ()
    :duration (= ?duration 10)
    :condition (over all (>= (battery) 5))
    :effect (at end (scanned)))
  (:action burn :parameters () :effect (decrease (battery) 8)))
)";

TEST(Search, NumericInvariantIsProtectedFromLaterSteps) {
  // burn needs nothing, but must come after scan ends: during scan, the battery must stay >= 5.
  Problem t = load(kDrain,
                   "(define (problem p) (:domain drain) (:init (= (battery) 10))\n"
                   "  (:goal (and (scanned) (< (battery) 5))))");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan(2.0));
  ASSERT_TRUE(ValidPlan(t, r));
  const PlanStep* scan = step(r.plan, "(scan)");
  const PlanStep* burn = step(r.plan, "(burn)");
  ASSERT_NE(scan, nullptr);
  ASSERT_NE(burn, nullptr);
  EXPECT_GE(burn->time, scan->time + scan->duration - 1e-9) << format_plan(r.plan);
}

// ---------------------------------------------------------------------------------------------
// Timed initial literals

TEST(Search, AnActionIsNotStartedWhenADeadlinePassesBeforeItsEnd) {
  // (open) closes at 5 for good and quick needs it at its end, 10 after its start: only slow
  // reaches the goal.
  Problem t = load(kDeadline,
                   "(define (problem p) (:domain deadline) (:init (open) (slow-ok) (at 5 (not (open))))"
                   " (:goal (done)))");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan());
  ASSERT_TRUE(ValidPlan(t, r));
  ASSERT_NE(step(r.plan, "(slow)"), nullptr) << format_plan(r.plan);
  EXPECT_EQ(step(r.plan, "(quick)"), nullptr) << format_plan(r.plan);
  // Improvement (on the layered graph, which has no times) does not start quick either: 14 nodes
  // in all, 17 when it does.
  SearchResult best = search(t.task, improving());
  ASSERT_TRUE(ValidPlan(t, best));
  EXPECT_LE(best.stats.generated, 15u);
}

// A tank filled one unit per pour (at its end) and drained one unit at a time.
const char* kFill = R"(
(define (domain fill)
  (:requirements :strips :durative-actions :numeric-fluents)
  (:predicates (open))
  (:functions (level) (spout))
  (:durative-action pour
    :parameters ()
    :duration (= ?duration 2)
    :condition (and (at start (open)) (at start (>= (spout) 1)))
    :effect (at end (increase (level) (spout))))
  (:action drain :parameters () :effect (decrease (level) 1)))
)";

Problem fill(const std::string& init, const std::string& goal) {
  return load(kFill, "(define (problem p) (:domain fill) (:init " + init + ") (:goal " + goal + "))");
}

TEST(Heuristic, ANumericGoalCountsEveryApplicationItNeeds) {
  // Five pours of one unit each: five starts and five ends.
  Problem t = fill("(open) (= (level) 0) (= (spout) 1)", "(>= (level) 5)");
  ASSERT_TRUE(t.ok);
  std::vector<std::uint32_t> helpful;
  EXPECT_EQ(h_of_initial_state(t.task, &helpful), 10);
  ASSERT_EQ(helpful.size(), 1u);
  EXPECT_EQ(t.task.actions[helpful[0] / 2].name, "pour");
  // The relaxation reaches the goal at the first pour's end at the earliest.
  RelaxedPlanHeuristic h(t.task, 0.001);
  std::vector<bool> atoms = t.task.init;
  std::vector<double> fluents = t.task.init_fluents;
  ASSERT_EQ(h.evaluate(atoms, fluents, {}, 0, 0.0, nullptr), 10);
  EXPECT_GE(h.goal_time(), 2.0);
  // Three units in: two pours left; a pour of two units: one.
  auto level = std::find(t.task.fluent_names.begin(), t.task.fluent_names.end(), "(level)");
  ASSERT_NE(level, t.task.fluent_names.end());
  fluents[level - t.task.fluent_names.begin()] = 3;
  EXPECT_EQ(h.evaluate(atoms, fluents, {}, 0, 0.0, nullptr), 4);
  Problem wide = fill("(open) (= (level) 0) (= (spout) 2)", "(>= (level) 5)");
  ASSERT_TRUE(wide.ok);
  EXPECT_EQ(h_of_initial_state(wide.task), 6);
  // Down to -2, two drains; exactly 3, three pours; strictly above 2, three pours.
  EXPECT_EQ(h_of_initial_state(fill("(open) (= (level) 0) (= (spout) 1)", "(<= (level) -2)").task), 2);
  EXPECT_EQ(h_of_initial_state(fill("(open) (= (level) 0) (= (spout) 1)", "(= (level) 3)").task), 6);
  EXPECT_EQ(h_of_initial_state(fill("(open) (= (level) 0) (= (spout) 1)", "(> (level) 2)").task), 6);
  // A goal already met costs nothing.
  EXPECT_EQ(h_of_initial_state(fill("(open) (= (level) 7) (= (spout) 1)", "(>= (level) 5)").task), 0);
  // FF's layered graph counts the same.
  RelaxedPlanHeuristic layered(t.task, 0.001);
  layered.set_temporal(false);
  fluents = t.task.init_fluents;
  EXPECT_EQ(layered.evaluate(atoms, fluents, {}, 0, 0.0, nullptr), 10);
  fluents[level - t.task.fluent_names.begin()] = 3;
  EXPECT_EQ(layered.evaluate(atoms, fluents, {}, 0, 0.0, nullptr), 4);
  Problem closed = fill("(= (level) 0) (= (spout) 1)", "(>= (level) 5)");
  ASSERT_TRUE(closed.ok);
  RelaxedPlanHeuristic layered_closed(closed.task, 0.001);
  layered_closed.set_temporal(false);
  std::vector<bool> closed_atoms = closed.task.init;
  EXPECT_EQ(layered_closed.evaluate(closed_atoms, closed.task.init_fluents, {}, 0, 0.0, nullptr),
            RelaxedPlanHeuristic::kDeadEnd);
}

TEST(Heuristic, ANumericGoalNothingCanReachIsADeadEnd) {
  // Closed: no pour, and draining only lowers the level.
  Problem closed = fill("(= (level) 0) (= (spout) 1)", "(>= (level) 5)");
  ASSERT_TRUE(closed.ok);
  EXPECT_EQ(h_of_initial_state(closed.task), RelaxedPlanHeuristic::kDeadEnd);
  // A pour whose numeric condition fails in every state (the spout never changes) reaches nothing.
  Problem dry = fill("(open) (= (level) 0) (= (spout) 0)", "(>= (level) 5)");
  ASSERT_TRUE(dry.ok);
  EXPECT_EQ(h_of_initial_state(dry.task), RelaxedPlanHeuristic::kDeadEnd);
  SearchResult r = search(closed.task, first_plan(2.0));
  EXPECT_EQ(r.outcome, SearchOutcome::Unsolvable);
}

TEST(Search, ANumericGoalIsPlannedWithRepeatedActions) {
  Problem t = fill("(open) (= (level) 1) (= (spout) 1)", "(>= (level) 4)");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan());
  ASSERT_TRUE(ValidPlan(t, r));
  EXPECT_EQ(r.plan.steps.size(), 3u) << format_plan(r.plan);
  EXPECT_LE(r.stats.expanded, 10u);
}

const char* kShop = R"(
(define (domain shop)
  (:requirements :strips :durative-actions :timed-initial-literals)
  (:predicates (open) (delivered) (ready))
  (:action prepare :parameters () :effect (ready))
  (:durative-action deliver
    :parameters ()
    :duration (= ?duration 5)
    :condition (and (at start (ready)) (over all (open)))
    :effect (at end (delivered))))
)";

TEST(Search, TimedInitialLiteralsOpenAWindow) {
  Problem t = load(kShop,
                   "(define (problem p) (:domain shop) (:init (at 20 (open)) (at 30 (not (open))))\n"
                   "  (:goal (delivered)))");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan());
  ASSERT_TRUE(ValidPlan(t, r));
  const PlanStep* d = step(r.plan, "(deliver)");
  ASSERT_NE(d, nullptr);
  EXPECT_GE(d->time, 20);
  EXPECT_LE(d->time + d->duration, 30);
  // Right after the window opens.
  EXPECT_NEAR(d->time, 20.001, 1e-9);
  EXPECT_NEAR(r.makespan, 25.001, 1e-9);
}

TEST(Search, TimedWindowTooShortIsUnsolvable) {
  Problem t = load(kShop,
                   "(define (problem p) (:domain shop) (:init (at 20 (open)) (at 23 (not (open))))\n"
                   "  (:goal (delivered)))");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan(2.0));
  EXPECT_EQ(r.outcome, SearchOutcome::Unsolvable) << format_plan(r.plan);
  EXPECT_TRUE(r.exhausted);
}

// ---------------------------------------------------------------------------------------------
// Derived predicates

const char* kDerived = R"(
(define (domain derived)
  (:requirements :strips :derived-predicates)
  (:predicates (a) (b) (ready) (done))
  (:action make-a :parameters () :effect (a))
  (:action make-b :parameters () :precondition (a) :effect (b))
  (:action finish :parameters () :precondition (ready) :effect (done))
  (:derived (ready) (and (a) (b))))
)";

TEST(Search, DerivedPredicateInAPrecondition) {
  Problem t = load(kDerived, "(define (problem p) (:domain derived) (:init) (:goal (done)))");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan(2.0));
  ASSERT_TRUE(ValidPlan(t, r));
  EXPECT_NE(step(r.plan, "(finish)"), nullptr);
}

TEST(Search, DerivedPredicateAsTheGoal) {
  Problem t = load(kDerived, "(define (problem p) (:domain derived) (:init) (:goal (ready)))");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan(2.0));
  ASSERT_TRUE(ValidPlan(t, r));
  EXPECT_EQ(r.plan.steps.size(), 2u);
}

// A derived atom's value depends on the atoms of its body: a step that changes them interferes
// with a step that reads the derived atom, so the two must be epsilon apart.
const char* kDerivedNegative = R"(
(define (domain dneg)
  (:requirements :strips :derived-predicates :negative-preconditions)
  (:predicates (q) (d) (done))
  (:derived (d) (q))
  (:action clear :parameters () :precondition (q) :effect (not (q)))
  (:action finish :parameters () :precondition (not (d)) :effect (done)))
)";

TEST(Search, StepsChangingADerivedAtomsBodyAreOrderedBeforeItsReaders) {
  Problem t = load(kDerivedNegative, "(define (problem p) (:domain dneg) (:init (q)) (:goal (done)))");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan(2.0));
  ASSERT_TRUE(ValidPlan(t, r));
  const PlanStep* clear = step(r.plan, "(clear)");
  const PlanStep* finish = step(r.plan, "(finish)");
  ASSERT_NE(clear, nullptr);
  ASSERT_NE(finish, nullptr);
  EXPECT_GE(finish->time, clear->time + 0.001 - 1e-9) << format_plan(r.plan);
}

// ---------------------------------------------------------------------------------------------
// No plan

const char* kExclusive = R"(
(define (domain exclusive)
  (:requirements :strips :typing)
  (:types switch)
  (:predicates (a) (b) (both) (on ?s - switch))
  (:action get-a :parameters () :effect (and (a) (not (b))))
  (:action get-b :parameters () :effect (and (b) (not (a))))
  (:action finish :parameters () :precondition (and (a) (b)) :effect (both))
  (:action turn-on :parameters (?s - switch) :effect (on ?s))
  (:action turn-off :parameters (?s - switch) :precondition (on ?s) :effect (not (on ?s))))
)";

std::string exclusive_problem(int switches) {
  std::string objects;
  for (int i = 0; i < switches; ++i) objects += " s" + std::to_string(i);
  if (switches > 0) objects += " - switch";
  return "(define (problem p) (:domain exclusive) (:objects" + objects + ") (:init) (:goal (both)))";
}

TEST(Search, UnsolvableWhenTheSearchIsExhausted) {
  // a and b exclude each other: the relaxation reaches (both), no plan does.
  Problem t = load(kExclusive, exclusive_problem(2));
  ASSERT_TRUE(t.ok);
  EXPECT_TRUE(t.task.unreachable_goals.empty());
  SearchResult r = search(t.task, first_plan(5.0));
  EXPECT_EQ(r.outcome, SearchOutcome::Unsolvable);
  EXPECT_TRUE(r.exhausted);
  EXPECT_TRUE(r.plan.steps.empty());
}

TEST(Search, UnsolvableWhenAGoalIsRelaxedUnreachable) {
  Problem t = load(kRoute,
                   "(define (problem p) (:domain route) (:objects a b c - place)\n"
                   "  (:init (at a) (road a b)) (:goal (at c)))");
  ASSERT_TRUE(t.ok);
  ASSERT_EQ(t.task.unreachable_goals.size(), 1u);
  EXPECT_EQ(t.task.unreachable_goals[0].first, "(at c)");
  SearchResult r = search(t.task, first_plan(2.0));
  EXPECT_EQ(r.outcome, SearchOutcome::Unsolvable);
  EXPECT_TRUE(r.exhausted);
}

TEST(Search, TimeLimitExpires) {
  // 2^16 switch settings times the a/b states: far more than 0.1 s of search.
  Problem t = load(kExclusive, exclusive_problem(16));
  ASSERT_TRUE(t.ok);
  std::clock_t t0 = std::clock();
  SearchResult r = search(t.task, first_plan(0.1));
  double seconds = cpu_seconds_since(t0);
  EXPECT_EQ(r.outcome, SearchOutcome::TimedOut);
  EXPECT_FALSE(r.exhausted);
  EXPECT_LT(seconds, 0.6);
}

// ---------------------------------------------------------------------------------------------
// Epsilon separation

const char* kCarry = R"(
(define (domain carry)
  (:requirements :strips :typing :durative-actions)
  (:types robot place item)
  (:predicates (at ?r - robot ?p - place) (item-at ?i - item ?p - place) (has ?r - robot ?i - item))
  (:durative-action move
    :parameters (?r - robot ?a ?b - place)
    :duration (= ?duration 10)
    :condition (at start (at ?r ?a))
    :effect (and (at start (not (at ?r ?a))) (at end (at ?r ?b))))
  (:durative-action take
    :parameters (?r - robot ?i - item ?p - place)
    :duration (= ?duration 2)
    :condition (and (at start (item-at ?i ?p)) (over all (at ?r ?p)))
    :effect (and (at start (not (item-at ?i ?p))) (at end (has ?r ?i)))))
)";

TEST(Search, InterferingStepsAreEpsilonApartOthersShareATime) {
  Problem t = load(kCarry,
                   "(define (problem p) (:domain carry) (:objects r1 r2 - robot home x y - place i j - item)\n"
                   "  (:init (at r1 home) (at r2 home) (item-at i x) (item-at j y))\n"
                   "  (:goal (and (has r1 i) (has r2 j))))");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, improving());
  ASSERT_TRUE(ValidPlan(t, r));
  // Both robots drive at once, each takes its item epsilon after arriving.
  EXPECT_NEAR(r.makespan, 12.001, 1e-9) << format_plan(r.plan);
  int simultaneous = ExpectEpsilonSeparated(t.task, r.plan, 0.001);
  EXPECT_GT(simultaneous, 0) << format_plan(r.plan);
  const PlanStep* m1 = step(r.plan, "(move r1 home x)");
  const PlanStep* m2 = step(r.plan, "(move r2 home y)");
  ASSERT_NE(m1, nullptr);
  ASSERT_NE(m2, nullptr);
  EXPECT_NEAR(m1->time, m2->time, 1e-9);
}

TEST(Search, LargerEpsilonSeparatesByThatMuch) {
  Problem t = load(kRoute,
                   "(define (problem p) (:domain route) (:objects a b c d - place)\n"
                   "  (:init (at a) (road a b) (road b c) (road c d)) (:goal (at d)))");
  ASSERT_TRUE(t.ok);
  SearchOptions o = first_plan();
  o.epsilon = 0.01;
  SearchResult r = search(t.task, o);
  ASSERT_TRUE(ValidPlan(t, r, 0.01));
  EXPECT_NEAR(r.makespan, 30.02, 1e-9);
  ExpectEpsilonSeparated(t.task, r.plan, 0.01);
}

// ---------------------------------------------------------------------------------------------
// The restock domains

Problem load_files(const std::string& domain, const std::string& problem) {
  return load(read_text(domains_dir() + domain), read_text(domains_dir() + problem));
}
Problem load_fixtures(const std::string& domain, const std::string& problem) {
  return load(read_text(fixtures_dir() + domain), read_text(fixtures_dir() + problem));
}

/// One move-pick-move-place chain per product: each product is picked once and placed once, the
/// place after the pick, and the robot moves before each.
void ExpectOneChainPerProduct(const Plan& plan, const std::set<std::string>& place_actions) {
  auto count = count_by_name(plan);
  int places = 0;
  for (const auto& name : place_actions) places += count[name];
  EXPECT_EQ(plan.steps.size(), 16u) << format_plan(plan);
  EXPECT_EQ(count["move"], 8) << format_plan(plan);
  EXPECT_EQ(count["pick"], 4) << format_plan(plan);
  EXPECT_EQ(places, 4) << format_plan(plan);
  std::map<std::string, const PlanStep*> pick, place;
  for (const auto& s : plan.steps) {
    if (s.action == "pick") pick[s.args.at(1)] = &s;
    if (place_actions.count(s.action)) place[s.args.at(1)] = &s;
  }
  EXPECT_EQ(pick.size(), 4u);
  EXPECT_EQ(place.size(), 4u);
  for (const auto& [product, p] : pick) {
    ASSERT_TRUE(place.count(product)) << product;
    EXPECT_GT(place[product]->time, p->time + p->duration) << product;
    // A move of the same robot ends between the pick and the place.
    bool moved = false;
    for (const auto& s : plan.steps)
      if (s.action == "move" && s.args[0] == p->args[0] && s.time > p->time &&
          s.time + s.duration < place[product]->time)
        moved = true;
    EXPECT_TRUE(moved) << product;
  }
}

TEST(SearchRestock, OneRobotPlanHasOneChainPerProduct) {
  Problem t = load_fixtures("restock.pddl", "restock-problem.pddl");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan());
  ASSERT_TRUE(ValidPlan(t, r));
  ExpectOneChainPerProduct(r.plan, {"place"});
  // One robot, every step after the one before: 4 x (10 + 5 + 10 + 5) and 15 epsilons.
  EXPECT_NEAR(r.makespan, 120.015, 1e-9);
  ExpectEpsilonSeparated(t.task, r.plan, 0.001);
}

TEST(SearchRestock, PopfStyleDomainPlanHasOneChainPerProduct) {
  Problem t = load_files("restock-popf.pddl", "restock-popf-problem.pddl");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan());
  ASSERT_TRUE(ValidPlan(t, r));
  ExpectOneChainPerProduct(r.plan, {"place", "place1", "place2"});
  EXPECT_NEAR(r.makespan, 120.015, 1e-9);
  // Each product ends up on its table kind.
  const std::map<std::string, std::string> expected = {{"april_tag_cube_8", "place"},
                                                       {"april_tag_cube_23", "place1"},
                                                       {"april_tag_cube_15", "place2"},
                                                       {"april_tag_cube_24", "place1"}};
  for (const auto& s : r.plan.steps) {
    if (s.action.rfind("place", 0) == 0) {
      EXPECT_EQ(s.action, expected.at(s.args.at(1))) << label(s);
    }
  }
}

TEST(SearchRestock, TwoRobotsFirstPlanSpreadsTheWorkAndOverlaps) {
  Problem t = load_fixtures("restock.pddl", "restock-problem-2robots.pddl");
  ASSERT_TRUE(t.ok);
  // The relaxed plan weighs each robot's load (a robot's position is a state variable its actions
  // hold): the first plan already gives both robots chains, and ends before one robot alone would.
  SearchResult first = search(t.task, first_plan());
  ASSERT_TRUE(ValidPlan(t, first));
  std::map<std::string, int> chains;
  for (const auto& s : first.plan.steps)
    if (s.action == "place") ++chains[s.args.at(0)];
  EXPECT_EQ(chains.size(), 2u) << format_plan(first.plan);
  EXPECT_LT(first.makespan, 120.015 - 1) << format_plan(first.plan);
  // Some step of robot1 overlaps some step of robot2.
  bool overlap = false;
  for (const auto& a : first.plan.steps)
    for (const auto& b : first.plan.steps)
      if (a.args[0] == "robot1" && b.args[0] == "robot2" && a.time < b.time + b.duration &&
          b.time < a.time + a.duration)
        overlap = true;
  EXPECT_TRUE(overlap) << format_plan(first.plan);
  int simultaneous = ExpectEpsilonSeparated(t.task, first.plan, 0.001);
  EXPECT_GT(simultaneous, 0);
  // Improvement: each robot two chains, 2 x 30 and 7 epsilons, the shortest there is.
  SearchResult best = search(t.task, improving());
  ASSERT_TRUE(ValidPlan(t, best));
  EXPECT_NEAR(best.makespan, 60.007, 1e-9) << format_plan(best.plan);
}

// A store of the clean domain with `products` products on the stock table (cycling through the
// other three tables) and two robots.
std::string two_robot_store(int products) {
  const char* tables[] = {"shelf_table", "bin_table", "refrigerator_table"};
  std::string objects, init, goal;
  for (int i = 0; i < products; ++i) {
    std::string p = "p" + std::to_string(i);
    objects += " " + p;
    init += " (on " + p + " stock_table) (store-in " + p + " " + tables[i % 3] + ")";
    goal += " (on " + p + " " + tables[i % 3] + ")";
  }
  return "(define (problem store) (:domain restock)\n"
         "  (:objects robot1 robot2 - robot wp0 wp1 wp2 wp3 wp4 - waypoint\n"
         "            stock_table refrigerator_table bin_table shelf_table - table" +
         objects +
         " - product)\n"
         "  (:init (robot-at robot1 wp0) (robot-at robot2 wp0) (table-at stock_table wp1)\n"
         "         (table-at refrigerator_table wp2) (table-at bin_table wp3) (table-at shelf_table wp4)" +
         init + ")\n  (:goal (and" + goal + ")))\n";
}

TEST(SearchRestock, AnytimeShortensTheFirstPlan) {
  Problem t = load(read_text(fixtures_dir() + "restock.pddl"), two_robot_store(16));
  ASSERT_TRUE(t.ok);
  // The whole task's search (the goal agenda finds the shortest plan at once, see below).
  SearchOptions o = first_plan();
  o.agenda = false;
  SearchResult first = search(t.task, o);
  ASSERT_TRUE(ValidPlan(t, first));
  o = improving(5.0);
  o.agenda = false;
  SearchResult best = search(t.task, o);
  ASSERT_TRUE(ValidPlan(t, best));
  auto count = count_by_name(best.plan);
  EXPECT_EQ(count["pick"], 16);
  EXPECT_EQ(count["place"], 16);
  EXPECT_GE(best.stats.plans_found, 2u);
  EXPECT_LT(best.makespan, first.makespan - 1) << format_plan(best.plan);
  // Sixteen chains of 30 over two robots: no plan is shorter than 8 x 30.
  EXPECT_GE(best.makespan, 240.0);
}

// Sixteen independent goals: the goal agenda plans one product at a time on the task projected
// onto it, each robot taking the next product when it is free, and the schedule stays concurrent.
TEST(SearchRestock, GoalAgendaPlansPartByPartAndSpreadsTheWork) {
  Problem t = load(read_text(fixtures_dir() + "restock.pddl"), two_robot_store(16));
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan());
  ASSERT_TRUE(ValidPlan(t, r));
  auto count = count_by_name(r.plan);
  EXPECT_EQ(count["pick"], 16);
  EXPECT_EQ(count["place"], 16);
  std::map<std::string, int> places;
  for (const auto& s : r.plan.steps)
    if (s.action == "place") ++places[s.args.at(0)];
  EXPECT_EQ(places["robot1"], 8) << format_plan(r.plan);
  EXPECT_EQ(places["robot2"], 8) << format_plan(r.plan);
  // Sixteen chains of 30 over two robots: 8 x 30 and the epsilons between steps.
  EXPECT_NEAR(r.makespan, 240.031, 1e-6) << format_plan(r.plan);
  ExpectEpsilonSeparated(t.task, r.plan, 0.001);
  // The bound: the relaxation's critical path (move, pick, place: the robot may be at both tables
  // at once in the relaxation).
  EXPECT_NEAR(r.makespan_bound, 20.002, 1e-6);
  EXPECT_LE(r.makespan_bound, r.makespan);
}

// The agenda gives way to the whole task's search when a part cannot be planned on its own: here
// the second part's product must first be taken off the table the first part fills.
TEST(SearchRestock, GoalAgendaFallsBackWhenAPartNeedsAnother) {
  std::string domain = read_text(domains_dir() + "restock.pddl");
  std::string objects, init, goal;
  for (int i = 0; i < 16; ++i) {
    std::string p = "p" + std::to_string(i);
    objects += " " + p;
    init += " (on " + p + " a) (store-in " + p + " b)";
    goal += " (on " + p + " b)";
  }
  std::string problem =
      "(define (problem fall-back) (:domain restock)\n"
      "  (:objects r - robot w1 w2 - waypoint a b - table" +
      objects +
      " - product)\n"
      "  (:init (robot-at r w1) (table-at a w1) (table-at b w2)" +
      init +
      " (= (pick-time) 1) (= (place-time) 1) (= (free-slots a) 0) (= (free-slots b) 16)\n"
      "   (= (travel-time w1 w2) 2) (= (travel-time w2 w1) 2) (= (travel-time w1 w1) 0.1)\n"
      "   (= (travel-time w2 w2) 0.1))\n"
      "  (:goal (and" +
      goal + ")))\n";
  Problem t = load(domain, problem);
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan());
  ASSERT_TRUE(ValidPlan(t, r));
  EXPECT_EQ(count_by_name(r.plan)["place"], 16);
}

TEST(SearchRestock, TimeLimitDuringImprovementKeepsTheBestPlanSoFar) {
  Problem t = load_fixtures("restock.pddl", "restock-problem-2robots.pddl");
  ASSERT_TRUE(t.ok);
  SearchOptions o;
  o.anytime = true;
  o.time_limit_s = 0.3;
  o.patience_s = 10;  // improvement rounds would run on; the time limit stops them
  // The limit is on CPU time (a loaded machine stretches the wall clock, not this).
  std::clock_t t0 = std::clock();
  SearchResult r = search(t.task, o);
  double seconds = cpu_seconds_since(t0);
  EXPECT_LT(seconds, 0.8);
  EXPECT_EQ(r.outcome, SearchOutcome::Solved);
  ASSERT_TRUE(ValidPlan(t, r));
  ExpectOneChainPerProduct(r.plan, {"place"});
  EXPECT_LE(r.makespan, 120.015 + 1e-9);
}

// The shipped domain takes its durations and table capacities from numeric fluents the
// knowledge base writes: a valid plan places every product, and no schedule is shorter than the
// robot's one unavoidable chain per product (pick 6 + place 4.5 each, and some move between).
TEST(SearchRestock, ShippedDomainPlansWithDerivedDurationsAndSlots) {
  Problem t = load_files("restock.pddl", "restock-problem.pddl");
  ASSERT_TRUE(t.ok);
  SearchResult r = search(t.task, first_plan());
  ASSERT_TRUE(ValidPlan(t, r));
  auto count = count_by_name(r.plan);
  EXPECT_EQ(count["pick"], 4);
  EXPECT_EQ(count["place"], 4);
  for (const auto& s : r.plan.steps) {
    if (s.action == "pick") {
      EXPECT_NEAR(s.duration, 6.0, 1e-9);
    }
    if (s.action == "place") {
      EXPECT_NEAR(s.duration, 4.5, 1e-9);
    }
  }
  EXPECT_GT(r.makespan, 4 * (6.0 + 4.5 + 4.6));
}

// A table with one free slot takes one product: the second product for it has no plan.
TEST(SearchRestock, FreeSlotsLimitWhatATableTakes) {
  std::string domain = read_text(domains_dir() + "restock.pddl");
  std::string problem =
      "(define (problem full) (:domain restock)\n"
      "  (:objects r - robot w1 w2 - waypoint a b - table p q - product)\n"
      "  (:init (robot-at r w1) (table-at a w1) (table-at b w2) (on p a) (on q a)\n"
      "         (store-in p b) (store-in q b) (= (pick-time) 1) (= (place-time) 1)\n"
      "         (= (free-slots a) 0) (= (free-slots b) SLOTS)\n"
      "         (= (travel-time w1 w2) 2) (= (travel-time w2 w1) 2) (= (travel-time w1 w1) 0.1)\n"
      "         (= (travel-time w2 w2) 0.1))\n"
      "  (:goal (and (on p b) (on q b))))\n";
  auto with = [&](const std::string& slots) {
    std::string text = problem;
    text.replace(text.find("SLOTS"), 5, slots);
    return load(domain, text);
  };
  Problem two = with("2");
  ASSERT_TRUE(two.ok);
  ASSERT_TRUE(ValidPlan(two, search(two.task, first_plan())));
  Problem one = with("1");
  ASSERT_TRUE(one.ok);
  EXPECT_EQ(search(one.task, first_plan()).outcome, SearchOutcome::Unsolvable);
}

}  // namespace
}  // namespace restock::planner
