// Unit tests of tuple storage: insertion, deduplication, dense ids, indexes walked newest first
// (packed and linked parts), clear and filter, removal with tombstones and the removal log, revival, compaction,
// sealing a prefix of the ids.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>
#include <thread>
#include <vector>

#include "reasoner/relation.h"

namespace restock::reasoner {
namespace {

std::vector<Value> tuple_of(const Relation& r, TupleId id) {
  const Value* t = r.tuple(id);
  return std::vector<Value>(t, t + r.arity());
}

// Ids of the lookup chain for `key`, in the order the chain gives them.
std::vector<TupleId> chain(const Relation& r, std::uint32_t index, const std::vector<Value>& key) {
  std::vector<TupleId> ids;
  for (KeyWalk w = r.walk(index, key.data()); !w.done(); w.advance()) ids.push_back(w.id());
  return ids;
}

TEST(RelationTest, NewRelationIsEmpty) {
  Relation r("edge", 2);
  EXPECT_EQ(r.name(), "edge");
  EXPECT_EQ(r.arity(), 2u);
  EXPECT_EQ(r.size(), 0u);
  EXPECT_TRUE(r.empty());
  Value t[2] = {1, 2};
  EXPECT_EQ(r.find(t), kNoTuple);
  EXPECT_FALSE(r.contains(t));
  EXPECT_EQ(r.generation(), 0u);
}

TEST(RelationTest, InsertFindAndDeduplicate) {
  Relation r("edge", 2);
  Value a[2] = {1, 2}, b[2] = {2, 1}, c[2] = {1, 2};
  TupleId id = 99;
  EXPECT_TRUE(r.insert(a, &id));
  EXPECT_EQ(id, 0u);
  EXPECT_TRUE(r.insert(b, &id));
  EXPECT_EQ(id, 1u);
  // the same values again: not new, and the existing id comes back
  id = 99;
  EXPECT_FALSE(r.insert(c, &id));
  EXPECT_EQ(id, 0u);
  EXPECT_EQ(r.size(), 2u);
  EXPECT_EQ(r.find(a), 0u);
  EXPECT_EQ(r.find(b), 1u);
  Value d[2] = {2, 2};
  EXPECT_EQ(r.find(d), kNoTuple);
  EXPECT_EQ(tuple_of(r, 1), (std::vector<Value>{2, 1}));
  EXPECT_FALSE(r.empty());
}

TEST(RelationTest, IdsAreDenseInInsertionOrder) {
  Relation r("r", 3);
  std::vector<std::vector<Value>> inserted;
  for (Value i = 0; i < 50; ++i) {
    std::vector<Value> t = {i * 7 % 13, i, 100 - i};
    TupleId id;
    ASSERT_TRUE(r.insert(t.data(), &id));
    EXPECT_EQ(id, i);
    inserted.push_back(t);
    // a duplicate in between does not consume an id
    EXPECT_FALSE(r.insert(inserted[i / 2].data()));
  }
  ASSERT_EQ(r.size(), 50u);
  for (TupleId id = 0; id < r.size(); ++id) EXPECT_EQ(tuple_of(r, id), inserted[id]);
}

TEST(RelationTest, IndexLookupAndChainNewestFirst) {
  Relation r("edge", 2);
  std::uint32_t ix = r.index_for({0});
  EXPECT_EQ(r.index_count(), 1u);
  EXPECT_EQ(r.index(ix).columns(), (std::vector<std::uint32_t>{0}));
  Value rows[][2] = {{1, 10}, {2, 20}, {1, 11}, {3, 30}, {1, 12}, {2, 21}};
  for (auto& row : rows) ASSERT_TRUE(r.insert(row));
  EXPECT_EQ(chain(r, ix, {1}), (std::vector<TupleId>{4, 2, 0}));
  EXPECT_EQ(chain(r, ix, {2}), (std::vector<TupleId>{5, 1}));
  EXPECT_EQ(chain(r, ix, {3}), (std::vector<TupleId>{3}));
  EXPECT_TRUE(chain(r, ix, {4}).empty());
  Value key = 1;
  EXPECT_EQ(r.lookup(ix, &key), 4u);
  // a duplicate insertion does not enter the chain again
  EXPECT_FALSE(r.insert(rows[0]));
  EXPECT_EQ(chain(r, ix, {1}), (std::vector<TupleId>{4, 2, 0}));
}

TEST(RelationTest, IndexForIsIdempotentAndSeparatePerColumnSet) {
  Relation r("t", 3);
  std::uint32_t a = r.index_for({0});
  std::uint32_t b = r.index_for({1, 2});
  std::uint32_t c = r.index_for({0});
  EXPECT_EQ(a, c);
  EXPECT_NE(a, b);
  EXPECT_EQ(r.index_count(), 2u);
  Value rows[][3] = {{1, 5, 6}, {2, 5, 6}, {1, 5, 7}};
  for (auto& row : rows) r.insert(row);
  EXPECT_EQ(chain(r, b, {5, 6}), (std::vector<TupleId>{1, 0}));
  EXPECT_EQ(chain(r, b, {5, 7}), (std::vector<TupleId>{2}));
  EXPECT_TRUE(chain(r, b, {6, 5}).empty());
  EXPECT_EQ(chain(r, a, {1}), (std::vector<TupleId>{2, 0}));
}

TEST(RelationTest, IndexCreatedAfterTuplesExistCoversThem) {
  Relation r("edge", 2);
  for (Value i = 0; i < 1000; ++i) {
    Value t[2] = {i % 10, i};
    r.insert(t);
  }
  std::uint32_t ix = r.index_for({0});
  auto ids = chain(r, ix, {3});
  ASSERT_EQ(ids.size(), 100u);
  EXPECT_TRUE(std::is_sorted(ids.rbegin(), ids.rend()));  // newest first
  EXPECT_EQ(ids.front(), 993u);
  EXPECT_EQ(ids.back(), 3u);
  for (TupleId id : ids) EXPECT_EQ(r.tuple(id)[0], 3u);
  // and it is maintained from then on
  Value t[2] = {3, 5000};
  TupleId id;
  ASSERT_TRUE(r.insert(t, &id));
  EXPECT_EQ(chain(r, ix, {3}).front(), id);
  EXPECT_EQ(chain(r, ix, {3}).size(), 101u);
}

TEST(RelationTest, IndexOnSecondColumnWithManyKeys) {
  Relation r("edge", 2);
  std::uint32_t ix = r.index_for({1});
  for (Value i = 0; i < 5000; ++i) {
    Value t[2] = {i, i / 3};
    r.insert(t);
  }
  for (Value k = 0; k < 5000 / 3; k += 97) {
    auto ids = chain(r, ix, {k});
    ASSERT_EQ(ids.size(), 3u) << k;
    EXPECT_EQ(ids, (std::vector<TupleId>{3 * k + 2, 3 * k + 1, 3 * k}));
  }
}

TEST(RelationTest, ClearEmptiesKeepsIndexesAndBumpsGeneration) {
  Relation r("edge", 2);
  std::uint32_t ix = r.index_for({0});
  Value a[2] = {1, 2}, b[2] = {1, 3};
  r.insert(a);
  r.insert(b);
  auto g = r.generation();
  r.clear();
  EXPECT_EQ(r.generation(), g + 1);
  EXPECT_EQ(r.size(), 0u);
  EXPECT_TRUE(r.empty());
  EXPECT_FALSE(r.contains(a));
  EXPECT_EQ(r.index_count(), 1u);
  Value key = 1;
  EXPECT_EQ(r.lookup(ix, &key), kNoTuple);
  // reusable after clearing: ids restart at 0 and the index works
  TupleId id;
  EXPECT_TRUE(r.insert(b, &id));
  EXPECT_EQ(id, 0u);
  EXPECT_EQ(chain(r, ix, {1}), (std::vector<TupleId>{0}));
  EXPECT_TRUE(r.insert(a, &id));
  EXPECT_EQ(id, 1u);
  EXPECT_EQ(chain(r, ix, {1}), (std::vector<TupleId>{1, 0}));
}

TEST(RelationTest, FilterKeepsOrderRenumbersAndRebuildsIndexes) {
  Relation r("edge", 2);
  std::uint32_t ix = r.index_for({0});
  for (Value i = 0; i < 10; ++i) {
    Value t[2] = {i % 2, i};
    r.insert(t);
  }
  auto g = r.generation();
  r.filter([](const Value* t) { return t[1] % 3 != 0; });  // drops 0, 3, 6, 9
  EXPECT_EQ(r.generation(), g + 1);
  ASSERT_EQ(r.size(), 6u);
  std::vector<Value> seconds;
  for (TupleId id = 0; id < r.size(); ++id) seconds.push_back(r.tuple(id)[1]);
  EXPECT_EQ(seconds, (std::vector<Value>{1, 2, 4, 5, 7, 8}));
  Value gone[2] = {1, 3};
  EXPECT_FALSE(r.contains(gone));
  Value kept[2] = {0, 4};
  EXPECT_EQ(r.find(kept), 2u);
  EXPECT_EQ(chain(r, ix, {0}), (std::vector<TupleId>{5, 2, 1}));  // values 8, 4, 2
  EXPECT_EQ(chain(r, ix, {1}), (std::vector<TupleId>{4, 3, 0}));  // values 7, 5, 1
  // filtering everything away
  r.filter([](const Value*) { return false; });
  EXPECT_EQ(r.generation(), g + 2);
  EXPECT_TRUE(r.empty());
  EXPECT_TRUE(chain(r, ix, {0}).empty());
}

TEST(RelationTest, NullaryRelationHoldsAtMostOneTuple) {
  Relation r("flag", 0);
  EXPECT_EQ(r.arity(), 0u);
  EXPECT_TRUE(r.empty());
  EXPECT_FALSE(r.contains(nullptr));
  TupleId id = 7;
  EXPECT_TRUE(r.insert(nullptr, &id));
  EXPECT_EQ(id, 0u);
  EXPECT_FALSE(r.insert(nullptr, &id));
  EXPECT_EQ(id, 0u);
  EXPECT_EQ(r.size(), 1u);
  EXPECT_TRUE(r.contains(nullptr));
  EXPECT_EQ(r.find(nullptr), 0u);
  r.filter([](const Value*) { return true; });
  EXPECT_EQ(r.size(), 1u);
  EXPECT_TRUE(r.contains(nullptr));
  r.filter([](const Value*) { return false; });
  EXPECT_TRUE(r.empty());
  EXPECT_TRUE(r.insert(nullptr));
  r.clear();
  EXPECT_FALSE(r.contains(nullptr));
}

TEST(RelationTest, ManyTuplesWithGrowthAcrossChunks) {
  Relation r("big", 2);
  std::uint32_t ix = r.index_for({0});
  const Value n = 100000;
  std::mt19937 rng(42);
  std::vector<Value> order(n);
  for (Value i = 0; i < n; ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  for (Value i = 0; i < n; ++i) {
    Value t[2] = {order[i] % 1000, order[i]};
    TupleId id;
    ASSERT_TRUE(r.insert(t, &id));
    ASSERT_EQ(id, i);
  }
  EXPECT_EQ(r.size(), n);
  // every tuple is found at its id, duplicates are rejected
  for (Value i = 0; i < n; i += 37) {
    Value t[2] = {order[i] % 1000, order[i]};
    ASSERT_EQ(r.find(t), i);
    ASSERT_FALSE(r.insert(t));
  }
  Value missing[2] = {5, n + 5};
  EXPECT_FALSE(r.contains(missing));
  EXPECT_EQ(r.size(), n);
  // each key has 100 tuples, chained newest first
  std::size_t total = 0;
  for (Value k = 0; k < 1000; ++k) {
    auto ids = chain(r, ix, {k});
    ASSERT_EQ(ids.size(), 100u) << k;
    ASSERT_TRUE(std::is_sorted(ids.rbegin(), ids.rend()));
    ASSERT_TRUE(std::adjacent_find(ids.begin(), ids.end()) == ids.end());
    for (TupleId id : ids) ASSERT_EQ(r.tuple(id)[0], k);
    total += ids.size();
  }
  EXPECT_EQ(total, n);
  EXPECT_GT(r.memory_bytes(), static_cast<std::size_t>(n) * 2 * sizeof(Value));
}

TEST(RelationTest, RandomOperationsAgreeWithAStdSet) {
  Relation r("rand", 2);
  std::uint32_t ix = r.index_for({1});
  std::set<std::vector<Value>> model;
  std::mt19937 rng(7);
  for (int step = 0; step < 20000; ++step) {
    std::vector<Value> t = {static_cast<Value>(rng() % 50), static_cast<Value>(rng() % 50)};
    bool fresh = model.insert(t).second;
    ASSERT_EQ(r.insert(t.data()), fresh);
    if (step % 5000 == 4999) {
      // drop a pseudo-random half
      auto keep = [](const Value* v) { return (v[0] + v[1]) % 2 == 0; };
      r.filter(keep);
      for (auto it = model.begin(); it != model.end();) it = keep(it->data()) ? std::next(it) : model.erase(it);
    }
  }
  ASSERT_EQ(r.size(), model.size());
  for (const auto& t : model) ASSERT_TRUE(r.contains(t.data()));
  for (Value k = 0; k < 50; ++k) {
    std::size_t expected = 0;
    for (const auto& t : model) expected += t[1] == k;
    EXPECT_EQ(chain(r, ix, {k}).size(), expected) << k;
  }
}

TEST(RelationTest, RemovalLeavesATombstoneVisibleToOlderReaders) {
  Relation r("edge", 2);
  std::uint32_t ix = r.index_for({0});
  Value a[2] = {1, 2}, b[2] = {1, 3};
  TupleId ia, ib;
  ASSERT_TRUE(r.insert(a, &ia));
  ASSERT_TRUE(r.insert(b, &ib));
  std::uint32_t before = r.log_size();
  r.remove(ia);
  EXPECT_EQ(r.size(), 1u);
  EXPECT_EQ(r.id_end(), 2u);
  EXPECT_EQ(r.removed_count(), 1u);
  EXPECT_FALSE(r.alive(ia));
  EXPECT_TRUE(r.alive(ib));
  EXPECT_FALSE(r.contains(a));
  EXPECT_EQ(r.removal_log(), (std::vector<TupleId>{ia}));
  EXPECT_TRUE(r.removal_current(0));
  // a reader that saw the log up to `before` still sees it; a reader of the present does not
  EXPECT_TRUE(r.visible(ia, before));
  EXPECT_FALSE(r.visible(ia, kLive));
  EXPECT_FALSE(r.visible(ia, r.log_size()));
  EXPECT_EQ(r.find_visible(a, before), ia);
  EXPECT_EQ(r.find_visible(a, before, ia), kNoTuple);  // below an id limit only
  // the values stay readable, the index chain keeps it, only present ones count for a key
  EXPECT_EQ(tuple_of(r, ia), (std::vector<Value>{1, 2}));
  Value key[1] = {1};
  EXPECT_EQ(chain(r, ix, {1}), (std::vector<TupleId>{ib, ia}));
  EXPECT_TRUE(r.any_with_key(ix, key));
  r.remove(ib);
  EXPECT_FALSE(r.any_with_key(ix, key));
  EXPECT_TRUE(r.empty());
}

TEST(RelationTest, ReinsertedTupleGetsANewIdAndRevivedKeepsItsOwn) {
  Relation r("edge", 2);
  Value a[2] = {4, 5};
  TupleId first, second;
  ASSERT_TRUE(r.insert(a, &first));
  r.remove(first);
  ASSERT_TRUE(r.insert(a, &second));
  EXPECT_NE(first, second);
  EXPECT_EQ(r.find(a), second);
  EXPECT_FALSE(r.insert(a));  // present once
  EXPECT_EQ(r.size(), 1u);
  // revival: the id comes back; its log entry is no longer current
  Value b[2] = {6, 7};
  TupleId ib;
  ASSERT_TRUE(r.insert(b, &ib));
  r.remove(ib);
  std::uint32_t entry = r.log_size() - 1;
  r.revive(ib);
  EXPECT_TRUE(r.alive(ib));
  EXPECT_EQ(r.find(b), ib);
  EXPECT_FALSE(r.removal_current(entry));
  EXPECT_EQ(r.size(), 2u);
  r.remove(ib);  // removed again: the later entry is the current one
  EXPECT_FALSE(r.removal_current(entry));
  EXPECT_TRUE(r.removal_current(r.log_size() - 1));
}

TEST(RelationTest, CompactDropsTombstonesAndRenumbers) {
  Relation r("edge", 2);
  std::uint32_t ix = r.index_for({1});
  for (Value i = 0; i < 40000; ++i) {  // across chunks
    Value t[2] = {i, i % 7};
    ASSERT_TRUE(r.insert(t));
  }
  for (TupleId id = 0; id < 40000; id += 2) r.remove(id);
  std::uint64_t generation = r.generation();
  std::vector<TupleId> kept;
  r.compact(&kept);
  EXPECT_GT(r.generation(), generation);
  EXPECT_EQ(r.size(), 20000u);
  EXPECT_EQ(r.id_end(), 20000u);
  EXPECT_EQ(r.log_size(), 0u);
  ASSERT_EQ(kept.size(), 20000u);
  EXPECT_EQ(kept[0], 1u);
  EXPECT_EQ(kept[19999], 39999u);
  EXPECT_EQ(tuple_of(r, 0), (std::vector<Value>{1, 1}));
  Value odd[2] = {39999, 39999 % 7}, even[2] = {39998, 39998 % 7};
  EXPECT_EQ(r.find(odd), 19999u);
  EXPECT_EQ(r.find(even), kNoTuple);
  std::size_t n = 0;
  for (TupleId id : chain(r, ix, {3})) {
    EXPECT_EQ(r.tuple(id)[1], 3u);
    EXPECT_EQ(r.tuple(id)[0] % 2, 1u);
    ++n;
  }
  std::size_t want = 0;
  for (Value i = 1; i < 40000; i += 2) want += i % 7 == 3;
  EXPECT_EQ(n, want);
}

TEST(RelationTest, SwapContentsExchangesTuplesNotGenerations) {
  Relation r("edge", 2);
  r.index_for({0});
  Value a[2] = {1, 2};
  ASSERT_TRUE(r.insert(a));
  r.clear();
  ASSERT_TRUE(r.insert(a));
  auto other = r.empty_like();
  EXPECT_EQ(other->index_count(), 1u);
  EXPECT_EQ(other->arity(), 2u);
  std::uint64_t g = r.generation();
  r.swap_contents(*other);
  EXPECT_TRUE(r.empty());
  EXPECT_EQ(other->size(), 1u);
  EXPECT_TRUE(other->contains(a));
  EXPECT_EQ(r.generation(), g);
  Value key[1] = {1};
  EXPECT_NE(other->lookup(0, key), kNoTuple);
  EXPECT_EQ(r.lookup(0, key), kNoTuple);
}

TEST(RelationTest, InsertBatchAgreesWithInsertingOneByOne) {
  // Duplicates within a batch, across batches and of tuples inserted singly; batches of every
  // size around the internal group of 16, and sizes that make the set grow in the middle.
  std::mt19937 rng(7);
  std::uniform_int_distribution<Value> value(0, 40);
  Relation batched("b", 3), single("s", 3);
  batched.index_for({1});
  single.index_for({1});
  for (std::size_t n : {0u, 1u, 15u, 16u, 17u, 33u, 200u, 1000u, 3u}) {
    std::vector<Value> tuples(3 * n);
    for (auto& v : tuples) v = value(rng);
    std::vector<char> expected(n);
    std::size_t expected_new = 0;
    for (std::size_t i = 0; i < n; ++i) expected_new += expected[i] = single.insert(tuples.data() + 3 * i);
    std::unique_ptr<bool[]> fresh(new bool[n + 1]);
    EXPECT_EQ(batched.insert_batch(tuples.data(), n, fresh.get()), expected_new);
    for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(fresh[i], expected[i] != 0) << "tuple " << i << " of " << n;
    if (n % 2 == 1) {  // a single insertion between batches
      Value t[3] = {value(rng), value(rng), value(rng)};
      EXPECT_EQ(batched.insert(t), single.insert(t));
    }
  }
  ASSERT_EQ(batched.size(), single.size());
  for (TupleId id = 0; id < single.size(); ++id) EXPECT_EQ(tuple_of(batched, id), tuple_of(single, id));
  for (Value k = 0; k <= 40; ++k) EXPECT_EQ(chain(batched, 0, {k}), chain(single, 0, {k}));
}

TEST(RelationTest, DeclaredIndexIsBuiltOnItsFirstLookupAndMaintainedAfter) {
  Relation r("edge", 2);
  std::uint32_t ix = r.index_for({1});
  for (Value i = 0; i < 100; ++i) {
    Value t[2] = {i, i % 7};
    r.insert(t);
  }
  EXPECT_FALSE(r.index(ix).built());
  std::size_t before = r.memory_bytes();
  auto threes = chain(r, ix, {3});
  EXPECT_TRUE(r.index(ix).built());
  EXPECT_GT(r.memory_bytes(), before);
  EXPECT_EQ(threes, (std::vector<TupleId>{94, 87, 80, 73, 66, 59, 52, 45, 38, 31, 24, 17, 10, 3}));
  Value t[2] = {500, 3};
  TupleId id;
  ASSERT_TRUE(r.insert(t, &id));
  EXPECT_EQ(chain(r, ix, {3}).front(), id);
  // A relation made like it declares the index but has built nothing.
  auto other = r.empty_like();
  EXPECT_FALSE(other->index(ix).built());
}

TEST(RelationTest, LargeSetFindsEveryTupleThroughItsGrowths) {
  // A set grown many times: every tuple is still found, duplicates (single and batched) are still
  // refused, removed ones are found only by older readers, and compaction keeps the rest.
  Relation r("big", 2);
  const Value n = 150000;
  for (Value i = 0; i < n; ++i) {
    Value t[2] = {i, i * 7 + 1};
    ASSERT_TRUE(r.insert(t));
  }
  std::vector<Value> again;
  for (Value i = 0; i < n; i += 3) again.insert(again.end(), {i, i * 7 + 1});
  EXPECT_EQ(r.insert_batch(again.data(), again.size() / 2), 0u);
  for (Value i = 0; i < n; ++i) {
    Value t[2] = {i, i * 7 + 1};
    ASSERT_EQ(r.find(t), i);
    Value u[2] = {i, i * 7};
    ASSERT_EQ(r.find(u), kNoTuple);
  }
  std::uint32_t log = r.log_size();
  for (Value i = 0; i < n; i += 2) r.remove(i);
  Value even[2] = {10, 71}, odd[2] = {11, 78};
  EXPECT_EQ(r.find(even), kNoTuple);
  EXPECT_EQ(r.find_visible(even, log), 10u);
  EXPECT_EQ(r.find(odd), 11u);
  std::vector<TupleId> kept;
  r.compact(&kept);
  ASSERT_EQ(r.size(), static_cast<TupleId>(n / 2));
  for (TupleId id = 0; id < r.size(); ++id) ASSERT_EQ(r.find(r.tuple(id)), id);
  EXPECT_EQ(r.find(even), kNoTuple);
}

// The index in its two parts (ColumnIndex): packed on its first lookup, new tuples linked, packed
// again by settle_indexes() once the linked part has outgrown it. At every stage each key's walk
// gives exactly its tuples, newest first, removed ones included, across both parts; ahead()
// names a tuple of the walk still to come.
TEST(RelationTest, IndexWalksAgreeWithAModelAcrossPackedAndLinkedParts) {
  Relation r("r", 2);
  std::uint32_t ix = r.index_for({1});
  std::mt19937 rng(11);
  std::vector<std::vector<TupleId>> model(40);  // per key, its ids ascending
  auto check = [&](const char* stage) {
    for (Value key = 0; key < model.size() + 3; ++key) {
      std::vector<TupleId> expected;
      if (key < model.size()) expected.assign(model[key].rbegin(), model[key].rend());
      std::vector<TupleId> walked;
      for (KeyWalk w = r.walk(ix, &key); !w.done(); w.advance()) {
        walked.push_back(w.id());
        TupleId a = w.ahead();
        if (a != kNoTuple) {
          EXPECT_LT(a, w.id()) << stage;
          EXPECT_EQ(r.tuple(a)[1], key) << stage;
        }
      }
      ASSERT_EQ(walked, expected) << stage << ", key " << key;
      bool present = std::any_of(expected.begin(), expected.end(), [&](TupleId id) { return r.alive(id); });
      EXPECT_EQ(r.any_with_key(ix, &key), present) << stage;
    }
  };
  auto insert_some = [&](int n, Value keys) {
    for (int i = 0; i < n; ++i) {
      Value t[2] = {static_cast<Value>(rng() % 100000), static_cast<Value>(rng() % keys)};
      TupleId id;
      if (r.insert(t, &id)) model[t[1]].push_back(id);
    }
  };
  insert_some(300, 5);
  EXPECT_FALSE(r.index(ix).built());
  check("packed on the first lookup");
  insert_some(200, 40);  // new keys and old ones, into the linked part
  for (TupleId id = 0; id < r.id_end(); id += 7) r.remove(id);
  check("packed and linked, with removals");
  r.settle_indexes();  // 200 linked against 300 packed: stays as it is
  check("settled early");
  insert_some(2000, 40);
  r.settle_indexes();  // packs everything
  check("packed again");
  insert_some(50, 40);
  check("packed again and linked");
  std::vector<TupleId> kept;
  r.compact(&kept);
  for (auto& ids : model) {
    std::vector<TupleId> renumbered;
    for (TupleId id : ids) {
      auto it = std::lower_bound(kept.begin(), kept.end(), id);
      if (it != kept.end() && *it == id) renumbered.push_back(static_cast<TupleId>(it - kept.begin()));
    }
    ids.swap(renumbered);
  }
  check("compacted");
}

// Threads insert overlapping sets of tuples at once, in two phases with a growth of the set
// between them (as a split round does when its room runs out), while a built index waits for
// the close. Afterwards the ids are dense, each tuple is found under its id, and the index lists
// every tuple.
// With `sealed`, the tuples stored before are sealed first (the threads find them in the sealed
// prefix, the index is packed again).
void concurrent_insertion_case(bool sealed) {
  Relation r("r", 2);
  const std::uint32_t ix = r.index_for({0});
  std::set<std::vector<Value>> model;
  for (Value i = 0; i < 500; ++i) {
    Value t[2] = {i % 37, i};
    r.insert(t);
    model.insert({t[0], t[1]});
  }
  ASSERT_NE(r.lookup(ix, std::vector<Value>{3}.data()), kNoTuple);  // built
  const TupleId before = r.id_end();
  if (sealed) r.seal(before);
  constexpr unsigned kThreads = 4;
  std::vector<std::vector<std::vector<Value>>> work(kThreads);
  std::mt19937 rng(5);
  for (unsigned k = 0; k < kThreads; ++k)
    for (int i = 0; i < 3000; ++i) {
      // Values shared between the threads (and with the tuples stored before) give duplicates.
      std::vector<Value> t = {static_cast<Value>(rng() % 37), static_cast<Value>(rng() % 4000)};
      work[k].push_back(t);
      model.insert(t);
    }
  std::vector<Relation::IdBlock> blocks(kThreads);
  std::vector<std::size_t> added(kThreads, 0);
  // Each thread stops at the first tuple that finds no room; the rest wait for the growth.
  std::vector<std::size_t> done(kThreads, 0);
  auto phase = [&](unsigned k) {
    for (; done[k] < work[k].size(); ++done[k]) {
      const Value* t = work[k][done[k]].data();
      Relation::Added a = r.insert_concurrent(t, blocks[k]);
      if (a == Relation::Added::Full) return;
      added[k] += a == Relation::Added::New;
    }
  };
  r.open_concurrent();
  int growths = 0;
  while (true) {
    std::vector<std::thread> threads;
    for (unsigned k = 0; k < kThreads; ++k) threads.emplace_back(phase, k);
    for (auto& t : threads) t.join();
    bool left = false;
    for (unsigned k = 0; k < kThreads; ++k) left |= done[k] < work[k].size();
    if (!left) break;
    r.grow_concurrent();
    ++growths;
  }
  EXPECT_GT(growths, 0);
  std::vector<std::pair<TupleId, TupleId>> moved;
  r.close_concurrent(blocks, &moved);
  std::size_t total = 0;
  for (std::size_t a : added) total += a;
  EXPECT_EQ(r.id_end(), before + total);
  EXPECT_EQ(r.size(), model.size());
  std::set<std::vector<Value>> stored;
  for (TupleId id = 0; id < r.id_end(); ++id) {
    auto t = tuple_of(r, id);
    EXPECT_TRUE(stored.insert(t).second) << "tuple stored twice";
    EXPECT_EQ(r.find(t.data()), id);
  }
  EXPECT_EQ(stored, model);
  for (auto [from, to] : moved) {
    EXPECT_GE(from, r.id_end());
    EXPECT_LT(to, r.id_end());
  }
  for (Value key = 0; key < 37; ++key) {
    std::size_t expected = 0;
    for (const auto& t : model) expected += t[0] == key;
    EXPECT_EQ(chain(r, ix, {key}).size(), expected) << key;
  }
  // An ordinary insertion afterwards continues from the dense end.
  Value fresh[2] = {99, 99};
  TupleId id;
  ASSERT_TRUE(r.insert(fresh, &id));
  EXPECT_EQ(id, before + total);
  EXPECT_EQ(r.sealed_end(), sealed ? before : 0);
}

TEST(RelationTest, ConcurrentInsertionFromThreadsLeavesDenseIdsAndFindsEveryTuple) { concurrent_insertion_case(false); }

TEST(RelationTest, ThreadsInsertAfterASealAndFindTheSealedTuples) { concurrent_insertion_case(true); }

// Every stored tuple, by id.
std::vector<std::vector<Value>> all_tuples(const Relation& r) {
  std::vector<std::vector<Value>> out;
  for (TupleId id = 0; id < r.id_end(); ++id) out.push_back(tuple_of(r, id));
  return out;
}

TEST(RelationTest, SealingPermutesOnlyTheIdsBelowItsLimitAndFindsEveryTuple) {
  Relation r("r", 3);
  const std::uint32_t ix = r.index_for({1});
  std::mt19937 rng(11);
  std::set<std::vector<Value>> model;
  auto add = [&](int n) {
    for (int i = 0; i < n; ++i) {
      std::vector<Value> t = {static_cast<Value>(rng() % 50), static_cast<Value>(rng() % 300),
                              static_cast<Value>(rng() % 20)};
      EXPECT_EQ(r.insert(t.data()), model.insert(t).second);
    }
  };
  add(20000);
  ASSERT_NE(r.lookup(ix, std::vector<Value>{7}.data()), kNoTuple);  // the index is built
  const TupleId n = r.id_end();
  // Too few tuples to seal, too many left after them, or room in the set: not due.
  EXPECT_FALSE(r.seal_due(Relation::kMinSeal - 1, 0));
  EXPECT_FALSE(r.seal_due(15000, 5000));
  EXPECT_FALSE(r.seal_due(18000, 2000));  // 20,000 tuples in 32,768 slots: room for 2,000 more
  auto before = all_tuples(r);
  r.seal(18000);  // the tuples grouped in place
  EXPECT_EQ(r.sealed_end(), 18000u);
  EXPECT_EQ(r.id_end(), n);
  auto after = all_tuples(r);
  // Below the limit the same tuples in another order; from it on, the same ids.
  EXPECT_NE(std::vector(after.begin(), after.begin() + 18000), std::vector(before.begin(), before.begin() + 18000));
  EXPECT_EQ(std::set(after.begin(), after.begin() + 18000), std::set(before.begin(), before.begin() + 18000));
  EXPECT_EQ(std::vector(after.begin() + 18000, after.end()), std::vector(before.begin() + 18000, before.end()));
  EXPECT_FALSE(r.seal_due(18000 + 100, 30000));  // an eighth of the prefix is needed to seal again

  auto check = [&]() {
    ASSERT_EQ(r.size(), model.size());
    for (TupleId id = 0; id < r.id_end(); ++id) {
      auto t = tuple_of(r, id);
      ASSERT_EQ(r.find(t.data()), id);
      TupleId found = kNoTuple;
      EXPECT_FALSE(r.insert(t.data(), &found));
      EXPECT_EQ(found, id);
    }
    std::vector<TupleId> ids(r.id_end());
    std::vector<Value> flat;
    for (TupleId id = 0; id < r.id_end(); ++id) flat.insert(flat.end(), r.tuple(id), r.tuple(id) + 3);
    r.find_batch(flat.data(), r.id_end(), ids.data());
    for (TupleId id = 0; id < r.id_end(); ++id) ASSERT_EQ(ids[id], id);
    for (Value a = 0; a < 60; a += 7) {
      std::vector<Value> absent = {a, 301, 0};
      EXPECT_EQ(r.find(absent.data()), kNoTuple);
    }
    for (Value key = 0; key < 300; key += 13) {
      std::set<TupleId> listed;
      for (TupleId id : chain(r, ix, {key})) {
        EXPECT_EQ(r.tuple(id)[1], key);
        listed.insert(id);
      }
      std::size_t expected = 0;
      for (const auto& t : model) expected += t[1] == key;
      EXPECT_EQ(listed.size(), expected) << key;
    }
  };
  check();
  // Fewer tuples than the prefix are merged into it: with as many buckets as before, then with
  // more (the prefix regrouped first), then more than the prefix, grouped in place.
  for (int more : {5000, 12000, 60000}) {
    add(more);
    r.seal(r.id_end());
    EXPECT_EQ(r.sealed_end(), r.id_end());
    check();
  }
  // Removal after sealing: the sealed tuple is no longer found, a new copy of it is; no seal
  // while a tuple is removed (the marks are by id).
  auto t = tuple_of(r, 5);
  r.remove(5);
  model.erase(t);
  EXPECT_EQ(r.find(t.data()), kNoTuple);
  EXPECT_EQ(r.find_visible(t.data(), 0), 5u);
  TupleId again;
  ASSERT_TRUE(r.insert(t.data(), &again));
  model.insert(t);
  EXPECT_EQ(r.find(t.data()), again);
  add(10000);
  EXPECT_FALSE(r.seal_due(r.id_end(), 30000));
  r.compact();
  EXPECT_EQ(r.sealed_end(), 0u);
  check();
  r.seal(r.id_end());
  check();
}

TEST(RelationTest, ASealIsDueWhenTheSetCouldNotTakeAnotherRound) {
  Relation r("r", 1);
  for (Value i = 0; i < 24000; ++i) r.insert(&i);  // 32,768 slots: room for 576 more
  EXPECT_TRUE(r.seal_due(23000, 1000));            // a round of 1,000 would not fit
  EXPECT_FALSE(r.seal_due(23000, 500));            // one of 500 would
  EXPECT_FALSE(r.seal_due(20000, 4000));           // 4,000 left in the set: more than an eighth
  r.seal(23000);
  EXPECT_EQ(r.sealed_end(), 23000u);
  EXPECT_FALSE(r.seal_due(24000, 1000000));  // 1,000 more are not an eighth of the prefix
  r.remove(3);
  for (Value i = 24000; i < 40000; ++i) r.insert(&i);
  EXPECT_FALSE(r.seal_due(39000, 1000000));  // removed tuples are marked by id
}

}  // namespace
}  // namespace restock::reasoner
