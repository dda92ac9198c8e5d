#include "reasoner/engine.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include "reasoner/eqrel.h"
#include "reasoner/io_formats.h"
#include "reasoner/plan.h"
#include "reasoner/profile.h"
#include "reasoner/relation.h"

namespace restock::reasoner {

using namespace ast;

namespace {

struct Watermark {
  std::uint64_t generation = ~0ULL;
  TupleId seen = 0;
};

struct RelationState {
  std::unique_ptr<Relation> data;     // every tuple: input facts and derived ones
  std::unique_ptr<Relation> base;     // input facts, for relations that also have rules
  std::vector<std::uint32_t> height;  // per tuple of data, with provenance on (0 = input fact)
  std::string input_origin;           // where its input facts came from (for explanations)
  bool stale = false;                 // an input fact was retracted: its stratum recomputes
  Relation& facts() { return base ? *base : *data; }
};

struct RuleVariants {
  std::uint32_t clause;
  std::vector<Plan> variants;  // one per positive atom (that atom's delta first); or one, if none
  bool constant = false;       // no positive atoms: runs once per recomputation
};

struct StratumState {
  std::vector<RuleVariants> rules;
  std::map<std::uint32_t, Watermark> positive_reads;  // relation -> what this stratum has seen
  std::map<std::uint32_t, Watermark> other_reads;     // negated or aggregated relations
  std::map<std::uint32_t, std::uint64_t> own_generation;
  bool done_once = false;
};

void literal_relations(const std::vector<Literal>& body, const Analysis& a, std::set<std::uint32_t>& positive,
                       std::set<std::uint32_t>& other, bool inside_aggregate);

void expr_relations(const Expr& e, const Analysis& a, std::set<std::uint32_t>& positive,
                    std::set<std::uint32_t>& other) {
  if (e.kind == Expr::Kind::Aggregate) literal_relations(e.aggregate->body, a, positive, other, true);
  for (const auto& x : e.args) expr_relations(x, a, positive, other);
}

void literal_relations(const std::vector<Literal>& body, const Analysis& a, std::set<std::uint32_t>& positive,
                       std::set<std::uint32_t>& other, bool inside_aggregate) {
  for (const auto& l : body) {
    if (l.kind == Literal::Kind::Positive || l.kind == Literal::Kind::Negative) {
      std::uint32_t r = a.relation_index.at(l.atom.relation);
      if (l.kind == Literal::Kind::Positive && !inside_aggregate)
        positive.insert(r);
      else
        other.insert(r);
      for (const auto& e : l.atom.args) expr_relations(e, a, positive, other);
    } else if (l.kind == Literal::Kind::Constraint) {
      expr_relations(l.lhs, a, positive, other);
      expr_relations(l.rhs, a, positive, other);
    }
  }
}

std::vector<std::vector<Value>> sorted_tuples(const Relation& r, const std::vector<BaseType>& types,
                                              const SymbolTable& symbols) {
  std::vector<std::vector<Value>> rows;
  if (const EquivalenceRelation* eq = equivalence_of(r)) {
    rows = eq->pairs();  // the closure, not the stored tuples
  } else {
    rows.reserve(r.size());
    for (TupleId id = 0; id < r.size(); ++id) {
      const Value* t = r.tuple(id);
      rows.emplace_back(t, t + r.arity());
    }
  }
  std::sort(rows.begin(), rows.end(), TupleLess{types, symbols});
  return rows;
}

class InsertSink : public Sink {
 public:
  InsertSink(RelationState& head, const Plan& plan, std::vector<RelationState>& all, bool provenance)
      : head_(head), plan_(plan), all_(all), provenance_(provenance), buffer_(plan.head.size()) {}
  bool emit(Executor& ex) override {
    for (std::size_t i = 0; i < plan_.head.size(); ++i)
      if (!ex.eval(plan_.head[i], buffer_[i])) return true;
    if (head_.data->insert(buffer_.data())) {
      ++inserted;
      if (provenance_) {
        std::uint32_t h = 0;
        const auto& m = ex.matched();
        for (std::size_t k = 0; k < m.size(); ++k) {
          const auto& heights = all_[plan_.atom_relations[k]].height;
          std::uint32_t hk = m[k] < heights.size() ? heights[m[k]] : 0;
          h = std::max(h, hk);
        }
        head_.height.push_back(h + 1);
      }
    }
    return true;
  }
  std::size_t inserted = 0;

 private:
  RelationState& head_;
  const Plan& plan_;
  std::vector<RelationState>& all_;
  bool provenance_;
  std::vector<Value> buffer_;
};

class CollectSink : public Sink {
 public:
  explicit CollectSink(std::vector<std::uint32_t> slots) : slots_(std::move(slots)) {}
  bool emit(Executor& ex) override {
    std::vector<Value> row;
    row.reserve(slots_.size());
    for (auto s : slots_) row.push_back(ex.slots()[s]);
    rows.insert(std::move(row));
    return true;
  }
  std::set<std::vector<Value>> rows;

 private:
  std::vector<std::uint32_t> slots_;
};

}  // namespace

struct Engine::Impl {
  Program program;
  Analysis analysis;
  Diagnostics diag;
  ParseOptions parse_options;
  SymbolTable symbols;
  std::string fact_dir = ".";
  std::string output_dir = ".";
  bool provenance = false;
  bool track_changes = false;
  bool prepared = false;
  std::vector<RelationState> rels;
  std::vector<StratumState> strata;
  std::unique_ptr<PlanCompiler> compiler;
  std::unique_ptr<Executor> executor;
  std::map<std::pair<std::uint32_t, std::vector<Value>>, std::string> fact_origin;
  std::vector<std::pair<std::string, std::vector<std::vector<Value>>>> carried_facts;  // across re-prepare
  Changes changes;
  EvaluationStats stats;
  std::size_t loads = 0, loads_at_prepare = 0;  // re-prepare after more program text
  std::size_t clauses_prepared = 0, directives_prepared = 0;
  std::unique_ptr<Profile> profile;  // set_profile(true)

