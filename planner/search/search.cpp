#include "planner/search/search.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <ctime>
#include <deque>
#include <memory>
#include <queue>
#include <unordered_map>
#include <unordered_set>

#include "planner/formula.h"
#include "planner/search/heuristic.h"
#include "planner/search/symmetry.h"

namespace restock::planner {

namespace {

std::atomic<bool> g_stop_requested{false};

// A search's big stores: freed when the search returns, unless the process ends right after it
// (SearchOptions::free_memory) or is being stopped (request_stop(): a CPU limit leaves it two
// seconds): freeing millions of nodes takes long.
std::vector<const void*>& left_to_exit() {
  static auto* stores = new std::vector<const void*>();
  return *stores;
}

template <class T>
class Store {
 public:
  explicit Store(bool free) : p_(new T()), free_(free) {}
  ~Store() {
    if (free_ && !g_stop_requested.load())
      delete p_;
    else
      left_to_exit().push_back(p_);  // still reachable: not a leak to the leak checker
  }
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;
  T& operator*() { return *p_; }
  T* operator->() { return p_; }

 private:
  T* p_;
  bool free_;
};

// Time limits are on the process's CPU time, as planning competitions and benchmark scripts
// count it (two planners sharing a core each get their own time).
double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

/// One step of a partial plan: a snap with the ordering constraints it was given.
struct StepRecord {
  enum class Kind : std::uint8_t { Start, End, Instant, Til };
  Kind kind;
  std::uint32_t action;                                 // action, or timed literal for Til
  std::uint32_t index;                                  // position in the plan
  double time = 0;                                      // when it happens (set once, by schedule)
  std::int32_t start_index;                             // End: the index of its start
  double duration = 0;                                  // Start and End: the action's (shortest) duration
  double max_duration = 0;                              // End: the longest it may stretch to
  const Snap* snap = nullptr;                           // nullptr for Til
  std::vector<std::pair<std::uint32_t, double>> preds;  // (earlier step, minimum gap)
  std::shared_ptr<const StepRecord> prev;
};

struct Running {
  std::uint32_t action;
  std::uint32_t start_index;
  double start_time;
  double duration;          // the shortest it may take
  double max_duration;      // the longest (the same when the duration is fixed at start)
  std::vector<bool> fired;  // end effect groups whose condition was judged at the start
  bool operator<(const Running& o) const { return action < o.action; }
};

struct Node {
  std::vector<bool> atoms;
  std::vector<double> fluents;
  std::vector<Running> open;
  std::uint32_t next_til = 0;
  std::shared_ptr<const StepRecord> last;  // the partial plan, latest step first (shared with ancestors)
  std::uint32_t steps = 0;
  ObjectSymmetry::Touched touched;  // interchangeable objects its partial plan mentions
  double makespan = 0;
  double now = 0;       // the time of its latest step
  double estimate = 0;  // when the plan through it might end: now + the heuristic's remaining time
  int h = 0;
  std::uint64_t hash = 0;
};

bool intersects(const std::vector<std::uint32_t>& a, const std::vector<std::uint32_t>& b) {
  auto i = a.begin(), j = b.begin();
  while (i != a.end() && j != b.end()) {
    if (*i == *j) return true;
    if (*i < *j)
      ++i;
    else
      ++j;
  }
  return false;
}

std::uint64_t mix(std::uint64_t h, std::uint64_t v) {
  h ^= v + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
  return h;
}

class Searcher {
 public:
  Searcher(const GroundTask& task, const SearchOptions& options)
      : task_(task),
        options_(options),
        start_time_(cpu_seconds()),
        heuristic_(task, options.epsilon),
        symmetry_(options.symmetry ? ObjectSymmetry(task) : ObjectSymmetry()) {
    for (const auto& til : task.tils) {
      Snap s;
      s.writes = {til.atom};
      til_snaps_.push_back(std::move(s));
    }
    double total = 0;
    std::size_t n = 0;
    for (const auto& a : task.actions)
      for (const auto& [op, term] : a.duration)
        if (term.kind == NumTerm::Kind::Const && term.value > 0) {
          total += term.value;
          ++n;
        }
    mean_snap_duration_ = n ? total / static_cast<double>(n) / 2.0 : 1.0;
    for (const auto& g : symmetry_.groups()) {
      ++stats_.symmetric_groups;
      stats_.symmetric_objects += g.size();
    }
  }

