// The reasoner's library API: load programs, add and retract facts, evaluate (incrementally after
// the first time), query, explain, and write outputs as Soufflé does.
#pragma once

#include <iosfwd>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "reasoner/analysis.h"
#include "reasoner/diagnostics.h"
#include "reasoner/parser.h"
#include "reasoner/value.h"

namespace restock::reasoner {

class Relation;

/// Answers of a query: one column per variable, in order of first occurrence.
struct QueryResult {
  std::vector<std::string> variables;
  std::vector<BaseType> types;
  std::vector<std::vector<Value>> rows;  // sorted, distinct
};

/// The facts that one evaluation added and removed, per relation (in declaration order, each list
/// sorted): input facts asserted or retracted since the previous evaluation and the derived facts
/// that changed. What cancels out (asserted and retracted, removed and derived again) is not in it.
struct Changes {
  struct Entry {
    std::string relation;
    std::vector<std::vector<Value>> added, removed;
  };
  std::vector<Entry> relations;
  bool empty() const { return relations.empty(); }
};

struct EvaluationStats {
  std::size_t strata_evaluated = 0;   // strata that did any work in the last evaluate()
  std::size_t strata_recomputed = 0;  // of those, evaluated from scratch
  std::size_t iterations = 0;         // semi-naive rounds
  std::size_t split_runs = 0;         // rule runs whose delta was split between threads (set_jobs)
  std::size_t seals = 0;              // seals of relations' tuples (Relation::seal; without heights)
  std::size_t checked = 0;            // derived tuples whose support was checked after a removal
  std::size_t removed = 0;            // of those, removed for lack of support below them
  std::size_t revived = 0;            // of those, back with another derivation
  double seconds = 0.0;
};

class Engine {
 public:
  Engine();
  ~Engine();
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  ParseOptions& parse_options();
  /// Adds a program file (with what it includes). Errors go to diagnostics(); false on error.
  bool load_file(const std::string& path);
  bool load_string(const std::string& text, const std::string& name = "<string>");

  /// Where .input reads NAME.facts (-F) and .output writes NAME.csv (-D; "-" for stdout).
  void set_fact_dir(const std::string& dir);
  void set_output_dir(const std::string& dir);
  /// Whether each derived tuple records its height: one more than the highest tuple of its stratum
  /// in a derivation of it, which retractions (delete-rederive) and explain() (the shortest
  /// derivation) use. On by default. A one-shot evaluation may turn it off, saving 4 bytes and a
  /// little time per derived tuple; an update or explanation after such an evaluation evaluates
  /// the program again, with heights.
  void set_heights(bool on);
  /// Threads for evaluation (1 by default). A semi-naive round whose delta is large is split
  /// between them, for rules that only read tuples and compute numbers. Into a relation of
  /// set_concurrent_insertion_bytes() or more without heights, the threads insert what they find
  /// themselves (ids then in no fixed order); otherwise one thread stores the tuples found, in the
  /// same order for the same count of threads.
  void set_jobs(unsigned jobs);
  /// With several jobs, a split round's threads insert what they derive themselves once the
  /// relation they derive holds at least this many bytes (default 64 MiB: below, the caches make
  /// one thread's insertions cheaper; tests set it lower).
  void set_concurrent_insertion_bytes(std::size_t bytes);
  /// Whether to warn (unused relations, variables used once). On by default.
  void set_warnings(bool on);
  /// Records, per rule and per stratum, time, plan runs or rounds and tuples derived (profile.h).
  void set_profile(bool on);
  /// Writes the profile recorded so far; false when profiling is off.
  bool write_profile(std::ostream& out) const;

  /// Analyses the loaded program and reads its .input files. Called by evaluate() if needed.
  bool prepare();
  /// Brings every derived relation up to date with the facts: from scratch the first time, then
  /// incrementally, at a cost that follows the change (semi-naive continuation after insertions;
  /// removal of what lost its support after retractions, within the stratum; strata whose
  /// aggregates read a changed relation are recomputed and their difference applied).
  bool evaluate();
  /// Runs every .output and .printsize directive. `out` receives standard-output results.
  bool write_outputs(std::ostream& out);

  /// Adds an input fact, e.g. `product("cube_8", "hagelslag", 0.5)`. Takes effect at evaluate().
  bool add_fact(const std::string& atom_text);
  /// Adds an input fact given as fact-file fields (symbols unquoted). `origin` says where it came
  /// from in explanations (e.g. "products.tsv:4").
  bool add_fact(const std::string& relation, const std::vector<std::string>& fields, const std::string& origin = "");
  /// Reads a ground atom as its relation and its fields as a fact file holds them (symbols
  /// unquoted), so the caller can check a fact before adding it; nullopt (with a diagnostic) when
  /// the atom is not a ground atom of a declared relation.
  std::optional<std::pair<std::string, std::vector<std::string>>> fact_fields(const std::string& atom_text);
  /// Retracts an input fact; false (with a diagnostic) when it is not an input fact.
  bool retract_fact(const std::string& atom_text);
  bool retract_fact(const std::string& relation, const std::vector<std::string>& fields);

  /// The facts changed by the last evaluate() (only tracked after set_track_changes).
  void set_track_changes(bool on);
  const Changes& last_changes() const;

  /// Answers a conjunctive query such as `store_in(P, T), !bin(T)` (literals separated by ',').
  std::optional<QueryResult> query(const std::string& text);
  /// Whether a ground atom holds.
  std::optional<bool> holds(const std::string& atom_text);
  /// A derivation tree of a ground atom (or of each answer of an atom with variables), down to
  /// input facts, choosing the shortest derivation; says so when the fact does not hold.
  std::optional<std::string> explain(const std::string& atom_text);

  const Analysis& analysis() const;
  const ast::Program& program() const;
  const Relation* relation(const std::string& name) const;
  /// All tuples of a relation, sorted by the column types' orders.
  std::vector<std::vector<Value>> tuples(const std::string& name) const;
  /// The same tuples as text, each value as a fact file holds it (symbols unquoted); empty for an
  /// unknown relation.
  std::vector<std::vector<std::string>> text_tuples(const std::string& name) const;
  SymbolTable& symbols();
  /// Formats one tuple as `name(v1, v2)` with symbols quoted.
  std::string format_atom(const std::string& relation, const std::vector<Value>& tuple) const;
  /// A value for people: symbols unquoted, floats with the fewest digits that read back the same.
  std::string format_value(Value v, BaseType type) const;

  Diagnostics& diagnostics();
  const EvaluationStats& stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace restock::reasoner
