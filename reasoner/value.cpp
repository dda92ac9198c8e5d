#include "reasoner/value.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace restock::reasoner {

Value SymbolTable::intern(std::string_view text) {
  auto it = ids_.find(text);
  if (it != ids_.end()) return it->second;
  storage_.emplace_back(text);
  const std::string* stored = &storage_.back();
  Value id = static_cast<Value>(strings_.size());
  strings_.push_back(stored);
  ids_.emplace(std::string_view(*stored), id);
  return id;
}

bool SymbolTable::find(std::string_view text, Value& id) const {
  auto it = ids_.find(text);
  if (it == ids_.end()) return false;
  id = it->second;
  return true;
}

namespace {

// As Soufflé writes a float: nine significant digits (max_digits10 of a 32-bit float), so the
// text reads back to the same value.
std::string format_float(float f) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(f));
  return buf;
}

// The shortest of %g with 6 to 9 significant digits that reads back to the same float.
std::string format_float_short(float f) {
  char buf[64];
  for (int precision = 6; precision < 9; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, static_cast<double>(f));
    if (std::strtof(buf, nullptr) == f) return buf;
  }
  return format_float(f);
}

}  // namespace

std::string format_value(Value v, BaseType type, const SymbolTable& symbols) {
  switch (type) {
    case BaseType::Symbol: return symbols.text(v);
    case BaseType::Number: return std::to_string(as_number(v));
    case BaseType::Unsigned: return std::to_string(v);
    case BaseType::Float: return format_float(as_float(v));
  }
  return "?";
}

std::string format_display(Value v, BaseType type, const SymbolTable& symbols) {
  if (type == BaseType::Float) return format_float_short(as_float(v));
  return format_value(v, type, symbols);
}

std::string format_literal(Value v, BaseType type, const SymbolTable& symbols) {
  if (type != BaseType::Symbol) return format_display(v, type, symbols);
  std::string out = "\"";
  for (char c : symbols.text(v)) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

namespace {

bool all_digits(std::string_view s, int base) {
  if (s.empty()) return false;
  for (char c : s) {
    bool ok = base == 16  ? std::isxdigit(static_cast<unsigned char>(c)) != 0
              : base == 2 ? (c == '0' || c == '1')
                          : std::isdigit(static_cast<unsigned char>(c)) != 0;
    if (!ok) return false;
  }
  return true;
}

// A decimal float literal: digits, then '.' and digits and/or an exponent (at least one of them).
bool is_decimal_float(std::string_view s) {
  std::size_t i = 0;
  auto digits = [&] {
    std::size_t b = i;
    while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) ++i;
    return i > b;
  };
  if (!digits()) return false;
  bool fraction = false, exponent = false;
  if (i < s.size() && s[i] == '.') {
    ++i;
    if (!digits()) return false;
    fraction = true;
  }
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    ++i;
    if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
    if (!digits()) return false;
    exponent = true;
  }
  return i == s.size() && (fraction || exponent);
}

const char* type_article(BaseType type) { return type == BaseType::Unsigned ? "an " : "a "; }

}  // namespace

std::string read_numeric(std::string_view text, BaseType type, Value& out) {
  std::string not_one = std::string("is not ") + type_article(type) + base_type_name(type);
  if (text.empty()) return not_one + " (empty)";
  for (char c : text) {
    if (c == '\r') return not_one + " (a carriage return in it: lines that end in CR alone are not read as lines)";
    if (std::isspace(static_cast<unsigned char>(c))) return not_one + " (a number has no blanks in or around it)";
  }
  std::string_view body = text;
  bool negative = body.front() == '-';
  if (negative) body.remove_prefix(1);
  if (text.front() == '+') return not_one + " (no '+' sign: write the digits)";
  int base = 10;
  if (body.size() > 2 && body[0] == '0' && (body[1] == 'x' || body[1] == 'b')) {
    base = body[1] == 'x' ? 16 : 2;
    body.remove_prefix(2);
  }
  if (all_digits(body, base)) {
    if (negative && type == BaseType::Unsigned) return not_one + " (a negative value in an unsigned column)";
    std::uint64_t magnitude = 0;
    auto r = std::from_chars(body.data(), body.data() + body.size(), magnitude, base);
    bool huge = r.ec != std::errc();
    switch (type) {
      case BaseType::Number:
        if (huge || magnitude > (negative ? 2147483648ULL : 2147483647ULL))
          return "is out of range for a number (32-bit signed: -2147483648 to 2147483647)";
        out = from_number(static_cast<std::int32_t>(negative ? -static_cast<std::int64_t>(magnitude)
                                                             : static_cast<std::int64_t>(magnitude)));
        return "";
      case BaseType::Unsigned:
        if (huge || magnitude > 4294967295ULL) return "is out of range for an unsigned (32-bit: 0 to 4294967295)";
        out = static_cast<Value>(magnitude);
        return "";
      case BaseType::Float: {
        float f = 0;
        if (base == 10) {
          auto rf = std::from_chars(body.data(), body.data() + body.size(), f);
          if (rf.ec != std::errc()) return "is out of range for a 32-bit float (largest about 3.40282347e+38)";
        } else {
          if (huge) return "is out of range for a 32-bit float (largest about 3.40282347e+38)";
          f = static_cast<float>(static_cast<double>(magnitude));
        }
        out = from_float(negative ? -f : f);
        return "";
      }
      case BaseType::Symbol: break;
    }
    return not_one;
  }
  if (base == 10 && is_decimal_float(body)) {
    if (type != BaseType::Float)
      return not_one + " (a float in " + type_article(type) + base_type_name(type) + " column)";
    float f = 0;
    auto r = std::from_chars(body.data(), body.data() + body.size(), f);
    if (r.ec == std::errc::result_out_of_range) {
      // from_chars says out of range for an overflow and for a non-zero value that rounds to zero.
      return "is out of range for a 32-bit float (largest about 3.40282347e+38, smallest non-zero about "
             "1.40129846e-45)";
    }
    if (r.ec != std::errc() || r.ptr != body.data() + body.size()) return not_one;
    out = from_float(negative ? -f : f);
    return "";
  }
  std::string lower;
  for (char c : body) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (type == BaseType::Float && (lower == "nan" || lower == "inf" || lower == "infinity"))
    return not_one + " (nan and inf are not float literals)";
  return not_one;
}

bool parse_value(std::string_view field, BaseType type, SymbolTable& symbols, Value& out, std::string* why) {
  if (type == BaseType::Symbol) {
    out = symbols.intern(field);
    return true;
  }
  std::string reason = read_numeric(field, type, out);
  if (why) *why = reason;
  return reason.empty();
}

int compare_values(Value a, Value b, BaseType type, const SymbolTable& symbols) {
  switch (type) {
    case BaseType::Symbol: {
      if (a == b) return 0;
      int c = symbols.text(a).compare(symbols.text(b));
      return c < 0 ? -1 : c > 0 ? 1 : 0;
    }
    case BaseType::Number: {
      auto x = as_number(a), y = as_number(b);
      return x < y ? -1 : x > y ? 1 : 0;
    }
    case BaseType::Unsigned: return a < b ? -1 : a > b ? 1 : 0;
    case BaseType::Float: {
      float x = as_float(a), y = as_float(b);
      return x < y ? -1 : x > y ? 1 : 0;
    }
  }
  return 0;
}

}  // namespace restock::reasoner