  SearchResult run();

 private:
  struct SnapRef {
    StepRecord::Kind kind;
    std::uint32_t id;
  };

  double elapsed() const { return cpu_seconds() - start_time_; }
  // The next point of the epsilon grid at or after t.
  double on_grid(double t) const {
    double k = std::ceil(t / options_.epsilon - 1e-6);
    return k <= 0 ? 0.0 : k * options_.epsilon;
  }
  bool out_of_time() {
    if (g_stop_requested.load(std::memory_order_relaxed)) timed_out_ = true;
    // The clock is cheap next to an expansion or an evaluation: read it every time.
    {
      double t = elapsed();
      timed_out_ = timed_out_ || t > options_.time_limit_s;
      patience_over_ = patience_over_ || t > patience_deadline_;
    }
    return timed_out_ || patience_over_;
  }

  Node initial();
  std::optional<Node> apply(const Node& n, SnapRef ref);
  bool schedule(Node& node, std::shared_ptr<StepRecord> rec, double fixed_time, double start_time);
  std::vector<SnapRef> applicable(const Node& n);
  bool is_goal(const Node& n) const;
  int evaluate(Node& n, std::vector<std::uint32_t>* helpful);
  void hash(Node& n) const;
  Plan extract(const Node& n) const;
  void progress(const char* phase, int h);

  bool better_step(const Node& a, const Node& b) const;
  std::optional<Node> hill_climb();
  std::optional<Node> best_first(double weight, double bound, bool greedy);

