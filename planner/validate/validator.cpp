// The plan validator. It interprets the lifted AST directly (steps are grounded by substituting
// their arguments into the action's conditions and effects), so it shares nothing with the
// grounder it is meant to check.
#include "planner/validate/validator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <utility>

namespace restock::planner {
namespace {

using pddl::CompareOp;
using pddl::Condition;
using pddl::Effect;
using pddl::NumExpr;
using pddl::TypedName;

// ---------------------------------------------------------------------------------------------
// Text

std::string time_str(double t) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3f", t);
  return buf;
}

std::string number_str(double v) {
  char buf[64];
  if (std::isfinite(v) && v == std::floor(v) && std::fabs(v) < 1e15) {
    std::snprintf(buf, sizeof buf, "%.0f", v);
  } else {
    std::snprintf(buf, sizeof buf, "%.10g", v);
  }
  return buf;
}

std::string join(const std::vector<std::string>& parts, const std::string& sep) {
  std::string out;
  for (std::size_t i = 0; i < parts.size(); ++i) out += (i ? sep : "") + parts[i];
  return out;
}

const char* op_str(CompareOp op) { return pddl::compare_op_text(op); }

// ---------------------------------------------------------------------------------------------
// Bindings and ground names

/// Variable -> object, innermost last, so quantifiers shadow by pushing and popping.
using Bindings = std::vector<std::pair<std::string, std::string>>;

const std::string* bound(const Bindings& b, const std::string& var) {
  for (auto it = b.rbegin(); it != b.rend(); ++it) {
    if (it->first == var) return &it->second;
  }
  return nullptr;
}

std::string resolve(const pddl::Term& t, const Bindings& b) {
  if (t.is_variable) {
    if (const std::string* v = bound(b, t.name)) return *v;
  }
  return t.name;
}

/// "(robot-at robot1 wp0)": the identity of a ground atom or fluent, also how it is printed.
std::string ground_key(const std::string& head, const std::vector<pddl::Term>& args, const Bindings& b) {
  std::string key = "(" + head;
  for (const auto& a : args) key += " " + resolve(a, b);
  return key + ")";
}

std::string key_head(const std::string& key) { return key.substr(1, key.find_first_of(" )", 1) - 1); }

// ---------------------------------------------------------------------------------------------
// Printing conditions and expressions with the bindings substituted

std::string show(const NumExpr& e, const Bindings& b) {
  auto nary = [&](const char* op) {
    std::string s = std::string("(") + op;
    for (const auto& o : e.operands) s += " " + show(o, b);
    return s + ")";
  };
  switch (e.kind) {
    case NumExpr::Kind::Number: return number_str(e.value);
    case NumExpr::Kind::Fluent: return ground_key(e.function, e.args, b);
    case NumExpr::Kind::Duration: return "?duration";
    case NumExpr::Kind::TotalTime: return "(total-time)";
    case NumExpr::Kind::Add: return nary("+");
    case NumExpr::Kind::Sub: return nary("-");
    case NumExpr::Kind::Mul: return nary("*");
    case NumExpr::Kind::Div: return nary("/");
    case NumExpr::Kind::Neg: return nary("-");
  }
  return "?";
}

std::string show_types(const std::vector<std::string>& types) {
  if (types.empty()) return "object";
  if (types.size() == 1) return types[0];
  return "(either " + join(types, " ") + ")";
}

std::string show_variables(const std::vector<TypedName>& vars) {
  std::string s = "(";
  for (std::size_t i = 0; i < vars.size(); ++i) {
    s += (i ? " " : "") + vars[i].name;
    if (i + 1 == vars.size() || vars[i + 1].types != vars[i].types) s += " - " + show_types(vars[i].types);
  }
  return s + ")";
}

std::string show(const Condition& c, Bindings& b) {
  auto list = [&](const char* head) {
    std::string s = std::string("(") + head;
    for (const auto& child : c.children) s += " " + show(child, b);
    return s + ")";
  };
  switch (c.kind) {
    case Condition::Kind::True: return "(and)";
    case Condition::Kind::And: return list("and");
    case Condition::Kind::Or: return list("or");
    case Condition::Kind::Not: return list("not");
    case Condition::Kind::Imply: return list("imply");
    case Condition::Kind::AtStart: return list("at start");
    case Condition::Kind::OverAll: return list("over all");
    case Condition::Kind::AtEnd: return list("at end");
    case Condition::Kind::Exists:
    case Condition::Kind::Forall: {
      // The quantified variables print as themselves, even where an outer binding has their name.
      for (const auto& v : c.variables) b.emplace_back(v.name, v.name);
      std::string s = std::string(c.kind == Condition::Kind::Exists ? "(exists " : "(forall ") +
                      show_variables(c.variables) + " " + show(c.children.at(0), b) + ")";
      b.resize(b.size() - c.variables.size());
      return s;
    }
    case Condition::Kind::Atom: return ground_key(c.atom.predicate, c.atom.args, b);
    case Condition::Kind::Equals: return "(= " + resolve(c.left, b) + " " + resolve(c.right, b) + ")";
    case Condition::Kind::Compare:
      return std::string("(") + op_str(c.op) + " " + show(c.lhs, b) + " " + show(c.rhs, b) + ")";
  }
  return "?";
}

std::string show(const Effect& e, const Bindings& b) {
  std::string target = ground_key(e.atom.predicate, e.atom.args, b);
  switch (e.kind) {
    case Effect::Kind::Add: return target;
    case Effect::Kind::Delete: return "(not " + target + ")";
    case Effect::Kind::Assign: return "(assign " + target + " " + show(e.value, b) + ")";
    case Effect::Kind::Increase: return "(increase " + target + " " + show(e.value, b) + ")";
    case Effect::Kind::Decrease: return "(decrease " + target + " " + show(e.value, b) + ")";
    case Effect::Kind::ScaleUp: return "(scale-up " + target + " " + show(e.value, b) + ")";
    case Effect::Kind::ScaleDown: return "(scale-down " + target + " " + show(e.value, b) + ")";
    default: return "(effect)";
  }
}

bool is_numeric_effect(Effect::Kind k) {
  return k == Effect::Kind::Assign || k == Effect::Kind::Increase || k == Effect::Kind::Decrease ||
         k == Effect::Kind::ScaleUp || k == Effect::Kind::ScaleDown;
}

// ---------------------------------------------------------------------------------------------
// The static world: types, objects, actions, derived predicates

class World {
 public:
  World(const pddl::Domain& domain, const pddl::Problem& problem) : domain_(domain), problem_(problem) {
    for (const auto& t : domain.types) {
      auto& ps = parents_[t.name];
      ps.insert(ps.end(), t.parents.begin(), t.parents.end());
    }
    for (const auto& c : domain.constants) add_object(c);
    for (const auto& o : problem.objects) add_object(o);
    for (const auto& a : domain.actions) actions_.emplace(a.name, &a);
    for (const auto& r : domain.derived) rules_[r.predicate].push_back(&r);
    stratify();
  }

