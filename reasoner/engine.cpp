#include "reasoner/engine.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <thread>
#include <unordered_map>

#include "reasoner/eqrel.h"
#include "reasoner/io_formats.h"
#include "reasoner/io_json.h"
#include "reasoner/plan.h"
#include "reasoner/profile.h"
#include "reasoner/relation.h"

namespace restock::reasoner {

using namespace ast;

namespace {

/// What a stratum has read of a relation: ids below `seen`, `log` entries of its removal log.
struct Watermark {
  std::uint64_t generation = ~0ULL;
  TupleId seen = 0;
  std::uint32_t log = 0;
};

struct RelationState {
  std::unique_ptr<Relation> data;  // every tuple: input facts and derived ones
  std::unique_ptr<Relation> base;  // input facts, for relations that also have rules
  // Per tuple of data, for relations with rules: 0 for an input fact, else one more than the
  // highest tuple of the same stratum in a derivation of it. Each tuple has a derivation whose
  // same-stratum tuples are all lower, so heights order the recursion: an update checks a
  // tuple's remaining support only among lower tuples, and explanations find the shortest.
  std::vector<std::uint32_t> height;
  std::string input_origin;        // where its input facts came from (for explanations)
  std::vector<TupleId> retracted;  // ids in data of input facts retracted since the last evaluate()
  // Stored tuples before a rebuild from the input facts (rebuild_filtered), for the change list.
  std::optional<std::vector<std::vector<Value>>> snapshot;
  // The relation as the last evaluate() left it, for the change list: ids below mark_end and
  // mark_log entries of the removal log.
  TupleId mark_end = 0;
  std::uint32_t mark_log = 0;
  Relation& facts() { return base ? *base : *data; }
};

/// A rule with one negated atom `!n(...)` run for the changes of n: `lose` has the atom positive
/// (over n's new tuples it finds the derivations they invalidate), `gain` has it positive over n's
/// removed tuples and keeps the negation (it finds the derivations they allow).
struct NegationVariant {
  std::uint32_t relation;
  std::shared_ptr<Clause> lose_clause, gain_clause;  // the plans point into them
  Plan lose, gain;
  std::vector<char> lose_same_stratum, gain_same_stratum;
};

struct RuleVariants {
  std::uint32_t clause;
  std::vector<NegationVariant> negations;
  std::vector<Plan> variants;      // one per positive atom (that atom's delta first); or one, if none
  bool constant = false;           // no positive atoms: runs once per recomputation
  std::vector<char> same_stratum;  // per positive atom: its relation is in the head's stratum
  Plan check;                      // whether a given head tuple has a derivation by this rule
  std::vector<std::pair<std::uint32_t, std::uint32_t>> check_slots;  // slot <- head column
};

struct StratumState {
  std::vector<RuleVariants> rules;
  std::map<std::uint32_t, Watermark> positive_reads;  // relation -> what this stratum has seen
  std::map<std::uint32_t, Watermark> other_reads;     // negated or aggregated relations
  std::vector<std::uint32_t> aggregated;              // of those, read in aggregates (a change recomputes)
  bool done_once = false;
};

/// The relations a body reads: positive atoms outside aggregates, and the others (negated or
/// in an aggregate); `aggregated` receives those read inside an aggregate.
struct BodyReads {
  std::set<std::uint32_t> positive, other, aggregated;
};

void literal_relations(const std::vector<Literal>& body, const Analysis& a, BodyReads& reads, bool inside_aggregate);

void expr_relations(const Expr& e, const Analysis& a, BodyReads& reads, bool inside_aggregate) {
  if (e.kind == Expr::Kind::Aggregate) literal_relations(e.aggregate->body, a, reads, true);
  for (const auto& x : e.args) expr_relations(x, a, reads, inside_aggregate);
}

void literal_relations(const std::vector<Literal>& body, const Analysis& a, BodyReads& reads, bool inside_aggregate) {
  for (const auto& l : body) {
    if (l.kind == Literal::Kind::Positive || l.kind == Literal::Kind::Negative) {
      std::uint32_t r = a.relation_index.at(l.atom.relation);
      if (l.kind == Literal::Kind::Positive && !inside_aggregate)
        reads.positive.insert(r);
      else
        reads.other.insert(r);
      if (inside_aggregate) reads.aggregated.insert(r);
      for (const auto& e : l.atom.args) expr_relations(e, a, reads, inside_aggregate);
    } else if (l.kind == Literal::Kind::Constraint) {
      expr_relations(l.lhs, a, reads, inside_aggregate);
      expr_relations(l.rhs, a, reads, inside_aggregate);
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
    for (TupleId id = 0; id < r.id_end(); ++id) {
      if (!r.alive(id)) continue;
      const Value* t = r.tuple(id);
      rows.emplace_back(t, t + r.arity());
    }
  }
  std::sort(rows.begin(), rows.end(), TupleLess{types, symbols});
  return rows;
}

/// The highest height among the tuples a plan matched, over the atoms of the head's stratum.
std::uint32_t body_height(const Executor& ex, const Plan& plan, const std::vector<char>& same_stratum,
                          const std::vector<RelationState>& rels) {
  std::uint32_t h = 0;
  const auto& m = ex.matched();
  for (std::size_t k = 0; k < m.size(); ++k) {
    if (!same_stratum[k] || m[k] == kNoTuple) continue;
    const auto& heights = rels[plan.atom_relations[k]].height;
    if (m[k] < heights.size()) h = std::max(h, heights[m[k]]);
  }
  return h;
}

/// Evaluates each solution's head tuple into a batch; store() receives the full batches and, at
/// the end of the run, the rest. Batches let the lookups in a set overlap
/// (Relation::insert_batch); the plans a sink serves read fixed id ranges, so a tuple stored a
/// little later changes nothing they see. With heights on, a solution keeps the ids it matched in
/// the head's stratum, and height(i) reads their heights only for the tuples that turn out new:
/// most solutions of a large round are tuples already stored.
class BatchSink : public Sink {
 public:
  BatchSink(const Plan& plan, const std::vector<char>& same_stratum, const std::vector<RelationState>& all,
            bool heights)
      : heights_on_(heights), width_(plan.head.size()), plan_(plan), all_(all) {
    pending_.resize(width_ * kBatch);
    if (heights)
      for (std::size_t k = 0; k < same_stratum.size(); ++k)
        if (same_stratum[k]) height_atoms_.push_back(static_cast<std::uint32_t>(k));
    matched_.resize(height_atoms_.size() * kBatch);
  }
  bool emit(Executor& ex) override {
    Value* t = pending_.data() + count_ * width_;
    for (std::size_t i = 0; i < width_; ++i)
      if (!ex.eval(plan_.head[i], t[i])) return true;
    const auto& m = ex.matched();
    TupleId* ids = matched_.data() + count_ * height_atoms_.size();
    for (std::size_t j = 0; j < height_atoms_.size(); ++j) ids[j] = m[height_atoms_[j]];
    ++emitted;
    if (++count_ == kBatch) flush();
    return true;
  }
  void finish() override { flush(); }
  std::size_t emitted = 0;  // solutions, the tuples already stored included

 protected:
  static constexpr std::size_t kBatch = 64;
  /// `n` tuples of the head's width one after another; they may be changed.
  virtual void store(Value* tuples, std::size_t n) = 0;
  /// The height of solution `i` of the batch being stored: one more than the highest tuple it
  /// matched in the head's stratum (0 without heights).
  std::uint32_t height(std::size_t i) const {
    if (!heights_on_) return 0;
    std::uint32_t h = 0;
    const TupleId* ids = matched_.data() + i * height_atoms_.size();
    for (std::size_t j = 0; j < height_atoms_.size(); ++j) {
      const auto& heights = all_[plan_.atom_relations[height_atoms_[j]]].height;
      if (ids[j] < heights.size()) h = std::max(h, heights[ids[j]]);
    }
    return h + 1;
  }
  bool heights_on_;
  std::size_t width_;

 private:
  void flush() {
    if (count_ == 0) return;
    store(pending_.data(), count_);
    count_ = 0;
  }
  const Plan& plan_;
  const std::vector<RelationState>& all_;
  std::vector<std::uint32_t> height_atoms_;  // the atoms of the head's stratum
  std::vector<Value> pending_;
  std::vector<TupleId> matched_;  // per pending solution, its ids of height_atoms_
  std::size_t count_ = 0;
};

/// Inserts each solution's head tuple, with its height.
class InsertSink : public BatchSink {
 public:
  InsertSink(RelationState& head, const Plan& plan, const std::vector<char>& same_stratum,
             const std::vector<RelationState>& all, bool heights)
      : BatchSink(plan, same_stratum, all, heights), head_(head) {}
  std::size_t inserted = 0;

 private:
  void store(Value* tuples, std::size_t n) override {
    bool fresh[kBatch];
    inserted += head_.data->insert_batch(tuples, n, fresh);
    if (heights_on_)
      for (std::size_t i = 0; i < n; ++i)
        if (fresh[i]) head_.height.push_back(height(i));
  }
  RelationState& head_;
};

/// Stops the threads of a split run that insert into the head together while one of them makes
/// the head's set larger (Relation::grow_concurrent), as one thread's insertions would.
class RoomKeeper {
 public:
  RoomKeeper(Relation& head, unsigned threads) : head_(head), active_(threads) {}
  /// By a thread whose insertion found no room: returns when there is more.
  void need_room() {
    std::unique_lock<std::mutex> lock(mutex_);
    pending_.store(true, std::memory_order_relaxed);
    arrive(lock);
  }
  /// By each thread between batches: takes part in a growth another thread asked for.
  void poll() {
    if (!pending_.load(std::memory_order_relaxed)) return;
    std::unique_lock<std::mutex> lock(mutex_);
    if (pending_.load(std::memory_order_relaxed)) arrive(lock);  // not grown meanwhile
  }
  /// By a thread that has no more work.
  void leave() {
    std::unique_lock<std::mutex> lock(mutex_);
    --active_;
    if (pending_.load(std::memory_order_relaxed) && waiting_ == active_) grow();
  }

 private:
  void arrive(std::unique_lock<std::mutex>& lock) {
    ++waiting_;
    if (waiting_ == active_) {
      grow();
      return;
    }
    const std::uint64_t epoch = epoch_;
    done_.wait(lock, [&] { return epoch_ != epoch; });
  }
  void grow() {
    head_.grow_concurrent();
    pending_.store(false, std::memory_order_relaxed);
    waiting_ = 0;
    ++epoch_;
    done_.notify_all();
  }
  Relation& head_;
  std::mutex mutex_;
  std::condition_variable done_;
  std::atomic<bool> pending_{false};  // a growth is asked for (written under mutex_)
  unsigned active_;
  unsigned waiting_ = 0;
  std::uint64_t epoch_ = 0;
};

/// For a part of a plan's delta run on a thread of its own. Reads the shared relations and
/// either inserts into the head at once, beside the other parts (Relation::insert_concurrent), or
/// keeps each solution's head tuple that the head relation does not hold yet, once, with the
/// height of its first derivation, for the caller to insert afterwards (when the head has an
/// insert filter, or with heights on).
/// Each sink has cache lines of its own: the counters it writes per solution, on a line shared
/// with the next sink, made a split run of sg rand-1k-5k take 0.74 s instead of 0.51 s.
class alignas(64) PartSink : public BatchSink {
 public:
  PartSink(const RelationState& head, const Plan& plan, const std::vector<char>& same_stratum,
           const std::vector<RelationState>& all, bool heights, RoomKeeper* keeper)
      : BatchSink(plan, same_stratum, all, heights),
        found(std::make_unique<Relation>("part", head.data->arity())),
        keeper_(keeper),
        head_(head) {}
  std::unique_ptr<Relation> found;     // the new tuples left to insert, in order of first derivation
  std::vector<std::uint32_t> heights;  // per tuple of `found`
  Relation::IdBlock block;             // for insert_concurrent
  std::size_t inserted = 0;            // by insert_concurrent

 private:
  void store(Value* tuples, std::size_t n) override {
    TupleId stored[kBatch];
    std::uint32_t tuple_heights[kBatch];
    Relation& head = *head_.data;
    if (keeper_) keeper_->poll();
    head.find_batch(tuples, n, stored);
    std::size_t kept = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (stored[i] != kNoTuple) continue;
      const Value* t = tuples + i * width_;
      if (keeper_) {
        Relation::Added a;
        while ((a = head.insert_concurrent(t, block)) == Relation::Added::Full) keeper_->need_room();
        inserted += a == Relation::Added::New;
        continue;
      }
      if (kept != i) std::copy_n(t, width_, tuples + kept * width_);
      tuple_heights[kept++] = height(i);
    }
    if (kept == 0) return;
    bool fresh[kBatch];
    found->insert_batch(tuples, kept, fresh);
    for (std::size_t i = 0; i < kept; ++i)
      if (fresh[i]) heights.push_back(tuple_heights[i]);
  }
  RoomKeeper* keeper_;  // when inserting into the head at once
  const RelationState& head_;
};

/// Whether an expression only computes on numbers: no symbol or record is made (the symbol table
/// is not shared between threads) and no state changes (autoinc).
bool pure_numeric(const CExpr& e) {
  if (e.op == CExpr::Op::Call) {
    using F = ast::Functor;
    const bool numeric = (e.functor >= F::Neg && e.functor <= F::LNot) || e.functor == F::Min || e.functor == F::Max ||
                         is_math_functor(e.functor);
    if (!numeric) return false;
  }
  for (const auto& a : e.args)
    if (!pure_numeric(a)) return false;
  return true;
}

/// Whether parts of the plan may run on several threads at once: its steps read stored tuples
/// (scans, index lookups, probes, negations) and compare or compute numbers, nothing else.
bool parallel_safe(const Plan& p) {
  for (const auto& e : p.head)
    if (!pure_numeric(e)) return false;
  for (const Step& s : p.steps) {
    switch (s.kind) {
      case Step::Kind::Scan:
      case Step::Kind::Lookup:
      case Step::Kind::Probe:
      case Step::Kind::Negation:
        for (const auto& k : s.key)
          if (!pure_numeric(k)) return false;
        break;
      case Step::Kind::Filter:
        if (!pure_numeric(s.lhs) || !pure_numeric(s.rhs)) return false;
        break;
      case Step::Kind::Assign:
        if (!pure_numeric(s.expr)) return false;
        break;
      default: return false;
    }
  }
  return true;
}

/// Collects the ids of the head tuples that solutions derive, if visible from `from` (present
/// ones with kLive: the tuples that lose a derivation when the solutions run over removed tuples).
class AffectedSink : public Sink {
 public:
  AffectedSink(const Relation& head, const Plan& plan, std::uint32_t from, std::vector<TupleId>& out)
      : head_(head), plan_(plan), from_(from), out_(out), buffer_(plan.head.size()) {}
  bool emit(Executor& ex) override {
    for (std::size_t i = 0; i < plan_.head.size(); ++i)
      if (!ex.eval(plan_.head[i], buffer_[i])) return true;
    TupleId id = head_.find_visible(buffer_.data(), from_);
    if (id != kNoTuple) out_.push_back(id);
    return true;
  }

