#include "planner/store_bound.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace restock::planner {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The bound's argument. Split a robot's work into jobs: pick a product at waypoint x, carry it,
// place it at waypoint y. A robot's time is at least
//     (start -> first pick) + sum over its jobs of (pick + carry + place) + (place -> next pick).
// A product's jobs carry it from its table's waypoint s to its goal's waypoint g, so their carrying
// adds up to at least D(s, g), the shortest route (moves need not obey the triangle inequality).
// After a product's last place at g, the robot's next pick is either a product where it was
// delivered (at least beta(g) = the shortest route from g to any waypoint where a goal product
// waits) or a product some robot put down on the way (a relay), whose extra pick and place no
// product's own work counts: either way at least back(g) = min(beta(g), pick + place). The same
// holds for a robot's first pick from its start. The last job of each working robot has no way
// back; with k robots working, at most the k largest back(g) are not owed, and the makespan is at
// least the work divided by k. The robots that work are not known, so the bound is the least over
// k = 1..robots; a single product's trip from the nearest robot bounds it too.
struct StoreTask {
  std::vector<std::string> waypoints;
  std::map<std::string, std::size_t> waypoint_index;
  std::vector<std::vector<double>> travel;  // shortest routes, kInf when unreachable
  std::map<std::string, std::string> table_waypoint, robot_at, holder;
  std::map<std::string, std::string> product_on;
  std::map<std::string, double> constants;  // pick-time, place-time
};

std::size_t index_of(StoreTask& t, const std::string& waypoint) {
  auto [it, added] = t.waypoint_index.emplace(waypoint, t.waypoints.size());
  if (added) t.waypoints.push_back(waypoint);
  return it->second;
}

bool read_init(const pddl::Problem& problem, StoreTask& t) {
  std::vector<std::tuple<std::size_t, std::size_t, double>> edges;
  for (const auto& e : problem.init) {
    const auto& a = e.atom;
    std::vector<std::string> args;
    for (const auto& term : a.args) args.push_back(term.name);
    if (e.kind == pddl::InitElement::Kind::TimedLiteral) return false;  // the world changes by itself
    if (e.kind == pddl::InitElement::Kind::FluentValue) {
      if (a.predicate == "travel-time" && args.size() == 2) {
        if (!(e.value >= 0)) return false;
        edges.emplace_back(index_of(t, args[0]), index_of(t, args[1]), e.value);
      } else if (args.empty()) {
        t.constants[a.predicate] = e.value;
      }
      continue;
    }
    if (a.predicate == "robot-at" && args.size() == 2) {
      t.robot_at[args[0]] = args[1];
      index_of(t, args[1]);
    } else if (a.predicate == "table-at" && args.size() == 2) {
      t.table_waypoint[args[0]] = args[1];
      index_of(t, args[1]);
    } else if (a.predicate == "on" && args.size() == 2) {
      t.product_on[args[0]] = args[1];
    } else if (a.predicate == "holding" && args.size() == 2) {
      t.holder[args[1]] = args[0];
    }
  }
  const std::size_t n = t.waypoints.size();
  t.travel.assign(n, std::vector<double>(n, kInf));
  for (std::size_t i = 0; i < n; ++i) t.travel[i][i] = 0;
  for (auto [from, to, d] : edges) t.travel[from][to] = std::min(t.travel[from][to], d);
  for (std::size_t k = 0; k < n; ++k)
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = 0; j < n; ++j) t.travel[i][j] = std::min(t.travel[i][j], t.travel[i][k] + t.travel[k][j]);
  return t.constants.count("pick-time") && t.constants.count("place-time");
}

