#include "planner/search/symmetry.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <unordered_map>

#include "planner/formula.h"

namespace restock::planner {

namespace {

// "(pred a b)" -> {pred, a, b}
std::vector<std::string> split_name(const std::string& name) {
  std::vector<std::string> parts;
  std::size_t i = name.empty() || name[0] != '(' ? 0 : 1;
  std::size_t end = name.size() - (name.empty() || name.back() != ')' ? 0 : 1);
  while (i < end) {
    std::size_t j = name.find(' ', i);
    if (j == std::string::npos || j > end) j = end;
    if (j > i) parts.push_back(name.substr(i, j - i));
    i = j + 1;
  }
  return parts;
}

std::string join_name(const std::vector<std::string>& parts) {
  std::string s = "(";
  for (std::size_t i = 0; i < parts.size(); ++i) s += (i ? " " : "") + parts[i];
  return s + ")";
}

// Names of atoms, fluents and actions, and which objects each mentions; swapping two objects.
class Names {
 public:
  explicit Names(const GroundTask& task) {
    auto index = [](const std::vector<std::string>& names, std::vector<std::vector<std::string>>& parsed,
                    std::unordered_map<std::string, std::uint32_t>& ids) {
      parsed.reserve(names.size());
      for (std::uint32_t i = 0; i < names.size(); ++i) {
        parsed.push_back(split_name(names[i]));
        ids.emplace(names[i], i);
      }
    };
    index(task.atom_names, atoms_, atom_ids_);
    index(task.fluent_names, fluents_, fluent_ids_);
    for (std::uint32_t a = 0; a < task.actions.size(); ++a) {
      std::vector<std::string> parts{task.actions[a].name};
      parts.insert(parts.end(), task.actions[a].args.begin(), task.actions[a].args.end());
      action_ids_.emplace(join_name(parts), a);
      actions_.push_back(std::move(parts));
    }
  }

  const std::vector<std::string>& atom(std::uint32_t id) const { return atoms_[id]; }
  const std::vector<std::string>& fluent(std::uint32_t id) const { return fluents_[id]; }
  const std::vector<std::string>& action(std::uint32_t id) const { return actions_[id]; }
  std::size_t atoms() const { return atoms_.size(); }
  std::size_t fluents() const { return fluents_.size(); }
  std::size_t actions() const { return actions_.size(); }

  // The image of a name when x and y trade places (its first part, the predicate, stays).
  static std::optional<std::string> swapped(const std::vector<std::string>& parts, const std::string& x,
                                            const std::string& y) {
    std::vector<std::string> out = parts;
    bool changed = false;
    for (std::size_t i = 1; i < out.size(); ++i) {
      if (out[i] == x) {
        out[i] = y;
        changed = true;
      } else if (out[i] == y) {
        out[i] = x;
        changed = true;
      }
    }
    if (!changed) return std::nullopt;
    return join_name(out);
  }
  // The id of the image, or nullopt when the task has no such atom (fluent, action).
  std::optional<std::uint32_t> map_atom(std::uint32_t id, const std::string& x, const std::string& y) const {
    return map(atoms_[id], atom_ids_, id, x, y);
  }
  std::optional<std::uint32_t> map_fluent(std::uint32_t id, const std::string& x, const std::string& y) const {
    return map(fluents_[id], fluent_ids_, id, x, y);
  }
  std::optional<std::uint32_t> map_action(std::uint32_t id, const std::string& x, const std::string& y) const {
    return map(actions_[id], action_ids_, id, x, y);
  }

 private:
  static std::optional<std::uint32_t> map(const std::vector<std::string>& parts,
                                          const std::unordered_map<std::string, std::uint32_t>& ids, std::uint32_t id,
                                          const std::string& x, const std::string& y) {
    auto name = swapped(parts, x, y);
    if (!name) return id;
    auto it = ids.find(*name);
    if (it == ids.end()) return std::nullopt;
    return it->second;
  }