 private:
  const Relation& head_;
  const Plan& plan_;
  std::uint32_t from_;
  std::vector<TupleId>& out_;
  std::vector<Value> buffer_;
};

/// Stops at the first solution that derives `target` from tuples of its stratum lower than
/// `limit`; `height` then receives one more than the highest of them.
class SupportSink : public Sink {
 public:
  SupportSink(const Value* target, const Plan& plan, const std::vector<char>& same_stratum,
              const std::vector<RelationState>& rels, std::uint32_t limit)
      : target_(target), plan_(plan), same_stratum_(same_stratum), rels_(rels), limit_(limit) {}
  bool emit(Executor& ex) override {
    for (std::size_t i = 0; i < plan_.head.size(); ++i) {
      Value v;
      if (!ex.eval(plan_.head[i], v) || v != target_[i]) return true;
    }
    std::uint32_t h = body_height(ex, plan_, same_stratum_, rels_);
    if (h >= limit_) return true;
    found = true;
    height = h + 1;
    return false;
  }
  bool found = false;
  std::uint32_t height = 0;

 private:
  const Value* target_;
  const Plan& plan_;
  const std::vector<char>& same_stratum_;
  const std::vector<RelationState>& rels_;
  std::uint32_t limit_;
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
  RecordTypes record_types;  // of analysis.types: how record-typed fields are read and written
  Diagnostics diag;
  ParseOptions parse_options;
  SymbolTable symbols;
  std::string fact_dir = ".";
  std::string output_dir = ".";
  // Whether derived tuples get heights (RelationState::height). Off only for one-shot evaluations
  // (set_heights); need_heights() turns it back on.
  bool heights = true;
  bool evaluated = false;  // since the last prepare()
  bool track_changes = false;
  bool prepared = false;
  std::vector<RelationState> rels;
  std::vector<StratumState> strata;
  std::unique_ptr<PlanCompiler> compiler;
  std::unique_ptr<Executor> executor;
  // Threads for semi-naive rounds (set_jobs): one executor per extra thread.
  unsigned jobs = 1;
  std::vector<std::unique_ptr<Executor>> helpers;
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
    if (s.data->insert(t) && s.base && heights) s.height.push_back(0);
  }
  /// Heights are needed from now on (any update: an insertion can remove tuples through a
  /// negation; an explanation): after an evaluation that ran without them, the program is prepared
  /// again (its input facts carried) and evaluated anew.
  bool need_heights();
  /// evaluate() with change tracking off: the change list and statistics stay those of the
  /// user's last evaluate().
  bool evaluate_quietly();
  /// A delta at least this large is split between the threads (set_jobs).
  static constexpr TupleId kParallelDelta = 4096;
  /// Runs a plan whose delta is split between `jobs` threads, each with an executor of its own;
  /// they insert the tuples they find themselves (concurrent_insertion) or leave them to be
  /// inserted afterwards, part by part. Returns how many were new.
  std::size_t run_in_parts(const Plan& p, const std::vector<Range>& ranges, const std::vector<char>& same_stratum,
                           bool concurrent, std::size_t& emitted);
  /// Whether a split run's threads insert into the head themselves (Relation::insert_concurrent).
  bool concurrent_insertion(const RelationState& head) const { return !heights && !head.data->insert_filter(); }
  /// A head relation at least this large is beyond the caches (see run_semi_naive).
  std::size_t out_of_cache_bytes = std::size_t{64} << 20;
  /// Per plan, whether its last run derived at least kKnownRatio solutions per new tuple.
  static constexpr std::size_t kKnownRatio = 8;
  static constexpr std::size_t kRatioSample = 1024;  // solutions a run needs to tell
  std::unordered_map<const Plan*, bool> mostly_known;

