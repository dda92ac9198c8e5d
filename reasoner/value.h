// Values of the evaluator: one 32-bit word, as in Soufflé's default build. Its meaning comes from
// the column's base type: a signed number, an unsigned number, the bits of a float, or the id of
// an interned symbol.
#pragma once

#include <cstdint>
#include <cstring>
#include <deque>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "reasoner/ast.h"

namespace restock::reasoner {

using Value = std::uint32_t;
using ast::BaseType;

inline Value from_number(std::int32_t n) { return static_cast<Value>(n); }
inline std::int32_t as_number(Value v) { return static_cast<std::int32_t>(v); }
inline Value from_float(float f) {
  Value v;
  std::memcpy(&v, &f, sizeof v);
  return v;
}
inline float as_float(Value v) {
  float f;
  std::memcpy(&f, &v, sizeof f);
  return f;
}

/// Interned strings: each distinct symbol gets a dense id, in order of first appearance.
class SymbolTable {
 public:
  Value intern(std::string_view text);
  /// The id of `text` if it was interned, otherwise false.
  bool find(std::string_view text, Value& id) const;
  const std::string& text(Value id) const { return *strings_[id]; }
  std::size_t size() const { return strings_.size(); }

 private:
  std::deque<std::string> storage_;
  std::vector<const std::string*> strings_;
  std::unordered_map<std::string_view, Value> ids_;
};

/// The value as Soufflé writes it in a .csv file (symbols unquoted; floats with nine significant
/// digits, which read back to the same value).
std::string format_value(Value v, BaseType type, const SymbolTable& symbols);
/// The value for people (query tables, the REPL): as format_value, but a float with the fewest
/// digits (six to nine) that read back to the same value: 0.05, not 0.0500000007.
std::string format_display(Value v, BaseType type, const SymbolTable& symbols);
/// The value as it is written in a program (symbols quoted, floats as format_display).
std::string format_literal(Value v, BaseType type, const SymbolTable& symbols);
/// Reads a numeric literal as a value of a number, unsigned or float column, by the one rule of
/// programs and fact files (reasoner/README.md, "Numbers"): `-`? then decimal digits, `0x` hex or
/// `0b` binary digits for any numeric column, or a decimal with a fraction and/or an exponent for a
/// float column; no blanks, no `+`, no `nan`/`inf`; the value must fit the column (32 bits; a float
/// must be finite and a non-zero literal must not round to zero). Returns "" when it reads, otherwise
/// why not ("is out of range for a 32-bit float", ...), to follow "'TEXT' ".
std::string read_numeric(std::string_view text, BaseType type, Value& out);
/// Parses a field of a fact file (symbols as they are, numbers by read_numeric); false when it does
/// not read as the type, with the reason in `why` when given.
bool parse_value(std::string_view field, BaseType type, SymbolTable& symbols, Value& out, std::string* why = nullptr);
/// Three-way comparison by the type's order (symbols: by their text).
int compare_values(Value a, Value b, BaseType type, const SymbolTable& symbols);

/// Orders tuples column by column, each by its type's order: how outputs and answers are sorted.
struct TupleLess {
  const std::vector<BaseType>& types;
  const SymbolTable& symbols;
  bool operator()(const std::vector<Value>& x, const std::vector<Value>& y) const {
    for (std::size_t i = 0; i < x.size(); ++i) {
      int c = compare_values(x[i], y[i], types[i], symbols);
      if (c) return c < 0;
    }
    return false;
  }
};

}  // namespace restock::reasoner
