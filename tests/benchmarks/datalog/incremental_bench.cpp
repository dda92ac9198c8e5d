// Incremental update benchmark: single-edge asserts and retracts on a graph program, each timed
// as the REPL runs it (add or retract the fact, evaluate with change tracking on), beside the time
// of evaluating the same facts from scratch in a fresh engine. tests/benchmarks/datalog/incremental.py
// runs it and prints the table; see README.md in this folder.
//
// usage: incremental_bench PROGRAM.dl FACT_DIR RELATION NODES [--ops N] [--scratch N] [--seed S]
// Prints one JSON object on stdout.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "reasoner/engine.h"
#include "reasoner/relation.h"

namespace {

using restock::reasoner::Engine;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

bool load(Engine& e, const std::string& program, const std::string& facts) {
  e.set_warnings(false);
  e.set_fact_dir(facts);
  if (!e.load_file(program) || !e.evaluate()) {
    std::cerr << e.diagnostics().format_all();
    return false;
  }
  return true;
}

std::size_t total_tuples(const Engine& e) {
  std::size_t n = 0;
  for (const auto& r : e.analysis().relations)
    if (const auto* rel = e.relation(r.name)) n += rel->size();
  return n;
}

std::size_t changed(const Engine& e) {
  std::size_t n = 0;
  for (const auto& entry : e.last_changes().relations) n += entry.added.size() + entry.removed.size();
  return n;
}

struct Sample {
  double ms;
  std::size_t changes;
};

void print_samples(const char* name, const std::vector<Sample>& s, bool last) {
  std::printf("  \"%s\": [", name);
  for (std::size_t i = 0; i < s.size(); ++i) std::printf("%s[%.4f, %zu]", i ? ", " : "", s[i].ms, s[i].changes);
  std::printf("]%s\n", last ? "" : ",");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 5) {
    std::cerr << "usage: incremental_bench PROGRAM.dl FACT_DIR RELATION NODES [--ops N] [--scratch N] [--seed S]\n";
    return 2;
  }
  std::string program = argv[1], facts = argv[2], relation = argv[3];
  int nodes = std::atoi(argv[4]);
  int ops = 100, scratch_runs = 3;
  unsigned seed = 7;
  for (int i = 5; i + 1 < argc; i += 2) {
    std::string flag = argv[i];
    if (flag == "--ops")
      ops = std::atoi(argv[i + 1]);
    else if (flag == "--scratch")
      scratch_runs = std::atoi(argv[i + 1]);
    else if (flag == "--seed")
      seed = static_cast<unsigned>(std::atoi(argv[i + 1]));
    else {
      std::cerr << "unknown option " << flag << "\n";
      return 2;
    }
  }
  if (nodes < 2 || ops < 1 || scratch_runs < 1) {
    std::cerr << "NODES must be at least 2, --ops and --scratch at least 1\n";
    return 2;
  }

  // From scratch: a fresh engine reads the facts and evaluates.
  std::vector<double> scratch;
  std::size_t tuples = 0;
  for (int i = 0; i < scratch_runs; ++i) {
    auto t0 = Clock::now();
    Engine e;
    if (!load(e, program, facts)) return 1;
    scratch.push_back(ms_since(t0));
    tuples = total_tuples(e);
  }

  Engine e;
  if (!load(e, program, facts)) return 1;
  e.set_track_changes(true);
  std::set<std::pair<int, int>> edges;
  for (const auto& row : e.text_tuples(relation)) edges.emplace(std::stoi(row[0]), std::stoi(row[1]));
  std::vector<std::pair<int, int>> original(edges.begin(), edges.end());
  std::mt19937 rng(seed);

  auto timed = [&](bool add, std::pair<int, int> edge) -> Sample {
    std::vector<std::string> fields{std::to_string(edge.first), std::to_string(edge.second)};
    auto t0 = Clock::now();
    bool ok = add ? e.add_fact(relation, fields) : e.retract_fact(relation, fields);
    ok = ok && e.evaluate();
    double ms = ms_since(t0);
    if (!ok) {
      std::cerr << e.diagnostics().format_all();
      std::exit(1);
    }
    if (add)
      edges.insert(edge);
    else
      edges.erase(edge);
    return {ms, changed(e)};
  };

  // Each round: retract an edge of the graph and assert it again; assert a new edge and retract it.
  std::vector<Sample> inserts, retracts;
  for (int i = 0; i < ops; ++i) {
    auto old_edge = original[rng() % original.size()];
    retracts.push_back(timed(false, old_edge));
    inserts.push_back(timed(true, old_edge));
    std::pair<int, int> fresh;
    do {
      fresh = {static_cast<int>(rng() % static_cast<unsigned>(nodes)),
               static_cast<int>(rng() % static_cast<unsigned>(nodes))};
    } while (fresh.first == fresh.second || edges.count(fresh));
    inserts.push_back(timed(true, fresh));
    retracts.push_back(timed(false, fresh));
  }

  // The updates must leave what evaluation from scratch gives.
  bool agrees = total_tuples(e) == tuples;

  std::printf("{\n  \"tuples\": %zu,\n  \"agrees\": %s,\n", tuples, agrees ? "true" : "false");
  std::printf("  \"scratch_ms\": [");
  for (std::size_t i = 0; i < scratch.size(); ++i) std::printf("%s%.3f", i ? ", " : "", scratch[i]);
  std::printf("],\n");
  print_samples("insert", inserts, false);
  print_samples("retract", retracts, true);
  std::printf("}\n");
  return agrees ? 0 : 1;
}