  bool prepare();
  bool read_inputs();
  bool read_fact_file(std::uint32_t r, const IoDirective& d);
  bool read_sqlite_input(std::uint32_t r, const IoDirective& d);
  bool read_json_input(std::uint32_t r, const IoDirective& d, std::istream& in, const std::string& path);
  TypedFields columns(std::uint32_t r) const {
    const RelationSchema& s = schema(r);
    return {s.attribute_names, s.type_names, s.types};
  }
  void compile();
  void compile_negations(const Stratum& s, const Clause& clause, RuleVariants& rv);
  bool evaluate();
  // Evaluation of one stratum (incremental.cpp's part of the engine, below).
  void evaluate_stratum(std::size_t index);
  bool is_own(const Stratum& s, std::uint32_t r) const;
  void run_constant_rules(StratumState& st);
  void run_semi_naive(StratumState& st);
  /// Seals relation r's ids below its end when due (Relation::seal) as far as no reader depends on
  /// them: ids below a stratum's watermark or the change list's mark stay put. Only without
  /// heights (they are by id). `last` is what the round before the last added to r (0: unknown);
  /// it receives what the last one added.
  void seal(std::uint32_t r, TupleId& last);
  void remove_unsupported(std::size_t index, std::map<std::uint32_t, std::vector<TupleId>>& gained);
  void derive_from_lost(StratumState& st, std::map<std::uint32_t, std::vector<TupleId>>& lost);
  void recompute_stratum(std::size_t index);
  void rebuild_filtered(std::size_t index);
  bool supported(std::size_t stratum, std::uint32_t r, const Value* t, std::uint32_t limit, std::uint32_t* height);
  void record_changes();
  void compact_relations();
  void set_marks();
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
  evaluated = false;
  rels.clear();
  strata.clear();
  mostly_known.clear();
  fact_origin.clear();
  if (!analyse(program, analysis, diag)) return false;
  record_types = analysis.types.record_types();

