// The temporal relaxed planning graph heuristic over snap actions (the start and end of each
// durative action), as CRIKEY and POPF use it: delete effects and negative conditions are relaxed
// away; an end snap needs its start and comes its duration later; actions already running end
// when their remaining duration has passed; timed literals happen at their time.
//
// Numeric conditions that are linear comparisons (conjuncts of a snap's condition, its invariant
// or the goal) are facts of the relaxation too. Each fluent has an interval of the values it may
// take, from its value in the state; an effect reached widens it as if applied any number of
// times (an increase by a positive amount makes the upper end infinite), and a comparison is
// reached when some point of the intervals satisfies it. The relaxed plan then repeats an
// achiever of a comparison as often as the change it makes per application requires (as in
// Metric-FF). Other numeric conditions count as true.
//
// Facts are reached in order of their earliest time (a generalised Dijkstra over the snaps). The
// relaxed plan takes for each fact the achiever that could happen earliest once the work already
// given to the locks it holds is counted (an agent busy with other relaxed work is later), so with
// several agents it spreads the work and its helpful snaps start all of them. The heuristic value
// is the number of snaps in that plan. A second mode is FF's layered planning graph with earliest
// achievers (durations ignored).
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "planner/task.h"

namespace restock::planner {

class RelaxedPlanHeuristic {
 public:
  RelaxedPlanHeuristic(const GroundTask& task, double epsilon);

  static constexpr int kDeadEnd = std::numeric_limits<int>::max();
  static constexpr std::uint32_t kAxiomSnap = 0xffffffffu;  // units of derived predicates

  struct RunningAction {
    std::uint32_t action;
    double remaining;  // time until its end may happen, from now
  };

  /// The number of snaps in a relaxed plan from this state (kDeadEnd when the goal is relaxed
  /// unreachable). `now` is the time of the state (for timed literals). `helpful` receives the
  /// snaps (2*action + 0 start / 1 end) of the relaxed plan that are applicable now.
  int evaluate(const std::vector<bool>& atoms, const std::vector<double>& fluents,
               const std::vector<RunningAction>& open, std::size_t next_til, double now,
               std::vector<std::uint32_t>* helpful);

  /// The time the last evaluated state still needs, from now: the later of the relaxation's
  /// earliest goal time and the busiest lock's work in the relaxed plan.
  double remaining_time() const { return estimate_; }
  /// The earliest time, from now, at which the relaxation reaches the goal (and every running
  /// action's end) in the last temporal evaluation: a lower bound on what any plan from the state
  /// takes, when every duration is known without the state (durations_static()).
  double goal_time() const { return goal_time_; }
  bool durations_static() const { return durations_static_; }
  /// Temporal (the default): facts by earliest time, work spread over locks. Otherwise layers as
  /// in FF's planning graph (each snap one step, durations ignored), earliest achievers only.
  void set_temporal(bool on) { temporal_ = on; }
  bool temporal() const { return temporal_; }
  /// Per atom: the time (absolute, as `now`) from which a fact of the state is there, when steps
  /// fixed before the search wrote it late (empty: every fact of the state is there now).
  void set_release(std::vector<double> release) { release_ = std::move(release); }
  /// Whether some action holds a lock (then remaining_time() sees agents' work).
  bool has_locks() const { return has_locks_; }

 private:
  struct Unit {
    std::uint32_t snap;              // 2*action + (0 start, 1 end); TILs: 2*actions + til; axioms kAxiomSnap
    std::vector<std::uint32_t> pre;  // relaxed facts needed
    std::vector<std::uint32_t> add;  // relaxed facts added
    const std::vector<NumericEffect>* numeric = nullptr;  // its effect group's numeric effects
  };
  // The range of each numeric effect's value (fluents that change taken as unbounded), per unit.
  std::vector<std::vector<std::pair<double, double>>> amounts_;
  // Lists per index in one array (compressed rows: row i is data[start[i], start[i + 1])), for
  // the exploration's inner loops, which a vector per unit or fact sent to memory on every step.
  struct Rows {
    struct Span {
      const std::uint32_t *b, *e;
      const std::uint32_t* begin() const { return b; }
      const std::uint32_t* end() const { return e; }
    };
    std::vector<std::uint32_t> start, data;
    template <class Lists>
    void assign(const Lists& lists);
    Span row(std::size_t i) const { return {data.data() + start[i], data.data() + start[i + 1]}; }
  };
  // A numeric condition as sum(weight * fluent) + constant OP 0, OP one of >=, >, =.
  struct Linear {
    std::vector<std::pair<FluentId, double>> terms;
    double constant = 0;
    pddl::CompareOp op = pddl::CompareOp::Ge;
  };
  struct Interval {
    double lo, hi;  // lo > hi: undefined
  };
  void explore(const std::vector<bool>& atoms, const std::vector<double>& fluents,
               const std::vector<RunningAction>& open, std::size_t next_til, double now);
  void reset(std::size_t next_til);  // the exploration state, before any fact is reached
  void explore_layers(const std::vector<bool>& atoms, const std::vector<double>& fluents,
                      const std::vector<RunningAction>& open, std::size_t next_til);
  // Numeric conditions: the facts of those the fluents satisfy now (and the intervals reset to them).
  void reset_numeric(const std::vector<double>& fluents, std::vector<std::uint32_t>& now_facts);
  // Widens the intervals by a unit's numeric effects; `reached` gets the conditions that then hold.
  void apply_numeric(std::uint32_t u, std::vector<std::uint32_t>& reached);
  bool relaxed_holds(const Linear& c) const;
  // How much one application of action a lowers numeric condition c's form (0 if it does not).
  double used_up(std::uint32_t a, std::uint32_t c, const std::vector<bool>& atoms,
                 const std::vector<double>& fluents) const;
  // How often the relaxed plan applies a unit to make numeric condition `c` hold, and which unit.
  std::pair<int, std::uint32_t> numeric_achiever(std::uint32_t c, const std::vector<bool>& atoms,
                                                 const std::vector<double>& fluents) const;
  double unit_time(std::uint32_t u, const std::vector<double>& fluents);
  int choose_achiever(std::uint32_t f) const;

