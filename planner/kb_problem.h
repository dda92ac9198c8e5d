// Problem generation from the store's knowledge base: the derived facts and the goals a query
// returns become a PDDL problem for one of the restock domains.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "planner/plan.h"
#include "reasoner/diagnostics.h"
#include "reasoner/knowledge/store.h"

namespace restock::planner {

enum class DomainStyle { Clean, PopfStyle };

/// The domain file of a style, in the planner's shipped domains folder.
std::string domain_file(DomainStyle style);
const char* domain_style_name(DomainStyle style);
/// Reads "clean" or "popf-style".
bool parse_domain_style(const std::string& text, DomainStyle& out);

struct KbGoal {
  std::string product, table;
};

struct KbProblem {
  std::string pddl;                                          // the problem text
  std::vector<KbGoal> goals;                                 // the goals it contains (knowledge-base names)
  std::vector<std::pair<std::string, std::string>> skipped;  // product -> why it has no goal
  // Every object's PDDL identifier: the knowledge base's name when it is one PDDL reads back as it
  // is (a letter, then letters, digits, '-' and '_', lower case), otherwise one made from it
  // ("cube,1" -> "cube_1", "Käse" -> "k_se"), unique; the problem lists the renamed ones.
  std::map<std::string, std::string> pddl_ids;  // knowledge-base name -> PDDL identifier
  std::map<std::string, std::string> kb_names;  // PDDL identifier -> knowledge-base name
  /// The plan with the knowledge base's names for the PDDL identifiers (for people and the
  /// simulator), and back (for plan files that go with the problem).
  Plan with_kb_names(const Plan& plan) const;
  Plan with_pddl_ids(const Plan& plan) const;
};

/// The goals of `query` (a conjunctive query whose first two variables are a product and a
/// table, e.g. `store_in(P, T)`), for the store. Products the rules cannot place are listed in
/// `skipped` with their reason (from the store's outcome relation).
std::optional<std::vector<KbGoal>> goals_from_query(knowledge::Store& store, const std::string& query,
                                                    reasoner::Diagnostics& diag);

/// Writes the problem for `goals`. Products of the store that cannot be placed, or (POPF style)
/// whose table kind has no place action, are skipped with their reason.
std::optional<KbProblem> problem_from_store(knowledge::Store& store, const std::vector<KbGoal>& goals,
                                            DomainStyle style, reasoner::Diagnostics& diag);

/// goals_from_query, then problem_from_store.
std::optional<KbProblem> problem_from_query(knowledge::Store& store, const std::string& query, DomainStyle style,
                                            reasoner::Diagnostics& diag);

}  // namespace restock::planner
