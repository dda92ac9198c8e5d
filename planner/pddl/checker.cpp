// The static checks of parser.h: names defined, arities, types of constant arguments, variables in
// scope, time specifiers where durative actions need them, and requirements. IPC files often leave
// out requirements they use (umts has durative actions and timed literals under `:typing :fluents`
// only), so a missing requirement is a warning, except numeric conditions and effects and derived
// predicates, whose meaning a reader could not guess.
#include <set>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include "planner/pddl/parser.h"

namespace restock::planner::pddl {

namespace {

using reasoner::Diagnostics;

const std::set<std::string>& supported_requirements() {
  static const std::set<std::string> names = {"strips",
                                              "typing",
                                              "negative-preconditions",
                                              "disjunctive-preconditions",
                                              "equality",
                                              "existential-preconditions",
                                              "universal-preconditions",
                                              "quantified-preconditions",
                                              "conditional-effects",
                                              "adl",
                                              "durative-actions",
                                              "duration-inequalities",
                                              "numeric-fluents",
                                              "fluents",
                                              "derived-predicates",
                                              "timed-initial-literals",
                                              "action-costs"};
  return names;
}

// Known PDDL requirements restock cannot honour; naming them beats reading the file wrongly.
const std::set<std::string>& unsupported_requirements() {
  static const std::set<std::string> names = {"object-fluents",
                                              "preferences",
                                              "constraints",
                                              "continuous-effects",
                                              "time",
                                              "processes",
                                              "events",
                                              "domain-axioms",
                                              "safety-constraints",
                                              "expression-evaluation",
                                              "open-world",
                                              "true-negation",
                                              "ucpop",
                                              "timed-initial-fluents",
                                              "non-deterministic",
                                              "probabilistic-effects",
                                              "multi-agent",
                                              "unfactored-privacy",
                                              "factored-privacy"};
  return names;
}

/// A declared requirement and the ones it brings along.
void expand_requirement(const std::string& name, std::set<std::string>& out) {
  out.insert(name);
  if (name == "adl") {
    for (const char* r : {"strips", "typing", "negative-preconditions", "disjunctive-preconditions", "equality",
                          "existential-preconditions", "universal-preconditions", "conditional-effects"}) {
      out.insert(r);
    }
  } else if (name == "quantified-preconditions") {
    out.insert("existential-preconditions");
    out.insert("universal-preconditions");
  } else if (name == "fluents") {
    out.insert("numeric-fluents");
  } else if (name == "duration-inequalities" || name == "timed-initial-literals") {
    out.insert("durative-actions");
  }
}

std::string type_list(const std::vector<std::string>& types) {
  if (types.size() == 1) return "'" + types[0] + "'";
  std::string s = "(either";
  for (const std::string& t : types) s += " " + t;
  return "'" + s + ")'";
}

std::string number(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

std::string plural(std::size_t n, const char* word) { return std::to_string(n) + " " + word + (n == 1 ? "" : "s"); }

/// Where a condition or effect sits with respect to the time specifiers of durative actions.
enum class Time {
  None,    // not in a durative action: no time specifiers allowed
  Need,    // in a durative action, above any specifier: literals need one
  Inside,  // under a specifier: no further specifier
  Any,     // the condition of a `when` under a specifier (`(at end (when (at start c) e))`): either
};

class Checker {
 public:
  std::vector<ActionDefect>* defects = nullptr;  // where to record actions that never apply

  Checker(const Domain& domain, Diagnostics& diag) : domain_(domain), diag_(diag) {
    for (const Requirement& r : domain.requirements) expand_requirement(r.name, requirements_);
    if (domain.requirements.empty()) requirements_.insert("strips");
    parents_["object"];
    for (const TypeDecl& t : domain.types) {
      auto& parents = parents_[t.name];
      for (const std::string& p : t.parents) {
        parents.push_back(p);
        parents_[p];  // a parent never declared itself (temporal machine shop's `piece`) is a type too
      }
    }
    for (const auto& entry : parents_) ancestors(entry.first);
    for (const TypedName& c : domain.constants) add_object(c);
    for (const PredicateDecl& p : domain.predicates) predicates_.emplace(p.name, &p);
    for (const FunctionDecl& f : domain.functions) functions_.emplace(f.name, &f);
    for (const DerivedPredicate& d : domain.derived) derived_.insert(d.predicate);
  }

  bool check_domain() {
    for (const Requirement& r : domain_.requirements) check_requirement(r);
    check_types();
    check_typed_names(domain_.constants, "constant");
    check_predicates();
    check_functions();
    for (const DerivedPredicate& d : domain_.derived) check_derived(d);
    std::unordered_map<std::string, const Action*> actions;
    for (const Action& a : domain_.actions) {
      auto [it, fresh] = actions.emplace(a.name, &a);
      if (!fresh) {
        error(a.location, "duplicate action '" + a.name + "'");
        diag_.note(it->second->location, "previous declaration here");
      }
      check_action(a);
    }
    return errors_ == 0;
  }

  bool check_problem(const Problem& p) {
    in_problem_ = true;
    warned_.insert("typing");  // the domain's check reports it once, not every problem again
    for (const Requirement& r : p.requirements) {
      check_requirement(r);
      expand_requirement(r.name, requirements_);
    }
    if (p.domain_name != domain_.name) {
      error(p.domain_location.known() ? p.domain_location : p.location,
            "problem '" + p.name + "' is for domain '" + p.domain_name + "', but the domain is '" + domain_.name + "'");
      if (domain_.location.known()) diag_.note(domain_.location, "domain '" + domain_.name + "' is declared here");
    }
    check_objects(p.objects);
    check_init(p.init);
    owner_ = "the goal";
    binder_ = "a quantifier (goals have no parameters)";
    duration_rule_ = "?duration is only defined in durative actions";
    condition(p.goal, Time::None);
    if (p.metric) {
      total_time_allowed_ = true;
      owner_ = "the metric";
      numeric_metric_ = false;
      num(p.metric->expr);
      if (numeric_metric_ && !has("numeric-fluents") && !has("action-costs")) {
        want("numeric-fluents", p.metric->location, "a metric over fluents");
      }
      total_time_allowed_ = false;
    }
    return errors_ == 0;
  }

 private:
  void error(const SourceLocation& at, std::string message) {
    diag_.error(at, std::move(message));
    ++errors_;
  }

  bool has(const char* requirement) const { return requirements_.count(requirement) > 0; }

  /// A requirement IPC files often omit: warn at its first use only.
  void want(const char* requirement, const SourceLocation& at, const std::string& what) {
    if (has(requirement) || !warned_.insert(requirement).second) return;
    diag_.warning(at, what + " used without ':" + requirement + "' in :requirements");
  }

  /// A requirement whose absence makes the file mean something else: an error at its first use.
  void need(const char* requirement, const char* alternative, const SourceLocation& at, const std::string& what) {
    if (has(requirement) || (alternative && has(alternative)) || !warned_.insert(requirement).second) return;
    error(at, what + " used without ':" + requirement + "'" +
                  (alternative ? std::string(" or ':") + alternative + "'" : "") + " in :requirements");
  }

  void check_requirement(const Requirement& r) {
    if (unsupported_requirements().count(r.name)) {
      error(r.location, "requirement ':" + r.name + "' is not supported by restock");
    } else if (!supported_requirements().count(r.name)) {
      error(r.location, "unknown requirement ':" + r.name + "'");
    }
  }

  // -- types ------------------------------------------------------------------------------------

  /// Every supertype of a type, itself and "object" included; a cycle ends where it closes.
  const std::set<std::string>& ancestors(const std::string& type) {
    auto found = ancestors_.find(type);
    if (found != ancestors_.end()) return found->second;
    std::set<std::string>& out = ancestors_[type];
    std::vector<std::string> pending = {type};
    while (!pending.empty()) {
      std::string t = std::move(pending.back());
      pending.pop_back();
      if (!out.insert(t).second) continue;
      auto it = parents_.find(t);
      if (it != parents_.end()) pending.insert(pending.end(), it->second.begin(), it->second.end());
    }
    out.insert("object");
    return out;
  }

  bool known_type(const std::string& t) const { return parents_.count(t) > 0; }

  bool is_subtype(const std::string& sub, const std::string& super) const {
    if (super == "object") return true;
    auto it = ancestors_.find(sub);
    return it != ancestors_.end() && it->second.count(super) > 0;
  }

  /// An object of `actual` types fits a parameter of `expected` types (alternatives of either).
  bool fits(const std::vector<std::string>& actual, const std::vector<std::string>& expected) const {
    for (const std::string& a : actual) {
      for (const std::string& e : expected) {
        if (is_subtype(a, e)) return true;
      }
    }
    return false;
  }

  /// Some object could be of both: a variable of one used where the other is expected can bind.
  bool overlap(const std::vector<std::string>& a, const std::vector<std::string>& b) const {
    for (const std::string& x : a) {
      for (const std::string& y : b) {
        if (is_subtype(x, y) || is_subtype(y, x)) return true;
      }
    }
    return false;
  }

  void check_type_names(const std::vector<std::string>& types, const SourceLocation& at) {
    for (const std::string& t : types) {
      if (!known_type(t)) {
        error(at, "undefined type '" + t + "'");
      } else if (t != "object") {
        want("typing", at, "types");
      }
    }
  }

  void check_types() {
    if (!domain_.types.empty()) want("typing", domain_.types.front().location, "':types'");
    for (const TypeDecl& t : domain_.types) {
      for (const std::string& p : t.parents) {
        if (p == t.name || is_subtype(p, t.name)) {
          error(t.location, "type '" + t.name + "' is its own ancestor (through '" + p + "')");
          break;
        }
      }
    }
  }

  void check_typed_names(const std::vector<TypedName>& names, const char* what) {
    std::unordered_map<std::string, const TypedName*> seen;
    for (const TypedName& n : names) {
      check_type_names(n.types, n.location);
      auto [it, fresh] = seen.emplace(n.name, &n);
      if (!fresh) {
        error(n.location, std::string("duplicate ") + what + " '" + n.name + "'");
        diag_.note(it->second->location, "previous declaration here");
      }
    }
  }

  void check_parameters(const std::vector<TypedName>& params, const std::string& owner) {
    for (std::size_t i = 0; i < params.size(); ++i) {
      check_type_names(params[i].types, params[i].location);
      for (std::size_t k = 0; k < i; ++k) {
        if (params[k].name == params[i].name) {
          error(params[i].location, "duplicate parameter '" + params[i].name + "' in " + owner);
          break;
        }
      }
    }
  }

  // -- declarations -----------------------------------------------------------------------------

  void check_predicates() {
    std::unordered_map<std::string, const PredicateDecl*> seen;
    for (const PredicateDecl& p : domain_.predicates) {
      auto [it, fresh] = seen.emplace(p.name, &p);
      if (!fresh) {
        error(p.location, "duplicate predicate '" + p.name + "'");
        diag_.note(it->second->location, "previous declaration here");
      }
      check_parameters(p.params, "predicate '" + p.name + "'");
    }
  }

  void check_functions() {
    std::unordered_map<std::string, const FunctionDecl*> seen;
    for (const FunctionDecl& f : domain_.functions) {
      auto [it, fresh] = seen.emplace(f.name, &f);
      if (!fresh) {
        error(f.location, "duplicate function '" + f.name + "'");
        diag_.note(it->second->location, "previous declaration here");
      }
      if (predicates_.count(f.name)) {
        error(f.location, "'" + f.name + "' is declared both as a predicate and as a function");
      }
      if (f.type != "number") {
        error(f.location, "function '" + f.name + "' has type '" + f.type +
                              "': object fluents are not supported by restock (requirement ':object-fluents')");
      }
      check_parameters(f.params, "function '" + f.name + "'");
    }
  }

  void check_derived(const DerivedPredicate& d) {
    need("derived-predicates", nullptr, d.location, "derived predicate '" + d.predicate + "'");
    auto it = predicates_.find(d.predicate);
    if (it == predicates_.end()) {
      error(d.location, "derived predicate '" + d.predicate + "' is not declared in :predicates");
    } else if (it->second->params.size() != d.params.size()) {
      error(d.location, "derived predicate '" + d.predicate + "' has " + plural(d.params.size(), "parameter") +
                            ", but :predicates declares " + std::to_string(it->second->params.size()));
    }
    check_parameters(d.params, "derived predicate '" + d.predicate + "'");
    owner_ = "derived predicate '" + d.predicate + "'";
    binder_ = "the parameters of " + owner_ + " or a quantifier";
    duration_rule_ = "?duration is only defined in durative actions";
    scope_.clear();
    for (const TypedName& p : d.params) scope_.push_back(&p);
    condition(d.body, Time::None);
  }

  void check_action(const Action& a) {
    owner_ = std::string(a.durative ? "durative action" : "action") + " '" + a.name + "'";
    binder_ = "the parameters of " + owner_ + " or a quantifier";
    if (a.durative) want("durative-actions", a.location, "durative action '" + a.name + "'");
    check_parameters(a.params, owner_);
    scope_.clear();
    for (const TypedName& p : a.params) scope_.push_back(&p);
    // A mismatch in the duration or the condition keeps the action from ever applying; in an
    // effect it only makes that effect void.
    action_ = a.name;
    if (a.durative) {
      duration_rule_ = "?duration cannot appear in its own duration constraint";
      for (const DurationConstraint& d : a.duration) num(d.value);
      bool inequality = a.duration.size() > 1 || (a.duration.size() == 1 && a.duration[0].op != CompareOp::Eq);
      if (inequality) want("duration-inequalities", a.duration[0].location, "duration inequality");
      duration_rule_.clear();  // conditions and effects of durative actions may use ?duration
    } else {
      duration_rule_ = "?duration is only defined in durative actions";
    }
    Time top = a.durative ? Time::Need : Time::None;
    condition(a.condition, top);
    action_.clear();
    effect(a.effect, top);
  }

  // -- bodies -----------------------------------------------------------------------------------

  /// The types of a variable in scope or of a constant/object; null (after an error) when undefined.
  const std::vector<std::string>* term_types(const Term& t) {
    if (t.is_variable) {
      for (auto it = scope_.rbegin(); it != scope_.rend(); ++it) {
        if ((*it)->name == t.name) return &(*it)->types;
      }
      error(t.location, "variable '" + t.name + "' is not bound by " + binder_);
      return nullptr;
    }
    auto it = objects_.find(t.name);
    if (it == objects_.end()) {
      error(t.location, std::string(in_problem_ ? "undefined object '" : "undefined constant '") + t.name + "'");
      return nullptr;
    }
    return &it->second;
  }

  /// A name declared again with other types has all of them (see the parser's merge_redeclarations).
  void add_object(const TypedName& o) {
    auto [it, fresh] = objects_.emplace(o.name, o.types);
    if (fresh) return;
    for (const std::string& t : o.types) {
      bool have = false;
      for (const std::string& e : it->second) have = have || e == t;
      if (!have) it->second.push_back(t);
    }
  }

  void check_args(const Atom& a, const std::vector<TypedName>& params, const char* kind) {
    if (a.args.size() != params.size()) {
      error(a.location, std::string(kind) + " '" + a.predicate + "' takes " + plural(params.size(), "argument") +
                            ", given " + std::to_string(a.args.size()));
      for (const Term& t : a.args) term_types(t);
      return;
    }
    for (std::size_t i = 0; i < a.args.size(); ++i) {
      const Term& t = a.args[i];
      const std::vector<std::string>* types = term_types(t);
      if (!types) continue;
      const std::vector<std::string>& expected = params[i].types;
      std::string where = "argument " + std::to_string(i + 1) + " of " + kind + " '" + a.predicate + "'";
      if (t.is_variable) {
        // Sloppy but harmless in IPC files; the action merely never applies with such a binding.
        if (!overlap(*types, expected)) {
          std::string why = "variable '" + t.name + "' of type " + type_list(*types) + " can never be " +
                            type_list(expected) + " as " + where + " requires";
          diag_.warning(t.location, why);
          if (defects && !action_.empty()) defects->push_back({action_, owner_ + " never applies: " + why, t.location});
        }
      } else if (!fits(*types, expected)) {
        error(t.location,
              where + " must be of type " + type_list(expected) + ", but '" + t.name + "' is " + type_list(*types));
      }
    }
  }

  void predicate_atom(const Atom& a) {
    auto it = predicates_.find(a.predicate);
    if (it == predicates_.end()) {
      error(a.location, functions_.count(a.predicate) ? "'" + a.predicate + "' is a function, not a predicate"
                                                      : "undefined predicate '" + a.predicate + "'");
      for (const Term& t : a.args) term_types(t);
      return;
    }
    check_args(a, it->second->params, "predicate");
  }

  void fluent(const Atom& f, const SourceLocation& at) {
    auto it = functions_.find(f.predicate);
    if (it == functions_.end()) {
      error(at, predicates_.count(f.predicate) ? "'" + f.predicate + "' is a predicate, not a function"
                                               : "undefined function '" + f.predicate + "'");
      for (const Term& t : f.args) term_types(t);
      return;
    }
    check_args(f, it->second->params, "function");
  }

  void num(const NumExpr& x) {
    switch (x.kind) {
      case NumExpr::Kind::Number: return;
      case NumExpr::Kind::Fluent: {
        numeric_metric_ = true;
        Atom f{x.function, x.args, x.location};
        fluent(f, x.location);
        return;
      }
      case NumExpr::Kind::Duration:
        if (!duration_rule_.empty()) error(x.location, duration_rule_);
        return;
      case NumExpr::Kind::TotalTime:
        if (!total_time_allowed_) error(x.location, "total-time is only defined in :metric");
        return;
      default:
        for (const NumExpr& o : x.operands) num(o);
        return;
    }
  }

  void need_time(Time t, const SourceLocation& at, const char* what) {
    if (t == Time::Need) {
      error(at, std::string(what) + " of " + owner_ +
                    " is not inside '(at start ...)', '(over all ...)' or '(at end ...)'");
    }
  }

  /// The state under a time specifier, after reporting one where none may be.
  Time enter_time(Time t, const SourceLocation& at, const char* spelling) {
    if (t == Time::None) {
      error(at, std::string("'") + spelling + "' in " + owner_ + "; time specifiers belong to durative actions");
    } else if (t == Time::Inside) {
      error(at, std::string("'") + spelling + "' inside another time specifier in " + owner_);
    }
    return Time::Inside;
  }

  void bind(const std::vector<TypedName>& variables) {
    for (const TypedName& v : variables) {
      check_type_names(v.types, v.location);
      scope_.push_back(&v);
    }
  }

  void condition(const Condition& c, Time t) {
    using K = Condition::Kind;
    switch (c.kind) {
      case K::True: return;
      case K::And:
        for (const Condition& k : c.children) condition(k, t);
        return;
      case K::Or:
      case K::Imply:
        want("disjunctive-preconditions", c.location, c.kind == K::Or ? "'or'" : "'imply'");
        for (const Condition& k : c.children) condition(k, t);
        return;
      case K::Not:
        if (!c.children.empty()) {
          K inner = c.children[0].kind;
          if (inner == K::Atom)
            want("negative-preconditions", c.location, "negative condition");
          else if (inner != K::Equals && inner != K::Compare)
            want("disjunctive-preconditions", c.location, "'not' of a formula");
        }
        for (const Condition& k : c.children) condition(k, t);
        return;
      case K::Exists:
      case K::Forall: {
        if (c.kind == K::Exists)
          want("existential-preconditions", c.location, "'exists'");
        else
          want("universal-preconditions", c.location, "'forall'");
        std::size_t depth = scope_.size();
        bind(c.variables);
        for (const Condition& k : c.children) condition(k, t);
        scope_.resize(depth);
        return;
      }
      case K::Atom:
        need_time(t, c.location, "condition");
        predicate_atom(c.atom);
        return;
      case K::Equals:
        need_time(t, c.location, "condition");
        want("equality", c.location, "'='");
        term_types(c.left);
        term_types(c.right);
        return;
      case K::Compare:
        need_time(t, c.location, "condition");
        need("numeric-fluents", nullptr, c.location, "numeric condition");
        num(c.lhs);
        num(c.rhs);
        return;
      case K::AtStart:
      case K::OverAll:
      case K::AtEnd: {
        const char* spelling = c.kind == K::AtStart ? "(at start ...)"
                               : c.kind == K::AtEnd ? "(at end ...)"
                                                    : "(over all ...)";
        Time inner = enter_time(t, c.location, spelling);
        for (const Condition& k : c.children) condition(k, inner);
        return;
      }
    }
  }

  void effect(const Effect& e, Time t) {
    using K = Effect::Kind;
    switch (e.kind) {
      case K::And:
        for (const Effect& k : e.children) effect(k, t);
        return;
      case K::Forall: {
        want("conditional-effects", e.location, "'forall' effect");
        std::size_t depth = scope_.size();
        bind(e.variables);
        for (const Effect& k : e.children) effect(k, t);
        scope_.resize(depth);
        return;
      }
      case K::When:
        want("conditional-effects", e.location, "'when'");
        condition(e.condition, t == Time::Inside ? Time::Any : t);
        for (const Effect& k : e.children) effect(k, t);
        return;
      case K::Add:
      case K::Delete:
        need_time(t, e.location, "effect");
        predicate_atom(e.atom);
        if (derived_.count(e.atom.predicate)) {
          error(e.atom.location, "derived predicate '" + e.atom.predicate + "' cannot be changed by an effect");
        }
        return;
      case K::Assign:
      case K::Increase:
      case K::Decrease:
      case K::ScaleUp:
      case K::ScaleDown:
        need_time(t, e.location, "effect");
        need("numeric-fluents", "action-costs", e.location, "numeric effect");
        fluent(e.atom, e.atom.location);
        num(e.value);
        return;
      case K::AtStart:
      case K::AtEnd: {
        Time inner = enter_time(t, e.location, e.kind == K::AtStart ? "(at start ...)" : "(at end ...)");
        for (const Effect& k : e.children) effect(k, inner);
        return;
      }
    }
  }

  // -- problems ---------------------------------------------------------------------------------

  void check_objects(const std::vector<TypedName>& objects) {
    std::unordered_map<std::string, const TypedName*> seen;
    for (const TypedName& o : objects) {
      check_type_names(o.types, o.location);
      auto [it, fresh] = seen.emplace(o.name, &o);
      if (!fresh) {
        if (it->second->types == o.types) {
          error(o.location, "duplicate object '" + o.name + "'");
          diag_.note(it->second->location, "previous declaration here");
        }
        add_object(o);
        continue;
      }
      if (objects_.count(o.name)) {
        diag_.warning(o.location, "object '" + o.name + "' is also a constant of domain '" + domain_.name + "'");
      }
      add_object(o);
    }
  }

  void check_init(const std::vector<InitElement>& init) {
    owner_ = ":init";
    binder_ = "anything (facts name objects)";
    std::unordered_map<std::string, std::pair<double, const InitElement*>> values;
    for (const InitElement& x : init) {
      switch (x.kind) {
        case InitElement::Kind::TimedLiteral:
          want("timed-initial-literals", x.location, "timed initial literal");
          if (x.value < 0) error(x.location, "timed initial literal at negative time " + std::to_string(x.value));
          [[fallthrough]];
        case InitElement::Kind::Atom:
          predicate_atom(x.atom);
          if (derived_.count(x.atom.predicate)) {
            error(x.atom.location, "derived predicate '" + x.atom.predicate + "' cannot be given in :init");
          }
          break;
        case InitElement::Kind::FluentValue: {
          fluent(x.atom, x.atom.location);
          std::string key = x.atom.predicate;
          for (const Term& t : x.atom.args) key += " " + t.name;
          auto [it, fresh] = values.emplace(key, std::make_pair(x.value, &x));
          if (!fresh && it->second.first != x.value) {
            // Pathways' generator writes (f a a b) twice; reading :init in order, as VAL does, the later
            // value counts.
            diag_.warning(x.location, "fluent '(" + key + ")' is given a second value in :init; the later value " +
                                          number(x.value) + " replaces " + number(it->second.first) +
                                          " (given at line " + std::to_string(it->second.second->location.line) + ")");
            it->second = {x.value, &x};
          }
          break;
        }
      }
    }
  }

  const Domain& domain_;
  Diagnostics& diag_;
  std::size_t errors_ = 0;
  std::set<std::string> requirements_;  // declared, with what they imply
  std::set<std::string> warned_;        // requirements already reported missing
  std::unordered_map<std::string, std::vector<std::string>> parents_;
  std::unordered_map<std::string, std::set<std::string>> ancestors_;
  std::unordered_map<std::string, std::vector<std::string>> objects_;  // constants and objects -> all their types
  std::unordered_map<std::string, const PredicateDecl*> predicates_;
  std::unordered_map<std::string, const FunctionDecl*> functions_;
  std::unordered_set<std::string> derived_;
  std::vector<const TypedName*> scope_;  // parameters, then quantified variables, innermost last
  std::string owner_;                    // what is being checked, for messages
  std::string binder_;                   // what may bind its variables, for messages
  std::string duration_rule_;            // why ?duration is wrong here; empty where it is right
  std::string action_;                   // the action whose duration or condition is being checked
  bool in_problem_ = false;
  bool total_time_allowed_ = false;
  bool numeric_metric_ = false;
};

}  // namespace

bool check_domain(const Domain& domain, reasoner::Diagnostics& diag, std::vector<ActionDefect>* defects) {
  Checker checker(domain, diag);
  checker.defects = defects;
  return checker.check_domain();
}

bool check_problem(const Domain& domain, const Problem& problem, reasoner::Diagnostics& diag) {
  return Checker(domain, diag).check_problem(problem);
}

}  // namespace restock::planner::pddl