  for (const auto& s : analysis.relations) {
    RelationState st;
    st.data = std::make_unique<Relation>(s.name, static_cast<std::uint32_t>(s.types.size()));
    if (s.has_rules) st.base = std::make_unique<Relation>(s.name, static_cast<std::uint32_t>(s.types.size()));
    rels.push_back(std::move(st));
  }
  attach_insert_filters(analysis, relation_pointers());  // eqrel, choice-domain
  compiler = std::make_unique<PlanCompiler>(analysis, relation_pointers(), symbols);
  executor = std::make_unique<Executor>(relation_pointers(), symbols);
  // The threads' executors read the relations made above too; what was learnt of the old
  // plans is forgotten with them.
  helpers.clear();
  mostly_known.clear();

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
  set_marks();  // the input facts read are no change: the first change list has what they derive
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
  bool json = io && (*io == "json" || *io == "jsonfile");
  if (io && *io == "sqlite") return read_sqlite_input(r, d);
  if (io && (*io == "stdin" || *io == "json")) {
    path = "<stdin>";
    in = &std::cin;
  } else {
    std::string name = s.name + (json ? ".json" : ".facts");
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
  if (json) return read_json_input(r, d, *in, path);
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
        if (!parse_typed_value(text, s.types[field], s.type_names[field], record_types, symbols, t[field], &why))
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
      if (!parse_typed_value(rows[row][i], s.types[i], s.type_names[i], record_types, symbols, t[i], &why)) {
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

// IO=jsonfile (a file, default NAME.json in the fact folder) and IO=json (standard input): a JSON
// array of tuples (io_json.h).
bool Engine::Impl::read_json_input(std::uint32_t r, const IoDirective& d, std::istream& in, const std::string& path) {
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) {
    diag.error(d.location, "cannot read JSON fact file '" + path + "' for relation '" + schema(r).name + "'");
    return false;
  }
  auto origin = std::make_shared<const std::string>(path);
  std::vector<JsonProblem> problems;
  std::size_t count = json_read_tuples(
      text, schema(r).name, columns(r), record_types, symbols, [&](const Value* t) { insert_fact(r, t); }, problems);
  for (const auto& p : problems) diag.error(SourceLocation{origin, p.line, p.column}, p.message);
  if (count > problems.size())
    diag.error(SourceLocation{origin, 0, 0}, std::to_string(count - problems.size()) + " more malformed tuples");
  return count == 0;
}

void Engine::Impl::compile() {
  strata.assign(analysis.strata.size(), StratumState{});
  for (std::size_t si = 0; si < analysis.strata.size(); ++si) {
    const Stratum& s = analysis.strata[si];
    StratumState& st = strata[si];
    BodyReads reads;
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
      for (std::uint32_t r : rv.variants.front().atom_relations) rv.same_stratum.push_back(is_own(s, r) ? 1 : 0);
      // The support check looks at the head's stratum last: other strata are complete, and
      // usually smaller (edges rather than paths).
      rv.check = compiler->compile_check(clause, s.relations, rv.check_slots);
      compile_negations(s, clause, rv);
      st.rules.push_back(std::move(rv));
      literal_relations(clause.body, analysis, reads, false);
      for (const auto& e : clause.head.args) expr_relations(e, analysis, reads, false);
    }
    for (auto r : reads.positive) st.positive_reads[r] = {};
    for (auto r : reads.other) st.other_reads[r] = {};
    st.aggregated.assign(reads.aggregated.begin(), reads.aggregated.end());
  }
}

// ---------------------------------------------------------------------------------------------
// Evaluation, from scratch and incremental
//
// Each stratum remembers, per relation it reads, the ids and removal-log entries it has seen.
// Evaluating it then does only what changed since:
// - insertions (ids past what it saw) continue semi-naive evaluation;
// - removals from the relations it reads positively, and input facts retracted from its own
//   relations, remove what lost its support (below), then continue as for insertions;
// - any change of a relation it reads under negation or in an aggregate recomputes the stratum
//   aside and applies only the difference, so the strata above see removals and insertions.
// Nothing is diffed or copied to report changes: the change list is read off the removal logs
// and the ids added since the last evaluate().

namespace {

// What changed in a relation since a reader saw it at `w`: the present tuples it did not see and
// the tuples it saw that are gone. A tuple removed and derived again (as removal under recursion
// does) is no change: the reader's negations and aggregates would give what they gave.
void net_changes(const Relation& rel, const Watermark& w, std::vector<TupleId>* gained, std::vector<TupleId>* lost) {
  const auto& log = rel.removal_log();
  for (std::uint32_t i = w.log; i < log.size(); ++i)
    if (log[i] < w.seen && rel.removal_current(i) && !rel.contains(rel.tuple(log[i]))) lost->push_back(log[i]);
  for (TupleId id = w.seen; id < rel.id_end(); ++id)
    if (rel.alive(id) && rel.find_visible(rel.tuple(id), w.log, w.seen) == kNoTuple) gained->push_back(id);
}

bool net_change(const Relation& rel, const Watermark& w) {
  if (rel.generation() != w.generation) return true;
  std::vector<TupleId> gained, lost;
  net_changes(rel, w, &gained, &lost);
  return !gained.empty() || !lost.empty();
}

}  // namespace

bool Engine::Impl::is_own(const Stratum& s, std::uint32_t r) const {
  return std::find(s.relations.begin(), s.relations.end(), r) != s.relations.end();
}

void Engine::Impl::run_constant_rules(StratumState& st) {
  std::vector<Range> none;
  for (auto& rv : st.rules) {
    if (!rv.constant) continue;
    const Plan& p = rv.variants.front();
    InsertSink sink(rels[p.head_relation], p, rv.same_stratum, rels, heights);
    double t0 = profile ? Profile::now() : 0;
    executor->run(p, none, sink);
    if (profile) profile->add_rule(rv.clause, Profile::now() - t0, sink.inserted);
  }
}

std::size_t Engine::Impl::run_in_parts(const Plan& p, const std::vector<Range>& ranges,
                                       const std::vector<char>& same_stratum, bool concurrent, std::size_t& emitted) {
  // Indexes are built on their first lookup: build them now, before the threads read them.
  for (const Step& s : p.steps)
    if (s.kind == Step::Kind::Lookup ||
        (s.kind == Step::Kind::Negation && !s.key.empty() && s.key.size() < rels[s.relation].data->arity()))
      rels[s.relation].data->build_index_now(s.index);
  while (helpers.size() + 1 < jobs) helpers.push_back(std::make_unique<Executor>(relation_pointers(), symbols));
  ++stats.split_runs;
  RelationState& head = rels[p.head_relation];
  const Range delta = ranges[static_cast<std::size_t>(p.delta_atom)];
  std::vector<std::vector<Range>> part_ranges(jobs, ranges);
  std::vector<PartSink> sinks;
  sinks.reserve(jobs);
  std::unique_ptr<RoomKeeper> keeper;
  if (concurrent) {
    head.data->open_concurrent();
    keeper = std::make_unique<RoomKeeper>(*head.data, jobs);
  }
  for (unsigned k = 0; k < jobs; ++k) sinks.emplace_back(head, p, same_stratum, rels, heights, keeper.get());
  // With concurrent insertion the threads take pieces of the delta until none is left (the
  // tuples' work varies along it); otherwise each has one part, in order, so that what is
  // inserted afterwards comes in the order one thread would find it.
  const std::size_t d = static_cast<std::size_t>(p.delta_atom);
  const TupleId piece = concurrent ? std::max<TupleId>(kParallelDelta / 4, (delta.hi - delta.lo) / (jobs * 32))
                                   : (delta.hi - delta.lo + jobs - 1) / jobs;
  std::atomic<TupleId> next{delta.lo};
  auto work = [&](unsigned k) {
    Executor& ex = k == 0 ? *executor : *helpers[k - 1];
    Range& r = part_ranges[k][d];
    if (!concurrent) {
      r.lo = std::min(delta.hi, delta.lo + k * piece);
      r.hi = std::min(delta.hi, r.lo + piece);
      ex.run(p, part_ranges[k], sinks[k]);
      return;
    }
    while (true) {
      const TupleId lo = next.fetch_add(piece, std::memory_order_relaxed);
      if (lo >= delta.hi) break;
      r.lo = lo;
      r.hi = std::min(delta.hi, lo + piece);
      ex.run(p, part_ranges[k], sinks[k]);
    }
    keeper->leave();
  };
  std::vector<std::thread> threads;
  for (unsigned k = 1; k < jobs; ++k) threads.emplace_back(work, k);
  work(0);
  for (auto& t : threads) t.join();
  std::size_t inserted = 0;
  if (concurrent) {
    std::vector<Relation::IdBlock> blocks;
    for (const PartSink& sink : sinks) {
      blocks.push_back(sink.block);
      inserted += sink.inserted;
    }
    head.data->close_concurrent(blocks);
  }
  emitted = 0;
  std::vector<Value> tuples;
  for (PartSink& sink : sinks) {
    emitted += sink.emitted;
    const Relation& found = *sink.found;
    const std::size_t n = found.size();
    if (n == 0) continue;
    tuples.clear();
    for (TupleId id = 0; id < found.id_end(); ++id)
      tuples.insert(tuples.end(), found.tuple(id), found.tuple(id) + found.arity());
    std::unique_ptr<bool[]> is_new(new bool[n]);
    inserted += head.data->insert_batch(tuples.data(), n, is_new.get());
    if (heights)
      for (std::size_t i = 0; i < n; ++i)
        if (is_new[i]) head.height.push_back(sink.heights[i]);
  }
  return inserted;
}

void Engine::Impl::run_semi_naive(StratumState& st) {
  const std::size_t index = static_cast<std::size_t>(&st - strata.data());
  std::vector<Range> ranges;
  std::map<std::uint32_t, Range> window;
  std::map<std::uint32_t, TupleId> added;  // per relation, what the last round added (for seal())
  while (true) {
    window.clear();
    bool news = false;
    for (auto& [r, w] : st.positive_reads) {
      Range range{w.seen, rels[r].data->id_end()};
      if (range.lo < range.hi) news = true;
      window[r] = range;
    }
    if (!news) break;
    // No walk is under way between rounds: indexes whose new tuples outgrew the packed ones are
    // packed again here, and the first evaluation seals what the rounds so far derived (the
    // stratum's own watermarks keep the delta).
    for (std::uint32_t r : analysis.strata[index].relations) {
      if (!st.done_once) seal(r, added[r]);
      rels[r].data->settle_indexes();
    }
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
        double t0 = profile ? Profile::now() : 0;
        std::size_t inserted;
        // Splitting pays when most solutions are tuples already stored: the threads' lookups then
        // replace most of one thread's insertions. The plan's last run large enough to tell says
        // whether so; until one has, the plan runs on one thread. When the threads insert what
        // they find themselves, it also pays on a head relation too large for the caches: on one
        // that fits, what one thread wrote the other reads from the first one's cache, and two
        // threads took up to twice one thread's time (sg btree-10, 22 MB).
        bool split = false, concurrent = false;
        if (jobs > 1 && delta.hi - delta.lo >= kParallelDelta && parallel_safe(p)) {
          const RelationState& head = rels[p.head_relation];
          auto known = mostly_known.find(&p);
          concurrent = concurrent_insertion(head) && head.data->memory_bytes() >= out_of_cache_bytes;
          split = concurrent || (known != mostly_known.end() && known->second);
        }
        std::size_t emitted;
        if (split) {
          inserted = run_in_parts(p, ranges, rv.same_stratum, concurrent, emitted);
        } else {
          InsertSink sink(rels[p.head_relation], p, rv.same_stratum, rels, heights);
          executor->run(p, ranges, sink);
          inserted = sink.inserted;
          emitted = sink.emitted;
        }
        if (jobs > 1 && emitted >= kRatioSample) mostly_known[&p] = emitted >= kKnownRatio * inserted;
        if (profile) profile->add_rule(rv.clause, Profile::now() - t0, inserted);
      }
    }
    for (auto& [r, w] : st.positive_reads) w.seen = window[r].hi;
  }
}

