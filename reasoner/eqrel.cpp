#include "reasoner/eqrel.h"

#include <unordered_set>

namespace restock::reasoner {

namespace {

inline std::uint64_t mix(std::uint64_t h) {
  h ^= h >> 33;
  h *= 0xff51afd7ed558ccdULL;
  h ^= h >> 33;
  return h;
}

}  // namespace

std::uint32_t EquivalenceRelation::index_of(Value v) const {
  if (slots_.empty()) return kNone;
  std::size_t mask = slots_.size() - 1;
  for (std::size_t pos = mix(v) & mask;; pos = (pos + 1) & mask) {
    std::uint32_t i = slots_[pos];
    if (i == kNone || values_[i] == v) return i;
  }
}

void EquivalenceRelation::grow() {
  std::size_t capacity = slots_.empty() ? 16 : slots_.size() * 2;
  std::vector<std::uint32_t> fresh(capacity, kNone);
  std::size_t mask = capacity - 1;
  for (std::uint32_t i = 0; i < values_.size(); ++i) {
    std::size_t pos = mix(values_[i]) & mask;
    while (fresh[pos] != kNone) pos = (pos + 1) & mask;
    fresh[pos] = i;
  }
  slots_.swap(fresh);
}

std::uint32_t EquivalenceRelation::add(Value v, bool& added) {
  std::uint32_t i = index_of(v);
  if (i != kNone) return i;
  // Load factor at most 1/2.
  if ((values_.size() + 1) * 2 > slots_.size()) grow();
  i = static_cast<std::uint32_t>(values_.size());
  values_.push_back(v);
  parent_.push_back(i);
  next_.push_back(i);
  size_.push_back(1);
  std::size_t mask = slots_.size() - 1;
  std::size_t pos = mix(v) & mask;
  while (slots_[pos] != kNone) pos = (pos + 1) & mask;
  slots_[pos] = i;
  pairs_ += 1;  // (v, v)
  ++classes_;
  added = true;
  return i;
}

std::uint32_t EquivalenceRelation::find(std::uint32_t i) const {
  while (parent_[i] != i) {
    parent_[i] = parent_[parent_[i]];
    i = parent_[i];
  }
  return i;
}

bool EquivalenceRelation::admit(const Value* t) {
  bool added = false;
  std::uint32_t a = add(t[0], added), b = add(t[1], added);
  std::uint32_t ra = find(a), rb = find(b);
  if (ra == rb) return added;
  if (size_[ra] < size_[rb]) std::swap(ra, rb);
  pairs_ += 2ULL * size_[ra] * size_[rb];
  parent_[rb] = ra;
  size_[ra] += size_[rb];
  // Splice the two member cycles into one.
  std::swap(next_[a], next_[b]);
  --classes_;
  return true;
}

void EquivalenceRelation::reset() {
  values_.clear();
  parent_.clear();
  next_.clear();
  size_.clear();
  slots_.clear();
  pairs_ = 0;
  classes_ = 0;
}

std::size_t EquivalenceRelation::memory_bytes() const {
  return (values_.capacity() + parent_.capacity() + next_.capacity() + size_.capacity() + slots_.capacity()) *
         sizeof(std::uint32_t);
}

std::vector<std::vector<Value>> EquivalenceRelation::pairs() const {
  std::vector<std::vector<Value>> out;
  out.reserve(pairs_);
  for (std::uint32_t i = 0; i < values_.size(); ++i) {
    std::uint32_t j = i;
    do {
      out.push_back({values_[i], values_[j]});
      j = next_[j];
    } while (j != i);
  }
  return out;
}

namespace {

/// At most one tuple per key of each domain.
class ChoiceDomain : public InsertFilter {
 public:
  explicit ChoiceDomain(std::vector<std::vector<std::uint32_t>> domains)
      : domains_(std::move(domains)), keys_(domains_.size()) {}

  bool admit(const Value* t) override {
    std::vector<std::vector<Value>> keys(domains_.size());
    for (std::size_t d = 0; d < domains_.size(); ++d) {
      for (auto c : domains_[d]) keys[d].push_back(t[c]);
      if (keys_[d].count(keys[d])) return false;
    }
    for (std::size_t d = 0; d < domains_.size(); ++d) keys_[d].insert(std::move(keys[d]));
    return true;
  }
  void reset() override {
    for (auto& k : keys_) k.clear();
  }
  std::size_t memory_bytes() const override {
    std::size_t bytes = 0;
    for (std::size_t d = 0; d < domains_.size(); ++d)
      bytes += keys_[d].size() * (domains_[d].size() * sizeof(Value) + 48);  // key and node, roughly
    return bytes;
  }

 private:
  struct KeyHash {
    std::size_t operator()(const std::vector<Value>& k) const {
      std::uint64_t h = 0x51ed27;
      for (Value v : k) h = mix(h ^ v) + 0x9e3779b97f4a7c15ULL;
      return static_cast<std::size_t>(h);
    }
  };
  std::vector<std::vector<std::uint32_t>> domains_;
  std::vector<std::unordered_set<std::vector<Value>, KeyHash>> keys_;
};

}  // namespace

void attach_insert_filters(const Analysis& analysis, const std::vector<Relation*>& relations) {
  for (std::size_t r = 0; r < analysis.relations.size() && r < relations.size(); ++r) {
    const RelationSchema& s = analysis.relations[r];
    if (s.eqrel)
      relations[r]->set_insert_filter(std::make_unique<EquivalenceRelation>());
    else if (!s.choice_domains.empty())
      relations[r]->set_insert_filter(std::make_unique<ChoiceDomain>(s.choice_domains));
  }
}

const EquivalenceRelation* equivalence_of(const Relation& r) {
  return dynamic_cast<const EquivalenceRelation*>(r.insert_filter());
}

std::uint64_t tuple_count(const Relation& r) {
  if (const auto* eq = equivalence_of(r)) return eq->pair_count();
  return r.size();
}

}  // namespace restock::reasoner
