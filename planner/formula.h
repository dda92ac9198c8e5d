// Evaluating ground formulas and numeric terms in a state.
#pragma once

#include <vector>

#include "planner/task.h"

namespace restock::planner {

/// The facts and fluent values of a state, as the evaluators see them.
struct StateView {
  const std::vector<bool>& atoms;
  const std::vector<double>& fluents;
  double duration = 0;  // ?duration, inside a durative action
};

/// The value of a numeric term; NaN when it uses an undefined fluent or divides by zero.
double evaluate(const NumTerm& t, const StateView& s);
bool holds(const Formula& f, const StateView& s);
/// A fluent's value after a numeric effect: `old` changed by `value`; NaN for a scaling by zero.
double numeric_effect(NumericEffect::Kind kind, double old, double value);
/// Comparison with a small tolerance, as VAL compares numbers.
bool compare(pddl::CompareOp op, double a, double b);

/// Applies the axioms (sorted by stratum) to `atoms`: derived atoms are cleared, then each stratum
/// is evaluated to its fixpoint.
void apply_axioms(const GroundTask& task, std::vector<bool>& atoms, const std::vector<double>& fluents);

/// The relaxation of a condition: its alternatives (DNF) over positive atoms, each sorted and
/// without repeats. Negations and numeric comparisons count as true; where the alternatives would
/// exceed 64 the part is over-approximated as true. No alternative: the condition is false.
std::vector<std::vector<AtomId>> relaxed_alternatives(const Formula& f);

/// The parts a condition is a conjunction of (its And nodes flattened; itself if not an And):
/// each holds whenever the condition does.
void conjuncts(const Formula& f, std::vector<const Formula*>& out);

/// The atoms a formula mentions, positively and negatively; the fluents it reads.
void formula_atoms(const Formula& f, std::vector<AtomId>& out);
void formula_fluents(const Formula& f, std::vector<FluentId>& out);
void term_fluents(const NumTerm& t, std::vector<FluentId>& out);

}  // namespace restock::planner
