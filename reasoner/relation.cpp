#include "reasoner/relation.h"

#include <algorithm>
#include <cstring>

namespace restock::reasoner {

namespace {

inline std::uint64_t mix(std::uint64_t h) {
  h ^= h >> 33;
  h *= 0xff51afd7ed558ccdULL;
  h ^= h >> 33;
  h *= 0xc4ceb9fe1a85ec53ULL;
  h ^= h >> 33;
  return h;
}

inline std::uint64_t combine(std::uint64_t h, Value v) {
  return (h ^ v) * 0x9E3779B97F4A7C15ULL + 0x632BE59BD9B4E019ULL;
}

// Puts `id` in the first empty slot from `pos` on (a table being filled, no equal entry in it).
inline void put_id(std::vector<TupleId>& table, std::size_t pos, TupleId id) {
  const std::size_t mask = table.size() - 1;
  while (table[pos & mask] != kNoTuple) ++pos;
  table[pos & mask] = id;
}

// jemalloc's, when the program is linked with it (the restock binary is): it keeps freed pages for
// seconds before giving them back, so a seal's buffers, freed, would stay resident.
extern "C" int mallctl(const char* name, void* old, std::size_t* old_size, void* value, std::size_t size)
    __attribute__((weak));

void give_back_freed_pages() {
  if (mallctl) mallctl("arena.4096.purge", nullptr, nullptr, nullptr, 0);  // 4096: every arena
}

}  // namespace

Relation::Relation(std::string name, std::uint32_t arity)
    : name_(std::move(name)), arity_(arity), width_(arity == 0 ? 1 : arity) {}

std::uint64_t Relation::hash_tuple(const Value* v) const {
  std::uint64_t h = 0x1234567;
  for (std::uint32_t i = 0; i < arity_; ++i) h = combine(h, v[i]);
  return mix(h);
}

std::uint64_t Relation::hash_key(const ColumnIndex& ix, const Value* key) const {
  std::uint64_t h = 0x7654321;
  for (std::size_t i = 0; i < ix.columns_.size(); ++i) h = combine(h, key[i]);
  return mix(h);
}

std::uint64_t Relation::hash_tuple_key(const ColumnIndex& ix, const Value* t) const {
  std::uint64_t h = 0x7654321;
  for (std::uint32_t c : ix.columns_) h = combine(h, t[c]);
  return mix(h);
}

bool Relation::same_key(const ColumnIndex& ix, const Value* a, const Value* b) const {
  for (std::uint32_t c : ix.columns_)
    if (a[c] != b[c]) return false;
  return true;
}

bool Relation::key_matches(const ColumnIndex& ix, TupleId id, const Value* key) const {
  const Value* t = tuple(id);
  for (std::size_t i = 0; i < ix.columns_.size(); ++i)
    if (t[ix.columns_[i]] != key[i]) return false;
  return true;
}

bool Relation::same_tuple(const Value* a, const Value* b) const {
  for (std::uint32_t i = 0; i < arity_; ++i)
    if (a[i] != b[i]) return false;
  return true;
}

TupleId Relation::find(const Value* values) const { return find_visible(values, kLive); }

TupleId Relation::find_visible(const Value* values, std::uint32_t from, TupleId id_limit) const {
  if (set_.empty() && sealed_ == 0) return kNoTuple;
  return find_hashed(values, hash_tuple(values), from, id_limit);
}

TupleId Relation::find_sealed(const Value* values, std::uint64_t hash, std::uint32_t from, TupleId id_limit) const {
  if (sealed_ == 0) return kNoTuple;
  const TupleId* bucket = bucket_of(hash);
  const TupleId end = std::min(bucket[1], id_limit);
  for (TupleId id = bucket[0]; id < end; ++id)
    if (same_tuple(tuple(id), values) && visible(id, from)) return id;
  return kNoTuple;
}

TupleId Relation::find_hashed(const Value* values, std::uint64_t hash, std::uint32_t from, TupleId id_limit) const {
  const TupleId sealed = find_sealed(values, hash, from, id_limit);
  if (sealed != kNoTuple || set_.empty()) return sealed;
  std::size_t mask = set_.size() - 1;
  std::size_t pos = hash & mask;
  while (true) {
    // An acquire load: during a concurrent round another thread may claim the slot, its tuple
    // written before.
    TupleId id = __atomic_load_n(&set_[pos], __ATOMIC_ACQUIRE);
    if (id == kNoTuple) return kNoTuple;
    // Removed copies stay in the set (they can still be found as of an older log position), so
    // one tuple may occur several times: at most one of them present.
    if (id < id_limit && same_tuple(tuple(id), values) && visible(id, from)) return id;
    pos = (pos + 1) & mask;
  }
}

void Relation::remove(TupleId id) {
  if (death_.empty()) death_.assign(chunks_.size() << kChunkBits, kLive);
  death_[id] = static_cast<std::uint32_t>(removed_.size());
  removed_.push_back(id);
  --live_;
}

Value* Relation::append(const Value* values) {
  if ((size_ >> kChunkBits) >= chunks_.size())
    chunks_.emplace_back(new Value[static_cast<std::size_t>(width_) << kChunkBits]);
  if (!death_.empty() && death_.size() < (chunks_.size() << kChunkBits))
    death_.resize(chunks_.size() << kChunkBits, kLive);
  Value* slot = chunks_[size_ >> kChunkBits].get() + static_cast<std::size_t>(size_ & kChunkMask) * width_;
  for (std::uint32_t i = 0; i < arity_; ++i) slot[i] = values[i];
  if (arity_ == 0) slot[0] = 0;
  return slot;
}

void Relation::grow_set() { fill_set(set_.empty() ? 16 : set_.size() * 2); }

void Relation::fill_set(std::size_t capacity) {
  // The new table is filled from the tuples, not from the old one: freeing that first keeps the
  // two off the peak together.
  std::vector<TupleId>().swap(set_);
  std::vector<TupleId> fresh(capacity, kNoTuple);
  std::size_t mask = capacity - 1;
  // Tuples are read in id order; their slots are prefetched a group ahead of the writes.
  constexpr TupleId kAhead = 16;
  std::size_t positions[kAhead];
  for (TupleId start = sealed_; start < size_; start += kAhead) {
    const TupleId count = std::min(kAhead, size_ - start);
    for (TupleId i = 0; i < count; ++i) {
      positions[i] = hash_tuple(tuple(start + i)) & mask;
      __builtin_prefetch(&fresh[positions[i]], 1);
    }
    for (TupleId i = 0; i < count; ++i) put_id(fresh, positions[i], start + i);
  }
  set_.swap(fresh);
}

void Relation::reserve_set(std::size_t tuples) {
  // Keep the load factor under 3/4; the set holds the tuples after the sealed prefix.
  const std::size_t held = tuples - sealed_;
  if (set_.empty() || held * 4 > set_.size() * 3) {
    std::size_t capacity = std::max<std::size_t>(16, set_.size());
    while (held * 4 > capacity * 3) capacity *= 2;
    fill_set(capacity);
  }
}

void Relation::move_up(TupleId lo, TupleId hi, TupleId by) {
  // From the top down, in runs that cross no chunk boundary on either side.
  while (hi > lo) {
    const TupleId src_chunk = (hi - 1) & ~kChunkMask, dst_chunk = (hi - 1 + by) & ~kChunkMask;
    const TupleId begin = std::max({lo, src_chunk, dst_chunk > by ? dst_chunk - by : 0});
    std::memmove(slot_of(begin + by), tuple(begin), static_cast<std::size_t>(hi - begin) * width_ * sizeof(Value));
    hi = begin;
  }
}

void Relation::write_at(TupleId id, const Value* values, TupleId count) {
  while (count > 0) {
    const TupleId run = std::min(count, kChunkMask + 1 - (id & kChunkMask));
    std::memcpy(slot_of(id), values, static_cast<std::size_t>(run) * width_ * sizeof(Value));
    id += run;
    values += static_cast<std::size_t>(run) * width_;
    count -= run;
  }
}

bool Relation::seal_due(TupleId limit, std::size_t next) const {
  limit = std::min(limit, size_);
  if (limit <= sealed_ || !death_.empty() || filter_ || room_end_ != 0) return false;
  // A seal takes the place of a growth of the set: it is due when the set could not take the next
  // round's tuples, the tuples to seal are many against the prefix, and those that stay in the set
  // (from `limit` on) are few against what is sealed (when rounds derive as much as is stored, the
  // set must hold the next round's tuples anyway).
  const TupleId added = limit - sealed_, tail = size_ - limit;
  const bool full = (static_cast<std::size_t>(size_ - sealed_) + next) * 4 > set_.size() * 3;
  return full && added >= std::max(kMinSeal, sealed_ / kSealRatio) && tail <= limit / kSealRatio;
}

void Relation::seal(TupleId limit) {
  limit = std::min(limit, size_);
  if (limit <= sealed_) return;
  const TupleId added = limit - sealed_;
  // The set is filled again from `limit` on afterwards: freeing it first keeps it off the peak.
  std::vector<TupleId>().swap(set_);
  // Four to eight tuples per bucket; within a bucket, any order.
  std::uint32_t bits = 1;
  while ((std::size_t{8} << bits) < limit) ++bits;
  const std::uint32_t shift = 64 - bits;
  if (added >= sealed_)
    buckets_ = group_in_place(limit, shift);
  else
    merge_sealed(limit, shift);
  sealed_ = limit;
  bucket_shift_ = shift;
  // Room for the tuples up to the next seal at once: the set is not grown again and again. It
  // takes what it can of the pages just freed; the rest go back.
  reserve_set(std::max<std::size_t>(size_, sealed_ + sealed_ / kSealRatio));
  give_back_freed_pages();
  for (auto& ix : indexes_)
    if (ix->built_) pack_index(*ix);
}

void Relation::merge_sealed(TupleId limit, std::uint32_t shift) {
  const TupleId added = limit - sealed_;
  const std::size_t buckets = std::size_t{1} << (64 - shift);
  auto bucket = [&](const Value* t) { return static_cast<std::size_t>(hash_tuple(t) >> shift); };
  // old[b]: where the sealed tuples of bucket b begin (one more entry at the end). With more
  // buckets than before, each old bucket's tuples are first grouped by the bits it splits into.
  std::vector<TupleId> old(buckets + 1, 0);
  if (shift == bucket_shift_) {
    old.swap(buckets_);
  } else {
    const std::uint32_t more = bucket_shift_ - shift;
    std::vector<TupleId> next;
    for (std::size_t ob = 0; ob + 1 < buckets_.size(); ++ob)
      group_by_bits(buckets_[ob], buckets_[ob + 1], shift, more, old.data() + (ob << more), next);
    std::vector<TupleId>().swap(buckets_);
  }
  // The new tuples grouped by bucket (a counting sort), copied out: fresh[b] is where the new
  // tuples of bucket b begin among them. Counted at their bucket's end, then placed from the last
  // down.
  std::vector<TupleId> fresh(buckets + 1, 0);
  std::vector<Value> copied(static_cast<std::size_t>(added) * width_);
  for (TupleId id = sealed_; id < limit; ++id) ++fresh[bucket(tuple(id))];
  for (std::size_t b = 1; b < buckets; ++b) fresh[b] += fresh[b - 1];
  fresh[buckets] = added;
  for (TupleId id = limit; id-- > sealed_;)
    std::copy_n(tuple(id), width_, copied.data() + static_cast<std::size_t>(--fresh[bucket(tuple(id))]) * width_);
  // From the top bucket down: the sealed tuples of bucket b move up by the new tuples of the
  // buckets below it, then bucket b's new ones follow them. A run of buckets without new tuples
  // moves at once; below the first bucket with a new tuple, nothing moves.
  TupleId run_end = sealed_, run_up = added;
  for (std::size_t b = buckets; b-- > 0 && run_up > 0;) {
    if (fresh[b + 1] == fresh[b]) continue;
    move_up(old[b + 1], run_end, run_up);
    write_at(old[b + 1] + fresh[b], copied.data() + static_cast<std::size_t>(fresh[b]) * width_,
             fresh[b + 1] - fresh[b]);
    run_end = old[b + 1];
    run_up = fresh[b];
  }
  for (std::size_t b = 0; b <= buckets; ++b) old[b] += fresh[b];
  buckets_.swap(old);
}

std::vector<TupleId> Relation::group_in_place(TupleId limit, std::uint32_t shift) {
  // By the top 8 bits first: the places the tuples go to are then 256 runs that stay in the cache,
  // where a pass by every bucket at once would miss it at every step (the steps depend on one
  // another, so the misses queue). Then each part by the remaining bits, in a part that is small.
  const std::uint32_t bits = 64 - shift, top = std::min<std::uint32_t>(bits, 8), rest = bits - top;
  std::vector<TupleId> dir((std::size_t{1} << bits) + 1, 0);
  std::vector<TupleId> parts((std::size_t{1} << top) + 1), next;
  group_by_bits(0, limit, 64 - top, top, parts.data(), next);
  for (std::size_t p = 0; p + 1 < parts.size(); ++p)
    group_by_bits(parts[p], parts[p + 1], shift, rest, dir.data() + (p << rest), next);
  return dir;
}

void Relation::group_by_bits(TupleId begin, TupleId end, std::uint32_t shift, std::uint32_t bits, TupleId* start,
                             std::vector<TupleId>& next) {
  // An American flag sort: group g fills [start[g], start[g + 1]); next[g] is its first place not
  // yet filled. A tuple out of place is carried to its group's next place, whose tuple is carried
  // on in turn, until one belongs where the first was taken.
  const std::size_t groups = std::size_t{1} << bits;
  const std::uint64_t mask = groups - 1;
  auto group = [&](const Value* t) { return static_cast<std::size_t>((hash_tuple(t) >> shift) & mask); };
  std::fill(start, start + groups + 1, 0);
  if (bits == 0) {
    start[0] = begin;
    start[1] = end;
    return;
  }
  for (TupleId id = begin; id < end; ++id) ++start[group(tuple(id)) + 1];
  start[0] = begin;
  for (std::size_t g = 0; g < groups; ++g) start[g + 1] += start[g];
  next.assign(start, start + groups);
  for (std::size_t g = 0; g < groups; ++g) {
    while (next[g] < start[g + 1]) {
      const TupleId id = next[g];
      std::size_t to = group(tuple(id));
      Value* carried = slot_of(id);  // its place holds what is carried, swapped on at each step
      while (to != g) {
        Value* dest = slot_of(next[to]++);
        for (std::uint32_t i = 0; i < width_; ++i) std::swap(carried[i], dest[i]);
        to = group(carried);
      }
      ++next[g];
    }
  }
}

bool Relation::insert(const Value* values, TupleId* id_out) {
  reserve_set(static_cast<std::size_t>(size_) + 1);
  return insert_hashed(values, hash_tuple(values), id_out);
}

void Relation::request_slots(const Value* group, std::size_t count, std::uint64_t* hashes) const {
  const std::size_t mask = set_.size() - 1;
  for (std::size_t i = 0; i < count; ++i) {
    hashes[i] = hash_tuple(group + i * arity_);
    if (!set_.empty()) __builtin_prefetch(&set_[hashes[i] & mask]);
    if (sealed_ > 0) __builtin_prefetch(bucket_of(hashes[i]));
  }
}

void Relation::request_tuples(std::size_t count, const std::uint64_t* hashes) const {
  const std::size_t mask = set_.size() - 1;
  for (std::size_t i = 0; i < count; ++i) {
    if (sealed_ > 0) {
      const TupleId* bucket = bucket_of(hashes[i]);
      if (bucket[0] < bucket[1]) __builtin_prefetch(tuple(bucket[0]));
    }
    if (set_.empty()) continue;
    // Relaxed: during a concurrent round other threads may claim slots (find_hashed reads again).
    TupleId id = __atomic_load_n(&set_[hashes[i] & mask], __ATOMIC_RELAXED);
    if (id != kNoTuple) __builtin_prefetch(tuple(id));
  }
}

template <typename Each>
void Relation::for_batch(const Value* tuples, std::size_t n, Each each) const {
  // A pipeline of groups: while group g is looked up, the tuples of group g + 1 and the slots of
  // group g + 2 are on their way, so each access has a whole group's work to arrive in.
  const std::size_t groups = (n + kGroup - 1) / kGroup;
  std::uint64_t hashes[3][kGroup];
  auto count = [&](std::size_t g) { return std::min(kGroup, n - g * kGroup); };
  auto group = [&](std::size_t g) { return tuples + g * kGroup * arity_; };
  for (std::size_t g = 0; g < std::min<std::size_t>(groups, 2); ++g) request_slots(group(g), count(g), hashes[g]);
  if (groups > 0) request_tuples(count(0), hashes[0]);
  for (std::size_t g = 0; g < groups; ++g) {
    if (g + 2 < groups) request_slots(group(g + 2), count(g + 2), hashes[(g + 2) % 3]);
    if (g + 1 < groups) request_tuples(count(g + 1), hashes[(g + 1) % 3]);
    const Value* first = group(g);
    for (std::size_t i = 0; i < count(g); ++i) each(g * kGroup + i, first + i * arity_, hashes[g % 3][i]);
  }
}

std::size_t Relation::insert_batch(const Value* tuples, std::size_t n, bool* fresh) {
  reserve_set(static_cast<std::size_t>(size_) + n);
  std::size_t added = 0;
  for_batch(tuples, n, [&](std::size_t i, const Value* t, std::uint64_t hash) {
    bool is_new = insert_hashed(t, hash, nullptr);
    if (fresh) fresh[i] = is_new;
    added += is_new;
  });
  return added;
}

void Relation::open_concurrent() {
  reserve_set(std::max<std::size_t>(size_, 1));  // never an empty set
  claimed_ = size_;
  reserve_room();
}

void Relation::grow_concurrent() {
  // Every id below the old end went to a block: the new ones start there. The set is filled from
  // ids below size_ only, so the new tuples are put in again.
  const TupleId end = std::min(claimed_, room_end_);
  std::vector<TupleId> fresh(set_.size() * 2, kNoTuple);
  for (TupleId id : set_)
    if (id != kNoTuple) put_id(fresh, hash_tuple(tuple(id)), id);
  set_.swap(fresh);
  claimed_ = end;
  reserve_room();
}

void Relation::reserve_room() {
  // All the set has room for, under its load limit: storage for it is reserved, not touched.
  room_end_ = static_cast<TupleId>(std::min<std::size_t>(sealed_ + set_.size() / 4 * 3, kNoTuple - 1));
  const std::size_t chunks = (static_cast<std::size_t>(room_end_) + kChunkMask) >> kChunkBits;
  while (chunks_.size() < chunks) chunks_.emplace_back(new Value[static_cast<std::size_t>(width_) << kChunkBits]);
  if (!death_.empty() && death_.size() < (chunks_.size() << kChunkBits))
    death_.resize(chunks_.size() << kChunkBits, kLive);
}

Relation::Added Relation::insert_concurrent(const Value* values, IdBlock& block) {
  constexpr TupleId kBlock = 256;
  const std::uint64_t hash = hash_tuple(values);
  if (find_sealed(values, hash, kLive, kNoTuple) != kNoTuple) return Added::Present;
  const std::size_t mask = set_.size() - 1;
  std::size_t pos = hash & mask;
  while (true) {
    TupleId id = __atomic_load_n(&set_[pos], __ATOMIC_ACQUIRE);
    if (id == kNoTuple) {
      if (block.next == block.end) {
        const TupleId first = __atomic_fetch_add(&claimed_, kBlock, __ATOMIC_RELAXED);
        if (first >= room_end_) return Added::Full;
        block = {first, std::min<TupleId>(first + kBlock, room_end_)};
      }
      // The tuple is written under the block's next id before the id is published: a thread that
      // reads the slot (acquire) compares against it.
      Value* slot = slot_of(block.next);
      std::copy_n(values, arity_, slot);
      if (arity_ == 0) slot[0] = 0;
      if (__atomic_compare_exchange_n(&set_[pos], &id, block.next, false, __ATOMIC_RELEASE, __ATOMIC_ACQUIRE)) {
        ++block.next;
        return Added::New;
      }
      // Another thread took the slot first: `id` now holds its tuple, which may be this one.
    }
    if (same_tuple(tuple(id), values) && alive(id)) return Added::Present;
    pos = (pos + 1) & mask;
  }
}

void Relation::close_concurrent(const std::vector<IdBlock>& blocks, std::vector<std::pair<TupleId, TupleId>>* moved) {
  // Ids below `end` were handed out in blocks; each block's unused tail is a gap. The tuples of
  // the highest ids move down into the gaps (a few blocks' worth at most), their set slots with
  // them.
  const TupleId end = std::min(claimed_, room_end_);
  std::vector<std::pair<TupleId, TupleId>> gaps;
  for (const IdBlock& b : blocks)
    if (b.next < b.end) gaps.emplace_back(b.next, b.end);
  // Ids given to no block of `blocks` (claimed by a thread whose block was not passed) would be
  // lost: every block handed out must be here.
  std::sort(gaps.begin(), gaps.end());
  auto in_gap = [&](TupleId id) {
    auto it = std::upper_bound(gaps.begin(), gaps.end(), std::make_pair(id, kNoTuple));
    return it != gaps.begin() && id < std::prev(it)->second;
  };
  const std::size_t mask = set_.size() - 1;
  TupleId top = end;  // one past the highest id that may hold a tuple
  for (const auto& [from, to] : gaps) {
    for (TupleId hole = from; hole < to; ++hole) {
      while (top > hole && in_gap(top - 1)) --top;
      if (top <= hole) break;
      const TupleId last = --top;
      std::copy_n(tuple(last), width_, slot_of(hole));
      std::size_t pos = hash_tuple(tuple(hole)) & mask;
      while (set_[pos] != last) pos = (pos + 1) & mask;
      set_[pos] = hole;
      if (moved) moved->emplace_back(last, hole);
    }
  }
  TupleId count = end;
  for (const auto& [from, to] : gaps) count -= to - from;
  const TupleId first = size_;
  size_ = count;
  live_ += count - first;
  claimed_ = room_end_ = 0;
  // Storage reserved beyond the last tuple is given back.
  const std::size_t chunks = (static_cast<std::size_t>(size_) + kChunkMask) >> kChunkBits;
  chunks_.resize(std::max<std::size_t>(chunks, 1));
  if (!death_.empty()) death_.resize(chunks_.size() << kChunkBits);
  for (auto& ix : indexes_)
    if (ix->built_)
      for (TupleId id = first; id < size_; ++id) add_to_index(*ix, id);
}

void Relation::find_batch(const Value* tuples, std::size_t n, TupleId* ids) const {
  if (set_.empty() && sealed_ == 0) {
    std::fill(ids, ids + n, kNoTuple);
    return;
  }
  for_batch(tuples, n,
            [&](std::size_t i, const Value* t, std::uint64_t hash) { ids[i] = find_hashed(t, hash, kLive, kNoTuple); });
}

bool Relation::insert_hashed(const Value* values, std::uint64_t hash, TupleId* id_out) {
  if (const TupleId sealed = find_sealed(values, hash, kLive, kNoTuple); sealed != kNoTuple) {
    if (id_out) *id_out = sealed;
    return false;
  }
  std::size_t mask = set_.size() - 1;
  std::size_t pos = hash & mask;
  while (true) {
    TupleId id = set_[pos];
    if (id == kNoTuple) break;
    if (same_tuple(tuple(id), values) && alive(id)) {  // tombstones are rare: compare first
      if (id_out) *id_out = id;
      return false;
    }
    pos = (pos + 1) & mask;
  }
  if (filter_ && !filter_->admit(values)) {
    if (id_out) *id_out = kNoTuple;
    return false;
  }
  TupleId id = size_;
  append(values);
  set_[pos] = id;
  ++size_;
  ++live_;
  for (auto& ix : indexes_)
    if (ix->built_) add_to_index(*ix, id);
  if (id_out) *id_out = id;
  return true;
}

void Relation::grow_index(ColumnIndex& ix) const {
  std::size_t capacity = ix.slots_.empty() ? 16 : ix.slots_.size() * 2;
  std::vector<TupleId> fresh(capacity, kNoTuple);
  std::size_t mask = capacity - 1;
  std::vector<Value> key(ix.columns_.size());
  for (TupleId head : ix.slots_) {
    if (head == kNoTuple) continue;
    const Value* t = tuple(head);
    for (std::size_t i = 0; i < key.size(); ++i) key[i] = t[ix.columns_[i]];
    std::size_t pos = hash_key(ix, key.data()) & mask;
    while (fresh[pos] != kNoTuple) pos = (pos + 1) & mask;
    fresh[pos] = head;
  }
  ix.slots_.swap(fresh);
}

void Relation::add_to_index(ColumnIndex& ix, TupleId id) const {
  if ((ix.keys_ + 1) * 4 > ix.slots_.size() * 3) grow_index(ix);
  const std::size_t link = id - ix.packed_end_;
  if (ix.next_.size() <= link) ix.next_.resize(std::max<std::size_t>(link + 1, ix.next_.size() * 3 / 2 + 16), kNoTuple);
  const Value* t = tuple(id);
  Value key[16];
  std::vector<Value> big;
  Value* k = key;
  if (ix.columns_.size() > 16) {
    big.resize(ix.columns_.size());
    k = big.data();
  }
  for (std::size_t i = 0; i < ix.columns_.size(); ++i) k[i] = t[ix.columns_[i]];
  std::size_t mask = ix.slots_.size() - 1;
  std::size_t pos = hash_key(ix, k) & mask;
  while (true) {
    TupleId head = ix.slots_[pos];
    if (head == kNoTuple) {
      ix.slots_[pos] = id;
      ix.next_[link] = kNoTuple;
      ++ix.keys_;
      return;
    }
    if (key_matches(ix, head, k)) {
      ix.next_[link] = head;
      ix.slots_[pos] = id;
      return;
    }
    pos = (pos + 1) & mask;
  }
}

std::uint32_t Relation::index_for(const std::vector<std::uint32_t>& columns) {
  for (std::uint32_t i = 0; i < indexes_.size(); ++i)
    if (indexes_[i]->columns_ == columns) return i;
  indexes_.push_back(std::make_unique<ColumnIndex>(columns));
  return static_cast<std::uint32_t>(indexes_.size() - 1);
}

void Relation::build_index(ColumnIndex& ix) const {
  // Logically const: the index is a cache of the tuples, reached through a pointer.
  ix.built_ = true;
  pack_index(ix);
}

void Relation::pack_index(ColumnIndex& ix) const {
  // Number the keys in order of their first tuple, then place every id in its key's group: a
  // counting sort, in id order, so each group ascends.
  std::vector<std::uint32_t> group_of(size_);
  std::vector<TupleId> first;  // per group, its first tuple
  std::vector<std::uint32_t> table(16, kNoTuple);
  auto grow = [&] {
    std::vector<std::uint32_t> fresh(table.size() * 2, kNoTuple);
    const std::size_t mask = fresh.size() - 1;
    for (std::uint32_t g = 0; g < first.size(); ++g) {
      std::size_t pos = hash_tuple_key(ix, tuple(first[g])) & mask;
      while (fresh[pos] != kNoTuple) pos = (pos + 1) & mask;
      fresh[pos] = g;
    }
    table.swap(fresh);
  };
  for (TupleId id = 0; id < size_; ++id) {
    if ((first.size() + 1) * 4 > table.size() * 3) grow();
    const Value* t = tuple(id);
    const std::size_t mask = table.size() - 1;
    std::size_t pos = hash_tuple_key(ix, t) & mask;
    while (true) {
      std::uint32_t g = table[pos];
      if (g == kNoTuple) {
        g = static_cast<std::uint32_t>(first.size());
        first.push_back(id);
        table[pos] = g;
      } else if (!same_key(ix, tuple(first[g]), t)) {
        pos = (pos + 1) & mask;
        continue;
      }
      group_of[id] = g;
      break;
    }
  }
  std::vector<TupleId> start(first.size() + 1, 0);
  for (TupleId id = 0; id < size_; ++id) ++start[group_of[id] + 1];
  for (std::size_t g = 1; g < start.size(); ++g) start[g] += start[g - 1];
  std::vector<TupleId> packed(size_);
  {
    std::vector<TupleId> fill(start.begin(), start.end() - 1);
    for (TupleId id = 0; id < size_; ++id) packed[fill[group_of[id]]++] = id;
  }
  ix.packed_.swap(packed);
  ix.group_start_.swap(start);
  ix.group_slots_.swap(table);
  ix.packed_end_ = size_;
  std::vector<TupleId>().swap(ix.slots_);
  std::vector<TupleId>().swap(ix.next_);
  ix.keys_ = 0;
}

void Relation::settle_indexes() {
  constexpr TupleId kMinLinked = 256;
  for (auto& ix : indexes_)
    if (ix->built_ && size_ - ix->packed_end_ > std::max(kMinLinked, ix->packed_end_)) pack_index(*ix);
}

KeyWalk Relation::walk(std::uint32_t index, const Value* key) const {
  ColumnIndex& ix = *indexes_[index];
  if (!ix.built_) build_index(ix);
  KeyWalk w;
  w.ix_ = &ix;
  const std::uint64_t h = hash_key(ix, key);
  if (!ix.group_slots_.empty()) {
    const std::size_t mask = ix.group_slots_.size() - 1;
    for (std::size_t pos = h & mask;; pos = (pos + 1) & mask) {
      const std::uint32_t g = ix.group_slots_[pos];
      if (g == kNoTuple) break;
      const TupleId* begin = ix.packed_.data() + ix.group_start_[g];
      if (key_matches(ix, *begin, key)) {
        w.group_begin_ = begin;
        w.group_pos_ = ix.packed_.data() + ix.group_start_[g + 1];
        break;
      }
    }
  }
  if (ix.keys_ > 0) {
    const std::size_t mask = ix.slots_.size() - 1;
    for (std::size_t pos = h & mask;; pos = (pos + 1) & mask) {
      const TupleId head = ix.slots_[pos];
      if (head == kNoTuple) break;
      if (key_matches(ix, head, key)) {
        w.id_ = head;
        w.linked_ = true;
        return w;
      }
    }
  }
  w.advance();
  return w;
}

void Relation::revive(TupleId id) {
  death_[id] = kLive;
  ++live_;
}

bool Relation::any_with_key(std::uint32_t index, const Value* key) const {
  for (KeyWalk w = walk(index, key); !w.done(); w.advance())
    if (alive(w.id())) return true;
  return false;
}

void Relation::compact(std::vector<TupleId>* kept) {
  std::vector<Value> values;
  std::vector<TupleId> ids;
  for (TupleId id = 0; id < size_; ++id) {
    if (!alive(id)) continue;
    const Value* t = tuple(id);
    values.insert(values.end(), t, t + arity_);
    ids.push_back(id);
  }
  clear();
  for (std::size_t i = 0; i < ids.size(); ++i) insert(values.data() + i * arity_);
  for (auto& ix : indexes_)
    if (ix->built_) pack_index(*ix);
  if (kept) kept->swap(ids);
}

void Relation::swap_contents(Relation& other) {
  std::swap(size_, other.size_);
  std::swap(live_, other.live_);
  chunks_.swap(other.chunks_);
  death_.swap(other.death_);
  removed_.swap(other.removed_);
  set_.swap(other.set_);
  std::swap(sealed_, other.sealed_);
  buckets_.swap(other.buckets_);
  std::swap(bucket_shift_, other.bucket_shift_);
  indexes_.swap(other.indexes_);
}

std::unique_ptr<Relation> Relation::empty_like() const {
  auto r = std::make_unique<Relation>(name_, arity_);
  for (const auto& ix : indexes_) r->indexes_.push_back(std::make_unique<ColumnIndex>(ix->columns_));
  return r;
}

void Relation::clear() {
  if (filter_) filter_->reset();
  size_ = 0;
  live_ = 0;
  death_.clear();
  death_.shrink_to_fit();
  removed_.clear();
  removed_.shrink_to_fit();
  chunks_.clear();
  set_.clear();
  set_.shrink_to_fit();
  sealed_ = 0;
  std::vector<TupleId>().swap(buckets_);
  for (auto& ix : indexes_) {
    ix->slots_.clear();
    ix->slots_.shrink_to_fit();
    ix->next_.clear();
    ix->next_.shrink_to_fit();
    ix->keys_ = 0;
    ix->packed_end_ = 0;
    std::vector<TupleId>().swap(ix->packed_);
    std::vector<TupleId>().swap(ix->group_start_);
    std::vector<std::uint32_t>().swap(ix->group_slots_);
  }
  ++generation_;
}

std::size_t Relation::memory_bytes() const {
  std::size_t bytes = chunks_.size() * (static_cast<std::size_t>(width_) << kChunkBits) * sizeof(Value);
  bytes += (set_.capacity() + buckets_.capacity()) * sizeof(TupleId) + death_.capacity() * sizeof(std::uint32_t);
  bytes += removed_.capacity() * sizeof(TupleId);
  for (const auto& ix : indexes_)
    bytes += (ix->slots_.capacity() + ix->next_.capacity() + ix->packed_.capacity() + ix->group_start_.capacity() +
              ix->group_slots_.capacity()) *
             sizeof(TupleId);
  if (filter_) bytes += filter_->memory_bytes();
  return bytes;
}

}  // namespace restock::reasoner
