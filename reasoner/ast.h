// The abstract syntax of restock's rule language (a Soufflé-compatible subset).
// Every node carries the SourceLocation it was parsed from, so every later error can point at it.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "reasoner/diagnostics.h"

namespace restock::reasoner::ast {

/// The four primitive types; every declared type is a subtype (or union) of one of them.
/// Record: a record or an algebraic data type's value, the id of an interned tuple (0 is nil).
enum class BaseType : std::uint8_t { Symbol, Number, Unsigned, Float, Record };
const char* base_type_name(BaseType t);

/// A field of a record type or of an ADT branch: `x: number`.
struct Field {
  std::string name;
  std::string type;
  SourceLocation location;
};

/// One branch of an algebraic data type: `Name {x: number, y: T}`.
struct Branch {
  std::string name;
  std::vector<Field> fields;
  SourceLocation location;
};

/// `.type Name <: symbol`, `.type Name = A | B`, `.type P = [x: number, y: P]`,
/// `.type T = A {x: number} | B {}`.
struct TypeDecl {
  std::string name;
  std::vector<std::string> supertypes;  // one for `<:`; the alternatives for `=`
  bool is_union = false;
  bool is_record = false;        // fields
  bool is_adt = false;           // branches
  std::vector<Field> fields;     // record
  std::vector<Branch> branches;  // ADT
  SourceLocation location;
};

struct Attribute {
  std::string name;
  std::string type;
  SourceLocation location;       // of the type
  SourceLocation name_location;  // of the attribute's name
};

enum class IoKind : std::uint8_t { Input, Output, PrintSize };

/// One `.input` / `.output` / `.printsize` directive for one relation, with its parameters.
struct IoDirective {
  IoKind kind = IoKind::Input;
  std::string relation;
  std::vector<std::pair<std::string, std::string>> params;  // key=value, in order written
  SourceLocation location;
  const std::string* param(const std::string& key) const;
};

struct RelationDecl {
  std::string name;
  std::vector<Attribute> attributes;
  SourceLocation location;
  bool overridable = false;  // in a component: a derived component may `.override` its clauses
  bool eqrel = false;        // an equivalence relation (binary, reflexive, symmetric, transitive)
  std::vector<std::vector<std::string>> choice_domains;  // `choice-domain a, (b, c)`
  SourceLocation qualifier_location;                     // of `eqrel` / `choice-domain`
};

struct Aggregate;

/// Arithmetic and string functors.
enum class Functor : std::uint8_t {
  Neg,
  Add,
  Sub,
  Mul,
  Div,
  Mod,
  Pow,
  BAnd,
  BOr,
  BXor,
  BNot,
  BShl,
  BShr,
  LAnd,
  LOr,
  LNot,
  Cat,
  Strlen,
  Substr,
  ToNumber,
  ToString,
  ToFloat,
  ToUnsigned,
  Min,
  Max,
  Ord,
  Record,   // `[a, b]`: Expr::text is the record type's name once analysis knows it
  Adt,      // `$Branch(a, b)`, `$Branch`: Expr::text is the branch's name
  Nil,      // `nil`: the empty record
  Range,    // `X = range(from, to[, step])`: one binding per value
  Autoinc,  // `autoinc()`: 0, 1, 2, ... in order of evaluation
  // Soufflé's mathematical functors: computed in floating point, the result has the context's type.
  Sin,
  Cos,
  Tan,
  Asin,
  Acos,
  Atan,
  Sinh,
  Cosh,
  Tanh,
  Asinh,
  Acosh,
  Atanh,
  Log,
  Exp
};
/// sin .. exp.
bool is_math_functor(Functor f);
const char* functor_name(Functor f);

/// An argument or an expression.
struct Expr {
  enum class Kind : std::uint8_t { Variable, Wildcard, NumberLit, UnsignedLit, FloatLit, StringLit, Call, Aggregate };
  Kind kind = Kind::Wildcard;
  SourceLocation location;
  std::string text;  // variable name, string literal (unescaped), or literal's spelling
  std::int64_t integer = 0;
  double real = 0.0;
  Functor functor = Functor::Add;
  std::vector<Expr> args;
  std::shared_ptr<Aggregate> aggregate;
  // Filled in by type analysis: the expression's type, and for conversions the operand's type.
  BaseType type = BaseType::Number;
  BaseType operand_type = BaseType::Number;

