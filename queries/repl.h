// `restock repl`: a `?-` prompt over a store's knowledge base (or over .dl files), in the spirit of
// KnowRob's shell and PlanSys2's terminal.
#pragma once

#include <istream>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "reasoner/engine.h"
#include "reasoner/knowledge/store.h"

namespace restock::queries {

class Repl {
 public:
  Repl(std::ostream& out, std::ostream& err);
  /// Opens a store (its knowledge base), or, with files, a program of those files alone.
  bool open_store(const std::string& dir);
  bool open_files(const std::vector<std::string>& files);

  /// Reads commands until :quit or the end of input. On a terminal, with line editing, history
  /// and completion; otherwise plain lines, each echoed after the prompt.
  int run(std::istream& in, bool interactive);

  /// Handles one line; false when the session should end.
  bool handle(const std::string& line);

  /// Names for completion: commands and relations.
  std::vector<std::string> completions() const;

 private:
  void query(const std::string& text);
  void why(const std::string& atom);
  void whynot(const std::string& atom);
  void update(const std::string& fact, bool assert_it);
  void load(const std::string& file);
  void relations();
  void rules(const std::string& name);
  void facts(const std::string& name);
  void plan(const std::string& query);
  void help();
  void flush_diagnostics();
  /// The last evaluation's change list; the entries of relation `first` come first.
  void show_changes(const std::string& first = "");

  std::ostream& out_;
  std::ostream& err_;
  std::unique_ptr<knowledge::Store> store_;
  std::unique_ptr<reasoner::Engine> own_;
  reasoner::Engine* engine_ = nullptr;
};

}  // namespace restock::queries
