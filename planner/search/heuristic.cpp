#include "planner/search/heuristic.h"

#include "planner/formula.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <initializer_list>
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

bool uses_duration_or(const NumTerm& t, const std::vector<bool>& changing) {
  if (t.kind == NumTerm::Kind::Duration) return true;
  if (t.kind == NumTerm::Kind::Fluent && t.fluent < changing.size() && changing[t.fluent]) return true;
  for (const auto& o : t.operands)
    if (uses_duration_or(o, changing)) return true;
  return false;
}

// The value of a term that is the same in every state (no fluent an effect changes, no ?duration).
bool fixed_value(const NumTerm& t, const std::vector<bool>& changing, const std::vector<double>& init, double& v) {
  if (uses_duration_or(t, changing)) return false;
  std::vector<bool> no_atoms;
  v = planner::evaluate(t, StateView{no_atoms, init});
  return !std::isnan(v);
}

// Adds scale * t to a linear form over the fluents that change; false when t is not linear in them.
bool add_linear(const NumTerm& t, double scale, const std::vector<bool>& changing, const std::vector<double>& init,
                std::map<FluentId, double>& terms, double& constant) {
  double c = 0;
  switch (t.kind) {
    case NumTerm::Kind::Const: constant += scale * t.value; return true;
    case NumTerm::Kind::Fluent:
      if (t.fluent < changing.size() && changing[t.fluent]) {
        terms[t.fluent] += scale;
        return true;
      }
      if (!fixed_value(t, changing, init, c)) return false;  // undefined: the comparison never holds
      constant += scale * c;
      return true;
    case NumTerm::Kind::Duration: return false;
    case NumTerm::Kind::Neg: return add_linear(t.operands[0], -scale, changing, init, terms, constant);
    case NumTerm::Kind::Add:
    case NumTerm::Kind::Sub:
      return add_linear(t.operands[0], scale, changing, init, terms, constant) &&
             add_linear(t.operands[1], t.kind == NumTerm::Kind::Sub ? -scale : scale, changing, init, terms, constant);
    case NumTerm::Kind::Mul:
      if (fixed_value(t.operands[0], changing, init, c))
        return add_linear(t.operands[1], scale * c, changing, init, terms, constant);
      if (fixed_value(t.operands[1], changing, init, c))
        return add_linear(t.operands[0], scale * c, changing, init, terms, constant);
      return false;
    case NumTerm::Kind::Div:
      if (fixed_value(t.operands[1], changing, init, c) && c != 0)
        return add_linear(t.operands[0], scale / c, changing, init, terms, constant);
      return false;
  }
  return false;
}

double times(double a, double b) { return a == 0 || b == 0 ? 0.0 : a * b; }  // 0 * inf = 0 for bounds

// The range of a term's value over all states: fluents that change are unbounded, ?duration is
// at least 0. NaN bounds: undefined.
std::pair<double, double> range_of(const NumTerm& t, const std::vector<bool>& changing,
                                   const std::vector<double>& init) {
  const double inf = std::numeric_limits<double>::infinity();
  double c = 0;
  switch (t.kind) {
    case NumTerm::Kind::Const: return {t.value, t.value};
    case NumTerm::Kind::Fluent:
      if (t.fluent < changing.size() && changing[t.fluent]) return {-inf, inf};
      if (!fixed_value(t, changing, init, c)) return {std::nan(""), std::nan("")};
      return {c, c};
    case NumTerm::Kind::Duration: return {0.0, inf};
    case NumTerm::Kind::Neg: {
      auto [lo, hi] = range_of(t.operands[0], changing, init);
      return {-hi, -lo};
    }
    case NumTerm::Kind::Add:
    case NumTerm::Kind::Sub:
    case NumTerm::Kind::Mul:
    case NumTerm::Kind::Div: {
      auto [a, b] = range_of(t.operands[0], changing, init);
      auto [x, y] = range_of(t.operands[1], changing, init);
      if (std::isnan(a) || std::isnan(x)) return {std::nan(""), std::nan("")};
      if (t.kind == NumTerm::Kind::Add) return {a + x, b + y};
      if (t.kind == NumTerm::Kind::Sub) return {a - y, b - x};
      if (t.kind == NumTerm::Kind::Div) {
        if (x <= 0 && y >= 0) return {-inf, inf};
        x = 1 / x;
        y = 1 / y;
        std::swap(x, y);
      }
      double p[] = {times(a, x), times(a, y), times(b, x), times(b, y)};
      return {*std::min_element(p, p + 4), *std::max_element(p, p + 4)};
    }
  }
  return {std::nan(""), std::nan("")};
}

}  // namespace

