#include "queries/repl.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <sstream>

#include <editline/readline.h>
#include <fmt/format.h>
#include <unistd.h>

#include "planner/kb_problem.h"
#include "planner/solve.h"
#include "planner/store_bound.h"
#include "queries/format.h"
#include "reasoner/parser.h"
#include "reasoner/relation.h"

namespace restock::queries {

namespace {

using reasoner::ast::Expr;
using reasoner::ast::Literal;

const char* kHelp =
    "Queries:\n"
    "  ?- store_in(P, T).              answers as a table (a ground atom answers yes or no)\n"
    "  ?- product(P, C, W), W < 0.6.   conjunctions with ',' , negation '!', comparisons\n"
    "Commands:\n"
    "  :why ATOM          the derivation of ATOM (each answer, if it has variables)\n"
    "  :whynot ATOM       for each rule of ATOM's relation, the first body literal that fails\n"
    "  :assert FACT.      add an input fact; shows the facts that changed (it, and what it derives)\n"
    "  :retract FACT.     retract an input fact; shows the facts that changed (it, and what it derived)\n"
    "  :load FILE         load more rules or facts\n"
    "  :relations         every relation: arity, types, tuple count\n"
    "  :rules NAME        the rules that derive NAME\n"
    "  :facts NAME        the tuples of NAME\n"
    "  :plan QUERY        plan for the (product, table) answers of QUERY, e.g. :plan goal_on(P, T)\n"
    "  :help              this text\n"
    "  :quit              leave (or end of input)\n";

const std::vector<std::string> kCommands = {":why",   ":whynot", ":assert", ":retract", ":load", ":relations",
                                            ":rules", ":facts",  ":plan",   ":help",    ":quit"};

std::string trim(const std::string& s) {
  std::size_t b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  std::size_t e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::string strip_dot(std::string s) {
  s = trim(s);
  if (!s.empty() && s.back() == '.') s.pop_back();
  return trim(s);
}

void substitute(Expr& e, const std::map<std::string, Expr>& values) {
  if (e.kind == Expr::Kind::Variable) {
    auto it = values.find(e.text);
    if (it != values.end()) e = it->second;
    return;
  }
  for (auto& a : e.args) substitute(a, values);
  if (e.kind == Expr::Kind::Aggregate) {
    auto copy = std::make_shared<reasoner::ast::Aggregate>();
    copy->op = e.aggregate->op;
    copy->location = e.aggregate->location;
    copy->body = e.aggregate->body;
    if (e.aggregate->target) copy->target = std::make_unique<Expr>(*e.aggregate->target);
    for (auto& l : copy->body) {
      for (auto& x : l.atom.args) substitute(x, values);
      substitute(l.lhs, values);
      substitute(l.rhs, values);
    }
    if (copy->target) substitute(*copy->target, values);
    e.aggregate = copy;
  }
}

Repl* g_repl = nullptr;  // for libedit's completion callback

char* complete_word(const char* text, int state) {
  static std::vector<std::string> matches;
  static std::size_t next = 0;
  if (state == 0) {
    matches.clear();
    next = 0;
    std::string prefix = text;
    for (const auto& w : g_repl->completions())
      if (w.compare(0, prefix.size(), prefix) == 0) matches.push_back(w);
  }
  if (next >= matches.size()) return nullptr;
  return strdup(matches[next++].c_str());
}

char** complete(const char* text, int, int) {
  rl_attempted_completion_over = 1;
  return rl_completion_matches(text, complete_word);
}

}  // namespace

Repl::Repl(std::ostream& out, std::ostream& err) : out_(out), err_(err) {}

bool Repl::open_store(const std::string& dir) {
  reasoner::Diagnostics diag;
  store_ = knowledge::Store::open(dir, diag);
  err_ << diag.format_all();
  if (!store_) return false;
  engine_ = &store_->engine();
  engine_->set_track_changes(true);
  return true;
}

bool Repl::open_files(const std::vector<std::string>& files) {
  own_ = std::make_unique<reasoner::Engine>();
  engine_ = own_.get();
  bool ok = true;
  for (const auto& f : files) ok = engine_->load_file(f) && ok;
  engine_->set_track_changes(true);
  ok = ok && engine_->evaluate();
  flush_diagnostics();
  return ok;
}

std::vector<std::string> Repl::completions() const {
  std::vector<std::string> out = kCommands;
  if (engine_)
    for (const auto& r : engine_->analysis().relations) out.push_back(r.name);
  return out;
}

void Repl::flush_diagnostics() {
  err_ << engine_->diagnostics().format_all();
  engine_->diagnostics().clear();
}

void Repl::show_changes(const std::string& first) {
  const auto& changes = engine_->last_changes();
  if (changes.empty()) {
    out_ << "no fact changed\n";
    return;
  }
  // The asserted or retracted fact's relation first, then the others in declaration order.
  auto print = [&](const reasoner::Changes::Entry& entry) {
    for (const auto& t : entry.added) out_ << "+ " << engine_->format_atom(entry.relation, t) << "\n";
    for (const auto& t : entry.removed) out_ << "- " << engine_->format_atom(entry.relation, t) << "\n";
  };
  for (const auto& entry : changes.relations)
    if (entry.relation == first) print(entry);
  for (const auto& entry : changes.relations)
    if (entry.relation != first) print(entry);
}

void Repl::query(const std::string& text) {
  auto result = engine_->query(strip_dot(text));
  flush_diagnostics();
  if (result) print_answers(out_, *result, *engine_, Format::Table);
}

void Repl::why(const std::string& atom) {
  auto text = engine_->explain(strip_dot(atom));
  flush_diagnostics();
  if (text) out_ << *text;
}

void Repl::whynot(const std::string& atom_text) {
  reasoner::Diagnostics& diag = engine_->diagnostics();
  auto atom = reasoner::parse_atom(strip_dot(atom_text), "<atom>", diag);
  if (!atom) {
    flush_diagnostics();
    return;
  }
  auto holds = engine_->holds(reasoner::ast::to_string(*atom));
  flush_diagnostics();
  if (!holds) return;
  if (*holds) {
    out_ << reasoner::ast::to_string(*atom) << " holds (:why shows its derivation)\n";
    return;
  }
  out_ << reasoner::ast::to_string(*atom) << " does not hold; it is not an input fact.\n";
  std::size_t rules = 0;
  for (const auto& clause : engine_->program().clauses) {
    if (clause.head.relation != atom->relation || clause.is_fact()) continue;
    ++rules;
    out_ << "rule " << clause.location.str() << ": " << reasoner::ast::to_string(clause) << "\n";
    // Unify the head with the atom: its variables take the atom's values.
    std::map<std::string, Expr> values;
    bool matches = true;
    for (std::size_t i = 0; i < clause.head.args.size() && i < atom->args.size(); ++i) {
      const Expr& h = clause.head.args[i];
      const Expr& a = atom->args[i];
      if (h.kind == Expr::Kind::Variable) {
        auto [it, fresh] = values.emplace(h.text, a);
        if (!fresh && reasoner::ast::to_string(it->second) != reasoner::ast::to_string(a)) matches = false;
      } else if (h.is_constant() && reasoner::ast::to_string(h) != reasoner::ast::to_string(a)) {
        matches = false;
      }
    }
    if (!matches) {
      out_ << "  its head does not match " << reasoner::ast::to_string(*atom) << "\n";
      continue;
    }
    std::vector<Literal> body = clause.body;
    for (auto& l : body) {
      for (auto& x : l.atom.args) substitute(x, values);
      substitute(l.lhs, values);
      substitute(l.rhs, values);
    }
    // The first literal whose prefix has no answer is where the rule fails.
    std::string prefix;
    bool failed = false;
    for (std::size_t k = 0; k < body.size(); ++k) {
      std::string lit = reasoner::ast::to_string(body[k]);
      std::string next = prefix.empty() ? lit : prefix + ", " + lit;
      auto r = engine_->query(next);
      engine_->diagnostics().clear();
      if (!r) {
        out_ << "  ? " << lit << "   (cannot be checked on its own)\n";
        prefix = next;
        continue;
      }
      if (r->rows.empty()) {
        out_ << "  ✗ " << lit << "   fails";
        // Show how the literals before it hold, so the failing one can be read with values.
        auto before = prefix.empty() ? std::nullopt : engine_->query(prefix);
        engine_->diagnostics().clear();
        if (before && !before->rows.empty() && !before->variables.empty()) {
          out_ << " with ";
          for (std::size_t i = 0; i < before->variables.size(); ++i)
            out_ << (i ? ", " : "") << before->variables[i] << " = "
                 << engine_->format_value(before->rows[0][i], before->types[i]);
          if (before->rows.size() > 1) out_ << " (and " << before->rows.size() - 1 << " more ways)";
        }
        out_ << "\n";
        failed = true;
        break;
      }
      out_ << "  ✓ " << lit << "\n";
      prefix = next;
    }
    if (!failed) out_ << "  (every literal holds on its own; the combination fails)\n";
  }
  if (rules == 0) out_ << "no rule derives '" << atom->relation << "'\n";
}

void Repl::update(const std::string& fact, bool assert_it) {
  std::string text = strip_dot(fact);
  if (assert_it && store_) {
    // A fact of the store's input is checked as its loader checks it (products.tsv's rows).
    auto fields = engine_->fact_fields(text);
    if (!fields) {
      flush_diagnostics();
      return;
    }
    if (std::string problem = knowledge::Store::fact_problem(fields->first, fields->second); !problem.empty()) {
      err_ << "error: " << text << ": " << problem << " (as a product list checks it); not asserted\n";
      return;
    }
  }
  bool ok = assert_it ? engine_->add_fact(text) : engine_->retract_fact(text);
  if (!ok) {
    flush_diagnostics();
    return;
  }
  engine_->evaluate();
  flush_diagnostics();
  out_ << (assert_it ? "asserted " : "retracted ") << text << "\n";
  show_changes(trim(text.substr(0, text.find('('))));
}

void Repl::load(const std::string& file) {
  std::size_t before = engine_->program().clauses.size();
  if (!engine_->load_file(trim(file))) {
    flush_diagnostics();
    return;
  }
  bool ok = engine_->evaluate();
  flush_diagnostics();
  if (!ok) return;
  out_ << "loaded " << trim(file) << ": " << engine_->program().clauses.size() - before << " clauses\n";
  show_changes();
}

void Repl::relations() {
  std::vector<std::vector<std::string>> rows = {{"relation", "arity", "types", "tuples"}};
  for (const auto& r : engine_->analysis().relations) {
    std::string types;
    for (std::size_t i = 0; i < r.type_names.size(); ++i)
      types += (i ? ", " : "") + r.attribute_names[i] + ": " + r.type_names[i];
    const auto* rel = engine_->relation(r.name);
    rows.push_back({r.name, std::to_string(r.types.size()), types, std::to_string(rel ? rel->size() : 0)});
  }
  print_aligned(out_, rows, "", false);
  out_ << "(" << rows.size() - 1 << " relations)\n";
}

void Repl::rules(const std::string& name) {
  std::string n = trim(name);
  if (!engine_->analysis().find(n)) {
    err_ << "unknown relation '" << n << "'\n";
    return;
  }
  std::size_t count = 0;
  for (const auto& c : engine_->program().clauses) {
    if (c.head.relation != n || c.is_fact()) continue;
    out_ << c.location.str() << ": " << reasoner::ast::to_string(c) << "\n";
    ++count;
  }
  if (count == 0) out_ << "no rules derive '" << n << "' (:facts shows its facts)\n";
}

void Repl::facts(const std::string& name) {
  std::string n = trim(name);
  if (!engine_->analysis().find(n)) {
    err_ << "unknown relation '" << n << "'\n";
    return;
  }
  auto tuples = engine_->tuples(n);
  for (const auto& t : tuples) out_ << engine_->format_atom(n, t) << ".\n";
  out_ << "(" << tuples.size() << (tuples.size() == 1 ? " fact" : " facts") << ")\n";
}

void Repl::plan(const std::string& query) {
  if (!store_) {
    err_ << ":plan needs a store's knowledge base (start the REPL without files, or with --store)\n";
    return;
  }
  reasoner::Diagnostics diag;
  auto generated = planner::problem_from_query(*store_, strip_dot(query), planner::DomainStyle::Clean, diag);
  if (!generated) {
    err_ << diag.format_all();
    return;
  }
  for (const auto& [p, why] : generated->skipped) out_ << "not planned: " << p << ": " << why << "\n";
  planner::pddl::Domain domain;
  planner::pddl::Problem problem;
  if (!planner::read_task(planner::domain_file(planner::DomainStyle::Clean), "<generated problem>", &generated->pddl,
                          domain, problem, diag)) {
    err_ << diag.format_all();
    return;
  }
  planner::SearchOptions options;
  options.time_limit_s = 5;
  options.known_bound = planner::store_makespan_bound(problem);
  auto solution = planner::solve(domain, problem, options, diag);
  err_ << diag.format_all();
  if (!solution) return;
  if (!solution->valid()) {
    out_ << "no plan (" << (solution->outcome == planner::SearchOutcome::TimedOut ? "time-out" : "unsolvable") << ")\n";
    return;
  }
  out_ << planner::format_plan(generated->with_kb_names(solution->plan));
  out_ << fmt::format("({} actions, makespan {:.3f}", solution->plan.steps.size(), solution->makespan);
  if (solution->makespan_bound > 0)
    out_ << fmt::format(", bound {:.3f}, gap {:.1f}%", solution->makespan_bound, solution->gap_percent());
  out_ << ", valid)\n";
}

void Repl::help() { out_ << kHelp; }

bool Repl::handle(const std::string& raw) {
  std::string line = trim(raw);
  if (line.empty() || line[0] == '%' || line.rfind("//", 0) == 0) return true;
  if (line.rfind("?-", 0) == 0) line = trim(line.substr(2));
  if (line[0] != ':') {
    query(line);
    return true;
  }
  std::size_t space = line.find_first_of(" \t");
  std::string cmd = line.substr(0, space);
  std::string arg = space == std::string::npos ? "" : trim(line.substr(space));
  auto need_arg = [&](const char* what) {
    if (!arg.empty()) return true;
    err_ << cmd << " needs " << what << " (:help lists the commands)\n";
    return false;
  };
  if (cmd == ":quit" || cmd == ":q" || cmd == ":exit") return false;
  if (cmd == ":help" || cmd == ":h")
    help();
  else if (cmd == ":why") {
    if (need_arg("an atom")) why(arg);
  } else if (cmd == ":whynot") {
    if (need_arg("an atom")) whynot(arg);
  } else if (cmd == ":assert") {
    if (need_arg("a fact")) update(arg, true);
  } else if (cmd == ":retract") {
    if (need_arg("a fact")) update(arg, false);
  } else if (cmd == ":load") {
    if (need_arg("a file")) load(arg);
  } else if (cmd == ":relations")
    relations();
  else if (cmd == ":rules") {
    if (need_arg("a relation name")) rules(arg);
  } else if (cmd == ":facts") {
    if (need_arg("a relation name")) facts(arg);
  } else if (cmd == ":plan") {
    if (need_arg("a query")) plan(arg);
  } else
    err_ << "unknown command '" << cmd << "' (:help lists the commands)\n";
  return true;
}

int Repl::run(std::istream& in, bool interactive) {
  if (!interactive) {
    std::string line;
    while (std::getline(in, line)) {
      if (trim(line).empty()) continue;
      out_ << "?- " << trim(line) << "\n";
      if (!handle(line)) break;
    }
    return 0;
  }
  g_repl = this;
  rl_attempted_completion_function = complete;
  std::string history;
  if (const char* home = std::getenv("HOME")) history = std::string(home) + "/.restock_history";
  if (!history.empty()) read_history(history.c_str());
  out_ << "restock REPL: ?- queries over the knowledge base; :help for commands, :quit to leave\n";
  while (true) {
    out_.flush();
    char* raw = readline("?- ");
    if (!raw) {
      out_ << "\n";
      break;
    }
    std::string line = raw;
    std::free(raw);
    if (!trim(line).empty()) add_history(line.c_str());
    if (!handle(line)) break;
  }
  if (!history.empty()) write_history(history.c_str());
  return 0;
}

}  // namespace restock::queries
