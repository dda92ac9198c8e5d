#include "planner/search/shortcut.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <tuple>
#include <unordered_map>
#include <vector>

#include "planner/formula.h"

namespace restock::planner {

namespace {

// A transition: a durative action of fixed duration whose start needs positive atoms and deletes
// some, whose end adds others, and that has no other condition or effect (a move).
struct Transition {
  std::vector<AtomId> pre, del, add;
  double duration = 0;
};

bool positive_atoms(const Formula& f, std::vector<AtomId>& out) {
  switch (f.kind) {
    case Formula::Kind::True: return true;
    case Formula::Kind::Atom: out.push_back(f.atom); return true;
    case Formula::Kind::And:
      for (const auto& c : f.children)
        if (!positive_atoms(c, out)) return false;
      return true;
    default: return false;
  }
}

std::optional<Transition> transition_of(const GroundAction& a) {
  if (!a.durative || a.duration.size() != 1 || a.duration[0].first != pddl::CompareOp::Eq ||
      a.duration[0].second.kind != NumTerm::Kind::Const)
    return std::nullopt;
  if (a.invariant.kind != Formula::Kind::True || a.end.condition.kind != Formula::Kind::True) return std::nullopt;
  Transition t;
  t.duration = a.duration[0].second.value;
  if (!positive_atoms(a.start.condition, t.pre)) return std::nullopt;
  for (const auto& g : a.start.effects) {
    if (g.condition.kind != Formula::Kind::True || !g.add.empty() || !g.numeric.empty()) return std::nullopt;
    t.del.insert(t.del.end(), g.del.begin(), g.del.end());
  }
  for (const auto& g : a.end.effects) {
    if (g.condition.kind != Formula::Kind::True || !g.del.empty() || !g.numeric.empty()) return std::nullopt;
    t.add.insert(t.add.end(), g.add.begin(), g.add.end());
  }
  for (auto* v : {&t.pre, &t.del, &t.add}) {
    std::sort(v->begin(), v->end());
    v->erase(std::unique(v->begin(), v->end()), v->end());
  }
  if (t.del.empty() || t.add.empty()) return std::nullopt;
  return t;
}

using Signature = std::tuple<std::vector<AtomId>, std::vector<AtomId>, std::vector<AtomId>>;

struct SnapItem {
  std::size_t step;
  bool end;
  bool alive = true;
};

struct StepItem {
  std::uint32_t action;
  double duration;  // as planned (an action's end may stretch; then the plan is left as it is)
  std::size_t start_pos = 0, end_pos = 0;
  bool alive = true;
};

class Shortener {
 public:
  Shortener(const GroundTask& task, double epsilon, const std::function<bool()>& out_of_time)
      : task_(task), eps_(epsilon), out_of_time_(out_of_time) {}

  std::optional<Plan> run(const Plan& plan, ShortcutStats* stats) {
    if (!task_.tils.empty() || !read(plan)) return std::nullopt;
    index_transitions();
    std::size_t merged = merge();
    if (stats) stats->merged = merged;
    auto times = schedule();
    if (!times || !executes(*times)) return std::nullopt;
    Plan out;
    for (std::size_t i = 0; i < steps_.size(); ++i) {
      const StepItem& s = steps_[i];
      if (!s.alive) continue;
      const GroundAction& a = task_.actions[s.action];
      PlanStep ps;
      ps.time = (*times)[s.start_pos];
      ps.action = a.name;
      ps.args = a.args;
      ps.duration = a.durative ? s.duration : 0;
      out.steps.push_back(std::move(ps));
    }
    std::stable_sort(out.steps.begin(), out.steps.end(),
                     [](const PlanStep& x, const PlanStep& y) { return x.time < y.time; });
    if (!(out.makespan() < plan.makespan() - eps_ / 2)) return std::nullopt;
    return out;
  }

 private:
  double on_grid(double t) const {
    double k = std::ceil(t / eps_ - 1e-6);
    return k <= 0 ? 0.0 : k * eps_;
  }
  double grid_duration(double d) const { return std::max(eps_, std::round(d / eps_) * eps_); }