template <class Lists>
void RelaxedPlanHeuristic::Rows::assign(const Lists& lists) {
  start.assign(1, 0);
  data.clear();
  for (const auto& l : lists) {
    data.insert(data.end(), l.begin(), l.end());
    start.push_back(static_cast<std::uint32_t>(data.size()));
  }
}

RelaxedPlanHeuristic::RelaxedPlanHeuristic(const GroundTask& task, double epsilon)
    : task_(task), epsilon_(epsilon), tick_scale_(16.0 / epsilon) {
  atoms_ = task.atom_names.size();
  const std::size_t n = task.actions.size();
  numeric_base_ = atoms_ + 2 * n;
  auto started = [&](std::size_t a) { return static_cast<std::uint32_t>(atoms_ + a); };
  auto ended = [&](std::size_t a) { return static_cast<std::uint32_t>(atoms_ + n + a); };
  // Numeric conditions over the fluents that effects change (the others are the same in every
  // state), one fact per distinct linear comparison.
  std::vector<bool> changing(task.fluent_names.size(), false);
  for (const auto& act : task.actions)
    for (const Snap* snap : {&act.start, &act.end})
      for (const auto& g : snap->effects)
        for (const auto& e : g.numeric) changing[e.fluent] = true;
  std::map<std::vector<double>, std::uint32_t> numeric_ids;
  auto numeric_facts = [&](std::initializer_list<const Formula*> conditions) {
    std::vector<std::uint32_t> ids;
    std::vector<const Formula*> parts;
    for (const Formula* f : conditions) conjuncts(*f, parts);
    for (const Formula* cmp : parts) {
      if (cmp->kind != Formula::Kind::Compare) continue;
      std::map<FluentId, double> terms;
      double constant = 0;
      if (!add_linear(cmp->lhs, 1, changing, task.init_fluents, terms, constant) ||
          !add_linear(cmp->rhs, -1, changing, task.init_fluents, terms, constant))
        continue;
      Linear l;
      double sign = cmp->op == pddl::CompareOp::Le || cmp->op == pddl::CompareOp::Lt ? -1 : 1;
      l.op = cmp->op == pddl::CompareOp::Le   ? pddl::CompareOp::Ge
             : cmp->op == pddl::CompareOp::Lt ? pddl::CompareOp::Gt
                                              : cmp->op;
      l.constant = sign * constant;
      for (auto [f, w] : terms)
        if (w != 0) l.terms.emplace_back(f, sign * w);
      // Without fluents that change it is the same in every state: true ones are left out, a
      // false one stays a fact nothing reaches.
      if (l.terms.empty() && compare(l.op, l.constant, 0)) continue;
      std::vector<double> key = {static_cast<double>(l.op), l.constant};
      for (auto [f, w] : l.terms) key.insert(key.end(), {static_cast<double>(f), w});
      auto [it, inserted] = numeric_ids.emplace(std::move(key), static_cast<std::uint32_t>(numeric_.size()));
      if (inserted) numeric_.push_back(std::move(l));
      ids.push_back(static_cast<std::uint32_t>(numeric_base_ + it->second));
    }
    return ids;
  };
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
          if (!eg.numeric.empty()) u.numeric = &eg.numeric;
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
      add_units(snap_start, act.start, numeric_facts({&act.start.condition, &act.invariant}), {started(a)});
      auto end_pre = numeric_facts({&act.end.condition});
      end_pre.push_back(started(a));
      add_units(snap_start + 1, act.end, end_pre, {ended(a)});
    } else {
      add_units(snap_start, act.start, numeric_facts({&act.start.condition}), {});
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
  // Goal alternatives: DNF over positive atoms, each with the goal's numeric conditions.
  auto goal_numeric = numeric_facts({&task.goal});
  for (auto alt : relaxed_alternatives(task.goal)) {
    goal_alternatives_.emplace_back(alt.begin(), alt.end());
    goal_alternatives_.back().insert(goal_alternatives_.back().end(), goal_numeric.begin(), goal_numeric.end());
  }
  facts_ = numeric_base_ + numeric_.size();
  std::vector<std::vector<std::uint32_t>> units_needing(facts_);
  for (std::uint32_t u = 0; u < units_.size(); ++u)
    for (auto f : units_[u].pre) units_needing[f].push_back(u);
  needing_.assign(units_needing);
  std::vector<std::vector<std::uint32_t>> pres, adds;
  for (const auto& u : units_) {
    pres.push_back(u.pre);
    adds.push_back(u.add);
  }
  pres_.assign(pres);
  adds_.assign(adds);
  for (std::uint32_t u = 0; u < units_.size(); ++u) {
    unit_snap_.push_back(units_[u].snap);
    if (units_[u].snap != kAxiomSnap && units_[u].snap >= 2 * n) til_units_.push_back(u);
  }
  // Per unit with numeric effects: the range of each effect's value; per condition: the units
  // that change one of its fluents.
  conditions_reading_.assign(task.fluent_names.size(), {});
  for (std::uint32_t c = 0; c < numeric_.size(); ++c)
    for (auto [f, w] : numeric_[c].terms) conditions_reading_[f].push_back(c);
  amounts_.assign(units_.size(), {});
  numeric_units_.assign(numeric_.size(), {});
  for (std::uint32_t u = 0; u < units_.size(); ++u) {
    if (!units_[u].numeric) continue;
    std::vector<std::uint32_t> touched;
    for (const auto& e : *units_[u].numeric) {
      amounts_[u].push_back(range_of(e.value, changing, task.init_fluents));
      touched.insert(touched.end(), conditions_reading_[e.fluent].begin(), conditions_reading_[e.fluent].end());
    }
    std::sort(touched.begin(), touched.end());
    touched.erase(std::unique(touched.begin(), touched.end()), touched.end());
    for (auto c : touched) numeric_units_[c].push_back(u);
  }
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
  const std::uint32_t snap = unit_snap_[u];
  const std::size_t n = task_.actions.size();
  double latest = 0;
  for (auto f : pres_.row(u)) latest = std::max(latest, time_[f]);
  if (snap == kAxiomSnap) return latest;
  if (snap >= 2 * n) return std::max(epsilon_, task_.tils[snap - 2 * n].time - now_);
  std::uint32_t a = snap / 2;
  if (!task_.actions[a].durative || snap % 2 == 0) return latest + epsilon_;
  // An end: its duration after the start, or what remains of it when the action is running.
  std::uint32_t started = static_cast<std::uint32_t>(atoms_ + a);
  double others = 0;
  for (auto f : pres_.row(u))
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
  for (std::uint32_t u = 0; u < units_.size(); ++u) missing_[u] = pres_.start[u + 1] - pres_.start[u];
  // Timed literals already applied are not available again.
  for (auto u : til_units_)
    if (units_[u].snap - 2 * n < next_til) missing_[u] = 1u << 30;
}

