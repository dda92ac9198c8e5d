// Tuple storage of one relation: append-only chunks of fixed-width tuples with dense ids, a hash
// set over whole tuples for deduplication, and hash indexes over column subsets for joins.
//
// A prefix of the ids can be sealed (seal()): its tuples are then grouped by hash bucket and found
// through a directory of buckets (an id range per bucket) instead of the set, so they are stored
// once, with no slots to spare. Only the tuples after the sealed prefix are in the set; a seal
// merges them into the prefix, which permutes the ids below its limit.
//
// Ids grow in insertion order, so the tuples that one round of semi-naive evaluation added are an
// id range: delta relations are ranges, never copies. Index chains are kept newest-first, so a
// lookup restricted to an id range skips what is too new and stops at what is too old.
//
// Removal leaves a tombstone: the tuple keeps its id and its values (so a deletion can still be
// joined against), is marked with its position in the removal log, and is skipped by readers of
// the current state. A reader that remembers the log's length sees the relation as it was then
// (every tuple whose removal came later is still visible to it). compact() drops the tombstones.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "reasoner/value.h"

namespace restock::reasoner {

using TupleId = std::uint32_t;
constexpr TupleId kNoTuple = 0xffffffffu;
/// A visibility threshold that admits only tuples not removed (see Relation::visible).
constexpr std::uint32_t kLive = 0xffffffffu;

/// A hash index over some columns of a relation, in two parts.
///
/// The packed part holds the tuples with ids below `packed_end_`, grouped by key in one array
/// (ascending ids within a group), behind a hash table of its own: a lookup walks a group as
/// consecutive memory, and the tuples it names can be loaded ahead. Tuples inserted later go to
/// the linked part: each key's slot holds its newest tuple and `next_` links each tuple to the
/// previous one with the same key, down to the packed part. Relation::settle_indexes() packs the
/// whole index again once the linked part outgrows the packed one (amortised O(1) per tuple);
/// the packed part changes only then, never during a walk.
///
/// An index is built (packed) on its first lookup, not when it is declared: plans declare the
/// indexes of every variant they might run (the incremental ones too), and an index no lookup
/// reads costs neither memory nor insertion time.
class ColumnIndex {
 public:
  ColumnIndex(std::vector<std::uint32_t> columns) : columns_(std::move(columns)) {}
  const std::vector<std::uint32_t>& columns() const { return columns_; }
  bool built() const { return built_; }

 private:
  friend class Relation;
  friend class KeyWalk;
  std::vector<std::uint32_t> columns_;
  // Packed part.
  TupleId packed_end_ = 0;
  std::vector<TupleId> packed_;             // ids, grouped by key
  std::vector<TupleId> group_start_;        // per group, its first position in packed_; one more at the end
  std::vector<std::uint32_t> group_slots_;  // open addressing over the groups' keys; kNoTuple = empty
  // Linked part.
  std::vector<TupleId> slots_;  // per key, its newest tuple; kNoTuple = empty
  std::vector<TupleId> next_;   // per tuple from packed_end_ on
  std::size_t keys_ = 0;        // keys in the linked part
  bool built_ = false;
};

/// The tuples with one key in an index, newest first, removed ones included (readers check
/// Relation::visible). Valid while the index is not packed again (see ColumnIndex).
class KeyWalk {
 public:
  bool done() const { return id_ == kNoTuple; }
  TupleId id() const { return id_; }
  void advance() {
    if (linked_) {
      TupleId next = ix_->next_[id_ - ix_->packed_end_];
      if (next != kNoTuple) {
        id_ = next;
        return;
      }
      linked_ = false;
    }
    id_ = group_pos_ > group_begin_ ? *--group_pos_ : kNoTuple;
  }
  /// A tuple a few steps ahead of this one (or kNoTuple), to load before it is reached.
  TupleId ahead() const {
    if (linked_) return ix_->next_[id_ - ix_->packed_end_];
    return group_pos_ - group_begin_ >= kAhead ? group_pos_[-kAhead] : kNoTuple;
  }