  std::vector<Relation*> relation_pointers() {
    std::vector<Relation*> out;
    for (auto& r : rels) out.push_back(r.data.get());
    return out;
  }

  const RelationSchema& schema(std::uint32_t r) const { return analysis.relations[r]; }

  void insert_fact(std::uint32_t r, const Value* t) {
    RelationState& s = rels[r];
    if (s.base) s.base->insert(t);
    if (s.data->insert(t) && provenance) s.height.push_back(0);
  }

  bool prepare();
  bool read_inputs();
  bool read_fact_file(std::uint32_t r, const IoDirective& d);
  bool read_sqlite_input(std::uint32_t r, const IoDirective& d);
  void compile();
  void evaluate_stratum(std::size_t index);
  bool evaluate();
  std::optional<std::vector<Value>> ground_atom(const std::string& text, std::uint32_t& rel, bool allow_vars,
                                                Atom* parsed);
  bool fields_to_tuple(const std::string& relation, const std::vector<std::string>& fields, std::uint32_t& rel,
                       std::vector<Value>& tuple);
  bool add(std::uint32_t rel, const std::vector<Value>& t);
  bool retract(std::uint32_t rel, const std::vector<Value>& t, const std::string& what);
  std::string explain_tuple(std::uint32_t rel, const std::vector<Value>& t);
  void explain_node(std::uint32_t rel, TupleId id, const std::string& indent, bool last, bool root,
                    std::ostringstream& out, int depth);
};

bool Engine::Impl::prepare() {
  // Input facts given before (asserted or read) survive a re-preparation after more files load.
  carried_facts.clear();
  if (prepared) {
    for (std::uint32_t r = 0; r < rels.size(); ++r)
      carried_facts.emplace_back(schema(r).name, sorted_tuples(rels[r].facts(), schema(r).types, symbols));
  }
  prepared = false;
  rels.clear();
  strata.clear();
  fact_origin.clear();
  if (!analyse(program, analysis, diag)) return false;

  for (const auto& s : analysis.relations) {
    RelationState st;
    st.data = std::make_unique<Relation>(s.name, static_cast<std::uint32_t>(s.types.size()));
    if (s.has_rules) st.base = std::make_unique<Relation>(s.name, static_cast<std::uint32_t>(s.types.size()));
    rels.push_back(std::move(st));
  }
  attach_insert_filters(analysis, relation_pointers());  // eqrel, choice-domain
  compiler = std::make_unique<PlanCompiler>(analysis, relation_pointers(), symbols);
  executor = std::make_unique<Executor>(relation_pointers(), symbols);

  // Facts of the program.
  // Facts of the program. After a re-preparation the earlier ones are among the carried facts
  // (without those retracted since); only newly loaded facts are added.
  std::size_t first_new_clause = carried_facts.empty() ? 0 : clauses_prepared;
  for (std::size_t ci = 0; ci < program.clauses.size(); ++ci) {
    const Clause& c = program.clauses[ci];
    if (!c.is_fact()) continue;
    std::uint32_t r = analysis.relation_index.at(c.head.relation);
    if (ci < first_new_clause) {
      Plan p = compiler->compile_rule(c, -1);
      std::vector<Value> t(p.head.size());
      bool ok = true;
      for (std::size_t i = 0; i < p.head.size(); ++i) ok = executor->eval(p.head[i], t[i]) && ok;
      if (ok) fact_origin.emplace(std::make_pair(r, t), "fact at " + c.location.str());
      continue;
    }
    Plan p = compiler->compile_rule(c, -1);
    std::vector<Value> t(p.head.size());
    bool ok = true;
    for (std::size_t i = 0; i < p.head.size(); ++i) ok = executor->eval(p.head[i], t[i]) && ok;
    if (!ok) {
      diag.error(c.location, "the fact's value is undefined (division by zero or a failed conversion)");
      continue;
    }
    insert_fact(r, t.data());
    fact_origin.emplace(std::make_pair(r, t), "fact at " + c.location.str());
  }
  for (auto& [name, tuples] : carried_facts) {
    auto it = analysis.relation_index.find(name);
    if (it == analysis.relation_index.end()) continue;
    if (rels[it->second].data->arity() != (tuples.empty() ? 0 : tuples[0].size()) && !tuples.empty()) continue;
    for (const auto& t : tuples) insert_fact(it->second, t.data());
  }
  bool inputs_ok = read_inputs();
  compile();
  prepared = true;
  loads_at_prepare = loads;
  clauses_prepared = program.clauses.size();
  directives_prepared = program.directives.size();
  return inputs_ok && !diag.has_errors();
}

bool Engine::Impl::read_inputs() {
  bool ok = true;
  // After a re-preparation, only directives loaded since are read (the others' facts are carried).
  std::size_t first = carried_facts.empty() ? 0 : directives_prepared;
  for (std::size_t di = first; di < program.directives.size(); ++di) {
    const IoDirective& d = program.directives[di];
    if (d.kind != IoKind::Input) continue;
    ok = read_fact_file(analysis.relation_index.at(d.relation), d) && ok;
  }
  return ok;
}

bool Engine::Impl::read_fact_file(std::uint32_t r, const IoDirective& d) {
  namespace fs = std::filesystem;
  const RelationSchema& s = schema(r);
  std::string delimiter = "\t";
  if (const std::string* p = d.param("delimiter")) delimiter = *p;
  std::string path;
  std::unique_ptr<std::istream> file;
  std::istream* in = nullptr;
  const std::string* io = d.param("IO");
  if (io && *io == "sqlite") return read_sqlite_input(r, d);
  if (io && *io == "stdin") {
    path = "<stdin>";
    in = &std::cin;
  } else {
    std::string name = s.name + ".facts";
    if (const std::string* p = d.param("filename")) name = *p;
    fs::path full = fs::path(name).is_absolute() ? fs::path(name) : fs::path(fact_dir) / name;
    path = full.lexically_normal().string();
    std::error_code ec;
    if (fs::is_directory(full, ec)) {
      // An ifstream opens a folder and reads nothing: the relation would be silently empty.
      diag.error(d.location, "fact file '" + path + "' for relation '" + s.name + "' is a folder, not a file");
      return false;
    }
    if (const std::string* z = d.param("compress"); z && *z == "true") {
      std::string text, error;
      if (!gunzip_file(path, text, error)) {
        diag.error(d.location, error + " for relation '" + s.name + "'");
        return false;
      }
      file = std::make_unique<std::istringstream>(std::move(text));
    } else {
      file = std::make_unique<std::ifstream>(path);
    }
    if (!*file) {
      diag.error(d.location, "cannot open fact file '" + path + "' for relation '" + s.name + "'");
      return false;
    }
    in = file.get();
  }
  rels[r].input_origin = path;
  auto file_name = std::make_shared<const std::string>(path);
  std::string line;
  std::uint32_t line_no = 0;
  std::size_t errors = 0;
  std::vector<Value> t(s.types.size());
  bool skip_header = d.param("headers") && *d.param("headers") == "true";
  while (std::getline(*in, line)) {
    ++line_no;
    if (skip_header) {
      skip_header = false;
      continue;
    }
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() && !s.types.empty()) continue;
    std::size_t start = 0, field = 0;
    bool bad = false;
    auto fail = [&](std::uint32_t column, const std::string& message) {
      if (errors++ < 10) diag.error(SourceLocation{file_name, line_no, column}, message);
      bad = true;
    };
    while (!bad) {
      std::size_t end = s.types.empty() ? line.size() : line.find(delimiter, start);
      std::string_view text(line.data() + start, (end == std::string::npos ? line.size() : end) - start);
      if (field < s.types.size()) {
        std::string why;
        if (!parse_value(text, s.types[field], symbols, t[field], &why))
          fail(static_cast<std::uint32_t>(start + 1), "malformed row for '" + s.name + "': field " +
                                                          std::to_string(field + 1) + " ('" + std::string(text) +
                                                          "') " + why);
      }
      ++field;
      if (end == std::string::npos || s.types.empty()) break;
      start = end + delimiter.size();
    }
    if (bad) continue;
    if (field != s.types.size() && !(s.types.empty() && line.empty())) {
      fail(1, "malformed row for '" + s.name + "': expected " + std::to_string(s.types.size()) + " field" +
                  (s.types.size() == 1 ? "" : "s") + ", found " + std::to_string(field));
      continue;
    }
    insert_fact(r, t.data());
  }
  if (errors > 10) diag.error(SourceLocation{file_name, 0, 0}, std::to_string(errors - 10) + " more malformed rows");
  return errors == 0;
}