  const pddl::Domain& domain() const { return domain_; }
  const pddl::Problem& problem() const { return problem_; }

  const pddl::Action* action(const std::string& name) const {
    auto it = actions_.find(name);
    return it == actions_.end() ? nullptr : it->second;
  }

  bool known_object(const std::string& name) const { return types_of_.count(name) > 0; }
  std::string type_text(const std::string& object) const { return show_types(types_of_.at(object)); }

  bool is_subtype(const std::string& type, const std::string& ancestor) const {
    if (type == ancestor || ancestor == "object") return true;
    // Breadth-first with a visited set: domains may declare "object" itself or cyclic types.
    std::set<std::string> seen{type};
    std::vector<std::string> frontier{type};
    while (!frontier.empty()) {
      std::string t = frontier.back();
      frontier.pop_back();
      auto it = parents_.find(t);
      if (it == parents_.end()) continue;
      for (const auto& p : it->second) {
        if (p == ancestor) return true;
        if (seen.insert(p).second) frontier.push_back(p);
      }
    }
    return false;
  }

  bool has_type(const std::string& object, const std::vector<std::string>& types) const {
    if (types.empty()) return true;
    auto it = types_of_.find(object);
    if (it == types_of_.end()) return false;
    for (const auto& t : it->second.empty() ? std::vector<std::string>{"object"} : it->second) {
      for (const auto& want : types) {
        if (is_subtype(t, want)) return true;
      }
    }
    return false;
  }

  /// Every object (problem objects and domain constants) of one of `types`, in declaration order.
  const std::vector<std::string>& objects_of(const std::vector<std::string>& types) const {
    std::string key = join(types, " ");
    auto it = objects_of_.find(key);
    if (it != objects_of_.end()) return it->second;
    std::vector<std::string> out;
    for (const auto& o : order_) {
      if (has_type(o, types)) out.push_back(o);
    }
    return objects_of_.emplace(key, std::move(out)).first->second;
  }

  /// Calls `visit` with every assignment of objects to `vars` pushed onto `b`; stops when it returns
  /// false. True when every assignment was visited.
  bool for_each_binding(const std::vector<TypedName>& vars, Bindings& b, const std::function<bool()>& visit,
                        std::size_t i = 0) const {
    if (i == vars.size()) return visit();
    for (const auto& o : objects_of(vars[i].types)) {
      b.emplace_back(vars[i].name, o);
      bool go_on = for_each_binding(vars, b, visit, i + 1);
      b.pop_back();
      if (!go_on) return false;
    }
    return true;
  }

  bool is_derived(const std::string& predicate) const { return rules_.count(predicate) > 0; }
  /// The rules of the derived predicates, by stratum: a stratum only negates lower ones.
  const std::vector<std::vector<const pddl::DerivedPredicate*>>& strata() const { return strata_; }
  /// Empty when the derived predicates are stratified, else why not.
  const std::string& stratification_error() const { return stratification_error_; }
  /// The basic predicates and the functions a derived predicate depends on, transitively: what a
  /// snap reads when its condition mentions it.
  const std::set<std::string>& predicates_read_by(const std::string& derived) const {
    return predicate_reads_.at(derived);
  }
  const std::set<std::string>& functions_read_by(const std::string& derived) const {
    return function_reads_.at(derived);
  }

 private:
  void add_object(const TypedName& o) {
    if (!types_of_.count(o.name)) order_.push_back(o.name);
    auto& ts = types_of_[o.name];
    for (const auto& t : o.types) {
      if (std::find(ts.begin(), ts.end(), t) == ts.end()) ts.push_back(t);
    }
  }

  struct Dependency {
    std::string head, body;
    bool negative;
  };

  void dependencies(const std::string& head, const Condition& c, bool negative, std::vector<Dependency>& deps) {
    switch (c.kind) {
      case Condition::Kind::Atom:
        if (is_derived(c.atom.predicate)) {
          deps.push_back({head, c.atom.predicate, negative});
        } else {
          predicate_reads_[head].insert(c.atom.predicate);
        }
        return;
      case Condition::Kind::Compare:
        functions_in(c.lhs, function_reads_[head]);
        functions_in(c.rhs, function_reads_[head]);
        return;
      case Condition::Kind::Not: dependencies(head, c.children.at(0), !negative, deps); return;
      case Condition::Kind::Imply:
        dependencies(head, c.children.at(0), !negative, deps);
        dependencies(head, c.children.at(1), negative, deps);
        return;
      default:
        for (const auto& child : c.children) dependencies(head, child, negative, deps);
    }
  }

  static void functions_in(const NumExpr& e, std::set<std::string>& out) {
    if (e.kind == NumExpr::Kind::Fluent) out.insert(e.function);
    for (const auto& o : e.operands) functions_in(o, out);
  }

  // Strata by relaxation: a head is at least as high as what it uses, and higher than what it negates;
  // a stratum beyond the number of predicates means negation through recursion.
  void stratify() {
    std::vector<Dependency> deps;
    std::map<std::string, std::size_t> stratum;
    for (const auto& [head, rules] : rules_) {
      stratum[head] = 0;
      predicate_reads_[head];
      function_reads_[head];
      for (const auto* r : rules) dependencies(head, r->body, false, deps);
    }
    for (bool changed = true; changed;) {
      changed = false;
      for (const auto& d : deps) {
        std::size_t need = stratum[d.body] + (d.negative ? 1 : 0);
        if (stratum[d.head] >= need) continue;
        stratum[d.head] = need;
        changed = true;
        if (need > rules_.size()) {
          stratification_error_ = "the derived predicates are not stratified: " + d.head +
                                  " depends on the negation of " + d.body + ", which depends on " + d.head;
          return;
        }
      }
      for (const auto& d : deps) {
        for (const auto& p : std::set<std::string>(predicate_reads_[d.body])) {
          changed |= predicate_reads_[d.head].insert(p).second;
        }
        for (const auto& f : std::set<std::string>(function_reads_[d.body])) {
          changed |= function_reads_[d.head].insert(f).second;
        }
      }
    }
    for (const auto& [head, rules] : rules_) {
      if (strata_.size() <= stratum[head]) strata_.resize(stratum[head] + 1);
      strata_[stratum[head]].insert(strata_[stratum[head]].end(), rules.begin(), rules.end());
    }
  }

