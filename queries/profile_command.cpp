// `restock profile FILE`: the profile written by `restock reason -p FILE`, rules sorted by time,
// then the strata, so a rule author finds the slow rule.
#include <algorithm>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "queries/commands.h"
#include "reasoner/profile.h"

namespace restock::queries {

namespace {

struct ProfileOptions {
  std::string file;
  std::size_t top = 20;
};

int run_profile(const ProfileOptions& o) {
  std::vector<reasoner::ProfileEntry> entries;
  std::string error;
  if (!reasoner::read_profile(o.file, entries, error)) {
    std::cerr << error << "\n";
    return kInputError;
  }
  std::vector<const reasoner::ProfileEntry*> rules, strata;
  double total = 0;
  for (const auto& e : entries) {
    if (e.kind == "rule") rules.push_back(&e);
    if (e.kind == "stratum") {
      strata.push_back(&e);
      total += e.seconds;
    }
  }
  auto by_time = [](const reasoner::ProfileEntry* a, const reasoner::ProfileEntry* b) {
    return a->seconds > b->seconds || (a->seconds == b->seconds && a->id < b->id);
  };
  std::sort(rules.begin(), rules.end(), by_time);
  std::sort(strata.begin(), strata.end(), by_time);
  std::cout << fmt::format("evaluation: {:.3f} s in {} strata\n\n", total, strata.size());
  std::cout << fmt::format("{:>9}  {:>6}  {:>6}  {:>10}  {}\n", "time s", "%", "runs", "tuples", "rule");
  std::size_t shown = 0;
  for (const auto* r : rules) {
    if (shown++ == o.top) {
      std::cout << fmt::format("... {} more rules (--top N shows more)\n", rules.size() - o.top);
      break;
    }
    double pct = total > 0 ? 100.0 * r->seconds / total : 0.0;
    std::cout << fmt::format("{:>9.4f}  {:>6.1f}  {:>6}  {:>10}  {}  ({})\n", r->seconds, pct, r->count, r->tuples,
                             r->text, r->where);
  }
  std::cout << fmt::format("\n{:>9}  {:>6}  {:>6}  {}\n", "time s", "rounds", "stratum", "relations");
  for (const auto* s : strata)
    std::cout << fmt::format("{:>9.4f}  {:>6}  {:>7}  {}\n", s->seconds, s->count, s->id, s->where);
  return kOk;
}

}  // namespace

Runner add_profile_command(CLI::App& app) {
  auto o = std::make_shared<ProfileOptions>();
  CLI::App* cmd = app.add_subcommand("profile", "Summarise a profile written by 'restock reason -p FILE'");
  cmd->add_option("file", o->file, "The profile file")->required();
  cmd->add_option("--top", o->top, "How many rules to list (slowest first)")->capture_default_str();
  return [cmd, o]() -> int {
    if (!cmd->parsed()) return -1;
    return run_profile(*o);
  };
}

}  // namespace restock::queries