 private:
  friend class Relation;
  static constexpr std::ptrdiff_t kAhead = 6;
  const ColumnIndex* ix_ = nullptr;
  TupleId id_ = kNoTuple;
  bool linked_ = false;
  const TupleId* group_begin_ = nullptr;
  const TupleId* group_pos_ = nullptr;  // at id_ once in the packed group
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
  /// Tuples present (not removed).
  TupleId size() const { return live_; }
  bool empty() const { return live_ == 0; }
  /// One past the largest id: ids run from 0 to id_end(), removed ones included.
  TupleId id_end() const { return size_; }

  const Value* tuple(TupleId id) const {
    return chunks_[id >> kChunkBits].get() + static_cast<std::size_t>(id & kChunkMask) * width_;
  }

  /// Inserts unless present. Returns true when new; `id` receives the tuple's id either way. A
  /// tuple inserted again after its removal gets a new id.
  bool insert(const Value* values, TupleId* id = nullptr);
  /// Inserts `n` tuples stored one after another (arity values each), in order, as insert()
  /// would; `fresh[i]` (if given) says whether tuple i was new. Several tuples' memory accesses
  /// are in flight at once, which pays when the set is larger than the caches. Returns how many
  /// were new.
  std::size_t insert_batch(const Value* tuples, std::size_t n, bool* fresh = nullptr);
  /// Insertion from several threads at once, while they also find(): a semi-naive round split
  /// between threads inserts what it derives as it goes. open_concurrent() makes room for as
  /// many tuples as the set holds under its load limit; threads then call insert_concurrent(),
  /// each with a block of ids of its own; close_concurrent() takes every thread's block back, closes the gaps the
  /// blocks left in the ids and adds the new tuples to the built indexes. New tuples get ids in no fixed order. Not
  /// with an insert filter; nothing but find() and insert_concurrent() in between.
  struct IdBlock {
    TupleId next = 0;  // the id the next new tuple takes
    TupleId end = 0;
  };
  void open_concurrent();
  enum class Added { New, Present, Full };
  /// Inserts unless present. Full: the room is used up (see grow_concurrent), nothing happened.
  Added insert_concurrent(const Value* values, IdBlock& block);
  /// More room (the set doubles); only while no thread inserts or finds.
  void grow_concurrent();
  /// Every thread's block. `moved` (if given) receives, for each tuple whose id changed to close
  /// a gap, its (old id, new id).
  void close_concurrent(const std::vector<IdBlock>& blocks, std::vector<std::pair<TupleId, TupleId>>* moved = nullptr);
  /// find() for `n` tuples stored one after another, with their accesses overlapping as in
  /// insert_batch(); `ids[i]` receives tuple i's id or kNoTuple.
  void find_batch(const Value* tuples, std::size_t n, TupleId* ids) const;
  /// The id of the tuple, or kNoTuple (removed tuples are not found).
  TupleId find(const Value* values) const;
  bool contains(const Value* values) const { return find(values) != kNoTuple; }
  /// The id of a copy of the tuple visible from `from` (see visible()) with an id below
  /// `id_limit`, or kNoTuple.
  TupleId find_visible(const Value* values, std::uint32_t from, TupleId id_limit = kNoTuple) const;

  /// Removes the tuple `id` (present): appends it to the removal log and leaves a tombstone.
  void remove(TupleId id);
  /// Makes a removed tuple present again, with its id (its log entry stays, no longer current).
  /// The caller makes sure no present tuple has the same values.
  void revive(TupleId id);
  bool alive(TupleId id) const { return death_.empty() || death_[id] == kLive; }
  /// Whether log entry `i` is its tuple's removal now (not revived since, nor removed again later).
  bool removal_current(std::uint32_t i) const { return death_[removed_[i]] == i; }
  /// Whether tuple `id` is visible to a reader that has seen `from` entries of the removal log:
  /// present, or removed at log position `from` or later. `from` = kLive: present only.
  bool visible(TupleId id, std::uint32_t from) const { return death_.empty() || death_[id] >= from; }
  /// The removal log: ids in the order they were removed.
  const std::vector<TupleId>& removal_log() const { return removed_; }
  std::uint32_t log_size() const { return static_cast<std::uint32_t>(removed_.size()); }
  /// Tuples removed and not yet compacted away.
  TupleId removed_count() const { return size_ - live_; }
  /// Drops the removed tuples: renumbers ids (the old id of each kept tuple, in order, goes to
  /// `kept` if given), rebuilds the set and the indexes, empties the log. Increments generation().
  void compact(std::vector<TupleId>* kept = nullptr);
  /// Seals the ids below `limit` (see the top of this file): the ids below it are permuted among
  /// themselves (the tuples below it stay the same set), the ids from `limit` on keep theirs,
  /// built indexes are packed again. Not while a tuple is removed (the removal log and the marks
  /// are by id), nor with an insert filter. Invalidates walks and ids below `limit`; generation()
  /// stays.
  void seal(TupleId limit);
  /// Whether a seal up to `limit` is allowed and pays, in place of a growth of the set: the set
  /// could not take `next` more tuples (what the next round is expected to add), the tuples to
  /// seal are at least kMinSeal and 1/kSealRatio of the prefix, and those from `limit` on at most
  /// 1/kSealRatio of the tuples below it.
  bool seal_due(TupleId limit, std::size_t next) const;
  /// One past the sealed prefix.
  TupleId sealed_end() const { return sealed_; }
  static constexpr TupleId kMinSeal = 4096;
  static constexpr TupleId kSealRatio = 8;

