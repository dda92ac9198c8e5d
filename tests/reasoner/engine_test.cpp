// Unit tests of the engine: evaluation, queries, explanations, incremental updates (checked
// against evaluation from scratch), change tracking, fact files and outputs.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "reasoner/engine.h"
#include "reasoner/relation.h"

namespace restock::reasoner {
namespace {

namespace fs = std::filesystem;

// Tuples of a relation as atom texts, in the engine's order.
std::vector<std::string> rows(Engine& e, const std::string& relation) {
  std::vector<std::string> out;
  for (const auto& t : e.tuples(relation)) out.push_back(e.format_atom(relation, t));
  return out;
}

// Rows of a query answer, each as "v1 v2" (symbols unquoted).
std::vector<std::string> answers(Engine& e, const QueryResult& r) {
  std::vector<std::string> out;
  for (const auto& row : r.rows) {
    std::string s;
    for (std::size_t i = 0; i < row.size(); ++i) s += (i ? " " : "") + e.format_value(row[i], r.types[i]);
    out.push_back(s);
  }
  return out;
}

bool contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

std::string read_file(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class TempDir {
 public:
  TempDir() {
    static int counter = 0;
    path_ = fs::temp_directory_path() /
            ("restock_engine_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(path_ / name, std::ios::binary) << text;
    return (path_ / name).string();
  }
  const fs::path& path() const { return path_; }
  std::string str() const { return path_.string(); }

 private:
  fs::path path_;
};

const char* kTc = R"(
.decl edge(x:number, y:number)
.decl path(x:number, y:number)
path(X, Y) :- edge(X, Y).
path(X, Z) :- path(X, Y), edge(Y, Z).
.output path
)";

// Loads `text` and evaluates; fails the test on any error.
void load(Engine& e, const std::string& text) {
  e.set_warnings(false);
  ASSERT_TRUE(e.load_string(text, "prog.dl")) << e.diagnostics().format_all();
  ASSERT_TRUE(e.evaluate()) << e.diagnostics().format_all();
}

// ----------------------------------------------------------------------------------------------
// Evaluation

TEST(EngineTest, TransitiveClosureFromProgramFacts) {
  Engine e;
  load(e, std::string(kTc) + "edge(1, 2). edge(2, 3). edge(3, 4).\n");
  EXPECT_EQ(rows(e, "path"), (std::vector<std::string>{"path(1, 2)", "path(1, 3)", "path(1, 4)", "path(2, 3)",
                                                       "path(2, 4)", "path(3, 4)"}));
  EXPECT_EQ(rows(e, "edge").size(), 3u);
  ASSERT_NE(e.relation("path"), nullptr);
  EXPECT_EQ(e.relation("path")->size(), 6u);
  EXPECT_EQ(e.relation("nope"), nullptr);
  EXPECT_TRUE(e.tuples("nope").empty());
  EXPECT_GE(e.stats().iterations, 3u);
  EXPECT_EQ(e.stats().strata_evaluated, 1u);
}

TEST(EngineTest, TuplesAreSortedByColumnTypes) {
  Engine e;
  load(e,
       ".decl s(x:symbol, n:number)\n.decl t(x:symbol, n:number)\n"
       "s(\"pear\", 3). s(\"apple\", -1). s(\"apple\", 10). s(\"Zed\", 0).\nt(X, N) :- s(X, N).\n");
  EXPECT_EQ(rows(e, "t"),
            (std::vector<std::string>{"t(\"Zed\", 0)", "t(\"apple\", -1)", "t(\"apple\", 10)", "t(\"pear\", 3)"}));
}

TEST(EngineTest, ArithmeticStringFunctorsAndFloats) {
  Engine e;
  load(e, R"(
.decl n(x:number)
.decl r(a:number, b:number, c:number, d:number)
.decl s(x:symbol, l:number)
.decl f(x:float)
.decl u(x:unsigned)
n(7). n(-3).
r(X, X * 2 + 1, X / 2, X % 3) :- n(X).
s(cat("a", to_string(X)), strlen(cat("xy", to_string(X)))) :- n(X).
f(to_float(X) / 2.0) :- n(X).
u(to_unsigned(X) + 1u) :- n(X), X > 0.
)");
  EXPECT_EQ(rows(e, "r"), (std::vector<std::string>{"r(-3, -5, -1, 0)", "r(7, 15, 3, 1)"}));
  EXPECT_EQ(rows(e, "s"), (std::vector<std::string>{"s(\"a-3\", 4)", "s(\"a7\", 3)"}));
  EXPECT_EQ(rows(e, "f"), (std::vector<std::string>{"f(-1.5)", "f(3.5)"}));
  EXPECT_EQ(rows(e, "u"), (std::vector<std::string>{"u(8)"}));
}

TEST(EngineTest, ArithmeticPrecedenceAsInSouffle) {
  Engine e;
  load(e, R"(
.decl r(label:symbol, v:number)
.decl x(v:number)
x(3).
r("mul_over_add", 2 + 3 * 4).
r("pow_right", 2 ^ 3 ^ 2).
r("neg_const_pow", -2 ^ 2).
r("paren_neg_pow", (-2) ^ 2).
r("neg_var_pow", V) :- x(X), V = -X ^ 2.
r("shift_over_band", 6 band 3 bshl 1).
r("add_over_shift", 1 bshl 2 + 1).
r("band_over_bor", 1 bor 6 band 3).
)");
  EXPECT_EQ(rows(e, "r"),
            (std::vector<std::string>{"r(\"add_over_shift\", 8)", "r(\"band_over_bor\", 3)", "r(\"mul_over_add\", 14)",
                                      "r(\"neg_const_pow\", -4)", "r(\"neg_var_pow\", -9)", "r(\"paren_neg_pow\", 4)",
                                      "r(\"pow_right\", 512)", "r(\"shift_over_band\", 6)"}));
}

TEST(EngineTest, IntegerLiteralsTakeTheColumnTypeOfTheirVariable) {
  Engine e;
  load(e,
       ".decl n(x:number)\n.decl f(x:float)\n.decl g(x:float)\n.decl h(x:float, y:float)\nn(1).\n"
       "f(X) :- X = 3.\ng(X) :- n(_), X = 2 + 1, X > 2.5.\nh(X, Y) :- X = 1, Y = X / 4.\n");
  EXPECT_EQ(rows(e, "f"), (std::vector<std::string>{"f(3)"}));
  EXPECT_EQ(rows(e, "g"), (std::vector<std::string>{"g(3)"}));
  EXPECT_EQ(rows(e, "h"), (std::vector<std::string>{"h(1, 0.25)"}));
}

TEST(EngineTest, LargeUnsignedLiterals) {
  Engine e;
  load(e, ".decl u(v:unsigned)\nu(4000000000).\nu(4294967295).\nu(3000000000u).\n.decl n(v:number)\nn(-2147483648).\n");
  EXPECT_EQ(rows(e, "u"), (std::vector<std::string>{"u(3000000000)", "u(4000000000)", "u(4294967295)"}));
  EXPECT_EQ(rows(e, "n"), (std::vector<std::string>{"n(-2147483648)"}));
}

TEST(EngineTest, DivisionByZeroDropsTheTuple) {
  Engine e;
  load(e, ".decl n(x:number)\n.decl q(x:number)\nn(0). n(2).\nq(10 / X) :- n(X).\n");
  EXPECT_EQ(rows(e, "q"), (std::vector<std::string>{"q(5)"}));
}

TEST(EngineTest, StratifiedNegationAndAggregates) {
  Engine e;
  load(e, R"(
.decl node(x:number)
.decl edge(x:number, y:number)
.decl reach(x:number)
.decl unreached(x:number)
.decl deg(x:number, n:number)
.decl total(s:number)
.decl maxdeg(n:number)
.decl mean_deg(m:float)
node(1). node(2). node(3). node(4).
edge(1, 2). edge(2, 3). edge(1, 3). edge(4, 4).
reach(1).
reach(Y) :- reach(X), edge(X, Y).
unreached(X) :- node(X), !reach(X).
deg(X, N) :- node(X), N = count : { edge(X, _) }.
total(S) :- S = sum N : { deg(_, N) }.
maxdeg(M) :- M = max N : deg(_, N).
mean_deg(M) :- M = mean N : { deg(_, N) }.
)");
  EXPECT_EQ(rows(e, "reach"), (std::vector<std::string>{"reach(1)", "reach(2)", "reach(3)"}));
  EXPECT_EQ(rows(e, "unreached"), (std::vector<std::string>{"unreached(4)"}));
  EXPECT_EQ(rows(e, "deg"), (std::vector<std::string>{"deg(1, 2)", "deg(2, 1)", "deg(3, 0)", "deg(4, 1)"}));
  EXPECT_EQ(rows(e, "total"), (std::vector<std::string>{"total(4)"}));
  EXPECT_EQ(rows(e, "maxdeg"), (std::vector<std::string>{"maxdeg(2)"}));
  EXPECT_EQ(rows(e, "mean_deg"), (std::vector<std::string>{"mean_deg(1)"}));
}

TEST(EngineTest, MinAndMaxOfAnEmptySetGiveNoTuple) {
  Engine e;
  load(e,
       ".decl v(x:number)\n.decl lo(x:number)\n.decl c(n:number)\n"
       "lo(M) :- M = min X : { v(X) }.\nc(N) :- N = count : { v(_) }.\n");
  EXPECT_TRUE(rows(e, "lo").empty());
  EXPECT_EQ(rows(e, "c"), (std::vector<std::string>{"c(0)"}));
}

TEST(EngineTest, NullaryRelations) {
  Engine e;
  load(e,
       ".decl e(x:number)\n.decl some()\n.decl none()\n.decl both(x:number)\n"
       "e(1).\nsome() :- e(_).\nnone() :- e(X), X > 5.\nboth(X) :- e(X), some(), !none().\n");
  EXPECT_EQ(rows(e, "some"), (std::vector<std::string>{"some()"}));
  EXPECT_TRUE(rows(e, "none").empty());
  EXPECT_EQ(rows(e, "both"), (std::vector<std::string>{"both(1)"}));
  EXPECT_EQ(e.holds("some()"), std::optional<bool>(true));
  EXPECT_EQ(e.holds("none()"), std::optional<bool>(false));
}

TEST(EngineTest, LoadErrorsAreReportedAndEvaluateFails) {
  Engine e;
  e.set_warnings(false);
  EXPECT_TRUE(e.load_string(".decl r(x:number)\nr(X) :- s(X).\n", "bad.dl"));  // parses fine
  EXPECT_FALSE(e.evaluate());
  ASSERT_TRUE(e.diagnostics().has_errors());
  EXPECT_TRUE(contains(e.diagnostics().format_all(), "bad.dl:2:9: error: undeclared relation 's'"))
      << e.diagnostics().format_all();
}

// ----------------------------------------------------------------------------------------------
// Queries

TEST(EngineTest, QueryWithBoundArguments) {
  Engine e;
  load(e, std::string(kTc) + "edge(1, 2). edge(2, 3). edge(3, 4). edge(5, 1).\n");
  auto q = e.query("path(1, X)");
  ASSERT_TRUE(q) << e.diagnostics().format_all();
  EXPECT_EQ(q->variables, std::vector<std::string>{"X"});
  EXPECT_EQ(q->types, std::vector<BaseType>{BaseType::Number});
  EXPECT_EQ(answers(e, *q), (std::vector<std::string>{"2", "3", "4"}));

  auto both = e.query("path(X, 4), edge(Y, X).");
  ASSERT_TRUE(both);
  EXPECT_EQ(both->variables, (std::vector<std::string>{"X", "Y"}));
  EXPECT_EQ(answers(e, *both), (std::vector<std::string>{"1 5", "2 1", "3 2"}));

  auto ground = e.query("path(5, 4)");
  ASSERT_TRUE(ground);
  EXPECT_TRUE(ground->variables.empty());
  EXPECT_EQ(ground->rows.size(), 1u);  // one empty row: it holds
  auto none = e.query("path(4, 5)");
  ASSERT_TRUE(none);
  EXPECT_TRUE(none->rows.empty());
}

TEST(EngineTest, QueryWithNegationComparisonsAndWildcards) {
  Engine e;
  load(e, std::string(kTc) + "edge(1, 2). edge(2, 3). edge(3, 1). edge(4, 5).\n");
  auto q = e.query("path(X, Y), !path(Y, X)");
  ASSERT_TRUE(q) << e.diagnostics().format_all();
  EXPECT_EQ(answers(e, *q), (std::vector<std::string>{"4 5"}));
  auto lt = e.query("path(X, Y), X < Y, Y > 2");
  ASSERT_TRUE(lt);
  EXPECT_EQ(answers(e, *lt), (std::vector<std::string>{"1 3", "2 3", "4 5"}));
  auto wild = e.query("edge(X, _), !edge(_, X)");
  ASSERT_TRUE(wild);
  EXPECT_EQ(answers(e, *wild), (std::vector<std::string>{"4"}));
  auto expr = e.query("edge(X, Y), Z = X + Y, Z >= 5");
  ASSERT_TRUE(expr);
  EXPECT_EQ(expr->variables, (std::vector<std::string>{"X", "Y", "Z"}));
  EXPECT_EQ(answers(e, *expr), (std::vector<std::string>{"2 3 5", "4 5 9"}));
}

TEST(EngineTest, QueryOverSymbolsIsSortedByText) {
  Engine e;
  load(e, ".decl at(item:symbol, bin:symbol)\nat(\"zeta\", \"b1\"). at(\"alpha\", \"b2\"). at(\"mid\", \"b1\").\n");
  auto q = e.query("at(I, \"b1\")");
  ASSERT_TRUE(q);
  EXPECT_EQ(q->types, std::vector<BaseType>{BaseType::Symbol});
  EXPECT_EQ(answers(e, *q), (std::vector<std::string>{"mid", "zeta"}));
}

TEST(EngineTest, BadQueriesReturnNothingWithDiagnostics) {
  Engine e;
  load(e, std::string(kTc) + "edge(1, 2).\n");
  std::size_t errors = e.diagnostics().error_count();
  EXPECT_FALSE(e.query("nope(X)"));
  EXPECT_FALSE(e.query("path(X, Y), Z > X"));        // ungrounded
  EXPECT_FALSE(e.query("path(X)"));                  // arity
  EXPECT_FALSE(e.query("path(X, Y) ; edge(X, Y)"));  // disjunction
  EXPECT_FALSE(e.query("path(X, \"a\")"));           // type
  EXPECT_EQ(e.diagnostics().error_count(), errors + 5) << e.diagnostics().format_all();
}

TEST(EngineTest, Holds) {
  Engine e;
  load(e, std::string(kTc) + "edge(1, 2). edge(2, 3).\n");
  EXPECT_EQ(e.holds("path(1, 3)"), std::optional<bool>(true));
  EXPECT_EQ(e.holds("path(3, 1)."), std::optional<bool>(false));
  EXPECT_EQ(e.holds("edge(1, 2)"), std::optional<bool>(true));
  EXPECT_EQ(e.holds("path(1, 1 + 2)"), std::optional<bool>(true));  // ground expressions are evaluated
  EXPECT_FALSE(e.holds("path(1, X)"));                              // not ground
  EXPECT_FALSE(e.holds("nope(1)"));
  EXPECT_FALSE(e.holds("path(1)"));
}

// ----------------------------------------------------------------------------------------------
// Explanations

TEST(EngineTest, ExplainShowsTheDerivationDownToFacts) {
  Engine e;
  load(e, std::string(kTc) + "edge(1, 2). edge(2, 3). edge(3, 4).\n");
  auto text = e.explain("path(1, 3)");
  ASSERT_TRUE(text) << e.diagnostics().format_all();
  EXPECT_TRUE(contains(*text, "path(1, 3)   [rule prog.dl:5:1]")) << *text;
  EXPECT_TRUE(contains(*text, "path(1, 2)   [rule prog.dl:4:1]")) << *text;
  EXPECT_TRUE(contains(*text, "edge(1, 2)   [fact at prog.dl:7:1]")) << *text;
  EXPECT_TRUE(contains(*text, "edge(2, 3)   [fact at prog.dl:7:13]")) << *text;
  EXPECT_FALSE(contains(*text, "edge(3, 4)")) << *text;
  EXPECT_EQ(text->rfind("path(1, 3)", 0), 0u) << *text;  // the root comes first
}

TEST(EngineTest, ExplainChoosesTheShortestDerivation) {
  Engine e;
  load(e, std::string(kTc) + "edge(1, 2). edge(2, 3). edge(3, 4). edge(1, 4).\n");
  auto text = e.explain("path(1, 4)");
  ASSERT_TRUE(text);
  EXPECT_TRUE(contains(*text, "path(1, 4)   [rule prog.dl:4:1]")) << *text;
  EXPECT_TRUE(contains(*text, "edge(1, 4)")) << *text;
  EXPECT_FALSE(contains(*text, "edge(3, 4)")) << *text;
}

TEST(EngineTest, ExplainShowsNegationsAndComparisons) {
  Engine e;
  load(e,
       ".decl n(x:number)\n.decl bad(x:number)\n.decl good(x:number)\n"
       "n(1). n(2). n(5). bad(2).\ngood(X) :- n(X), !bad(X), X < 3.\n");
  auto text = e.explain("good(1)");
  ASSERT_TRUE(text) << e.diagnostics().format_all();
  EXPECT_TRUE(contains(*text, "good(1)   [rule prog.dl:5:1]")) << *text;
  EXPECT_TRUE(contains(*text, "n(1)   [fact at")) << *text;
  EXPECT_TRUE(contains(*text, "!bad(1)   [no such fact]")) << *text;
  EXPECT_TRUE(contains(*text, "1 < 3   [holds]")) << *text;
}

TEST(EngineTest, ExplainOfAFalseAtomSaysItDoesNotHold) {
  Engine e;
  load(e, std::string(kTc) + "edge(1, 2).\n");
  auto text = e.explain("path(2, 1)");
  ASSERT_TRUE(text);
  EXPECT_TRUE(contains(*text, "path(2, 1) does not hold")) << *text;
  auto vars = e.explain("path(7, X)");
  ASSERT_TRUE(vars);
  EXPECT_TRUE(contains(*vars, "has no answers")) << *vars;
}

TEST(EngineTest, ExplainWithVariablesExplainsEachAnswer) {
  Engine e;
  load(e, std::string(kTc) + "edge(1, 2). edge(2, 3).\n");
  auto text = e.explain("path(1, X)");
  ASSERT_TRUE(text) << e.diagnostics().format_all();
  EXPECT_TRUE(contains(*text, "path(1, 2)   [rule")) << *text;
  EXPECT_TRUE(contains(*text, "path(1, 3)   [rule")) << *text;
  EXPECT_FALSE(contains(*text, "path(2, 3)   [rule")) << *text;
}

// Run in a child process (a death test) so that a crash fails this test only.
TEST(EngineDeathTest, ExplainWithAWildcardExplainsTheMatchingTuples) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        Engine e;
        e.set_warnings(false);
        bool ok = e.load_string(std::string(kTc) + "edge(1, 2). edge(2, 3). edge(5, 6).\n", "prog.dl") && e.evaluate();
        auto text = ok ? e.explain("path(_, 3)") : std::nullopt;
        ok = text && contains(*text, "path(1, 3)   [rule") && contains(*text, "path(2, 3)   [rule") &&
             !contains(*text, "path(5, 6)");
        std::exit(ok ? 0 : 1);
      },
      ::testing::ExitedWithCode(0), "");
}