  const pddl::Domain& domain_;
  const pddl::Problem& problem_;
  std::map<std::string, std::vector<std::string>> parents_;
  std::map<std::string, std::vector<std::string>> types_of_;
  std::vector<std::string> order_;
  mutable std::map<std::string, std::vector<std::string>> objects_of_;
  std::map<std::string, const pddl::Action*> actions_;
  std::map<std::string, std::vector<const pddl::DerivedPredicate*>> rules_;
  std::vector<std::vector<const pddl::DerivedPredicate*>> strata_;
  std::map<std::string, std::set<std::string>> predicate_reads_, function_reads_;
  std::string stratification_error_;
};

// ---------------------------------------------------------------------------------------------
// States and evaluation

struct State {
  std::set<std::string> atoms;
  std::map<std::string, double> fluents;  // absent: undefined
  // The derived atoms, computed on first use and dropped whenever the state changes.
  mutable std::shared_ptr<const std::set<std::string>> derived;
};

/// Numbers closer than this (relative) are equal: fluents accumulate floating-point error.
bool compare(double l, CompareOp op, double r) {
  double tol = 1e-9 * std::max({1.0, std::fabs(l), std::fabs(r)});
  switch (op) {
    case CompareOp::Lt: return l < r - tol;
    case CompareOp::Le: return l <= r + tol;
    case CompareOp::Eq: return std::fabs(l - r) <= tol;
    case CompareOp::Ge: return l >= r - tol;
    case CompareOp::Gt: return l > r + tol;
  }
  return false;
}

const std::set<std::string>& derived_atoms(const World& world, const State& state);

/// A false part of a condition, and what shows why (fluent values, a counterexample).
struct FailedPart {
  std::string text;
  std::string note;
};

class Evaluator {
 public:
  Evaluator(const World& world, const State& state, std::optional<double> duration = std::nullopt)
      : world_(world), state_(state), duration_(duration) {}

  void set_total_time(double t) { total_time_ = t; }
  /// While the derived atoms are being computed, they are read from the partial result.
  void set_partial_derived(const std::set<std::string>* partial) { partial_ = partial; }

  bool holds(const Condition& c, Bindings& b) const {
    switch (c.kind) {
      case Condition::Kind::True: return true;
      case Condition::Kind::And:
        for (const auto& child : c.children) {
          if (!holds(child, b)) return false;
        }
        return true;
      case Condition::Kind::Or:
        for (const auto& child : c.children) {
          if (holds(child, b)) return true;
        }
        return false;
      case Condition::Kind::Not: return !holds(c.children.at(0), b);
      case Condition::Kind::Imply: return !holds(c.children.at(0), b) || holds(c.children.at(1), b);
      case Condition::Kind::Exists:
        return !world_.for_each_binding(c.variables, b, [&] { return !holds(c.children.at(0), b); });
      case Condition::Kind::Forall:
        return world_.for_each_binding(c.variables, b, [&] { return holds(c.children.at(0), b); });
      case Condition::Kind::Atom: return atom_holds(c.atom.predicate, ground_key(c.atom.predicate, c.atom.args, b));
      case Condition::Kind::Equals: return resolve(c.left, b) == resolve(c.right, b);
      case Condition::Kind::Compare: {
        auto l = value(c.lhs, b), r = value(c.rhs, b);
        return l && r && compare(*l, c.op, *r);
      }
      // The caller has chosen the moment; inside it the wrapper means nothing more.
      case Condition::Kind::AtStart:
      case Condition::Kind::OverAll:
      case Condition::Kind::AtEnd: return holds(c.children.at(0), b);
    }
    return false;
  }

  /// Empty when undefined: an unset fluent, ?duration outside a durative step, division by zero.
  std::optional<double> value(const NumExpr& e, const Bindings& b) const {
    auto operand = [&](std::size_t i) { return value(e.operands.at(i), b); };
    switch (e.kind) {
      case NumExpr::Kind::Number: return e.value;
      case NumExpr::Kind::Fluent: {
        auto it = state_.fluents.find(ground_key(e.function, e.args, b));
        if (it == state_.fluents.end()) return std::nullopt;
        return it->second;
      }
      case NumExpr::Kind::Duration: return duration_;
      case NumExpr::Kind::TotalTime: return total_time_;
      case NumExpr::Kind::Neg: {
        auto v = operand(0);
        if (!v) return std::nullopt;
        return -*v;
      }
      case NumExpr::Kind::Sub:
        if (e.operands.size() == 1) {
          auto v = operand(0);
          if (!v) return std::nullopt;
          return -*v;
        }
        [[fallthrough]];
      case NumExpr::Kind::Add:
      case NumExpr::Kind::Mul:
      case NumExpr::Kind::Div: {
        if (e.operands.empty()) return std::nullopt;
        auto acc = operand(0);
        for (std::size_t i = 1; acc && i < e.operands.size(); ++i) {
          auto v = operand(i);
          if (!v) return std::nullopt;
          switch (e.kind) {
            case NumExpr::Kind::Add: *acc += *v; break;
            case NumExpr::Kind::Sub: *acc -= *v; break;
            case NumExpr::Kind::Mul: *acc *= *v; break;
            default:
              if (*v == 0) return std::nullopt;
              *acc /= *v;
          }
        }
        return acc;
      }
    }
    return std::nullopt;
  }

  /// The parts of a failing condition that fail, printed: the false conjuncts of a conjunction (to
  /// any depth), a numeric comparison with the values of its fluents as a note, a forall with a
  /// counterexample as a note.
  void why_not(const Condition& c, Bindings& b, std::vector<FailedPart>& out) const {
    switch (c.kind) {
      case Condition::Kind::And:
        for (const auto& child : c.children) {
          if (!holds(child, b)) why_not(child, b, out);
        }
        return;
      case Condition::Kind::AtStart:
      case Condition::Kind::OverAll:
      case Condition::Kind::AtEnd: why_not(c.children.at(0), b, out); return;
      // A failing implication has a true antecedent: what fails is the consequent.
      case Condition::Kind::Imply: why_not(c.children.at(1), b, out); return;
      case Condition::Kind::Compare: {
        std::vector<std::string> values;
        values_of(c.lhs, b, values);
        values_of(c.rhs, b, values);
        out.push_back({show(c, b), join(values, ", ")});
        return;
      }
      case Condition::Kind::Forall: {
        std::string text = show(c, b);
        world_.for_each_binding(c.variables, b, [&] {
          if (holds(c.children.at(0), b)) return true;
          std::vector<std::string> at;
          for (std::size_t i = b.size() - c.variables.size(); i < b.size(); ++i) {
            at.push_back(b[i].first + " = " + b[i].second);
          }
          std::vector<FailedPart> inner;
          why_not(c.children.at(0), b, inner);
          out.push_back({text, "fails for " + join(at, ", ") + ": " + describe(inner)});
          return false;
        });
        return;
      }
      default: out.push_back({show(c, b), ""});
    }
  }

