#include "planner/search/search.h"
#include "planner/search/shortcut.h"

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

// The goal agenda is tried when the goal has at least this many independent parts.
constexpr std::size_t kAgendaMinParts = 16;
// After the agenda's plan, improvement from scratch on tasks of at most this many ground actions.
constexpr std::size_t kImproveAfterAgendaMaxActions = 5000;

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
  double floor = 0;                                     // the earliest time steps planned before allow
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
  double now = 0;        // the time of its latest step
  double estimate = 0;   // when the plan through it might end: now + the heuristic's remaining time
  double last_time = 0;  // when its newest step happens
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

// Removes from xs what the sorted ys hold.
void remove_sorted(std::vector<std::uint32_t>& xs, const std::vector<std::uint32_t>& ys) {
  if (xs.empty() || ys.empty()) return;
  xs.erase(std::remove_if(xs.begin(), xs.end(),
                          [&](std::uint32_t x) { return std::binary_search(ys.begin(), ys.end(), x); }),
           xs.end());
}

// Sorted atoms and fluents a step reads or writes.
struct Footprint {
  std::vector<AtomId> atoms;
  std::vector<FluentId> fluents;
  Footprint(const std::vector<AtomId>& a, const std::vector<FluentId>& f) : atoms(a), fluents(f) {}
  bool empty() const { return atoms.empty() && fluents.empty(); }
  void remove(const std::vector<AtomId>& a, const std::vector<FluentId>& f) {
    remove_sorted(atoms, a);
    remove_sorted(fluents, f);
  }
};

// The atoms a condition's conjuncts need true (`pos`) and false (`neg`, if given).
void conjunct_atoms(const Formula& f, std::vector<AtomId>& pos, std::vector<AtomId>* neg) {
  std::vector<const Formula*> parts;
  conjuncts(f, parts);
  for (const Formula* p : parts) {
    if (p->kind == Formula::Kind::Atom) pos.push_back(p->atom);
    if (neg && p->kind == Formula::Kind::NotAtom) neg->push_back(p->atom);
  }
}

std::uint64_t mix(std::uint64_t h, std::uint64_t v) {
  h ^= v + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
  return h;
}

// Steps planned before a search, fixed in time (the goal agenda's earlier parts): per atom and
// fluent, the latest time such a step read and wrote it (-inf: none). A new step that interferes
// comes epsilon after them.
struct Frozen {
  std::vector<double> atom_read, atom_write, fluent_read, fluent_write;
};

class Searcher {
 public:
  Searcher(const GroundTask& task, const SearchOptions& options, const Frozen* frozen = nullptr)
      : task_(task),
        options_(options),
        start_time_(cpu_seconds()),
        heuristic_(task, options.epsilon),
        // The symmetries' set-up may take a quarter of the time: on a task of 90,000 actions it
        // could take minutes, and no search is better for it then.
        symmetry_(options.symmetry ? ObjectSymmetry(task,
                                                    [this] {
                                                      return g_stop_requested.load(std::memory_order_relaxed) ||
                                                             elapsed() > 0.25 * options_.time_limit_s;
                                                    })
                                   : ObjectSymmetry()),
        frozen_(frozen) {
    if (frozen_) heuristic_.set_release(frozen_->atom_write);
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
    // What each durative action's end breaks of other actions' invariants (see ends_deadlock).
    end_breaks_.resize(task.actions.size());
    invariant_pos_.resize(task.actions.size());
    invariant_neg_.resize(task.actions.size());
    for (std::size_t a = 0; a < task.actions.size(); ++a) {
      const GroundAction& act = task.actions[a];
      if (!act.durative) continue;
      auto& [dels, adds] = end_breaks_[a];
      for (const auto& g : act.end.effects) {
        if (g.condition.kind != Formula::Kind::True) continue;
        dels.insert(dels.end(), g.del.begin(), g.del.end());
        adds.insert(adds.end(), g.add.begin(), g.add.end());
      }
      conjunct_atoms(act.invariant, invariant_pos_[a], &invariant_neg_[a]);
      for (auto* v : {&dels, &adds, &invariant_pos_[a], &invariant_neg_[a]}) {
        std::sort(v->begin(), v->end());
        v->erase(std::unique(v->begin(), v->end()), v->end());
      }
      remove_sorted(dels, adds);  // deleted and added again: true after the end
    }
    // Atoms a timed literal deletes for good (no action and no timed literal adds them): an action
    // that needs one at its end or over all cannot end at or after that time.
    std::vector<bool> added(task.atom_names.size(), false);
    for (const auto& act : task.actions)
      for (const Snap* snap : {&act.start, &act.end})
        for (const auto& g : snap->effects)
          for (auto f : g.add) added[f] = true;
    for (const auto& til : task.tils)
      if (til.add) added[til.atom] = true;
    for (const auto& til : task.tils)
      if (!til.add && !added[til.atom]) {
        if (til_deadline_.empty())
          til_deadline_.assign(task.atom_names.size(), std::numeric_limits<double>::infinity());
        til_deadline_[til.atom] = std::min(til_deadline_[til.atom], til.time);
      }
    if (!til_deadline_.empty()) {
      end_needs_.resize(task.actions.size());
      for (std::size_t a = 0; a < task.actions.size(); ++a) {
        if (!task.actions[a].durative) continue;
        conjunct_atoms(task.actions[a].end.condition, end_needs_[a], nullptr);
        end_needs_[a].insert(end_needs_[a].end(), invariant_pos_[a].begin(), invariant_pos_[a].end());
        auto& needs = end_needs_[a];
        needs.erase(
            std::remove_if(needs.begin(), needs.end(),
                           [&](AtomId x) { return til_deadline_[x] == std::numeric_limits<double>::infinity(); }),
            needs.end());
      }
    }
    if (symmetry_.gave_up() && options_.progress)
      options_.progress("interchangeable objects: the set-up took a quarter of the time limit; searching without them");
  }

