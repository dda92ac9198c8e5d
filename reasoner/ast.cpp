#include "reasoner/ast.h"

#include <sstream>

namespace restock::reasoner::ast {

const char* base_type_name(BaseType t) {
  switch (t) {
    case BaseType::Symbol: return "symbol";
    case BaseType::Number: return "number";
    case BaseType::Unsigned: return "unsigned";
    case BaseType::Float: return "float";
    case BaseType::Record: return "record";
  }
  return "?";
}

const char* functor_name(Functor f) {
  switch (f) {
    case Functor::Neg: return "-";
    case Functor::Add: return "+";
    case Functor::Sub: return "-";
    case Functor::Mul: return "*";
    case Functor::Div: return "/";
    case Functor::Mod: return "%";
    case Functor::Pow: return "^";
    case Functor::BAnd: return "band";
    case Functor::BOr: return "bor";
    case Functor::BXor: return "bxor";
    case Functor::BNot: return "bnot";
    case Functor::BShl: return "bshl";
    case Functor::BShr: return "bshr";
    case Functor::LAnd: return "land";
    case Functor::LOr: return "lor";
    case Functor::LNot: return "lnot";
    case Functor::Cat: return "cat";
    case Functor::Strlen: return "strlen";
    case Functor::Substr: return "substr";
    case Functor::ToNumber: return "to_number";
    case Functor::ToString: return "to_string";
    case Functor::ToFloat: return "to_float";
    case Functor::ToUnsigned: return "to_unsigned";
    case Functor::Min: return "min";
    case Functor::Max: return "max";
    case Functor::Ord: return "ord";
    case Functor::Range: return "range";
    case Functor::Record: return "[]";
    case Functor::Adt: return "$";
    case Functor::Nil: return "nil";
    case Functor::Autoinc: return "autoinc";
    case Functor::Sin: return "sin";
    case Functor::Cos: return "cos";
    case Functor::Tan: return "tan";
    case Functor::Asin: return "asin";
    case Functor::Acos: return "acos";
    case Functor::Atan: return "atan";
    case Functor::Sinh: return "sinh";
    case Functor::Cosh: return "cosh";
    case Functor::Tanh: return "tanh";
    case Functor::Asinh: return "asinh";
    case Functor::Acosh: return "acosh";
    case Functor::Atanh: return "atanh";
    case Functor::Log: return "log";
    case Functor::Exp: return "exp";
  }
  return "?";
}

bool is_math_functor(Functor f) { return f >= Functor::Sin && f <= Functor::Exp; }

const char* compare_op_name(CompareOp op) {
  switch (op) {
    case CompareOp::Eq: return "=";
    case CompareOp::Ne: return "!=";
    case CompareOp::Lt: return "<";
    case CompareOp::Le: return "<=";
    case CompareOp::Gt: return ">";
    case CompareOp::Ge: return ">=";
    case CompareOp::Match: return "match";
    case CompareOp::Contains: return "contains";
    case CompareOp::NotMatch: return "!match";
    case CompareOp::NotContains: return "!contains";
  }
  return "?";
}

bool is_string_test(CompareOp op) {
  return op == CompareOp::Match || op == CompareOp::Contains || op == CompareOp::NotMatch ||
         op == CompareOp::NotContains;
}

CompareOp negate(CompareOp op) {
  switch (op) {
    case CompareOp::Eq: return CompareOp::Ne;
    case CompareOp::Ne: return CompareOp::Eq;
    case CompareOp::Lt: return CompareOp::Ge;
    case CompareOp::Le: return CompareOp::Gt;
    case CompareOp::Gt: return CompareOp::Le;
    case CompareOp::Ge: return CompareOp::Lt;
    case CompareOp::Match: return CompareOp::NotMatch;
    case CompareOp::Contains: return CompareOp::NotContains;
    case CompareOp::NotMatch: return CompareOp::Match;
    case CompareOp::NotContains: return CompareOp::Contains;
  }
  return op;
}

Expr::Expr(const Expr& o)
    : kind(o.kind),
      location(o.location),
      text(o.text),
      integer(o.integer),
      real(o.real),
      functor(o.functor),
      args(o.args),
      aggregate(o.aggregate ? std::make_shared<Aggregate>(*o.aggregate) : nullptr),
      type(o.type),
      operand_type(o.operand_type) {}

Expr& Expr::operator=(const Expr& o) {
  if (this != &o) *this = Expr(o);
  return *this;
}

Aggregate::Aggregate(const Aggregate& o)
    : op(o.op),
      target(o.target ? std::make_unique<Expr>(*o.target) : nullptr),
      body(o.body),
      location(o.location),
      injected(o.injected),
      injected_known(o.injected_known) {}

const char* aggregate_op_name(AggregateOp op) {
  switch (op) {
    case AggregateOp::Count: return "count";
    case AggregateOp::Sum: return "sum";
    case AggregateOp::Min: return "min";
    case AggregateOp::Max: return "max";
    case AggregateOp::Mean: return "mean";
  }
  return "?";
}

const std::string* IoDirective::param(const std::string& key) const {
  for (const auto& [k, v] : params)
    if (k == key) return &v;
  return nullptr;
}

namespace {

bool is_infix(Functor f) {
  switch (f) {
    case Functor::Add:
    case Functor::Sub:
    case Functor::Mul:
    case Functor::Div:
    case Functor::Mod:
    case Functor::Pow:
    case Functor::BAnd:
    case Functor::BOr:
    case Functor::BXor:
    case Functor::BShl:
    case Functor::BShr:
    case Functor::LAnd:
    case Functor::LOr: return true;
    default: return false;
  }
}

std::string quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      default: out += c;
    }
  }
  return out + "\"";
}

