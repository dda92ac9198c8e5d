// Evaluation profile (`restock reason -p FILE`): per rule and per stratum, the time spent, the
// plan runs or semi-naive rounds, and the tuples derived, written as a tab-separated file that
// `restock profile FILE` summarises.
#pragma once

#include <chrono>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "reasoner/analysis.h"
#include "reasoner/ast.h"

namespace restock::reasoner {

struct Profile {
  struct Rule {
    double seconds = 0;
    std::uint64_t runs = 0;    // plan executions (one per delta atom per round)
    std::uint64_t tuples = 0;  // new tuples it derived
  };
  struct Stratum {
    double seconds = 0;
    std::uint64_t iterations = 0;  // semi-naive rounds
    std::uint64_t evaluations = 0;
  };
  std::vector<Rule> rules;      // by clause id
  std::vector<Stratum> strata;  // by stratum index

  static double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  }
  void add_rule(std::uint32_t clause, double seconds, std::uint64_t tuples);

  /// Lines `stratum INDEX SECONDS ITERATIONS EVALUATIONS RELATIONS` and
  /// `rule CLAUSE SECONDS RUNS TUPLES STRATUM LOCATION TEXT`, tab-separated, after a header line.
  void write(std::ostream& out, const ast::Program& program, const Analysis& analysis) const;
};

/// One line of a profile file, read back.
struct ProfileEntry {
  std::string kind;  // "stratum" or "rule"
  std::string id;
  double seconds = 0;
  std::uint64_t count = 0;   // rounds (stratum) or runs (rule)
  std::uint64_t tuples = 0;  // rule: tuples derived; stratum: evaluations
  std::string where;         // rule: location; stratum: its relations
  std::string text;          // rule: the clause
};

/// Reads a profile file; false with `error` (file:line) when it is not one.
bool read_profile(const std::string& path, std::vector<ProfileEntry>& entries, std::string& error);

}  // namespace restock::reasoner