void RelaxedPlanHeuristic::reset_numeric(const std::vector<double>& fluents, std::vector<std::uint32_t>& now_facts) {
  if (numeric_.empty()) return;
  const double inf = std::numeric_limits<double>::infinity();
  box_.resize(fluents.size());
  for (std::size_t f = 0; f < fluents.size(); ++f)
    box_[f] = std::isnan(fluents[f]) ? Interval{inf, -inf} : Interval{fluents[f], fluents[f]};
  for (std::uint32_t c = 0; c < numeric_.size(); ++c)
    if (relaxed_holds(numeric_[c])) {
      auto f = static_cast<std::uint32_t>(numeric_base_ + c);
      time_[f] = 0;
      now_facts.push_back(f);
    }
}

bool RelaxedPlanHeuristic::relaxed_holds(const Linear& c) const {
  // The largest and least value of the form over the intervals (+inf and -inf never meet: upper
  // ends are never -inf and lower ends never +inf on a defined fluent).
  double most = c.constant, least = c.constant;
  for (auto [f, w] : c.terms) {
    const Interval& b = box_[f];
    if (b.lo > b.hi) return false;  // undefined
    most += w > 0 ? w * b.hi : w * b.lo;
    least += w > 0 ? w * b.lo : w * b.hi;
  }
  constexpr double tol = 1e-9;
  switch (c.op) {
    case pddl::CompareOp::Gt: return most > tol;
    case pddl::CompareOp::Eq: return least <= tol && most >= -tol;
    default: return most >= -tol;
  }
}