void Engine::Impl::seal(std::uint32_t r, TupleId& last) {
  if (heights) return;
  RelationState& rs = rels[r];
  TupleId limit = rs.data->id_end();
  if (rs.mark_end > 0) limit = std::min(limit, rs.mark_end);
  for (const StratumState& reader : strata)
    for (const auto* reads : {&reader.positive_reads, &reader.other_reads})
      if (auto it = reads->find(r); it != reads->end() && it->second.seen > 0) limit = std::min(limit, it->second.seen);
  // The next round is expected to add what the last did, or less in proportion when rounds shrink:
  // near the end, where they shrink fast, a set that would take the rest needs no seal.
  const TupleId round = rs.data->id_end() - limit;
  const std::size_t next =
      round < last ? static_cast<std::size_t>(round) * round / last : static_cast<std::size_t>(round);
  last = round;
  if (!rs.data->seal_due(limit, next)) return;
  rs.data->seal(limit);
  ++stats.seals;
}

bool Engine::Impl::supported(std::size_t stratum, std::uint32_t r, const Value* t, std::uint32_t limit,
                             std::uint32_t* height) {
  for (auto& rv : strata[stratum].rules) {
    const Plan& p = rv.check;
    if (p.head_relation != r) continue;
    std::vector<Value>& slots = executor->slots();
    if (slots.size() < p.slot_count) slots.resize(p.slot_count);
    for (auto [slot, column] : rv.check_slots) slots[slot] = t[column];
    std::vector<Range> ranges;
    for (auto a : p.atom_relations) ranges.push_back({0, rels[a].data->id_end()});
    SupportSink sink(t, p, rv.same_stratum, rels, limit);
    executor->run(p, ranges, sink);
    if (sink.found) {
      if (height) *height = sink.height;
      return true;
    }
  }
  return false;
}

// Removal in the manner of delete-rederive, guided by heights. A tuple is affected when one of its
// derivations used a removed tuple (found by running each rule with that atom over the removed
// tuples, the other atoms over the relations as they were). An affected tuple stays if it is
// still an input fact or still has a derivation from present tuples of its stratum lower than
// itself; otherwise it is removed, and affects others in turn. Heights make this sound under
// recursion: a tuple cannot keep itself through a cycle. Removed tuples that still have some
// derivation are then inserted again (with new heights), and semi-naive evaluation continues from
// them.
// What the negated relations' removed tuples allow: each rule with a negation over them runs with
// that atom positive over the removed tuples (the negation itself still checked).
void Engine::Impl::derive_from_lost(StratumState& st, std::map<std::uint32_t, std::vector<TupleId>>& lost) {
  std::vector<Range> ranges;
  for (auto& rv : st.rules)
    for (auto& nv : rv.negations) {
      auto it = lost.find(nv.relation);
      if (it == lost.end() || it->second.empty()) continue;
      const Plan& p = nv.gain;
      ranges.clear();
      for (std::uint32_t a : p.atom_relations) ranges.push_back({0, rels[a].data->id_end()});
      ranges[static_cast<std::size_t>(p.delta_atom)] = {0, kNoTuple, st.other_reads[nv.relation].log, &it->second};
      InsertSink sink(rels[p.head_relation], p, nv.gain_same_stratum, rels, heights);
      executor->run(p, ranges, sink);
    }
}