  /// Exchanges the tuples (and indexes, removal log) with `other`, which must have the same arity
  /// and the same indexes declared in the same order; generation() stays with each object.
  void swap_contents(Relation& other);
  /// An empty relation with the same name, arity and indexes.
  std::unique_ptr<Relation> empty_like() const;

  /// The index over `columns` (ascending): declared here, built on its first lookup and
  /// maintained from then on.
  std::uint32_t index_for(const std::vector<std::uint32_t>& columns);
  const ColumnIndex& index(std::uint32_t i) const { return *indexes_[i]; }
  /// Builds a declared index now if no lookup has (before threads look it up at once).
  void build_index_now(std::uint32_t i) const {
    if (!indexes_[i]->built_) build_index(*indexes_[i]);
  }
  std::size_t index_count() const { return indexes_.size(); }

  /// The tuples whose indexed columns equal `key` (one value per indexed column), newest first.
  /// Removed tuples stay in the index: readers check visible().
  KeyWalk walk(std::uint32_t index, const Value* key) const;
  /// The newest tuple with that key, or kNoTuple.
  TupleId lookup(std::uint32_t index, const Value* key) const { return walk(index, key).id(); }
  /// Whether a present tuple has these values in the index's columns.
  bool any_with_key(std::uint32_t index, const Value* key) const;
  /// Starts loading what a walk reads of tuple `id` (kNoTuple: nothing): its values and its
  /// removal mark.
  void prefetch(TupleId id) const {
    if (id == kNoTuple) return;
    __builtin_prefetch(tuple(id));
    if (!death_.empty()) __builtin_prefetch(&death_[id]);
  }
  /// Packs every built index whose linked part has outgrown its packed part (see ColumnIndex).
  /// Invalidates walks: call it where none is under way (between rule runs).
  void settle_indexes();

  /// Removes every tuple; indexes stay declared. Increments generation().
  void clear();
  /// Keeps the tuples for which keep(tuple) is true, in their order; renumbers ids and rebuilds
  /// indexes. Increments generation().
  template <typename Keep>
  void filter(Keep keep);
  /// Changes whenever ids are invalidated (clear, filter, compact): range bookkeeping restarts then.
  std::uint64_t generation() const { return generation_; }

  /// Bytes held by the storage and its indexes (for statistics).
  std::size_t memory_bytes() const;

  /// Makes insert() ask `filter` first (see InsertFilter); the relation owns it.
  void set_insert_filter(std::unique_ptr<InsertFilter> filter) { filter_ = std::move(filter); }
  InsertFilter* insert_filter() const { return filter_.get(); }

 private:
  static constexpr std::uint32_t kChunkBits = 14;
  static constexpr std::uint32_t kChunkMask = (1u << kChunkBits) - 1;

