// libFuzzer target: the plan reader and the validator, on the report's POPF-style restock domain
// and problem (planner/domains/), which exercise durative actions, numeric fluents and mutexes.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "planner/pddl/parser.h"
#include "planner/plan.h"
#include "planner/validate/validator.h"

using namespace restock::planner;

namespace {

pddl::Domain domain;
pddl::Problem problem;

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  restock::reasoner::Diagnostics diag;
  const std::string dir = std::string(RESTOCK_SOURCE_DIR) + "/planner/domains/";
  if (!pddl::parse_domain_file(dir + "restock-popf.pddl", domain, diag) || !pddl::check_domain(domain, diag) ||
      !pddl::parse_problem_file(dir + "restock-popf-problem.pddl", problem, diag) ||
      !pddl::check_problem(domain, problem, diag))
    std::abort();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
  restock::reasoner::Diagnostics diag;
  Plan plan;
  if (!parse_plan_string(text, "plan.txt", plan, diag) || plan.steps.size() > 200) {
    (void)diag.format_all();
    return 0;
  }
  ValidateOptions options;
  options.keep_going = true;
  ValidationReport report = validate(domain, problem, plan, options);
  (void)report.summary();
  (void)format_plan(plan);
  return 0;
}