TEST(EngineTest, ExplainAfterIncrementalUpdates) {
  Engine e;
  load(e, std::string(kTc) + "edge(1, 2).\n");
  ASSERT_TRUE(e.explain("path(1, 2)"));  // provenance on from here
  ASSERT_TRUE(e.add_fact("edge(2, 3)"));
  ASSERT_TRUE(e.add_fact("edge(3, 4)"));
  ASSERT_TRUE(e.evaluate());
  auto text = e.explain("path(1, 4)");
  ASSERT_TRUE(text);
  EXPECT_TRUE(contains(*text, "path(1, 4)   [rule")) << *text;
  EXPECT_TRUE(contains(*text, "edge(3, 4)   [input fact]")) << *text;
  EXPECT_TRUE(contains(*text, "edge(1, 2)   [fact at prog.dl:7:1]")) << *text;
  EXPECT_FALSE(contains(*text, "no derivation found")) << *text;
  ASSERT_TRUE(e.retract_fact("edge(2, 3)"));
  ASSERT_TRUE(e.evaluate());
  auto gone = e.explain("path(1, 4)");
  ASSERT_TRUE(gone);
  EXPECT_TRUE(contains(*gone, "does not hold")) << *gone;
}

// ----------------------------------------------------------------------------------------------
// Incremental updates