// IO=sqlite: the rows of table `name` (default: the relation's name) of database `dbname`
// (relative to the fact folder), each field read as a fact file's.
bool Engine::Impl::read_sqlite_input(std::uint32_t r, const IoDirective& d) {
  namespace fs = std::filesystem;
  const RelationSchema& s = schema(r);
  fs::path db(*d.param("dbname"));
  std::string path = (db.is_absolute() ? db : fs::path(fact_dir) / db).lexically_normal().string();
  std::string table = d.param("name") ? *d.param("name") : s.name;
  std::vector<std::vector<std::string>> rows;
  std::string error;
  if (!sqlite_read_table(path, table, s.types.size(), rows, error)) {
    diag.error(d.location, error);
    return false;
  }
  rels[r].input_origin = path + ":" + table;
  auto origin = std::make_shared<const std::string>(path + ":" + table);
  std::vector<Value> t(s.types.size());
  std::size_t errors = 0;
  for (std::size_t row = 0; row < rows.size(); ++row) {
    bool bad = false;
    for (std::size_t i = 0; i < s.types.size() && !bad; ++i) {
      std::string why;
      if (!parse_value(rows[row][i], s.types[i], symbols, t[i], &why)) {
        if (errors++ < 10)
          diag.error(SourceLocation{origin, static_cast<std::uint32_t>(row + 1), static_cast<std::uint32_t>(i + 1)},
                     "malformed row for '" + s.name + "': column " + std::to_string(i + 1) + " ('" + rows[row][i] +
                         "') " + why);
        bad = true;
      }
    }
    if (!bad) insert_fact(r, t.data());
  }
  return errors == 0;
}

void Engine::Impl::compile() {
  strata.assign(analysis.strata.size(), StratumState{});
  for (std::size_t si = 0; si < analysis.strata.size(); ++si) {
    const Stratum& s = analysis.strata[si];
    StratumState& st = strata[si];
    std::set<std::uint32_t> positive, other;
    for (std::uint32_t c : s.clauses) {
      const Clause& clause = program.clauses[c];
      RuleVariants rv;
      rv.clause = c;
      std::size_t atoms = 0;
      for (const auto& l : clause.body)
        if (l.kind == Literal::Kind::Positive) ++atoms;
      if (atoms == 0) {
        rv.constant = true;
        rv.variants.push_back(compiler->compile_rule(clause, -1));
      } else {
        for (std::size_t k = 0; k < atoms; ++k)
          rv.variants.push_back(compiler->compile_rule(clause, static_cast<int>(k)));
      }
      st.rules.push_back(std::move(rv));
      literal_relations(clause.body, analysis, positive, other, false);
      for (const auto& e : clause.head.args) expr_relations(e, analysis, positive, other);
    }
    for (auto r : positive) st.positive_reads[r] = {};
    for (auto r : other) st.other_reads[r] = {};
  }
}