  const GroundTask& task_;
  double epsilon_;
  double tick_scale_;
  std::size_t atoms_ = 0, facts_ = 0;  // facts = atoms + started(a) + ended(a)
  std::vector<Unit> units_;
  Rows needing_, pres_, adds_;            // per fact, the units needing it; units' pre and add
  std::vector<std::uint32_t> til_units_;  // units of timed literals
  std::vector<std::uint32_t> unit_snap_;  // units_[u].snap
  std::vector<std::vector<std::uint32_t>> goal_alternatives_;
  // Numeric conditions: fact numeric_base_ + i is numeric_[i].
  std::size_t numeric_base_ = 0;
  std::vector<Linear> numeric_;
  std::vector<std::vector<std::uint32_t>> conditions_reading_;  // fluent -> numeric conditions
  std::vector<std::vector<std::uint32_t>> numeric_units_;       // numeric condition -> units changing its fluents
  std::vector<Interval> box_;                                   // per fluent, during an exploration
  std::vector<double> extra_need_;       // per numeric condition, in an extraction: what repeated users use up
  std::vector<int> repeats_;             // per action, in an extraction: how often the relaxed plan applies it
  std::vector<double> static_duration_;  // per action: its shortest duration, NaN when state-dependent
  std::vector<double> duration_;         // per action: the shortest duration last seen
  std::vector<std::vector<std::uint32_t>> locks_;  // per action
  std::uint32_t locks_count_ = 0;
  std::vector<std::vector<std::uint32_t>> units_adding_;  // fact -> units
  std::vector<bool> balanced_;                            // per fact: achievers to choose among by load
  // Exploration state.
  std::vector<double> time_;   // per fact; +inf unreached
  std::vector<int> achiever_;  // per fact: unit, -1 for facts of the state
  std::vector<std::uint32_t> missing_;
  std::vector<bool> added_by_actions_;     // per atom: some action adds it
  std::vector<double> deadline_;           // per fact: when a timed literal deletes it for good, from now
  std::vector<double> running_remaining_;  // per action: remaining time when running, else NaN
  // A monotone priority queue on integer keys (a radix heap): the facts to process, by time.
  class RadixQueue {
   public:
    void push(std::uint64_t key, std::uint32_t value);
    std::uint32_t pop();  // one with the least key
    bool empty() const { return size_ == 0; }
    void clear();

   private:
    std::size_t bucket(std::uint64_t key) const;
    std::vector<std::pair<std::uint64_t, std::uint32_t>> buckets_[65];
    std::uint64_t last_ = 0;
    std::size_t size_ = 0;
    std::size_t head_ = 0;  // bucket 0 is taken from the front
  };
  std::uint64_t tick(double t) const;

  RadixQueue queue_;
  std::vector<bool> done_;
  std::vector<std::uint32_t> scratch_;
  std::vector<double> unit_time_;                          // per unit; +inf unreached
  std::vector<std::pair<double, std::uint32_t>> heap_;     // (time, fact), latest first
  std::vector<std::vector<std::uint32_t>> layer_buckets_;  // layered mode: facts to achieve, per layer
  std::vector<double> load_;                               // per lock: work given to it in the relaxed plan
  std::vector<bool> loaded_;                               // per action: its work is counted
  std::vector<bool> marked_, used_;
  std::vector<double> release_;
  double now_ = 0;
  double estimate_ = 0;
  double goal_time_ = 0;
  bool durations_static_ = true;
  bool has_locks_ = false;
  bool temporal_ = true;
};

}  // namespace restock::planner