// An equivalence relation cannot undo a union: removing the link that joined two classes splits
// them again only if the stratum is evaluated from its input facts (and its change list says so).
TEST(EngineTest, RetractingALinkSplitsAnEquivalenceClass) {
  Engine e;
  load(e,
       ".decl link(a: number, b: number)\n.decl same(a: number, b: number) eqrel\n"
       "same(A, B) :- link(A, B).\n.decl size(n: number)\nsize(N) :- N = count : { same(_, _) }.\n"
       "link(1, 2). link(3, 4).\n");
  ASSERT_TRUE(e.add_fact("link(2, 3)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(rows(e, "size"), (std::vector<std::string>{"size(16)"}));  // one class of four
  e.set_track_changes(true);
  ASSERT_TRUE(e.retract_fact("link(2, 3)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(rows(e, "size"), (std::vector<std::string>{"size(8)"}));  // two classes of two
  auto same = rows(e, "same");
  EXPECT_EQ(std::count(same.begin(), same.end(), "same(1, 3)"), 0);
  EXPECT_EQ(std::count(same.begin(), same.end(), "same(3, 4)"), 1);
  bool size_changed = false;
  for (const auto& rel : e.last_changes().relations) size_changed = size_changed || rel.relation == "size";
  EXPECT_TRUE(size_changed);
}

// A choice-domain relation cannot free a key: when the tuple that took it goes, the next one may.
TEST(EngineTest, RetractingTheChosenTupleLetsAnotherTakeTheKey) {
  Engine e;
  load(e,
       ".decl offer(p: symbol, d: number)\n.decl pick(p: symbol, d: number) choice-domain p\n"
       "pick(P, D) :- offer(P, D).\noffer(\"a\", 1).\n");
  ASSERT_TRUE(e.add_fact("offer(\"a\", 2)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(rows(e, "pick"), (std::vector<std::string>{"pick(\"a\", 1)"}));
  ASSERT_TRUE(e.retract_fact("offer(\"a\", 1)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(rows(e, "pick"), (std::vector<std::string>{"pick(\"a\", 2)"}));
}

TEST(EngineTest, AddFactAndRetractFactUpdateDerivedRelations) {
  Engine e;
  load(e, kTc);
  EXPECT_TRUE(rows(e, "path").empty());
  ASSERT_TRUE(e.add_fact("edge(1, 2)"));
  ASSERT_TRUE(e.add_fact("edge", {"2", "3"}));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(rows(e, "path"), (std::vector<std::string>{"path(1, 2)", "path(1, 3)", "path(2, 3)"}));
  ASSERT_TRUE(e.retract_fact("edge(1, 2)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(rows(e, "path"), (std::vector<std::string>{"path(2, 3)"}));
  ASSERT_TRUE(e.retract_fact("edge", {"2", "3"}));
  ASSERT_TRUE(e.evaluate());
  EXPECT_TRUE(rows(e, "path").empty());
  EXPECT_TRUE(rows(e, "edge").empty());
}

TEST(EngineTest, AddAndRetractErrors) {
  Engine e;
  load(e, std::string(kTc) + "edge(1, 2).\n");
  std::size_t errors = e.diagnostics().error_count();
  EXPECT_FALSE(e.add_fact("nope(1)"));
  EXPECT_FALSE(e.add_fact("edge(1)"));
  EXPECT_FALSE(e.add_fact("edge(1, X)"));
  EXPECT_FALSE(e.add_fact("edge", {"1", "x"}));
  EXPECT_FALSE(e.add_fact("edge", {"1"}));
  EXPECT_EQ(e.diagnostics().error_count(), errors + 5) << e.diagnostics().format_all();
  EXPECT_FALSE(e.retract_fact("edge(5, 6)"));
  EXPECT_TRUE(contains(e.diagnostics().all().back().message, "is not a fact")) << e.diagnostics().format_all();
  EXPECT_FALSE(e.retract_fact("path(1, 2)"));
  EXPECT_TRUE(contains(e.diagnostics().all().back().message, "is derived by rules, not an input fact"))
      << e.diagnostics().format_all();
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(rows(e, "path"), (std::vector<std::string>{"path(1, 2)"}));
}

TEST(EngineTest, RetractingAnInputFactThatIsAlsoDerivedKeepsItDerived) {
  Engine e;
  load(e, std::string(kTc) + "edge(1, 2). edge(2, 3).\n");
  ASSERT_TRUE(e.add_fact("path(1, 3)"));  // an input fact of a relation with rules
  ASSERT_TRUE(e.add_fact("path(7, 8)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(e.holds("path(7, 8)"), std::optional<bool>(true));
  ASSERT_TRUE(e.retract_fact("path(1, 3)"));
  ASSERT_TRUE(e.retract_fact("path(7, 8)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(e.holds("path(1, 3)"), std::optional<bool>(true));
  EXPECT_EQ(e.holds("path(7, 8)"), std::optional<bool>(false));
  EXPECT_EQ(rows(e, "path"), (std::vector<std::string>{"path(1, 2)", "path(1, 3)", "path(2, 3)"}));
}

TEST(EngineTest, InputFactsOfARecursiveRelationFeedItsRules) {
  Engine e;
  load(e, std::string(kTc) + "edge(2, 3).\n");
  ASSERT_TRUE(e.add_fact("path(1, 2)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(rows(e, "path"), (std::vector<std::string>{"path(1, 2)", "path(1, 3)", "path(2, 3)"}));
}

TEST(EngineTest, InsertionOnAMonotoneProgramDoesNotRecompute) {
  Engine e;
  load(e, std::string(kTc) + "edge(1, 2). edge(2, 3).\n");
  EXPECT_EQ(e.stats().strata_recomputed, 1u);  // the first evaluation is from scratch
  ASSERT_TRUE(e.add_fact("edge(3, 4)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(e.stats().strata_evaluated, 1u);
  EXPECT_EQ(e.stats().strata_recomputed, 0u);
  EXPECT_GE(e.stats().iterations, 1u);
  EXPECT_EQ(rows(e, "path").size(), 6u);
  // nothing changed: nothing evaluated
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(e.stats().strata_evaluated, 0u);
  EXPECT_EQ(e.stats().strata_recomputed, 0u);
  // a retraction removes what lost its support, within the stratum: no recomputation
  ASSERT_TRUE(e.retract_fact("edge(1, 2)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(e.stats().strata_evaluated, 1u);
  EXPECT_EQ(e.stats().strata_recomputed, 0u);
  EXPECT_EQ(rows(e, "path"), (std::vector<std::string>{"path(2, 3)", "path(2, 4)", "path(3, 4)"}));
}

TEST(EngineTest, RetractionChecksOnlyWhatTheRemovedFactDerived) {
  Engine e;
  // Two chains 0 -> ... -> 40 and 100 -> ... -> 140, and a shortcut 0 -> 20 beside the first.
  std::string facts;
  for (int i = 0; i < 40; ++i) facts += "edge(" + std::to_string(i) + ", " + std::to_string(i + 1) + "). ";
  for (int i = 100; i < 140; ++i) facts += "edge(" + std::to_string(i) + ", " + std::to_string(i + 1) + "). ";
  load(e, std::string(kTc) + facts + "edge(0, 20).\n");
  ASSERT_EQ(e.relation("path")->size(), 2u * 820u);
  // The shortcut derives no path that the chain does not: only path(0, 20) and what it derived
  // in one step is checked, and all of it stays.
  ASSERT_TRUE(e.retract_fact("edge(0, 20)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(e.relation("path")->size(), 2u * 820u);
  EXPECT_EQ(e.stats().strata_recomputed, 0u);
  EXPECT_GE(e.stats().checked, 1u);
  EXPECT_LE(e.stats().checked, 25u) << "the other chain's paths were checked too";
  // Cutting the second chain in the middle removes the 20 * 21 paths across it (100..119 to
  // 120..140) and checks no path of the first chain.
  ASSERT_TRUE(e.retract_fact("edge(119, 120)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(e.relation("path")->size(), 2u * 820u - 420u);
  EXPECT_EQ(e.stats().removed, 420u);
  EXPECT_EQ(e.stats().revived, 0u);
  EXPECT_EQ(e.stats().checked, 420u);
}

TEST(EngineTest, InsertionIntoOneComponentLeavesTheOtherAlone) {
  Engine e;
  load(e, std::string(kTc) + ".decl f(x:number)\n.decl g(x:number)\ng(X) :- f(X).\nf(1).\nedge(1, 2).\n");
  ASSERT_TRUE(e.add_fact("f(2)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(e.stats().strata_evaluated, 1u);
  EXPECT_EQ(e.stats().strata_recomputed, 0u);
  EXPECT_EQ(rows(e, "g"), (std::vector<std::string>{"g(1)", "g(2)"}));
}

TEST(EngineTest, InsertionSeenByNegationUpdatesThatStratumWithoutRecomputing) {
  Engine e;
  load(e,
       ".decl n(x:number)\n.decl bad(x:number)\n.decl good(x:number)\n.decl both(x:number)\n"
       "n(1). n(2).\ngood(X) :- n(X), !bad(X).\nboth(X) :- n(X), bad(X).\n");
  EXPECT_EQ(rows(e, "good"), (std::vector<std::string>{"good(1)", "good(2)"}));
  ASSERT_TRUE(e.add_fact("bad(2)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(rows(e, "good"), (std::vector<std::string>{"good(1)"}));
  EXPECT_EQ(rows(e, "both"), (std::vector<std::string>{"both(2)"}));
  EXPECT_EQ(e.stats().strata_recomputed, 0u);
  ASSERT_TRUE(e.retract_fact("bad(2)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(rows(e, "good"), (std::vector<std::string>{"good(1)", "good(2)"}));
  EXPECT_TRUE(rows(e, "both").empty());
  EXPECT_EQ(e.stats().strata_recomputed, 0u);
}

TEST(EngineTest, ChangeOfAnAggregatedRelationRecomputesThatStratum) {
  Engine e;
  load(e, ".decl n(x:number)\n.decl total(s:number)\nn(1). n(2).\ntotal(S) :- S = sum X : { n(X) }.\n");
  EXPECT_EQ(rows(e, "total"), (std::vector<std::string>{"total(3)"}));
  ASSERT_TRUE(e.add_fact("n(5)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(rows(e, "total"), (std::vector<std::string>{"total(8)"}));
  EXPECT_EQ(e.stats().strata_recomputed, 1u);
  // a removal and an insertion that cancel out are no change of the aggregate's input
  ASSERT_TRUE(e.retract_fact("n(5)"));
  ASSERT_TRUE(e.add_fact("n(5)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(e.stats().strata_recomputed, 0u);
  EXPECT_EQ(rows(e, "total"), (std::vector<std::string>{"total(8)"}));
}

// The change list as text: "relation: +atom -atom" per relation, in order.
std::string describe_changes(Engine& e) {
  std::string text;
  for (const auto& entry : e.last_changes().relations) {
    text += entry.relation + ":";
    for (const auto& t : entry.added) text += " +" + e.format_atom(entry.relation, t);
    for (const auto& t : entry.removed) text += " -" + e.format_atom(entry.relation, t);
    text += "\n";
  }
  return text;
}

TEST(EngineTest, TrackChangesReportsAddedAndRemovedTuples) {
  Engine e;
  e.set_track_changes(true);
  load(e, std::string(kTc) + "edge(1, 2).\n");
  // the first evaluation: what the program's facts derive
  EXPECT_EQ(describe_changes(e), "path: +path(1, 2)\n");

  // the asserted input fact is in the list, and what it derives
  ASSERT_TRUE(e.add_fact("edge(2, 3)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(describe_changes(e), "edge: +edge(2, 3)\npath: +path(1, 3) +path(2, 3)\n");

  ASSERT_TRUE(e.retract_fact("edge(1, 2)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(describe_changes(e), "edge: -edge(1, 2)\npath: -path(1, 2) -path(1, 3)\n");

  // a change that cancels out reports nothing
  ASSERT_TRUE(e.add_fact("edge(9, 9)"));
  ASSERT_TRUE(e.retract_fact("edge(9, 9)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_TRUE(e.last_changes().empty()) << describe_changes(e);
  // so does asserting a fact that holds already, and retracting and asserting one
  ASSERT_TRUE(e.add_fact("edge(2, 3)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_TRUE(e.last_changes().empty()) << describe_changes(e);
  ASSERT_TRUE(e.retract_fact("edge(2, 3)"));
  ASSERT_TRUE(e.add_fact("edge(2, 3)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_TRUE(e.last_changes().empty()) << describe_changes(e);
}

TEST(EngineTest, TrackChangesShowsTheInputFactOfARelationWithRulesBothWays) {
  Engine e;
  e.set_track_changes(true);
  load(e, ".decl p0(x:number)\n.decl p1(x:number)\n.decl q(x:number)\np0(X) :- q(X).\np1(X) :- p0(X).\n");
  ASSERT_TRUE(e.add_fact("p0(7)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(describe_changes(e), "p0: +p0(7)\np1: +p1(7)\n");
  ASSERT_TRUE(e.retract_fact("p0(7)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(describe_changes(e), "p0: -p0(7)\np1: -p1(7)\n");
  // an input fact that rules also derive: retracting it changes nothing
  ASSERT_TRUE(e.add_fact("q(3)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(describe_changes(e), "p0: +p0(3)\np1: +p1(3)\nq: +q(3)\n");  // in declaration order
  ASSERT_TRUE(e.add_fact("p0(3)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_TRUE(e.last_changes().empty()) << describe_changes(e);
  ASSERT_TRUE(e.retract_fact("p0(3)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_TRUE(e.last_changes().empty()) << describe_changes(e);
  EXPECT_EQ(e.holds("p1(3)"), std::optional<bool>(true));
}

TEST(EngineTest, TrackChangesAcrossStrataWithNegation) {
  Engine e;
  e.set_track_changes(true);
  load(e,
       ".decl n(x:number)\n.decl bad(x:number)\n.decl good(x:number)\nn(1). n(2).\n"
       "good(X) :- n(X), !bad(X).\n");
  ASSERT_TRUE(e.add_fact("bad(1)"));
  ASSERT_TRUE(e.add_fact("n(3)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(describe_changes(e), "n: +n(3)\nbad: +bad(1)\ngood: +good(3) -good(1)\n");
}

TEST(EngineTest, LoadingMoreRulesAfterEvaluationKeepsAddedFacts) {
  Engine e;
  load(e, std::string(kTc) + "edge(1, 2).\n");
  ASSERT_TRUE(e.add_fact("edge(2, 3)"));
  ASSERT_TRUE(e.evaluate());
  ASSERT_TRUE(e.load_string(".decl back(x:number, y:number)\nback(Y, X) :- path(X, Y).\n", "more.dl"));
  ASSERT_TRUE(e.evaluate()) << e.diagnostics().format_all();
  EXPECT_EQ(rows(e, "back"), (std::vector<std::string>{"back(2, 1)", "back(3, 1)", "back(3, 2)"}));
}

// ----------------------------------------------------------------------------------------------
// Incremental evaluation agrees with evaluation from scratch

struct EdbSpec {
  std::string relation;
  int arity;
  int domain;
  bool symbols = false;
};

struct ProgramCase {
  std::string name;
  std::string text;
  std::vector<EdbSpec> edb;
};

std::string random_fact(const EdbSpec& spec, std::mt19937& rng) {
  std::string s = spec.relation + "(";
  for (int i = 0; i < spec.arity; ++i) {
    int v = static_cast<int>(rng() % static_cast<unsigned>(spec.domain));
    if (i) s += ", ";
    s += spec.symbols ? "\"s" + std::to_string(v) + "\"" : std::to_string(v);
  }
  return s + ")";
}

// Every relation's tuples, as text, from an engine.
std::map<std::string, std::vector<std::string>> snapshot(Engine& e) {
  std::map<std::string, std::vector<std::string>> out;
  for (const auto& r : e.analysis().relations) out[r.name] = rows(e, r.name);
  return out;
}

std::string describe_difference(const std::map<std::string, std::vector<std::string>>& inc,
                                const std::map<std::string, std::vector<std::string>>& fresh) {
  std::string out;
  for (const auto& [name, want] : fresh) {
    auto it = inc.find(name);
    std::vector<std::string> got = it == inc.end() ? std::vector<std::string>{} : it->second;
    if (got == want) continue;
    std::vector<std::string> missing, extra;
    std::set_difference(want.begin(), want.end(), got.begin(), got.end(), std::back_inserter(missing));
    std::set_difference(got.begin(), got.end(), want.begin(), want.end(), std::back_inserter(extra));
    out += "  " + name + ": incremental lacks {";
    for (const auto& m : missing) out += " " + m;
    out += " } and has extra {";
    for (const auto& x : extra) out += " " + x;
    out += " }\n";
  }
  return out;
}

class IncrementalVsScratch : public ::testing::TestWithParam<std::tuple<int, bool>> {};

std::vector<ProgramCase> incremental_programs() {
  return {
      {"tc",
       R"(
.decl edge(x:number, y:number)
.decl path(x:number, y:number)
.decl square(x:number, y:number)
.decl cyclic(x:number)
path(X, Y) :- edge(X, Y).
path(X, Z) :- path(X, Y), edge(Y, Z).
square(X, Y) :- edge(X, Y).
square(X, Z) :- square(X, Y), square(Y, Z).
cyclic(X) :- path(X, X).
)",
       {{"edge", 2, 6}}},
      {"sg",
       R"(
.decl parent(p:number, c:number)
.decl person(x:number)
.decl sg(x:number, y:number)
.decl cousins(x:number)
person(X) :- parent(X, _).
person(X) :- parent(_, X).
sg(X, Y) :- parent(P, X), parent(P, Y), X != Y.
sg(X, Y) :- parent(A, X), sg(A, B), parent(B, Y).
cousins(X) :- sg(X, _), person(X).
)",
       {{"parent", 2, 7}}},
      {"negation",
       R"(
.decl node(x:number)
.decl edge(x:number, y:number)
.decl source(x:number)
.decl reach(x:number)
.decl unreached(x:number)
.decl frontier(x:number, y:number)
.decl isolated(x:number)
.decl quiet()
reach(X) :- source(X).
reach(Y) :- reach(X), edge(X, Y).
unreached(X) :- node(X), !reach(X).
frontier(X, Y) :- unreached(X), edge(X, Y), !unreached(Y).
isolated(X) :- node(X), !edge(X, _), !edge(_, X).
quiet() :- node(_), !reach(_).
)",
       {{"node", 1, 6}, {"edge", 2, 6}, {"source", 1, 6}}},
      {"aggregates",
       R"(
.decl edge(x:number, y:number)
.decl weight(x:number, w:number)
.decl node(x:number)
.decl outdeg(x:number, n:number)
.decl total(x:number, s:number)
.decl lightest(x:number, w:number)
.decl heaviest(w:number)
.decl nedges(n:number)
.decl busiest(x:number)
.decl avg(x:number, m:float)
node(X) :- edge(X, _).
node(Y) :- edge(_, Y).
outdeg(X, N) :- node(X), N = count : { edge(X, _) }.
total(X, S) :- node(X), S = sum W : { edge(X, Y), weight(Y, W) }.
lightest(X, M) :- node(X), M = min W : { edge(X, Y), weight(Y, W) }.
heaviest(M) :- M = max W : { weight(_, W) }.
nedges(N) :- N = count : { edge(_, _) }.
busiest(X) :- outdeg(X, N), N = max M : { outdeg(_, M) }.
avg(X, M) :- node(X), M = mean W : { weight(X, W) }.
)",
       {{"edge", 2, 5}, {"weight", 2, 6}}},
      {"mutual",
       R"(
.decl e(x:number, y:number)
.decl odd(x:number, y:number)
.decl even(x:number, y:number)
.decl both(x:number, y:number)
.decl onlyodd(x:number, y:number)
odd(X, Y) :- e(X, Y).
odd(X, Z) :- even(X, Y), e(Y, Z).
even(X, Z) :- odd(X, Y), e(Y, Z).
both(X, Y) :- odd(X, Y), even(X, Y).
onlyodd(X, Y) :- odd(X, Y), !even(X, Y).
)",
       {{"e", 2, 6}}},
      {"symbols_and_base",
       R"(
.decl near(a:symbol, b:symbol)
.decl stock(item:symbol, bin:symbol)
.decl reachable(a:symbol, b:symbol)
.decl item_at(item:symbol, bin:symbol)
.decl label(item:symbol, l:symbol)
.decl lonely(bin:symbol)
reachable(A, B) :- near(A, B).
reachable(A, C) :- reachable(A, B), near(B, C).
item_at(I, B) :- stock(I, A), reachable(A, B).
item_at(I, B) :- stock(I, B).
label(I, L) :- stock(I, B), L = cat(I, "@", B), strlen(L) > 4.
lonely(B) :- stock(_, B), !reachable(B, _), !reachable(_, B).
)",
       {{"near", 2, 5, true}, {"stock", 2, 4, true}, {"reachable", 2, 5, true}}},
  };
}

TEST_P(IncrementalVsScratch, EveryRelationMatchesAfterEachUpdate) {
  const auto [which, provenance] = GetParam();
  const ProgramCase pc = incremental_programs()[static_cast<std::size_t>(which)];
  SCOPED_TRACE(pc.name + (provenance ? " (provenance)" : ""));
  std::mt19937 rng(1000u + static_cast<unsigned>(which) * 17u + (provenance ? 1u : 0u));

  Engine inc;
  inc.set_warnings(false);
  inc.set_heights(provenance);  // without: the first retraction evaluates again, with them
  ASSERT_TRUE(inc.load_string(pc.text, pc.name + ".dl")) << inc.diagnostics().format_all();
  ASSERT_TRUE(inc.evaluate()) << inc.diagnostics().format_all();

  std::set<std::string> facts;  // the current input facts
  std::vector<std::string> history;
  int ops = 0;
  for (int step = 0; ops < 45; ++step) {
    int batch = rng() % 4 == 0 ? 3 : 1;
    for (int b = 0; b < batch; ++b, ++ops) {
      bool add = facts.empty() || rng() % 100 < 65;
      if (add) {
        const EdbSpec& spec = pc.edb[rng() % pc.edb.size()];
        std::string f = random_fact(spec, rng);
        ASSERT_TRUE(inc.add_fact(f)) << f << "\n" << inc.diagnostics().format_all();
        facts.insert(f);
        history.push_back("+" + f);
      } else {
        auto it = facts.begin();
        std::advance(it, static_cast<long>(rng() % facts.size()));
        std::string f = *it;
        ASSERT_TRUE(inc.retract_fact(f)) << f << "\n" << inc.diagnostics().format_all();
        facts.erase(it);
        history.push_back("-" + f);
      }
    }
    ASSERT_TRUE(inc.evaluate()) << inc.diagnostics().format_all();

    Engine fresh;
    fresh.set_warnings(false);
    ASSERT_TRUE(fresh.load_string(pc.text, pc.name + ".dl"));
    for (const auto& f : facts) ASSERT_TRUE(fresh.add_fact(f)) << f;
    ASSERT_TRUE(fresh.evaluate()) << fresh.diagnostics().format_all();

    auto got = snapshot(inc), want = snapshot(fresh);
    if (got != want) {
      std::string ops_text;
      for (const auto& h : history) ops_text += " " + h;
      FAIL() << "after step " << step << " (operations:" << ops_text << ")\n" << describe_difference(got, want);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Programs, IncrementalVsScratch, ::testing::Combine(::testing::Range(0, 6), ::testing::Bool()),
                         [](const ::testing::TestParamInfo<std::tuple<int, bool>>& info) {
                           return incremental_programs()[static_cast<std::size_t>(std::get<0>(info.param))].name +
                                  (std::get<1>(info.param) ? "_provenance" : "");
                         });

// ----------------------------------------------------------------------------------------------
// Fact files and outputs

TEST(EngineTest, ReadsFactFilesFromTheFactDir) {
  TempDir dir;
  dir.write("edge.facts", "1\t2\n2\t3\n\n3\t4\r\n");
  dir.write("names.csv", "cube 8,hagelslag\nbox,\"q\"\n");
  Engine e;
  e.set_warnings(false);
  e.set_fact_dir(dir.str());
  ASSERT_TRUE(e.load_string(std::string(kTc) + ".input edge\n.decl name(a:symbol, b:symbol)\n"
                                               ".input name(filename=\"names.csv\", delimiter=\",\")\n",
                            "prog.dl"));
  ASSERT_TRUE(e.evaluate()) << e.diagnostics().format_all();
  EXPECT_EQ(rows(e, "edge"), (std::vector<std::string>{"edge(1, 2)", "edge(2, 3)", "edge(3, 4)"}));
  EXPECT_EQ(rows(e, "path").size(), 6u);
  EXPECT_EQ(rows(e, "name"),
            (std::vector<std::string>{"name(\"box\", \"\\\"q\\\"\")", "name(\"cube 8\", \"hagelslag\")"}));
  // explanations name the file the facts came from
  auto text = e.explain("path(1, 2)");
  ASSERT_TRUE(text);
  EXPECT_TRUE(contains(*text, "edge(1, 2)   [input fact from " + (dir.path() / "edge.facts").string() + "]")) << *text;
}

TEST(EngineTest, MissingFactFileIsAnError) {
  TempDir dir;
  Engine e;
  e.set_warnings(false);
  e.set_fact_dir(dir.str());
  ASSERT_TRUE(e.load_string(std::string(kTc) + ".input edge\n", "prog.dl"));
  EXPECT_FALSE(e.evaluate());
  EXPECT_TRUE(contains(e.diagnostics().format_all(), "cannot open fact file")) << e.diagnostics().format_all();
  EXPECT_TRUE(contains(e.diagnostics().format_all(), "edge.facts")) << e.diagnostics().format_all();
}

TEST(EngineTest, MalformedFactRowsReportFileAndLine) {
  TempDir dir;
  std::string path = dir.write("edge.facts", "1\t2\n2\tx3\n4\n5\t6\t7\n8\t9\n");
  Engine e;
  e.set_warnings(false);
  e.set_fact_dir(dir.str());
  ASSERT_TRUE(e.load_string(std::string(kTc) + ".input edge\n", "prog.dl"));
  EXPECT_FALSE(e.evaluate());
  std::vector<const Diagnostic*> errors;
  for (const auto& d : e.diagnostics().all())
    if (d.severity == Severity::Error) errors.push_back(&d);
  ASSERT_EQ(errors.size(), 3u) << e.diagnostics().format_all();
  ASSERT_TRUE(errors[0]->location.file);
  EXPECT_EQ(*errors[0]->location.file, fs::path(path).lexically_normal().string());
  EXPECT_EQ(errors[0]->location.line, 2u);
  EXPECT_EQ(errors[0]->location.column, 3u);
  EXPECT_TRUE(contains(errors[0]->message, "field 2 ('x3') is not a number")) << errors[0]->message;
  EXPECT_EQ(errors[1]->location.line, 3u);
  EXPECT_TRUE(contains(errors[1]->message, "expected 2 fields, found 1")) << errors[1]->message;
  EXPECT_EQ(errors[2]->location.line, 4u);
  EXPECT_TRUE(contains(errors[2]->message, "expected 2 fields, found 3")) << errors[2]->message;
  EXPECT_TRUE(contains(e.diagnostics().format_all(false), path + ":2:3: error:")) << e.diagnostics().format_all();
}

TEST(EngineTest, WriteOutputsToFilesAndStdout) {
  TempDir dir;
  Engine e;
  e.set_warnings(false);
  e.set_output_dir(dir.str());
  load(e, std::string(kTc) +
              ".decl named(a:symbol, n:number)\nnamed(\"b\", 2). named(\"a\", 1).\n"
              ".output named(headers=true, delimiter=\",\")\n"
              ".output edge(IO=stdout)\n"
              ".output named(filename=\"sub/named.tsv\")\n"
              ".printsize path\n"
              "edge(2, 3). edge(1, 2).\n");
  std::ostringstream out;
  ASSERT_TRUE(e.write_outputs(out)) << e.diagnostics().format_all();
  EXPECT_EQ(read_file(dir.path() / "path.csv"), "1\t2\n1\t3\n2\t3\n");
  EXPECT_EQ(read_file(dir.path() / "named.csv"), "a,n\na,1\nb,2\n");
  EXPECT_EQ(read_file(dir.path() / "sub" / "named.tsv"), "a\t1\nb\t2\n");
  EXPECT_FALSE(fs::exists(dir.path() / "edge.csv"));
  EXPECT_TRUE(contains(out.str(), "---------------\nedge\n===============\n1\t2\n2\t3\n===============\n"))
      << out.str();
  EXPECT_TRUE(contains(out.str(), "path\t3\n")) << out.str();
}

TEST(EngineTest, NullaryOutputsWriteParenthesesForTheirTuple) {
  TempDir dir;
  Engine e;
  e.set_output_dir(dir.str());
  load(e,
       ".decl n(x:number)\n.decl has_two()\n.decl has_nine()\nn(1). n(2).\nhas_two() :- n(2).\n"
       "has_nine() :- n(9).\n.output has_two, has_nine\n");
  std::ostringstream out;
  ASSERT_TRUE(e.write_outputs(out));
  EXPECT_EQ(read_file(dir.path() / "has_two.csv"), "()\n");
  EXPECT_TRUE(fs::exists(dir.path() / "has_nine.csv"));
  EXPECT_EQ(read_file(dir.path() / "has_nine.csv"), "");
}

TEST(EngineTest, OutputDirDashWritesEverythingToTheStream) {
  Engine e;
  e.set_output_dir("-");
  load(e, std::string(kTc) + "edge(1, 2).\n");
  std::ostringstream out;
  ASSERT_TRUE(e.write_outputs(out));
  EXPECT_EQ(out.str(), "---------------\npath\n===============\n1\t2\n===============\n");
}

TEST(EngineTest, OutputsReflectIncrementalUpdates) {
  TempDir dir;
  Engine e;
  e.set_output_dir(dir.str());
  load(e, std::string(kTc) + "edge(1, 2).\n");
  ASSERT_TRUE(e.add_fact("edge(2, 5)"));
  ASSERT_TRUE(e.retract_fact("edge(1, 2)"));
  ASSERT_TRUE(e.evaluate());
  std::ostringstream out;
  ASSERT_TRUE(e.write_outputs(out));
  EXPECT_EQ(read_file(dir.path() / "path.csv"), "2\t5\n");
}

TEST(EngineTest, FactFileWithSymbolsAndUnsignedAndFloatColumns) {
  TempDir dir;
  dir.write("item.facts", "cube_8\t7\t0.5\nball\t0x10\t-2.25\n");
  Engine e;
  e.set_warnings(false);
  e.set_fact_dir(dir.str());
  ASSERT_TRUE(e.load_string(".decl item(n:symbol, c:unsigned, w:float)\n.input item\n", "p.dl"));
  ASSERT_TRUE(e.evaluate()) << e.diagnostics().format_all();
  EXPECT_EQ(rows(e, "item"), (std::vector<std::string>{"item(\"ball\", 16, -2.25)", "item(\"cube_8\", 7, 0.5)"}));
  // add_fact with fields reads them as a fact file does
  ASSERT_TRUE(e.add_fact("item", {"x y", "3", "1.5"}));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(e.holds("item(\"x y\", 3u, 1.5)"), std::optional<bool>(true));
}

// ----------------------------------------------------------------------------------------------
// Edge cases of the API's state between calls

TEST(EngineTest, RetractedProgramFactStaysRetractedWhenMoreRulesAreLoaded) {
  Engine e;
  load(e, std::string(kTc) + "edge(1, 2). edge(2, 3).\n");
  ASSERT_TRUE(e.retract_fact("edge(1, 2)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(rows(e, "edge"), (std::vector<std::string>{"edge(2, 3)"}));
  ASSERT_TRUE(e.load_string(".decl back(x:number, y:number)\nback(Y, X) :- path(X, Y).\n", "more.dl"));
  ASSERT_TRUE(e.evaluate()) << e.diagnostics().format_all();
  EXPECT_EQ(rows(e, "edge"), (std::vector<std::string>{"edge(2, 3)"}));
  EXPECT_EQ(rows(e, "back"), (std::vector<std::string>{"back(3, 2)"}));
}

TEST(EngineTest, InputDirectiveLoadedAfterEvaluationIsRead) {
  TempDir dir;
  dir.write("extra.facts", "4\n5\n");
  Engine e;
  e.set_fact_dir(dir.str());
  load(e, std::string(kTc) + "edge(1, 2).\n");
  ASSERT_TRUE(e.load_string(".decl extra(x:number)\n.input extra\n.decl r(x:number)\nr(X) :- extra(X).\n", "more.dl"));
  ASSERT_TRUE(e.evaluate()) << e.diagnostics().format_all();
  EXPECT_EQ(rows(e, "extra"), (std::vector<std::string>{"extra(4)", "extra(5)"}));
  EXPECT_EQ(rows(e, "r"), (std::vector<std::string>{"r(4)", "r(5)"}));
  EXPECT_EQ(rows(e, "path"), (std::vector<std::string>{"path(1, 2)"}));
}

TEST(EngineTest, DeclarationsAndDirectivesLoadedAfterEvaluationAreAnalysed) {
  TempDir dir;
  Engine e;
  e.set_output_dir(dir.str());
  load(e, std::string(kTc) + "edge(1, 2).\n");
  // no new clauses: only a declaration and an output directive
  ASSERT_TRUE(e.load_string(".decl extra(x:number)\n.output extra\n", "more.dl"));
  ASSERT_TRUE(e.evaluate()) << e.diagnostics().format_all();
  EXPECT_NE(e.relation("extra"), nullptr);
  std::ostringstream out;
  bool ok = false;
  EXPECT_NO_THROW(ok = e.write_outputs(out));
  EXPECT_TRUE(ok) << e.diagnostics().format_all();
  EXPECT_TRUE(fs::exists(dir.path() / "extra.csv"));
  EXPECT_EQ(read_file(dir.path() / "path.csv"), "1\t2\n");
}

TEST(EngineTest, InputWithHeadersSkipsTheHeaderLine) {
  TempDir dir;
  dir.write("edge.facts", "x\ty\n1\t2\n2\t3\n");
  Engine e;
  e.set_warnings(false);
  e.set_fact_dir(dir.str());
  ASSERT_TRUE(e.load_string(std::string(kTc) + ".input edge(headers=true)\n", "prog.dl"));
  ASSERT_TRUE(e.evaluate()) << e.diagnostics().format_all();
  EXPECT_EQ(rows(e, "edge"), (std::vector<std::string>{"edge(1, 2)", "edge(2, 3)"}));
}

TEST(EngineTest, ExplainDoesNotReportSpuriousChanges) {
  Engine e;
  e.set_track_changes(true);
  load(e, std::string(kTc) + "edge(1, 2). edge(2, 3).\n");
  ASSERT_TRUE(e.add_fact("edge(3, 4)"));
  ASSERT_TRUE(e.evaluate());
  ASSERT_FALSE(e.last_changes().empty());
  auto describe = [&]() { return describe_changes(e); };
  // Explaining changes no fact: the changes of the user's last evaluate() stay as they were
  // (explain's own re-evaluation with provenance adds nothing to them).
  std::string before = describe();
  EXPECT_EQ(before, "edge: +edge(3, 4)\npath: +path(1, 4) +path(2, 4) +path(3, 4)\n");
  ASSERT_TRUE(e.explain("path(1, 4)"));
  EXPECT_EQ(describe(), before);
  ASSERT_TRUE(e.evaluate());
  EXPECT_TRUE(e.last_changes().empty());
}

TEST(EngineTest, WithoutHeightsTheFirstUpdateEvaluatesAgainWithThem) {
  // A one-shot engine records no heights; an update after its evaluation still gets the right
  // tuples and the change list from the last evaluation, and explanations work.
  Engine e;
  e.set_heights(false);
  e.set_track_changes(true);
  load(e, std::string(kTc) + "edge(1, 2). edge(2, 3). edge(3, 4).\n");
  ASSERT_TRUE(e.add_fact("edge(4, 5)"));
  ASSERT_TRUE(e.evaluate());
  ASSERT_TRUE(e.retract_fact("edge(2, 3)"));
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(describe_changes(e),
            "edge: -edge(2, 3)\npath: -path(1, 3) -path(1, 4) -path(1, 5) -path(2, 3) -path(2, 4) -path(2, 5)\n");
  EXPECT_EQ(e.holds("path(1, 3)"), std::optional<bool>(false));
  EXPECT_EQ(e.holds("path(3, 5)"), std::optional<bool>(true));
  auto why = e.explain("path(3, 5)");
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("edge(4, 5)"), std::string::npos) << *why;
}

// Programs whose semi-naive rounds have deltas large enough to be split between threads.
std::string parallel_program(unsigned seed) {
  std::mt19937 rng(seed);
  std::string text =
      ".decl edge(x: number, y: number)\n"
      ".decl tc(x: number, y: number)\n"
      ".decl sg(x: number, y: number)\n"
      ".decl far(x: number, y: number, d: number)\n"
      ".decl lonely(x: number)\n"
      ".decl named(x: symbol, y: number)\n"
      "tc(x, y) :- edge(x, y).\n"
      "tc(x, y) :- tc(x, z), edge(z, y).\n"
      "sg(y, y) :- edge(_, y).\n"
      "sg(x, y) :- sg(a, b), edge(x, a), edge(y, b), x != y.\n"
      // arithmetic and a negation: still split; cat(): run on one thread
      "far(x, y, 1) :- edge(x, y).\n"
      "far(x, y, d + 1) :- far(x, z, d), edge(z, y), d < 3, !edge(x, y).\n"
      "lonely(x) :- tc(x, _), !tc(_, x).\n"
      "named(cat(\"n\", to_string(x)), y) :- tc(x, y), y < 40.\n";
  for (int i = 0; i < 1200; ++i)
    text += "edge(" + std::to_string(rng() % 300) + ", " + std::to_string(rng() % 300) + ").\n";
  return text;
}

TEST(EngineTest, TwoThreadsDeriveWhatOneDoesAndRetractionsStayRight) {
  for (unsigned seed : {1u, 2u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    Engine one, two, three;
    two.set_jobs(2);
    // Without heights the threads insert into the head relation themselves, in pieces of the
    // delta, stopping together when the set must grow; three threads on two cores too.
    three.set_jobs(3);
    three.set_heights(false);
    three.set_concurrent_insertion_bytes(0);
    load(one, parallel_program(seed));
    load(two, parallel_program(seed));
    load(three, parallel_program(seed));
    EXPECT_GT(three.stats().split_runs, 0u);
    for (const char* r : {"tc", "sg", "far", "lonely", "named"}) EXPECT_EQ(rows(three, r), rows(one, r)) << r;

    ASSERT_GT(rows(one, "tc").size(), 20000u);
    EXPECT_EQ(one.stats().split_runs, 0u);
    EXPECT_GT(two.stats().split_runs, 0u);  // rounds with deltas past the split threshold
    for (const char* r : {"tc", "sg", "far", "lonely", "named"}) EXPECT_EQ(rows(two, r), rows(one, r)) << r;
    // Heights from the split rounds serve retractions as well as the one-thread ones.
    auto edges = rows(one, "edge");
    // Updates after an evaluation without heights: they are recorded from then on.
    for (std::size_t i = 0; i < edges.size(); i += 97) {
      ASSERT_TRUE(one.retract_fact(edges[i]));
      ASSERT_TRUE(two.retract_fact(edges[i]));
      ASSERT_TRUE(three.retract_fact(edges[i]));
    }
    ASSERT_TRUE(one.evaluate());
    ASSERT_TRUE(two.evaluate());
    for (const char* r : {"tc", "sg", "far", "lonely", "named"}) EXPECT_EQ(rows(two, r), rows(one, r)) << r;
    ASSERT_TRUE(three.evaluate());
    for (const char* r : {"tc", "sg", "far", "lonely", "named"}) EXPECT_EQ(rows(three, r), rows(one, r)) << r;
    auto why = two.explain(rows(two, "tc").back());
    ASSERT_TRUE(why);
  }
}

TEST(EngineTest, SealedRelationsHoldWhatOthersDoAndTakeUpdates) {
  // Without heights, relations are sealed between rounds (Relation::seal): ids below a round's
  // delta are permuted, the index over path's second column (hop's delta joins it) is packed again. Every relation must
  // equal the one of an engine with heights (which never seals), also after updates. A long chain
  // with a few shortcuts: many rounds, each small against what is stored.
  std::mt19937 rng(4);
  std::string text =
      ".decl edge(x: number, y: number)\n"
      ".decl path(x: number, y: number)\n"
      ".decl hop(x: number, y: number)\n"
      ".decl out_degree(x: number, n: number)\n"
      ".decl one_way(x: number, y: number)\n"
      "path(x, y) :- edge(x, y).\n"
      "path(x, y) :- path(x, z), hop(z, y).\n"
      "hop(x, y) :- edge(x, y).\n"
      "hop(x, y) :- path(x, y), y < x + 3.\n"
      "out_degree(x, n) :- path(x, _), n = count : { path(x, _) }.\n"
      "one_way(x, y) :- path(x, y), !edge(x, y), !path(y, x).\n";
  for (int i = 0; i < 300; ++i) text += "edge(" + std::to_string(i) + ", " + std::to_string(i + 1) + ").\n";
  for (int i = 0; i < 20; ++i) {
    int from = static_cast<int>(rng() % 300);
    text += "edge(" + std::to_string(from) + ", " + std::to_string(from + 1 + static_cast<int>(rng() % 5)) + ").\n";
  }
  text += "edge(200, 40).\n";  // a cycle
  Engine sealing, plain;
  sealing.set_heights(false);
  load(sealing, text);
  load(plain, text);
  EXPECT_GT(sealing.stats().seals, 1u);
  EXPECT_EQ(plain.stats().seals, 0u);
  ASSERT_GT(rows(plain, "path").size(), 20000u);
  const char* relations[] = {"edge", "path", "hop", "out_degree", "one_way"};
  for (const char* r : relations) EXPECT_EQ(rows(sealing, r), rows(plain, r)) << r;
  for (Engine* e : {&sealing, &plain}) {
    ASSERT_TRUE(e->add_fact("edge(1000, 1001)"));
    ASSERT_TRUE(e->add_fact("edge(1001, 3)"));
    ASSERT_TRUE(e->retract_fact("edge(290, 291)"));
    ASSERT_TRUE(e->evaluate());
  }
  for (const char* r : relations) EXPECT_EQ(rows(sealing, r), rows(plain, r)) << r;
}

TEST(EngineTest, PendingRetractionOfADerivedRelationsInputFactDoesNotHideOtherTuples) {
  Engine e;
  load(e, std::string(kTc) + "edge(1, 2). edge(2, 3).\n");
  ASSERT_TRUE(e.add_fact("path(7, 8)"));
  ASSERT_TRUE(e.evaluate());
  ASSERT_TRUE(e.retract_fact("path(7, 8)"));
  // before evaluate(): path(1, 2) holds both before and after the retraction
  EXPECT_EQ(e.holds("path(1, 2)"), std::optional<bool>(true));
  EXPECT_EQ(rows(e, "path").size() >= 3u, true) << rows(e, "path").size();
  ASSERT_TRUE(e.evaluate());
  EXPECT_EQ(rows(e, "path"), (std::vector<std::string>{"path(1, 2)", "path(1, 3)", "path(2, 3)"}));
}

}  // namespace
}  // namespace restock::reasoner
