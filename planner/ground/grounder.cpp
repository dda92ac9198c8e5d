#include "planner/ground/grounder.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <iterator>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "planner/formula.h"
#include "reasoner/engine.h"

namespace restock::planner {

using namespace pddl;

std::string GroundAction::label() const {
  std::string out = "(" + name;
  for (const auto& a : args) out += " " + a;
  return out + ")";
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::size_t kMaxAlternatives = 64;

std::string atom_key(const std::string& pred, const std::vector<std::string>& args) {
  std::string k = "(" + pred;
  for (const auto& a : args) k += " " + a;
  return k + ")";
}

std::string quote(const std::string& s) { return "\"" + s + "\""; }

/// A literal of the relaxed exploration, already in Datalog syntax.
struct RLiteral {
  std::string text;
};

/// One alternative of a relaxed condition: its literals and the variables it introduces.
struct RConj {
  std::vector<std::string> literals;
  std::vector<std::pair<std::string, std::vector<std::string>>> typed_vars;  // Datalog var, PDDL types
};
using RDnf = std::vector<RConj>;

RDnf product(const RDnf& a, const RDnf& b) {
  RDnf out;
  if (a.size() * b.size() > kMaxAlternatives) return {RConj{}};  // too big: over-approximate as true
  for (const auto& x : a)
    for (const auto& y : b) {
      RConj c = x;
      c.literals.insert(c.literals.end(), y.literals.begin(), y.literals.end());
      c.typed_vars.insert(c.typed_vars.end(), y.typed_vars.begin(), y.typed_vars.end());
      out.push_back(std::move(c));
    }
  return out;
}

RDnf unite(RDnf a, const RDnf& b) {
  a.insert(a.end(), b.begin(), b.end());
  if (a.size() > kMaxAlternatives) return {RConj{}};
  return a;
}

class Grounder {
 public:
  Grounder(const Domain& d, const Problem& p, reasoner::Diagnostics& diag) : d_(d), p_(p), diag_(diag) {
    index_types();
    index_symbols();
  }

  std::string relaxed_program();
  std::optional<GroundTask> run(GroundingStats* stats);

 private:
  // --- types and objects ---------------------------------------------------------------------
  void index_types() {
    for (const auto& t : d_.types)
      parents_[t.name] = t.parents.empty() ? std::vector<std::string>{"object"} : t.parents;
    auto add_object = [&](const TypedName& o) {
      if (!object_set_.insert(o.name).second) return;
      objects_.push_back(o.name);
      std::set<std::string> seen;
      std::function<void(const std::string&)> up = [&](const std::string& t) {
        if (!seen.insert(t).second) return;
        members_[t].insert(o.name);
        auto it = parents_.find(t);
        if (it != parents_.end())
          for (const auto& p : it->second) up(p);
      };
      for (const auto& t : o.types) up(t);
      members_["object"].insert(o.name);
    };
    for (const auto& c : d_.constants) add_object(c);
    for (const auto& o : p_.objects) add_object(o);
  }

  std::vector<std::string> objects_of(const std::vector<std::string>& types) const {
    std::set<std::string> out;
    for (const auto& t : types) {
      auto it = members_.find(t.empty() ? "object" : t);
      if (it != members_.end()) out.insert(it->second.begin(), it->second.end());
    }
    if (types.empty()) out.insert(objects_.begin(), objects_.end());
    return {out.begin(), out.end()};
  }

  std::string type_relation(const std::vector<std::string>& types) {
    std::vector<std::string> key = types;
    if (key.empty()) key = {"object"};
    std::sort(key.begin(), key.end());
    std::string name;
    for (const auto& t : key) name += t + "|";
    auto it = type_relations_.find(name);
    if (it != type_relations_.end()) return it->second;
    std::string rel = "type" + std::to_string(type_relations_.size());
    type_relations_[name] = rel;
    type_members_[rel] = objects_of(key);
    return rel;
  }

  // --- predicates and functions --------------------------------------------------------------
  void index_symbols() {
    for (std::size_t i = 0; i < d_.predicates.size(); ++i) pred_rel_[d_.predicates[i].name] = "p" + std::to_string(i);
    for (const auto& dp : d_.derived) derived_.insert(dp.predicate);
    std::function<void(const Effect&)> scan = [&](const Effect& e) {
      switch (e.kind) {
        case Effect::Kind::Add:
        case Effect::Kind::Delete: changed_.insert(e.atom.predicate); break;
        case Effect::Kind::Assign:
        case Effect::Kind::Increase:
        case Effect::Kind::Decrease:
        case Effect::Kind::ScaleUp:
        case Effect::Kind::ScaleDown: changed_functions_.insert(e.atom.predicate); break;
        default: break;
      }
      for (const auto& c : e.children) scan(c);
    };
    for (const auto& a : d_.actions) scan(a.effect);
    for (const auto& i : p_.init) {
      if (i.kind == InitElement::Kind::Atom) init_.insert(atom_key(i.atom.predicate, names(i.atom.args, {})));
      if (i.kind == InitElement::Kind::TimedLiteral) changed_.insert(i.atom.predicate);
      if (i.kind == InitElement::Kind::FluentValue)
        init_values_[atom_key(i.atom.predicate, names(i.atom.args, {}))] = i.value;
    }
  }

  bool is_static(const std::string& pred) const { return !changed_.count(pred) && !derived_.count(pred); }

  using Subst = std::map<std::string, std::string>;

  static std::vector<std::string> names(const std::vector<Term>& terms, const Subst& s) {
    std::vector<std::string> out;
    for (const auto& t : terms) {
      if (t.is_variable) {
        auto it = s.find(t.name);
        out.push_back(it == s.end() ? t.name : it->second);
      } else {
        out.push_back(t.name);
      }
    }
    return out;
  }

  // --- the relaxed exploration as Datalog ----------------------------------------------------
  struct Scope {
    std::map<std::string, std::string> vars;  // PDDL variable -> Datalog variable
    int* fresh;
    std::string bind(const std::string& v) {
      std::string name = "V" + std::to_string((*fresh)++);
      vars[v] = name;
      return name;
    }
    std::string term(const Term& t) const {
      if (!t.is_variable) return quote(t.name);
      auto it = vars.find(t.name);
      return it == vars.end() ? "_" : it->second;
    }
  };

  std::string atom_literal(const Atom& a, const Scope& scope) {
    std::string out = pred_rel_.at(a.predicate) + "(";
    for (std::size_t i = 0; i < a.args.size(); ++i) out += (i ? ", " : "") + scope.term(a.args[i]);
    return out + ")";
  }

  // Relaxed condition: negations, numeric comparisons and universal parts count as true; with
  // `durative`, at-end parts are left out (they may be achieved by the action's own start).
  RDnf relax(const Condition& c, bool positive, Scope& scope) {
    switch (c.kind) {
      case Condition::Kind::True: return positive ? RDnf{RConj{}} : RDnf{};
      case Condition::Kind::Atom: {
        if (!positive) return {RConj{}};
        RConj conj;
        conj.literals.push_back(atom_literal(c.atom, scope));
        return {conj};
      }
      case Condition::Kind::Equals: {
        RConj conj;
        std::string l = scope.term(c.left), r = scope.term(c.right);
        if (l != "_" && r != "_") conj.literals.push_back(l + (positive ? " = " : " != ") + r);
        return {conj};
      }
      case Condition::Kind::Compare: return {RConj{}};
      case Condition::Kind::Not: return relax(c.children[0], !positive, scope);
      case Condition::Kind::And:
      case Condition::Kind::Or: {
        bool conjunctive = (c.kind == Condition::Kind::And) == positive;
        RDnf acc = conjunctive ? RDnf{RConj{}} : RDnf{};
        for (const auto& child : c.children) {
          RDnf part = relax(child, positive, scope);
          acc = conjunctive ? product(acc, part) : unite(acc, part);
        }
        return acc;
      }
      case Condition::Kind::Imply: {
        // a -> b  ==  !a | b
        RDnf na = relax(c.children[0], !positive, scope);
        RDnf b = relax(c.children[1], positive, scope);
        return positive ? unite(na, b) : product(relax(c.children[0], true, scope), relax(c.children[1], false, scope));
      }
      case Condition::Kind::Exists:
      case Condition::Kind::Forall: {
        bool existential = (c.kind == Condition::Kind::Exists) == positive;
        if (!existential) return {RConj{}};
        Scope inner = scope;
        std::vector<std::pair<std::string, std::vector<std::string>>> typed;
        for (const auto& v : c.variables) typed.emplace_back(inner.bind(v.name), v.types);
        *scope.fresh = *inner.fresh;
        RDnf body = relax(c.children[0], positive, inner);
        for (auto& conj : body) conj.typed_vars.insert(conj.typed_vars.end(), typed.begin(), typed.end());
        return body;
      }
      case Condition::Kind::AtStart:
      case Condition::Kind::OverAll: return relax(c.children[0], positive, scope);
      case Condition::Kind::AtEnd: return {RConj{}};
    }
    return {RConj{}};
  }

  std::string rule(const std::string& head, const std::vector<std::string>& first, const RConj& conj) {
    std::vector<std::string> body = first;
    body.insert(body.end(), conj.literals.begin(), conj.literals.end());
    for (const auto& [var, types] : conj.typed_vars) body.push_back(type_relation(types) + "(" + var + ")");
    if (body.empty()) return head + ".\n";
    std::string out = head + " :- ";
    for (std::size_t i = 0; i < body.size(); ++i) out += (i ? ", " : "") + body[i];
    return out + ".\n";
  }

  void effect_rules(const Effect& e, const std::string& action_atom, RDnf conds, Scope& scope,
                    std::ostringstream& out) {
    switch (e.kind) {
      case Effect::Kind::And:
      case Effect::Kind::AtStart:
      case Effect::Kind::AtEnd:
        for (const auto& c : e.children) effect_rules(c, action_atom, conds, scope, out);
        return;
      case Effect::Kind::Forall: {
        Scope inner = scope;
        std::vector<std::pair<std::string, std::vector<std::string>>> typed;
        for (const auto& v : e.variables) typed.emplace_back(inner.bind(v.name), v.types);
        *scope.fresh = *inner.fresh;
        for (auto& c : conds) c.typed_vars.insert(c.typed_vars.end(), typed.begin(), typed.end());
        for (const auto& c : e.children) effect_rules(c, action_atom, conds, inner, out);
        return;
      }
      case Effect::Kind::When: {
        RDnf when = relax(e.condition, true, scope);
        RDnf both = product(conds, when);
        for (const auto& c : e.children) effect_rules(c, action_atom, both, scope, out);
        return;
      }
      case Effect::Kind::Add:
        for (const auto& c : conds) out << rule(atom_literal(e.atom, scope), {action_atom}, c);
        return;
      default: return;
    }
  }

  void declare(std::ostringstream& out, const std::string& rel, std::size_t arity) {
    out << ".decl " << rel << "(";
    for (std::size_t i = 0; i < arity; ++i) out << (i ? ", " : "") << "x" << i << ": symbol";
    out << ")\n";
  }

  // --- grounding proper ----------------------------------------------------------------------
  std::optional<AtomId> atom_id(const std::string& key, bool create) {
    auto it = atom_ids_.find(key);
    if (it != atom_ids_.end()) return it->second;
    if (!create) return std::nullopt;
    AtomId id = static_cast<AtomId>(task_.atom_names.size());
    atom_ids_[key] = id;
    task_.atom_names.push_back(key);
    task_.init.push_back(init_.count(key) > 0);
    task_.derived.push_back(false);
    return id;
  }

  /// A ground atom as a formula: static atoms are decided now, unreachable ones are false.
  Formula atom_formula(const std::string& pred, const std::vector<std::string>& args) {
    Formula f;
    std::string key = atom_key(pred, args);
    if (is_static(pred)) {
      f.kind = init_.count(key) ? Formula::Kind::True : Formula::Kind::False;
      return f;
    }
    if (!reachable_.count(key)) {
      f.kind = Formula::Kind::False;
      return f;
    }
    f.kind = Formula::Kind::Atom;
    f.atom = *atom_id(key, true);
    if (derived_.count(pred)) task_.derived[f.atom] = true;
    if (mentions_) mentions_->push_back(f.atom);
    return f;
  }

  static Formula constant(bool value) {
    Formula f;
    f.kind = value ? Formula::Kind::True : Formula::Kind::False;
    return f;
  }

  static Formula negate(Formula f) {
    switch (f.kind) {
      case Formula::Kind::True: return constant(false);
      case Formula::Kind::False: return constant(true);
      case Formula::Kind::Atom: f.kind = Formula::Kind::NotAtom; return f;
      case Formula::Kind::NotAtom: f.kind = Formula::Kind::Atom; return f;
      case Formula::Kind::And:
      case Formula::Kind::Or: {
        Formula g;
        g.kind = f.kind == Formula::Kind::And ? Formula::Kind::Or : Formula::Kind::And;
        for (auto& c : f.children) g.children.push_back(negate(std::move(c)));
        return simplify(std::move(g));
      }
      case Formula::Kind::Compare:
        switch (f.op) {
          case CompareOp::Lt: f.op = CompareOp::Ge; return f;
          case CompareOp::Le: f.op = CompareOp::Gt; return f;
          case CompareOp::Ge: f.op = CompareOp::Lt; return f;
          case CompareOp::Gt: f.op = CompareOp::Le; return f;
          case CompareOp::Eq: {
            Formula g;
            g.kind = Formula::Kind::Or;
            Formula lt = f, gt = f;
            lt.op = CompareOp::Lt;
            gt.op = CompareOp::Gt;
            g.children = {lt, gt};
            return g;
          }
        }
    }
    return f;
  }

  static Formula simplify(Formula f) {
    if (f.kind != Formula::Kind::And && f.kind != Formula::Kind::Or) return f;
    bool is_and = f.kind == Formula::Kind::And;
    std::vector<Formula> kept;
    for (auto& c : f.children) {
      if (c.kind == Formula::Kind::True) {
        if (is_and) continue;
        return constant(true);
      }
      if (c.kind == Formula::Kind::False) {
        if (!is_and) continue;
        return constant(false);
      }
      if (c.kind == f.kind) {
        for (auto& g : c.children) kept.push_back(std::move(g));
      } else {
        kept.push_back(std::move(c));
      }
    }
    if (kept.empty()) return constant(is_and);
    if (kept.size() == 1) return std::move(kept.front());
    f.children = std::move(kept);
    return f;
  }

  /// The expression with the substitution's objects, as PDDL: "(/ 10 (dist a b))".
  std::string show(const NumExpr& e, const Subst& s) {
    switch (e.kind) {
      case NumExpr::Kind::Number: {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%g", e.value);
        return buf;
      }
      case NumExpr::Kind::Duration: return "?duration";
      case NumExpr::Kind::TotalTime: return "total-time";
      case NumExpr::Kind::Fluent: {
        std::string out = "(" + e.function;
        for (const auto& n : names(e.args, s)) out += " " + n;
        return out + ")";
      }
      default: break;
    }
    std::string out = e.kind == NumExpr::Kind::Add   ? "(+"
                      : e.kind == NumExpr::Kind::Sub ? "(-"
                      : e.kind == NumExpr::Kind::Mul ? "(*"
                      : e.kind == NumExpr::Kind::Div ? "(/"
                                                     : "(-";
    for (const auto& o : e.operands) out += " " + show(o, s);
    return out + ")";
  }

  /// The values of the static fluents an expression reads ("(dist a b) = 0", "(dist r1 b) is
  /// undefined"); `undefined` tells whether one has no value.
  void static_values(const NumExpr& e, const Subst& s, std::vector<std::string>& out, bool& undefined) {
    if (e.kind == NumExpr::Kind::Fluent) {
      std::string key = atom_key(e.function, names(e.args, s));
      auto it = init_values_.find(key);
      std::string text = show(e, s);
      if (it == init_values_.end()) {
        undefined = true;
        text += " is undefined";
      } else {
        char buf[32];
        std::snprintf(buf, sizeof buf, " = %g", it->second);
        text += buf;
      }
      if (std::find(out.begin(), out.end(), text) == out.end()) out.push_back(text);
      return;
    }
    for (const auto& o : e.operands) static_values(o, s, out, undefined);
  }

  /// A ground action whose duration the problem fixes (constants and static fluents) and which no
  /// duration meets: negative, contradictory bounds, undefined (a fluent without a value, a
  /// division by zero). The search could never start it; it is left out and recorded, so that a
  /// failed search can name it.
  bool leave_out_for_duration(const Action& a, const Subst& s, const GroundAction& g) {
    if (g.duration.empty()) return false;
    for (const auto& [op, term] : g.duration)
      if (term.kind != NumTerm::Kind::Const) return false;
    double lo = 0, hi = std::numeric_limits<double>::infinity();
    std::string reason;
    bool model_error = true;
    const DurationConstraint* at = &a.duration.front();
    for (std::size_t i = 0; i < g.duration.size() && reason.empty(); ++i) {
      const auto& [op, term] = g.duration[i];
      const DurationConstraint& dc = a.duration[i];
      std::string text = std::string("(") + compare_op_text(dc.op) + " ?duration " + show(dc.value, s) + ")";
      at = &dc;
      if (std::isnan(term.value)) {
        std::vector<std::string> values;
        bool undefined = false;
        static_values(dc.value, s, values, undefined);
        std::string list;
        for (const auto& v : values) list += (list.empty() ? "" : ", ") + v;
        reason = "its duration " + text + " is undefined" + (undefined ? "" : " (a division by zero)") +
                 (list.empty() ? "" : " [" + list + "]");
        model_error = !undefined;
        break;
      }
      if (op == CompareOp::Eq) {
        lo = std::max(lo, term.value);
        hi = std::min(hi, term.value);
      } else if (op == CompareOp::Ge || op == CompareOp::Gt) {
        lo = std::max(lo, term.value);
      } else {
        hi = std::min(hi, term.value);
      }
      if (term.value < 0 && op != CompareOp::Ge && op != CompareOp::Gt) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%g", term.value);
        reason = "its duration " + text + " is negative" +
                 (dc.value.kind == NumExpr::Kind::Number ? "" : std::string(" [") + buf + "]");
      } else if (lo > hi + 1e-9) {
        reason = "its duration constraints cannot all hold (the last is " + text + ")";
      }
    }
    if (reason.empty()) return false;
    auto it = std::find_if(task_.left_out.begin(), task_.left_out.end(), [&](const LeftOutActions& l) {
      return l.action == a.name && l.where.line == at->location.line && l.where.column == at->location.column &&
             l.model_error == model_error;
    });
    if (it == task_.left_out.end()) {
      task_.left_out.push_back({a.name, at->location, reason, model_error, 0, {}});
      it = std::prev(task_.left_out.end());
    }
    ++it->groundings;
    if (it->examples.size() < 3) it->examples.push_back(g.label() + ": " + reason);
    return true;
  }

  NumTerm ground_term(const NumExpr& e, const Subst& s) {
    NumTerm t;
    switch (e.kind) {
      case NumExpr::Kind::Number: t.value = e.value; return t;
      case NumExpr::Kind::Duration:
      case NumExpr::Kind::TotalTime: t.kind = NumTerm::Kind::Duration; return t;
      case NumExpr::Kind::Fluent: {
        std::string key = atom_key(e.function, names(e.args, s));
        if (!changed_functions_.count(e.function)) {
          auto it = init_values_.find(key);
          t.value = it == init_values_.end() ? kNaN : it->second;
          return t;
        }
        t.kind = NumTerm::Kind::Fluent;
        t.fluent = fluent_id(key);
        return t;
      }
      default: break;
    }
    t.kind = e.kind == NumExpr::Kind::Add   ? NumTerm::Kind::Add
             : e.kind == NumExpr::Kind::Sub ? NumTerm::Kind::Sub
             : e.kind == NumExpr::Kind::Mul ? NumTerm::Kind::Mul
             : e.kind == NumExpr::Kind::Div ? NumTerm::Kind::Div
                                            : NumTerm::Kind::Neg;
    bool all_const = true;
    for (const auto& o : e.operands) {
      t.operands.push_back(ground_term(o, s));
      all_const = all_const && t.operands.back().kind == NumTerm::Kind::Const;
    }
    if (all_const) {
      static const std::vector<bool> no_atoms;
      static const std::vector<double> no_fluents;
      NumTerm c;
      c.value = evaluate(t, StateView{no_atoms, no_fluents});
      return c;
    }
    return t;
  }

  FluentId fluent_id(const std::string& key) {
    auto it = fluent_ids_.find(key);
    if (it != fluent_ids_.end()) return it->second;
    FluentId id = static_cast<FluentId>(task_.fluent_names.size());
    fluent_ids_[key] = id;
    task_.fluent_names.push_back(key);
    auto v = init_values_.find(key);
    task_.init_fluents.push_back(v == init_values_.end() ? kNaN : v->second);
    return id;
  }

  Formula ground_condition(const Condition& c, Subst& s) {
    switch (c.kind) {
      case Condition::Kind::True: return constant(true);
      case Condition::Kind::Atom: return atom_formula(c.atom.predicate, names(c.atom.args, s));
      case Condition::Kind::Equals: {
        auto l = names({c.left}, s), r = names({c.right}, s);
        return constant(l[0] == r[0]);
      }
      case Condition::Kind::Compare: {
        Formula f;
        f.kind = Formula::Kind::Compare;
        f.op = c.op;
        f.lhs = ground_term(c.lhs, s);
        f.rhs = ground_term(c.rhs, s);
        if (f.lhs.kind == NumTerm::Kind::Const && f.rhs.kind == NumTerm::Kind::Const)
          return constant(compare(c.op, f.lhs.value, f.rhs.value));
        return f;
      }
      case Condition::Kind::Not: return negate(ground_condition(c.children[0], s));
      case Condition::Kind::And:
      case Condition::Kind::Or: {
        Formula f;
        f.kind = c.kind == Condition::Kind::And ? Formula::Kind::And : Formula::Kind::Or;
        for (const auto& child : c.children) {
          // No short-circuit: every atom the condition mentions is recorded (see mentions_).
          f.children.push_back(ground_condition(child, s));
        }
        return simplify(std::move(f));
      }
      case Condition::Kind::Imply: {
        Formula f;
        f.kind = Formula::Kind::Or;
        f.children.push_back(negate(ground_condition(c.children[0], s)));
        f.children.push_back(ground_condition(c.children[1], s));
        return simplify(std::move(f));
      }
      case Condition::Kind::Exists:
      case Condition::Kind::Forall: {
        Formula f;
        f.kind = c.kind == Condition::Kind::Exists ? Formula::Kind::Or : Formula::Kind::And;
        expand(c.variables, 0, s, [&](Subst& inner) { f.children.push_back(ground_condition(c.children[0], inner)); });
        return simplify(std::move(f));
      }
      case Condition::Kind::AtStart:
      case Condition::Kind::OverAll:
      case Condition::Kind::AtEnd: return ground_condition(c.children[0], s);
    }
    return constant(true);
  }

  void expand(const std::vector<TypedName>& vars, std::size_t i, Subst& s, const std::function<void(Subst&)>& each) {
    if (i == vars.size()) {
      each(s);
      return;
    }
    auto saved = s.find(vars[i].name) != s.end() ? std::optional<std::string>(s[vars[i].name]) : std::nullopt;
    for (const auto& o : objects_of(vars[i].types)) {
      s[vars[i].name] = o;
      expand(vars, i + 1, s, each);
    }
    if (saved)
      s[vars[i].name] = *saved;
    else
      s.erase(vars[i].name);
  }

  // Splits a durative action's condition into its at-start, over-all and at-end parts.
  void split_condition(const Condition& c, Subst& s, Formula& start, Formula& over, Formula& end) {
    switch (c.kind) {
      case Condition::Kind::And:
        for (const auto& child : c.children) split_condition(child, s, start, over, end);
        return;
      case Condition::Kind::Forall:
        expand(c.variables, 0, s, [&](Subst& inner) { split_condition(c.children[0], inner, start, over, end); });
        return;
      case Condition::Kind::AtStart:
        mentions_ = &start_mentions_;
        start.children.push_back(ground_condition(c.children[0], s));
        return;
      case Condition::Kind::OverAll:
        mentions_ = &over_mentions_;
        over.children.push_back(ground_condition(c.children[0], s));
        return;
      case Condition::Kind::AtEnd:
        mentions_ = &end_mentions_;
        end.children.push_back(ground_condition(c.children[0], s));
        return;
      default:
        mentions_ = &start_mentions_;
        start.children.push_back(ground_condition(c, s));
        return;
    }
  }

  enum class When { Start, End };

  void collect_effects(const Effect& e, Subst& s, const Formula& cond, When when, std::vector<EffectGroup>& start,
                       std::vector<EffectGroup>& end) {
    auto group = [&](When w) -> EffectGroup& {
      auto& groups = w == When::Start ? start : end;
      if (groups.empty()) groups.emplace_back();  // groups[0]: the unconditional effects
      if (cond.kind == Formula::Kind::True) return groups[0];
      groups.emplace_back();
      groups.back().condition = cond;
      return groups.back();
    };
    switch (e.kind) {
      case Effect::Kind::And:
        for (const auto& c : e.children) collect_effects(c, s, cond, when, start, end);
        return;
      case Effect::Kind::AtStart:
        for (const auto& c : e.children) collect_effects(c, s, cond, When::Start, start, end);
        return;
      case Effect::Kind::AtEnd:
        for (const auto& c : e.children) collect_effects(c, s, cond, When::End, start, end);
        return;
      case Effect::Kind::Forall:
        expand(e.variables, 0, s, [&](Subst& inner) {
          for (const auto& c : e.children) collect_effects(c, inner, cond, when, start, end);
        });
        return;
      case Effect::Kind::When: {
        Formula both;
        both.kind = Formula::Kind::And;
        When at = e.condition.kind == Condition::Kind::AtEnd ? When::End : when;
        mentions_ = at == When::End ? &end_mentions_ : &start_mentions_;
        both.children = {cond, ground_condition(e.condition, s)};
        both = simplify(std::move(both));
        if (both.kind == Formula::Kind::False) return;
        // `(when (at end c) ...)` in a durative action: the effect happens at that time.
        When w = when;
        if (e.condition.kind == Condition::Kind::AtEnd) w = When::End;
        bool judged_at_start = e.condition.kind == Condition::Kind::AtStart;
        std::size_t before = end.size();
        for (const auto& c : e.children) collect_effects(c, s, both, w, start, end);
        // An at-end effect whose condition is `at start`: the condition is judged at the start.
        if (judged_at_start)
          for (std::size_t i = before; i < end.size(); ++i) end[i].condition_at_start = true;
        return;
      }
      case Effect::Kind::Add: {
        std::string key = atom_key(e.atom.predicate, names(e.atom.args, s));
        group(when).add.push_back(*atom_id(key, true));
        return;
      }
      case Effect::Kind::Delete: {
        std::string key = atom_key(e.atom.predicate, names(e.atom.args, s));
        if (!reachable_.count(key)) return;  // never true: deleting it changes nothing
        group(when).del.push_back(*atom_id(key, true));
        return;
      }
      default: {
        NumericEffect n;
        n.kind = e.kind == Effect::Kind::Assign     ? NumericEffect::Kind::Assign
                 : e.kind == Effect::Kind::Increase ? NumericEffect::Kind::Increase
                 : e.kind == Effect::Kind::Decrease ? NumericEffect::Kind::Decrease
                 : e.kind == Effect::Kind::ScaleUp  ? NumericEffect::Kind::ScaleUp
                                                    : NumericEffect::Kind::ScaleDown;
        n.fluent = fluent_id(atom_key(e.atom.predicate, names(e.atom.args, s)));
        n.value = ground_term(e.value, s);
        group(when).numeric.push_back(std::move(n));
        return;
      }
    }
  }

  static bool term_uses_duration(const NumTerm& t) {
    if (t.kind == NumTerm::Kind::Duration) return true;
    for (const auto& o : t.operands)
      if (term_uses_duration(o)) return true;
    return false;
  }
  static bool formula_uses_duration(const Formula& f) {
    if (f.kind == Formula::Kind::Compare && (term_uses_duration(f.lhs) || term_uses_duration(f.rhs))) return true;
    for (const auto& c : f.children)
      if (formula_uses_duration(c)) return true;
    return false;
  }
  /// Whether ?duration appears in conditions or effects: then the duration is chosen at start.
  static bool mentions_duration(const GroundAction& g) {
    for (const Snap* snap : {&g.start, &g.end}) {
      if (formula_uses_duration(snap->condition)) return true;
      for (const auto& eg : snap->effects) {
        if (formula_uses_duration(eg.condition)) return true;
        for (const auto& n : eg.numeric)
          if (term_uses_duration(n.value)) return true;
      }
    }
    return formula_uses_duration(g.invariant);
  }

  static void finish_snap(Snap& snap, const Formula& extra_reads) {
    snap.relaxed_condition = relaxed_alternatives(snap.condition);
    formula_atoms(snap.condition, snap.reads);
    formula_atoms(extra_reads, snap.reads);
    formula_fluents(snap.condition, snap.fluent_reads);
    for (const auto& g : snap.effects) {
      formula_atoms(g.condition, snap.reads);
      formula_fluents(g.condition, snap.fluent_reads);
      snap.writes.insert(snap.writes.end(), g.add.begin(), g.add.end());
      snap.writes.insert(snap.writes.end(), g.del.begin(), g.del.end());
      for (const auto& n : g.numeric) {
        snap.fluent_writes.push_back(n.fluent);
        term_fluents(n.value, snap.fluent_reads);
      }
    }
    auto dedupe = [](auto& v) {
      std::sort(v.begin(), v.end());
      v.erase(std::unique(v.begin(), v.end()), v.end());
    };
    dedupe(snap.reads);
    dedupe(snap.writes);
    dedupe(snap.fluent_reads);
    dedupe(snap.fluent_writes);
  }

  const Domain& d_;
  const Problem& p_;
  reasoner::Diagnostics& diag_;
  std::map<std::string, std::vector<std::string>> parents_;
  std::map<std::string, std::set<std::string>> members_;
  std::vector<std::string> objects_;
  std::set<std::string> object_set_;
  std::map<std::string, std::string> type_relations_;
  std::map<std::string, std::vector<std::string>> type_members_;
  std::map<std::string, std::string> pred_rel_;
  std::set<std::string> derived_, changed_, changed_functions_;
  std::set<std::string> init_;
  std::map<std::string, double> init_values_;
  std::set<std::string> reachable_;
  GroundTask task_;
  std::map<std::string, AtomId> atom_ids_;
  std::map<std::string, FluentId> fluent_ids_;
  // Every changing atom a snap's conditions mention, also where static facts decided the
  // condition without it: VAL counts them when it checks that simultaneous snaps do not
  // interfere, so the search orders them too.
  std::vector<AtomId>* mentions_ = nullptr;
  std::vector<AtomId> start_mentions_, over_mentions_, end_mentions_;
};

std::string Grounder::relaxed_program() {
  std::ostringstream rules, decls;
  int fresh = 0;
  for (const auto& pd : d_.predicates) declare(decls, pred_rel_.at(pd.name), pd.params.size());
  // Initial facts, and the facts timed initial literals add at some point.
  for (const auto& i : p_.init) {
    if (i.kind == InitElement::Kind::FluentValue || (i.kind == InitElement::Kind::TimedLiteral && i.negated)) continue;
    Scope none{{}, &fresh};
    rules << atom_literal(i.atom, none) << ".\n";
  }
  for (std::size_t k = 0; k < d_.actions.size(); ++k) {
    const Action& a = d_.actions[k];
    std::string rel = "a" + std::to_string(k);
    declare(decls, rel, a.params.size());
    Scope scope{{}, &fresh};
    std::string head = rel + "(";
    std::vector<std::pair<std::string, std::vector<std::string>>> typed;
    for (std::size_t i = 0; i < a.params.size(); ++i) {
      std::string v = scope.bind(a.params[i].name);
      head += (i ? ", " : "") + v;
      typed.emplace_back(v, a.params[i].types);
    }
    head += ")";
    RDnf pre = relax(a.condition, true, scope);
    for (auto conj : pre) {
      conj.typed_vars.insert(conj.typed_vars.begin(), typed.begin(), typed.end());
      rules << rule(head, {}, conj);
    }
    effect_rules(a.effect, head, {RConj{}}, scope, rules);
  }
  for (const auto& dp : d_.derived) {
    Scope scope{{}, &fresh};
    std::string head = pred_rel_.at(dp.predicate) + "(";
    std::vector<std::pair<std::string, std::vector<std::string>>> typed;
    for (std::size_t i = 0; i < dp.params.size(); ++i) {
      std::string v = scope.bind(dp.params[i].name);
      head += (i ? ", " : "") + v;
      typed.emplace_back(v, dp.params[i].types);
    }
    head += ")";
    for (auto conj : relax(dp.body, true, scope)) {
      conj.typed_vars.insert(conj.typed_vars.begin(), typed.begin(), typed.end());
      rules << rule(head, {}, conj);
    }
  }
  for (const auto& [rel, members] : type_members_) {
    decls << ".decl " << rel << "(x: symbol)\n";
    for (const auto& o : members) rules << rel << "(" << quote(o) << ").\n";
  }
  return decls.str() + rules.str();
}

std::optional<GroundTask> Grounder::run(GroundingStats* stats) {
  auto t0 = std::chrono::steady_clock::now();
  reasoner::Engine engine;
  engine.set_warnings(false);
  std::string program = relaxed_program();
  if (!engine.load_string(program, "<relaxed exploration>") || !engine.evaluate()) {
    diag_.error({}, "internal error: the relaxed exploration did not evaluate:\n" + engine.diagnostics().format_all());
    return std::nullopt;
  }
  auto text = [&](reasoner::Value v) { return engine.format_value(v, reasoner::BaseType::Symbol); };
  for (const auto& pd : d_.predicates) {
    if (is_static(pd.name)) continue;
    for (const auto& row : engine.tuples(pred_rel_.at(pd.name))) {
      std::vector<std::string> args;
      for (auto v : row) args.push_back(text(v));
      reachable_.insert(atom_key(pd.name, args));
    }
  }
  if (stats) stats->relaxed_atoms = reachable_.size();

  // Actions.
  for (std::size_t k = 0; k < d_.actions.size(); ++k) {
    const Action& a = d_.actions[k];
    for (const auto& row : engine.tuples("a" + std::to_string(k))) {
      Subst s;
      GroundAction g;
      g.name = a.name;
      g.durative = a.durative;
      for (std::size_t i = 0; i < row.size(); ++i) {
        s[a.params[i].name] = text(row[i]);
        g.args.push_back(text(row[i]));
      }
      Formula start, over, end;
      start.kind = over.kind = end.kind = Formula::Kind::And;
      start_mentions_.clear();
      over_mentions_.clear();
      end_mentions_.clear();
      if (a.durative) {
        split_condition(a.condition, s, start, over, end);
      } else {
        mentions_ = &start_mentions_;
        start.children.push_back(ground_condition(a.condition, s));
      }
      start = simplify(std::move(start));
      over = simplify(std::move(over));
      end = simplify(std::move(end));
      if (start.kind == Formula::Kind::False || over.kind == Formula::Kind::False || end.kind == Formula::Kind::False)
        continue;
      // The invariant must hold at start (after the start effects) and until the end: both snaps
      // check it too, as VAL does for the open interval's ends.
      Formula start_all, end_all;
      start_all.kind = end_all.kind = Formula::Kind::And;
      start_all.children = {start};
      end_all.children = {end};
      g.start.condition = simplify(std::move(start_all));
      g.end.condition = simplify(std::move(end_all));
      g.invariant = over;
      Formula none = constant(true);
      collect_effects(a.effect, s, none, a.durative ? When::Start : When::Start, g.start.effects, g.end.effects);
      if (!a.durative) g.end.effects.clear();
      for (const auto& dc : a.duration) g.duration.emplace_back(dc.op, ground_term(dc.value, s));
      if (leave_out_for_duration(a, s, g)) continue;
      // Relaxed conditions: the start needs its own and the invariant's atoms.
      Formula start_relaxed;
      start_relaxed.kind = Formula::Kind::And;
      start_relaxed.children = {g.start.condition, over};
      start_relaxed = simplify(std::move(start_relaxed));
      mentions_ = nullptr;
      finish_snap(g.start, over);
      g.start.relaxed_condition = relaxed_alternatives(start_relaxed);
      finish_snap(g.end, over);
      auto add_reads = [](Snap& snap, const std::vector<AtomId>& a, const std::vector<AtomId>& b) {
        snap.reads.insert(snap.reads.end(), a.begin(), a.end());
        snap.reads.insert(snap.reads.end(), b.begin(), b.end());
        std::sort(snap.reads.begin(), snap.reads.end());
        snap.reads.erase(std::unique(snap.reads.begin(), snap.reads.end()), snap.reads.end());
      };
      add_reads(g.start, start_mentions_, over_mentions_);
      add_reads(g.end, end_mentions_, over_mentions_);
      std::vector<AtomId> inv;
      formula_atoms(over, inv);
      std::vector<FluentId> inv_fluents;
      formula_fluents(over, inv_fluents);
      // The invariant is read from start to end: both snaps read its fluents.
      g.start.fluent_reads.insert(g.start.fluent_reads.end(), inv_fluents.begin(), inv_fluents.end());
      g.end.fluent_reads.insert(g.end.fluent_reads.end(), inv_fluents.begin(), inv_fluents.end());
      for (const auto& [op, term] : g.duration) term_fluents(term, g.start.fluent_reads);
      for (Snap* snap : {&g.start, &g.end}) {
        std::sort(snap->fluent_reads.begin(), snap->fluent_reads.end());
        snap->fluent_reads.erase(std::unique(snap->fluent_reads.begin(), snap->fluent_reads.end()),
                                 snap->fluent_reads.end());
      }
      g.fixed_duration = mentions_duration(g);
      g.invariant_atoms = inv;
      task_.actions.push_back(std::move(g));
    }
  }
  // Goal.
  {
    Subst s;
    mentions_ = nullptr;
    task_.goal = ground_condition(p_.goal, s);
  }
  // Goal atoms no relaxed plan reaches: the reason the problem has no plan.
  {
    std::function<void(const Condition&, bool)> walk = [&](const Condition& c, bool positive) {
      if (c.kind == Condition::Kind::And && positive) {
        for (const auto& child : c.children) walk(child, positive);
      } else if (c.kind == Condition::Kind::Atom && positive) {
        std::string key = atom_key(c.atom.predicate, names(c.atom.args, {}));
        bool holds_statically = is_static(c.atom.predicate) && init_.count(key);
        if (holds_statically || reachable_.count(key)) return;
        std::vector<std::string> adders;
        std::function<bool(const Effect&)> adds = [&](const Effect& e) {
          if (e.kind == Effect::Kind::Add && e.atom.predicate == c.atom.predicate) return true;
          for (const auto& child : e.children)
            if (adds(child)) return true;
          return false;
        };
        for (const auto& a : d_.actions)
          if (adds(a.effect)) adders.push_back(a.name);
        std::string why;
        if (is_static(c.atom.predicate))
          why = "no action adds '" + c.atom.predicate + "' and the initial state does not have it";
        else {
          std::string list;
          for (const auto& n : adders) list += (list.empty() ? "" : ", ") + n;
          why = adders.empty() ? "no action adds it"
                               : "the actions that add '" + c.atom.predicate + "' (" + list +
                                     ") never apply to these objects, even ignoring delete effects";
        }
        task_.unreachable_goals.emplace_back(key, why);
      }
    };
    walk(p_.goal, true);
  }
  // Timed initial literals.
  for (const auto& i : p_.init) {
    if (i.kind != InitElement::Kind::TimedLiteral) continue;
    std::string key = atom_key(i.atom.predicate, names(i.atom.args, {}));
    if (i.negated && !reachable_.count(key)) continue;
    task_.tils.push_back({i.value, *atom_id(key, true), !i.negated});
  }
  std::stable_sort(task_.tils.begin(), task_.tils.end(),
                   [](const TimedLiteral& a, const TimedLiteral& b) { return a.time < b.time; });
  // Derived predicates: ground axioms, in strata so negation only reads lower strata.
  if (!d_.derived.empty()) {
    std::map<std::string, int> stratum;
    for (const auto& dp : d_.derived) stratum[dp.predicate] = 0;
    std::function<void(const Condition&, bool, std::vector<std::pair<std::string, bool>>&)> deps =
        [&](const Condition& c, bool positive, std::vector<std::pair<std::string, bool>>& out) {
          if (c.kind == Condition::Kind::Atom && derived_.count(c.atom.predicate))
            out.emplace_back(c.atom.predicate, positive);
          bool flip = c.kind == Condition::Kind::Not;
          for (std::size_t i = 0; i < c.children.size(); ++i) {
            bool p = flip ? !positive : positive;
            if (c.kind == Condition::Kind::Imply && i == 0) p = !positive;
            deps(c.children[i], p, out);
          }
        };
    bool changed = true;
    int rounds = 0;
    while (changed && rounds++ <= static_cast<int>(d_.derived.size()) + 1) {
      changed = false;
      for (const auto& dp : d_.derived) {
        std::vector<std::pair<std::string, bool>> ds;
        deps(dp.body, true, ds);
        for (const auto& [q, positive] : ds) {
          int need = stratum[q] + (positive ? 0 : 1);
          if (stratum[dp.predicate] < need) {
            stratum[dp.predicate] = need;
            changed = true;
          }
        }
      }
    }
    if (changed) {
      diag_.error(d_.derived.front().location,
                  "derived predicates depend on themselves through negation: they cannot be stratified");
      return std::nullopt;
    }
    for (const auto& dp : d_.derived) {
      for (const auto& row : engine.tuples(pred_rel_.at(dp.predicate))) {
        Subst s;
        std::vector<std::string> args;
        for (std::size_t i = 0; i < row.size(); ++i) {
          s[dp.params[i].name] = text(row[i]);
          args.push_back(text(row[i]));
        }
        Axiom ax;
        ax.head = *atom_id(atom_key(dp.predicate, args), true);
        task_.derived[ax.head] = true;
        ax.body = ground_condition(dp.body, s);
        ax.stratum = stratum[dp.predicate];
        if (ax.body.kind != Formula::Kind::False) task_.axioms.push_back(std::move(ax));
      }
    }
    std::stable_sort(task_.axioms.begin(), task_.axioms.end(),
                     [](const Axiom& a, const Axiom& b) { return a.stratum < b.stratum; });
  }
  // A snap reading a derived atom reads what the atom is derived from (transitively), so steps
  // changing those atoms are ordered against it, as VAL's mutex check requires.
  if (!task_.axioms.empty()) {
    std::vector<std::vector<AtomId>> support(task_.atom_names.size());
    std::vector<std::vector<FluentId>> fluent_support(task_.atom_names.size());
    for (const auto& ax : task_.axioms) {
      formula_atoms(ax.body, support[ax.head]);
      formula_fluents(ax.body, fluent_support[ax.head]);
    }
    auto expand = [&](Snap& snap) {
      std::vector<AtomId> stack(snap.reads.begin(), snap.reads.end());
      std::set<AtomId> seen(stack.begin(), stack.end());
      while (!stack.empty()) {
        AtomId a = stack.back();
        stack.pop_back();
        if (!task_.derived[a]) continue;
        snap.fluent_reads.insert(snap.fluent_reads.end(), fluent_support[a].begin(), fluent_support[a].end());
        for (AtomId b : support[a])
          if (seen.insert(b).second) stack.push_back(b);
      }
      snap.reads.assign(seen.begin(), seen.end());
      std::sort(snap.fluent_reads.begin(), snap.fluent_reads.end());
      snap.fluent_reads.erase(std::unique(snap.fluent_reads.begin(), snap.fluent_reads.end()), snap.fluent_reads.end());
    };
    for (auto& a : task_.actions) {
      expand(a.start);
      expand(a.end);
    }
  }
  if (p_.metric) {
    Subst s;
    task_.has_metric = true;
    task_.minimize = p_.metric->minimize;
    task_.metric = ground_term(p_.metric->expr, s);
  }
  task_.init.resize(task_.atom_names.size(), false);
  {
    std::set<std::string> constants, seen;
    for (const auto& c : d_.constants) constants.insert(c.name);
    std::map<std::vector<std::string>, std::vector<std::string>> kinds;
    for (const auto& o : p_.objects) {
      if (constants.count(o.name) || !seen.insert(o.name).second) continue;
      std::vector<std::string> types = o.types;
      std::sort(types.begin(), types.end());
      kinds[types].push_back(o.name);
    }
    for (auto& [types, members] : kinds)
      if (members.size() >= 2) task_.object_kinds.push_back(std::move(members));
  }
  if (stats) {
    stats->lifted_actions = d_.actions.size();
    stats->ground_actions = task_.actions.size();
    stats->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  return std::move(task_);
}

}  // namespace

std::optional<GroundTask> ground(const Domain& domain, const Problem& problem, reasoner::Diagnostics& diag,
                                 GroundingStats* stats) {
  Grounder g(domain, problem, diag);
  return g.run(stats);
}

std::string relaxed_program(const Domain& domain, const Problem& problem) {
  reasoner::Diagnostics diag;
  Grounder g(domain, problem, diag);
  return g.relaxed_program();
}

}  // namespace restock::planner