  SearchResult run();
  /// The first plan (hill-climbing, then best-first), without improvement.
  std::optional<Node> first_plan();
  /// The steps of a node's partial plan, in order.
  std::vector<const StepRecord*> steps_of(const Node& n) const {
    std::vector<const StepRecord*> steps(n.steps);
    for (const StepRecord* r = n.last.get(); r; r = r->prev.get()) steps[r->index] = r;
    return steps;
  }
  Plan extract(const Node& n) const;
  const SearchStats& stats() const { return stats_; }
  /// Plans shorter than `makespan`, while time and `patience` per round allow: the best found.
  std::optional<Node> improve(double makespan, double patience);
  /// Improvement stops when a plan is this short (a lower bound on every plan's makespan).
  void stop_improving_at(double bound) { closed_at_ = bound; }
  bool timed_out() const { return timed_out_; }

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
  void progress(const char* phase, int h);

  bool open_ends_fit(const Node& m, SnapRef ref) const;
  bool ends_deadlock(const Node& m, std::uint32_t started) const;
  double longest_gap(const Node& m, std::uint32_t from) const;
  bool better_step(const Node& a, const Node& b) const;
  std::optional<Node> hill_climb();
  std::optional<Node> best_first(double weight, double bound);
  std::optional<Node> lazy_greedy();
  /// The starts among `help` (relaxed-plan snaps), as orbit keys of interchangeable objects.
  std::unordered_set<std::uint64_t> helpful_keys(const std::vector<std::uint32_t>& help, const Node& node) const;
  bool is_helpful(const std::unordered_set<std::uint64_t>& keys, const Node& node, SnapRef s) const;