  bool read(const Plan& plan) {
    std::unordered_map<std::string, std::uint32_t> by_label;
    for (std::uint32_t a = 0; a < task_.actions.size(); ++a) by_label.emplace(task_.actions[a].label(), a);
    std::vector<std::tuple<double, int, std::size_t, bool>> order;  // time, start before end, step, end
    for (const auto& ps : plan.steps) {
      GroundAction probe;
      probe.name = ps.action;
      probe.args = ps.args;
      auto it = by_label.find(probe.label());
      if (it == by_label.end()) return false;
      const GroundAction& a = task_.actions[it->second];
      // Only fixed durations: an end that may stretch would need the search's own network.
      if (a.durative && !(a.duration.size() == 1 && a.duration[0].first == pddl::CompareOp::Eq)) return false;
      steps_.push_back({it->second, ps.duration});
      order.emplace_back(ps.time, 0, steps_.size() - 1, false);
      if (a.durative) order.emplace_back(ps.time + ps.duration, 1, steps_.size() - 1, true);
    }
    std::stable_sort(order.begin(), order.end(), [](const auto& x, const auto& y) {
      return std::get<0>(x) != std::get<0>(y) ? std::get<0>(x) < std::get<0>(y) : std::get<1>(x) < std::get<1>(y);
    });
    for (const auto& [time, kind, step, end] : order) {
      (end ? steps_[step].end_pos : steps_[step].start_pos) = snaps_.size();
      snaps_.push_back({step, end});
    }
    for (auto& s : steps_)
      if (!task_.actions[s.action].durative) s.end_pos = s.start_pos;
    touches_.assign(task_.atom_names.size(), {});
    for (std::size_t p = 0; p < snaps_.size(); ++p) {
      const Snap& sn = snap_of(p);
      for (auto a : sn.reads) touches_[a].push_back(p);
      for (auto a : sn.writes) touches_[a].push_back(p);
    }
    for (auto& t : touches_) {
      std::sort(t.begin(), t.end());
      t.erase(std::unique(t.begin(), t.end()), t.end());
    }
    return true;
  }

  const Snap& snap_of(std::size_t pos) const {
    const GroundAction& a = task_.actions[steps_[snaps_[pos].step].action];
    return snaps_[pos].end ? a.end : a.start;
  }

  void index_transitions() {
    for (std::uint32_t a = 0; a < task_.actions.size(); ++a) {
      auto t = transition_of(task_.actions[a]);
      if (!t) continue;
      Signature key{t->pre, t->del, t->add};
      auto it = by_signature_.find(key);
      if (it == by_signature_.end() || t->duration < task_.actions[it->second].duration[0].second.value)
        by_signature_[key] = a;
      transitions_.emplace(a, std::move(*t));
    }
  }

  /// The first living snap after `pos` that reads or writes `atom`; npos when none.
  std::size_t next_touch(AtomId atom, std::size_t pos) const {
    const auto& list = touches_[atom];
    for (auto it = std::upper_bound(list.begin(), list.end(), pos); it != list.end(); ++it)
      if (snaps_[*it].alive) return *it;
    return std::string::npos;
  }

  std::size_t merge() {
    std::size_t merged = 0;
    for (std::size_t pos = 0; pos < snaps_.size(); ++pos) {
      if (!snaps_[pos].alive || snaps_[pos].end) continue;
      StepItem& first = steps_[snaps_[pos].step];
      while (true) {
        auto t1 = transitions_.find(first.action);
        if (t1 == transitions_.end()) break;
        // The next step to touch what this one adds must be a transition that needs and deletes
        // exactly that.
        std::size_t q = std::string::npos;
        for (auto a : t1->second.add) q = std::min(q, next_touch(a, first.end_pos));
        if (q == std::string::npos || snaps_[q].end) break;
        StepItem& second = steps_[snaps_[q].step];
        auto t2 = transitions_.find(second.action);
        if (t2 == transitions_.end() || t2->second.pre != t1->second.add || t2->second.del != t1->second.add) break;
        auto b = by_signature_.find(Signature{t1->second.pre, t1->second.del, t2->second.add});
        if (b == by_signature_.end()) break;
        double shorter = grid_duration(transitions_.at(b->second).duration);
        if (!(shorter < first.duration + second.duration - eps_ / 2)) break;
        snaps_[first.end_pos].alive = false;
        snaps_[second.start_pos].alive = false;
        first.action = b->second;
        first.duration = shorter;
        first.end_pos = second.end_pos;
        snaps_[second.end_pos].step = snaps_[pos].step;
        second.alive = false;
        ++merged;
      }
    }
    return merged;
  }

  /// Times for the living snaps, each as early as the snaps before it that it interferes with
  /// allow (epsilon after them), every end its duration after its start; nullopt if it cannot settle.
  std::optional<std::vector<double>> schedule() const {
    const double ninf = -std::numeric_limits<double>::infinity();
    std::vector<double> lower(snaps_.size(), 0.0), times(snaps_.size(), 0.0);
    // A round settles every end it finds too early; a later one may then come too early in turn
    // (1,000 products, three robots: 47 rounds; 10,000 and two robots: 86).
    for (int round = 0; round < 1000 && !(out_of_time_ && out_of_time_()); ++round) {
      std::vector<double> atom_read(task_.atom_names.size(), ninf), atom_write(task_.atom_names.size(), ninf);
      std::vector<double> fluent_read(task_.fluent_names.size(), ninf), fluent_write(task_.fluent_names.size(), ninf);
      bool settled = true;
      for (std::size_t p = 0; p < snaps_.size(); ++p) {
        if (!snaps_[p].alive) continue;
        const Snap& sn = snap_of(p);
        const StepItem& st = steps_[snaps_[p].step];
        double t = lower[p];
        for (auto a : sn.reads) t = std::max(t, atom_write[a] + eps_);
        for (auto a : sn.writes) t = std::max(t, std::max(atom_read[a], atom_write[a]) + eps_);
        for (auto f : sn.fluent_reads) t = std::max(t, fluent_write[f] + eps_);
        for (auto f : sn.fluent_writes) t = std::max(t, std::max(fluent_read[f], fluent_write[f]) + eps_);
        t = on_grid(t);
        if (snaps_[p].end) {
          double due = times[st.start_pos] + st.duration;
          if (t > due + 1e-9) {
            // The end cannot come this early: start later and schedule again.
            lower[st.start_pos] = std::max(lower[st.start_pos], t - st.duration);
            settled = false;
          }
          t = due;
        }
        times[p] = t;
        for (auto a : sn.reads) atom_read[a] = std::max(atom_read[a], t);
        for (auto a : sn.writes) atom_write[a] = std::max(atom_write[a], t);
        for (auto f : sn.fluent_reads) fluent_read[f] = std::max(fluent_read[f], t);
        for (auto f : sn.fluent_writes) fluent_write[f] = std::max(fluent_write[f], t);
      }
      if (settled) return times;
    }
    return std::nullopt;
  }

