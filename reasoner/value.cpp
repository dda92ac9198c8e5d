#include "reasoner/value.h"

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

bool parse_value(std::string_view field, BaseType type, SymbolTable& symbols, Value& out) {
  if (type == BaseType::Symbol) {
    out = symbols.intern(field);
    return true;
  }
  // Trim surrounding blanks: they are never part of a number.
  while (!field.empty() && (field.front() == ' ')) field.remove_prefix(1);
  while (!field.empty() && (field.back() == ' ')) field.remove_suffix(1);
  if (field.empty()) return false;
  const char* b = field.data();
  const char* e = b + field.size();
  if (type == BaseType::Float) {
    std::string copy(field);
    char* end = nullptr;
    double d = std::strtod(copy.c_str(), &end);
    if (end != copy.c_str() + copy.size()) return false;
    out = from_float(static_cast<float>(d));
    return true;
  }
  int base = 10;
  if (field.size() > 2 && field[0] == '0' && (field[1] == 'x' || field[1] == 'b')) {
    base = field[1] == 'x' ? 16 : 2;
    b += 2;
  }
  if (type == BaseType::Number) {
    std::int32_t n = 0;
    auto r = std::from_chars(b, e, n, base);
    if (r.ec != std::errc() || r.ptr != e) return false;
    out = from_number(n);
    return true;
  }
  std::uint32_t u = 0;
  auto r = std::from_chars(b, e, u, base);
  if (r.ec != std::errc() || r.ptr != e) return false;
  out = u;
  return true;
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
