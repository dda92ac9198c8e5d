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

}  // namespace
}  // namespace restock::reasoner