  const GroundTask& task_;
  SearchOptions options_;
  double start_time_;  // before the heuristic's and the symmetries' set-up, which count as search time
  RelaxedPlanHeuristic heuristic_;
  ObjectSymmetry symmetry_;
  std::vector<Snap> til_snaps_;  // the footprint of each timed literal
  // Per durative action: the atoms its end deletes and adds unconditionally; the atoms its
  // invariant needs true and false (conjuncts).
  std::vector<std::pair<std::vector<AtomId>, std::vector<AtomId>>> end_breaks_;
  std::vector<std::vector<AtomId>> invariant_pos_, invariant_neg_;
  // Per atom: when a timed literal deletes it for good (empty: no such atom); per durative action:
  // such atoms its end or its invariant needs.
  std::vector<double> til_deadline_;
  std::vector<std::vector<AtomId>> end_needs_;
  double mean_snap_duration_ = 1;
  SearchStats stats_;
  std::size_t clock_checks_ = 0;
  bool timed_out_ = false;
  bool patience_over_ = false;  // an improvement round ran out of its own time
  double patience_deadline_ = std::numeric_limits<double>::infinity();
  double last_progress_ = 0;
  const Frozen* frozen_ = nullptr;
  double closed_at_ = 0;
  double best_makespan_ = 0;  // while improving: the best plan's, for progress lines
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
  if (frozen_) {
    for (auto a : mine.reads) t = std::max(t, frozen_->atom_write[a] + eps);
    for (auto a : mine.writes) t = std::max(t, std::max(frozen_->atom_read[a], frozen_->atom_write[a]) + eps);
    for (auto f : mine.fluent_reads) t = std::max(t, frozen_->fluent_write[f] + eps);
    for (auto f : mine.fluent_writes)
      t = std::max(t, std::max(frozen_->fluent_read[f], frozen_->fluent_write[f]) + eps);
    rec->floor = t;
  }
  // The steps it interferes with, newest first, but per atom or fluent only back to the newest
  // step that wrote it: that one follows every earlier step touching it (by the same rule, when
  // it was planned), so the earlier ones add no constraint. (Linking every interfering step made
  // a plan of n steps that all change one fluent hold n^2/2 links.)
  Footprint reads(mine.reads, mine.fluent_reads), writes(mine.writes, mine.fluent_writes);
  reads.remove(writes.atoms, writes.fluents);  // what it writes it also orders against readers
  for (const StepRecord* r = node.last.get(); r && !(reads.empty() && writes.empty()); r = r->prev.get()) {
    const Snap& theirs = *r->snap;
    bool interferes = intersects(reads.atoms, theirs.writes) || intersects(writes.atoms, theirs.reads) ||
                      intersects(writes.atoms, theirs.writes) || intersects(reads.fluents, theirs.fluent_writes) ||
                      intersects(writes.fluents, theirs.fluent_reads) ||
                      intersects(writes.fluents, theirs.fluent_writes);
    if (!interferes) continue;
    rec->preds.emplace_back(r->index, eps);
    t = std::max(t, r->time + eps);
    reads.remove(theirs.writes, theirs.fluent_writes);
    writes.remove(theirs.writes, theirs.fluent_writes);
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
  node.last_time = t;
  if (rec->kind != StepRecord::Kind::End || t <= start_time + rec->max_duration + 1e-9) return true;

  // The end is later than its start allows: move the start (and what follows it) later until the
  // network settles, or fail if it cannot. Steps are shared with other nodes, so the ones whose
  // time changes, and every later one, are copied.
  std::vector<const StepRecord*> steps(node.steps);
  for (const StepRecord* r = node.last.get(); r; r = r->prev.get()) steps[r->index] = r;
  std::vector<double> times(steps.size()), lower(steps.size(), 0.0);
  for (std::size_t i = 0; i < steps.size(); ++i) {
    times[i] = steps[i]->time;
    lower[i] = steps[i]->floor;
  }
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
        double result = numeric_effect(ne.kind, n.fluents[ne.fluent], planner::evaluate(ne.value, view));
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
  if (!open_ends_fit(m, ref)) return std::nullopt;
  if (ref.kind == StepRecord::Kind::Start) {
    auto running = std::lower_bound(m.open.begin(), m.open.end(), Running{ref.id, 0, 0, 0, 0, {}});
    running->start_time = rec->time;
    // Its end comes too late when an atom it needs then (or over all) is deleted for good by then
    // (a delivery whose deadline passes while the batch is still in the pipe).
    if (!end_needs_.empty()) {
      double end = rec->time + running->duration;
      for (auto p : end_needs_[ref.id])
        if (til_deadline_[p] <= end + 1e-9) return std::nullopt;
    }
    if (m.open.size() > 1 && ends_deadlock(m, ref.id)) return std::nullopt;
  }
  // The state's time is its latest step (scheduling may have moved earlier steps later); the
  // makespan also counts the ends of running actions.
  m.makespan = m.now;
  for (const auto& r : m.open) m.makespan = std::max(m.makespan, r.start_time + r.duration);
  hash(m);
  ++stats_.generated;
  return m;
}

// The longest chain of ordering gaps from step `from` to the node's newest step (-inf when the
// newest step does not follow it; also when the chain is too long to look through).
double Searcher::longest_gap(const Node& m, std::uint32_t from) const {
  const double ninf = -std::numeric_limits<double>::infinity();
  const StepRecord* newest = m.last.get();
  if (!newest || newest->index <= from || newest->index - from > 4096) return ninf;
  std::vector<const StepRecord*> segment;  // newest first
  for (const StepRecord* r = newest; r && r->index >= from; r = r->prev.get()) segment.push_back(r);
  std::vector<double> dist(newest->index - from + 1, ninf);
  dist[0] = 0;
  for (auto it = segment.rbegin(); it != segment.rend(); ++it) {
    const StepRecord* r = *it;
    if (r->index == from) continue;
    double d = ninf;
    for (const auto& [j, gap] : r->preds)
      if (j >= from && dist[j - from] > ninf) d = std::max(d, dist[j - from] + gap);
    dist[r->index - from] = d;
  }
  return dist.back();
}

// Whether the running actions can no longer all end. An action whose end breaks another running
// action's invariant (deletes an atom it needs, adds one it needs false) can end only after that
// one has ended: the invariant holds until then, and the two ends interfere, so they do not share
// a time. A cycle of such orders through the action just started leaves no order for the ends (two
// images taken with one calibration, each over all calibrated, each uncalibrating at its end).
bool Searcher::ends_deadlock(const Node& m, std::uint32_t started) const {
  auto after = [&](std::uint32_t a, std::uint32_t b) {  // a's end must follow b's
    return intersects(end_breaks_[a].first, invariant_pos_[b]) || intersects(end_breaks_[a].second, invariant_neg_[b]);
  };
  std::vector<std::uint32_t> stack = {started};
  std::vector<bool> seen(m.open.size(), false);
  while (!stack.empty()) {
    std::uint32_t a = stack.back();
    stack.pop_back();
    for (std::size_t i = 0; i < m.open.size(); ++i) {
      std::uint32_t b = m.open[i].action;
      if (b == a || seen[i] || !after(a, b)) continue;
      if (b == started) return true;
      seen[i] = true;
      stack.push_back(b);
    }
  }
  return false;
}

// An open action's end comes after every step that interferes with it, and after the end of every
// open action whose invariant it would break; it comes at most its longest duration after its
// start. A new step that a fixed chain of gaps puts too far after that start leaves no completion
// whatever comes later (required concurrency: a fuse mended by the light of a match must be done
// before the match burns out), so the node is not generated, as POPF's temporal network rejects
// it. Only chains from the start count: steps that may still move later are left to the schedule.
bool Searcher::open_ends_fit(const Node& m, SnapRef ref) const {
  if (m.open.empty() || ref.kind == StepRecord::Kind::Til || !m.last) return true;
  const Snap& mine = *m.last->snap;
  const GroundAction* started = ref.kind == StepRecord::Kind::Start ? &task_.actions[ref.id] : nullptr;
  std::vector<AtomId> protects;
  double started_duration = 0;
  if (started) {
    protects = started->invariant_atoms;
    std::sort(protects.begin(), protects.end());
    protects.erase(std::unique(protects.begin(), protects.end()), protects.end());
    started_duration = m.last->duration;
  }
  for (const auto& a : m.open) {
    if (started && a.action == ref.id) continue;
    const Snap& end = task_.actions[a.action].end;
    bool touches = intersects(mine.reads, end.writes) || intersects(mine.writes, end.reads) ||
                   intersects(mine.writes, end.writes) || intersects(mine.fluent_reads, end.fluent_writes) ||
                   intersects(mine.fluent_writes, end.fluent_reads) ||
                   intersects(mine.fluent_writes, end.fluent_writes);
    bool protected_by_it = started && intersects(protects, end.writes);
    if (!touches && !protected_by_it) continue;
    double gap = longest_gap(m, a.start_index);
    if (!std::isfinite(gap)) continue;
    double need = gap + options_.epsilon;
    if (protected_by_it) need = std::max(need, gap + started_duration + options_.epsilon);
    if (need > a.max_duration + 1e-9) return false;
  }
  return true;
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
  std::vector<const StepRecord*> steps = steps_of(n);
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
  if (t - last_progress_ < 1.0) return;
  last_progress_ = t;
  char buf[240];
  int n = std::snprintf(buf, sizeof buf, "%s: %.1f s, expanded %zu, evaluated %zu, h %d", phase, t, stats_.expanded,
                        stats_.evaluated, h);
  if (best_makespan_ > 0 && n > 0 && static_cast<std::size_t>(n) < sizeof buf) {
    n += std::snprintf(buf + n, sizeof buf - n, ", best makespan %.3f", best_makespan_);
    if (closed_at_ > 0 && n > 0 && static_cast<std::size_t>(n) < sizeof buf)
      std::snprintf(buf + n, sizeof buf - n, ", gap %.1f%%", 100.0 * (best_makespan_ / closed_at_ - 1.0));
  }
  options_.progress(buf);
}

// Duplicate detection of the best-first searches: whether a node of `bucket` (indexes into
// `nodes`, of one hash) is in the state of `n` and reached it no later. A node is kept only when
// it reaches its state earlier than before.
bool reached_no_later(const std::vector<std::unique_ptr<Node>>& nodes, const std::vector<std::size_t>& bucket,
                      const Node& n) {
  for (std::size_t idx : bucket)
    if (same_state(*nodes[idx], n) && nodes[idx]->makespan <= n.makespan + 1e-9) return true;
  return false;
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
  // After fixed earlier steps (the goal agenda), the step that can happen first: an agent that is
  // free earlier takes the work, as list scheduling does.
  if (frozen_ && a.last_time != b.last_time) return a.last_time < b.last_time;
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
      const auto keys = helpful_keys(help, *node);
      snaps.erase(
          std::remove_if(snaps.begin(), snaps.end(), [&](const SnapRef& s) { return !is_helpful(keys, *node, s); }),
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

std::unordered_set<std::uint64_t> Searcher::helpful_keys(const std::vector<std::uint32_t>& help,
                                                         const Node& node) const {
  std::unordered_set<std::uint64_t> keys;
  for (auto id : help)
    if (id % 2 == 0 && id / 2 < task_.actions.size()) keys.insert(symmetry_.orbit_key(id / 2, node.touched));
  return keys;
}

bool Searcher::is_helpful(const std::unordered_set<std::uint64_t>& keys, const Node& node, SnapRef s) const {
  if (s.kind == StepRecord::Kind::End || s.kind == StepRecord::Kind::Til) return true;
  return keys.count(symmetry_.orbit_key(s.id, node.touched)) > 0;
}

// Greedy best-first search as LAMA's first iteration does it: a child is evaluated only when it
// is taken from an open list, with its parent's value until then, so a node with hundreds of
// applicable snaps costs one evaluation instead of hundreds. Two open lists, one of every
// successor and one of those reached by helpful snaps, are taken from in turn; each new best
// value gives the helpful list the next 1,000 turns.
std::optional<Node> Searcher::lazy_greedy() {
  // An entry stands for the successors of one node not yet taken from its list, in order: next
  // is the first of them. (An entry per successor took 2 GB within 20 s on depots, with hundreds
  // of applicable snaps per state.) Equal values are taken oldest node first, and a node's
  // successors one after another, as if each had an entry of its own.
  struct Entry {
    int h;  // the parent's
    std::uint32_t order;
    std::uint32_t parent;
    std::uint32_t next;
  };
  auto cmp = [](const Entry& a, const Entry& b) {
    if (a.h != b.h) return a.h > b.h;
    return a.order > b.order;
  };
  using Queue = std::priority_queue<Entry, std::vector<Entry>, decltype(cmp)>;
  Queue all(cmp), helpful(cmp);
  Store<std::vector<std::unique_ptr<Node>>> node_store(options_.free_memory);
  Store<std::unordered_map<std::uint64_t, std::vector<std::size_t>>> best_at_store(options_.free_memory);
  auto& nodes = *node_store;
  auto& best_at = *best_at_store;  // hash -> nodes
  // Per node with helpful successors left, its helpful snaps; the applicable snaps of the nodes
  // taken from `all` most recently (computed again when they are needed after that).
  std::unordered_map<std::uint32_t, std::vector<SnapRef>> helpful_snaps;
  std::deque<std::pair<std::uint32_t, std::vector<SnapRef>>> recent;
  auto successors = [&](std::uint32_t index) -> const std::vector<SnapRef>& {
    for (const auto& [node, snaps] : recent)
      if (node == index) return snaps;
    if (recent.size() == 4) recent.pop_back();
    recent.emplace_front(index, applicable(*nodes[index]));
    return recent.front().second;
  };
  std::uint32_t order = 0;
  auto expand = [&](std::uint32_t index, const std::vector<std::uint32_t>& help) {
    const Node& node = *nodes[index];
    ++stats_.expanded;
    const auto keys = helpful_keys(help, node);
    const std::vector<SnapRef>& snaps = successors(index);
    if (snaps.empty()) return;
    std::vector<SnapRef> preferred;
    for (const auto& s : snaps)
      if (is_helpful(keys, node, s)) preferred.push_back(s);
    const Entry e{node.h, order++, index, 0};
    all.push(e);
    if (!preferred.empty()) {
      helpful_snaps[index] = std::move(preferred);
      helpful.push(e);
    }
  };
  Node init = initial();
  std::vector<std::uint32_t> help;
  if (evaluate(init, &help) == RelaxedPlanHeuristic::kDeadEnd) return std::nullopt;
  if (is_goal(init)) return init;
  int best_h = init.h;
  nodes.push_back(std::make_unique<Node>(std::move(init)));
  best_at[nodes[0]->hash].push_back(0);
  expand(0, help);
  int boost = 0;
  bool helpful_turn = true;
  while (!all.empty() || !helpful.empty()) {
    if (out_of_time()) return std::nullopt;
    Queue* q;
    if (boost > 0 && !helpful.empty()) {
      q = &helpful;
      --boost;
    } else {
      q = helpful_turn ? &helpful : &all;
      helpful_turn = !helpful_turn;
      if (q->empty()) q = q == &all ? &helpful : &all;
    }
    const Entry e = q->top();
    q->pop();
    SnapRef snap;
    if (q == &helpful) {
      auto it = helpful_snaps.find(e.parent);
      snap = it->second[e.next];
      if (e.next + 1 < it->second.size())
        helpful.push({e.h, e.order, e.parent, e.next + 1});
      else
        helpful_snaps.erase(it);
    } else {
      const std::vector<SnapRef>& snaps = successors(e.parent);
      snap = snaps[e.next];
      if (e.next + 1 < snaps.size()) all.push({e.h, e.order, e.parent, e.next + 1});
    }
    auto child = apply(*nodes[e.parent], snap);
    if (!child) continue;
    auto& bucket = best_at[child->hash];
    if (reached_no_later(nodes, bucket, *child)) continue;
    help.clear();
    if (evaluate(*child, &help) == RelaxedPlanHeuristic::kDeadEnd) continue;
    if (is_goal(*child)) return child;
    progress("best-first", child->h);
    if (child->h < best_h) {
      best_h = child->h;
      boost += 1000;
    }
    nodes.push_back(std::make_unique<Node>(std::move(*child)));
    bucket.push_back(nodes.size() - 1);
    expand(static_cast<std::uint32_t>(nodes.size() - 1), help);
  }
  return std::nullopt;
}

std::optional<Node> Searcher::best_first(double weight, double bound) {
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
  auto priority = [&](const Node& n) { return n.makespan + weight * n.h * mean_snap_duration_; };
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
    progress("improving", node.h);
    for (const auto& s : applicable(node)) {
      if (out_of_time()) return std::nullopt;  // one expansion may evaluate many children
      auto child = apply(node, s);
      if (!child) continue;
      if (child->makespan >= bound - options_.epsilon / 2) continue;
      auto& bucket = best_at[child->hash];
      if (reached_no_later(nodes, bucket, *child)) continue;
      if (evaluate(*child, nullptr) == RelaxedPlanHeuristic::kDeadEnd) continue;
      nodes.push_back(std::make_unique<Node>(std::move(*child)));
      bucket.push_back(nodes.size() - 1);
      open.push({priority(*nodes.back()), nodes.back()->h, order++, nodes.size() - 1});
    }
  }
  return std::nullopt;
}

std::optional<Node> Searcher::first_plan() {
  // The first plan: with agents (locks), hill-climbing on the temporal relaxation first, which
  // spreads work over them; then (or without agents) on FF's layered graph, which measured better
  // on the IPC domains (but not with deadlines); lazy greedy best-first search on it if
  // hill-climbing fails.
  std::optional<Node> found;
  if (heuristic_.has_locks()) {
    // A tenth of the time at most: where it does not lead to a plan quickly, the layered graph may.
    heuristic_.set_temporal(true);
    patience_deadline_ = elapsed() + 0.1 * options_.time_limit_s;
    found = hill_climb();
    patience_over_ = false;
    patience_deadline_ = std::numeric_limits<double>::infinity();
  }
  // With deadlines (timed literals deleting atoms for good) the temporal relaxation throughout: the
  // layered graph has no times and cannot see a deadline pass (pipesworld's deliveries: 11 of 15
  // larger instances against 7 in 20 s; trucks: 1 against 0).
  heuristic_.set_temporal(!til_deadline_.empty());
  if (!found && !timed_out_) found = hill_climb();
  if (!found && !timed_out_) found = lazy_greedy();
  return found;
}

std::optional<Node> Searcher::improve(double makespan, double patience) {
  // Improve makespan: weighted A* with decreasing weights, pruning what cannot beat the best.
  // When a round finds nothing better within its patience, the next weight is tried, and after the
  // last one the search ends; it ends at once when the plan reaches the lower bound (no plan is
  // shorter). (The heuristic stays on the layered graph: the makespan term steers this search, and
  // the plan length in layers weighed against it measured better than the temporal relaxation.)
  std::optional<Node> best;
  best_makespan_ = makespan;
  for (double w : {3.0, 1.5, 1.0}) {
    if (timed_out_) break;
    while (!timed_out_ && makespan > closed_at_ + options_.epsilon / 2) {
      patience_over_ = false;
      patience_deadline_ = elapsed() + patience;
      auto better = best_first(w, makespan);
      if (!better) break;
      best = std::move(better);
      makespan = best_makespan_ = best->makespan;
      ++stats_.plans_found;
      if (options_.progress) {
        char buf[120];
        std::snprintf(buf, sizeof buf, "better plan: makespan %.3f after %.2f s (weight %.1f)", makespan, elapsed(), w);
        options_.progress(buf);
      }
    }
  }
  patience_over_ = false;
  return best;
}

SearchResult Searcher::run() {
  SearchResult result;
  std::optional<Node> found = first_plan();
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
    // Each round may take sixteen times what the first plan took (at least half a second).
    auto better = improve(best.makespan, std::max(options_.patience_s, 16 * stats_.first_plan_s));
    if (better) best = std::move(*better);
  }
  timed_out_ = false;
  result.outcome = SearchOutcome::Solved;
  result.plan = extract(best);
  result.makespan = best.makespan;
  result.stats = stats_;
  result.stats.search_s = elapsed();
  return result;
}

// ---------------------------------------------------------------------------------------------
// Goal agenda: a goal that is a conjunction of many independent parts is planned a few parts at a
// time. Parts are joined by the objects only they mention (a product in one goal atom), and each
// object such parts mention is private to its part; objects in many goal atoms (a table that
// receives hundreds of products) or in none (robots, waypoints) are shared. Each round plans for
// the next parts on the task projected onto them: the actions that mention only shared objects and
// the private objects of these parts (so the parts done before, and those still to come, stay as
// they are), with only the atoms and fluents those actions touch. The rounds' steps are fixed
// once found, and a later step that interferes with them comes epsilon after them; steps that do
// not interfere (another robot's) may run alongside them, so the schedule stays concurrent.
// Each round's search costs what its projection costs, not what the whole task does.

class Agenda {
 public:
  Agenda(const GroundTask& task, const SearchOptions& options, double start)
      : task_(task), options_(options), start_(start) {}

