// Tuple storage of one relation: append-only chunks of fixed-width tuples with dense ids, a hash
// set over whole tuples for deduplication, and hash indexes over column subsets for joins.
//
// Ids grow in insertion order, so the tuples that one round of semi-naive evaluation added are an
// id range: delta relations are ranges, never copies. Index chains are kept newest-first, so a
// lookup restricted to an id range skips what is too new and stops at what is too old.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "reasoner/value.h"

namespace restock::reasoner {

using TupleId = std::uint32_t;
constexpr TupleId kNoTuple = 0xffffffffu;

/// A hash index over some columns of a relation. Each distinct key has a slot holding the newest
/// tuple with that key; `next` links each tuple to the previous one with the same key.
class ColumnIndex {
 public:
  ColumnIndex(std::vector<std::uint32_t> columns) : columns_(std::move(columns)) {}
  const std::vector<std::uint32_t>& columns() const { return columns_; }

 private:
  friend class Relation;
  std::vector<std::uint32_t> columns_;
  std::vector<TupleId> slots_;  // kNoTuple = empty
  std::vector<TupleId> next_;   // per tuple
  std::size_t keys_ = 0;
};

/// Decides which new tuples a relation admits, for relations whose meaning is more than a set of
/// tuples: an equivalence relation (eqrel.h) stores only the tuples that join two classes, a
/// choice-domain relation only the first tuple per key. Called for tuples not yet stored.
class InsertFilter {
 public:
  virtual ~InsertFilter() = default;
  virtual bool admit(const Value* tuple) = 0;
  /// The relation was cleared.
  virtual void reset() = 0;
  virtual std::size_t memory_bytes() const = 0;
};

class Relation {
 public:
  Relation(std::string name, std::uint32_t arity);
  Relation(const Relation&) = delete;
  Relation& operator=(const Relation&) = delete;

  const std::string& name() const { return name_; }
  std::uint32_t arity() const { return arity_; }
  TupleId size() const { return size_; }
  bool empty() const { return size_ == 0; }

  const Value* tuple(TupleId id) const {
    return chunks_[id >> kChunkBits].get() + static_cast<std::size_t>(id & kChunkMask) * width_;
  }

  /// Inserts unless present. Returns true when new; `id` receives the tuple's id either way.
  bool insert(const Value* values, TupleId* id = nullptr);
  /// The id of the tuple, or kNoTuple.
  TupleId find(const Value* values) const;
  bool contains(const Value* values) const { return find(values) != kNoTuple; }

  /// The index over `columns` (ascending), built on first request and maintained from then on.
  std::uint32_t index_for(const std::vector<std::uint32_t>& columns);
  const ColumnIndex& index(std::uint32_t i) const { return *indexes_[i]; }
  std::size_t index_count() const { return indexes_.size(); }

  /// Newest tuple whose indexed columns equal `key` (one value per indexed column), or kNoTuple.
  TupleId lookup(std::uint32_t index, const Value* key) const;
  /// The next older tuple with the same key as `id` in that index, or kNoTuple.
  TupleId next_in_chain(std::uint32_t index, TupleId id) const { return indexes_[index]->next_[id]; }

  /// Removes every tuple; indexes stay declared. Increments generation().
  void clear();
  /// Keeps the tuples for which keep(tuple) is true, in their order; renumbers ids and rebuilds
  /// indexes. Increments generation().
  template <typename Keep>
  void filter(Keep keep);
  /// Changes whenever ids are invalidated (clear, filter): range bookkeeping restarts then.
  std::uint64_t generation() const { return generation_; }

  /// Bytes held by the storage and its indexes (for statistics).
  std::size_t memory_bytes() const;

  /// Makes insert() ask `filter` first (see InsertFilter); the relation owns it.
  void set_insert_filter(std::unique_ptr<InsertFilter> filter) { filter_ = std::move(filter); }
  InsertFilter* insert_filter() const { return filter_.get(); }

 private:
  static constexpr std::uint32_t kChunkBits = 14;
  static constexpr std::uint32_t kChunkMask = (1u << kChunkBits) - 1;

  std::uint64_t hash_tuple(const Value* v) const;
  bool same_tuple(const Value* a, const Value* b) const;
  std::uint64_t hash_key(const ColumnIndex& ix, const Value* key) const;
  bool key_matches(const ColumnIndex& ix, TupleId id, const Value* key) const;
  void grow_set();
  void add_to_index(ColumnIndex& ix, TupleId id);
  void grow_index(ColumnIndex& ix);
  Value* append(const Value* values);

  std::string name_;
  std::uint32_t arity_;
  std::uint32_t width_;  // max(arity, 1)
  TupleId size_ = 0;
  std::vector<std::unique_ptr<Value[]>> chunks_;
  std::vector<TupleId> set_;  // open addressing over whole tuples; kNoTuple = empty
  std::vector<std::unique_ptr<ColumnIndex>> indexes_;
  std::uint64_t generation_ = 0;
  std::unique_ptr<InsertFilter> filter_;
};

template <typename Keep>
void Relation::filter(Keep keep) {
  std::vector<Value> kept;
  TupleId n = 0;
  for (TupleId id = 0; id < size_; ++id) {
    const Value* t = tuple(id);
    if (keep(t)) {
      kept.insert(kept.end(), t, t + arity_);
      ++n;
    }
  }
  clear();
  for (TupleId i = 0; i < n; ++i) insert(kept.data() + static_cast<std::size_t>(i) * arity_);
}

}  // namespace restock::reasoner