void RelaxedPlanHeuristic::apply_numeric(std::uint32_t u, std::vector<std::uint32_t>& reached) {
  const double inf = std::numeric_limits<double>::infinity();
  const auto& effects = *units_[u].numeric;
  for (std::size_t i = 0; i < effects.size(); ++i) {
    const NumericEffect& e = effects[i];
    auto [lo, hi] = amounts_[u][i];
    if (std::isnan(lo) || e.fluent >= box_.size()) continue;
    Interval& b = box_[e.fluent];
    Interval before = b;
    bool defined = b.lo <= b.hi;
    // Applied any number of times: a change that can be positive has no upper end, and so on.
    switch (e.kind) {
      case NumericEffect::Kind::Assign:
        b.lo = std::min(b.lo, lo);
        b.hi = std::max(b.hi, hi);
        break;
      case NumericEffect::Kind::Increase:
      case NumericEffect::Kind::Decrease: {
        if (!defined) break;
        bool up = e.kind == NumericEffect::Kind::Increase ? hi > 0 : lo < 0;
        bool down = e.kind == NumericEffect::Kind::Increase ? lo < 0 : hi > 0;
        if (up) b.hi = inf;
        if (down) b.lo = -inf;
        break;
      }
      case NumericEffect::Kind::ScaleUp:
      case NumericEffect::Kind::ScaleDown:
        if (defined) b = Interval{-inf, inf};
        break;
    }
    if (b.lo == before.lo && b.hi == before.hi) continue;
    for (auto c : conditions_reading_[e.fluent]) {
      auto f = static_cast<std::uint32_t>(numeric_base_ + c);
      if (time_[f] == inf && relaxed_holds(numeric_[c])) reached.push_back(f);
    }
  }
}

namespace {

// What one application of effect `e` adds to the form of `l` (0 when the form does not read its
// fluent; NaN when the change is undefined, as from an undefined fluent).
double form_change(const std::vector<std::pair<FluentId, double>>& terms, const NumericEffect& e,
                   const StateView& view) {
  for (auto [f, w] : terms)
    if (f == e.fluent) {
      double old = view.fluents[f];
      return w * (numeric_effect(e.kind, old, planner::evaluate(e.value, view)) - old);
    }
  return 0;
}

}  // namespace

std::pair<int, std::uint32_t> RelaxedPlanHeuristic::numeric_achiever(std::uint32_t c, const std::vector<bool>& atoms,
                                                                     const std::vector<double>& fluents) const {
  const Linear& l = numeric_[c];
  const auto fact = static_cast<std::uint32_t>(numeric_base_ + c);
  double value = l.constant;
  for (auto [f, w] : l.terms) value += w * fluents[f];
  // The form must go up (>=, >, or = from below) or down (= from above), by `need`.
  double direction = l.op == pddl::CompareOp::Eq && value > 0 ? -1 : 1;
  // Applications of its users beyond the first that use up what it needs again (an association
  // made twice consumes its inputs twice) raise the need.
  double need = -direction * value + (direction > 0 ? extra_need_[c] : 0.0);
  const double inf = std::numeric_limits<double>::infinity();
  double best_gain = 0;
  auto best = static_cast<std::uint32_t>(achiever_[fact]);
  for (auto u : numeric_units_[c]) {
    if (!(unit_time_[u] <= time_[fact])) continue;  // not reached by then
    const Unit& unit = units_[u];
    StateView view{atoms, fluents, unit.snap < 2 * task_.actions.size() ? duration_[unit.snap / 2] : 0.0};
    double change = 0;
    for (const auto& e : *unit.numeric) {
      double d = form_change(l.terms, e, view);
      change += std::isnan(d) ? direction * inf : d;  // undefined before: one application
    }
    double gain = direction * change;
    if (gain > best_gain) {
      best_gain = gain;
      best = u;
    }
  }
  if (best_gain <= 0 || std::isnan(need) || best_gain == inf) return {1, best};
  double times = std::ceil(need / best_gain - 1e-9);
  if (l.op == pddl::CompareOp::Gt && need - times * best_gain >= -1e-9) times += 1;
  return {static_cast<int>(std::clamp(times, 1.0, 1000.0)), best};
}

double RelaxedPlanHeuristic::used_up(std::uint32_t a, std::uint32_t c, const std::vector<bool>& atoms,
                                     const std::vector<double>& fluents) const {
  // The net change one application of the action (start and end) makes to the condition's form,
  // when it lowers it.
  const Linear& l = numeric_[c];
  StateView view{atoms, fluents, duration_[a]};
  double change = 0;
  for (const Snap* snap : {&task_.actions[a].start, &task_.actions[a].end})
    for (const auto& g : snap->effects) {
      if (g.condition.kind != Formula::Kind::True) continue;
      for (const auto& e : g.numeric) {
        double d = form_change(l.terms, e, view);
        if (!std::isnan(d)) change += d;
      }
    }
  return change < 0 ? -change : 0.0;
}