  /// The living snaps in time order, against the ground task: conditions, invariants, goal.
  bool executes(const std::vector<double>& times) const {
    std::vector<std::size_t> order;
    for (std::size_t p = 0; p < snaps_.size(); ++p)
      if (snaps_[p].alive) order.push_back(p);
    std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return times[x] < times[y]; });
    std::vector<bool> atoms = task_.init;
    std::vector<double> fluents = task_.init_fluents;
    apply_axioms(task_, atoms, fluents);
    std::map<std::size_t, std::vector<bool>> fired;  // step -> end groups decided at its start
    std::vector<std::size_t> open;
    for (std::size_t p : order) {
      const StepItem& st = steps_[snaps_[p].step];
      const GroundAction& a = task_.actions[st.action];
      const Snap& sn = snap_of(p);
      StateView view{atoms, fluents, st.duration};
      if (!holds(sn.condition, view)) return false;
      if (!snaps_[p].end && a.durative) {
        // Durations are on the epsilon grid, as the search plans them and the validator allows.
        for (const auto& [op, term] : a.duration) {
          double v = evaluate(term, view), slack = eps_ / 2 + 1e-9;
          if (std::isnan(v)) return false;
          if (op == pddl::CompareOp::Eq && std::fabs(st.duration - v) > slack) return false;
          if ((op == pddl::CompareOp::Ge || op == pddl::CompareOp::Gt) && st.duration < v - slack) return false;
          if ((op == pddl::CompareOp::Le || op == pddl::CompareOp::Lt) && st.duration > v + slack) return false;
        }
        auto& f = fired[snaps_[p].step];
        for (const auto& g : a.end.effects) f.push_back(g.condition_at_start && holds(g.condition, view));
      }
      std::vector<AtomId> adds, dels;
      std::vector<std::pair<FluentId, double>> assigned;
      for (std::size_t gi = 0; gi < sn.effects.size(); ++gi) {
        const EffectGroup& g = sn.effects[gi];
        bool on = g.condition_at_start && snaps_[p].end ? fired[snaps_[p].step][gi] : holds(g.condition, view);
        if (!on) continue;
        dels.insert(dels.end(), g.del.begin(), g.del.end());
        adds.insert(adds.end(), g.add.begin(), g.add.end());
        for (const auto& ne : g.numeric) {
          double r = numeric_effect(ne.kind, fluents[ne.fluent], evaluate(ne.value, view));
          if (std::isnan(r)) return false;
          assigned.emplace_back(ne.fluent, r);
        }
      }
      for (auto d : dels) atoms[d] = false;
      for (auto x : adds) atoms[x] = true;
      for (const auto& [f, v] : assigned) fluents[f] = v;
      apply_axioms(task_, atoms, fluents);
      if (a.durative) {
        if (snaps_[p].end)
          open.erase(std::remove(open.begin(), open.end(), snaps_[p].step), open.end());
        else
          open.push_back(snaps_[p].step);
      }
      for (std::size_t s : open) {
        const GroundAction& o = task_.actions[steps_[s].action];
        if (o.invariant.kind != Formula::Kind::True &&
            !holds(o.invariant, StateView{atoms, fluents, steps_[s].duration}))
          return false;
      }
    }
    return open.empty() && holds(task_.goal, StateView{atoms, fluents});
  }

  const GroundTask& task_;
  double eps_;
  const std::function<bool()>& out_of_time_;
  std::vector<StepItem> steps_;
  std::vector<SnapItem> snaps_;
  std::vector<std::vector<std::size_t>> touches_;  // per atom: snap positions reading or writing it
  std::map<Signature, std::uint32_t> by_signature_;
  std::unordered_map<std::uint32_t, Transition> transitions_;
};

}  // namespace

std::optional<Plan> shortcut_plan(const GroundTask& task, const Plan& plan, double epsilon,
                                  const std::function<bool()>& out_of_time, ShortcutStats* stats) {
  return Shortener(task, epsilon, out_of_time).run(plan, stats);
}

}  // namespace restock::planner