  static constexpr std::size_t kGroup = 32;  // tuples whose accesses a batch overlaps
  std::uint64_t hash_tuple(const Value* v) const;
  /// A batch's first step for a group: each tuple's hash; its set slot and its bucket of the
  /// sealed prefix are requested. The second: the tuples these name (the slot's, the bucket's
  /// first) are requested.
  void request_slots(const Value* group, std::size_t count, std::uint64_t* hashes) const;
  void request_tuples(std::size_t count, const std::uint64_t* hashes) const;
  /// Calls each(i, tuple i, its hash) for the n tuples in order, their accesses requested ahead.
  template <typename Each>
  void for_batch(const Value* tuples, std::size_t n, Each each) const;
  TupleId find_hashed(const Value* values, std::uint64_t hash, std::uint32_t from, TupleId id_limit) const;
  /// find_hashed() in the sealed prefix only.
  TupleId find_sealed(const Value* values, std::uint64_t hash, std::uint32_t from, TupleId id_limit) const;
  /// The first entry of the directory's bucket of `hash`.
  const TupleId* bucket_of(std::uint64_t hash) const { return &buckets_[hash >> bucket_shift_]; }
  /// seal()'s two ways: the tuples [sealed_, limit) merged into the prefix by bucket (shift: see
  /// bucket_shift_), through a copy of them; or the whole of [0, limit) grouped by bucket in place
  /// (returns the directory), when the prefix is the smaller part.
  void merge_sealed(TupleId limit, std::uint32_t shift);
  std::vector<TupleId> group_in_place(TupleId limit, std::uint32_t shift);
  /// Groups the tuples [begin, end) in place by `bits` bits of their hash from `shift` up; start[g]
  /// receives where group g begins (2^bits + 1 entries, the last `end`); `next` is scratch.
  void group_by_bits(TupleId begin, TupleId end, std::uint32_t shift, std::uint32_t bits, TupleId* start,
                     std::vector<TupleId>& next);
  /// Moves the tuples [lo, hi) to [lo + by, hi + by) (the ranges may overlap).
  void move_up(TupleId lo, TupleId hi, TupleId by);
  /// Writes `count` tuples stored one after another at ids from `id` on.
  void write_at(TupleId id, const Value* values, TupleId count);
  /// A new set of `capacity` slots (a power of two), filled from the ids after the sealed prefix.
  void fill_set(std::size_t capacity);
  bool insert_hashed(const Value* values, std::uint64_t hash, TupleId* id_out);
  void reserve_set(std::size_t tuples);
  void build_index(ColumnIndex& ix) const;
  bool same_tuple(const Value* a, const Value* b) const;
  std::uint64_t hash_key(const ColumnIndex& ix, const Value* key) const;
  bool key_matches(const ColumnIndex& ix, TupleId id, const Value* key) const;
  std::uint64_t hash_tuple_key(const ColumnIndex& ix, const Value* tuple) const;
  bool same_key(const ColumnIndex& ix, const Value* a, const Value* b) const;
  void grow_set();
  void reserve_room();
  void add_to_index(ColumnIndex& ix, TupleId id) const;
  void grow_index(ColumnIndex& ix) const;
  void pack_index(ColumnIndex& ix) const;
  Value* append(const Value* values);
  Value* slot_of(TupleId id) {
    return chunks_[id >> kChunkBits].get() + static_cast<std::size_t>(id & kChunkMask) * width_;
  }

  std::string name_;
  std::uint32_t arity_;
  std::uint32_t width_;  // max(arity, 1)
  TupleId size_ = 0;     // ids handed out
  TupleId live_ = 0;     // of those, not removed
  // Between open_concurrent() and close_concurrent(): the first id not yet given to a block, and
  // the number of tuples the set has room for.
  TupleId claimed_ = 0;
  TupleId room_end_ = 0;
  std::vector<std::unique_ptr<Value[]>> chunks_;
  std::vector<std::uint32_t> death_;  // per id: its position in removed_, or kLive; empty: none removed
  std::vector<TupleId> removed_;
  std::vector<TupleId> set_;  // open addressing over the tuples after the sealed prefix; kNoTuple = empty
  // The sealed prefix [0, sealed_), grouped by bucket: bucket b (the hash's top 64 - bucket_shift_
  // bits) holds the ids [buckets_[b], buckets_[b + 1]), in no order among themselves.
  TupleId sealed_ = 0;
  std::vector<TupleId> buckets_;
  std::uint32_t bucket_shift_ = 63;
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
    if (alive(id) && keep(t)) {
      kept.insert(kept.end(), t, t + arity_);
      ++n;
    }
  }
  clear();
  for (TupleId i = 0; i < n; ++i) insert(kept.data() + static_cast<std::size_t>(i) * arity_);
}

}  // namespace restock::reasoner