void RelaxedPlanHeuristic::explore_layers(const std::vector<bool>& atoms, const std::vector<double>& fluents,
                                          const std::vector<RunningAction>& open, std::size_t next_til) {
  // FF's planning graph: a unit is in the layer after its last condition; a fact's time is its layer.
  const double inf = std::numeric_limits<double>::infinity();
  reset(next_til);
  auto now_fact = [&](std::uint32_t f) {
    time_[f] = 0;
    for (auto u : needing_.row(f)) --missing_[u];
  };
  for (std::size_t f = 0; f < atoms_; ++f)
    if (atoms[f]) now_fact(static_cast<std::uint32_t>(f));
  for (const auto& r : open) now_fact(static_cast<std::uint32_t>(atoms_ + r.action));
  std::vector<std::uint32_t> ready, next_facts, reached;
  reset_numeric(fluents, reached);
  for (auto f : reached) now_fact(f);
  for (std::uint32_t u = 0; u < units_.size(); ++u)
    if (missing_[u] == 0) ready.push_back(u);
  for (int level = 0; !ready.empty(); ++level) {
    next_facts.clear();
    for (auto u : ready) {
      unit_time_[u] = level;
      for (auto f : adds_.row(u))
        if (time_[f] == inf) {
          time_[f] = level + 1;
          achiever_[f] = static_cast<int>(u);
          next_facts.push_back(f);
        }
      if (numeric_.empty() || !units_[u].numeric) continue;
      reached.clear();
      apply_numeric(u, reached);
      for (auto f : reached)
        if (time_[f] == inf) {
          time_[f] = level + 1;
          achiever_[f] = static_cast<int>(u);
          next_facts.push_back(f);
        }
    }
    ready.clear();
    for (auto f : next_facts)
      for (auto u : needing_.row(f))
        if (--missing_[u] == 0) ready.push_back(u);
  }
}

void RelaxedPlanHeuristic::explore(const std::vector<bool>& atoms, const std::vector<double>& fluents,
                                   const std::vector<RunningAction>& open, std::size_t next_til, double now) {
  if (!temporal_) {
    explore_layers(atoms, fluents, open, next_til);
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
    for (auto f : pres_.row(u))
      if (deadline_[f] < t - 1e-9) return;
    unit_time_[u] = t;
    for (auto f : adds_.row(u))
      if (t < time_[f]) {
        time_[f] = t;
        achiever_[f] = static_cast<int>(u);
        push(t, f);
      }
    // Its numeric effects widen the intervals at time t, in the order of time (as an event).
    if (!numeric_.empty() && units_[u].numeric) push(t, static_cast<std::uint32_t>(facts_ + u));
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
  reset_numeric(fluents, now_facts);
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
    for (auto u : needing_.row(f))
      if (--missing_[u] == 0) reach(u);
  std::vector<std::uint32_t> reached;
  while (!queue_.empty()) {
    std::uint32_t f = queue_.pop();
    if (f >= facts_) {  // a unit's numeric effects
      auto u = static_cast<std::uint32_t>(f - facts_);
      reached.clear();
      apply_numeric(u, reached);
      for (auto c : reached)
        if (time_[c] == inf) {
          time_[c] = unit_time_[u];
          achiever_[c] = static_cast<int>(u);
          push(unit_time_[u], c);
        }
      continue;
    }
    if (done_[f]) continue;  // reached again, earlier: already processed
    done_[f] = true;
    for (auto u : needing_.row(f))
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
  extra_need_.assign(numeric_.size(), 0.0);
  repeats_.assign(task_.actions.size(), 1);
  auto use = [&](std::uint32_t u, int times) {
    const Unit& unit = units_[u];
    if (unit.snap != kAxiomSnap) count += times;
    // An end repeated is its action repeated: its start too (once is counted through started(a)).
    bool action = unit.snap < 2 * task_.actions.size();
    bool end = action && unit.snap % 2 == 1;
    if (end) count += times - 1;
    if (action) {
      std::uint32_t a = unit.snap / 2;
      if (end) repeats_[a] = std::max(repeats_[a], times);
      int k = std::max(times, repeats_[a]);
      for (auto p : unit.pre)
        if (p >= numeric_base_ && k > 1)
          extra_need_[p - numeric_base_] +=
              (k - 1) * used_up(a, static_cast<std::uint32_t>(p - numeric_base_), atoms, fluents);
    }
    if (used_[u]) return;
    used_[u] = true;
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
  };
  std::uint32_t f = 0;
  while (next_fact(f)) {
    if (f >= numeric_base_) {
      auto [times, u] = numeric_achiever(static_cast<std::uint32_t>(f - numeric_base_), atoms, fluents);
      use(u, times);
      continue;
    }
    auto u = static_cast<std::uint32_t>(choose_achiever(f));
    if (!used_[u]) use(u, 1);
  }
  for (double l : load_) estimate_ = std::max(estimate_, l);
  return count;
}

}  // namespace restock::planner
