// Interchangeable objects, for pruning symmetric successors.
//
// Two objects of the same declared type are interchangeable when swapping them maps the task onto
// itself: the initial state, the goal, the ground actions, the axioms and the timed literals (a
// store's sixteen full bottles of milk). A node whose partial plan has touched neither of them is
// then mapped onto itself as well, state and schedule alike, so of two successors that differ only
// in which of the two they use, either one leads to the same plans up to renaming. The search
// expands only the one using the first untouched object of its group: exact, nothing reachable
// and no makespan is lost, and where many objects wait in the same situation (products on the
// stock table) the branching falls from one successor per object to one per group.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "planner/task.h"

namespace restock::planner {

class ObjectSymmetry {
 public:
  ObjectSymmetry() = default;  // none
  /// The groups of `task`; none when `out_of_time` (may be empty) says so during the set-up.
  explicit ObjectSymmetry(const GroundTask& task, const std::function<bool()>& out_of_time = {});
  /// The set-up ran out of its time and found nothing.
  bool gave_up() const { return gave_up_; }

  /// Bitset over the objects that are in a group: which ones the partial plan has touched.
  using Touched = std::vector<std::uint64_t>;

  bool empty() const { return group_slots_.empty(); }
  /// The groups of interchangeable objects found (each of two or more), by name.
  std::vector<std::vector<std::string>> groups() const;

  Touched untouched() const { return Touched((names_.size() + 63) / 64, 0); }
  /// Marks the grouped objects an action (either snap) or a timed literal mentions.
  void touch_action(std::uint32_t action, Touched& touched) const {
    if (!empty()) touch(action_slots_[action], touched);
  }
  void touch_til(std::uint32_t til, Touched& touched) const {
    if (!empty()) touch(til_slots_[til], touched);
  }
  /// Whether starting `action` is symmetric to starting one that uses an earlier untouched object of
  /// the same group instead (that one is kept).
  bool redundant(std::uint32_t action, const Touched& touched) const;
  /// Equal for two actions exactly when they are the same up to untouched objects of a group (each
  /// the only one of its group the action mentions): the same up to a symmetry of the node.
  std::uint64_t orbit_key(std::uint32_t action, const Touched& touched) const;

 private:
  static void touch(const std::vector<std::uint32_t>& slots, Touched& touched) {
    for (auto s : slots) touched[s >> 6] |= 1ULL << (s & 63);
  }
  static bool is_touched(std::uint32_t slot, const Touched& touched) { return touched[slot >> 6] >> (slot & 63) & 1; }

  std::vector<std::string> names_;                       // per slot
  std::vector<std::uint32_t> group_of_;                  // per slot
  std::vector<std::vector<std::uint32_t>> group_slots_;  // per group, in order
  bool gave_up_ = false;
  std::vector<std::vector<std::uint32_t>> action_slots_;  // per action: slots it mentions, sorted
  std::vector<std::vector<std::uint32_t>> til_slots_;     // per timed literal
  struct Arg {
    std::uint64_t code;  // the object (its name's hash)
    std::int64_t slot;   // its slot when it is grouped and the only one of its group the action mentions, else -1
  };
  std::vector<std::uint64_t> action_name_;     // per action: its name's hash
  std::vector<std::vector<Arg>> action_args_;  // per action
};

}  // namespace restock::planner