  std::vector<std::vector<std::string>> atoms_, fluents_, actions_;
  std::unordered_map<std::string, std::uint32_t> atom_ids_, fluent_ids_, action_ids_;
};

using AtomMap = std::function<std::optional<std::uint32_t>(std::uint32_t)>;

// A formula written out with its atoms and fluents renamed, conjunctions and disjunctions in a
// canonical order: two formulas are the same up to that order when their texts are equal.
std::optional<std::string> canonical_term(const NumTerm& t, const AtomMap& fluent) {
  char buf[64];
  switch (t.kind) {
    case NumTerm::Kind::Const: std::snprintf(buf, sizeof buf, "%.17g", t.value); return std::string(buf);
    case NumTerm::Kind::Duration: return std::string("?d");
    case NumTerm::Kind::Fluent: {
      auto f = fluent(t.fluent);
      if (!f) return std::nullopt;
      return "f" + std::to_string(*f);
    }
    default: break;
  }
  std::string s = "(" + std::to_string(static_cast<int>(t.kind));
  for (const auto& o : t.operands) {
    auto c = canonical_term(o, fluent);
    if (!c) return std::nullopt;
    s += " " + *c;
  }
  return s + ")";
}

std::optional<std::string> canonical(const Formula& f, const AtomMap& atom, const AtomMap& fluent) {
  switch (f.kind) {
    case Formula::Kind::True: return std::string("T");
    case Formula::Kind::False: return std::string("F");
    case Formula::Kind::Atom:
    case Formula::Kind::NotAtom: {
      auto a = atom(f.atom);
      if (!a) return std::nullopt;
      return (f.kind == Formula::Kind::Atom ? "a" : "n") + std::to_string(*a);
    }
    case Formula::Kind::Compare: {
      auto l = canonical_term(f.lhs, fluent), r = canonical_term(f.rhs, fluent);
      if (!l || !r) return std::nullopt;
      return "c" + std::to_string(static_cast<int>(f.op)) + "(" + *l + "," + *r + ")";
    }
    case Formula::Kind::And:
    case Formula::Kind::Or: {
      std::vector<std::string> parts;
      for (const auto& c : f.children) {
        auto s = canonical(c, atom, fluent);
        if (!s) return std::nullopt;
        parts.push_back(std::move(*s));
      }
      std::sort(parts.begin(), parts.end());
      std::string s = f.kind == Formula::Kind::And ? "&(" : "|(";
      for (const auto& p : parts) s += p + ";";
      return s + ")";
    }
  }
  return std::nullopt;
}

bool same_number(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

// A ground action written out with its atoms and fluents renamed: its conditions, effects and
// durations (where static facts and static fluents were folded in by the grounder).
std::optional<std::string> action_text(const GroundAction& act, const AtomMap& atom, const AtomMap& fluent) {
  std::string out = act.durative ? "D" : "I";
  auto add = [&](const std::optional<std::string>& part) {
    if (!part) return false;
    out += *part + "|";
    return true;
  };
  auto ids = [&](const std::vector<AtomId>& list) -> std::optional<std::string> {
    std::vector<std::uint32_t> mapped;
    for (auto a : list) {
      auto m = atom(a);
      if (!m) return std::nullopt;
      mapped.push_back(*m);
    }
    std::sort(mapped.begin(), mapped.end());
    std::string s;
    for (auto m : mapped) s += std::to_string(m) + ",";
    return s;
  };
  for (const Snap* snap : {&act.start, &act.end}) {
    if (!add(canonical(snap->condition, atom, fluent))) return std::nullopt;
    std::vector<std::string> groups;
    for (const auto& g : snap->effects) {
      auto cond = canonical(g.condition, atom, fluent);
      auto adds = ids(g.add), dels = ids(g.del);
      if (!cond || !adds || !dels) return std::nullopt;
      std::string text = *cond + (g.condition_at_start ? "@s" : "") + "+" + *adds + "-" + *dels;
      std::vector<std::string> numeric;
      for (const auto& ne : g.numeric) {
        auto f = fluent(ne.fluent);
        auto v = canonical_term(ne.value, fluent);
        if (!f || !v) return std::nullopt;
        numeric.push_back(std::to_string(static_cast<int>(ne.kind)) + "f" + std::to_string(*f) + "=" + *v);
      }
      std::sort(numeric.begin(), numeric.end());
      for (const auto& n : numeric) text += n + ";";
      groups.push_back(std::move(text));
    }
    std::sort(groups.begin(), groups.end());
    for (const auto& g : groups) out += g + "/";
  }
  if (!add(canonical(act.invariant, atom, fluent))) return std::nullopt;
  std::vector<std::string> durations;
  for (const auto& [op, term] : act.duration) {
    auto t = canonical_term(term, fluent);
    if (!t) return std::nullopt;
    durations.push_back(std::to_string(static_cast<int>(op)) + *t);
  }
  std::sort(durations.begin(), durations.end());
  for (const auto& d : durations) out += d + ";";
  return out;
}

}  // namespace

ObjectSymmetry::ObjectSymmetry(const GroundTask& task, const std::function<bool()>& out_of_time) {
  if (task.object_kinds.empty()) return;
  bool gave_up = false;
  auto over = [&] { return gave_up || (out_of_time && (gave_up = out_of_time())); };
  Names names(task);
  // What mentions each object.
  std::unordered_map<std::string, std::vector<std::uint32_t>> atoms_of, fluents_of, actions_of, axioms_of, tils_of;
  auto mentions = [](const std::vector<std::string>& parts, auto&& each) {
    for (std::size_t i = 1; i < parts.size(); ++i)
      if (std::find(parts.begin() + 1, parts.begin() + static_cast<std::ptrdiff_t>(i), parts[i]) ==
          parts.begin() + static_cast<std::ptrdiff_t>(i))
        each(parts[i]);
  };
  for (std::uint32_t i = 0; i < names.atoms(); ++i)
    mentions(names.atom(i), [&](const std::string& o) { atoms_of[o].push_back(i); });
  for (std::uint32_t i = 0; i < names.fluents(); ++i)
    mentions(names.fluent(i), [&](const std::string& o) { fluents_of[o].push_back(i); });
  // Actions by their arguments and by the objects of the atoms and fluents they read or write.
  for (std::uint32_t i = 0; i < names.actions(); ++i) {
    std::vector<std::string> objects;
    auto collect = [&](const std::vector<std::string>& parts) {
      mentions(parts, [&](const std::string& o) { objects.push_back(o); });
    };
    collect(names.action(i));
    const GroundAction& act = task.actions[i];
    for (const Snap* snap : {&act.start, &act.end}) {
      for (const auto* atoms : {&snap->reads, &snap->writes})
        for (auto f : *atoms) collect(names.atom(f));
      for (const auto* fluents : {&snap->fluent_reads, &snap->fluent_writes})
        for (auto f : *fluents) collect(names.fluent(f));
    }
    std::sort(objects.begin(), objects.end());
    objects.erase(std::unique(objects.begin(), objects.end()), objects.end());
    for (const auto& o : objects) actions_of[o].push_back(i);
  }
  for (std::uint32_t k = 0; k < task.axioms.size(); ++k) {
    std::vector<AtomId> atoms{task.axioms[k].head};
    formula_atoms(task.axioms[k].body, atoms);
    std::vector<FluentId> fluents;
    formula_fluents(task.axioms[k].body, fluents);
    std::vector<std::string> objects;
    for (auto a : atoms) mentions(names.atom(a), [&](const std::string& o) { objects.push_back(o); });
    for (auto f : fluents) mentions(names.fluent(f), [&](const std::string& o) { objects.push_back(o); });
    std::sort(objects.begin(), objects.end());
    objects.erase(std::unique(objects.begin(), objects.end()), objects.end());
    for (const auto& o : objects) axioms_of[o].push_back(k);
  }
  for (std::uint32_t k = 0; k < task.tils.size(); ++k)
    mentions(names.atom(task.tils[k].atom), [&](const std::string& o) { tils_of[o].push_back(k); });
  std::vector<AtomId> goal_atoms;
  formula_atoms(task.goal, goal_atoms);
  std::vector<bool> in_goal(names.atoms(), false);
  for (auto a : goal_atoms) in_goal[a] = true;

  AtomMap identity = [](std::uint32_t id) -> std::optional<std::uint32_t> { return id; };
  std::size_t work_left = 200000;  // actions compared, over all checks
  // A goal that is a conjunction of literals (a delivery: thousands) is compared by the literals
  // that mention the two objects; any other goal by its whole canonical text.
  std::vector<const Formula*> goal_literals;
  if (task.goal.kind == Formula::Kind::And) {
    for (const auto& c : task.goal.children) goal_literals.push_back(&c);
  } else {
    goal_literals.push_back(&task.goal);
  }
  bool literal_goal = true;
  for (const Formula* l : goal_literals)
    literal_goal = literal_goal && (l->kind == Formula::Kind::Atom || l->kind == Formula::Kind::NotAtom);
  std::set<std::pair<std::uint32_t, bool>> goal_set;  // (atom, positive)
  std::unordered_map<std::string, std::vector<std::uint32_t>> goal_literals_of;
  if (literal_goal) {
    for (std::uint32_t k = 0; k < goal_literals.size(); ++k) {
      goal_set.emplace(goal_literals[k]->atom, goal_literals[k]->kind == Formula::Kind::Atom);
      mentions(names.atom(goal_literals[k]->atom), [&](const std::string& o) { goal_literals_of[o].push_back(k); });
    }
  }
  const std::optional<std::string> goal_text =
      literal_goal ? std::optional<std::string>("") : canonical(task.goal, identity, identity);

  // Whether swapping x and y maps the task onto itself.
  auto interchangeable = [&](const std::string& x, const std::string& y) {
    if (over()) return false;
    AtomMap atom = [&](std::uint32_t id) { return names.map_atom(id, x, y); };
    AtomMap fluent = [&](std::uint32_t id) { return names.map_fluent(id, x, y); };
    auto get = [](auto& index, const std::string& o) -> const std::vector<std::uint32_t>& {
      static const std::vector<std::uint32_t> none;
      auto it = index.find(o);
      return it == index.end() ? none : it->second;
    };
    for (const std::string* o : {&x, &y}) {
      for (auto a : get(atoms_of, *o)) {
        auto b = atom(a);
        if (!b || task.init[*b] != task.init[a] || task.derived[*b] != task.derived[a]) return false;
      }
      for (auto f : get(fluents_of, *o)) {
        auto g = fluent(f);
        if (!g || !same_number(task.init_fluents[*g], task.init_fluents[f])) return false;
      }
      // Every action that mentions x or y has an image that is the same action renamed.
      for (auto a : get(actions_of, *o)) {
        auto b = names.map_action(a, x, y);
        if (!b || work_left == 0) return false;
        --work_left;
        auto image = action_text(task.actions[a], atom, fluent);
        if (!image || *image != action_text(task.actions[*b], identity, identity)) return false;
      }
    }
    // The goal, the axioms and the timed literals that mention x or y, as multisets.
    if (!goal_text) return false;
    if (literal_goal) {
      for (const std::string* o : {&x, &y})
        for (auto k : get(goal_literals_of, *o)) {
          auto b = atom(goal_literals[k]->atom);
          if (!b || !goal_set.count({*b, goal_literals[k]->kind == Formula::Kind::Atom})) return false;
        }
    } else {
      auto goal_image = canonical(task.goal, atom, fluent);
      if (!goal_image || *goal_image != *goal_text) return false;
    }
    auto compare_sets = [&](const std::vector<std::uint32_t>& items, auto&& text) {
      std::vector<std::string> before, after;
      for (auto k : items) {
        auto b = text(k, identity, identity), a = text(k, atom, fluent);
        if (!b || !a) return false;
        before.push_back(std::move(*b));
        after.push_back(std::move(*a));
      }
      std::sort(before.begin(), before.end());
      std::sort(after.begin(), after.end());
      return before == after;
    };
    std::vector<std::uint32_t> axioms = get(axioms_of, x), tils = get(tils_of, x);
    for (auto k : get(axioms_of, y)) axioms.push_back(k);
    for (auto k : get(tils_of, y)) tils.push_back(k);
    std::sort(axioms.begin(), axioms.end());
    axioms.erase(std::unique(axioms.begin(), axioms.end()), axioms.end());
    std::sort(tils.begin(), tils.end());
    tils.erase(std::unique(tils.begin(), tils.end()), tils.end());
    auto axiom_text = [&](std::uint32_t k, const AtomMap& am, const AtomMap& fm) -> std::optional<std::string> {
      auto head = am(task.axioms[k].head);
      auto body = canonical(task.axioms[k].body, am, fm);
      if (!head || !body) return std::nullopt;
      return std::to_string(*head) + "<-" + *body;
    };
    auto til_text = [&](std::uint32_t k, const AtomMap& am, const AtomMap&) -> std::optional<std::string> {
      auto a = am(task.tils[k].atom);
      if (!a) return std::nullopt;
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.17g %u %d", task.tils[k].time, *a, task.tils[k].add ? 1 : 0);
      return std::string(buf);
    };
    return compare_sets(axioms, axiom_text) && compare_sets(tils, til_text);
  };

  // Candidates: objects of one declared type whose initial facts, fluents, goal atoms and actions
  // are the same up to their own name; then each swap is checked on the whole task.
  std::unordered_map<std::string, std::uint32_t> slot_of;
  auto add_group = [&](const std::vector<std::string>& group) {
    auto g = static_cast<std::uint32_t>(group_slots_.size());
    group_slots_.emplace_back();
    for (const auto& o : group) {
      auto slot = static_cast<std::uint32_t>(names_.size());
      names_.push_back(o);
      group_of_.push_back(g);
      group_slots_[g].push_back(slot);
      slot_of.emplace(o, slot);
    }
  };
  std::size_t checks_left = 20000;
  for (const auto& kind : task.object_kinds) {
    std::map<std::string, std::vector<std::string>> by_signature;
    for (const auto& o : kind) {
      if (over()) break;
      std::vector<std::string> facts;
      auto templ = [&](const std::vector<std::string>& parts) {
        std::vector<std::string> t = parts;
        for (std::size_t i = 1; i < t.size(); ++i)
          if (t[i] == o) t[i] = "?";
        return join_name(t);
      };
      auto it = atoms_of.find(o);
      if (it != atoms_of.end())
        for (auto a : it->second) {
          if (task.init[a]) facts.push_back("i" + templ(names.atom(a)));
          if (in_goal[a]) facts.push_back("g" + templ(names.atom(a)));
        }
      // The actions it takes part in (their static conditions are gone from the atoms).
      auto at = actions_of.find(o);
      if (at != actions_of.end())
        for (auto a : at->second) facts.push_back("a" + templ(names.action(a)));
      auto ft = fluents_of.find(o);
      if (ft != fluents_of.end())
        for (auto f : ft->second) {
          char buf[40];
          std::snprintf(buf, sizeof buf, "=%.17g", task.init_fluents[f]);
          facts.push_back("f" + templ(names.fluent(f)) + buf);
        }
      std::sort(facts.begin(), facts.end());
      std::string signature;
      for (const auto& f : facts) signature += f + "\n";
      by_signature[signature].push_back(o);
    }
    for (const auto& [signature, candidates] : by_signature) {
      // The first remaining candidate and those interchangeable with it form a group; the others
      // are tried again among themselves (a bounded number of times).
      std::vector<std::string> remaining = candidates;
      while (remaining.size() >= 2 && checks_left > 0) {
        std::vector<std::string> group{remaining[0]}, rest;
        for (std::size_t i = 1; i < remaining.size(); ++i) {
          if (checks_left > 0 && (--checks_left, interchangeable(remaining[0], remaining[i])))
            group.push_back(remaining[i]);
          else
            rest.push_back(remaining[i]);
        }
        remaining = std::move(rest);
        if (group.size() >= 2) add_group(group);
      }
    }
  }
  if (gave_up) {
    // Out of its time: no symmetry rather than a search that starts after its limit.
    *this = ObjectSymmetry();
    gave_up_ = true;
    return;
  }
  if (group_slots_.empty()) return;

  // What each action and timed literal mentions: its arguments and the objects of every atom and
  // fluent it reads or writes.
  auto slots_in = [&](const std::vector<std::string>& parts, std::vector<std::uint32_t>& out) {
    for (std::size_t i = 1; i < parts.size(); ++i) {
      auto it = slot_of.find(parts[i]);
      if (it != slot_of.end()) out.push_back(it->second);
    }
  };
  std::vector<std::vector<std::uint32_t>> atom_slots(names.atoms()), fluent_slots(names.fluents());
  for (std::uint32_t i = 0; i < names.atoms(); ++i) slots_in(names.atom(i), atom_slots[i]);
  for (std::uint32_t i = 0; i < names.fluents(); ++i) slots_in(names.fluent(i), fluent_slots[i]);
  action_slots_.resize(task.actions.size());
  for (std::uint32_t a = 0; a < task.actions.size(); ++a) {
    const GroundAction& act = task.actions[a];
    auto& out = action_slots_[a];
    slots_in(names.action(a), out);
    for (const Snap* snap : {&act.start, &act.end}) {
      for (const auto* atoms : {&snap->reads, &snap->writes})
        for (auto f : *atoms) out.insert(out.end(), atom_slots[f].begin(), atom_slots[f].end());
      for (const auto* fluents : {&snap->fluent_reads, &snap->fluent_writes})
        for (auto f : *fluents) out.insert(out.end(), fluent_slots[f].begin(), fluent_slots[f].end());
    }
    for (auto f : act.invariant_atoms) out.insert(out.end(), atom_slots[f].begin(), atom_slots[f].end());
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
  }
  til_slots_.resize(task.tils.size());
  for (std::uint32_t k = 0; k < task.tils.size(); ++k) til_slots_[k] = atom_slots[task.tils[k].atom];
  std::hash<std::string> hash;
  action_name_.resize(task.actions.size());
  action_args_.resize(task.actions.size());
  for (std::uint32_t a = 0; a < task.actions.size(); ++a) {
    action_name_[a] = hash(task.actions[a].name);
    const auto& slots = action_slots_[a];
    for (const auto& arg : task.actions[a].args) {
      Arg out{hash(arg), -1};
      auto it = slot_of.find(arg);
      if (it != slot_of.end()) {
        std::uint32_t g = group_of_[it->second];
        auto same_group = std::count_if(slots.begin(), slots.end(), [&](std::uint32_t s) { return group_of_[s] == g; });
        if (same_group == 1) out.slot = it->second;
      }
      action_args_[a].push_back(out);
    }
  }
}

std::vector<std::vector<std::string>> ObjectSymmetry::groups() const {
  std::vector<std::vector<std::string>> out;
  for (const auto& slots : group_slots_) {
    out.emplace_back();
    for (auto s : slots) out.back().push_back(names_[s]);
  }
  return out;
}

std::uint64_t ObjectSymmetry::orbit_key(std::uint32_t action, const Touched& touched) const {
  if (group_slots_.empty()) return action;
  auto mix = [](std::uint64_t h, std::uint64_t v) { return h ^ (v + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2)); };
  std::uint64_t key = action_name_[action];
  for (const Arg& arg : action_args_[action]) {
    bool stands_for_group = arg.slot >= 0 && !is_touched(static_cast<std::uint32_t>(arg.slot), touched);
    key = mix(key, stands_for_group ? 0x51ed270b27a1f3c5ULL ^ group_of_[static_cast<std::size_t>(arg.slot)] : arg.code);
  }
  return key;
}

bool ObjectSymmetry::redundant(std::uint32_t action, const Touched& touched) const {
  if (group_slots_.empty()) return false;
  const auto& slots = action_slots_[action];
  // Slots of one group are consecutive numbers, so an action's slots of one group are adjacent.
  for (std::size_t i = 0; i < slots.size(); ++i) {
    std::uint32_t g = group_of_[slots[i]];
    bool alone = (i == 0 || group_of_[slots[i - 1]] != g) && (i + 1 == slots.size() || group_of_[slots[i + 1]] != g);
    if (!alone || is_touched(slots[i], touched)) continue;
    // The first untouched object of the group stands for all the untouched ones.
    for (auto s : group_slots_[g]) {
      if (is_touched(s, touched)) continue;
      if (s != slots[i]) return true;
      break;
    }
  }
  return false;
}

}  // namespace restock::planner