/// The goal's (on ?p ?t) atoms, product -> table; false for any other goal.
bool read_goal(const pddl::Condition& c, std::map<std::string, std::string>& out) {
  using K = pddl::Condition::Kind;
  if (c.kind == K::True) return true;
  if (c.kind == K::And) {
    for (const auto& child : c.children)
      if (!read_goal(child, out)) return false;
    return true;
  }
  if (c.kind != K::Atom || c.atom.predicate != "on" || c.atom.args.size() != 2) return false;
  return out.emplace(c.atom.args[0].name, c.atom.args[1].name).second;
}

}  // namespace

double store_makespan_bound(const pddl::Problem& problem) {
  StoreTask t;
  std::map<std::string, std::string> goals;
  if (!read_init(problem, t) || !read_goal(problem.goal, goals) || t.robot_at.empty()) return 0;
  const double pick = t.constants["pick-time"], place = t.constants["place-time"];
  if (!(pick >= 0) || !(place >= 0)) return 0;

  struct Job {
    std::size_t from = 0, to = 0;
    bool held = false;  // already in a gripper: no pick, carried from where its robot is
    std::string robot;
  };
  std::vector<Job> jobs;
  std::set<std::size_t> sources;  // waypoints where a goal product waits
  for (const auto& [product, table] : goals) {
    auto goal_wp = t.table_waypoint.find(table);
    if (goal_wp == t.table_waypoint.end()) return 0;
    Job job;
    job.to = t.waypoint_index.at(goal_wp->second);
    if (auto on = t.product_on.find(product); on != t.product_on.end()) {
      if (on->second == table) continue;  // already there
      auto wp = t.table_waypoint.find(on->second);
      if (wp == t.table_waypoint.end()) return 0;
      job.from = t.waypoint_index.at(wp->second);
      sources.insert(job.from);
    } else if (auto h = t.holder.find(product); h != t.holder.end() && t.robot_at.count(h->second)) {
      job.held = true;
      job.robot = h->second;
      job.from = t.waypoint_index.at(t.robot_at.at(h->second));
    } else {
      return 0;  // neither on a table nor held: not the domain's shape
    }
    jobs.push_back(job);
  }
  if (jobs.empty()) return 0;

  auto back_from = [&](std::size_t waypoint) {
    double beta = kInf;
    for (std::size_t s : sources) beta = std::min(beta, t.travel[waypoint][s]);
    return std::min(beta, pick + place);
  };
  double work = 0, single = 0;
  std::vector<double> backs;
  std::set<std::string> holding_robots;
  for (const auto& job : jobs) {
    double carry = t.travel[job.from][job.to];
    if (!std::isfinite(carry)) return 0;  // unreachable: the search will say so
    double own = (job.held ? 0 : pick) + carry + place;
    work += own;
    backs.push_back(back_from(job.to));
    if (job.held) {
      holding_robots.insert(job.robot);
      single = std::max(single, own);
    } else {
      double reach = kInf;
      for (const auto& [robot, at] : t.robot_at) reach = std::min(reach, t.travel[t.waypoint_index.at(at)][job.from]);
      single = std::max(single, reach + own);
    }
  }
  // A robot's first pick: from its start to the nearest waiting product (none for a robot already
  // holding one: its first job starts where it stands).
  std::vector<double> firsts;
  for (const auto& [robot, at] : t.robot_at) {
    if (holding_robots.count(robot)) {
      firsts.push_back(0);
      continue;
    }
    firsts.push_back(sources.empty() ? 0 : back_from(t.waypoint_index.at(at)));
  }
  std::sort(backs.begin(), backs.end(), std::greater<>());
  std::sort(firsts.begin(), firsts.end());
  double total_back = 0;
  for (double b : backs) total_back += b;
  double best = kInf, dropped = 0, first = 0;
  const std::size_t robots = std::min(firsts.size(), jobs.size());
  for (std::size_t k = 1; k <= robots; ++k) {
    dropped += backs[k - 1];
    first += firsts[k - 1];
    best = std::min(best, (work + total_back - dropped + first) / static_cast<double>(k));
  }
  return std::max(best, single);
}

}  // namespace restock::planner