  /// "(a) and (b)" with the notes of the parts in brackets.
  static std::string describe(const std::vector<FailedPart>& parts) {
    std::vector<std::string> texts, notes;
    for (const auto& p : parts) {
      texts.push_back(p.text);
      if (!p.note.empty()) notes.push_back(p.note);
    }
    return join(texts, " and ") + (notes.empty() ? "" : " [" + join(notes, "; ") + "]");
  }

  /// "(a) does not hold", "(a) and (b) do not hold", then `where`, then the notes.
  static std::string does_not_hold(const std::vector<FailedPart>& parts, const std::string& where = "") {
    std::vector<std::string> texts, notes;
    for (const auto& p : parts) {
      texts.push_back(p.text);
      if (!p.note.empty()) notes.push_back(p.note);
    }
    return join(texts, " and ") + (texts.size() > 1 ? " do not hold" : " does not hold") + where +
           (notes.empty() ? "" : " [" + join(notes, "; ") + "]");
  }

  /// "(battery robot1) = 5" for each fluent of `e` (or "is undefined"), and ?duration.
  void values_of(const NumExpr& e, const Bindings& b, std::vector<std::string>& out) const {
    if (e.kind == NumExpr::Kind::Fluent || e.kind == NumExpr::Kind::Duration) {
      auto v = value(e, b);
      std::string text = show(e, b) + (v ? " = " + number_str(*v) : " is undefined");
      if (std::find(out.begin(), out.end(), text) == out.end()) out.push_back(text);
    }
    for (const auto& o : e.operands) values_of(o, b, out);
  }

 private:
  bool atom_holds(const std::string& predicate, const std::string& key) const {
    if (!world_.is_derived(predicate)) return state_.atoms.count(key) > 0;
    const auto& derived = partial_ ? *partial_ : derived_atoms(world_, state_);
    return derived.count(key) > 0;
  }

  const World& world_;
  const State& state_;
  std::optional<double> duration_, total_time_;
  const std::set<std::string>* partial_ = nullptr;
};

// The least fixpoint of each stratum in turn, naively: validation states are few and small.
const std::set<std::string>& derived_atoms(const World& world, const State& state) {
  if (state.derived) return *state.derived;
  auto out = std::make_shared<std::set<std::string>>();
  Evaluator ev(world, state);
  ev.set_partial_derived(out.get());
  for (const auto& stratum : world.strata()) {
    for (bool changed = true; changed;) {
      changed = false;
      for (const auto* rule : stratum) {
        Bindings b;
        world.for_each_binding(rule->params, b, [&] {
          std::string key = "(" + rule->predicate;
          for (const auto& [var, object] : b) key += " " + object;
          key += ")";
          if (!out->count(key) && ev.holds(rule->body, b)) {
            out->insert(key);
            changed = true;
          }
          return true;
        });
      }
    }
  }
  state.derived = out;
  return *out;
}

// ---------------------------------------------------------------------------------------------
// What a snap reads and writes, for mutual exclusion

// Only increases and decreases commute with each other; VAL counts scalings as assignments.
enum class Update { Assign, Additive };

struct Footprint {
  std::set<std::string> reads;            // ground atoms its conditions mention
  std::set<std::string> read_predicates;  // whole predicates, read through derived predicates
  std::set<std::string> adds, dels;
  std::set<std::string> fluent_reads;    // ground fluents
  std::set<std::string> read_functions;  // whole functions, read through derived predicates
  std::map<std::string, Update> fluent_writes;

  bool reads_atom(const std::string& atom) const {
    return reads.count(atom) > 0 || read_predicates.count(key_head(atom)) > 0;
  }
  bool reads_fluent(const std::string& fluent) const {
    return fluent_reads.count(fluent) > 0 || read_functions.count(key_head(fluent)) > 0;
  }
};

void collect_reads(const NumExpr& e, const Bindings& b, Footprint& fp) {
  if (e.kind == NumExpr::Kind::Fluent) fp.fluent_reads.insert(ground_key(e.function, e.args, b));
  for (const auto& o : e.operands) collect_reads(o, b, fp);
}

void collect_reads(const World& world, const Condition& c, Bindings& b, Footprint& fp) {
  switch (c.kind) {
    case Condition::Kind::Atom:
      fp.reads.insert(ground_key(c.atom.predicate, c.atom.args, b));
      if (world.is_derived(c.atom.predicate)) {
        const auto& ps = world.predicates_read_by(c.atom.predicate);
        const auto& fs = world.functions_read_by(c.atom.predicate);
        fp.read_predicates.insert(ps.begin(), ps.end());
        fp.read_functions.insert(fs.begin(), fs.end());
      }
      return;
    case Condition::Kind::Compare:
      collect_reads(c.lhs, b, fp);
      collect_reads(c.rhs, b, fp);
      return;
    case Condition::Kind::Exists:
    case Condition::Kind::Forall:
      world.for_each_binding(c.variables, b, [&] {
        collect_reads(world, c.children.at(0), b, fp);
        return true;
      });
      return;
    default:
      for (const auto& child : c.children) collect_reads(world, child, b, fp);
  }
}

// ---------------------------------------------------------------------------------------------
// Plan steps, grounded

enum class Moment { Start, OverAll, End };

const char* moment_str(Moment m, bool durative) {
  if (!durative) return "precondition";
  switch (m) {
    case Moment::Start: return "at start";
    case Moment::OverAll: return "over all";
    case Moment::End: return "at end";
  }
  return "?";
}

struct TimedCondition {
  Moment moment;
  const Condition* condition;
};

/// A `when` effect of one step (per assignment of the foralls around it). Its at start parts are
/// decided at the start, its over all parts in the states inside, its at end parts at the end.
struct ConditionalEffect {
  std::vector<TimedCondition> parts;
  Bindings bindings;
  bool holds = true;  // at run time: the parts decided so far hold
};

struct GroundEffect {
  Moment moment;  // Start or End (Start for instantaneous actions)
  const Effect* effect;
  Bindings bindings;
  int conditional = -1;  // index into GroundStep::conditionals
};

struct GroundStep {
  std::size_t number = 0;  // 1-based, in plan order
  const PlanStep* step = nullptr;
  const pddl::Action* action = nullptr;
  Bindings bindings;  // the action's parameters
  double start = 0, end = 0;
  std::vector<TimedCondition> conditions;
  std::vector<bool> reported;  // per condition: already reported broken (over all, with keep_going)
  std::vector<ConditionalEffect> conditionals;
  std::vector<GroundEffect> effects;
  std::string label;  // "step 3 (10.001: (place robot1 cube8 wp_table_4))"