void Engine::Impl::evaluate_stratum(std::size_t index) {
  const Stratum& s = analysis.strata[index];
  StratumState& st = strata[index];
  bool recompute = !st.done_once;
  bool any_news = false;
  for (auto& [r, w] : st.other_reads) {
    const Relation& rel = *rels[r].data;
    if (rel.generation() != w.generation || rel.size() != w.seen) recompute = true;
  }
  for (auto& [r, w] : st.positive_reads) {
    const Relation& rel = *rels[r].data;
    bool own = std::find(s.relations.begin(), s.relations.end(), r) != s.relations.end();
    if (!own && rel.generation() != w.generation) recompute = true;
    if (rel.size() != w.seen) any_news = true;
  }
  for (std::uint32_t r : s.relations) {
    if (st.own_generation.count(r) && st.own_generation[r] != rels[r].data->generation()) recompute = true;
    if (rels[r].stale) recompute = true;
  }
  if (!recompute && !any_news) return;
  ++stats.strata_evaluated;
  double profile_start = profile ? Profile::now() : 0;
  if (profile && profile->strata.size() < analysis.strata.size()) profile->strata.resize(analysis.strata.size());

  if (recompute) {
    ++stats.strata_recomputed;
    for (std::uint32_t r : s.relations) {
      RelationState& rs = rels[r];
      rs.stale = false;
      rs.data->clear();
      rs.height.clear();
      Relation& b = *rs.base;
      for (TupleId id = 0; id < b.size(); ++id)
        if (rs.data->insert(b.tuple(id)) && provenance) rs.height.push_back(0);
    }
    for (auto& [r, w] : st.positive_reads) w = {rels[r].data->generation(), 0};
    std::vector<Range> none;
    for (auto& rv : st.rules) {
      if (!rv.constant) continue;
      const Plan& p = rv.variants.front();
      InsertSink sink(rels[p.head_relation], p, rels, provenance);
      double t0 = profile ? Profile::now() : 0;
      executor->run(p, none, sink);
      if (profile) profile->add_rule(rv.clause, Profile::now() - t0, sink.inserted);
    }
  }

  std::vector<Range> ranges;
  while (true) {
    std::map<std::uint32_t, Range> window;
    bool news = false;
    for (auto& [r, w] : st.positive_reads) {
      Range range{w.seen, rels[r].data->size()};
      if (range.lo < range.hi) news = true;
      window[r] = range;
    }
    if (!news) break;
    ++stats.iterations;
    if (profile) ++profile->strata[index].iterations;
    for (auto& rv : st.rules) {
      if (rv.constant) continue;
      for (const Plan& p : rv.variants) {
        const Range& delta = window[p.atom_relations[p.delta_atom]];
        if (delta.lo >= delta.hi) continue;
        ranges.assign(p.atom_relations.size(), Range{});
        bool empty = false;
        for (std::size_t k = 0; k < p.atom_relations.size(); ++k) {
          const Range& w = window[p.atom_relations[k]];
          int d = p.delta_atom;
          if (static_cast<int>(k) < d)
            ranges[k] = {0, w.lo};
          else if (static_cast<int>(k) == d)
            ranges[k] = w;
          else
            ranges[k] = {0, w.hi};
          if (ranges[k].lo >= ranges[k].hi) empty = true;
        }
        if (empty) continue;
        InsertSink sink(rels[p.head_relation], p, rels, provenance);
        double t0 = profile ? Profile::now() : 0;
        executor->run(p, ranges, sink);
        if (profile) profile->add_rule(rv.clause, Profile::now() - t0, sink.inserted);
      }
    }
    for (auto& [r, w] : st.positive_reads) w.seen = window[r].hi;
  }
  for (auto& [r, w] : st.positive_reads) w.generation = rels[r].data->generation();
  for (auto& [r, w] : st.other_reads) w = {rels[r].data->generation(), rels[r].data->size()};
  for (std::uint32_t r : s.relations) st.own_generation[r] = rels[r].data->generation();
  st.done_once = true;
  if (profile) {
    profile->strata[index].seconds += Profile::now() - profile_start;
    ++profile->strata[index].evaluations;
  }
}

bool Engine::Impl::evaluate() {
  if (!prepared || loads != loads_at_prepare) {
    if (!prepare()) return false;
  }
  auto t0 = std::chrono::steady_clock::now();
  stats.strata_evaluated = stats.strata_recomputed = stats.iterations = 0;
  std::vector<std::vector<std::vector<Value>>> before;
  if (track_changes)
    for (std::uint32_t r = 0; r < rels.size(); ++r)
      before.push_back(sorted_tuples(*rels[r].data, schema(r).types, symbols));
  for (std::size_t i = 0; i < strata.size(); ++i) evaluate_stratum(i);
  changes = {};
  if (track_changes) {
    for (std::uint32_t r = 0; r < rels.size(); ++r) {
      if (!schema(r).has_rules) continue;
      auto after = sorted_tuples(*rels[r].data, schema(r).types, symbols);
      Changes::Entry e;
      e.relation = schema(r).name;
      TupleLess less{schema(r).types, symbols};
      std::set_difference(after.begin(), after.end(), before[r].begin(), before[r].end(), std::back_inserter(e.added),
                          less);
      std::set_difference(before[r].begin(), before[r].end(), after.begin(), after.end(), std::back_inserter(e.removed),
                          less);
      if (!e.added.empty() || !e.removed.empty()) changes.relations.push_back(std::move(e));
    }
  }
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return true;
}

std::optional<std::vector<Value>> Engine::Impl::ground_atom(const std::string& text, std::uint32_t& rel,
                                                            bool allow_vars, Atom* parsed) {
  auto atom = parse_atom(text, "<atom>", diag);
  if (!atom) return std::nullopt;
  std::vector<Literal> body(1);
  body[0].kind = Literal::Kind::Positive;
  body[0].atom = *atom;
  body[0].location = atom->location;
  // Variables may stand in the atom only when asked for; the typer needs them bound.
  std::vector<std::pair<std::string, BaseType>> bound;
  const RelationSchema* s = analysis.find(atom->relation);
  if (s && s->types.size() == atom->args.size())
    for (std::size_t i = 0; i < atom->args.size(); ++i)
      if (atom->args[i].kind == Expr::Kind::Variable) bound.emplace_back(atom->args[i].text, s->types[i]);
  if (!analyse_body(body, analysis, diag, bound)) return std::nullopt;
  rel = analysis.relation_index.at(atom->relation);
  Clause fact;
  fact.head = body[0].atom;
  Plan p = compiler->compile_rule(fact, -1);
  std::vector<Value> t(p.head.size(), 0);
  for (std::size_t i = 0; i < t.size(); ++i) {
    const Expr& e = body[0].atom.args[i];
    std::vector<std::string> vars;
    collect_variables(e, vars);
    if (e.kind == Expr::Kind::Variable || e.kind == Expr::Kind::Wildcard || !vars.empty()) {
      if (allow_vars && e.kind != Expr::Kind::Call) continue;
      diag.error(e.location, "expected a ground atom: '" + to_string(e) + "' is not a value");
      return std::nullopt;
    }
    if (!executor->eval(p.head[i], t[i])) {
      diag.error(e.location, "the value of '" + to_string(e) + "' is undefined");
      return std::nullopt;
    }
  }
  if (parsed) *parsed = body[0].atom;
  return t;
}

