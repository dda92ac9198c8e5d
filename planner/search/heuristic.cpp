#include "planner/search/heuristic.h"

#include "planner/formula.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <string>

namespace restock::planner {

namespace {

// The least duration an action's constraints allow (their lower bounds; 0 without one). Without
// fluents, NaN when a bound depends on the state; with them, a bound that is undefined is skipped.
double shortest_duration(const GroundAction& act, const std::vector<double>* fluents) {
  double lo = 0;
  std::vector<bool> no_atoms;
  for (const auto& [op, term] : act.duration) {
    if (op != pddl::CompareOp::Eq && op != pddl::CompareOp::Ge && op != pddl::CompareOp::Gt) continue;
    if (!fluents) {
      if (term.kind != NumTerm::Kind::Const) return std::nan("");
      lo = std::max(lo, term.value);
      continue;
    }
    double v = planner::evaluate(term, StateView{no_atoms, *fluents});
    if (!std::isnan(v)) lo = std::max(lo, v);
  }
  return lo;
}

}  // namespace

RelaxedPlanHeuristic::RelaxedPlanHeuristic(const GroundTask& task, double epsilon)
    : task_(task), epsilon_(epsilon), tick_scale_(16.0 / epsilon) {
  atoms_ = task.atom_names.size();
  const std::size_t n = task.actions.size();
  facts_ = atoms_ + 2 * n;
  auto started = [&](std::size_t a) { return static_cast<std::uint32_t>(atoms_ + a); };
  auto ended = [&](std::size_t a) { return static_cast<std::uint32_t>(atoms_ + n + a); };
  auto add_units = [&](std::uint32_t snap, const Snap& s, std::vector<std::uint32_t> extra_pre,
                       std::vector<std::uint32_t> extra_add) {
    for (const auto& alt : s.relaxed_condition) {
      // One unit per effect group: a conditional group needs its condition's atoms too.
      for (std::size_t g = 0; g < std::max<std::size_t>(s.effects.size(), 1); ++g) {
        Unit u{snap, std::vector<std::uint32_t>(alt.begin(), alt.end()), {}};
        u.pre.insert(u.pre.end(), extra_pre.begin(), extra_pre.end());
        if (g < s.effects.size()) {
          const EffectGroup& eg = s.effects[g];
          // (A condition judged at the start was decided before this end snap: it adds nothing here.)
          if (eg.condition.kind != Formula::Kind::True && !eg.condition_at_start) {
            std::vector<AtomId> cond_atoms;
            // Conditions of conditional effects: their positive atoms (a conjunction at most).
            std::vector<const Formula*> stack = {&eg.condition};
            bool simple = true;
            while (!stack.empty()) {
              const Formula* f = stack.back();
              stack.pop_back();
              if (f->kind == Formula::Kind::Atom)
                cond_atoms.push_back(f->atom);
              else if (f->kind == Formula::Kind::And)
                for (const auto& c : f->children) stack.push_back(&c);
              else if (f->kind == Formula::Kind::Or)
                simple = false;
            }
            if (simple) u.pre.insert(u.pre.end(), cond_atoms.begin(), cond_atoms.end());
          }
          u.add.insert(u.add.end(), eg.add.begin(), eg.add.end());
        }
        if (g == 0) u.add.insert(u.add.end(), extra_add.begin(), extra_add.end());
        std::sort(u.pre.begin(), u.pre.end());
        u.pre.erase(std::unique(u.pre.begin(), u.pre.end()), u.pre.end());
        units_.push_back(std::move(u));
      }
    }
  };
  for (std::size_t a = 0; a < n; ++a) {
    const GroundAction& act = task.actions[a];
    auto snap_start = static_cast<std::uint32_t>(2 * a);
    if (act.durative) {
      add_units(snap_start, act.start, {}, {started(a)});
      add_units(snap_start + 1, act.end, {started(a)}, {ended(a)});
    } else {
      add_units(snap_start, act.start, {}, {});
    }
  }
  // Axioms: a derived atom is reached when its body is (these units cost nothing).
  for (const auto& ax : task.axioms) {
    for (const auto& alt : relaxed_alternatives(ax.body)) {
      Unit u{kAxiomSnap, std::vector<std::uint32_t>(alt.begin(), alt.end()), {ax.head}};
      std::sort(u.pre.begin(), u.pre.end());
      u.pre.erase(std::unique(u.pre.begin(), u.pre.end()), u.pre.end());
      units_.push_back(std::move(u));
    }
  }
  for (std::size_t t = 0; t < task.tils.size(); ++t) {
    if (!task.tils[t].add) continue;
    Unit u;
    u.snap = static_cast<std::uint32_t>(2 * n + t);
    u.add = {task.tils[t].atom};
    units_.push_back(std::move(u));
  }
  units_needing_.assign(facts_, {});
  for (std::uint32_t u = 0; u < units_.size(); ++u)
    for (auto f : units_[u].pre) units_needing_[f].push_back(u);
  // Goal alternatives: DNF over positive atoms.
  for (auto alt : relaxed_alternatives(task.goal)) goal_alternatives_.emplace_back(alt.begin(), alt.end());
  static_duration_.assign(n, 0.0);
  for (std::size_t a = 0; a < n; ++a) {
    double lo = shortest_duration(task.actions[a], nullptr);
    static_duration_[a] = std::isnan(lo) ? lo : std::max(lo, epsilon);
    if (std::isnan(lo)) durations_static_ = false;
  }
  duration_ = static_duration_;
  for (auto& d : duration_)
    if (std::isnan(d)) d = epsilon;
  // Locks: what a durative action holds while it runs, so that two actions holding the same one
  // cannot overlap. Two kinds: a fact its start deletes and its end adds back (a robot's
  // "free"), and a state variable its start deletes or its invariant needs (a robot's position,
  // when the robot is somewhere else after each move). State variables: the atoms of a predicate
  // with two or more arguments that share the first, when every action adding one deletes one
  // and the initial state has at most one.
  std::vector<std::string> predicate(atoms_), first_arg(atoms_);
  for (std::size_t f = 0; f < atoms_; ++f) {
    const std::string& name = task.atom_names[f];  // "(pred a b ...)"
    std::size_t p_end = name.find(' ');
    if (name.size() < 2 || p_end == std::string::npos) continue;
    std::size_t a_end = name.find_first_of(" )", p_end + 1);
    if (a_end == std::string::npos || name[a_end] != ' ') continue;  // fewer than two arguments
    predicate[f] = name.substr(1, p_end - 1);
    first_arg[f] = name.substr(p_end + 1, a_end - p_end - 1);
  }
  std::map<std::string, bool> functional;
  for (std::size_t f = 0; f < atoms_; ++f)
    if (!predicate[f].empty() && !task.derived[f]) functional.emplace(predicate[f], true);
  std::map<std::pair<std::string, std::string>, int> initially;
  for (std::size_t f = 0; f < atoms_; ++f)
    if (task.init[f] && functional.count(predicate[f]) && ++initially[{predicate[f], first_arg[f]}] > 1)
      functional[predicate[f]] = false;
  for (const auto& act : task.actions) {
    std::vector<AtomId> adds, dels;
    for (const Snap* snap : {&act.start, &act.end})
      for (const auto& g : snap->effects) {
        adds.insert(adds.end(), g.add.begin(), g.add.end());
        if (g.condition.kind == Formula::Kind::True) dels.insert(dels.end(), g.del.begin(), g.del.end());
      }
    for (auto f : adds) {
      if (predicate[f].empty()) continue;
      bool deletes_one = false;
      for (auto d : dels) deletes_one = deletes_one || (predicate[d] == predicate[f] && first_arg[d] == first_arg[f]);
      if (!deletes_one) functional[predicate[f]] = false;
    }
  }
  // One lock per state variable, one per other fact.
  std::vector<std::uint32_t> lock_of(atoms_);
  std::vector<bool> in_variable(atoms_, false);
  std::map<std::pair<std::string, std::string>, std::uint32_t> variable;
  locks_count_ = 0;
  for (std::size_t f = 0; f < atoms_; ++f) {
    bool is_variable = !predicate[f].empty() && functional.count(predicate[f]) && functional[predicate[f]];
    if (!is_variable) {
      lock_of[f] = locks_count_++;
      continue;
    }
    auto [it, inserted] = variable.emplace(std::make_pair(predicate[f], first_arg[f]), locks_count_);
    if (inserted) ++locks_count_;
    lock_of[f] = it->second;
    in_variable[f] = true;
  }
  locks_.assign(n, {});
  for (std::size_t a = 0; a < n; ++a) {
    const GroundAction& act = task.actions[a];
    if (!act.durative) continue;
    auto& locks = locks_[a];
    for (const auto& gs : act.start.effects) {
      if (gs.condition.kind != Formula::Kind::True) continue;
      for (auto d : gs.del) {
        bool back = in_variable[d];
        for (const auto& ge : act.end.effects)
          if (ge.condition.kind == Formula::Kind::True && std::find(ge.add.begin(), ge.add.end(), d) != ge.add.end())
            back = true;
        if (back) locks.push_back(lock_of[d]);
      }
    }
    for (auto f : act.invariant_atoms)
      if (f < atoms_ && in_variable[f]) locks.push_back(lock_of[f]);
    std::sort(locks.begin(), locks.end());
    locks.erase(std::unique(locks.begin(), locks.end()), locks.end());
    has_locks_ = has_locks_ || !locks.empty();
  }
  // Facts with a choice of achievers, some of them holding locks.
  units_adding_.assign(facts_, {});
  for (std::uint32_t u = 0; u < units_.size(); ++u)
    for (auto f : units_[u].add) units_adding_[f].push_back(u);
  balanced_.assign(facts_, false);
  for (std::size_t f = 0; f < facts_; ++f) {
    if (units_adding_[f].size() < 2) continue;
    for (auto u : units_adding_[f])
      if (units_[u].snap < 2 * n && !locks_[units_[u].snap / 2].empty()) balanced_[f] = true;
  }
  running_remaining_.assign(n, std::nan(""));
  added_by_actions_.assign(atoms_, false);
  for (const auto& u : units_)
    if (u.snap < 2 * n)
      for (auto f : u.add)
        if (f < atoms_) added_by_actions_[f] = true;
}

void RelaxedPlanHeuristic::RadixQueue::push(std::uint64_t key, std::uint32_t value) {
  // Keys never go below the last one taken (times only grow in the exploration).
  key = std::max(key, last_);
  buckets_[bucket(key)].emplace_back(key, value);
  ++size_;
}

std::uint32_t RelaxedPlanHeuristic::RadixQueue::pop() {
  if (head_ == buckets_[0].size()) {
    buckets_[0].clear();
    head_ = 0;
    std::size_t i = 1;
    while (buckets_[i].empty()) ++i;
    std::uint64_t least = buckets_[i][0].first;
    for (const auto& e : buckets_[i]) least = std::min(least, e.first);
    last_ = least;
    for (const auto& e : buckets_[i]) buckets_[bucket(e.first)].push_back(e);
    buckets_[i].clear();
  }
  // Equal keys come out in the order they went in, as a breadth-first layer would.
  --size_;
  return buckets_[0][head_++].second;
}

void RelaxedPlanHeuristic::RadixQueue::clear() {
  for (auto& b : buckets_) b.clear();
  head_ = 0;
  last_ = 0;
  size_ = 0;
}

std::size_t RelaxedPlanHeuristic::RadixQueue::bucket(std::uint64_t key) const {
  return key == last_ ? 0 : 64 - static_cast<std::size_t>(__builtin_clzll(key ^ last_));
}

std::uint64_t RelaxedPlanHeuristic::tick(double t) const {
  // Times in sixteenths of epsilon: finer than any two happenings the search tells apart.
  return static_cast<std::uint64_t>(std::llround(t * tick_scale_));
}

double RelaxedPlanHeuristic::unit_time(std::uint32_t u, const std::vector<double>& fluents) {
  const Unit& unit = units_[u];
  const std::size_t n = task_.actions.size();
  double latest = 0;
  for (auto f : unit.pre) latest = std::max(latest, time_[f]);
  if (unit.snap == kAxiomSnap) return latest;
  if (unit.snap >= 2 * n) return std::max(epsilon_, task_.tils[unit.snap - 2 * n].time - now_);
  std::uint32_t a = unit.snap / 2;
  if (!task_.actions[a].durative || unit.snap % 2 == 0) return latest + epsilon_;
  // An end: its duration after the start, or what remains of it when the action is running.
  std::uint32_t started = static_cast<std::uint32_t>(atoms_ + a);
  double others = 0;
  for (auto f : unit.pre)
    if (f != started) others = std::max(others, time_[f]);
  double end;
  if (!std::isnan(running_remaining_[a])) {
    end = running_remaining_[a];
  } else {
    double d = static_duration_[a];
    // A duration that depends on the state: its value now (a guess for the relaxation).
    if (std::isnan(d)) d = std::max(shortest_duration(task_.actions[a], &fluents), epsilon_);
    duration_[a] = d;
    end = time_[started] + d;
  }
  return std::max(end, others + epsilon_);
}

void RelaxedPlanHeuristic::reset(std::size_t next_til) {
  const double inf = std::numeric_limits<double>::infinity();
  const std::size_t n = task_.actions.size();
  time_.assign(facts_, inf);
  achiever_.assign(facts_, -1);
  unit_time_.assign(units_.size(), inf);
  missing_.resize(units_.size());
  for (std::uint32_t u = 0; u < units_.size(); ++u) {
    const Unit& unit = units_[u];
    // Timed literals already applied are not available again.
    if (unit.snap != kAxiomSnap && unit.snap >= 2 * n && unit.snap - 2 * n < next_til)
      missing_[u] = 1u << 30;
    else
      missing_[u] = static_cast<std::uint32_t>(unit.pre.size());
  }
}

void RelaxedPlanHeuristic::explore_layers(const std::vector<bool>& atoms, const std::vector<RunningAction>& open,
                                          std::size_t next_til) {
  // FF's planning graph: a unit is in the layer after its last condition; a fact's time is its layer.
  const double inf = std::numeric_limits<double>::infinity();
  reset(next_til);
  auto now_fact = [&](std::uint32_t f) {
    time_[f] = 0;
    for (auto u : units_needing_[f]) --missing_[u];
  };
  for (std::size_t f = 0; f < atoms_; ++f)
    if (atoms[f]) now_fact(static_cast<std::uint32_t>(f));
  for (const auto& r : open) now_fact(static_cast<std::uint32_t>(atoms_ + r.action));
  std::vector<std::uint32_t> ready, next_facts;
  for (std::uint32_t u = 0; u < units_.size(); ++u)
    if (missing_[u] == 0) ready.push_back(u);
  for (int level = 0; !ready.empty(); ++level) {
    next_facts.clear();
    for (auto u : ready) {
      unit_time_[u] = level;
      for (auto f : units_[u].add)
        if (time_[f] == inf) {
          time_[f] = level + 1;
          achiever_[f] = static_cast<int>(u);
          next_facts.push_back(f);
        }
    }
    ready.clear();
    for (auto f : next_facts)
      for (auto u : units_needing_[f])
        if (--missing_[u] == 0) ready.push_back(u);
  }
}

void RelaxedPlanHeuristic::explore(const std::vector<bool>& atoms, const std::vector<double>& fluents,
                                   const std::vector<RunningAction>& open, std::size_t next_til, double now) {
  if (!temporal_) {
    explore_layers(atoms, open, next_til);
    return;
  }
  const double inf = std::numeric_limits<double>::infinity();
  now_ = now;
  reset(next_til);
  for (const auto& r : open) running_remaining_[r.action] = std::max(r.remaining, epsilon_);
  queue_.clear();
  done_.assign(facts_, false);
  auto push = [&](double t, std::uint32_t f) { queue_.push(tick(t), f); };
  auto reach = [&](std::uint32_t u) {
    double t = unit_time(u, fluents);
    // A fact only the state has, which a timed literal deletes, cannot serve after that time.
    for (auto f : units_[u].pre)
      if (deadline_[f] < t - 1e-9) return;
    unit_time_[u] = t;
    for (auto f : units_[u].add)
      if (t < time_[f]) {
        time_[f] = t;
        achiever_[f] = static_cast<int>(u);
        push(t, f);
      }
  };
  // Facts of the state (time 0) first: everything they lead to comes at least epsilon later.
  std::vector<std::uint32_t>& now_facts = scratch_;
  now_facts.clear();
  for (std::size_t f = 0; f < atoms_; ++f)
    if (atoms[f]) now_facts.push_back(static_cast<std::uint32_t>(f));
  for (const auto& r : open) now_facts.push_back(static_cast<std::uint32_t>(atoms_ + r.action));
  // A fact of the state that steps fixed before (release_) wrote late is there only from then on.
  std::size_t kept = 0;
  for (auto f : now_facts) {
    double r = f < release_.size() ? release_[f] - now : 0.0;
    if (r > 0) {
      time_[f] = r;
      achiever_[f] = -1;
      push(r, f);
    } else {
      time_[f] = 0;
      now_facts[kept++] = f;
    }
  }
  now_facts.resize(kept);
  // Deadlines: the first deleting timed literal of a fact of the state that nothing adds again
  // (no action, no later timed literal).
  deadline_.assign(facts_, inf);
  for (std::size_t k = task_.tils.size(); k-- > next_til;) {
    const TimedLiteral& til = task_.tils[k];
    if (til.add)
      deadline_[til.atom] = -inf;  // added again later: no deadline (marked for now)
    else if (atoms[til.atom] && !added_by_actions_[til.atom] && deadline_[til.atom] != -inf)
      deadline_[til.atom] = til.time - now;
  }
  for (std::size_t k = next_til; k < task_.tils.size(); ++k)
    if (deadline_[task_.tils[k].atom] == -inf) deadline_[task_.tils[k].atom] = inf;
  for (std::uint32_t u = 0; u < units_.size(); ++u)
    if (missing_[u] == 0) reach(u);
  for (auto f : now_facts)
    for (auto u : units_needing_[f])
      if (--missing_[u] == 0) reach(u);
  while (!queue_.empty()) {
    std::uint32_t f = queue_.pop();
    if (done_[f]) continue;  // reached again, earlier: already processed
    done_[f] = true;
    for (auto u : units_needing_[f])
      if (--missing_[u] == 0) reach(u);
  }
  for (const auto& r : open) running_remaining_[r.action] = std::nan("");
}

int RelaxedPlanHeuristic::choose_achiever(std::uint32_t f) const {
  int best = achiever_[f];
  if (!temporal_ || !balanced_[f]) return best;
  auto delay = [&](std::uint32_t u) {
    std::uint32_t snap = units_[u].snap;
    double d = 0;
    if (snap < 2 * task_.actions.size())
      for (auto lock : locks_[snap / 2]) d = std::max(d, load_[lock]);
    return unit_time_[u] + d;
  };
  double best_time = delay(static_cast<std::uint32_t>(best));
  for (auto u : units_adding_[f]) {
    if (unit_time_[u] == std::numeric_limits<double>::infinity()) continue;
    double t = delay(u);
    if (t < best_time) {
      best_time = t;
      best = static_cast<int>(u);
    }
  }
  return best;
}

int RelaxedPlanHeuristic::evaluate(const std::vector<bool>& atoms, const std::vector<double>& fluents,
                                   const std::vector<RunningAction>& open, std::size_t next_til, double now,
                                   std::vector<std::uint32_t>* helpful) {
  const double inf = std::numeric_limits<double>::infinity();
  explore(atoms, fluents, open, next_til, now);
  // The goal alternative reached earliest, plus the end of every running action.
  int best = -1;
  double best_time = inf;
  for (std::size_t g = 0; g < goal_alternatives_.size(); ++g) {
    double t = 0;
    for (auto f : goal_alternatives_[g]) t = std::max(t, time_[f]);
    if (t < best_time) {
      best_time = t;
      best = static_cast<int>(g);
    }
  }
  if (best < 0) return kDeadEnd;
  std::vector<std::uint32_t> goals = goal_alternatives_[best];
  for (const auto& r : open) {
    std::uint32_t f = static_cast<std::uint32_t>(atoms_ + task_.actions.size() + r.action);
    if (time_[f] == inf) return kDeadEnd;
    best_time = std::max(best_time, time_[f]);
    goals.push_back(f);
  }
  estimate_ = best_time;
  goal_time_ = best_time;
  // Extract a relaxed plan backwards, latest facts first. A fact takes its earliest achiever, except
  // that the work already given to an action's locks (facts its start deletes and its end adds
  // back, like an agent being free) delays it: with several agents, the plan spreads the work over
  // them instead of giving everything to whichever is a moment earlier.
  marked_.assign(facts_, false);
  used_.assign(units_.size(), false);
  // Loads matter to the temporal mode only (achiever choice and remaining time).
  load_.assign(temporal_ ? locks_count_ : 0, 0.0);
  loaded_.assign(task_.actions.size(), !temporal_);
  if (temporal_)
    for (const auto& r : open) {
      loaded_[r.action] = true;  // a running action holds its locks for what remains of it
      for (auto lock : locks_[r.action]) load_[lock] += std::max(r.remaining, epsilon_);
    }
  // Facts to achieve, latest first: a heap on times; in layers, one bucket per layer (a unit's
  // conditions are in earlier layers than what it adds).
  heap_.clear();
  for (auto& bucket : layer_buckets_) bucket.clear();
  auto mark = [&](std::uint32_t f) {
    if (marked_[f] || achiever_[f] < 0) return;
    marked_[f] = true;
    if (temporal_) {
      heap_.emplace_back(time_[f], f);
      std::push_heap(heap_.begin(), heap_.end());
      return;
    }
    auto layer = static_cast<std::size_t>(time_[f]);
    if (layer >= layer_buckets_.size()) layer_buckets_.resize(layer + 1);
    layer_buckets_[layer].push_back(f);
  };
  for (auto f : goals) mark(f);
  std::size_t layer = layer_buckets_.size();
  auto next_fact = [&](std::uint32_t& f) {
    if (temporal_) {
      if (heap_.empty()) return false;
      std::pop_heap(heap_.begin(), heap_.end());
      f = heap_.back().second;
      heap_.pop_back();
      return true;
    }
    while (layer > 0 && layer_buckets_[layer - 1].empty()) --layer;
    if (layer == 0) return false;
    f = layer_buckets_[layer - 1].back();
    layer_buckets_[layer - 1].pop_back();
    return true;
  };
  int count = 0;
  std::uint32_t f = 0;
  while (next_fact(f)) {
    int u = choose_achiever(f);
    if (used_[u]) continue;
    used_[u] = true;
    const Unit& unit = units_[u];
    if (unit.snap != kAxiomSnap) ++count;
    if (unit.snap < 2 * task_.actions.size() && !loaded_[unit.snap / 2]) {
      loaded_[unit.snap / 2] = true;
      for (auto lock : locks_[unit.snap / 2]) load_[lock] += duration_[unit.snap / 2];
    }
    bool applicable_now = true;
    for (auto p : unit.pre) {
      if (achiever_[p] >= 0) applicable_now = false;
      mark(p);
    }
    if (helpful && applicable_now && unit.snap != kAxiomSnap) helpful->push_back(unit.snap);
  }
  for (double l : load_) estimate_ = std::max(estimate_, l);
  return count;
}

}  // namespace restock::planner