  bool durative() const { return action->durative; }
};

std::string step_label(std::size_t number, const PlanStep& s) {
  std::string text = "step " + std::to_string(number) + " (" + time_str(s.time) + ": (" + s.action;
  for (const auto& a : s.args) text += " " + a;
  return text + "))";
}

/// Grounds the plan's steps, checking what can be checked without executing them.
class StepCompiler {
 public:
  StepCompiler(const World& world, const ValidateOptions& options, ValidationReport& report)
      : world_(world), options_(options), report_(report) {}

  bool compile(std::size_t index, const PlanStep& s, GroundStep& g) {
    g.number = index + 1;
    g.step = &s;
    current_ = nullptr;
    g.label = step_label(g.number, s);
    g.start = s.time;
    bool ok = true;
    auto fail = [&](const std::string& why) {
      report_.errors.push_back(g.label + ": " + why);
      ok = false;
    };
    if (!std::isfinite(s.time) || s.time < 0) fail("its start time must be a number no less than 0");
    g.action = current_ = world_.action(s.action);
    if (!g.action) {
      fail("the domain " + world_.domain().name + " has no action named '" + s.action + "'");
      return false;
    }
    const auto& params = g.action->params;
    if (params.size() != s.args.size()) {
      fail(s.action + " takes " + std::to_string(params.size()) + " argument" + (params.size() == 1 ? "" : "s") + " " +
           show_variables(params) + ", the step gives " + std::to_string(s.args.size()));
      return false;
    }
    for (std::size_t i = 0; i < params.size(); ++i) {
      const std::string& arg = s.args[i];
      if (!world_.known_object(arg)) {
        fail("argument " + std::to_string(i + 1) + " '" + arg + "' is not an object of the problem or a constant");
      } else if (!world_.has_type(arg, params[i].types)) {
        fail("argument " + std::to_string(i + 1) + " '" + arg + "' of " + s.action + " must be of type " +
             show_types(params[i].types) + " (" + params[i].name + "), it is " + world_.type_text(arg));
      }
      g.bindings.emplace_back(params[i].name, arg);
    }
    if (g.action->durative) {
      // A duration of zero is allowed, as VAL allows it (PDDL 2.1: `(= ?duration 0)`): the start and
      // the end are then one happening, the start's effects and the end's together.
      if (!s.duration_given) {
        fail(s.action + " is a durative action and the step gives no duration ([DURATION])");
      } else if (!(s.duration >= 0) || !std::isfinite(s.duration)) {
        fail(s.action + " is a durative action and needs a duration of zero or more, the step gives " +
             time_str(s.duration));
      } else if (s.duration > 0 && s.duration < options_.epsilon * (1 - 1e-6)) {
        fail("its duration " + time_str(s.duration) + " is shorter than the tolerance " + number_str(options_.epsilon) +
             ", so its start and end would be one happening");
      }
      g.end = s.time + s.duration;
    } else {
      if (s.duration != 0) {
        report_.warnings.push_back(g.label + ": " + s.action + " is instantaneous; the duration " +
                                   time_str(s.duration) + " is ignored");
      }
      g.end = s.time;
    }
    if (!ok) return false;

    split(g.action->condition, Moment::Start, false, g.conditions);
    g.reported.assign(g.conditions.size(), false);
    Bindings b = g.bindings;
    effects(g.action->effect, Moment::Start, false, b, -1, g);
    return true;
  }

 private:
  /// The conjuncts of a (timed) condition with their moments; `timed` says a wrapper already chose it.
  void split(const Condition& c, Moment moment, bool timed, std::vector<TimedCondition>& out) {
    switch (c.kind) {
      case Condition::Kind::True: return;
      case Condition::Kind::And:
        for (const auto& child : c.children) split(child, moment, timed, out);
        return;
      case Condition::Kind::AtStart: split(c.children.at(0), Moment::Start, true, out); return;
      case Condition::Kind::OverAll: split(c.children.at(0), Moment::OverAll, true, out); return;
      case Condition::Kind::AtEnd: split(c.children.at(0), Moment::End, true, out); return;
      default:
        if (!timed && current_->durative) untimed("condition", c);
        out.push_back({moment, &c});
    }
  }

  void effects(const Effect& e, Moment moment, bool timed, Bindings& b, int conditional, GroundStep& g) {
    switch (e.kind) {
      case Effect::Kind::And:
        for (const auto& child : e.children) effects(child, moment, timed, b, conditional, g);
        return;
      case Effect::Kind::AtStart: effects(e.children.at(0), Moment::Start, true, b, conditional, g); return;
      case Effect::Kind::AtEnd: effects(e.children.at(0), Moment::End, true, b, conditional, g); return;
      case Effect::Kind::Forall:
        world_.for_each_binding(e.variables, b, [&] {
          effects(e.children.at(0), moment, timed, b, conditional, g);
          return true;
        });
        return;
      case Effect::Kind::When: {
        ConditionalEffect ce;
        // A when inside a when needs both conditions.
        if (conditional >= 0) ce.parts = g.conditionals[conditional].parts;
        split(e.condition, moment, timed || !g.action->durative, ce.parts);
        ce.bindings = b;
        g.conditionals.push_back(std::move(ce));
        effects(e.children.at(0), moment, timed, b, static_cast<int>(g.conditionals.size()) - 1, g);
        return;
      }
      default:
        if (!timed && g.action->durative) {
          untimed("effect", e);
          moment = Moment::End;
        }
        if (moment == Moment::Start && conditional >= 0) {
          for (const auto& part : g.conditionals[conditional].parts) {
            if (part.moment != Moment::Start && noted_.insert(g.action->name + "/future").second) {
              report_.errors.push_back("action " + g.action->name +
                                       ": an at start effect depends on a condition decided later (over all or "
                                       "at end)");
            }
          }
        }
        g.effects.push_back({moment, &e, b, conditional});
    }
  }

  template <class Node>
  void untimed(const char* what, const Node& node) {
    if (!noted_.insert(current_->name + "/" + what).second) return;
    Bindings none;
    report_.warnings.push_back("durative action " + current_->name + ": the " + what + " " + show(node, none) +
                               " is not marked at start, over all or at end; taken as " +
                               (std::string(what) == "effect" ? "at end" : "at start"));
  }