bool Engine::Impl::fields_to_tuple(const std::string& relation, const std::vector<std::string>& fields,
                                   std::uint32_t& rel, std::vector<Value>& tuple) {
  auto it = analysis.relation_index.find(relation);
  if (it == analysis.relation_index.end()) {
    diag.error({}, "undeclared relation '" + relation + "'");
    return false;
  }
  rel = it->second;
  const RelationSchema& s = schema(rel);
  if (fields.size() != s.types.size()) {
    diag.error({}, "relation '" + relation + "' has arity " + std::to_string(s.types.size()) + " but " +
                       std::to_string(fields.size()) + " fields were given");
    return false;
  }
  tuple.resize(fields.size());
  for (std::size_t i = 0; i < fields.size(); ++i) {
    std::string why;
    if (!parse_value(fields[i], s.types[i], symbols, tuple[i], &why)) {
      diag.error({}, "field " + std::to_string(i + 1) + " ('" + fields[i] + "') of '" + relation + "' " + why);
      return false;
    }
  }
  return true;
}

bool Engine::Impl::add(std::uint32_t rel, const std::vector<Value>& t) {
  insert_fact(rel, t.data());
  return true;
}

bool Engine::Impl::retract(std::uint32_t rel, const std::vector<Value>& t, const std::string& what) {
  RelationState& s = rels[rel];
  if (!s.facts().contains(t.data())) {
    if (s.data->contains(t.data()))
      diag.error({}, "'" + what + "' is derived by rules, not an input fact: retract the facts it comes from");
    else
      diag.error({}, "'" + what + "' is not a fact");
    return false;
  }
  auto differs = [&](const Value* x) { return !std::equal(t.begin(), t.end(), x); };
  if (s.base) {
    s.base->filter(differs);
    s.stale = true;  // derived tuples stay visible until evaluate() recomputes the stratum
  } else {
    if (provenance) s.height.assign(s.data->size() - 1, 0);
    s.data->filter(differs);
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// Explanations

namespace {

struct Witness {
  bool found = false;
  std::uint32_t max_height = ~0u;
  std::vector<Value> slots;
  std::vector<TupleId> matched;
};

class ExplainSink : public Sink {
 public:
  ExplainSink(const Plan& plan, const std::vector<Value>& target, std::uint32_t height,
              const std::vector<RelationState>& rels, bool provenance)
      : plan_(plan), target_(target), height_(height), rels_(rels), provenance_(provenance) {}
  bool emit(Executor& ex) override {
    for (std::size_t i = 0; i < plan_.head.size(); ++i) {
      Value v;
      if (!ex.eval(plan_.head[i], v) || v != target_[i]) return true;
    }
    std::uint32_t h = 0;
    const auto& m = ex.matched();
    for (std::size_t k = 0; k < m.size(); ++k) {
      const auto& heights = rels_[plan_.atom_relations[k]].height;
      h = std::max(h, m[k] < heights.size() ? heights[m[k]] : 0u);
    }
    if (provenance_ && h >= height_) return true;
    if (!best.found || h < best.max_height) {
      best.found = true;
      best.max_height = h;
      best.slots = ex.slots();
      best.matched = m;
    }
    if (++seen > 10000 || h == 0) return false;
    return true;
  }
  Witness best;

 private:
  const Plan& plan_;
  const std::vector<Value>& target_;
  std::uint32_t height_;
  const std::vector<RelationState>& rels_;
  bool provenance_;
  std::size_t seen = 0;
};

std::string render_expr(const Expr& e, const std::map<std::string, std::string>& values) {
  if (e.kind == Expr::Kind::Variable) {
    auto it = values.find(e.text);
    return it == values.end() ? e.text : it->second;
  }
  if (e.kind == Expr::Kind::Call) {
    Expr copy = e;
    std::string out = to_string(copy);
    // Re-render arguments with their values.
    std::vector<std::string> args;
    for (const auto& a : e.args) args.push_back(render_expr(a, values));
    if (e.functor == Functor::Neg) return "-" + args[0];
    if (e.args.size() == 2 && std::string(functor_name(e.functor)).find_first_of("+-*/%^") == 0)
      return "(" + args[0] + " " + functor_name(e.functor) + " " + args[1] + ")";
    out = std::string(functor_name(e.functor)) + "(";
    for (std::size_t i = 0; i < args.size(); ++i) out += (i ? ", " : "") + args[i];
    return out + ")";
  }
  return to_string(e);
}

}  // namespace

void Engine::Impl::explain_node(std::uint32_t rel, TupleId id, const std::string& indent, bool last, bool root,
                                std::ostringstream& out, int depth) {
  const Relation& data = *rels[rel].data;
  std::vector<Value> t(data.tuple(id), data.tuple(id) + data.arity());
  std::string text = schema(rel).name + "(";
  for (std::size_t i = 0; i < t.size(); ++i)
    text += (i ? ", " : "") + format_literal(t[i], schema(rel).types[i], symbols);
  text += ")";
  std::string branch = root ? "" : (last ? "└─ " : "├─ ");
  std::string child_indent = root ? "" : indent + (last ? "   " : "│  ");
  if (rels[rel].facts().contains(t.data())) {
    auto it = fact_origin.find({rel, t});
    std::string origin = it != fact_origin.end()           ? it->second
                         : !rels[rel].input_origin.empty() ? "input fact from " + rels[rel].input_origin
                                                           : "input fact";
    out << indent << branch << text << "   [" << origin << "]\n";
    return;
  }
  std::uint32_t height = id < rels[rel].height.size() ? rels[rel].height[id] : ~0u;
  int si = analysis.stratum_of[rel];
  if (si < 0 || depth > 200) {
    out << indent << branch << text << "\n";
    return;
  }
  // Try each rule of the relation; keep the witness with the lowest body height.
  Witness best;
  const Clause* best_clause = nullptr;
  Plan best_plan;
  for (std::uint32_t c : analysis.strata[si].clauses) {
    const Clause& clause = program.clauses[c];
    if (clause.head.relation != schema(rel).name) continue;
    std::vector<std::string> prebound;
    std::map<std::string, Value> given;
    bool consistent = true;
    for (std::size_t i = 0; i < clause.head.args.size(); ++i) {
      const Expr& e = clause.head.args[i];
      if (e.kind != Expr::Kind::Variable) continue;
      auto [it, fresh] = given.emplace(e.text, t[i]);
      if (!fresh && it->second != t[i]) consistent = false;
      if (fresh) prebound.push_back(e.text);
    }
    if (!consistent) continue;
    Plan p = compiler->compile_body(clause.body, prebound, &clause.head);
    std::vector<Value>& slots = executor->slots();
    if (slots.size() < p.slot_count) slots.resize(p.slot_count);
    for (const auto& v : prebound) slots[p.variables.at(v)] = given[v];
    std::vector<Range> ranges;
    for (auto r : p.atom_relations) ranges.push_back({0, rels[r].data->size()});
    ExplainSink sink(p, t, height, rels, provenance);
    executor->run(p, ranges, sink);
    if (sink.best.found && (!best.found || sink.best.max_height < best.max_height)) {
      best = sink.best;
      best_clause = &clause;
      best_plan = std::move(p);
    }
  }
  if (!best.found) {
    out << indent << branch << text << "   [no derivation found]\n";
    return;
  }
  out << indent << branch << text << "   [rule " << best_clause->location.str() << "]\n";
  // Children: positive atoms (recursively), then the other literals with their values.
  std::map<std::string, std::string> values;
  std::map<std::string, BaseType> types;
  for (const auto& [name, slot] : best_plan.variables) {
    // The type of a variable: from a positive atom column that binds it.
    for (const auto& l : best_clause->body) {
      if (l.kind != Literal::Kind::Positive) continue;
      for (const auto& e : l.atom.args)
        if (e.kind == Expr::Kind::Variable && e.text == name) types.emplace(name, e.type);
    }
    for (const auto& l : best_clause->body)
      if (l.kind == Literal::Kind::Constraint) {
        if (l.lhs.kind == Expr::Kind::Variable && l.lhs.text == name) types.emplace(name, l.lhs.type);
        if (l.rhs.kind == Expr::Kind::Variable && l.rhs.text == name) types.emplace(name, l.rhs.type);
      }
    auto ty = types.find(name);
    if (ty != types.end() && slot < best.slots.size())
      values[name] = format_literal(best.slots[slot], ty->second, symbols);
  }
  std::vector<std::string> lines;
  std::vector<std::pair<std::uint32_t, TupleId>> children;
  std::size_t k = 0;
  for (const auto& l : best_clause->body) {
    if (l.kind == Literal::Kind::Positive) {
      children.emplace_back(best_plan.atom_relations[k], best.matched[k]);
      lines.push_back("");  // placeholder: rendered recursively
      ++k;
    } else if (l.kind == Literal::Kind::Negative) {
      std::string a = l.atom.relation + "(";
      for (std::size_t i = 0; i < l.atom.args.size(); ++i) a += (i ? ", " : "") + render_expr(l.atom.args[i], values);
      lines.push_back("!" + a + ")   [no such fact]");
    } else if (l.kind == Literal::Kind::Constraint) {
      if (is_string_test(l.op))
        lines.push_back(std::string(compare_op_name(l.op)) + "(" + render_expr(l.lhs, values) + ", " +
                        render_expr(l.rhs, values) + ")   [holds]");
      else
        lines.push_back(render_expr(l.lhs, values) + " " + compare_op_name(l.op) + " " + render_expr(l.rhs, values) +
                        "   [holds]");
    }
  }
  std::size_t child = 0;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    bool is_last = i + 1 == lines.size();
    if (lines[i].empty()) {
      auto [r, id2] = children[child++];
      explain_node(r, id2, child_indent, is_last, false, out, depth + 1);
    } else {
      out << child_indent << (is_last ? "└─ " : "├─ ") << lines[i] << "\n";
    }
  }
}

std::string Engine::Impl::explain_tuple(std::uint32_t rel, const std::vector<Value>& t) {
  std::ostringstream out;
  TupleId id = rels[rel].data->find(t.data());
  explain_node(rel, id, "", true, true, out, 0);
  return out.str();
}

// ---------------------------------------------------------------------------------------------
// Engine

Engine::Engine() : impl_(std::make_unique<Impl>()) {}
Engine::~Engine() = default;

ParseOptions& Engine::parse_options() { return impl_->parse_options; }

bool Engine::load_file(const std::string& path) {
  ++impl_->loads;
  return parse_file(path, impl_->program, impl_->diag, impl_->parse_options);
}

bool Engine::load_string(const std::string& text, const std::string& name) {
  ++impl_->loads;
  return parse_string(text, name, impl_->program, impl_->diag, impl_->parse_options);
}

void Engine::set_fact_dir(const std::string& dir) { impl_->fact_dir = dir; }
void Engine::set_output_dir(const std::string& dir) { impl_->output_dir = dir; }

void Engine::set_provenance(bool on) {
  if (on == impl_->provenance) return;
  impl_->provenance = on;
  // Heights must be recorded from the start: evaluate everything again.
  for (std::uint32_t r = 0; r < impl_->rels.size(); ++r) {
    RelationState& s = impl_->rels[r];
    if (s.base) {
      s.data->clear();
      s.height.clear();
    } else {
      s.height.assign(on ? s.data->size() : 0, 0);
    }
  }
  for (auto& st : impl_->strata) st.done_once = false;
}

void Engine::set_warnings(bool on) { impl_->diag.set_warnings_enabled(on); }

void Engine::set_profile(bool on) { impl_->profile = on ? std::make_unique<Profile>() : nullptr; }

bool Engine::write_profile(std::ostream& out) const {
  if (!impl_->profile) return false;
  impl_->profile->write(out, impl_->program, impl_->analysis);
  return static_cast<bool>(out);
}

bool Engine::prepare() { return impl_->prepare(); }
bool Engine::evaluate() { return impl_->evaluate(); }

bool Engine::write_outputs(std::ostream& out) {
  namespace fs = std::filesystem;
  Impl& m = *impl_;
  if (!m.prepared) return false;
  bool ok = true;
  for (const auto& d : m.program.directives) {
    if (d.kind == IoKind::Input) continue;
    std::uint32_t r = m.analysis.relation_index.at(d.relation);
    const RelationSchema& s = m.schema(r);
    if (d.kind == IoKind::PrintSize) {
      out << s.name << "\t" << tuple_count(*m.rels[r].data) << "\n";
      continue;
    }
    std::string delimiter = "\t";
    if (const std::string* p = d.param("delimiter")) delimiter = *p;
    const std::string* io = d.param("IO");
    bool to_stdout = (io && *io == "stdout") || m.output_dir == "-";
    bool headers = d.param("headers") && *d.param("headers") == "true";
    auto rows = sorted_tuples(*m.rels[r].data, s.types, m.symbols);
    if (io && *io == "sqlite" && m.output_dir != "-") {
      // A table named after the relation (or name=), in database dbname (in the output folder).
      fs::path db(*d.param("dbname"));
      fs::path path = db.is_absolute() ? db : fs::path(m.output_dir) / db;
      std::error_code ec;
      if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
      std::vector<std::vector<std::string>> text;
      for (const auto& row : rows) {
        text.emplace_back();
        for (std::size_t i = 0; i < row.size(); ++i)
          text.back().push_back(reasoner::format_value(row[i], s.types[i], m.symbols));
      }
      std::string error;
      if (!sqlite_write_table(path.string(), d.param("name") ? *d.param("name") : s.name, s.attribute_names, s.types,
                              text, error)) {
        m.diag.error(d.location, error);
        ok = false;
      }
      continue;
    }
    auto write = [&](std::ostream& o) {
      if (headers) {
        for (std::size_t i = 0; i < s.attribute_names.size(); ++i) o << (i ? delimiter : "") << s.attribute_names[i];
        o << "\n";
      }
      for (const auto& row : rows) {
        if (row.empty()) o << "()";  // a nullary relation that holds, as Soufflé writes it
        for (std::size_t i = 0; i < row.size(); ++i)
          o << (i ? delimiter : "") << reasoner::format_value(row[i], s.types[i], m.symbols);
        o << "\n";
      }
    };
    if (to_stdout) {
      out << "---------------\n" << s.name << "\n===============\n";
      write(out);
      out << "===============\n";
      continue;
    }
    std::string name = s.name + ".csv";
    if (const std::string* p = d.param("filename")) name = *p;
    fs::path path = fs::path(name).is_absolute() ? fs::path(name) : fs::path(m.output_dir) / name;
    std::error_code ec;
    if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
    std::ofstream file(path);
    if (!file) {
      m.diag.error(d.location, "cannot write output file '" + path.string() + "' for relation '" + s.name + "'");
      ok = false;
      continue;
    }
    write(file);
  }
  return ok;
}

bool Engine::add_fact(const std::string& atom_text) {
  if (!impl_->prepared && !impl_->prepare()) return false;
  std::uint32_t rel;
  auto t = impl_->ground_atom(atom_text, rel, false, nullptr);
  return t && impl_->add(rel, *t);
}

bool Engine::add_fact(const std::string& relation, const std::vector<std::string>& fields, const std::string& origin) {
  if (!impl_->prepared && !impl_->prepare()) return false;
  std::uint32_t rel;
  std::vector<Value> t;
  if (!impl_->fields_to_tuple(relation, fields, rel, t)) return false;
  if (!origin.empty()) impl_->fact_origin[{rel, t}] = origin;
  return impl_->add(rel, t);
}

std::optional<std::pair<std::string, std::vector<std::string>>> Engine::fact_fields(const std::string& atom_text) {
  if (!impl_->prepared && !impl_->prepare()) return std::nullopt;
  std::uint32_t rel;
  auto t = impl_->ground_atom(atom_text, rel, false, nullptr);
  if (!t) return std::nullopt;
  const RelationSchema& s = impl_->schema(rel);
  std::vector<std::string> fields;
  for (std::size_t i = 0; i < t->size(); ++i) fields.push_back(format_value((*t)[i], s.types[i]));
  return std::make_pair(s.name, fields);
}

bool Engine::retract_fact(const std::string& atom_text) {
  if (!impl_->prepared && !impl_->prepare()) return false;
  std::uint32_t rel;
  auto t = impl_->ground_atom(atom_text, rel, false, nullptr);
  return t && impl_->retract(rel, *t, atom_text);
}

bool Engine::retract_fact(const std::string& relation, const std::vector<std::string>& fields) {
  if (!impl_->prepared && !impl_->prepare()) return false;
  std::uint32_t rel;
  std::vector<Value> t;
  return impl_->fields_to_tuple(relation, fields, rel, t) && impl_->retract(rel, t, format_atom(relation, t));
}

void Engine::set_track_changes(bool on) { impl_->track_changes = on; }
const Changes& Engine::last_changes() const { return impl_->changes; }

std::optional<QueryResult> Engine::query(const std::string& text) {
  Impl& m = *impl_;
  if (!m.prepared && !m.evaluate()) return std::nullopt;
  auto body = parse_query(text, "<query>", m.diag);
  if (!body) return std::nullopt;
  if (!analyse_body(*body, m.analysis, m.diag)) return std::nullopt;
  QueryResult result;
  // Answer variables: named variables outside aggregates, in order of first occurrence.
  std::vector<std::string> names;
  for (const auto& l : *body) {
    for (const auto& e : l.atom.args) collect_variables(e, names);
    collect_variables(l.lhs, names);
    collect_variables(l.rhs, names);
  }
  Plan p = m.compiler->compile_body(*body, {});
  std::vector<std::uint32_t> slots;
  for (const auto& n : names) {
    if (n[0] == '_') continue;
    result.variables.push_back(n);
    slots.push_back(p.variables.at(n));
    BaseType t = BaseType::Number;
    bool found = false;
    for (const auto& l : *body) {
      for (const auto& e : l.atom.args)
        if (!found && e.kind == Expr::Kind::Variable && e.text == n) {
          t = e.type;
          found = l.kind == Literal::Kind::Positive;
        }
      if (!found && l.kind == Literal::Kind::Constraint) {
        if (l.lhs.kind == Expr::Kind::Variable && l.lhs.text == n) t = l.lhs.type;
        if (l.rhs.kind == Expr::Kind::Variable && l.rhs.text == n) t = l.rhs.type;
      }
    }
    result.types.push_back(t);
  }
  std::vector<Range> ranges;
  for (auto r : p.atom_relations) ranges.push_back({0, m.rels[r].data->size()});
  CollectSink sink(slots);
  m.executor->run(p, ranges, sink);
  result.rows.assign(sink.rows.begin(), sink.rows.end());
  std::sort(result.rows.begin(), result.rows.end(), TupleLess{result.types, m.symbols});
  return result;
}

std::optional<bool> Engine::holds(const std::string& atom_text) {
  Impl& m = *impl_;
  if (!m.prepared && !m.evaluate()) return std::nullopt;
  std::uint32_t rel;
  auto t = m.ground_atom(atom_text, rel, false, nullptr);
  if (!t) return std::nullopt;
  return m.rels[rel].data->contains(t->data());
}

std::optional<std::string> Engine::explain(const std::string& atom_text) {
  Impl& m = *impl_;
  if (!m.prepared && !m.prepare()) return std::nullopt;
  if (!m.provenance) {
    // Recording heights means evaluating again; that is no change of the facts.
    Changes changes = m.changes;
    EvaluationStats stats = m.stats;
    bool track = m.track_changes;
    m.track_changes = false;
    set_provenance(true);
    bool ok = m.evaluate();
    m.track_changes = track;
    m.changes = std::move(changes);
    m.stats = stats;
    if (!ok) return std::nullopt;
  } else if (!m.evaluate()) {
    return std::nullopt;
  }
  std::uint32_t rel;
  Atom atom;
  auto t = m.ground_atom(atom_text, rel, true, &atom);
  if (!t) return std::nullopt;
  bool has_vars = false;
  for (const auto& e : atom.args) has_vars = has_vars || !e.is_constant();
  if (!has_vars) {
    if (!m.rels[rel].data->contains(t->data()))
      return to_string(atom) + " does not hold: no rule derives it and it is not an input fact\n";
    return m.explain_tuple(rel, *t);
  }
  // Wildcards become variables of their own, so every column of an answer has a value.
  Atom named = atom;
  for (std::size_t i = 0; i < named.args.size(); ++i)
    if (named.args[i].kind == Expr::Kind::Wildcard) {
      named.args[i].kind = Expr::Kind::Variable;
      named.args[i].text = "?_" + std::to_string(i);
    }
  atom = named;
  auto answers = query(to_string(named));
  if (!answers) return std::nullopt;
  if (answers->rows.empty()) return to_string(atom) + " has no answers: nothing matches it\n";
  std::string out;
  std::size_t shown = 0;
  for (const auto& row : answers->rows) {
    std::vector<Value> full = *t;
    std::map<std::string, Value> bindings;
    for (std::size_t i = 0; i < answers->variables.size(); ++i) bindings[answers->variables[i]] = row[i];
    for (std::size_t i = 0; i < atom.args.size(); ++i)
      if (atom.args[i].kind == Expr::Kind::Variable) full[i] = bindings[atom.args[i].text];
    if (shown++) out += "\n";
    out += m.explain_tuple(rel, full);
    if (shown == 20 && answers->rows.size() > 20) {
      out += "\n(" + std::to_string(answers->rows.size() - 20) + " more answers not explained)\n";
      break;
    }
  }
  return out;
}

const Analysis& Engine::analysis() const { return impl_->analysis; }
const ast::Program& Engine::program() const { return impl_->program; }

const Relation* Engine::relation(const std::string& name) const {
  auto it = impl_->analysis.relation_index.find(name);
  if (it == impl_->analysis.relation_index.end() || it->second >= impl_->rels.size()) return nullptr;
  return impl_->rels[it->second].data.get();
}

std::vector<std::vector<Value>> Engine::tuples(const std::string& name) const {
  auto it = impl_->analysis.relation_index.find(name);
  if (it == impl_->analysis.relation_index.end() || it->second >= impl_->rels.size()) return {};
  return sorted_tuples(*impl_->rels[it->second].data, impl_->schema(it->second).types, impl_->symbols);
}

std::vector<std::vector<std::string>> Engine::text_tuples(const std::string& name) const {
  std::vector<std::vector<std::string>> out;
  const RelationSchema* schema = impl_->analysis.find(name);
  if (!schema) return out;
  for (const auto& t : tuples(name)) {
    std::vector<std::string> row;
    for (std::size_t i = 0; i < t.size(); ++i) row.push_back(format_value(t[i], schema->types[i]));
    out.push_back(std::move(row));
  }
  return out;
}

SymbolTable& Engine::symbols() { return impl_->symbols; }

std::string Engine::format_atom(const std::string& relation, const std::vector<Value>& tuple) const {
  const RelationSchema* s = impl_->analysis.find(relation);
  std::string out = relation + "(";
  for (std::size_t i = 0; i < tuple.size(); ++i)
    out += (i ? ", " : "") + format_literal(tuple[i], s ? s->types[i] : BaseType::Number, impl_->symbols);
  return out + ")";
}

std::string Engine::format_value(Value v, BaseType type) const {
  return reasoner::format_display(v, type, impl_->symbols);
}

Diagnostics& Engine::diagnostics() { return impl_->diag; }
const EvaluationStats& Engine::stats() const { return impl_->stats; }

}  // namespace restock::reasoner