  Expr() = default;
  Expr(const Expr& other);  // deep: an aggregate is copied, not shared (analysis writes into it)
  Expr& operator=(const Expr& other);
  Expr(Expr&&) noexcept = default;
  Expr& operator=(Expr&&) noexcept = default;
  ~Expr() = default;

  bool is_variable() const { return kind == Kind::Variable; }
  bool is_constant() const {
    return kind == Kind::NumberLit || kind == Kind::UnsignedLit || kind == Kind::FloatLit || kind == Kind::StringLit;
  }
};

struct Atom {
  std::string relation;
  std::vector<Expr> args;
  SourceLocation location;
};

enum class CompareOp : std::uint8_t { Eq, Ne, Lt, Le, Gt, Ge, Match, Contains, NotMatch, NotContains };
/// `match`, `contains` and their negations: written as a call, `match(RE, S)`, `!match(RE, S)`.
bool is_string_test(CompareOp op);
/// The comparison that holds exactly when `op` does not (for `!( ... )` sub-bodies).
CompareOp negate(CompareOp op);
const char* compare_op_name(CompareOp op);

/// A body literal: an atom, a negated atom, a constraint, or `true` / `false`.
struct Literal {
  enum class Kind : std::uint8_t { Positive, Negative, Constraint, True, False };
  Kind kind = Kind::Positive;
  Atom atom;  // Positive, Negative
  CompareOp op = CompareOp::Eq;
  Expr lhs, rhs;                             // Constraint
  BaseType operand_type = BaseType::Number;  // Constraint: filled in by type analysis
  SourceLocation location;
};

enum class AggregateOp : std::uint8_t { Count, Sum, Min, Max, Mean };
const char* aggregate_op_name(AggregateOp op);

/// `count : { body }`, `sum X : { body }`, ...
struct Aggregate {
  AggregateOp op = AggregateOp::Count;
  std::unique_ptr<Expr> target;  // absent for count
  std::vector<Literal> body;
  SourceLocation location;
  // Filled in by analysis: the variables of the aggregate that are bound outside it (grounded by
  // the rest of the body without this aggregate's result). Every other variable in it is local,
  // even when it has the name of the result or of an outer variable, as in Soufflé.
  std::vector<std::string> injected;
  bool injected_known = false;

  Aggregate() = default;
  Aggregate(const Aggregate& other);
};

/// A fact (empty body) or a rule. Disjunctions and multi-atom heads are expanded by the parser,
/// so a clause is always one head and a conjunctive body.
struct Clause {
  Atom head;
  std::vector<Literal> body;
  SourceLocation location;
  std::uint32_t id = 0;  // index in Program::clauses
  bool is_fact() const { return body.empty(); }
};

struct Component;

/// A component name with its arguments, as in `.init g = Graph<number>` or `.comp B : A<T>`.
struct ComponentRef {
  std::string name;
  std::vector<std::string> args;
  SourceLocation location;
};

/// `.init instance = Component<args>`.
struct ComponentInit {
  std::string instance;
  ComponentRef component;
  SourceLocation location;
};

struct Program {
  std::vector<TypeDecl> types;
  std::vector<RelationDecl> relations;
  std::vector<Clause> clauses;
  std::vector<IoDirective> directives;
  std::vector<std::string> files;                            // every file read, includes too, in order
  std::vector<std::pair<std::string, std::string>> pragmas;  // `.pragma "key" "value"`, in order
  // Components: definitions and instantiations, expanded into plain declarations and clauses by
  // expand_components (components.cpp) before analysis.
  std::vector<std::shared_ptr<Component>> components;
  std::vector<ComponentInit> inits;
  std::vector<std::pair<std::string, SourceLocation>> overrides;  // `.override r`, in a component body
};

/// `.comp Name<params> : Base<args>, ... { body }`.
struct Component {
  std::string name;
  std::vector<std::string> params;
  std::vector<ComponentRef> bases;
  Program body;
  SourceLocation location;
};

/// Text of a node, in the language's own syntax (for messages, explanations and :rules).
std::string to_string(const Expr& e);
std::string to_string(const Atom& a);
std::string to_string(const Literal& l);
std::string to_string(const Clause& c);

}  // namespace restock::reasoner::ast