  const World& world_;
  const ValidateOptions& options_;
  ValidationReport& report_;
  const pddl::Action* current_ = nullptr;
  std::set<std::string> noted_;  // warnings given once per action
};

// ---------------------------------------------------------------------------------------------
// Execution, happening by happening

struct Snap {
  enum class Kind { Instant, Start, End, Til } kind;
  double time;
  GroundStep* step = nullptr;
  const pddl::InitElement* til = nullptr;

  Moment moment() const { return kind == Kind::End ? Moment::End : Moment::Start; }

  /// "the start of step 3 (...)", "step 3 (...)", "the timed initial literal (at 25.000 (p a))".
  std::string describe() const {
    switch (kind) {
      case Kind::Instant: return step->label;
      case Kind::Start: return "the start of " + step->label;
      case Kind::End: return "the end of " + step->label;
      case Kind::Til: return "the timed initial literal " + til_text(*til);
    }
    return "?";
  }
  std::string name() const {
    return kind == Kind::Til ? "the timed initial literal at " + time_str(time)
                             : "step " + std::to_string(step->number);
  }

  static std::string til_text(const pddl::InitElement& til) {
    std::string atom = ground_key(til.atom.predicate, til.atom.args, {});
    return "(at " + time_str(til.value) + " " + (til.negated ? "(not " + atom + ")" : atom) + ")";
  }
};

struct NumericUpdate {
  std::string fluent;
  Effect::Kind op;
  double value;
};

/// What one snap does to the state, computed in the state before its happening.
struct Change {
  std::set<std::string> adds, dels;
  std::vector<NumericUpdate> updates;
  Footprint footprint;
};

class Executor {
 public:
  Executor(const World& world, const ValidateOptions& options, ValidationReport& report)
      : world_(world), options_(options), report_(report) {}

  void run(std::vector<GroundStep>& steps) {
    State state = initial_state();
    std::vector<std::vector<Snap>> happenings = schedule(steps);
    std::vector<GroundStep*> open;  // durative steps whose over all conditions are in force
    for (std::size_t k = 0; k < happenings.size(); ++k) {
      const auto& h = happenings[k];
      bool ok = true;
      std::vector<std::vector<std::string>> failures(h.size());
      for (std::size_t i = 0; i < h.size(); ++i) ok &= check(h[i], state, failures[i]);
      std::vector<Change> changes(h.size());
      for (std::size_t i = 0; i < h.size(); ++i) ok &= effects(h[i], state, changes[i]);
      // A snap in a mutex pair may fail its conditions because of the other snap (a pick planned
      // at the very end of the move it needs): the mutex is its error, not the symptom.
      std::vector<bool> in_mutex(h.size(), false);
      ok &= check_mutex(h, changes, in_mutex);
      for (std::size_t i = 0; i < h.size(); ++i) {
        if (in_mutex[i]) continue;
        for (auto& f : failures[i]) error(std::move(f));
      }
      if (!ok && !options_.keep_going) return stop(h.front().time);

      // In place: the happening's conditions were all read above, so the state before it is no
      // longer needed (copying it per happening made validation quadratic in the plan's length).
      state.derived.reset();
      apply(changes, state);
      if (options_.trace) trace(h, changes);

      // Starts first: a zero-duration step starts and ends in this happening and is not left open.
      for (const auto& snap : h)
        if (snap.kind == Snap::Kind::Start) open.push_back(snap.step);
      for (const auto& snap : h)
        if (snap.kind == Snap::Kind::End) open.erase(std::remove(open.begin(), open.end(), snap.step), open.end());
      for (GroundStep* g : open) ok &= check_invariants(*g, state, h);
      if (!ok && !options_.keep_going) return stop(h.front().time);
    }
    check_goal(state);
  }

 private:
  State initial_state() {
    State s;
    for (const auto& e : world_.problem().init) {
      switch (e.kind) {
        case pddl::InitElement::Kind::Atom: s.atoms.insert(ground_key(e.atom.predicate, e.atom.args, {})); break;
        case pddl::InitElement::Kind::FluentValue:
          s.fluents[ground_key(e.atom.predicate, e.atom.args, {})] = e.value;
          break;
        case pddl::InitElement::Kind::TimedLiteral: break;
      }
    }
    return s;
  }

  bool simultaneous(double a, double b) const {
    double gap = std::fabs(a - b);
    // The slack keeps 10.001 - 10.000 (0.000999999...) apart at a tolerance of 0.001.
    return gap < options_.epsilon * (1 - 1e-6) || gap <= 1e-9 * std::max(1.0, std::fabs(a));
  }

  std::vector<std::vector<Snap>> schedule(std::vector<GroundStep>& steps) {
    std::vector<Snap> snaps;
    for (auto& g : steps) {
      if (g.durative()) {
        snaps.push_back({Snap::Kind::Start, g.start, &g, nullptr});
        snaps.push_back({Snap::Kind::End, g.end, &g, nullptr});
      } else {
        snaps.push_back({Snap::Kind::Instant, g.start, &g, nullptr});
      }
    }
    // Timed literals after the plan's end change nothing the plan is judged by.
    for (const auto& e : world_.problem().init) {
      if (e.kind != pddl::InitElement::Kind::TimedLiteral) continue;
      if (e.value <= report_.makespan || simultaneous(e.value, report_.makespan)) {
        snaps.push_back({Snap::Kind::Til, e.value, nullptr, &e});
      } else {
        report_.warnings.push_back("the timed initial literal " + Snap::til_text(e) + " comes after the plan's end (" +
                                   time_str(report_.makespan) + ") and is not applied");
      }
    }
    std::stable_sort(snaps.begin(), snaps.end(), [](const Snap& a, const Snap& b) { return a.time < b.time; });
    std::vector<std::vector<Snap>> happenings;
    for (const auto& s : snaps) {
      if (happenings.empty() || !simultaneous(happenings.back().front().time, s.time)) happenings.emplace_back();
      happenings.back().push_back(s);
    }
    return happenings;
  }

  void error(const std::string& message) { report_.errors.push_back(message); }

  /// The snap's conditions and, for a start, its duration, in the state before its happening; decides
  /// the parts of its conditional effects that belong to this moment.
  bool check(const Snap& snap, const State& state, std::vector<std::string>& failures) {
    if (snap.kind == Snap::Kind::Til) return true;
    GroundStep& g = *snap.step;
    Evaluator ev(world_, state, duration_of(g));
    bool ok = true;
    if (snap.kind == Snap::Kind::Start) ok &= check_duration(g, ev);
    Moment m = snap.moment();
    for (const auto& tc : g.conditions) {
      if (tc.moment != m) continue;
      Bindings b = g.bindings;
      if (ev.holds(*tc.condition, b)) continue;
      std::vector<FailedPart> parts;
      ev.why_not(*tc.condition, b, parts);
      failures.push_back(g.label + ": " + moment_str(m, g.durative()) + (g.durative() ? " condition " : " ") +
                         Evaluator::does_not_hold(parts, m == Moment::End ? " at " + time_str(snap.time) : ""));
      ok = false;
    }
    for (auto& ce : g.conditionals) {
      if (m == Moment::Start) ce.holds = true;
      for (const auto& part : ce.parts) {
        if (part.moment != m || !ce.holds) continue;
        Bindings b = ce.bindings;
        ce.holds = ev.holds(*part.condition, b);
      }
    }
    return ok;
  }

