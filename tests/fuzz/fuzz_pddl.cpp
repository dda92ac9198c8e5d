// libFuzzer target: the PDDL parser and checker. The input is a domain, optionally followed by a
// line `;;;; problem` and a problem; both are parsed and checked against each other.
#include <cstddef>
#include <cstdint>
#include <string>

#include "planner/pddl/parser.h"

using namespace restock::planner;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
  std::string domain_text = text, problem_text;
  const std::string marker = ";;;; problem";
  if (auto at = text.find(marker); at != std::string::npos) {
    domain_text = text.substr(0, at);
    problem_text = text.substr(at + marker.size());
  }
  restock::reasoner::Diagnostics diag;
  pddl::Domain domain;
  if (pddl::parse_domain_string(domain_text, "domain.pddl", domain, diag) && pddl::check_domain(domain, diag) &&
      !problem_text.empty()) {
    pddl::Problem problem;
    if (pddl::parse_problem_string(problem_text, "problem.pddl", problem, diag))
      pddl::check_problem(domain, problem, diag);
  }
  (void)diag.format_all();
  return 0;
}