void Engine::Impl::remove_unsupported(std::size_t index, std::map<std::uint32_t, std::vector<TupleId>>& gained) {
  const Stratum& s = analysis.strata[index];
  StratumState& st = strata[index];
  std::map<std::uint32_t, std::uint32_t> from;  // per relation read: the log position it was seen at
  std::map<std::uint32_t, std::vector<TupleId>> removed, affected;
  for (auto& [r, w] : st.positive_reads) {
    const Relation& rel = *rels[r].data;
    if (is_own(s, r)) {
      from[r] = rel.log_size();
      continue;
    }
    from[r] = w.log;
    const auto& log = rel.removal_log();
    // Not the younger ones (it never saw them), nor those present again (derived anew).
    for (std::uint32_t i = w.log; i < log.size(); ++i)
      if (log[i] < w.seen && rel.removal_current(i) && !rel.contains(rel.tuple(log[i]))) removed[r].push_back(log[i]);
  }
  for (std::uint32_t r : s.relations) {
    if (!from.count(r)) from[r] = rels[r].data->log_size();
    for (TupleId id : rels[r].retracted) affected[r].push_back(id);
  }
  std::vector<Range> ranges;
  // Runs each rule with one atom over `delta`'s tuples, the other atoms over the relations as the
  // stratum last saw them (`old_view`) or as they are; the head tuples found go to `out`: present
  // ones, or (`find_removed`) also those removed in this update.
  auto derived_from = [&](std::map<std::uint32_t, std::vector<TupleId>>& delta, bool old_view, bool find_removed,
                          std::map<std::uint32_t, std::vector<TupleId>>& out) {
    for (auto& rv : st.rules) {
      if (rv.constant) continue;
      for (const Plan& p : rv.variants) {
        std::uint32_t dr = p.atom_relations[p.delta_atom];
        auto it = delta.find(dr);
        if (it == delta.end() || it->second.empty()) continue;
        ranges.clear();
        for (std::size_t k = 0; k < p.atom_relations.size(); ++k) {
          std::uint32_t a = p.atom_relations[k];
          Range range{0, rels[a].data->id_end(), old_view ? from[a] : kLive};
          if (static_cast<int>(k) == p.delta_atom) range.ids = &it->second;
          ranges.push_back(range);
        }
        std::uint32_t h = p.head_relation;
        AffectedSink sink(*rels[h].data, p, find_removed ? from[h] : kLive, out[h]);
        executor->run(p, ranges, sink);
      }
    }
  };
  // New tuples of negated relations invalidate the derivations whose negation they match.
  for (auto& rv : st.rules)
    for (auto& nv : rv.negations) {
      auto it = gained.find(nv.relation);
      if (it == gained.end() || it->second.empty()) continue;
      const Plan& p = nv.lose;
      ranges.clear();
      for (std::uint32_t a : p.atom_relations)
        ranges.push_back({0, rels[a].data->id_end(), from.count(a) ? from[a] : kLive});
      ranges[static_cast<std::size_t>(p.delta_atom)] = {0, kNoTuple, kLive, &it->second};
      AffectedSink sink(*rels[p.head_relation].data, p, kLive, affected[p.head_relation]);
      executor->run(p, ranges, sink);
    }
  while (true) {
    derived_from(removed, true, false, affected);
    removed.clear();
    bool any = false;
    for (auto& [r, ids] : affected) {
      RelationState& rs = rels[r];
      std::sort(ids.begin(), ids.end());
      ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
      for (TupleId id : ids) {
        if (!rs.data->alive(id)) continue;
        const Value* v = rs.data->tuple(id);
        if (rs.base->contains(v)) continue;
        ++stats.checked;
        if (supported(index, r, v, rs.height[id], nullptr)) continue;
        ++stats.removed;
        rs.data->remove(id);
        removed[r].push_back(id);
        any = true;
      }
    }
    affected.clear();
    if (!any) break;
  }
  // Rederive: what was removed but still has a derivation comes back, with its id (so the strata
  // above see no change) and a new height; what it derives among the removed comes back in turn.
  std::map<std::uint32_t, std::vector<TupleId>> revived, next;
  auto revive_if_supported = [&](std::uint32_t r, TupleId id) {
    RelationState& rs = rels[r];
    const Value* v = rs.data->tuple(id);
    std::uint32_t h = 0;
    if (rs.data->alive(id) || rs.data->contains(v) || !supported(index, r, v, kLive, &h)) return;
    rs.data->revive(id);
    ++stats.revived;
    rs.height[id] = h;
    revived[r].push_back(id);
  };
  for (std::uint32_t r : s.relations) {
    const auto& log = rels[r].data->removal_log();
    for (std::uint32_t i = from[r]; i < log.size(); ++i) revive_if_supported(r, log[i]);
  }
  while (!revived.empty()) {
    next.clear();
    derived_from(revived, false, true, next);
    revived.clear();
    for (auto& [r, ids] : next) {
      std::sort(ids.begin(), ids.end());
      ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
      for (TupleId id : ids) revive_if_supported(r, id);
    }
  }
}

// Recomputes the stratum's relations aside and applies the difference: tuples that stay keep
// their ids (the heights of the new computation), the others are removed or appended.
void Engine::Impl::recompute_stratum(std::size_t index) {
  const Stratum& s = analysis.strata[index];
  StratumState& st = strata[index];
  std::vector<std::unique_ptr<Relation>> old;
  std::vector<std::vector<std::uint32_t>> old_heights;
  for (std::uint32_t r : s.relations) {
    RelationState& rs = rels[r];
    old.push_back(rs.data->empty_like());
    rs.data->swap_contents(*old.back());
    old_heights.emplace_back();
    old_heights.back().swap(rs.height);
    const Relation& b = *rs.base;
    for (TupleId id = 0; id < b.id_end(); ++id)
      if (b.alive(id) && rs.data->insert(b.tuple(id)) && heights) rs.height.push_back(0);
  }
  for (auto& [r, w] : st.positive_reads) w.seen = 0;
  run_constant_rules(st);
  run_semi_naive(st);
  for (std::size_t i = 0; i < s.relations.size(); ++i) {
    RelationState& rs = rels[s.relations[i]];
    Relation& fresh = *old[i];
    rs.data->swap_contents(fresh);  // data: the old tuples again; fresh: the new ones
    std::vector<std::uint32_t> fresh_heights;
    fresh_heights.swap(rs.height);
    rs.height.swap(old_heights[i]);
    Relation& data = *rs.data;
    for (TupleId id = 0; id < data.id_end(); ++id)
      if (data.alive(id) && !fresh.contains(data.tuple(id))) data.remove(id);
    for (TupleId id = 0; id < fresh.id_end(); ++id) {
      if (!fresh.alive(id)) continue;
      TupleId at;
      bool added = data.insert(fresh.tuple(id), &at);
      if (!heights) continue;
      if (added)
        rs.height.push_back(fresh_heights[id]);
      else
        rs.height[at] = fresh_heights[id];
    }
  }
}

void Engine::Impl::compile_negations(const Stratum& s, const Clause& clause, RuleVariants& rv) {
  for (std::size_t i = 0; i < clause.body.size(); ++i) {
    if (clause.body[i].kind != Literal::Kind::Negative) continue;
    NegationVariant nv;
    nv.relation = analysis.relation_index.at(clause.body[i].atom.relation);
    int position = 0;  // of the negated atom among the positive atoms, once positive
    for (std::size_t j = 0; j < i; ++j)
      if (clause.body[j].kind == Literal::Kind::Positive) ++position;
    // The other negations are left out of `lose`: they would be checked against the relations as
    // they are now, and a derivation that a new tuple invalidates must be found even if another
    // new tuple invalidates it too. (The affected tuples are checked for support anyway.)
    nv.lose_clause = std::make_shared<Clause>(clause);
    nv.lose_clause->body.clear();
    for (std::size_t j = 0; j < clause.body.size(); ++j) {
      if (j != i && clause.body[j].kind == Literal::Kind::Negative) continue;
      nv.lose_clause->body.push_back(clause.body[j]);
      if (j == i) nv.lose_clause->body.back().kind = Literal::Kind::Positive;
    }
    nv.lose = compiler->compile_rule(*nv.lose_clause, position);
    nv.gain_clause = std::make_shared<Clause>(clause);
    Literal positive = clause.body[i];
    positive.kind = Literal::Kind::Positive;
    nv.gain_clause->body.push_back(positive);
    int last = 0;
    for (const auto& l : nv.gain_clause->body)
      if (l.kind == Literal::Kind::Positive) ++last;
    nv.gain = compiler->compile_rule(*nv.gain_clause, last - 1);
    for (std::uint32_t r : nv.lose.atom_relations) nv.lose_same_stratum.push_back(is_own(s, r) ? 1 : 0);
    for (std::uint32_t r : nv.gain.atom_relations) nv.gain_same_stratum.push_back(is_own(s, r) ? 1 : 0);
    rv.negations.push_back(std::move(nv));
  }
}

