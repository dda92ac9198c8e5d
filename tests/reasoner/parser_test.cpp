// Unit tests of the parser: declarations, clauses, expressions, literals, directives, #include,
// and syntax errors with their exact positions.
#include <gtest/gtest.h>

#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <string>

#include "reasoner/ast.h"
#include "reasoner/diagnostics.h"
#include "reasoner/parser.h"

namespace restock::reasoner {
namespace {

using ast::Expr;
using ast::Literal;

struct Parsed {
  ast::Program program;
  Diagnostics diag;
  bool ok = false;
};

std::unique_ptr<Parsed> parse(const std::string& text, const std::string& name = "test.dl") {
  auto p = std::make_unique<Parsed>();
  p->ok = parse_string(text, name, p->program, p->diag);
  return p;
}

std::string errors_of(const Parsed& p) { return p.diag.format_all(false); }

// The expression on the right of `r(X) :- e(X), X = <expr>.` (the last literal's rhs).
std::string expr_text(const std::string& expr) {
  auto p = parse(".decl e(x:number)\nr(X) :- e(X), X = " + expr + ".");
  EXPECT_TRUE(p->ok) << errors_of(*p);
  if (p->program.clauses.empty() || p->program.clauses[0].body.size() != 2) return "<parse failed>";
  return ast::to_string(p->program.clauses[0].body[1].rhs);
}

// The single rhs expression object, for inspecting literal kinds.
Expr rhs_expr(const std::string& expr, Parsed& holder) {
  holder.ok = parse_string(".decl e(x:number)\nr(X) :- e(X), X = " + expr + ".", "t.dl", holder.program, holder.diag);
  EXPECT_TRUE(holder.ok) << errors_of(holder);
  if (holder.program.clauses.empty()) return {};
  return holder.program.clauses[0].body.back().rhs;
}

class TempDir {
 public:
  TempDir() {
    path_ = std::filesystem::temp_directory_path() /
            ("restock_parser_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter_++));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string write(const std::string& name, const std::string& text) const {
    auto p = path_ / name;
    std::filesystem::create_directories(p.parent_path());
    std::ofstream(p) << text;
    return p.string();
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  static inline int counter_ = 0;
};

// ----------------------------------------------------------------------------------------------
// Declarations and types

TEST(ParserTest, RelationDeclarationWithAttributesAndLocation) {
  auto p = parse("\n  .decl product(name: symbol, weight: float, n:number)\n");
  ASSERT_TRUE(p->ok) << errors_of(*p);
  ASSERT_EQ(p->program.relations.size(), 1u);
  const auto& d = p->program.relations[0];
  EXPECT_EQ(d.name, "product");
  ASSERT_EQ(d.attributes.size(), 3u);
  EXPECT_EQ(d.attributes[0].name, "name");
  EXPECT_EQ(d.attributes[0].type, "symbol");
  EXPECT_EQ(d.attributes[1].name, "weight");
  EXPECT_EQ(d.attributes[1].type, "float");
  EXPECT_EQ(d.attributes[2].type, "number");
  EXPECT_EQ(d.location.line, 2u);
  EXPECT_EQ(d.location.column, 9u);  // the relation name
  ASSERT_TRUE(d.location.file);
  EXPECT_EQ(*d.location.file, "test.dl");
}

TEST(ParserTest, SeveralRelationsInOneDeclAndNullary) {
  auto p = parse(".decl a(x:number), b(y:symbol)\n.decl flag()\n");
  ASSERT_TRUE(p->ok) << errors_of(*p);
  ASSERT_EQ(p->program.relations.size(), 3u);
  EXPECT_EQ(p->program.relations[0].name, "a");
  EXPECT_EQ(p->program.relations[1].name, "b");
  EXPECT_EQ(p->program.relations[1].attributes[0].type, "symbol");
  EXPECT_EQ(p->program.relations[2].name, "flag");
  EXPECT_TRUE(p->program.relations[2].attributes.empty());
}

TEST(ParserTest, StorageQualifiersAcceptedUnknownOnesRejected) {
  auto ok = parse(
      ".decl a(x:number) btree\n.decl b(x:number) brie inline magic\n.decl e(x:number, y:number) eqrel\n"
      ".decl c(x:number, y:number, z:number) choice-domain x, (y, z), d(x:number)\n");
  EXPECT_TRUE(ok->ok) << errors_of(*ok);
  ASSERT_EQ(ok->program.relations.size(), 5u);
  EXPECT_TRUE(ok->program.relations[2].eqrel);
  ASSERT_EQ(ok->program.relations[3].choice_domains.size(), 2u);
  EXPECT_EQ(ok->program.relations[3].choice_domains[1], (std::vector<std::string>{"y", "z"}));
  EXPECT_EQ(ok->program.relations[4].name, "d");
  auto bad = parse(".decl a(x:number, y:number) frozen\n");
  EXPECT_FALSE(bad->ok);
  EXPECT_NE(errors_of(*bad).find("unknown relation qualifier 'frozen'"), std::string::npos) << errors_of(*bad);
}

TEST(ParserTest, TypeDeclarationsSubtypeUnionAndLegacyForms) {
  auto p = parse(
      ".type Product <: symbol\n"
      ".type Bin <: symbol\n"
      ".type Place = Product | Bin\n"
      ".number_type Id\n"
      ".symbol_type Name\n");
  ASSERT_TRUE(p->ok) << errors_of(*p);
  const auto& t = p->program.types;
  ASSERT_EQ(t.size(), 5u);
  EXPECT_EQ(t[0].name, "Product");
  EXPECT_FALSE(t[0].is_union);
  EXPECT_EQ(t[0].supertypes, std::vector<std::string>{"symbol"});
  EXPECT_EQ(t[2].name, "Place");
  EXPECT_TRUE(t[2].is_union);
  EXPECT_EQ(t[2].supertypes, (std::vector<std::string>{"Product", "Bin"}));
  EXPECT_EQ(t[3].supertypes, std::vector<std::string>{"number"});
  EXPECT_EQ(t[4].supertypes, std::vector<std::string>{"symbol"});
  EXPECT_EQ(t[2].location.line, 3u);
  EXPECT_EQ(t[2].location.column, 7u);
}

TEST(ParserTest, RecordAndAdtTypes) {
  auto p = parse(".type Pair = [a:number, b:Pair]\n.type T = A {x: number} | B {}\n");
  ASSERT_TRUE(p->ok) << errors_of(*p);
  ASSERT_EQ(p->program.types.size(), 2u);
  EXPECT_TRUE(p->program.types[0].is_record);
  ASSERT_EQ(p->program.types[0].fields.size(), 2u);
  EXPECT_EQ(p->program.types[0].fields[1].type, "Pair");
  EXPECT_TRUE(p->program.types[1].is_adt);
  ASSERT_EQ(p->program.types[1].branches.size(), 2u);
  EXPECT_EQ(p->program.types[1].branches[1].name, "B");
  EXPECT_TRUE(p->program.types[1].branches[1].fields.empty());
}

// ----------------------------------------------------------------------------------------------
// Facts and rules

TEST(ParserTest, FactsHaveEmptyBodiesAndConstantArguments) {
  auto p = parse(".decl p(a:symbol, b:number)\np(\"x\", 3).\np(\"y\", -4).\n");
  ASSERT_TRUE(p->ok) << errors_of(*p);
  ASSERT_EQ(p->program.clauses.size(), 2u);
  const auto& c = p->program.clauses[0];
  EXPECT_TRUE(c.is_fact());
  EXPECT_EQ(c.head.relation, "p");
  ASSERT_EQ(c.head.args.size(), 2u);
  EXPECT_EQ(c.head.args[0].kind, Expr::Kind::StringLit);
  EXPECT_EQ(c.head.args[0].text, "x");
  EXPECT_EQ(c.head.args[1].kind, Expr::Kind::NumberLit);
  EXPECT_EQ(c.head.args[1].integer, 3);
  EXPECT_EQ(p->program.clauses[1].head.args[1].integer, -4);
  EXPECT_EQ(p->program.clauses[0].id, 0u);
  EXPECT_EQ(p->program.clauses[1].id, 1u);
  EXPECT_EQ(ast::to_string(p->program.clauses[1]), "p(\"y\", -4).");
}

TEST(ParserTest, RuleWithAllLiteralKinds) {
  auto p = parse(
      ".decl e(x:number, y:number)\n.decl r(x:number)\n"
      "r(X) :- e(X, _), !e(_, X), X < 10, true, X != 3.\n"
      "r(X) :- e(X, X), false.\n");
  ASSERT_TRUE(p->ok) << errors_of(*p);
  ASSERT_EQ(p->program.clauses.size(), 2u);
  const auto& b = p->program.clauses[0].body;
  ASSERT_EQ(b.size(), 5u);
  EXPECT_EQ(b[0].kind, Literal::Kind::Positive);
  EXPECT_EQ(b[0].atom.args[1].kind, Expr::Kind::Wildcard);
  EXPECT_EQ(b[1].kind, Literal::Kind::Negative);
  EXPECT_EQ(b[2].kind, Literal::Kind::Constraint);
  EXPECT_EQ(b[2].op, ast::CompareOp::Lt);
  EXPECT_EQ(b[3].kind, Literal::Kind::True);
  EXPECT_EQ(b[4].op, ast::CompareOp::Ne);
  EXPECT_EQ(p->program.clauses[1].body[1].kind, Literal::Kind::False);
  EXPECT_EQ(ast::to_string(p->program.clauses[0]), "r(X) :- e(X, _), !e(_, X), X < 10, true, X != 3.");
}

TEST(ParserTest, MultiHeadRuleExpandsToOneClausePerHead) {
  auto p = parse(".decl e(x:number)\n.decl a(x:number)\n.decl b(x:number)\na(X), b(X) :- e(X).\n");
  ASSERT_TRUE(p->ok) << errors_of(*p);
  ASSERT_EQ(p->program.clauses.size(), 2u);
  EXPECT_EQ(ast::to_string(p->program.clauses[0]), "a(X) :- e(X).");
  EXPECT_EQ(ast::to_string(p->program.clauses[1]), "b(X) :- e(X).");
  EXPECT_EQ(p->program.clauses[1].id, 1u);
}

TEST(ParserTest, DisjunctionExpandsToSeveralClauses) {
  auto p = parse(".decl e(x:number)\n.decl f(x:number)\n.decl r(x:number)\nr(X) :- e(X) ; f(X).\n");
  ASSERT_TRUE(p->ok) << errors_of(*p);
  ASSERT_EQ(p->program.clauses.size(), 2u);
  EXPECT_EQ(ast::to_string(p->program.clauses[0]), "r(X) :- e(X).");
  EXPECT_EQ(ast::to_string(p->program.clauses[1]), "r(X) :- f(X).");
}

TEST(ParserTest, ParenthesisedDisjunctionDistributesOverConjunction) {
  auto p = parse(
      ".decl e(x:number)\n.decl f(x:number)\n.decl g(x:number)\n.decl r(x:number)\n"
      "r(X) :- g(X), (e(X) ; f(X)), X > 1.\n");
  ASSERT_TRUE(p->ok) << errors_of(*p);
  ASSERT_EQ(p->program.clauses.size(), 2u);
  EXPECT_EQ(ast::to_string(p->program.clauses[0]), "r(X) :- g(X), e(X), X > 1.");
  EXPECT_EQ(ast::to_string(p->program.clauses[1]), "r(X) :- g(X), f(X), X > 1.");
}

TEST(ParserTest, MultiHeadTimesDisjunctionGivesTheProduct) {
  auto p = parse(
      ".decl e(x:number)\n.decl f(x:number)\n.decl a(x:number)\n.decl b(x:number)\n"
      "a(X), b(X) :- (e(X) ; f(X)), (e(X) ; f(X)).\n");
  ASSERT_TRUE(p->ok) << errors_of(*p);
  EXPECT_EQ(p->program.clauses.size(), 8u);  // 2 heads x 4 bodies
}

TEST(ParserTest, ParenthesisedArithmeticIsNotASubBody) {
  auto p = parse(".decl e(x:number)\n.decl r(x:number)\nr(X) :- e(X), (X + 1) * 2 < 10.\n");
  ASSERT_TRUE(p->ok) << errors_of(*p);
  ASSERT_EQ(p->program.clauses.size(), 1u);
  const auto& l = p->program.clauses[0].body[1];
  EXPECT_EQ(l.kind, Literal::Kind::Constraint);
  EXPECT_EQ(ast::to_string(l), "((X + 1) * 2) < 10");
}

// ----------------------------------------------------------------------------------------------
// Aggregates

TEST(ParserTest, AggregatesAllForms) {
  auto p = parse(
      ".decl e(x:number, y:number)\n.decl r(x:number, n:number)\n"
      "r(X, N) :- e(X, _), N = count : { e(X, _) }.\n"
      "r(X, N) :- e(X, _), N = sum Y : { e(X, Y) }.\n"
      "r(X, N) :- e(X, _), N = min Y : { e(X, Y), Y > 0 }.\n"
      "r(X, N) :- e(X, _), N = max Y + 1 : { e(X, Y) }.\n"
      "r(X, N) :- e(X, _), N = count : e(X, _).\n"
      "r(X, N) :- e(X, _), N = to_number(mean Y : { e(X, Y) }).\n");
  ASSERT_TRUE(p->ok) << errors_of(*p);
  ASSERT_EQ(p->program.clauses.size(), 6u);
  auto agg = [&](std::size_t i) { return ast::to_string(p->program.clauses[i].body[1].rhs); };
  EXPECT_EQ(agg(0), "count : { e(X, _) }");
  EXPECT_EQ(agg(1), "sum Y : { e(X, Y) }");
  EXPECT_EQ(agg(2), "min Y : { e(X, Y), Y > 0 }");
  EXPECT_EQ(agg(3), "max (Y + 1) : { e(X, Y) }");
  EXPECT_EQ(agg(4), "count : { e(X, _) }");  // the short form without braces
  EXPECT_EQ(agg(5), "to_number(mean Y : { e(X, Y) })");

  const Expr& count = p->program.clauses[0].body[1].rhs;
  ASSERT_EQ(count.kind, Expr::Kind::Aggregate);
  EXPECT_EQ(count.aggregate->op, ast::AggregateOp::Count);
  EXPECT_FALSE(count.aggregate->target);
  const Expr& mn = p->program.clauses[2].body[1].rhs;
  ASSERT_EQ(mn.kind, Expr::Kind::Aggregate);
  EXPECT_EQ(mn.aggregate->op, ast::AggregateOp::Min);
  ASSERT_TRUE(mn.aggregate->target);
  EXPECT_EQ(mn.aggregate->body.size(), 2u);
  EXPECT_EQ(mn.aggregate->location.line, 5u);
  EXPECT_EQ(mn.aggregate->location.column, 25u);
}

TEST(ParserTest, MinAndMaxWithParenthesesAreFunctorsNotAggregates) {
  Parsed holder;
  Expr e = rhs_expr("min(X, 3, 4)", holder);
  ASSERT_EQ(e.kind, Expr::Kind::Call);
  EXPECT_EQ(e.functor, ast::Functor::Min);
  EXPECT_EQ(e.args.size(), 3u);
}

TEST(ParserTest, AggregateAsHeadArgumentAndDisjunctionInsideRejected) {
  auto ok = parse(".decl e(x:number)\n.decl n(c:number)\nn(count : { e(_) }).\n");
  ASSERT_TRUE(ok->ok) << errors_of(*ok);
  EXPECT_EQ(ok->program.clauses[0].head.args[0].kind, Expr::Kind::Aggregate);

  auto bad = parse(".decl e(x:number)\n.decl n(c:number)\nn(C) :- C = count : { e(_) ; e(1) }.\n");
  EXPECT_FALSE(bad->ok);
  EXPECT_NE(errors_of(*bad).find("disjunction ';' inside an aggregate body is not supported"), std::string::npos)
      << errors_of(*bad);
}

// ----------------------------------------------------------------------------------------------
// Expressions

TEST(ParserTest, ArithmeticPrecedenceAndAssociativity) {
  EXPECT_EQ(expr_text("1 + 2 * 3"), "(1 + (2 * 3))");
  EXPECT_EQ(expr_text("1 * 2 + 3"), "((1 * 2) + 3)");
  EXPECT_EQ(expr_text("10 - 4 - 3"), "((10 - 4) - 3)");
  EXPECT_EQ(expr_text("8 / 4 / 2"), "((8 / 4) / 2)");
  EXPECT_EQ(expr_text("2 ^ 3 ^ 2"), "(2 ^ (3 ^ 2))");
  EXPECT_EQ(expr_text("2 * 3 ^ 2"), "(2 * (3 ^ 2))");
  EXPECT_EQ(expr_text("(1 + 2) * 3"), "((1 + 2) * 3)");
  EXPECT_EQ(expr_text("7 % 4 + 1"), "((7 % 4) + 1)");
}

TEST(ParserTest, BitwiseAndLogicalOperatorPrecedence) {
  EXPECT_EQ(expr_text("1 bor 2 band 3"), "(1 bor (2 band 3))");
  EXPECT_EQ(expr_text("1 bxor 2 bor 3"), "((1 bxor 2) bor 3)");
  EXPECT_EQ(expr_text("1 lor 2 land 3"), "(1 lor (2 land 3))");
  EXPECT_EQ(expr_text("1 band 2 + 3"), "(1 band (2 + 3))");
  EXPECT_EQ(expr_text("1 bshl 2 + 1"), "(1 bshl (2 + 1))");
  EXPECT_EQ(expr_text("bnot 1 + 2"), "(bnot(1) + 2)");
}

TEST(ParserTest, ShiftsBindTighterThanBand) {
  // Soufflé (as C): + - over the shifts, the shifts over band
  EXPECT_EQ(expr_text("6 band 3 bshl 1"), "(6 band (3 bshl 1))");
  EXPECT_EQ(expr_text("5 band 8 bshr 1"), "(5 band (8 bshr 1))");
  EXPECT_EQ(expr_text("1 bshl 2 band 3"), "((1 bshl 2) band 3)");
  EXPECT_EQ(expr_text("1 bshl 2 bshr 1"), "((1 bshl 2) bshr 1)");
}

TEST(ParserTest, PowerBindsTighterThanUnaryMinus) {
  // Soufflé: -2 ^ 2 is -(2 ^ 2); a parenthesised (-2) ^ 2 is the square of -2
  EXPECT_EQ(expr_text("-2 ^ 2"), "-(2 ^ 2)");
  EXPECT_EQ(expr_text("-X ^ 2"), "-(X ^ 2)");
  Parsed holder;
  Expr e = rhs_expr("(-2) ^ 2", holder);
  ASSERT_EQ(e.kind, Expr::Kind::Call);
  EXPECT_EQ(e.functor, ast::Functor::Pow);
  ASSERT_EQ(e.args.size(), 2u);
  EXPECT_EQ(e.args[0].kind, Expr::Kind::NumberLit);
  EXPECT_EQ(e.args[0].integer, -2);
}

TEST(ParserTest, UnaryMinusFoldsIntoLiteralsButNotVariables) {
  Parsed h1;
  Expr lit = rhs_expr("-5", h1);
  EXPECT_EQ(lit.kind, Expr::Kind::NumberLit);
  EXPECT_EQ(lit.integer, -5);
  Parsed h2;
  Expr neg = rhs_expr("-X", h2);
  ASSERT_EQ(neg.kind, Expr::Kind::Call);
  EXPECT_EQ(neg.functor, ast::Functor::Neg);
  EXPECT_EQ(expr_text("-X * 2"), "(-X * 2)");
  EXPECT_EQ(expr_text("3 - -2"), "(3 - -2)");
}

TEST(ParserTest, StringFunctorsAndArityChecks) {
  EXPECT_EQ(expr_text("strlen(cat(\"a\", \"b\", to_string(X)))"), "strlen(cat(\"a\", \"b\", to_string(X)))");
  EXPECT_EQ(expr_text("to_number(substr(\"123\", 0, 2))"), "to_number(substr(\"123\", 0, 2))");
  auto bad = parse(".decl e(x:symbol)\n.decl r(x:symbol)\nr(Y) :- e(X), Y = substr(X, 1).\n");
  EXPECT_FALSE(bad->ok);
  ASSERT_FALSE(bad->diag.all().empty());
  EXPECT_NE(bad->diag.all()[0].message.find("wrong number of arguments (2) for functor 'substr'"), std::string::npos)
      << errors_of(*bad);
  EXPECT_EQ(bad->diag.all()[0].location.line, 3u);
  EXPECT_EQ(bad->diag.all()[0].location.column, 19u);
}

TEST(ParserTest, MatchAndContainsConstraints) {
  auto p = parse(".decl e(x:symbol)\n.decl r(x:symbol)\nr(X) :- e(X), match(\"a.*\", X), contains(\"b\", X).\n");
  ASSERT_TRUE(p->ok) << errors_of(*p);
  const auto& b = p->program.clauses[0].body;
  ASSERT_EQ(b.size(), 3u);
  EXPECT_EQ(b[1].op, ast::CompareOp::Match);
  EXPECT_EQ(b[2].op, ast::CompareOp::Contains);
  EXPECT_EQ(ast::to_string(b[1]), "match(\"a.*\", X)");
}

TEST(ParserTest, AtomUsedAsValueIsAnError) {
  auto p = parse(".decl e(x:number)\n.decl r(x:number)\nr(X) :- e(X), X = e(1).\n");
  EXPECT_FALSE(p->ok);
  ASSERT_FALSE(p->diag.all().empty());
  EXPECT_NE(p->diag.all()[0].message.find("'e' is not a functor"), std::string::npos) << errors_of(*p);
  EXPECT_EQ(p->diag.all()[0].location.column, 19u);
}

// ----------------------------------------------------------------------------------------------
// Literals: strings and numbers

TEST(ParserTest, StringEscapes) {
  auto p = parse(
      ".decl s(x:symbol)\ns(\"a\\\"b\").\ns(\"tab\\there\").\ns(\"nl\\n\").\ns(\"back\\\\slash\").\n"
      "s(\"keep\\q\").\n");
  ASSERT_TRUE(p->ok) << errors_of(*p);
  ASSERT_EQ(p->program.clauses.size(), 5u);
  EXPECT_EQ(p->program.clauses[0].head.args[0].text, "a\"b");
  EXPECT_EQ(p->program.clauses[1].head.args[0].text, "tab\there");
  EXPECT_EQ(p->program.clauses[2].head.args[0].text, "nl\n");
  EXPECT_EQ(p->program.clauses[3].head.args[0].text, "back\\slash");
  EXPECT_EQ(p->program.clauses[4].head.args[0].text, "keep\\q");  // unknown escapes are kept
  // to_string re-escapes
  EXPECT_EQ(ast::to_string(p->program.clauses[0].head), "s(\"a\\\"b\")");
}

TEST(ParserTest, UnterminatedStringReportsItsStartOnce) {
  auto p = parse(".decl s(x:symbol)\ns(\"abc).\ns(\"ok\").\n");
  EXPECT_FALSE(p->ok);
  ASSERT_FALSE(p->diag.all().empty());
  EXPECT_NE(p->diag.all()[0].message.find("unterminated string literal"), std::string::npos) << errors_of(*p);
  EXPECT_EQ(p->diag.all()[0].location.line, 2u);
  EXPECT_EQ(p->diag.all()[0].location.column, 3u);
  // one error, not a second one about the same spot
  EXPECT_EQ(p->diag.error_count(), 1u) << errors_of(*p);
  // and the next line is parsed
  ASSERT_EQ(p->program.clauses.size(), 1u);
  EXPECT_EQ(ast::to_string(p->program.clauses[0]), "s(\"ok\").");
}

TEST(ParserTest, NumberLiteralsDecimalHexBinaryUnsignedFloat) {
  auto p = parse(
      ".decl n(a:number, b:number, c:unsigned, d:unsigned, e:float, f:float, g:number)\n"
      "n(42, 0x1F, 7u, 0xffu, 2.5, 1e3, 0b101).\n");
  ASSERT_TRUE(p->ok) << errors_of(*p);
  const auto& a = p->program.clauses[0].head.args;
  ASSERT_EQ(a.size(), 7u);
  EXPECT_EQ(a[0].kind, Expr::Kind::NumberLit);
  EXPECT_EQ(a[0].integer, 42);
  EXPECT_EQ(a[1].kind, Expr::Kind::NumberLit);
  EXPECT_EQ(a[1].integer, 31);
  EXPECT_EQ(a[2].kind, Expr::Kind::UnsignedLit);
  EXPECT_EQ(a[2].integer, 7);
  EXPECT_EQ(a[3].kind, Expr::Kind::UnsignedLit);
  EXPECT_EQ(a[3].integer, 255);
  EXPECT_EQ(a[4].kind, Expr::Kind::FloatLit);
  EXPECT_DOUBLE_EQ(a[4].real, 2.5);
  EXPECT_EQ(a[5].kind, Expr::Kind::FloatLit);
  EXPECT_DOUBLE_EQ(a[5].real, 1000.0);
  EXPECT_EQ(a[6].kind, Expr::Kind::NumberLit);
  EXPECT_EQ(a[6].integer, 5);
}

TEST(ParserTest, NumberRangeLimits) {
  auto ok = parse(".decl n(a:number, b:unsigned)\nn(2147483647, 4294967295u).\nn(-2147483647, 0xffffffffu).\n");
  EXPECT_TRUE(ok->ok) << errors_of(*ok);
  auto ubig = parse(".decl n(a:unsigned)\nn(4294967296u).\n");
  EXPECT_FALSE(ubig->ok);
  ASSERT_FALSE(ubig->diag.all().empty());
  EXPECT_NE(ubig->diag.all()[0].message.find("32 bits"), std::string::npos) << errors_of(*ubig);
  EXPECT_EQ(ubig->diag.all()[0].location.line, 2u);
  EXPECT_EQ(ubig->diag.all()[0].location.column, 3u);
  auto huge = parse(".decl n(a:number)\nn(99999999999999999999999).\n");
  EXPECT_FALSE(huge->ok);
}

TEST(ParserTest, SmallestNumberLiteralFoldsTheMinusSign) {
  auto p = parse(".decl n(a:number)\nn(-2147483648).\n");
  ASSERT_TRUE(p->ok) << errors_of(*p);
  ASSERT_EQ(p->program.clauses.size(), 1u);
  const Expr& e = p->program.clauses[0].head.args[0];
  EXPECT_EQ(e.kind, Expr::Kind::NumberLit);
  EXPECT_EQ(e.integer, -2147483648LL);
}

TEST(ParserTest, LargeDecimalLiteralIsAcceptedForUnsignedColumns) {
  // 4000000000 does not fit a number, but is a valid unsigned value without the 'u' suffix
  auto p = parse(".decl u(v:unsigned)\nu(4000000000).\nu(4294967295).\n");
  ASSERT_TRUE(p->ok) << errors_of(*p);
  ASSERT_EQ(p->program.clauses.size(), 2u);
  EXPECT_EQ(p->program.clauses[0].head.args[0].integer, 4000000000LL);
  EXPECT_EQ(p->program.clauses[1].head.args[0].integer, 4294967295LL);
}

TEST(ParserTest, DotAfterNumberEndsTheClause) {
  auto p = parse(".decl n(a:number)\n.decl m(a:number)\nm(X) :- n(X), X > 3.\nn(1).n(2).\n");
  ASSERT_TRUE(p->ok) << errors_of(*p);
  ASSERT_EQ(p->program.clauses.size(), 3u);
  EXPECT_EQ(ast::to_string(p->program.clauses[0]), "m(X) :- n(X), X > 3.");
}

// ----------------------------------------------------------------------------------------------
// Comments and directives

TEST(ParserTest, LineAndBlockCommentsAreSkipped) {
  auto p = parse(
      "// a comment\n.decl a(x:number) // trailing\n/* block\n spanning\n lines */ a(1).\n"
      "a(/* inside */ 2).\n");
  ASSERT_TRUE(p->ok) << errors_of(*p);
  ASSERT_EQ(p->program.clauses.size(), 2u);
  EXPECT_EQ(p->program.clauses[0].location.line, 5u);
  EXPECT_EQ(p->program.clauses[0].location.column, 11u);
  EXPECT_EQ(p->program.clauses[1].head.args[0].integer, 2);
}

TEST(ParserTest, UnterminatedBlockComment) {
  auto p = parse(".decl a(x:number)\n  /* never closed\na(1).\n");
  EXPECT_FALSE(p->ok);
  ASSERT_FALSE(p->diag.all().empty());
  EXPECT_NE(p->diag.all()[0].message.find("unterminated comment"), std::string::npos);
  EXPECT_EQ(p->diag.all()[0].location.line, 2u);
  EXPECT_EQ(p->diag.all()[0].location.column, 3u);
}

TEST(ParserTest, IoDirectivesWithParameters) {
  auto p = parse(
      ".decl a(x:number)\n.decl b(x:number)\n"
      ".input a(IO=file, filename=\"a data.tsv\", delimiter=\",\")\n"
      ".output a, b(headers=true)\n"
      ".printsize b\n");
  ASSERT_TRUE(p->ok) << errors_of(*p);
  const auto& d = p->program.directives;
  ASSERT_EQ(d.size(), 4u);
  EXPECT_EQ(d[0].kind, ast::IoKind::Input);
  EXPECT_EQ(d[0].relation, "a");
  ASSERT_EQ(d[0].params.size(), 3u);
  EXPECT_EQ(d[0].params[0], (std::pair<std::string, std::string>{"IO", "file"}));
  ASSERT_TRUE(d[0].param("filename"));
  EXPECT_EQ(*d[0].param("filename"), "a data.tsv");
  EXPECT_EQ(*d[0].param("delimiter"), ",");
  EXPECT_EQ(d[0].param("headers"), nullptr);
  EXPECT_EQ(d[1].kind, ast::IoKind::Output);
  EXPECT_EQ(d[1].relation, "a");
  EXPECT_TRUE(d[1].params.empty());
  EXPECT_EQ(d[2].relation, "b");
  EXPECT_EQ(*d[2].param("headers"), "true");
  EXPECT_EQ(d[3].kind, ast::IoKind::PrintSize);
  EXPECT_EQ(d[3].location.line, 5u);
  EXPECT_EQ(d[3].location.column, 12u);
}

TEST(ParserTest, UnsupportedDirectiveIsReportedOnceAtTheDirective) {
  auto p = parse(
      ".decl a(x:number)\n  .comp Foo {\n  .decl inner(x:number)\n}\n.limitsize a(n=3)\n.plan 1:(1,2)\n"
      ".decl after(x:number)\n");
  EXPECT_FALSE(p->ok);
  ASSERT_EQ(p->diag.error_count(), 2u) << errors_of(*p);  // .limitsize and .plan, each with its line
  EXPECT_NE(p->diag.all()[0].message.find("directive '.limitsize' is not supported"), std::string::npos);
  EXPECT_EQ(p->diag.all()[0].location.line, 5u);
  EXPECT_EQ(p->diag.all()[0].location.column, 1u);
  EXPECT_NE(p->diag.all()[1].message.find("directive '.plan' is not supported"), std::string::npos) << errors_of(*p);
  EXPECT_EQ(p->diag.all()[1].location.line, 6u);
  ASSERT_EQ(p->program.components.size(), 1u);  // .comp is read
  EXPECT_EQ(p->program.components[0]->body.relations.size(), 1u);
  ASSERT_FALSE(p->program.relations.empty());
  EXPECT_EQ(p->program.relations.back().name, "after");
}

// ----------------------------------------------------------------------------------------------
// #include

TEST(ParserTest, IncludeRelativeToTheIncludingFile) {
  TempDir dir;
  dir.write("sub/types.dl", ".decl edge(x:number, y:number)\nedge(1, 2).\n");
  std::string main = dir.write("main.dl",
                               "#include \"sub/types.dl\"\n.decl path(x:number, y:number)\n"
                               "path(X, Y) :- edge(X, Y).\n");
  ast::Program program;
  Diagnostics diag;
  ASSERT_TRUE(parse_file(main, program, diag)) << diag.format_all();
  ASSERT_EQ(program.relations.size(), 2u);
  EXPECT_EQ(program.relations[0].name, "edge");
  ASSERT_EQ(program.clauses.size(), 2u);
  ASSERT_TRUE(program.clauses[0].location.file);
  EXPECT_NE(program.clauses[0].location.file->find("types.dl"), std::string::npos);
  EXPECT_EQ(program.clauses[0].location.line, 2u);
  EXPECT_EQ(*program.clauses[1].location.file, main);
  ASSERT_EQ(program.files.size(), 2u);
  EXPECT_EQ(program.files[0], main);
  EXPECT_NE(program.files[1].find("types.dl"), std::string::npos);
}

TEST(ParserTest, IncludeSearchesIncludeDirs) {
  TempDir dir;
  dir.write("lib/common.dl", ".decl c(x:number)\nc(7).\n");
  std::string main = dir.write("prog/main.dl", "#include \"common.dl\"\n");
  ast::Program program;
  Diagnostics diag;
  ParseOptions options;
  EXPECT_FALSE(parse_file(main, program, diag, options));
  ASSERT_FALSE(diag.all().empty());
  EXPECT_NE(diag.all()[0].message.find("cannot find included file \"common.dl\""), std::string::npos);
  EXPECT_EQ(diag.all()[0].location.line, 1u);
  EXPECT_EQ(diag.all()[0].location.column, 10u);

  ast::Program program2;
  Diagnostics diag2;
  options.include_dirs.push_back((dir.path() / "lib").string());
  ASSERT_TRUE(parse_file(main, program2, diag2, options)) << diag2.format_all();
  ASSERT_EQ(program2.clauses.size(), 1u);
  EXPECT_EQ(program2.clauses[0].head.args[0].integer, 7);
}

TEST(ParserTest, IncludeCycleIsReported) {
  TempDir dir;
  dir.write("a.dl", "#include \"b.dl\"\n.decl a(x:number)\n");
  dir.write("b.dl", ".decl b(x:number)\n#include \"a.dl\"\n");
  ast::Program program;
  Diagnostics diag;
  EXPECT_FALSE(parse_file((dir.path() / "a.dl").string(), program, diag));
  ASSERT_EQ(diag.error_count(), 1u) << diag.format_all();
  EXPECT_NE(diag.all()[0].message.find("includes itself"), std::string::npos);
  EXPECT_EQ(diag.all()[0].location.line, 2u);
  // the declarations of both files were still read
  EXPECT_EQ(program.relations.size(), 2u);
}

TEST(ParserTest, SameFileIncludedTwiceNonRecursivelyIsAllowed) {
  TempDir dir;
  dir.write("x.dl", "x(1).\n");
  std::string main = dir.write("m.dl", ".decl x(a:number)\n#include \"x.dl\"\n#include \"x.dl\"\n");
  ast::Program program;
  Diagnostics diag;
  EXPECT_TRUE(parse_file(main, program, diag)) << diag.format_all();
  EXPECT_EQ(program.clauses.size(), 2u);
}

TEST(ParserTest, UnsupportedPreprocessorDirective) {
  auto p = parse("#ifdef FOO\n.decl a(x:number)\n");
  EXPECT_FALSE(p->ok);
  ASSERT_EQ(p->diag.error_count(), 1u) << errors_of(*p);
  EXPECT_NE(p->diag.all()[0].message.find("'#ifdef' is not supported"), std::string::npos);
  EXPECT_EQ(p->diag.all()[0].location.line, 1u);
  EXPECT_EQ(p->diag.all()[0].location.column, 1u);
  EXPECT_EQ(p->program.relations.size(), 1u);  // parsing went on after the line
}

TEST(ParserTest, MissingFileIsAnError) {
  ast::Program program;
  Diagnostics diag;
  EXPECT_FALSE(parse_file("/nonexistent/dir/prog.dl", program, diag));
  ASSERT_EQ(diag.error_count(), 1u);
  EXPECT_NE(diag.all()[0].message.find("cannot read file"), std::string::npos);
}

// ----------------------------------------------------------------------------------------------
// Syntax errors and recovery

TEST(ParserTest, MissingDotReportsExactPosition) {
  auto p = parse(".decl a(x:number)\n.decl b(x:number)\nb(X) :- a(X)\nb(1).\n");
  EXPECT_FALSE(p->ok);
  ASSERT_FALSE(p->diag.all().empty());
  const auto& d = p->diag.all()[0];
  EXPECT_EQ(d.severity, Severity::Error);
  EXPECT_EQ(d.location.line, 4u);
  EXPECT_EQ(d.location.column, 1u);
  EXPECT_NE(d.message.find("expected"), std::string::npos) << d.message;
  EXPECT_NE(d.message.find("'b'"), std::string::npos) << d.message;
}

TEST(ParserTest, MissingCloseParenInAtom) {
  auto p = parse(".decl a(x:number, y:number)\na(1, 2.\n");
  EXPECT_FALSE(p->ok);
  ASSERT_FALSE(p->diag.all().empty());
  const auto& d = p->diag.all()[0];
  EXPECT_EQ(d.location.line, 2u);
  EXPECT_EQ(d.location.column, 7u);
  EXPECT_NE(d.message.find("')' to close the atom's arguments"), std::string::npos) << d.message;
}

TEST(ParserTest, BadTokenAtTopLevel) {
  auto p = parse(".decl a(x:number)\n\n   ) a(1).\n");
  EXPECT_FALSE(p->ok);
  ASSERT_FALSE(p->diag.all().empty());
  EXPECT_EQ(p->diag.all()[0].location.line, 3u);
  EXPECT_EQ(p->diag.all()[0].location.column, 4u);
  EXPECT_NE(p->diag.all()[0].message.find("expected a declaration, a fact or a rule"), std::string::npos);
}

TEST(ParserTest, RecoveryReportsTwoErrorsInOneFile) {
  auto p = parse(
      ".decl a(x:number)\n"
      ".decl b(x:number)\n"
      "b(X) :- a(X) a(X).\n"  // error 1: line 3 col 14
      "a(1).\n"
      "b(X) :- a(X), X < .\n"  // error 2: line 5 col 19
      "a(2).\n");
  EXPECT_FALSE(p->ok);
  ASSERT_EQ(p->diag.error_count(), 2u) << errors_of(*p);
  EXPECT_EQ(p->diag.all()[0].location.line, 3u);
  EXPECT_EQ(p->diag.all()[0].location.column, 14u);
  EXPECT_EQ(p->diag.all()[1].location.line, 5u);
  EXPECT_EQ(p->diag.all()[1].location.column, 19u);
  EXPECT_NE(p->diag.all()[1].message.find("expected an expression"), std::string::npos) << errors_of(*p);
  // the good clauses around the errors are kept
  ASSERT_EQ(p->program.clauses.size(), 2u);
  EXPECT_EQ(ast::to_string(p->program.clauses[0]), "a(1).");
  EXPECT_EQ(ast::to_string(p->program.clauses[1]), "a(2).");
}

TEST(ParserTest, RecoveryResumesAtTheNextDirective) {
  auto p = parse(".decl a(x:number\n.decl b(x:number)\n.decl c(x:)\n.decl d(x:number)\n");
  EXPECT_FALSE(p->ok);
  ASSERT_EQ(p->diag.error_count(), 2u) << errors_of(*p);
  EXPECT_EQ(p->diag.all()[0].location.line, 2u);
  EXPECT_EQ(p->diag.all()[1].location.line, 3u);
  EXPECT_EQ(p->diag.all()[1].location.column, 11u);
  ASSERT_EQ(p->program.relations.size(), 2u);
  EXPECT_EQ(p->program.relations[0].name, "b");
  EXPECT_EQ(p->program.relations[1].name, "d");
}

TEST(ParserTest, FormattedDiagnosticQuotesTheLineWithACaret) {
  auto p = parse(".decl a(x:number)\na(1) :- .\n", "prog.dl");
  EXPECT_FALSE(p->ok);
  ASSERT_FALSE(p->diag.all().empty());
  std::string text = p->diag.format(p->diag.all()[0]);
  EXPECT_EQ(text.rfind("prog.dl:2:9: error: ", 0), 0u) << text;
  EXPECT_NE(text.find("  a(1) :- .\n          ^\n"), std::string::npos) << text;
}

TEST(ParserTest, UnsupportedFeaturesHaveClearMessages) {
  struct Case {
    const char* text;
    const char* message;
  };
  const Case cases[] = {
      {".decl a(x:number)\na($).\n", "expected a branch name after '$'"},
      {".decl a(x:number)\na(@f(1)).\n", "user-defined functor '@f' is not supported"},
  };
  for (const auto& c : cases) {
    auto p = parse(c.text);
    EXPECT_FALSE(p->ok) << c.text;
    ASSERT_FALSE(p->diag.all().empty()) << c.text;
    EXPECT_NE(p->diag.all()[0].message.find(c.message), std::string::npos) << p->diag.all()[0].message;
    EXPECT_EQ(p->diag.all()[0].location.line, 2u);
    EXPECT_EQ(p->diag.all()[0].location.column, 3u);
  }
}

// ----------------------------------------------------------------------------------------------
// parse_atom / parse_query

TEST(ParserTest, ParseAtomAndQuery) {
  Diagnostics diag;
  auto a = parse_atom("store_in(\"cube\", T).", "<atom>", diag);
  ASSERT_TRUE(a) << diag.format_all();
  EXPECT_EQ(a->relation, "store_in");
  ASSERT_EQ(a->args.size(), 2u);
  EXPECT_EQ(a->args[1].kind, Expr::Kind::Variable);

  auto bad = parse_atom("p(1) q(2)", "<atom>", diag);
  EXPECT_FALSE(bad);
  EXPECT_NE(diag.all().back().message.find("after the atom"), std::string::npos);

  auto q = parse_query("p(X, Y), !q(Y), X < 3.", "<query>", diag);
  ASSERT_TRUE(q);
  ASSERT_EQ(q->size(), 3u);
  EXPECT_EQ((*q)[1].kind, Literal::Kind::Negative);
  EXPECT_EQ((*q)[2].kind, Literal::Kind::Constraint);

  std::size_t before = diag.error_count();
  auto disj = parse_query("p(X) ; q(X)", "<query>", diag);
  EXPECT_FALSE(disj);
  EXPECT_EQ(diag.error_count(), before + 1);
  EXPECT_NE(diag.all().back().message.find("';' is not allowed"), std::string::npos);
}

}  // namespace
}  // namespace restock::reasoner
