// Unit tests of the SQLite and gzip formats: a relation written with IO=sqlite reads back (through
// the table reader and through a second engine) with the same tuples, types kept; an eqrel's
// closure and records are written as their values.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "reasoner/engine.h"
#include "reasoner/io_formats.h"
#include "reasoner/profile.h"

namespace restock::reasoner {
namespace {

namespace fs = std::filesystem;

fs::path scratch_dir(const std::string& name) {
  fs::path dir = fs::temp_directory_path() / ("restock-io-" + name + "-" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(IoFormats, SqliteOutputReadsBack) {
  fs::path dir = scratch_dir("sqlite");
  Engine writer;
  ASSERT_TRUE(writer.load_string(R"(
    .decl p(name: symbol, n: number, w: float)
    p("a b", -3, 0.5). p("c", 7, 2.25).
    .decl eq(x: number, y: number) eqrel
    eq(1, 2).
    .output p(IO=sqlite, dbname="out.db")
    .output eq(IO=sqlite, dbname="out.db", name="pairs")
  )"));
  writer.set_output_dir(dir.string());
  ASSERT_TRUE(writer.evaluate());
  std::ostringstream out;
  ASSERT_TRUE(writer.write_outputs(out));

  std::vector<std::vector<std::string>> rows;
  std::string error;
  ASSERT_TRUE(sqlite_read_table((dir / "out.db").string(), "p", 3, rows, error)) << error;
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0], (std::vector<std::string>{"a b", "-3", "0.5"}));
  EXPECT_EQ(rows[1], (std::vector<std::string>{"c", "7", "2.25"}));
  rows.clear();
  ASSERT_TRUE(sqlite_read_table((dir / "out.db").string(), "pairs", 2, rows, error)) << error;
  EXPECT_EQ(rows.size(), 4u);  // (1,1) (1,2) (2,1) (2,2)

  Engine reader;
  ASSERT_TRUE(reader.load_string(R"(
    .decl p(name: symbol, n: number, w: float)
    .input p(IO=sqlite, dbname="out.db")
    .decl big(name: symbol)
    big(N) :- p(N, X, W), X > 0, W > 2.0.
  )"));
  reader.set_fact_dir(dir.string());
  ASSERT_TRUE(reader.evaluate());
  auto big = reader.text_tuples("big");
  ASSERT_EQ(big.size(), 1u);
  EXPECT_EQ(big[0][0], "c");
  fs::remove_all(dir);
}

TEST(IoFormats, SqliteErrorsAreReported) {
  fs::path dir = scratch_dir("sqlite-errors");
  std::vector<std::vector<std::string>> rows;
  std::string error;
  EXPECT_FALSE(sqlite_read_table((dir / "missing.db").string(), "t", 1, rows, error));
  EXPECT_NE(error.find("cannot open SQLite database"), std::string::npos) << error;

  Engine e;
  ASSERT_TRUE(e.load_string(R"(
    .decl p(n: number)
    .input p(IO=sqlite, dbname="missing.db")
  )"));
  e.set_fact_dir(dir.string());
  EXPECT_FALSE(e.evaluate());
  EXPECT_TRUE(e.diagnostics().has_errors());
  fs::remove_all(dir);
}

TEST(IoFormats, GunzipOfAPlainFileIsItsText) {
  fs::path dir = scratch_dir("gz");
  {
    std::ofstream f(dir / "plain.txt");
    f << "1\t2\n";
  }
  std::string text, error;
  ASSERT_TRUE(gunzip_file((dir / "plain.txt").string(), text, error)) << error;
  EXPECT_EQ(text, "1\t2\n");
  EXPECT_FALSE(gunzip_file((dir / "none.gz").string(), text, error));
  fs::remove_all(dir);
}

TEST(Profile, CountsRoundsRunsAndTuplesPerRule) {
  fs::path dir = scratch_dir("profile");
  Engine e;
  e.set_profile(true);
  ASSERT_TRUE(e.load_string(R"(
    .decl edge(a: number, b: number)
    edge(1, 2). edge(2, 3). edge(3, 4).
    .decl path(a: number, b: number)
    path(X, Y) :- edge(X, Y).
    path(X, Z) :- path(X, Y), edge(Y, Z).
  )"));
  ASSERT_TRUE(e.evaluate());
  {
    std::ofstream out(dir / "p.prof");
    ASSERT_TRUE(e.write_profile(out));
  }
  std::vector<ProfileEntry> entries;
  std::string error;
  ASSERT_TRUE(read_profile((dir / "p.prof").string(), entries, error)) << error;
  std::uint64_t base = 0, step = 0, rounds = 0;
  for (const auto& x : entries) {
    if (x.kind == "rule" && x.text == "path(X, Y) :- edge(X, Y).") base = x.tuples;
    if (x.kind == "rule" && x.text == "path(X, Z) :- path(X, Y), edge(Y, Z).") step = x.tuples;
    if (x.kind == "stratum" && x.where == "path") rounds = x.count;
  }
  EXPECT_EQ(base, 3u);  // (1,2) (2,3) (3,4)
  EXPECT_EQ(step, 3u);  // (1,3) (2,4) (1,4)
  // Rounds with new input: the facts (3 paths), 2 new paths, 1 new path, then nothing new.
  EXPECT_EQ(rounds, 4u);
  Engine off;
  std::ostringstream none;
  EXPECT_FALSE(off.write_profile(none));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace restock::reasoner
