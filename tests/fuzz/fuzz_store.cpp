// libFuzzer target: the store's product list and world loaders (reasoner/knowledge/store.cpp). The
// first byte chooses the loader (even: the product list, odd: world.yaml); the rest is the file.
// What they read is also turned into what the knowledge base gets (the weights' text, the world's
// names), and every message is formatted, as restock does.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "reasoner/knowledge/store.h"

using namespace restock;

namespace {

std::string dir;

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  char pattern[] = "/tmp/restock-fuzz-store-XXXXXX";
  if (!mkdtemp(pattern)) std::abort();
  dir = pattern;
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  bool world = (data[0] & 1) != 0;
  std::string path = dir + (world ? "/world.yaml" : "/products.tsv");
  {
    std::ofstream file(path, std::ios::binary | std::ios::trunc);
    file.write(reinterpret_cast<const char*>(data + 1), static_cast<std::streamsize>(size - 1));
  }
  reasoner::Diagnostics diag;
  if (world) {
    if (auto w = knowledge::load_world(path, diag)) {
      for (const auto& t : w->tables) {
        // A world that loads is consistent: every table stands at a waypoint of the world.
        if (!w->waypoint(t.waypoint)) std::abort();
      }
      for (const auto& r : w->robots)
        if (!w->waypoint(r.start)) std::abort();
      if (!w->table(w->delivery_table)) std::abort();
    }
  } else {
    std::vector<knowledge::RejectedRow> rejected;
    auto rows = knowledge::load_products(path, diag, rejected);
    for (const auto& r : rows) {
      // A row read is a product the knowledge base takes: a tag, a class, a weight it reads.
      double kg = 0;
      if (r.tag.empty() || r.class_name.empty() || !knowledge::weight_problem(std::to_string(r.weight_kg), kg).empty())
        std::abort();
    }
  }
  (void)diag.format_all();
  return 0;
}
