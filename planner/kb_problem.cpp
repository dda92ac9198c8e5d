#include "planner/kb_problem.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "reasoner/value.h"

#ifndef RESTOCK_SOURCE_DIR
#define RESTOCK_SOURCE_DIR "."
#endif

namespace restock::planner {

namespace {

using reasoner::BaseType;

bool pddl_name(const std::string& s) {
  if (s.empty() || !std::isalpha(static_cast<unsigned char>(s[0]))) return false;
  for (char c : s)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-') return false;
  return true;
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

/// A PDDL identifier made from a name: lower case, each run of other characters than letters,
/// digits, '-' and '_' one '_', starting with a letter (else `kind` and '-' before it).
std::string identifier_from(const std::string& name, const std::string& kind) {
  std::string id;
  for (char c : name) {
    auto u = static_cast<unsigned char>(c);
    if (u < 0x80 && (std::isalnum(u) || c == '-' || c == '_'))
      id += static_cast<char>(std::tolower(u));
    else if (id.empty() || id.back() != '_')
      id += '_';
  }
  while (!id.empty() && id.back() == '_') id.pop_back();
  while (!id.empty() && id.front() == '_') id.erase(id.begin());
  if (id.empty() || !std::isalpha(static_cast<unsigned char>(id[0]))) id = kind + (id.empty() ? "" : "-" + id);
  return id;
}

/// Gives every name its PDDL identifier: names PDDL reads back as they are keep theirs; the
/// others get one made from them, unique among all (a number appended when needed).
void assign_ids(const std::vector<std::pair<std::string, std::string>>& names, KbProblem& out) {
  std::set<std::string> used;
  for (const auto& [name, kind] : names)
    if (pddl_name(name) && lower(name) == name) {
      out.pddl_ids[name] = name;
      used.insert(name);
    }
  for (const auto& [name, kind] : names) {
    if (out.pddl_ids.count(name)) continue;
    std::string base = identifier_from(name, kind), id = base;
    for (int n = 2; used.count(id); ++n) id = base + "-" + std::to_string(n);
    used.insert(id);
    out.pddl_ids[name] = id;
  }
  for (const auto& [name, id] : out.pddl_ids) out.kb_names[id] = name;
}

Plan rename(const Plan& plan, const std::map<std::string, std::string>& names) {
  Plan out = plan;
  for (auto& step : out.steps)
    for (auto& a : step.args) {
      auto it = names.find(a);
      if (it != names.end()) a = it->second;
    }
  return out;
}

}  // namespace

Plan KbProblem::with_kb_names(const Plan& plan) const { return rename(plan, kb_names); }
Plan KbProblem::with_pddl_ids(const Plan& plan) const { return rename(plan, pddl_ids); }

std::string domain_file(DomainStyle style) {
  return (std::filesystem::path(RESTOCK_SOURCE_DIR) / "planner" / "domains" /
          (style == DomainStyle::Clean ? "restock.pddl" : "restock-popf.pddl"))
      .string();
}

const char* domain_style_name(DomainStyle style) { return style == DomainStyle::Clean ? "clean" : "popf-style"; }

bool parse_domain_style(const std::string& text, DomainStyle& out) {
  if (text == "clean")
    out = DomainStyle::Clean;
  else if (text == "popf-style")
    out = DomainStyle::PopfStyle;
  else
    return false;
  return true;
}

std::optional<std::vector<KbGoal>> goals_from_query(knowledge::Store& store, const std::string& query,
                                                    reasoner::Diagnostics& diag) {
  auto& e = store.engine();
  auto result = e.query(query);
  if (!result) {
    for (const auto& d : e.diagnostics().all()) diag.error(d.location, d.message);
    e.diagnostics().clear();
    return std::nullopt;
  }
  if (result->variables.size() < 2 || result->types[0] != BaseType::Symbol || result->types[1] != BaseType::Symbol) {
    diag.error({}, "the query '" + query +
                       "' must give (product, table) pairs: its first two variables are the "
                       "product and the table it goes to, e.g. store_in(P, T)");
    return std::nullopt;
  }
  std::vector<KbGoal> goals;
  std::set<std::string> seen;
  for (const auto& row : result->rows) {
    KbGoal g{e.format_value(row[0], BaseType::Symbol), e.format_value(row[1], BaseType::Symbol)};
    if (!store.world().table(g.table)) {
      diag.error({}, "the query's answer (" + g.product + ", " + g.table + ") names '" + g.table +
                         "', which is not a table of the world");
      return std::nullopt;
    }
    if (!seen.insert(g.product).second) {
      diag.error({}, "the query sends product '" + g.product + "' to two tables");
      return std::nullopt;
    }
    goals.push_back(g);
  }
  return goals;
}

std::optional<KbProblem> problem_from_store(knowledge::Store& store, const std::vector<KbGoal>& goals,
                                            DomainStyle style, reasoner::Diagnostics& diag) {
  auto& e = store.engine();
  const auto& world = store.world();
  KbProblem out;
  // Why products without a goal have none.
  std::map<std::string, std::string> reason;
  for (const auto& r : e.text_tuples("outcome"))
    if (r[1] == "(stays)") reason[r[0]] = r[2];
  std::set<std::string> with_goal;
  for (const auto& g : goals) with_goal.insert(g.product);
  std::vector<std::string> products;
  for (const auto& r : e.text_tuples("initially_on")) products.push_back(r[0]);
  for (const auto& p : products)
    if (!with_goal.count(p))
      out.skipped.emplace_back(p, reason.count(p) ? reason[p] : "no goal: the query does not ask for it");
  // Every name gets a PDDL identifier; the problem says which differ from the knowledge base's.
  std::vector<std::pair<std::string, std::string>> objects;
  for (const auto& w : world.waypoints) objects.emplace_back(w.name, "waypoint");
  for (const auto& t : world.tables) objects.emplace_back(t.name, "table");
  for (const auto& r : world.robots) objects.emplace_back(r.name, "robot");
  for (const auto& p : products) objects.emplace_back(p, "product");
  assign_ids(objects, out);
  auto id = [&](const std::string& name) {
    auto it = out.pddl_ids.find(name);
    if (it != out.pddl_ids.end()) return it->second;
    // Not an object of the world or a product: a name the rules derived (never expected).
    diag.error({}, "internal error: '" + name + "' is in the knowledge base's state but not an object of the problem");
    return identifier_from(name, "object");
  };
  std::size_t errors_before = diag.error_count();
  const knowledge::Table* delivery = world.table(world.delivery_table);
  std::ostringstream pd;
  pd << ";; Generated by restock from the knowledge base of store '" << store.name() << "' ("
     << domain_style_name(style) << " domain).\n";
  for (const auto& [name, pddl] : out.pddl_ids)
    if (name != pddl) pd << ";; " << pddl << " is '" << name << "'\n";
  std::string problem_name = identifier_from(store.name(), "store");
  if (style == DomainStyle::Clean) {
    pd << "(define (problem " << problem_name << "-restock)\n  (:domain restock)\n  (:objects";
    for (const auto& r : world.robots) pd << " " << id(r.name);
    pd << " - robot\n   ";
    for (const auto& w : world.waypoints) pd << " " << id(w.name);
    pd << " - waypoint\n   ";
    for (const auto& t : world.tables) pd << " " << id(t.name);
    pd << " - table";
    if (!products.empty()) {
      pd << "\n   ";
      for (const auto& p : products) pd << " " << id(p);
      pd << " - product";
    }
    pd << ")\n  (:init";
    // The state as the knowledge base has it now: where robots stand, what they hold, where
    // products rest (at the start: every product on its delivery slot).
    for (const auto& r : e.text_tuples("now_robot_at")) pd << "\n    (robot-at " << id(r[0]) << " " << id(r[1]) << ")";
    for (const auto& r : e.text_tuples("now_held"))
      pd << "\n    (holding " << id(r[0]) << " " << id(r[1]) << ") (loaded " << id(r[0]) << ")";
    for (const auto& t : world.tables) pd << "\n    (table-at " << id(t.name) << " " << id(t.waypoint) << ")";
    std::set<std::string> resting;
    for (const auto& r : e.text_tuples("now_on"))
      if (resting.insert(r[0]).second) pd << "\n    (on " << id(r[0]) << " " << id(r[1]) << ")";
    for (const auto& r : e.text_tuples("placed_at")) pd << "\n    (placed " << id(r[0]) << ")";
    for (const auto& g : goals) pd << "\n    (store-in " << id(g.product) << " " << id(g.table) << ")";
    for (const auto& r : e.text_tuples("free_slots")) pd << "\n    (= (free-slots " << id(r[0]) << ") " << r[1] << ")";
    for (const auto& r : e.text_tuples("pick_time")) pd << "\n    (= (pick-time) " << r[0] << ")";
    for (const auto& r : e.text_tuples("place_time")) pd << "\n    (= (place-time) " << r[0] << ")";
    for (const auto& r : e.text_tuples("travel_time"))
      pd << "\n    (= (travel-time " << id(r[0]) << " " << id(r[1]) << ") " << r[2] << ")";
    pd << ")\n  (:goal (and";
    for (const auto& g : goals) {
      pd << "\n    (on " << id(g.product) << " " << id(g.table) << ")";
      out.goals.push_back(g);
    }
    pd << "))\n  (:metric minimize (total-time)))\n";
  } else {
    // The report's domain knows four table kinds, one predicate and one place action each.
    static const std::map<std::string, std::string> kind_predicate = {{"stock", "stock_table"},
                                                                      {"refrigerated", "refrigerated_table"},
                                                                      {"bin", "bin_table"},
                                                                      {"shelf", "shelf_table"}};
    std::set<std::string> full, not_full, cold, not_cold;
    for (const auto& r : e.text_tuples("is_full")) full.insert(r[0]);
    for (const auto& r : e.text_tuples("is_not_full")) not_full.insert(r[0]);
    for (const auto& r : e.text_tuples("is_refrigerated")) cold.insert(r[0]);
    for (const auto& r : e.text_tuples("is_not_refrigerated")) not_cold.insert(r[0]);
    std::vector<KbGoal> kept;
    for (const auto& g : goals) {
      const knowledge::Table* t = world.table(g.table);
      if (!kind_predicate.count(t->kind) || t->kind == "stock") {
        out.skipped.emplace_back(g.product, "the POPF-style domain has no place action for a table of kind '" +
                                                t->kind + "' (use the clean domain)");
        continue;
      }
      kept.push_back(g);
    }
    pd << "(define (problem " << problem_name << "-restock-popf)\n  (:domain restock-popf)\n  (:objects";
    for (const auto& r : world.robots) pd << " " << id(r.name);
    pd << " - robot\n   ";
    for (const auto& w : world.waypoints) pd << " " << id(w.name);
    pd << " - waypoint";
    if (!products.empty()) {
      pd << "\n   ";
      for (const auto& p : products) pd << " " << id(p);
      pd << " - object";
    }
    pd << ")\n  (:init";
    for (const auto& r : world.robots)
      pd << "\n    (robot-at " << id(r.name) << " " << id(r.start) << ") (free " << id(r.name) << ") (can_move "
         << id(r.name) << ")";
    std::set<std::string> marked;
    for (const auto& t : world.tables) {
      auto it = kind_predicate.find(t.kind);
      if (it != kind_predicate.end() && marked.insert(it->second + t.waypoint).second)
        pd << "\n    (" << it->second << " " << id(t.waypoint) << ")";
    }
    for (const auto& p : products) {
      pd << "\n    (object-at " << id(p) << " " << id(delivery->waypoint) << ")";
      if (full.count(p)) pd << " (is_full " << id(p) << ")";
      if (not_full.count(p)) pd << " (is_not_full " << id(p) << ")";
      if (cold.count(p)) pd << " (is_refrigerated " << id(p) << ")";
      if (not_cold.count(p)) pd << " (is_not_refrigerated " << id(p) << ")";
    }
    pd << ")\n  (:goal (and";
    for (const auto& g : kept) {
      pd << "\n    (stored " << id(g.product) << ") (object-at " << id(g.product) << " "
         << id(world.table(g.table)->waypoint) << ")";
      out.goals.push_back(g);
    }
    pd << "))\n  (:metric minimize (total-time)))\n";
  }
  if (diag.error_count() != errors_before) return std::nullopt;
  out.pddl = pd.str();
  return out;
}

std::optional<KbProblem> problem_from_query(knowledge::Store& store, const std::string& query, DomainStyle style,
                                            reasoner::Diagnostics& diag) {
  auto goals = goals_from_query(store, query, diag);
  if (!goals) return std::nullopt;
  return problem_from_store(store, *goals, style, diag);
}

}  // namespace restock::planner