void Engine::Impl::evaluate_stratum(std::size_t index) {
  const Stratum& s = analysis.strata[index];
  StratumState& st = strata[index];
  bool recompute = false, news = false, removals = false;
  // Negated relations' changes are handled incrementally; an aggregate's input changing
  // recomputes the stratum.
  std::map<std::uint32_t, std::vector<TupleId>> gained, lost;
  for (auto& [r, w] : st.other_reads) {
    const Relation& rel = *rels[r].data;
    bool aggregated = std::find(st.aggregated.begin(), st.aggregated.end(), r) != st.aggregated.end();
    if (aggregated || rel.generation() != w.generation) {
      if (net_change(rel, w)) recompute = true;
      continue;
    }
    net_changes(rel, w, &gained[r], &lost[r]);
    if (!gained[r].empty()) removals = true;
    if (!lost[r].empty()) news = true;
  }
  for (auto& [r, w] : st.positive_reads) {
    const Relation& rel = *rels[r].data;
    bool own = is_own(s, r);
    if (!own && rel.generation() != w.generation) recompute = true;
    if (rel.id_end() != w.seen) news = true;
    if (!own && rel.log_size() != w.log) removals = true;
  }
  for (std::uint32_t r : s.relations)
    if (!rels[r].retracted.empty()) removals = true;
  if (st.done_once && !recompute && !news && !removals) return;
  ++stats.strata_evaluated;
  double profile_start = profile ? Profile::now() : 0;
  if (profile && profile->strata.size() < analysis.strata.size()) profile->strata.resize(analysis.strata.size());
  // An equivalence relation cannot undo a union, a choice-domain relation cannot free a key: a
  // stratum that owns one is evaluated again from its input facts when anything is removed.
  bool filtered = false;
  for (std::uint32_t r : s.relations) filtered = filtered || rels[r].data->insert_filter() != nullptr;

  if (st.done_once && filtered && (recompute || removals)) {
    ++stats.strata_recomputed;
    rebuild_filtered(index);
  } else if (!st.done_once) {
    // The first time: the relations hold their input facts only (less those retracted).
    ++stats.strata_recomputed;
    for (std::uint32_t r : s.relations) {
      RelationState& rs = rels[r];
      for (TupleId id : rs.retracted)
        if (rs.data->alive(id) && !rs.base->contains(rs.data->tuple(id))) rs.data->remove(id);
    }
    for (auto& [r, w] : st.positive_reads) w = {rels[r].data->generation(), 0, 0};
    run_constant_rules(st);
    run_semi_naive(st);
  } else if (recompute) {
    ++stats.strata_recomputed;
    recompute_stratum(index);
  } else {
    if (removals) remove_unsupported(index, gained);
    derive_from_lost(st, lost);
    run_semi_naive(st);
  }
  auto seen_all = [&](std::map<std::uint32_t, Watermark>& reads) {
    for (auto& [r, w] : reads) {
      const Relation& rel = *rels[r].data;
      w = {rel.generation(), rel.id_end(), rel.log_size()};
    }
  };
  seen_all(st.positive_reads);
  seen_all(st.other_reads);
  for (std::uint32_t r : s.relations) rels[r].retracted.clear();
  st.done_once = true;
  if (profile) {
    profile->strata[index].seconds += Profile::now() - profile_start;
    ++profile->strata[index].evaluations;
  }
}

// A stratum that owns an equivalence or choice-domain relation, from its input facts again (see
// evaluate_stratum); its relations' stored tuples before are kept for the change list.
void Engine::Impl::rebuild_filtered(std::size_t index) {
  const Stratum& s = analysis.strata[index];
  StratumState& st = strata[index];
  for (std::uint32_t r : s.relations) {
    RelationState& rs = rels[r];
    Relation& d = *rs.data;
    std::vector<std::vector<Value>> before, inputs;
    for (TupleId id = 0; id < d.id_end(); ++id)
      if (d.alive(id)) before.emplace_back(d.tuple(id), d.tuple(id) + d.arity());
    // Input facts: the base relation's, or (a relation without rules) what is left of it.
    if (rs.base) {
      for (TupleId id = 0; id < rs.base->id_end(); ++id)
        if (rs.base->alive(id)) inputs.emplace_back(rs.base->tuple(id), rs.base->tuple(id) + d.arity());
    } else {
      inputs = before;
    }
    if (track_changes && !rs.snapshot) rs.snapshot = std::move(before);
    d.clear();
    rs.height.clear();
    for (const auto& t : inputs)
      if (d.insert(t.data()) && heights) rs.height.push_back(0);
  }
  for (auto& [r, w] : st.positive_reads) w = {rels[r].data->generation(), 0, 0};
  run_constant_rules(st);
  run_semi_naive(st);
}

void Engine::Impl::record_changes() {
  changes = {};
  for (std::uint32_t r = 0; r < rels.size(); ++r) {
    RelationState& rs = rels[r];
    const Relation& d = *rs.data;
    Changes::Entry e;
    e.relation = schema(r).name;
    if (rs.snapshot) {
      // Rebuilt (rebuild_filtered): the difference of the stored tuples.
      std::set<std::vector<Value>> before(rs.snapshot->begin(), rs.snapshot->end()), now;
      for (TupleId id = 0; id < d.id_end(); ++id)
        if (d.alive(id)) now.emplace(d.tuple(id), d.tuple(id) + d.arity());
      for (const auto& t : now)
        if (!before.count(t)) e.added.push_back(t);
      for (const auto& t : before)
        if (!now.count(t)) e.removed.push_back(t);
      rs.snapshot.reset();
      if (e.added.empty() && e.removed.empty()) continue;
      TupleLess less{schema(r).types, symbols};
      std::sort(e.added.begin(), e.added.end(), less);
      std::sort(e.removed.begin(), e.removed.end(), less);
      changes.relations.push_back(std::move(e));
      continue;
    }
    // Removed: present at the mark (an id below it, removed since) and not present now.
    const auto& log = d.removal_log();
    for (std::uint32_t i = rs.mark_log; i < log.size(); ++i) {
      if (log[i] >= rs.mark_end || !d.removal_current(i)) continue;
      const Value* t = d.tuple(log[i]);
      if (!d.contains(t)) e.removed.emplace_back(t, t + d.arity());
    }
    // Added: present now with an id past the mark, and not present at the mark.
    for (TupleId id = rs.mark_end; id < d.id_end(); ++id) {
      if (!d.alive(id)) continue;
      const Value* t = d.tuple(id);
      if (d.find_visible(t, rs.mark_log, rs.mark_end) == kNoTuple) e.added.emplace_back(t, t + d.arity());
    }
    if (e.added.empty() && e.removed.empty()) continue;
    TupleLess less{schema(r).types, symbols};
    std::sort(e.added.begin(), e.added.end(), less);
    std::sort(e.removed.begin(), e.removed.end(), less);
    changes.relations.push_back(std::move(e));
  }
}