  static std::optional<double> duration_of(const GroundStep& g) {
    if (!g.durative()) return std::nullopt;
    return g.step->duration;
  }

  bool check_duration(const GroundStep& g, const Evaluator& ev) {
    bool ok = true;
    for (const auto& dc : g.action->duration) {
      std::string text = std::string("(") + op_str(dc.op) + " ?duration " + show(dc.value, g.bindings) + ")";
      auto bound = ev.value(dc.value, g.bindings);
      if (!bound) {
        std::vector<std::string> values;
        ev.values_of(dc.value, g.bindings, values);
        error(g.label + ": the duration constraint " + text + " is undefined [" + join(values, ", ") + "]");
        ok = false;
        continue;
      }
      // Within the tolerance: plans print durations with three decimals (and a duration computed as
      // the difference of two times may be a rounding error above it).
      double d = g.step->duration, tol = options_.epsilon * (1 + 1e-6);
      bool holds = false;
      switch (dc.op) {
        case CompareOp::Eq: holds = std::fabs(d - *bound) <= tol; break;
        case CompareOp::Le:
        case CompareOp::Lt: holds = d <= *bound + tol; break;
        case CompareOp::Ge:
        case CompareOp::Gt: holds = d >= *bound - tol; break;
      }
      if (holds) continue;
      error(g.label + ": its duration " + time_str(d) + " does not satisfy " + text +
            (dc.value.kind == NumExpr::Kind::Number ? "" : " [the bound is " + number_str(*bound) + "]"));
      ok = false;
    }
    return ok;
  }

  /// The snap's effects (those whose conditions hold) and its footprint, in the state before.
  bool effects(const Snap& snap, const State& state, Change& out) {
    Footprint& fp = out.footprint;
    if (snap.kind == Snap::Kind::Til) {
      std::string atom = ground_key(snap.til->atom.predicate, snap.til->atom.args, {});
      (snap.til->negated ? out.dels : out.adds).insert(atom);
      (snap.til->negated ? fp.dels : fp.adds).insert(atom);
      return true;
    }
    GroundStep& g = *snap.step;
    Moment m = snap.moment();
    Evaluator ev(world_, state, duration_of(g));
    for (const auto& tc : g.conditions) {
      Bindings b = g.bindings;
      if (tc.moment == m) collect_reads(world_, *tc.condition, b, fp);
    }
    if (snap.kind == Snap::Kind::Start) {
      for (const auto& dc : g.action->duration) collect_reads(dc.value, g.bindings, fp);
    }
    for (const auto& ce : g.conditionals) {
      for (const auto& part : ce.parts) {
        Bindings b = ce.bindings;
        if (part.moment == m) collect_reads(world_, *part.condition, b, fp);
      }
    }
    bool ok = true;
    for (const auto& ge : g.effects) {
      if (ge.moment != m) continue;
      if (ge.conditional >= 0) {
        const ConditionalEffect& ce = g.conditionals[ge.conditional];
        if (!ce.holds) continue;
      }
      const Effect& e = *ge.effect;
      std::string target = ground_key(e.atom.predicate, e.atom.args, ge.bindings);
      if (e.kind == Effect::Kind::Add || e.kind == Effect::Kind::Delete) {
        if (world_.is_derived(e.atom.predicate)) {
          error(g.label + ": the effect " + show(e, ge.bindings) + " changes a derived predicate");
          ok = false;
          continue;
        }
        (e.kind == Effect::Kind::Add ? out.adds : out.dels).insert(target);
        (e.kind == Effect::Kind::Add ? fp.adds : fp.dels).insert(target);
        continue;
      }
      if (!is_numeric_effect(e.kind)) continue;
      collect_reads(e.value, ge.bindings, fp);
      Update kind =
          e.kind == Effect::Kind::Increase || e.kind == Effect::Kind::Decrease ? Update::Additive : Update::Assign;
      auto [it, fresh] = fp.fluent_writes.emplace(target, kind);
      if (!fresh && it->second != kind) it->second = Update::Assign;
      auto v = ev.value(e.value, ge.bindings);
      std::string where = g.label + ": the " + (g.durative() ? moment_str(m, true) + std::string(" ") : "") +
                          "effect " + show(e, ge.bindings);
      if (!v) {
        std::vector<std::string> values;
        ev.values_of(e.value, ge.bindings, values);
        error(where + " has an undefined value" + (values.empty() ? "" : " [" + join(values, ", ") + "]"));
        ok = false;
        continue;
      }
      if (e.kind != Effect::Kind::Assign && !state.fluents.count(target)) {
        error(where + " changes " + target + ", which is undefined");
        ok = false;
        continue;
      }
      if (e.kind == Effect::Kind::ScaleDown && *v == 0) {
        error(where + " divides by zero");
        ok = false;
        continue;
      }
      out.updates.push_back({target, e.kind, *v});
    }
    return ok;
  }

  /// Why `x`'s effects interfere with `y`'s conditions or effects, if they do.
  static std::optional<std::string> threat(const Snap& x, const Footprint& fx, const Snap& y, const Footprint& fy) {
    for (const auto& a : fx.dels) {
      if (fy.adds.count(a)) return x.describe() + " deletes " + a + ", which " + y.describe() + " adds";
      if (fy.reads_atom(a)) return x.describe() + " deletes " + a + ", which " + y.describe() + " needs";
    }
    for (const auto& a : fx.adds) {
      if (fy.reads_atom(a)) return x.describe() + " adds " + a + ", which " + y.describe() + " needs";
    }
    for (const auto& [f, kind] : fx.fluent_writes) {
      if (fy.reads_fluent(f)) return x.describe() + " changes " + f + ", which " + y.describe() + " reads";
      auto it = fy.fluent_writes.find(f);
      if (it != fy.fluent_writes.end() && (kind == Update::Assign || it->second == Update::Assign)) {
        return x.describe() + " and " + y.describe() + " both change " + f + " in ways that do not commute";
      }
    }
    return std::nullopt;
  }

