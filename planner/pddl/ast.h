// The abstract syntax of PDDL 2.1 domains and problems as restock reads them: STRIPS with types,
// ADL conditions and effects, durative actions, numeric fluents, derived predicates, timed initial
// literals, metrics. Every node carries its SourceLocation so every error can point at it.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "reasoner/diagnostics.h"

namespace restock::planner::pddl {

using reasoner::SourceLocation;

/// `?x ?y - (either a b)` gives two TypedNames sharing the types {a, b}; untyped names have
/// type "object".
struct TypedName {
  std::string name;
  std::vector<std::string> types;  // one, or the alternatives of `either`
  SourceLocation location;
};

/// A type declaration `child - parent` (or `child - (either p q)`).
struct TypeDecl {
  std::string name;
  std::vector<std::string> parents;  // empty: a subtype of "object"
  SourceLocation location;
};

/// A variable `?x` or a constant/object name.
struct Term {
  bool is_variable = false;
  std::string name;  // with the leading '?' for variables
  SourceLocation location;
};

/// `(pred t1 t2)`.
struct Atom {
  std::string predicate;
  std::vector<Term> args;
  SourceLocation location;
};

struct PredicateDecl {
  std::string name;
  std::vector<TypedName> params;
  SourceLocation location;
};

struct FunctionDecl {
  std::string name;
  std::vector<TypedName> params;
  std::string type = "number";
  SourceLocation location;
};

/// A numeric expression.
struct NumExpr {
  enum class Kind { Number, Fluent, Duration, TotalTime, Add, Sub, Mul, Div, Neg };
  Kind kind = Kind::Number;
  double value = 0;        // Number
  std::string function;    // Fluent
  std::vector<Term> args;  // Fluent
  std::vector<NumExpr> operands;
  SourceLocation location;
};

enum class CompareOp { Lt, Le, Eq, Ge, Gt };

/// The operator as PDDL writes it: "<", "<=", "=", ">=", ">".
inline const char* compare_op_text(CompareOp op) {
  switch (op) {
    case CompareOp::Lt: return "<";
    case CompareOp::Le: return "<=";
    case CompareOp::Eq: return "=";
    case CompareOp::Ge: return ">=";
    case CompareOp::Gt: return ">";
  }
  return "?";
}

/// A condition (goal description). Durative actions wrap literals in AtStart / OverAll / AtEnd.
struct Condition {
  enum class Kind { True, And, Or, Not, Imply, Exists, Forall, Atom, Equals, Compare, AtStart, OverAll, AtEnd };
  Kind kind = Kind::True;
  std::vector<Condition> children;   // And, Or, Not (1), Imply (2), quantifiers (1), time wrappers (1)
  std::vector<TypedName> variables;  // Exists, Forall
  Atom atom;                         // Atom
  Term left, right;                  // Equals: (= t1 t2)
  CompareOp op = CompareOp::Eq;      // Compare
  NumExpr lhs, rhs;                  // Compare
  SourceLocation location;
};

/// An effect. Durative actions wrap simple effects in AtStart / AtEnd.
struct Effect {
  enum class Kind { And, Forall, When, Add, Delete, Assign, Increase, Decrease, ScaleUp, ScaleDown, AtStart, AtEnd };
  Kind kind = Kind::And;
  std::vector<Effect> children;      // And; Forall (1); When (1: the effect); time wrappers (1)
  std::vector<TypedName> variables;  // Forall
  Condition condition;               // When
  Atom atom;                         // Add, Delete; for numeric effects: the fluent (function + args)
  NumExpr value;                     // numeric effects
  SourceLocation location;
};

/// `(= ?duration 10)`, `(<= ?duration (f ?x))`, optionally `(at end ...)` for duration inequalities.
struct DurationConstraint {
  CompareOp op = CompareOp::Eq;
  NumExpr value;
  SourceLocation location;
};

struct Action {
  std::string name;
  std::vector<TypedName> params;
  bool durative = false;
  std::vector<DurationConstraint> duration;  // durative only; all must hold
  Condition condition;                       // :precondition or :condition
  Effect effect;
  SourceLocation location;
};

/// `(:derived (p ?x - t) condition)`.
struct DerivedPredicate {
  std::string predicate;
  std::vector<TypedName> params;
  Condition body;
  SourceLocation location;
};

struct Requirement {
  std::string name;  // without the colon, e.g. "durative-actions"
  SourceLocation location;
};

/// Why an action may never apply, found by check_domain: a variable whose type can never be the
/// one an argument of a condition or of a fluent it reads needs. The planner names these when it
/// finds no plan.
struct ActionDefect {
  std::string action;
  std::string reason;
  SourceLocation location;
};

struct Domain {
  std::string name;
  std::string file;
  std::vector<Requirement> requirements;
  std::vector<TypeDecl> types;
  std::vector<TypedName> constants;
  std::vector<PredicateDecl> predicates;
  std::vector<FunctionDecl> functions;
  std::vector<Action> actions;
  std::vector<DerivedPredicate> derived;
  SourceLocation location;
  std::vector<ActionDefect> defects;  // filled by read_task (check_domain)
};

/// An element of `:init`.
struct InitElement {
  enum class Kind { Atom, FluentValue, TimedLiteral };
  Kind kind = Kind::Atom;
  Atom atom;             // the atom, or the fluent (function + constant args)
  bool negated = false;  // TimedLiteral: (at 10 (not (p)))
  double value = 0;      // FluentValue: the number; TimedLiteral: the time
  SourceLocation location;
};

struct Metric {
  bool minimize = true;
  NumExpr expr;
  SourceLocation location;
};

struct Problem {
  std::string name;
  std::string domain_name;
  std::string file;
  std::vector<Requirement> requirements;
  std::vector<TypedName> objects;
  std::vector<InitElement> init;
  Condition goal;
  std::optional<Metric> metric;
  SourceLocation location;
  SourceLocation domain_location;  // of the name in `(:domain NAME)`, where a mismatch is reported
};

}  // namespace restock::planner::pddl
