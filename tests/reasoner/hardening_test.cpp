// Hostile inputs: deep nesting, long operator chains, long symbols and patterns, exponential
// expressions and wildcard-only atoms. Each either works in bounded time and stack or gets a
// located error; none may crash.
#include <gtest/gtest.h>

#include <chrono>
#include <sstream>
#include <string>

#include "reasoner/engine.h"
#include "reasoner/regex.h"

namespace restock::reasoner {
namespace {

std::string repeat(const std::string& s, std::size_t n) {
  std::string out;
  out.reserve(s.size() * n);
  for (std::size_t i = 0; i < n; ++i) out += s;
  return out;
}

// Loads and evaluates; returns the diagnostics' text (empty when all went well).
std::string run(Engine& e, const std::string& program) {
  e.set_warnings(false);
  if (!e.load_string(program, "p.dl") || !e.evaluate()) return e.diagnostics().format_all();
  return "";
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

TEST(HardeningTest, DeepParenthesesGetALocatedError) {
  Engine e;
  std::string text = ".decl r(x:number)\nr(" + repeat("(", 100000) + "1" + repeat(")", 100000) + ").\n";
  std::string out = run(e, text);
  EXPECT_NE(out.find("p.dl:2:"), std::string::npos) << out.substr(0, 300);
  EXPECT_NE(out.find("nests too deeply"), std::string::npos);
  // The quoted line is a window, not the whole 200,000-character line.
  EXPECT_LT(out.size(), 1000u);
}

TEST(HardeningTest, DeepUnaryMinusAndBnotGetALocatedError) {
  for (const char* op : {"-", "bnot ", "lnot "}) {
    Engine e;
    std::string out = run(e, ".decl r(x:number)\nr(" + repeat(op, 100000) + "1).\n");
    EXPECT_NE(out.find("nests too deeply"), std::string::npos) << op;
  }
}

TEST(HardeningTest, LongSumGetsALocatedErrorAndShortOnesWork) {
  Engine e;
  std::string out = run(e, ".decl r(x:number)\nr(" + repeat("1+", 11000) + "1).\n");
  EXPECT_NE(out.find("nests too deeply"), std::string::npos);
  Engine ok;
  EXPECT_EQ(run(ok, ".decl r(x:number)\nr(" + repeat("1+", 300) + "1).\n"), "");
  ASSERT_EQ(ok.tuples("r").size(), 1u);
  EXPECT_EQ(ok.format_value(ok.tuples("r")[0][0], BaseType::Number), "301");
}

TEST(HardeningTest, DeepSubBodiesAreParsedInLinearTime) {
  Engine e;
  auto t0 = std::chrono::steady_clock::now();
  std::string out = run(e, ".decl a(x:number)\n.decl r(x:number)\na(1).\nr(X) :- " + repeat("(", 16000) + "a(X)" +
                               repeat(")", 16000) + ".\n");
  EXPECT_NE(out.find("nests too deeply"), std::string::npos);
  EXPECT_LT(seconds_since(t0), 1.0);
  // 300 levels are fine, and still fast.
  Engine ok;
  t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(run(ok, ".decl a(x:number)\n.decl r(x:number)\na(1).\nr(X) :- " + repeat("(", 300) + "a(X)" +
                        repeat(")", 300) + ".\n"),
            "");
  EXPECT_EQ(ok.tuples("r").size(), 1u);
  EXPECT_LT(seconds_since(t0), 1.0);
}

TEST(HardeningTest, NestedCatIsEvaluatedOnce) {
  Engine e;
  auto t0 = std::chrono::steady_clock::now();
  std::string out = run(e, ".decl s(x:symbol)\ns(" + repeat("cat(", 40) + "\"a\"" + repeat(", \"b\")", 40) + ").\n" +
                               ".decl n(x:number)\nn(" + repeat("max(", 40) + "1" + repeat(", 2)", 40) + ").\n");
  EXPECT_EQ(out, "");
  EXPECT_LT(seconds_since(t0), 1.0);
  ASSERT_EQ(e.tuples("s").size(), 1u);
  EXPECT_EQ(e.format_value(e.tuples("s")[0][0], BaseType::Symbol), "a" + repeat("b", 40));
}

TEST(HardeningTest, WildcardOnlyAtomsAreExistenceChecks) {
  Engine e;
  std::ostringstream program;
  program << ".decl e(x:number)\n.decl q(x:number)\n";
  for (int i = 0; i < 300; ++i) program << "e(" << i << ").\n";
  program << "q(1) :- e(_), e(_), e(_), e(_), e(_).\n";
  // In an aggregate the atom still counts every tuple.
  program << "q(N) :- N = count : { e(_) }.\n";
  auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(run(e, program.str()), "");
  EXPECT_LT(seconds_since(t0), 1.0);
  EXPECT_EQ(e.tuples("q").size(), 2u);
}

TEST(HardeningTest, MatchOnLongSymbolsAndLongPatterns) {
  Engine e;
  std::string text = ".decl s(x:symbol)\n.decl r(x:symbol)\ns(\"" + repeat("a", 30000) + "\").\n" +
                     "r(\"star\") :- s(x), match(\"a*\", x).\n" + "r(\"alt\") :- s(x), match(\"(a|b)*c?\", x).\n" +
                     "r(\"long\") :- s(x), match(\"" + repeat("a", 100000) + "\", x).\n" +
                     "r(\"exact\") :- s(x), match(\"" + repeat("a", 30000) + "\", x).\n";
  EXPECT_EQ(run(e, text), "");
  std::vector<std::string> got;
  for (const auto& t : e.tuples("r")) got.push_back(e.format_value(t[0], BaseType::Symbol));
  EXPECT_EQ(got, (std::vector<std::string>{"alt", "exact", "star"}));
}

TEST(RegexTest, EcmaScriptSubset) {
  struct Case {
    const char* pattern;
    const char* text;
    bool match;
  };
  const Case cases[] = {
      {"a.*", "abc", true},        {"a.*", "bac", false},
      {"[a-c]+", "abcab", true},   {"[^a-c]+", "xyz", true},
      {"[^a-c]+", "xaz", false},   {"\\d{2,3}", "123", true},
      {"\\d{2,3}", "1234", false}, {"(ab|cd)*e", "abcdabe", true},
      {"(?:x|y)?z", "z", true},    {"\\w+@\\w+\\.com", "me@host.com", true},
      {"a\\.b", "axb", false},     {"[[:digit:]]+#", "123#", true},
      {"^ab$", "ab", true},        {"a|", "", true},
      {"(a*)*", "aaaa", true},     {"\\bfoo\\b", "foo", true},
      {".", "\n", false},          {"[\\]x]+", "]x]", true},
      {"a{3}", "aaa", true},       {"a{3}", "aa", false},
      {"\\x41", "A", true},        {"a+?b", "aab", true},
  };
  for (const auto& c : cases) {
    Regex re(c.pattern);
    ASSERT_TRUE(re.ok()) << c.pattern << ": " << re.error();
    EXPECT_EQ(re.full_match(c.text), c.match) << c.pattern << " on " << c.text;
  }
  for (const char* bad : {"b.*[", "(a", "a)", "*a", "a**", "\\1", "(?=a)", "a{2,1}", "[z-a]", "a\\"}) {
    Regex re(bad);
    EXPECT_FALSE(re.ok()) << bad;
    EXPECT_FALSE(re.full_match("a"));
  }
  // Deeply nested groups and huge repetitions are refused, not a crash.
  EXPECT_FALSE(Regex(repeat("(", 100000) + "a" + repeat(")", 100000)).ok());
  EXPECT_FALSE(Regex("(a{1000}){1000}").ok());
}

}  // namespace
}  // namespace restock::reasoner