  bool check_mutex(const std::vector<Snap>& h, const std::vector<Change>& changes, std::vector<bool>& in_mutex) {
    bool ok = true;
    for (std::size_t i = 0; i < h.size(); ++i) {
      for (std::size_t j = i + 1; j < h.size(); ++j) {
        if (h[i].kind == Snap::Kind::Til && h[j].kind == Snap::Kind::Til) continue;
        if (h[i].step && h[i].step == h[j].step) continue;  // a zero-duration step's start and end
        auto why = threat(h[i], changes[i].footprint, h[j], changes[j].footprint);
        if (!why) why = threat(h[j], changes[j].footprint, h[i], changes[i].footprint);
        if (!why) continue;
        in_mutex[i] = in_mutex[j] = true;
        std::string names;
        if (h[i].kind == Snap::Kind::Til || h[j].kind == Snap::Kind::Til) {
          names =
              h[i].kind == Snap::Kind::Til ? h[j].name() + " and " + h[i].name() : h[i].name() + " and " + h[j].name();
        } else {
          auto [lo, hi] = std::minmax(h[i].step->number, h[j].step->number);
          names = "steps " + std::to_string(lo) + " and " + std::to_string(hi);
        }
        error(names + " are mutex at " + time_str(h[i].time) + ": " + *why + "; they must be at least " +
              number_str(options_.epsilon) + " apart");
        ok = false;
      }
    }
    return ok;
  }

  /// Deletes before adds (PDDL 2.1: an action that deletes and adds an atom leaves it true); numeric
  /// values were computed in the state before.
  static void apply(const std::vector<Change>& changes, State& next) {
    for (const auto& c : changes) {
      for (const auto& a : c.dels) next.atoms.erase(a);
    }
    for (const auto& c : changes) next.atoms.insert(c.adds.begin(), c.adds.end());
    for (const auto& c : changes) {
      for (const auto& u : c.updates) {
        double& f = next.fluents[u.fluent];
        switch (u.op) {
          case Effect::Kind::Assign: f = u.value; break;
          case Effect::Kind::Increase: f += u.value; break;
          case Effect::Kind::Decrease: f -= u.value; break;
          case Effect::Kind::ScaleUp: f *= u.value; break;
          case Effect::Kind::ScaleDown: f /= u.value; break;
          default: break;
        }
      }
    }
  }

  void trace(const std::vector<Snap>& h, const std::vector<Change>& changes) {
    for (std::size_t i = 0; i < h.size(); ++i) {
      report_.trace.push_back(time_str(h[i].time) + ": " + h[i].describe());
      for (const auto& a : changes[i].dels) report_.trace.push_back("  - " + a);
      for (const auto& a : changes[i].adds) report_.trace.push_back("  + " + a);
      for (const auto& u : changes[i].updates) {
        const char* op = u.op == Effect::Kind::Assign     ? ":="
                         : u.op == Effect::Kind::Increase ? "+="
                         : u.op == Effect::Kind::Decrease ? "-="
                         : u.op == Effect::Kind::ScaleUp  ? "*="
                                                          : "/=";
        report_.trace.push_back("  " + u.fluent + " " + op + " " + number_str(u.value));
      }
    }
  }

  /// The over all conditions of an open step in the state after happening `h`.
  bool check_invariants(GroundStep& g, const State& state, const std::vector<Snap>& h) {
    Evaluator ev(world_, state, duration_of(g));
    bool ok = true;
    for (std::size_t i = 0; i < g.conditions.size(); ++i) {
      const auto& tc = g.conditions[i];
      if (tc.moment != Moment::OverAll) continue;
      Bindings b = g.bindings;
      if (ev.holds(*tc.condition, b)) continue;
      ok = false;
      if (g.reported[i]) continue;
      g.reported[i] = true;
      std::vector<FailedPart> parts;
      std::vector<std::string> by;
      ev.why_not(*tc.condition, b, parts);
      for (const auto& s : h) by.push_back(s.describe());
      error(g.label + ": over all condition " +
            Evaluator::does_not_hold(
                parts, " after the happening at " + time_str(h.front().time) + " (" + join(by, ", ") + ")"));
    }
    for (auto& ce : g.conditionals) {
      for (const auto& part : ce.parts) {
        if (part.moment != Moment::OverAll || !ce.holds) continue;
        Bindings b = ce.bindings;
        ce.holds = ev.holds(*part.condition, b);
      }
    }
    return ok;
  }

  void stop(double time) {
    report_.warnings.push_back("execution stopped at the happening at " + time_str(time) +
                               "; the later steps and the goal were not checked");
  }

  void check_goal(const State& state) {
    Evaluator ev(world_, state);
    ev.set_total_time(report_.makespan);
    Bindings b;
    const Condition& goal = world_.problem().goal;
    if (!ev.holds(goal, b)) {
      std::vector<FailedPart> parts;
      ev.why_not(goal, b, parts);
      for (const auto& p : parts) {
        error("goal " + Evaluator::does_not_hold({p}, " at the end of the plan (" + time_str(report_.makespan) + ")"));
      }
    }
    if (world_.problem().metric) report_.metric = ev.value(world_.problem().metric->expr, b);
  }

  const World& world_;
  const ValidateOptions& options_;
  ValidationReport& report_;
};

}  // namespace

std::string ValidationReport::summary() const {
  std::string out;
  if (valid) {
    out = "Plan valid, makespan " + time_str(makespan);
    if (metric) out += ", metric " + number_str(*metric);
    out += "\n";
  } else {
    out = "Plan invalid (" + std::to_string(errors.size()) + " error" + (errors.size() == 1 ? "" : "s") + "):\n";
    for (const auto& e : errors) out += "  " + e + "\n";
  }
  for (const auto& w : warnings) out += "warning: " + w + "\n";
  return out;
}

ValidationReport validate(const pddl::Domain& domain, const pddl::Problem& problem, const Plan& plan,
                          const ValidateOptions& options) {
  ValidationReport report;
  report.makespan = plan.makespan();
  World world(domain, problem);
  if (!world.stratification_error().empty()) {
    report.errors.push_back(world.stratification_error());
    return report;
  }
  if (!problem.domain_name.empty() && problem.domain_name != domain.name) {
    report.warnings.push_back("the problem " + problem.name + " is for the domain " + problem.domain_name + ", not " +
                              domain.name);
  }
  std::vector<GroundStep> steps(plan.steps.size());
  StepCompiler compiler(world, options, report);
  bool ok = true;
  for (std::size_t i = 0; i < plan.steps.size(); ++i) ok &= compiler.compile(i, plan.steps[i], steps[i]);
  // A step that cannot be grounded leaves no meaningful states to check the others in.
  if (ok && report.errors.empty()) Executor(world, options, report).run(steps);
  report.valid = report.errors.empty();
  return report;
}

}  // namespace restock::planner