  /// The goal's parts, when the goal is a conjunction of literals with enough independent parts.
  bool prepare(std::size_t min_parts);
  /// Plans part after part; nullopt when a round fails (no plan for the projection, or the time).
  std::optional<SearchResult> run();
  std::size_t parts() const { return part_goals_.size(); }
  const SearchStats& stats() const { return stats_; }
  bool timed_out() const { return timed_out_; }

 private:
  std::vector<std::string> objects_of(const std::string& name) const {  // "(p a b)" -> {a, b}
    std::vector<std::string> out;
    std::size_t i = name.find(' ');
    while (i != std::string::npos && i + 1 < name.size()) {
      std::size_t j = name.find_first_of(" )", i + 1);
      if (j == std::string::npos) j = name.size();
      if (j > i + 1) out.push_back(name.substr(i + 1, j - i - 1));
      i = name[j < name.size() ? j : name.size() - 1] == ' ' ? j : std::string::npos;
    }
    return out;
  }
  double elapsed() const { return cpu_seconds() - start_; }

  const GroundTask& task_;
  SearchOptions options_;
  double start_;
  std::vector<std::vector<const Formula*>> part_goals_;   // goal literals per part
  std::vector<std::vector<std::uint32_t>> part_actions_;  // actions whose private objects are all of this part
  std::vector<std::uint32_t> shared_actions_;             // actions that mention shared objects only
  std::vector<std::uint32_t> action_last_part_;           // per action: its parts span up to this one
  SearchStats stats_;
  bool timed_out_ = false;
};

bool Agenda::prepare(std::size_t min_parts) {
  if (!task_.axioms.empty() || !task_.tils.empty()) return false;
  std::vector<const Formula*> literals;
  if (task_.goal.kind == Formula::Kind::And) {
    for (const auto& c : task_.goal.children) literals.push_back(&c);
  } else {
    literals.push_back(&task_.goal);
  }
  if (literals.size() < min_parts) return false;
  for (const Formula* l : literals)
    if (l->kind != Formula::Kind::Atom && l->kind != Formula::Kind::NotAtom) return false;
  // Objects by how many goal literals mention them.
  std::unordered_map<std::string, std::uint32_t> object_id;
  std::vector<std::uint32_t> goal_count;
  auto id_of = [&](const std::string& o) {
    auto [it, inserted] = object_id.emplace(o, static_cast<std::uint32_t>(goal_count.size()));
    if (inserted) goal_count.push_back(0);
    return it->second;
  };
  std::vector<std::vector<std::uint32_t>> literal_objects(literals.size());
  for (std::size_t i = 0; i < literals.size(); ++i) {
    for (const auto& o : objects_of(task_.atom_names[literals[i]->atom])) literal_objects[i].push_back(id_of(o));
    std::sort(literal_objects[i].begin(), literal_objects[i].end());
    literal_objects[i].erase(std::unique(literal_objects[i].begin(), literal_objects[i].end()),
                             literal_objects[i].end());
    for (auto o : literal_objects[i]) ++goal_count[o];
  }
  // An object is private when at most two goal literals mention it; literals sharing a private
  // object are one part.
  const std::uint32_t kShared = 0xffffffffu;
  std::vector<std::uint32_t> parent(literals.size());
  for (std::size_t i = 0; i < parent.size(); ++i) parent[i] = static_cast<std::uint32_t>(i);
  std::function<std::uint32_t(std::uint32_t)> find = [&](std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::vector<std::uint32_t> first_literal(goal_count.size(), kShared);
  for (std::size_t i = 0; i < literals.size(); ++i)
    for (auto o : literal_objects[i]) {
      if (goal_count[o] > 2) continue;
      if (first_literal[o] == kShared)
        first_literal[o] = static_cast<std::uint32_t>(i);
      else
        parent[find(static_cast<std::uint32_t>(i))] = find(first_literal[o]);
    }
  // Parts in the order of their first literal; a literal without private objects goes last.
  std::vector<std::uint32_t> part_of_root(literals.size(), kShared), object_part(goal_count.size(), kShared);
  std::vector<const Formula*> shared_goals;
  for (std::size_t i = 0; i < literals.size(); ++i) {
    bool has_private = false;
    for (auto o : literal_objects[i]) has_private = has_private || goal_count[o] <= 2;
    if (!has_private) {
      shared_goals.push_back(literals[i]);
      continue;
    }
    std::uint32_t root = find(static_cast<std::uint32_t>(i));
    if (part_of_root[root] == kShared) {
      part_of_root[root] = static_cast<std::uint32_t>(part_goals_.size());
      part_goals_.emplace_back();
    }
    part_goals_[part_of_root[root]].push_back(literals[i]);
    for (auto o : literal_objects[i])
      if (goal_count[o] <= 2) object_part[o] = part_of_root[root];
  }
  if (part_goals_.size() < min_parts) return false;
  for (auto* g : shared_goals) part_goals_.back().push_back(g);
  // Each action by the parts whose private objects it mentions (arguments, atoms, fluents).
  std::vector<std::vector<std::uint32_t>> atom_parts(task_.atom_names.size()), fluent_parts(task_.fluent_names.size());
  auto parts_of_name = [&](const std::string& name, std::vector<std::uint32_t>& out) {
    for (const auto& o : objects_of(name)) {
      auto it = object_id.find(o);
      if (it != object_id.end() && object_part[it->second] != kShared) out.push_back(object_part[it->second]);
    }
  };
  for (std::size_t a = 0; a < task_.atom_names.size(); ++a) parts_of_name(task_.atom_names[a], atom_parts[a]);
  for (std::size_t f = 0; f < task_.fluent_names.size(); ++f) parts_of_name(task_.fluent_names[f], fluent_parts[f]);
  part_actions_.assign(part_goals_.size(), {});
  action_last_part_.assign(task_.actions.size(), kShared);
  std::vector<std::uint32_t> parts;
  for (std::uint32_t a = 0; a < task_.actions.size(); ++a) {
    const GroundAction& act = task_.actions[a];
    parts.clear();
    for (const auto& arg : act.args) {
      auto it = object_id.find(arg);
      if (it != object_id.end() && object_part[it->second] != kShared) parts.push_back(object_part[it->second]);
    }
    for (const Snap* s : {&act.start, &act.end}) {
      for (auto x : s->reads) parts.insert(parts.end(), atom_parts[x].begin(), atom_parts[x].end());
      for (auto x : s->writes) parts.insert(parts.end(), atom_parts[x].begin(), atom_parts[x].end());
      for (auto x : s->fluent_reads) parts.insert(parts.end(), fluent_parts[x].begin(), fluent_parts[x].end());
      for (auto x : s->fluent_writes) parts.insert(parts.end(), fluent_parts[x].begin(), fluent_parts[x].end());
    }
    for (auto x : act.invariant_atoms) parts.insert(parts.end(), atom_parts[x].begin(), atom_parts[x].end());
    std::sort(parts.begin(), parts.end());
    parts.erase(std::unique(parts.begin(), parts.end()), parts.end());
    if (parts.empty()) {
      shared_actions_.push_back(a);
    } else {
      // Usable in a round that plans all its parts: kept with its first part, checked by the last.
      part_actions_[parts.front()].push_back(a);
      action_last_part_[a] = parts.back();
    }
  }
  return true;
}

// The task projected onto some of its actions: their atoms and fluents renumbered densely.
struct Projection {
  GroundTask task;
  std::vector<AtomId> atom_full;  // projected -> full
  std::vector<FluentId> fluent_full;
};

class Projector {
 public:
  explicit Projector(const GroundTask& full)
      : full_(full), atom_map_(full.atom_names.size(), kNone), fluent_map_(full.fluent_names.size(), kNone) {}
  ~Projector() { clear(); }

  Projection project(const std::vector<std::uint32_t>& actions, const std::vector<const Formula*>& goals,
                     const std::vector<bool>& atoms, const std::vector<double>& fluents) {
    p_ = Projection();
    p_.task.actions.reserve(actions.size());
    for (auto a : actions) p_.task.actions.push_back(action(full_.actions[a]));
    p_.task.goal.kind = Formula::Kind::And;
    for (const Formula* g : goals) p_.task.goal.children.push_back(formula(*g));
    for (auto a : p_.atom_full) {
      p_.task.atom_names.push_back(full_.atom_names[a]);
      p_.task.init.push_back(atoms[a]);
    }
    p_.task.derived.assign(p_.atom_full.size(), false);
    for (auto f : p_.fluent_full) {
      p_.task.fluent_names.push_back(full_.fluent_names[f]);
      p_.task.init_fluents.push_back(fluents[f]);
    }
    clear();
    return std::move(p_);
  }

 private:
  static constexpr std::uint32_t kNone = 0xffffffffu;
  void clear() {
    for (auto a : p_.atom_full) atom_map_[a] = kNone;
    for (auto f : p_.fluent_full) fluent_map_[f] = kNone;
  }
  AtomId atom(AtomId a) {
    if (atom_map_[a] == kNone) {
      atom_map_[a] = static_cast<AtomId>(p_.atom_full.size());
      p_.atom_full.push_back(a);
    }
    return atom_map_[a];
  }
  FluentId fluent(FluentId f) {
    if (fluent_map_[f] == kNone) {
      fluent_map_[f] = static_cast<FluentId>(p_.fluent_full.size());
      p_.fluent_full.push_back(f);
    }
    return fluent_map_[f];
  }
  std::vector<AtomId> atoms(const std::vector<AtomId>& v, bool sorted) {
    std::vector<AtomId> out;
    out.reserve(v.size());
    for (auto a : v) out.push_back(atom(a));
    if (sorted) std::sort(out.begin(), out.end());
    return out;
  }
  NumTerm term(const NumTerm& t) {
    NumTerm out = t;
    if (t.kind == NumTerm::Kind::Fluent) out.fluent = fluent(t.fluent);
    for (auto& o : out.operands) o = term(o);
    return out;
  }
  Formula formula(const Formula& f) {
    Formula out;
    out.kind = f.kind;
    out.op = f.op;
    if (f.kind == Formula::Kind::Atom || f.kind == Formula::Kind::NotAtom) out.atom = atom(f.atom);
    if (f.kind == Formula::Kind::Compare) {
      out.lhs = term(f.lhs);
      out.rhs = term(f.rhs);
    }
    for (const auto& c : f.children) out.children.push_back(formula(c));
    return out;
  }
  Snap snap(const Snap& s) {
    Snap out;
    out.condition = formula(s.condition);
    for (const auto& g : s.effects) {
      EffectGroup e;
      e.condition = formula(g.condition);
      e.condition_at_start = g.condition_at_start;
      e.add = atoms(g.add, false);
      e.del = atoms(g.del, false);
      for (const auto& ne : g.numeric) e.numeric.push_back({ne.kind, fluent(ne.fluent), term(ne.value)});
      out.effects.push_back(std::move(e));
    }
    for (const auto& alt : s.relaxed_condition) out.relaxed_condition.push_back(atoms(alt, false));
    out.reads = atoms(s.reads, true);
    out.writes = atoms(s.writes, true);
    for (auto f : s.fluent_reads) out.fluent_reads.push_back(fluent(f));
    for (auto f : s.fluent_writes) out.fluent_writes.push_back(fluent(f));
    std::sort(out.fluent_reads.begin(), out.fluent_reads.end());
    std::sort(out.fluent_writes.begin(), out.fluent_writes.end());
    return out;
  }
  GroundAction action(const GroundAction& a) {
    GroundAction out;
    out.name = a.name;
    out.args = a.args;
    out.durative = a.durative;
    out.start = snap(a.start);
    out.end = snap(a.end);
    out.invariant = formula(a.invariant);
    out.invariant_atoms = atoms(a.invariant_atoms, false);
    for (const auto& [op, t] : a.duration) out.duration.emplace_back(op, term(t));
    out.fixed_duration = a.fixed_duration;
    return out;
  }

  const GroundTask& full_;
  std::vector<std::uint32_t> atom_map_, fluent_map_;
  Projection p_;
};

std::optional<SearchResult> Agenda::run() {
  SearchResult result;
  std::vector<bool> atoms = task_.init;
  std::vector<double> fluents = task_.init_fluents;
  const double ninf = -std::numeric_limits<double>::infinity();
  std::vector<double> atom_read(atoms.size(), ninf), atom_write(atoms.size(), ninf);
  std::vector<double> fluent_read(fluents.size(), ninf), fluent_write(fluents.size(), ninf);
  Projector projector(task_);
  // One part per round: measured on stores of 1,000 products with one to three robots, the
  // fastest and (with release times and list scheduling) the shortest plans; more parts per round
  // made each round's search slower and the plans no shorter.
  const std::size_t per_round = 1;
  double makespan = 0;
  double last_progress = elapsed();
  for (std::size_t lo = 0; lo < part_goals_.size(); lo += per_round) {
    std::size_t hi = std::min(part_goals_.size(), lo + per_round);
    std::vector<std::uint32_t> actions = shared_actions_;
    std::vector<const Formula*> goals;
    for (std::size_t p = lo; p < hi; ++p) {
      for (auto a : part_actions_[p])
        if (action_last_part_[a] < hi) actions.push_back(a);
      goals.insert(goals.end(), part_goals_[p].begin(), part_goals_[p].end());
    }
    Projection proj = projector.project(actions, goals, atoms, fluents);
    Frozen frozen;
    for (auto a : proj.atom_full) {
      frozen.atom_read.push_back(atom_read[a]);
      frozen.atom_write.push_back(atom_write[a]);
    }
    for (auto f : proj.fluent_full) {
      frozen.fluent_read.push_back(fluent_read[f]);
      frozen.fluent_write.push_back(fluent_write[f]);
    }
    SearchOptions sub = options_;
    sub.symmetry = false;  // the projection has few objects of a kind; the whole task's symmetries do not apply
    sub.anytime = false;
    sub.progress = nullptr;
    sub.free_memory = true;
    sub.time_limit_s = options_.time_limit_s - elapsed();
    if (sub.time_limit_s <= 0) {
      timed_out_ = true;
      return std::nullopt;
    }
    stats_.agenda_parts = part_goals_.size();
    stats_.agenda_parts_planned = lo;
    Searcher searcher(proj.task, sub, &frozen);
    auto found = searcher.first_plan();
    const SearchStats& st = searcher.stats();
    stats_.expanded += st.expanded;
    stats_.evaluated += st.evaluated;
    stats_.generated += st.generated;
    if (!found) {
      timed_out_ = searcher.timed_out();
      return std::nullopt;
    }
    for (const StepRecord* r : searcher.steps_of(*found)) {
      const Snap& s = *r->snap;
      for (auto a : s.reads) atom_read[proj.atom_full[a]] = std::max(atom_read[proj.atom_full[a]], r->time);
      for (auto a : s.writes) atom_write[proj.atom_full[a]] = std::max(atom_write[proj.atom_full[a]], r->time);
      for (auto f : s.fluent_reads)
        fluent_read[proj.fluent_full[f]] = std::max(fluent_read[proj.fluent_full[f]], r->time);
      for (auto f : s.fluent_writes)
        fluent_write[proj.fluent_full[f]] = std::max(fluent_write[proj.fluent_full[f]], r->time);
    }
    for (std::size_t a = 0; a < proj.atom_full.size(); ++a) atoms[proj.atom_full[a]] = found->atoms[a];
    for (std::size_t f = 0; f < proj.fluent_full.size(); ++f) fluents[proj.fluent_full[f]] = found->fluents[f];
    Plan part = searcher.extract(*found);
    for (auto& step : part.steps) {
      makespan = std::max(makespan, step.time + step.duration);
      result.plan.steps.push_back(std::move(step));
    }
    if (options_.progress && elapsed() - last_progress >= 1.0) {
      last_progress = elapsed();
      char buf[160];
      std::snprintf(buf, sizeof buf, "goal agenda: %zu of %zu parts after %.1f s, makespan %.3f", hi,
                    part_goals_.size(), elapsed(), makespan);
      options_.progress(buf);
    }
  }
  std::stable_sort(result.plan.steps.begin(), result.plan.steps.end(),
                   [](const PlanStep& a, const PlanStep& b) { return a.time < b.time; });
  result.outcome = SearchOutcome::Solved;
  result.makespan = makespan;
  stats_.agenda_parts_planned = part_goals_.size();
  result.stats = stats_;
  return result;
}

}  // namespace

void request_stop() { g_stop_requested.store(true); }

double makespan_lower_bound(const GroundTask& task, double epsilon) {
  RelaxedPlanHeuristic h(task, epsilon);
  if (!h.durations_static() || !task.tils.empty()) return 0;
  h.set_temporal(true);
  std::vector<bool> atoms = task.init;
  apply_axioms(task, atoms, task.init_fluents);
  if (h.evaluate(atoms, task.init_fluents, {}, 0, 0, nullptr) == RelaxedPlanHeuristic::kDeadEnd) return 0;
  // The relaxation puts the first step epsilon after the start; a plan may start at 0.
  return std::max(0.0, h.goal_time() - epsilon);
}

SearchResult search(const GroundTask& task, const SearchOptions& options) {
  const double start = cpu_seconds();
  double bound = std::max(makespan_lower_bound(task, options.epsilon), options.known_bound);
  // Many independent goals: part after part first (see Agenda); the whole task's search if that fails.
  SearchStats agenda_stats;
  if (options.agenda) {
    Agenda agenda(task, options, start);
    if (agenda.prepare(kAgendaMinParts)) {
      auto r = agenda.run();
      agenda_stats = agenda.stats();
      if (r || agenda.timed_out()) {
        SearchResult result = r ? std::move(*r) : SearchResult{};
        if (!r) {
          result.outcome = SearchOutcome::TimedOut;
          result.stats = agenda_stats;
        }
        result.stats.search_s = cpu_seconds() - start;
        if (r) {
          result.stats.first_plan_s = result.stats.search_s;
          result.stats.plans_found = 1;
          if (options.progress) {
            char buf[120];
            std::snprintf(buf, sizeof buf, "plan found: makespan %.3f after %.2f s", r->makespan,
                          result.stats.first_plan_s);
            options.progress(buf);
          }
        }
        if (r) {
          // Parts planned alone may route an agent through a place the next part did not need.
          ShortcutStats shortened;
          // The shortening may take a third of what is left: the plan it would shorten is valid already.
          const double shortening_deadline =
              cpu_seconds() + std::max(0.0, options.time_limit_s - (cpu_seconds() - start)) / 3;
          auto out_of_time = [&] {
            return g_stop_requested.load(std::memory_order_relaxed) || cpu_seconds() > shortening_deadline;
          };
          if (auto shorter = shortcut_plan(task, result.plan, options.epsilon, out_of_time, &shortened)) {
            if (options.progress) {
              char buf[160];
              std::snprintf(buf, sizeof buf, "shortened: makespan %.3f after %.2f s (%zu moves merged)",
                            shorter->makespan(), cpu_seconds() - start, shortened.merged);
              options.progress(buf);
            }
            result.unshortened = std::move(result.plan);
            result.plan = std::move(*shorter);
            result.makespan = result.plan.makespan();
          }
        }
        result.makespan_bound = std::min(bound, result.makespan > 0 ? result.makespan : bound);
        // Improvement from scratch, when the task is small enough that it may beat the agenda's plan
        // (on thousands of actions it finds nothing in its patience, and the symmetries' set-up
        // alone takes long); a round gives up after twice what the agenda took.
        double left = options.time_limit_s - (cpu_seconds() - start);
        // The gap is closed when the plan is within the epsilon separations its steps need (the
        // bound has none): nothing shorter is worth the search.
        const double separations = 2 * options.epsilon * static_cast<double>(result.plan.steps.size());
        if (r && options.anytime && task.actions.size() <= kImproveAfterAgendaMaxActions && left > 0 &&
            result.makespan > result.makespan_bound + std::max(options.epsilon / 2, separations)) {
          SearchOptions rest = options;
          rest.time_limit_s = left;
          Searcher s(task, rest);
          s.stop_improving_at(result.makespan_bound);
          auto better = s.improve(result.makespan, std::max(options.patience_s, 2 * result.stats.first_plan_s));
          if (better) {
            result.plan = s.extract(*better);
            result.makespan = better->makespan;
            result.unshortened.reset();
          }
          result.stats.plans_found += s.stats().plans_found;
          result.stats.expanded += s.stats().expanded;
          result.stats.evaluated += s.stats().evaluated;
          result.stats.generated += s.stats().generated;
          result.stats.search_s = cpu_seconds() - start;
        }
        return result;
      }
    }
  }
  SearchOptions rest = options;
  const double offset = cpu_seconds() - start;
  rest.time_limit_s = std::max(0.0, options.time_limit_s - offset);
  Searcher s(task, rest);
  s.stop_improving_at(bound);
  SearchResult result = s.run();
  if (result.outcome == SearchOutcome::Solved) result.stats.first_plan_s += offset;
  result.stats.expanded += agenda_stats.expanded;
  result.stats.evaluated += agenda_stats.evaluated;
  result.stats.generated += agenda_stats.generated;
  result.stats.search_s = cpu_seconds() - start;
  result.makespan_bound = result.outcome == SearchOutcome::Solved ? std::min(bound, result.makespan) : bound;
  return result;
}

}  // namespace restock::planner
