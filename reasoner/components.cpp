// Components: `.comp` definitions and `.init` instantiations, expanded into plain declarations
// and clauses before analysis.
//
// An instance `a` of a component gets a copy of the component's declarations, clauses and
// directives, and of those of its base components (`.comp B : A`), except the inherited clauses of
// relations the component overrides (`.override r`). The relations and types it declares are named
// `a.NAME`; nested instances (`.init` inside a component) are `a.b.NAME`. A name used in an
// instance refers to the innermost enclosing instance that declares it, else to the program's own
// relation or type of that name. Component parameters (`.comp C<T, R>`) stand for the type or
// relation names given at instantiation (`.init c = C<number, edge>`).
#include "reasoner/components.h"

#include <map>
#include <set>

namespace restock::reasoner {

using namespace ast;

namespace {

constexpr int kMaxComponentDepth = 64;

using Names = std::map<std::string, std::string>;

std::string substituted(const std::string& name, const Names& subst) {
  auto it = subst.find(name);
  if (it != subst.end()) return it->second;
  // A parameter may also stand as the first part of a qualified name (`R.edge`).
  auto dot = name.find('.');
  if (dot != std::string::npos) {
    auto head = subst.find(name.substr(0, dot));
    if (head != subst.end()) return head->second + name.substr(dot);
  }
  return name;
}

template <typename F>
void for_each_atom(Expr& e, F& f);

template <typename F>
void for_each_atom(std::vector<Literal>& body, F& f) {
  for (auto& l : body) {
    if (l.kind == Literal::Kind::Positive || l.kind == Literal::Kind::Negative) {
      f(l.atom);
      for (auto& a : l.atom.args) for_each_atom(a, f);
    }
    for_each_atom(l.lhs, f);
    for_each_atom(l.rhs, f);
  }
}

template <typename F>
void for_each_atom(Expr& e, F& f) {
  for (auto& a : e.args) for_each_atom(a, f);
  if (e.kind == Expr::Kind::Aggregate) {
    if (e.aggregate->target) for_each_atom(*e.aggregate->target, f);
    for_each_atom(e.aggregate->body, f);
  }
}

template <typename F>
void for_each_atom(Clause& c, F& f) {
  f(c.head);
  for (auto& a : c.head.args) for_each_atom(a, f);
  for_each_atom(c.body, f);
}

/// What one component contributes to an instance, its bases' contributions included, with the
/// parameters already replaced by the arguments.
struct Content {
  std::vector<TypeDecl> types;
  std::vector<RelationDecl> relations;
  std::vector<Clause> clauses;
  std::vector<IoDirective> directives;
  std::vector<ComponentInit> inits;
  std::vector<std::shared_ptr<Component>> components;  // nested definitions, visible to the inits
};

class Expander {
 public:
  Expander(Program& program, Diagnostics& diag) : program_(program), diag_(diag) {}

  void run() {
    std::vector<const std::vector<std::shared_ptr<Component>>*> scope = {&program_.components};
    auto inits = std::move(program_.inits);
    program_.inits.clear();
    for (const auto& init : inits) instantiate(init, "", scope, 0);
    if (!program_.overrides.empty())
      for (const auto& [name, at] : program_.overrides)
        diag_.error(at, "'.override " + name + "' can only stand in a component");
    resolve();
    program_.components.clear();
    program_.overrides.clear();
    for (std::size_t i = 0; i < program_.clauses.size(); ++i) program_.clauses[i].id = static_cast<std::uint32_t>(i);
  }

 private:
  using Scope = std::vector<const std::vector<std::shared_ptr<Component>>*>;

  const Component* find(const std::string& name, const Scope& scope) const {
    for (auto level = scope.rbegin(); level != scope.rend(); ++level)
      for (const auto& c : **level)
        if (c->name == name) return c.get();
    return nullptr;
  }

