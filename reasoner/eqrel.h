// Relations with a meaning beyond a set of tuples, as insert filters on their storage:
// - `eqrel`: a binary equivalence relation kept as its classes (union-find with a circular member
//   list per class), not as its n^2 pairs. The relation's own storage keeps only the tuples that
//   added an element or joined two classes, so its size still grows exactly when the equivalence
//   does (which is what semi-naive evaluation watches). Reads (plan.cpp) and outputs enumerate
//   the closure.
// - `choice-domain`: at most one tuple per value of each domain's columns; the first one derived
//   stays.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "reasoner/analysis.h"
#include "reasoner/relation.h"

namespace restock::reasoner {

class EquivalenceRelation : public InsertFilter {
 public:
  static constexpr std::uint32_t kNone = 0xffffffffu;

  bool admit(const Value* tuple) override;
  void reset() override;
  std::size_t memory_bytes() const override;

  /// The element's index, or kNone when the value is in no pair.
  std::uint32_t index_of(Value v) const;
  /// Members of a class form a cycle: next(i), next(next(i)), ... back to i.
  std::uint32_t next(std::uint32_t i) const { return next_[i]; }
  Value value(std::uint32_t i) const { return values_[i]; }
  std::uint32_t element_count() const { return static_cast<std::uint32_t>(values_.size()); }
  bool same_class(std::uint32_t a, std::uint32_t b) const { return find(a) == find(b); }
  /// Pairs in the closure: the sum of the squares of the class sizes.
  std::uint64_t pair_count() const { return pairs_; }
  std::size_t class_count() const { return classes_; }
  /// Every pair of the closure (unsorted).
  std::vector<std::vector<Value>> pairs() const;

 private:
  std::uint32_t add(Value v, bool& added);
  std::uint32_t find(std::uint32_t i) const;
  void grow();

  std::vector<Value> values_;                  // per element
  mutable std::vector<std::uint32_t> parent_;  // union-find forest (path halving)
  std::vector<std::uint32_t> next_;            // circular list of the class's members
  std::vector<std::uint32_t> size_;            // class size, at the root
  std::vector<std::uint32_t> slots_;           // open addressing: value -> element index
  std::uint64_t pairs_ = 0;
  std::size_t classes_ = 0;
};

/// Gives each relation declared `eqrel` or with a `choice-domain` its filter.
void attach_insert_filters(const Analysis& analysis, const std::vector<Relation*>& relations);
/// The relation's equivalence, if it is an eqrel.
const EquivalenceRelation* equivalence_of(const Relation& r);
/// How many tuples the relation holds: for an eqrel, the pairs of its closure.
std::uint64_t tuple_count(const Relation& r);

}  // namespace restock::reasoner