std::string join_literals(const std::vector<Literal>& body) {
  std::string out;
  for (std::size_t i = 0; i < body.size(); ++i) {
    if (i) out += ", ";
    out += to_string(body[i]);
  }
  return out;
}

}  // namespace

std::string to_string(const Expr& e) {
  switch (e.kind) {
    case Expr::Kind::Variable: return e.text;
    case Expr::Kind::Wildcard: return "_";
    case Expr::Kind::NumberLit:
    case Expr::Kind::UnsignedLit:
    case Expr::Kind::FloatLit: return e.text;
    case Expr::Kind::StringLit: return quote(e.text);
    case Expr::Kind::Call: {
      if (e.functor == Functor::Neg) return "-" + to_string(e.args[0]);
      if (e.functor == Functor::Nil) return "nil";
      if (e.functor == Functor::Record || (e.functor == Functor::Adt && !e.args.empty())) {
        std::string out = e.functor == Functor::Record ? "[" : "$" + e.text + "(";
        for (std::size_t i = 0; i < e.args.size(); ++i) out += (i ? ", " : "") + to_string(e.args[i]);
        return out + (e.functor == Functor::Record ? "]" : ")");
      }
      if (e.functor == Functor::Adt) return "$" + e.text;
      if (is_infix(e.functor) && e.args.size() == 2) {
        const char* name = functor_name(e.functor);
        bool word = name[0] >= 'a' && name[0] <= 'z';
        return "(" + to_string(e.args[0]) + (word ? std::string(" ") + name + " " : std::string(" ") + name + " ") +
               to_string(e.args[1]) + ")";
      }
      std::string out = std::string(functor_name(e.functor)) + "(";
      for (std::size_t i = 0; i < e.args.size(); ++i) {
        if (i) out += ", ";
        out += to_string(e.args[i]);
      }
      return out + ")";
    }
    case Expr::Kind::Aggregate: {
      const Aggregate& a = *e.aggregate;
      std::string out = aggregate_op_name(a.op);
      if (a.target) out += " " + to_string(*a.target);
      return out + " : { " + join_literals(a.body) + " }";
    }
  }
  return "?";
}

std::string to_string(const Atom& a) {
  std::string out = a.relation + "(";
  for (std::size_t i = 0; i < a.args.size(); ++i) {
    if (i) out += ", ";
    out += to_string(a.args[i]);
  }
  return out + ")";
}

std::string to_string(const Literal& l) {
  switch (l.kind) {
    case Literal::Kind::Positive: return to_string(l.atom);
    case Literal::Kind::Negative: return "!" + to_string(l.atom);
    case Literal::Kind::True: return "true";
    case Literal::Kind::False: return "false";
    case Literal::Kind::Constraint:
      if (is_string_test(l.op))
        return std::string(compare_op_name(l.op)) + "(" + to_string(l.lhs) + ", " + to_string(l.rhs) + ")";
      return to_string(l.lhs) + " " + compare_op_name(l.op) + " " + to_string(l.rhs);
  }
  return "?";
}

std::string to_string(const Clause& c) {
  if (c.body.empty()) return to_string(c.head) + ".";
  return to_string(c.head) + " :- " + join_literals(c.body) + ".";
}

}  // namespace restock::reasoner::ast