  // The content of `ref` (a component with its arguments, already substituted).
  bool collect(const ComponentRef& ref, const Scope& scope, Content& out, int depth) {
    if (depth > kMaxComponentDepth) {
      diag_.error(ref.location, "components nest or inherit too deeply (more than " +
                                    std::to_string(kMaxComponentDepth) + " levels): is '" + ref.name + "' recursive?");
      return false;
    }
    const Component* comp = find(ref.name, scope);
    if (!comp) {
      diag_.error(ref.location, "undefined component '" + ref.name + "'");
      return false;
    }
    if (comp->params.size() != ref.args.size()) {
      diag_.error(ref.location, "component '" + ref.name + "' takes " + std::to_string(comp->params.size()) +
                                    " argument(s), given " + std::to_string(ref.args.size()));
      return false;
    }
    Names subst;
    for (std::size_t i = 0; i < comp->params.size(); ++i) subst[comp->params[i]] = ref.args[i];

    // Bases first: their nested components are visible to the bases of later ones too.
    Scope inner = scope;
    inner.push_back(&comp->body.components);
    std::map<std::string, SourceLocation> overridden;
    for (const auto& [name, at] : comp->body.overrides) overridden.emplace(substituted(name, subst), at);
    for (const auto& base : comp->bases) {
      ComponentRef b = base;
      for (auto& a : b.args) a = substituted(a, subst);
      Content bc;
      if (!collect(b, inner, bc, depth + 1)) return false;
      for (auto& t : bc.types) out.types.push_back(std::move(t));
      for (auto& r : bc.relations) {
        if (overridden.count(r.name) && !r.overridable)
          diag_.error(overridden.at(r.name), "relation '" + r.name + "' is overridden in component '" + comp->name +
                                                 "' but not declared overridable in '" + b.name + "'");
        out.relations.push_back(std::move(r));
      }
      for (auto& c : bc.clauses)
        if (!overridden.count(c.head.relation)) out.clauses.push_back(std::move(c));
      for (auto& d : bc.directives) out.directives.push_back(std::move(d));
      for (auto& i : bc.inits) out.inits.push_back(std::move(i));
      for (auto& c : bc.components) out.components.push_back(std::move(c));
    }
    const Program& body = comp->body;
    for (auto c : body.components) out.components.push_back(std::move(c));
    for (TypeDecl t : body.types) {
      for (auto& s : t.supertypes) s = substituted(s, subst);
      out.types.push_back(std::move(t));
    }
    for (RelationDecl r : body.relations) {
      for (auto& a : r.attributes) a.type = substituted(a.type, subst);
      out.relations.push_back(std::move(r));
    }
    for (Clause c : body.clauses) {
      auto rename = [&](Atom& a) { a.relation = substituted(a.relation, subst); };
      for_each_atom(c, rename);
      out.clauses.push_back(std::move(c));
    }
    for (IoDirective d : body.directives) {
      d.relation = substituted(d.relation, subst);
      out.directives.push_back(std::move(d));
    }
    for (ComponentInit i : body.inits) {
      for (auto& a : i.component.args) a = substituted(a, subst);
      out.inits.push_back(std::move(i));
    }
    return true;
  }

  void instantiate(const ComponentInit& init, const std::string& prefix, const Scope& scope, int depth) {
    std::string name = prefix.empty() ? init.instance : prefix + "." + init.instance;
    if (!instances_.insert(name).second) {
      diag_.error(init.location, "instance '" + name + "' is initialised twice");
      return;
    }
    Content content;
    if (!collect(init.component, scope, content, depth)) return;
    Scope inner = scope;
    inner.push_back(&content.components);
    std::size_t scope_id = scopes_.size();
    scopes_.push_back(name);
    for (auto& t : content.types) {
      t.name = name + "." + t.name;
      declared_types_.insert(t.name);
      type_scope_.emplace_back(program_.types.size(), scope_id);
      program_.types.push_back(std::move(t));
    }
    for (auto& r : content.relations) {
      r.name = name + "." + r.name;
      declared_relations_.insert(r.name);
      relation_scope_.emplace_back(program_.relations.size(), scope_id);
      program_.relations.push_back(std::move(r));
    }
    for (auto& c : content.clauses) {
      clause_scope_.emplace_back(program_.clauses.size(), scope_id);
      program_.clauses.push_back(std::move(c));
    }
    for (auto& d : content.directives) {
      directive_scope_.emplace_back(program_.directives.size(), scope_id);
      program_.directives.push_back(std::move(d));
    }
    for (const auto& i : content.inits) {
      if (depth + 1 > kMaxComponentDepth) {
        diag_.error(i.location, "components nest too deeply (more than " + std::to_string(kMaxComponentDepth) +
                                    " levels): is '" + i.component.name + "' recursive?");
        return;
      }
      instantiate(i, name, inner, depth + 1);
    }
  }

  // A name used in instance `scope`: the innermost enclosing instance that declares it, or the
  // program's own.
  std::string resolve_name(const std::string& name, const std::string& scope, const std::set<std::string>& declared) {
    std::string p = scope;
    while (!p.empty()) {
      std::string candidate = p + "." + name;
      if (declared.count(candidate)) return candidate;
      auto dot = p.rfind('.');
      p = dot == std::string::npos ? "" : p.substr(0, dot);
    }
    return name;
  }

  void resolve() {
    for (const auto& [index, sid] : type_scope_)
      for (auto& s : program_.types[index].supertypes) s = resolve_name(s, scopes_[sid], declared_types_);
    for (const auto& [index, sid] : relation_scope_) {
      for (auto& a : program_.relations[index].attributes) a.type = resolve_name(a.type, scopes_[sid], declared_types_);
    }
    for (const auto& [index, sid] : clause_scope_) {
      const std::string& scope = scopes_[sid];
      auto rename = [&](Atom& a) { a.relation = resolve_name(a.relation, scope, declared_relations_); };
      for_each_atom(program_.clauses[index], rename);
    }
    for (const auto& [index, sid] : directive_scope_) {
      auto& d = program_.directives[index];
      d.relation = resolve_name(d.relation, scopes_[sid], declared_relations_);
    }
  }

  Program& program_;
  Diagnostics& diag_;
  std::set<std::string> instances_;
  std::vector<std::string> scopes_;  // instance names
  std::set<std::string> declared_relations_, declared_types_;
  // (index in the program, instance) of each expanded item, for resolve().
  std::vector<std::pair<std::size_t, std::size_t>> type_scope_, relation_scope_, clause_scope_, directive_scope_;
};

}  // namespace

bool expand_components(Program& program, Diagnostics& diag) {
  if (program.components.empty() && program.inits.empty() && program.overrides.empty()) return true;
  std::size_t errors = diag.error_count();
  Expander(program, diag).run();
  return diag.error_count() == errors;
}

}  // namespace restock::reasoner