  const GroundTask& task_;
  SearchOptions options_;
  double start_time_;  // before the heuristic's and the symmetries' set-up, which count as search time
  RelaxedPlanHeuristic heuristic_;
  ObjectSymmetry symmetry_;
  std::vector<Snap> til_snaps_;  // the footprint of each timed literal
  double mean_snap_duration_ = 1;
  SearchStats stats_;
  std::size_t clock_checks_ = 0;
  bool timed_out_ = false;
  bool patience_over_ = false;  // an improvement round ran out of its own time
  double patience_deadline_ = std::numeric_limits<double>::infinity();
  double last_progress_ = 0;
};

void Searcher::hash(Node& n) const {
  std::uint64_t h = 1469598103934665603ULL;
  std::uint64_t word = 0;
  for (std::size_t i = 0; i < n.atoms.size(); ++i) {
    if (n.atoms[i]) word |= 1ULL << (i & 63);
    if ((i & 63) == 63) {
      h = mix(h, word);
      word = 0;
    }
  }
  h = mix(h, word);
  for (double f : n.fluents) {
    std::uint64_t bits;
    std::memcpy(&bits, &f, sizeof bits);
    h = mix(h, bits);
  }
  for (const auto& r : n.open) h = mix(h, r.action + 1);
  h = mix(h, n.next_til);
  n.hash = h;
}

bool same_state(const Node& a, const Node& b) {
  if (a.hash != b.hash || a.next_til != b.next_til || a.open.size() != b.open.size()) return false;
  for (std::size_t i = 0; i < a.open.size(); ++i)
    if (a.open[i].action != b.open[i].action) return false;
  return a.atoms == b.atoms && a.fluents == b.fluents;
}

Node Searcher::initial() {
  Node n;
  n.atoms = task_.init;
  n.fluents = task_.init_fluents;
  n.touched = symmetry_.untouched();
  apply_axioms(task_, n.atoms, n.fluents);
  hash(n);
  return n;
}

bool Searcher::is_goal(const Node& n) const {
  if (!n.open.empty()) return false;
  if (n.next_til < task_.tils.size() && task_.tils[n.next_til].time <= n.makespan + options_.epsilon) return false;
  return holds(task_.goal, StateView{n.atoms, n.fluents});
}

std::vector<Searcher::SnapRef> Searcher::applicable(const Node& n) {
  std::vector<SnapRef> out;
  StateView view{n.atoms, n.fluents};
  for (std::uint32_t a = 0; a < task_.actions.size(); ++a) {
    const GroundAction& act = task_.actions[a];
    if (!act.durative) {
      if (symmetry_.redundant(a, n.touched))
        ++stats_.symmetric_pruned;
      else if (holds(act.start.condition, view))
        out.push_back({StepRecord::Kind::Instant, a});
      continue;
    }
    auto it = std::lower_bound(n.open.begin(), n.open.end(), Running{a, 0, 0, 0, 0, {}});
    if (it != n.open.end() && it->action == a) {
      StateView with_duration{n.atoms, n.fluents, it->duration};
      if (holds(act.end.condition, with_duration)) out.push_back({StepRecord::Kind::End, a});
    } else if (symmetry_.redundant(a, n.touched)) {
      // Of starts that differ only in which untouched interchangeable object they use, one.
      ++stats_.symmetric_pruned;
    } else if (holds(act.start.condition, view)) {
      out.push_back({StepRecord::Kind::Start, a});
    }
  }
  if (n.next_til < task_.tils.size()) out.push_back({StepRecord::Kind::Til, n.next_til});
  return out;
}

// Gives the new step its ordering constraints and earliest time, and appends it to the node's
// partial plan (and updates the node's time); false if the temporal network has no solution.
// `fixed_time`: a timed literal's time; `start_time`: an end's start.
bool Searcher::schedule(Node& node, std::shared_ptr<StepRecord> rec, double fixed_time, double start_time) {
  const double eps = options_.epsilon;
  // What each step reads and writes (timed literals have footprints of their own).
  const Snap& mine = *rec->snap;
  double t = 0;
  for (const StepRecord* r = node.last.get(); r; r = r->prev.get()) {
    const Snap& theirs = *r->snap;
    bool interferes = intersects(mine.reads, theirs.writes) || intersects(mine.writes, theirs.reads) ||
                      intersects(mine.writes, theirs.writes) || intersects(mine.fluent_reads, theirs.fluent_writes) ||
                      intersects(mine.fluent_writes, theirs.fluent_reads) ||
                      intersects(mine.fluent_writes, theirs.fluent_writes);
    if (interferes) {
      rec->preds.emplace_back(r->index, eps);
      t = std::max(t, r->time + eps);
    }
  }
  if (rec->kind == StepRecord::Kind::End) {
    rec->preds.emplace_back(static_cast<std::uint32_t>(rec->start_index), rec->duration);
    t = std::max(t, start_time + rec->duration);
  }
  if (rec->kind == StepRecord::Kind::Til) {
    if (t > fixed_time + 1e-9) return false;
    t = fixed_time;
  } else {
    t = on_grid(t);
  }
  rec->time = t;
  rec->prev = node.last;
  node.last = rec;
  node.steps = rec->index + 1;
  node.now = std::max(node.now, t);
  if (rec->kind != StepRecord::Kind::End || t <= start_time + rec->max_duration + 1e-9) return true;

  // The end is later than its start allows: move the start (and what follows it) later until the
  // network settles, or fail if it cannot. Steps are shared with other nodes, so the ones whose
  // time changes, and every later one, are copied.
  std::vector<const StepRecord*> steps(node.steps);
  for (const StepRecord* r = node.last.get(); r; r = r->prev.get()) steps[r->index] = r;
  std::vector<double> times(steps.size()), lower(steps.size(), 0.0);
  for (std::size_t i = 0; i < steps.size(); ++i) times[i] = steps[i]->time;
  bool settled = false;
  for (int round = 0; round < static_cast<int>(2 * steps.size() + 4) && !settled; ++round) {
    settled = true;
    for (std::size_t i = 0; i < steps.size(); ++i) {
      double ti = lower[i];
      for (const auto& [j, gap] : steps[i]->preds) ti = std::max(ti, times[j] + gap);
      if (steps[i]->kind == StepRecord::Kind::Til) {
        if (ti > task_.tils[steps[i]->action].time + 1e-9) return false;
        ti = task_.tils[steps[i]->action].time;
      } else {
        ti = on_grid(ti);
      }
      times[i] = ti;
    }
    for (std::size_t i = 0; i < steps.size(); ++i) {
      const StepRecord* e = steps[i];
      if (e->kind != StepRecord::Kind::End) continue;
      double latest_start = times[i] - e->max_duration;
      if (times[e->start_index] < latest_start - 1e-9) {
        lower[e->start_index] = std::max(lower[e->start_index], latest_start);
        settled = false;
      }
    }
  }
  if (!settled) return false;
  std::size_t first = 0;
  while (first < steps.size() && times[first] == steps[first]->time) ++first;
  std::shared_ptr<const StepRecord> chain = first == 0 ? nullptr : node.last;
  while (chain && chain->index >= first) chain = chain->prev;
  for (std::size_t i = first; i < steps.size(); ++i) {
    auto copy = std::make_shared<StepRecord>(*steps[i]);
    copy->time = times[i];
    copy->prev = chain;
    chain = copy;
  }
  node.last = chain;
  node.now = 0;
  for (double ti : times) node.now = std::max(node.now, ti);
  for (auto& r : node.open) r.start_time = times[r.start_index];
  return true;
}

std::optional<Node> Searcher::apply(const Node& n, SnapRef ref) {
  Node m;
  m.next_til = n.next_til;
  m.last = n.last;
  m.steps = n.steps;
  m.touched = n.touched;
  m.now = n.now;
  m.open = n.open;
  auto rec = std::make_shared<StepRecord>();
  rec->kind = ref.kind;
  rec->action = ref.id;
  rec->index = n.steps;
  rec->start_index = -1;
  StateView before{n.atoms, n.fluents};
  m.atoms = n.atoms;
  m.fluents = n.fluents;
  double fixed_time = 0, start_time = 0;

  if (ref.kind == StepRecord::Kind::Til) {
    const TimedLiteral& til = task_.tils[ref.id];
    m.atoms[til.atom] = til.add;
    m.next_til = n.next_til + 1;
    fixed_time = til.time;
    symmetry_.touch_til(ref.id, m.touched);
    rec->snap = &til_snaps_[ref.id];
  } else {
    const GroundAction& act = task_.actions[ref.id];
    const Snap* snap = ref.kind == StepRecord::Kind::End ? &act.end : &act.start;
    rec->snap = snap;
    symmetry_.touch_action(ref.id, m.touched);
    double duration = 0, max_duration = 0;
    std::vector<bool> fired;
    if (ref.kind == StepRecord::Kind::Start) {
      double lo = 0, hi = std::numeric_limits<double>::infinity();
      for (const auto& [op, term] : act.duration) {
        double v = planner::evaluate(term, before);
        if (std::isnan(v)) return std::nullopt;
        if (op == pddl::CompareOp::Eq)
          lo = hi = v;
        else if (op == pddl::CompareOp::Ge || op == pddl::CompareOp::Gt)
          lo = std::max(lo, v);
        else
          hi = std::min(hi, v);
      }
      if (lo > hi + 1e-9 || lo < 0) return std::nullopt;
      // The shortest duration the action allows, at least epsilon unless the action's duration is
      // zero (`(= ?duration 0)`: PDDL 2.1 and VAL allow it; start and end are then one happening);
      // it may stretch up to `hi` unless ?duration is used in a condition or an effect.
      bool zero = hi < options_.epsilon * 0.5;
      duration = zero ? 0.0 : std::max(lo, options_.epsilon);
      if (!std::isfinite(duration)) return std::nullopt;
      // Durations and times live on the epsilon grid, so the plan printed with three decimals
      // keeps every separation (VAL accepts a duration within its tolerance).
      if (!zero) duration = std::max(options_.epsilon, std::round(duration / options_.epsilon) * options_.epsilon);
      if (hi < duration - options_.epsilon) return std::nullopt;
      max_duration = act.fixed_duration ? duration : std::max(duration, hi);
    } else if (ref.kind == StepRecord::Kind::End) {
      auto it = std::lower_bound(m.open.begin(), m.open.end(), Running{ref.id, 0, 0, 0, 0, {}});
      duration = it->duration;
      max_duration = it->max_duration;
      fired = it->fired;
      start_time = it->start_time;
      rec->start_index = static_cast<std::int32_t>(it->start_index);
      m.open.erase(it);
    }
    rec->duration = duration;
    rec->max_duration = max_duration;
    StateView view{n.atoms, n.fluents, duration};
    // Effects: conditions and values read the state before the happening; deletes before adds.
    std::vector<AtomId> adds, dels;
    std::vector<std::pair<FluentId, double>> assigned;
    for (std::size_t gi = 0; gi < snap->effects.size(); ++gi) {
      const EffectGroup& g = snap->effects[gi];
      if (g.condition.kind != Formula::Kind::True) {
        bool on = g.condition_at_start && ref.kind == StepRecord::Kind::End ? (gi < fired.size() && fired[gi])
                                                                            : holds(g.condition, view);
        if (!on) continue;
      }
      dels.insert(dels.end(), g.del.begin(), g.del.end());
      adds.insert(adds.end(), g.add.begin(), g.add.end());
      for (const auto& ne : g.numeric) {
        double v = planner::evaluate(ne.value, view);
        double old = n.fluents[ne.fluent];
        double result = v;
        switch (ne.kind) {
          case NumericEffect::Kind::Assign: result = v; break;
          case NumericEffect::Kind::Increase: result = old + v; break;
          case NumericEffect::Kind::Decrease: result = old - v; break;
          case NumericEffect::Kind::ScaleUp: result = old * v; break;
          case NumericEffect::Kind::ScaleDown: result = v == 0 ? std::nan("") : old / v; break;
        }
        if (std::isnan(result)) return std::nullopt;
        assigned.emplace_back(ne.fluent, result);
      }
    }
    for (auto d : dels) m.atoms[d] = false;
    for (auto a : adds) m.atoms[a] = true;
    for (const auto& [f, v] : assigned) m.fluents[f] = v;
    if (ref.kind == StepRecord::Kind::Start) {
      Running r{ref.id, rec->index, 0, duration, max_duration, {}};
      // End effects whose condition is `at start` are decided now.
      for (std::size_t gi = 0; gi < act.end.effects.size(); ++gi) {
        const EffectGroup& g = act.end.effects[gi];
        if (!g.condition_at_start) continue;
        r.fired.resize(act.end.effects.size(), false);
        r.fired[gi] = holds(g.condition, view);
      }
      m.open.insert(std::upper_bound(m.open.begin(), m.open.end(), r), r);
    }
  }
  apply_axioms(task_, m.atoms, m.fluents);
  // Every running action's invariant must still hold.
  for (const auto& r : m.open) {
    const Formula& inv = task_.actions[r.action].invariant;
    if (inv.kind != Formula::Kind::True && !holds(inv, StateView{m.atoms, m.fluents, r.duration})) return std::nullopt;
  }
  if (!schedule(m, rec, fixed_time, start_time)) return std::nullopt;
  if (ref.kind == StepRecord::Kind::Start)
    std::lower_bound(m.open.begin(), m.open.end(), Running{ref.id, 0, 0, 0, 0, {}})->start_time = rec->time;
  // The state's time is its latest step (scheduling may have moved earlier steps later); the
  // makespan also counts the ends of running actions.
  m.makespan = m.now;
  for (const auto& r : m.open) m.makespan = std::max(m.makespan, r.start_time + r.duration);
  hash(m);
  ++stats_.generated;
  return m;
}

int Searcher::evaluate(Node& n, std::vector<std::uint32_t>* helpful) {
  ++stats_.evaluated;
  // A running action ends its duration after its start.
  std::vector<RelaxedPlanHeuristic::RunningAction> open;
  for (const auto& r : n.open) open.push_back({r.action, r.start_time + r.duration - n.now});
  n.h = heuristic_.evaluate(n.atoms, n.fluents, open, n.next_til, n.now, helpful);
  n.estimate = n.now + heuristic_.remaining_time();
  return n.h;
}

Plan Searcher::extract(const Node& n) const {
  std::vector<const StepRecord*> steps(n.steps);
  for (const StepRecord* r = n.last.get(); r; r = r->prev.get()) steps[r->index] = r;
  // Durations as scheduled: an end may have stretched its action within its bounds.
  std::vector<double> actual(steps.size(), 0.0);
  for (const StepRecord* r : steps)
    if (r->kind == StepRecord::Kind::End) actual[r->start_index] = r->time - steps[r->start_index]->time;
  Plan plan;
  for (const StepRecord* r : steps) {
    if (r->kind == StepRecord::Kind::End || r->kind == StepRecord::Kind::Til) continue;
    const GroundAction& a = task_.actions[r->action];
    PlanStep s;
    s.time = r->time;
    s.action = a.name;
    s.args = a.args;
    s.duration = r->kind == StepRecord::Kind::Start ? actual[r->index] : 0;
    plan.steps.push_back(std::move(s));
  }
  return plan;
}

void Searcher::progress(const char* phase, int h) {
  if (!options_.progress) return;
  double t = elapsed();
  if (t - last_progress_ < 2.0) return;
  last_progress_ = t;
  char buf[200];
  std::snprintf(buf, sizeof buf, "%s: %.1f s, expanded %zu, evaluated %zu, h %d", phase, t, stats_.expanded,
                stats_.evaluated, h);
  options_.progress(buf);
}

struct NodeHash {
  std::size_t operator()(const Node* n) const { return n->hash; }
};
struct NodeEq {
  bool operator()(const Node* a, const Node* b) const { return same_state(*a, *b); }
};

// Among improving children: lower h; then, with the temporal relaxation, the earliest estimated
// end (its remaining time sees how work spreads over agents); then the earliest makespan.
bool Searcher::better_step(const Node& a, const Node& b) const {
  if (a.h != b.h) return a.h < b.h;
  if (heuristic_.temporal() && a.estimate != b.estimate) return a.estimate < b.estimate;
  return a.makespan < b.makespan;
}

std::optional<Node> Searcher::hill_climb() {
  Node current = initial();
  std::vector<std::uint32_t> helpful;
  if (evaluate(current, &helpful) == RelaxedPlanHeuristic::kDeadEnd) return std::nullopt;
  stats_.initial_h = current.h;
  while (true) {
    if (is_goal(current)) return current;
    // Breadth-first from the current node until a strictly better one, helpful snaps first.
    std::deque<std::pair<std::shared_ptr<Node>, std::vector<std::uint32_t>>> queue;
    std::vector<std::unique_ptr<Node>> seen_store;
    std::unordered_set<const Node*, NodeHash, NodeEq> seen;
    auto root = std::make_shared<Node>(current);
    queue.emplace_back(root, helpful);
    seen.insert(root.get());
    bool improved = false;
    std::size_t budget = 20000;
    while (!queue.empty() && !improved && budget-- > 0) {
      if (out_of_time()) return std::nullopt;
      auto [node, help] = queue.front();
      queue.pop_front();
      std::unique_ptr<Node> candidate;
      std::vector<std::uint32_t> candidate_help;
      ++stats_.expanded;
      progress("hill-climbing", current.h);
      auto snaps = applicable(*node);
      // Only helpful snaps (those starting a relaxed plan), as FF's hill-climbing does; the
      // best-first fallback considers every snap. Ends of running actions and timed literals
      // always count: the relaxed plan may not need them yet, the real plan will.
      // A start counts as helpful when a helpful one is the same up to interchangeable objects
      // (the one kept of symmetric starts may not be the one the relaxed plan named).
      std::unordered_set<std::uint64_t> helpful_keys;
      for (auto id : help)
        if (id % 2 == 0 && id / 2 < task_.actions.size())
          helpful_keys.insert(symmetry_.orbit_key(id / 2, node->touched));
      snaps.erase(std::remove_if(snaps.begin(), snaps.end(),
                                 [&](const SnapRef& s) {
                                   if (s.kind == StepRecord::Kind::End || s.kind == StepRecord::Kind::Til) return false;
                                   return !helpful_keys.count(symmetry_.orbit_key(s.id, node->touched));
                                 }),
                  snaps.end());
      for (const auto& s : snaps) {
        if (out_of_time()) return std::nullopt;
        auto child = apply(*node, s);
        if (!child) continue;
        if (seen.count(&*child)) continue;
        std::vector<std::uint32_t> child_help;
        int h = evaluate(*child, &child_help);
        if (h == RelaxedPlanHeuristic::kDeadEnd) continue;
        if (is_goal(*child)) return child;
        auto stored = std::make_unique<Node>(std::move(*child));
        seen.insert(stored.get());
        if (h < current.h) {
          // Among the improving children of one node, take the one that ends earliest: with
          // several robots this hands work to the idle one.
          if (!candidate || better_step(*stored, *candidate)) {
            candidate = std::move(stored);
            candidate_help = std::move(child_help);
          }
          continue;
        }
        queue.emplace_back(std::make_shared<Node>(*stored), std::move(child_help));
        seen_store.push_back(std::move(stored));
      }
      if (candidate) {
        current = *candidate;
        helpful = std::move(candidate_help);
        improved = true;
      }
    }
    if (!improved) return std::nullopt;
  }
}

std::optional<Node> Searcher::best_first(double weight, double bound, bool greedy) {
  struct Entry {
    double f;
    int h;
    std::size_t order;
    std::size_t node;
  };
  auto cmp = [](const Entry& a, const Entry& b) {
    if (a.f != b.f) return a.f > b.f;
    if (a.h != b.h) return a.h > b.h;
    return a.order > b.order;
  };
  std::priority_queue<Entry, std::vector<Entry>, decltype(cmp)> open(cmp);
  Store<std::vector<std::unique_ptr<Node>>> node_store(options_.free_memory);
  Store<std::unordered_map<std::uint64_t, std::vector<std::size_t>>> best_at_store(options_.free_memory);
  auto& nodes = *node_store;
  auto& best_at = *best_at_store;  // hash -> nodes
  std::size_t order = 0;
  auto priority = [&](const Node& n) {
    if (greedy) return static_cast<double>(n.h);
    return n.makespan + weight * n.h * mean_snap_duration_;
  };
  Node init = initial();
  if (evaluate(init, nullptr) == RelaxedPlanHeuristic::kDeadEnd) return std::nullopt;
  nodes.push_back(std::make_unique<Node>(std::move(init)));
  best_at[nodes[0]->hash].push_back(0);
  open.push({priority(*nodes[0]), nodes[0]->h, order++, 0});
  while (!open.empty()) {
    if (out_of_time()) return std::nullopt;
    Entry e = open.top();
    open.pop();
    const Node& node = *nodes[e.node];
    if (node.makespan >= bound - options_.epsilon / 2) continue;
    if (is_goal(node)) return node;
    ++stats_.expanded;
    progress(greedy ? "best-first" : "improving", node.h);
    for (const auto& s : applicable(node)) {
      if (out_of_time()) return std::nullopt;  // one expansion may evaluate many children
      auto child = apply(node, s);
      if (!child) continue;
      if (child->makespan >= bound - options_.epsilon / 2) continue;
      // Duplicate: keep a node only when it reaches the state earlier than before.
      auto& bucket = best_at[child->hash];
      bool dominated = false;
      for (std::size_t idx : bucket)
        if (same_state(*nodes[idx], *child) && nodes[idx]->makespan <= child->makespan + 1e-9) dominated = true;
      if (dominated) continue;
      if (evaluate(*child, nullptr) == RelaxedPlanHeuristic::kDeadEnd) continue;
      nodes.push_back(std::make_unique<Node>(std::move(*child)));
      bucket.push_back(nodes.size() - 1);
      open.push({priority(*nodes.back()), nodes.back()->h, order++, nodes.size() - 1});
    }
  }
  return std::nullopt;
}

SearchResult Searcher::run() {
  SearchResult result;
  // The first plan: with agents (locks), hill-climbing on the temporal relaxation first, which
  // spreads work over them; then (or without agents) on FF's layered graph, which measured better
  // on the IPC domains; greedy best-first search on it if hill-climbing fails.
  std::optional<Node> found;
  if (heuristic_.has_locks()) {
    // A tenth of the time at most: where it does not lead to a plan quickly, the layered graph may.
    heuristic_.set_temporal(true);
    patience_deadline_ = elapsed() + 0.1 * options_.time_limit_s;
    found = hill_climb();
    patience_over_ = false;
    patience_deadline_ = std::numeric_limits<double>::infinity();
  }
  heuristic_.set_temporal(false);
  if (!found && !timed_out_) found = hill_climb();
  if (!found && !timed_out_) found = best_first(1.0, std::numeric_limits<double>::infinity(), true);
  if (!found) {
    result.outcome = timed_out_ ? SearchOutcome::TimedOut : SearchOutcome::Unsolvable;
    result.exhausted = !timed_out_;
    result.stats = stats_;
    result.stats.search_s = elapsed();
    return result;
  }
  stats_.first_plan_s = elapsed();
  stats_.plans_found = 1;
  Node best = *found;
  if (options_.progress) {
    char buf[120];
    std::snprintf(buf, sizeof buf, "plan found: makespan %.3f after %.2f s", best.makespan, elapsed());
    options_.progress(buf);
  }
  if (options_.anytime) {
    // Improve makespan: weighted A* with decreasing weights, pruning what cannot beat the best.
    // Each round may take sixteen times what the first plan took (at least half a second): when it finds
    // nothing better in that time, the next weight is tried, and after the last one the search ends.
    // (The heuristic stays on the layered graph: the makespan term steers this search, and the
    // plan length in layers weighed against it measured better than the temporal relaxation.)
    double patience = std::max(options_.patience_s, 16 * stats_.first_plan_s);
    for (double w : {3.0, 1.5, 1.0}) {
      if (timed_out_) break;
      while (!timed_out_) {
        patience_over_ = false;
        patience_deadline_ = elapsed() + patience;
        auto better = best_first(w, best.makespan, false);
        if (!better) break;
        best = *better;
        ++stats_.plans_found;
        if (options_.progress) {
          char buf[120];
          std::snprintf(buf, sizeof buf, "better plan: makespan %.3f after %.2f s (weight %.1f)", best.makespan,
                        elapsed(), w);
          options_.progress(buf);
        }
      }
    }
  }
  timed_out_ = false;
  result.outcome = SearchOutcome::Solved;
  result.plan = extract(best);
  result.makespan = best.makespan;
  result.stats = stats_;
  result.stats.search_s = elapsed();
  return result;
}

}  // namespace

void request_stop() { g_stop_requested.store(true); }

SearchResult search(const GroundTask& task, const SearchOptions& options) {
  Searcher s(task, options);
  return s.run();
}

}  // namespace restock::planner
