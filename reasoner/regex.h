// Regular expressions for `match`: the ECMAScript syntax std::regex reads (the subset without
// back-references and look-arounds), matched by simulating the automaton over all states at once.
// Time is linear in the text times the pattern's size, memory linear in the pattern, with no
// recursion on the text: long symbols and long patterns cannot exhaust the stack.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace restock::reasoner {

class Regex {
 public:
  /// Compiles `pattern`; on failure ok() is false and error() says why.
  explicit Regex(std::string_view pattern);

  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  /// True when the whole of `text` matches (as std::regex_match).
  bool full_match(std::string_view text) const;

  /// Patterns compiling to more instructions than this are refused ("too large").
  static constexpr std::size_t kMaxProgram = 1u << 16;
  /// Groups nested deeper than this are refused.
  static constexpr int kMaxNesting = 256;

 private:
  enum class Op : std::uint8_t { Byte, Any, Class, Split, Jump, Begin, End, WordBoundary, NotWordBoundary, Match };
  struct Inst {
    Op op = Op::Match;
    std::uint8_t byte = 0;
    std::uint32_t x = 0, y = 0;  // Split: both targets; Jump: x; Class: the class's index
  };
  struct Node;
  class Parser;

  std::uint32_t emit(const Node& n);
  std::uint32_t add(Inst i);

  std::vector<Inst> program_;
  std::vector<std::vector<bool>> classes_;  // 256 flags each
  std::uint32_t start_ = 0;
  std::string error_;
};

}  // namespace restock::reasoner
