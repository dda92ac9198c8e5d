// Plans for stores of the clean domain at scale: the store's makespan bound (planner/store_bound.h),
// with exact figures on small problems worked out by hand, never above a plan the search finds,
// and 0 for other shapes; and plan shortening (planner/search/shortcut.h), which merges an agent's
// detours into direct moves.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "planner/ground/grounder.h"
#include "planner/pddl/parser.h"
#include "planner/plan.h"
#include "planner/search/search.h"
#include "planner/search/shortcut.h"
#include "planner/store_bound.h"
#include "planner/validate/validator.h"

namespace restock::planner {
namespace {

std::string clean_domain() {
  std::ifstream in(std::string(RESTOCK_SOURCE_DIR) + "/planner/domains/restock.pddl");
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// Waypoint w0 (start), w1 (stock), w2 (fridge), w3 (bin). The route w1 -> w3 takes 10 s direct
// and 3 + 3 s through w2: the bound must take the shorter route. (store-in ?p ?t) is the place
// action's condition, as the store's rules derive it.
std::string problem(const std::string& robots, const std::string& products_init, const std::string& goal,
                    const std::string& extra_objects = "") {
  return "(define (problem p) (:domain restock)\n"
         "(:objects " +
         robots + " - robot w0 w1 w2 w3 - waypoint stock fridge bin - table " + extra_objects +
         ")\n(:init (table-at stock w1) (table-at fridge w2) (table-at bin w3)\n" + products_init +
         "\n(= (pick-time) 6) (= (place-time) 4)\n"
         "(= (free-slots stock) 10) (= (free-slots fridge) 10) (= (free-slots bin) 10)\n"
         "(= (travel-time w0 w1) 2) (= (travel-time w1 w0) 2)\n"
         "(= (travel-time w1 w2) 3) (= (travel-time w2 w1) 3) (= (travel-time w2 w3) 3) (= (travel-time w3 w2) 3)\n"
         "(= (travel-time w1 w3) 10) (= (travel-time w3 w1) 10))\n"
         "(:goal (and " +
         goal + ")))\n";
}

struct Loaded {
  pddl::Domain domain;
  pddl::Problem problem;
};

Loaded load(const std::string& problem_text) {
  Loaded l;
  reasoner::Diagnostics diag;
  bool ok = pddl::parse_domain_string(clean_domain(), "restock.pddl", l.domain, diag) &&
            pddl::parse_problem_string(problem_text, "problem.pddl", l.problem, diag) &&
            pddl::check_domain(l.domain, diag) && pddl::check_problem(l.domain, l.problem, diag);
  EXPECT_TRUE(ok) << diag.format_all(false);
  return l;
}

/// The best makespan the search finds in `seconds` (it is never below the bound if the bound is sound).
double best_makespan(const Loaded& l, double seconds) {
  reasoner::Diagnostics diag;
  auto task = ground(l.domain, l.problem, diag);
  EXPECT_TRUE(task.has_value()) << diag.format_all(false);
  if (!task) return 0;
  SearchOptions o;
  o.time_limit_s = seconds;
  o.progress = nullptr;
  SearchResult r = search(*task, o);
  EXPECT_EQ(r.outcome, SearchOutcome::Solved);
  ValidateOptions vo;
  auto report = validate(l.domain, l.problem, r.plan, vo);
  EXPECT_TRUE(report.valid) << report.summary();
  return r.makespan;
}

TEST(StoreBound, OneRobotOwesEveryTripAndTheWaysBackButTheLast) {
  // Two products from the stock table to the bin: reach 2, then per product pick 6 + carry 6
  // (through the fridge) + place 4, and one way back of 6 in between: 2 + 16 + 6 + 16 = 40.
  Loaded l = load(problem("r1", "(robot-at r1 w0) (on a stock) (on b stock) (store-in a bin) (store-in b bin)",
                          "(on a bin) (on b bin)", "a b - product"));
  EXPECT_NEAR(store_makespan_bound(l.problem), 40.0, 1e-9);
  double best = best_makespan(l, 5.0);
  EXPECT_GE(best, 40.0);
  // The plan reaches it but for the epsilons between its steps.
  EXPECT_LT(best, 40.0 + 0.02);
}

TEST(StoreBound, WorkIsSharedByTheRobotsThatCanDoIt) {
  // Four products to the fridge, two robots: each product is pick 6 + carry 3 + place 4 = 13 and
  // a way back of 3; the first pick costs each robot 2. (4 x 13 + 4 x 3 - 2 x 3 + 2 x 2) / 2 = 31;
  // one robot alone would owe 2 + 52 + 9 = 63, so two share it.
  Loaded l = load(problem("r1 r2",
                          "(robot-at r1 w0) (robot-at r2 w0) (on a stock) (on b stock) (on c stock) (on d stock) "
                          "(store-in a fridge) (store-in b fridge) (store-in c fridge) (store-in d fridge)",
                          "(on a fridge) (on b fridge) (on c fridge) (on d fridge)", "a b c d - product"));
  EXPECT_NEAR(store_makespan_bound(l.problem), 31.0, 1e-9);
  EXPECT_GE(best_makespan(l, 5.0), 31.0);
}

TEST(StoreBound, OneLongTripBoundsWhatManyRobotsCannotSplit) {
  // One product, three robots: only one robot can carry it (2 + 6 + 6 + 4 = 18).
  Loaded l =
      load(problem("r1 r2 r3", "(robot-at r1 w0) (robot-at r2 w0) (robot-at r3 w0) (on a stock) (store-in a bin)",
                   "(on a bin)", "a - product"));
  EXPECT_NEAR(store_makespan_bound(l.problem), 18.0, 1e-9);
  EXPECT_GE(best_makespan(l, 2.0), 18.0);
}

TEST(StoreBound, HeldAndPlacedProductsOweOnlyWhatIsLeft) {
  // r1 stands at the stock table holding a; b is already in the bin: a costs carry 6 + place 4.
  Loaded l =
      load(problem("r1", "(robot-at r1 w1) (holding r1 a) (loaded r1) (on b bin) (store-in a bin) (store-in b bin)",
                   "(on a bin) (on b bin)", "a b - product"));
  EXPECT_NEAR(store_makespan_bound(l.problem), 10.0, 1e-9);
  EXPECT_GE(best_makespan(l, 2.0), 10.0);
}

TEST(StoreBound, OtherGoalsHaveNone) {
  Loaded l = load(problem("r1", "(robot-at r1 w0) (on a stock)", "(placed a)", "a - product"));
  EXPECT_EQ(store_makespan_bound(l.problem), 0.0);
  Loaded far = load(problem("r1", "(robot-at r1 w0) (on a stock)", "(on a bin) (robot-at r1 w0)", "a - product"));
  EXPECT_EQ(store_makespan_bound(far.problem), 0.0);
}

Plan read_plan(const std::string& text) {
  Plan plan;
  reasoner::Diagnostics diag;
  EXPECT_TRUE(parse_plan_string(text, "plan.txt", plan, diag)) << diag.format_all(false);
  return plan;
}

GroundTask ground_task(const Loaded& l) {
  reasoner::Diagnostics diag;
  auto task = ground(l.domain, l.problem, diag);
  EXPECT_TRUE(task.has_value()) << diag.format_all(false);
  return task ? std::move(*task) : GroundTask{};
}

// The robot carries a to the bin through the fridge's waypoint (3 + 3 s) where the direct move
// takes 10 s: nothing to merge. With the direct move at 5 s, the two moves become one, the place
// comes 1 s earlier, and the plan still validates.
TEST(Shortcut, TwoMovesInARowBecomeTheShorterDirectOne) {
  std::string init = "(robot-at r1 w1) (on a stock) (store-in a bin)";
  std::string plan_text =
      "0.000: (pick r1 a stock w1) [6.000]\n"
      "6.001: (move r1 w1 w2) [3.000]\n"
      "9.002: (move r1 w2 w3) [3.000]\n"
      "12.003: (place r1 a bin w3) [4.000]\n";
  Loaded slow = load(problem("r1", init, "(on a bin)", "a - product"));
  EXPECT_FALSE(shortcut_plan(ground_task(slow), read_plan(plan_text), 0.001, nullptr).has_value());

  std::string direct = problem("r1", init, "(on a bin)", "a - product");
  direct.replace(direct.find("(= (travel-time w1 w3) 10)"), 26, "(= (travel-time w1 w3) 5)");
  Loaded fast = load(direct);
  ShortcutStats stats;
  auto shorter = shortcut_plan(ground_task(fast), read_plan(plan_text), 0.001, nullptr, &stats);
  ASSERT_TRUE(shorter.has_value());
  EXPECT_EQ(stats.merged, 1u);
  ASSERT_EQ(shorter->steps.size(), 3u) << format_plan(*shorter);
  EXPECT_EQ(shorter->steps[1].action, "move");
  EXPECT_EQ(shorter->steps[1].args, (std::vector<std::string>{"r1", "w1", "w3"}));
  EXPECT_NEAR(shorter->makespan(), 15.002, 1e-9) << format_plan(*shorter);
  auto report = validate(fast.domain, fast.problem, *shorter, {});
  EXPECT_TRUE(report.valid) << report.summary();
}

// The waypoint in between is where the robot puts a down and picks it up again: the moves stay.
TEST(Shortcut, AMoveWhoseEndIsUsedStays) {
  std::string text =
      problem("r1", "(robot-at r1 w1) (on a stock) (store-in a fridge) (store-in a bin)", "(on a bin)", "a - product");
  text.replace(text.find("(= (travel-time w1 w3) 10)"), 26, "(= (travel-time w1 w3) 5)");
  Loaded l = load(text);
  ShortcutStats stats;
  auto shorter = shortcut_plan(ground_task(l),
                               read_plan("0.000: (pick r1 a stock w1) [6.000]\n"
                                         "6.001: (move r1 w1 w2) [3.000]\n"
                                         "9.002: (place r1 a fridge w2) [4.000]\n"
                                         "13.003: (pick r1 a fridge w2) [6.000]\n"
                                         "19.004: (move r1 w2 w3) [3.000]\n"
                                         "22.005: (place r1 a bin w3) [4.000]\n"),
                               0.001, nullptr, &stats);
  EXPECT_EQ(stats.merged, 0u);
  EXPECT_FALSE(shorter.has_value());
}

}  // namespace
}  // namespace restock::planner