// Tombstones cost memory and time in index chains: once they outnumber the tuples, drop them.
// Called when every stratum has read everything, so the watermarks move to the new ids.
void Engine::Impl::compact_relations() {
  constexpr TupleId kMinRemoved = 4096;
  for (std::uint32_t r = 0; r < rels.size(); ++r) {
    RelationState& rs = rels[r];
    if (rs.base && rs.base->removed_count() >= kMinRemoved && rs.base->removed_count() > rs.base->size())
      rs.base->compact();
    Relation& d = *rs.data;
    if (d.removed_count() < kMinRemoved || d.removed_count() <= d.size()) continue;
    std::vector<TupleId> kept;
    d.compact(&kept);
    if (!rs.height.empty()) {
      std::vector<std::uint32_t> heights(kept.size());
      for (std::size_t i = 0; i < kept.size(); ++i) heights[i] = rs.height[kept[i]];
      rs.height.swap(heights);
    }
    for (auto& st : strata)
      for (auto* reads : {&st.positive_reads, &st.other_reads}) {
        auto it = reads->find(r);
        if (it != reads->end()) it->second = {d.generation(), d.id_end(), d.log_size()};
      }
  }
}

void Engine::Impl::set_marks() {
  for (auto& rs : rels) {
    rs.mark_end = rs.data->id_end();
    rs.mark_log = rs.data->log_size();
  }
}

bool Engine::Impl::evaluate() {
  if (!prepared || loads != loads_at_prepare) {
    if (!prepare()) return false;
  }
  auto t0 = std::chrono::steady_clock::now();
  stats = {};
  for (std::size_t i = 0; i < strata.size(); ++i) evaluate_stratum(i);
  // Input facts of relations no rule reads (no stratum retracts those).
  for (auto& rs : rels) rs.retracted.clear();
  if (track_changes)
    record_changes();
  else
    changes = {};
  compact_relations();
  for (auto& rs : rels) rs.data->settle_indexes();
  set_marks();
  evaluated = true;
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
    if (!parse_typed_value(fields[i], s.types[i], s.type_names[i], record_types, symbols, tuple[i], &why)) {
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
  if (s.base) {
    // Derived tuples stay visible until evaluate() finds which lost their support.
    s.base->remove(s.base->find(t.data()));
    s.retracted.push_back(s.data->find(t.data()));
  } else {
    s.data->remove(s.data->find(t.data()));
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
              const std::vector<RelationState>& rels, const std::vector<char>& same_stratum)
      : plan_(plan), target_(target), height_(height), rels_(rels), same_stratum_(same_stratum) {}
  bool emit(Executor& ex) override {
    for (std::size_t i = 0; i < plan_.head.size(); ++i) {
      Value v;
      if (!ex.eval(plan_.head[i], v) || v != target_[i]) return true;
    }
    // Only derivations from lower tuples of the stratum: the explanation cannot go round a cycle.
    std::uint32_t h = body_height(ex, plan_, same_stratum_, rels_);
    const auto& m = ex.matched();
    if (h >= height_) return true;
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
  const std::vector<char>& same_stratum_;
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
    for (auto r : p.atom_relations) ranges.push_back({0, rels[r].data->id_end()});
    std::vector<char> same_stratum;
    for (auto r : p.atom_relations) same_stratum.push_back(analysis.stratum_of[r] == si ? 1 : 0);
    ExplainSink sink(p, t, height, rels, same_stratum);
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

// Heights are always recorded (incremental updates need them too): nothing to evaluate again.
void Engine::set_heights(bool on) { impl_->heights = on; }
void Engine::set_jobs(unsigned jobs) { impl_->jobs = std::max(1u, jobs); }
void Engine::set_concurrent_insertion_bytes(std::size_t bytes) { impl_->out_of_cache_bytes = bytes; }

bool Engine::Impl::need_heights() {
  if (heights) return true;
  heights = true;
  if (!evaluated) return true;
  // The stored tuples as the last evaluation left them: the next change list is the difference
  // from them (record_changes), whatever the evaluation below does.
  std::vector<std::vector<std::vector<Value>>> before(rels.size());
  if (track_changes)
    for (std::size_t r = 0; r < rels.size(); ++r) {
      const Relation& d = *rels[r].data;
      for (TupleId id = 0; id < std::min(d.id_end(), rels[r].mark_end); ++id)
        if (d.alive(id)) before[r].emplace_back(d.tuple(id), d.tuple(id) + d.arity());
    }
  // Facts asserted with an origin keep it; the program's own facts get theirs from prepare().
  auto origins = fact_origin;
  if (!prepare()) return false;
  for (auto& entry : origins) fact_origin.insert(std::move(entry));
  if (!evaluate_quietly()) return false;
  if (track_changes)
    for (std::size_t r = 0; r < rels.size(); ++r) rels[r].snapshot = std::move(before[r]);
  return true;
}

bool Engine::Impl::evaluate_quietly() {
  Changes kept_changes = changes;
  EvaluationStats kept_stats = stats;
  bool track = track_changes;
  track_changes = false;
  bool ok = evaluate();
  track_changes = track;
  changes = std::move(kept_changes);
  stats = kept_stats;
  return ok;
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
    // The output file: `filename=` or `default_name`, relative to the output folder.
    auto open_file = [&](const std::string& default_name, std::ofstream& file) {
      const std::string* given = d.param("filename");
      fs::path name = given ? *given : default_name;
      fs::path path = name.is_absolute() ? name : fs::path(m.output_dir) / name;
      std::error_code ec;
      if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
      file.open(path);
      if (file) return true;
      m.diag.error(d.location, "cannot write output file '" + path.string() + "' for relation '" + s.name + "'");
      ok = false;
      return false;
    };
    if (io && (*io == "json" || *io == "jsonfile") && m.output_dir != "-") {
      // As Soufflé: IO=json writes to standard output, IO=jsonfile to a file (default NAME.json).
      JsonFormat format = d.param("format") && *d.param("format") == "object" ? JsonFormat::Object : JsonFormat::List;
      if (*io == "json") {
        json_write_tuples(out, rows, m.columns(r), m.record_types, m.symbols, format);
        continue;
      }
      std::ofstream file;
      if (open_file(s.name + ".json", file))
        json_write_tuples(file, rows, m.columns(r), m.record_types, m.symbols, format);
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
    std::ofstream file;
    if (open_file(s.name + ".csv", file)) write(file);
  }
  return ok;
}

bool Engine::add_fact(const std::string& atom_text) {
  if (!impl_->need_heights()) return false;
  if (!impl_->prepared && !impl_->prepare()) return false;
  std::uint32_t rel;
  auto t = impl_->ground_atom(atom_text, rel, false, nullptr);
  return t && impl_->add(rel, *t);
}

bool Engine::add_fact(const std::string& relation, const std::vector<std::string>& fields, const std::string& origin) {
  if (!impl_->need_heights()) return false;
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
  if (!impl_->need_heights()) return false;
  if (!impl_->prepared && !impl_->prepare()) return false;
  std::uint32_t rel;
  auto t = impl_->ground_atom(atom_text, rel, false, nullptr);
  return t && impl_->retract(rel, *t, atom_text);
}

bool Engine::retract_fact(const std::string& relation, const std::vector<std::string>& fields) {
  if (!impl_->need_heights()) return false;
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
  for (auto r : p.atom_relations) ranges.push_back({0, m.rels[r].data->id_end()});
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
  // Recording heights may mean evaluating again, and pending updates are evaluated: neither
  // changes the change list of the user's last evaluate().
  if (!m.need_heights() || !m.evaluate_quietly()) return std::nullopt;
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
