// Reading PDDL 2.1 domains and problems, and checking them against each other. Errors go to
// Diagnostics with file:line:col and the name involved.
#pragma once

#include <string>

#include "planner/pddl/ast.h"
#include "reasoner/diagnostics.h"

namespace restock::planner::pddl {

bool parse_domain_file(const std::string& path, Domain& out, reasoner::Diagnostics& diag);
bool parse_domain_string(const std::string& text, const std::string& name, Domain& out, reasoner::Diagnostics& diag);
bool parse_problem_file(const std::string& path, Problem& out, reasoner::Diagnostics& diag);
bool parse_problem_string(const std::string& text, const std::string& name, Problem& out, reasoner::Diagnostics& diag);

/// Static checks of a domain: undefined types, predicates and functions, arity, variables not in
/// scope, requirements restock does not support (named as such), constructs used without the
/// requirement that allows them.
bool check_domain(const Domain& domain, reasoner::Diagnostics& diag, std::vector<ActionDefect>* defects = nullptr);
/// Static checks of a problem against its domain: domain name, undefined objects, predicates and
/// functions, arity, object types.
bool check_problem(const Domain& domain, const Problem& problem, reasoner::Diagnostics& diag);

}  // namespace restock::planner::pddl
