// `restock reason FILE.dl... [-F DIR] [-D DIR] [--explain ATOM]`: Soufflé's interface to the engine.
#include <chrono>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "queries/commands.h"
#include "reasoner/engine.h"
#include "reasoner/relation.h"

namespace restock::queries {

namespace {

struct ReasonOptions {
  std::vector<std::string> files;
  std::string fact_dir = ".";
  std::string output_dir = ".";
  std::vector<std::string> explain;
  std::vector<std::string> include_dirs;
  bool no_warnings = false;
  bool stats = false;
  int jobs = 1;
  std::string profile;
};

int run_reason(const ReasonOptions& o) {
  using Clock = std::chrono::steady_clock;
  auto t0 = Clock::now();
  reasoner::Engine engine;
  engine.parse_options().include_dirs = o.include_dirs;
  engine.set_warnings(!o.no_warnings);
  engine.set_fact_dir(o.fact_dir);
  engine.set_output_dir(o.output_dir);
  engine.set_heights(!o.explain.empty());  // one evaluation, nothing retracted
  engine.set_profile(!o.profile.empty());
  auto& diag = engine.diagnostics();
  auto flush = [&]() {
    std::cerr << diag.format_all();
    diag.clear();
  };
  engine.set_jobs(static_cast<unsigned>(o.jobs));
  bool ok = true;
  for (const auto& f : o.files) ok = engine.load_file(f) && ok;
  if (!ok) {
    flush();
    return kInputError;
  }
  if (!engine.prepare()) {
    flush();
    return kInputError;
  }
  auto t1 = Clock::now();
  if (!engine.evaluate()) {
    flush();
    return kInputError;
  }
  auto t2 = Clock::now();
  int status = kOk;
  if (!o.profile.empty()) {
    std::ofstream out(o.profile);
    if (!out || !engine.write_profile(out)) {
      std::cerr << "restock: cannot write the profile '" << o.profile << "'\n";
      status = kInputError;
    }
  }
  if (!engine.write_outputs(std::cout)) status = kInputError;
  for (const auto& atom : o.explain) {
    auto text = engine.explain(atom);
    if (!text) {
      status = kInputError;
      continue;
    }
    std::cout << *text;
    if (text->find(" does not hold") != std::string::npos || text->find(" has no answers") != std::string::npos)
      if (status == kOk) status = kDoesNotHold;
  }
  flush();
  if (o.stats) {
    std::size_t tuples = 0;
    for (const auto& r : engine.analysis().relations)
      if (const auto* rel = engine.relation(r.name)) tuples += rel->size();
    const auto& s = engine.stats();
    std::string split = o.jobs > 1 ? fmt::format(", {} rule runs split between {} threads", s.split_runs, o.jobs) : "";
    std::cerr << fmt::format(
        "restock: loaded in {:.3f} s, evaluated in {:.3f} s ({} strata, {} rounds{}, {} seals), {} tuples\n",
        std::chrono::duration<double>(t1 - t0).count(), std::chrono::duration<double>(t2 - t1).count(),
        s.strata_evaluated, s.iterations, split, s.seals, tuples);
  }
  return status;
}

}  // namespace

Runner add_reason_command(CLI::App& app) {
  auto o = std::make_shared<ReasonOptions>();
  CLI::App* cmd = app.add_subcommand("reason", "Evaluate Datalog programs (a Soufflé-compatible subset)");
  cmd->add_option("files", o->files, "Program files (.dl); several are read as one program")->required();
  cmd->add_option("-F,--fact-dir", o->fact_dir, "Directory of .facts input files")->capture_default_str()->take_last();
  cmd->add_option("-D,--output-dir", o->output_dir, "Directory for .csv outputs; '-' for standard output")
      ->capture_default_str()
      ->take_last();
  cmd->add_option("-I,--include-dir", o->include_dirs, "Directory searched by #include");
  cmd->add_option("--explain", o->explain,
                  "Print the shortest derivation of an atom, e.g. 'store_in(\"a\", T)' (repeatable)");
  cmd->add_flag("-w,--no-warn", o->no_warnings, "Do not print warnings");
  cmd->add_flag("--stats", o->stats, "Print load and evaluation times on standard error");
  cmd->add_option("-p,--profile", o->profile,
                  "Write per rule and per stratum time, rounds and tuples to FILE (see 'restock profile')");
  cmd->add_option("-j,--jobs", o->jobs, "Threads for evaluation: large semi-naive rounds are split between them")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  return [cmd, o]() -> int {
    if (!cmd->parsed()) return -1;
    return run_reason(*o);
  };
}

}  // namespace restock::queries
