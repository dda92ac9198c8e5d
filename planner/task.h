// A ground temporal planning task: what the grounder produces from a PDDL domain and problem, and
// what the search and the heuristics work on. Atoms and fluents are numbered densely.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "planner/pddl/ast.h"

namespace restock::planner {

using AtomId = std::uint32_t;
using FluentId = std::uint32_t;

/// A ground numeric expression.
struct NumTerm {
  enum class Kind : std::uint8_t { Const, Fluent, Duration, Add, Sub, Mul, Div, Neg };
  Kind kind = Kind::Const;
  double value = 0;
  FluentId fluent = 0;
  std::vector<NumTerm> operands;
};

/// A ground condition, simplified against what never changes (static atoms, equality).
struct Formula {
  enum class Kind : std::uint8_t { True, False, Atom, NotAtom, And, Or, Compare };
  Kind kind = Kind::True;
  AtomId atom = 0;
  std::vector<Formula> children;
  pddl::CompareOp op = pddl::CompareOp::Eq;
  NumTerm lhs, rhs;
};

struct NumericEffect {
  enum class Kind : std::uint8_t { Assign, Increase, Decrease, ScaleUp, ScaleDown };
  Kind kind = Kind::Assign;
  FluentId fluent = 0;
  NumTerm value;
};

/// Effects that happen together when `condition` holds before the happening.
struct EffectGroup {
  Formula condition;                // True when unconditional
  bool condition_at_start = false;  // an end effect whose condition is judged at the start
  std::vector<AtomId> add, del;
  std::vector<NumericEffect> numeric;
};

/// One instantaneous part of an action: the start or the end of a durative action, or an
/// instantaneous action.
struct Snap {
  Formula condition;
  std::vector<EffectGroup> effects;
  // For the relaxation: the condition as alternatives of positive atoms (negations, numeric
  // comparisons and universally quantified parts over-approximated as true).
  std::vector<std::vector<AtomId>> relaxed_condition;
  // What the snap reads and writes, for ordering interfering steps.
  std::vector<AtomId> reads;
  std::vector<AtomId> writes;
  std::vector<FluentId> fluent_reads, fluent_writes;
};

struct DurationBound {
  double min = 0, max = std::numeric_limits<double>::infinity();
};

struct GroundAction {
  std::string name;
  std::vector<std::string> args;
  bool durative = false;
  Snap start, end;                      // instantaneous actions use start only
  Formula invariant;                    // over all
  std::vector<AtomId> invariant_atoms;  // positive atoms the invariant needs (protected while open)
  // Duration constraints, evaluated in the state at start.
  std::vector<std::pair<pddl::CompareOp, NumTerm>> duration;
  // ?duration appears in a condition or effect: the duration is fixed when the action starts.
  // Otherwise it may stretch within its bounds to fit what happens meanwhile.
  bool fixed_duration = false;
  std::string label() const;  // "(move robot1 wp0 wp1)"
};

/// A derived predicate's ground rule: head holds when body holds.
struct Axiom {
  AtomId head;
  Formula body;
  int stratum = 0;
};

struct TimedLiteral {
  double time = 0;
  AtomId atom = 0;
  bool add = true;
};

/// Ground actions the grounder left out because their duration, fixed by the problem's static
/// fluents, cannot be met: one entry per lifted action and reason, with a few of the groundings.
struct LeftOutActions {
  std::string action;              // the lifted action's name
  reasoner::SourceLocation where;  // of its duration constraint
  std::string reason;              // "its duration (= ?duration -10) is negative", ...
  bool model_error = false;        // negative, contradictory or a division by zero (not an undefined fluent)
  std::size_t groundings = 0;
  std::vector<std::string> examples;  // "(move r1 a b)", up to three
};

struct GroundTask {
  std::vector<std::string> atom_names;    // "(robot-at robot1 wp0)"
  std::vector<std::string> fluent_names;  // "(battery robot1)"
  std::vector<bool> derived;              // per atom: computed by axioms
  std::vector<bool> init;                 // per atom
  std::vector<double> init_fluents;       // NaN: undefined
  Formula goal;
  std::vector<GroundAction> actions;
  std::vector<Axiom> axioms;       // sorted by stratum
  std::vector<TimedLiteral> tils;  // sorted by time
  // Goal atoms false in every state the relaxation reaches, each with the reason (set when the
  // goal is unreachable: the problem has no plan).
  std::vector<std::pair<std::string, std::string>> unreachable_goals;
  std::vector<LeftOutActions> left_out;
  // The problem's objects (not the domain's constants) with the same declared type, per type with
  // two or more: where objects that might be interchangeable are looked for (search/symmetry.h).
  std::vector<std::vector<std::string>> object_kinds;
  bool has_metric = false;
  bool minimize = true;
  NumTerm metric;  // total-time is Duration in this expression
};

}  // namespace restock::planner
