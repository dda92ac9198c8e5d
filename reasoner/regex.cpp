#include "reasoner/regex.h"

#include <cctype>
#include <memory>

namespace restock::reasoner {

struct Regex::Node {
  enum class Kind : std::uint8_t {
    Empty,
    Byte,
    Any,
    Class,
    Begin,
    End,
    WordBoundary,
    NotWordBoundary,
    Concat,
    Alt,
    Repeat
  };
  Kind kind = Kind::Empty;
  std::uint8_t byte = 0;
  std::uint32_t cls = 0;
  int min = 0, max = -1;  // Repeat: max -1 is unbounded
  std::vector<Node> children;
};

namespace {

struct BadPattern {
  std::string why;
};

bool is_word(unsigned char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
}
bool is_space(unsigned char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\v' || c == '\f' || c == '\r'; }
bool is_digit(unsigned char c) { return c >= '0' && c <= '9'; }
int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

class Regex::Parser {
 public:
  Parser(std::string_view p, std::vector<std::vector<bool>>& classes) : p_(p), classes_(classes) {}

  Node parse() {
    Node n = alternation(0);
    if (pos_ < p_.size()) throw BadPattern{"unmatched ')'"};
    return n;
  }

 private:
  bool at_end() const { return pos_ >= p_.size(); }
  char peek() const { return p_[pos_]; }

  Node alternation(int depth) {
    if (depth > kMaxNesting) throw BadPattern{"groups nest too deeply"};
    Node first = concatenation(depth);
    if (at_end() || peek() != '|') return first;
    Node alt;
    alt.kind = Node::Kind::Alt;
    alt.children.push_back(std::move(first));
    while (!at_end() && peek() == '|') {
      ++pos_;
      alt.children.push_back(concatenation(depth));
    }
    return alt;
  }

  Node concatenation(int depth) {
    Node cat;
    cat.kind = Node::Kind::Concat;
    while (!at_end() && peek() != '|' && peek() != ')') cat.children.push_back(repetition(depth));
    if (cat.children.size() == 1) return std::move(cat.children.front());
    return cat;
  }

  bool read_number(int& out) {
    std::size_t b = pos_;
    long v = 0;
    while (!at_end() && is_digit(static_cast<unsigned char>(peek()))) {
      v = v * 10 + (peek() - '0');
      if (v > 100000) throw BadPattern{"repetition count too large"};
      ++pos_;
    }
    out = static_cast<int>(v);
    return pos_ > b;
  }

  Node repetition(int depth) {
    Node atom_node = atom(depth);
    bool quantified = false;
    while (!at_end()) {
      char c = peek();
      int min = 0, max = -1;
      if (c == '*') {
        ++pos_;
      } else if (c == '+') {
        ++pos_;
        min = 1;
      } else if (c == '?') {
        ++pos_;
        max = 1;
      } else if (c == '{') {
        ++pos_;
        if (!read_number(min)) throw BadPattern{"expected a number after '{'"};
        max = min;
        if (!at_end() && peek() == ',') {
          ++pos_;
          if (!read_number(max)) max = -1;
        }
        if (at_end() || peek() != '}') throw BadPattern{"expected '}' to close the repetition"};
        ++pos_;
        if (max >= 0 && max < min) throw BadPattern{"repetition range out of order"};
      } else {
        break;
      }
      if (quantified) throw BadPattern{"nothing to repeat"};
      quantified = true;
      switch (atom_node.kind) {
        case Node::Kind::Begin:
        case Node::Kind::End:
        case Node::Kind::WordBoundary:
        case Node::Kind::NotWordBoundary: throw BadPattern{"an assertion cannot be repeated"};
        default: break;
      }
      if (!at_end() && peek() == '?') ++pos_;  // lazy: the same for a whole-text match
      Node rep;
      rep.kind = Node::Kind::Repeat;
      rep.min = min;
      rep.max = max;
      rep.children.push_back(std::move(atom_node));
      atom_node = std::move(rep);
    }
    return atom_node;
  }

  std::uint32_t new_class() {
    classes_.emplace_back(256, false);
    return static_cast<std::uint32_t>(classes_.size() - 1);
  }

  static void add_named(std::vector<bool>& set, char which) {
    for (int c = 0; c < 256; ++c) {
      auto u = static_cast<unsigned char>(c);
      bool in = false;
      switch (which) {
        case 'd':
        case 'D': in = is_digit(u); break;
        case 'w':
        case 'W': in = is_word(u); break;
        default: in = is_space(u); break;
      }
      if (which == 'D' || which == 'W' || which == 'S') in = !in;
      if (in) set[static_cast<std::size_t>(c)] = true;
    }
  }

  // `[:name:]` inside a bracket expression.
  static void add_posix(std::vector<bool>& set, std::string_view name) {
    int (*test)(int) = nullptr;
    if (name == "alnum")
      test = [](int c) { return std::isalnum(c); };
    else if (name == "alpha")
      test = [](int c) { return std::isalpha(c); };
    else if (name == "blank")
      test = [](int c) { return int(c == ' ' || c == '\t'); };
    else if (name == "cntrl")
      test = [](int c) { return std::iscntrl(c); };
    else if (name == "digit" || name == "d")
      test = [](int c) { return std::isdigit(c); };
    else if (name == "graph")
      test = [](int c) { return std::isgraph(c); };
    else if (name == "lower")
      test = [](int c) { return std::islower(c); };
    else if (name == "print")
      test = [](int c) { return std::isprint(c); };
    else if (name == "punct")
      test = [](int c) { return std::ispunct(c); };
    else if (name == "space" || name == "s")
      test = [](int c) { return std::isspace(c); };
    else if (name == "upper")
      test = [](int c) { return std::isupper(c); };
    else if (name == "xdigit")
      test = [](int c) { return std::isxdigit(c); };
    else if (name == "w")
      test = [](int c) { return int(is_word(static_cast<unsigned char>(c))); };
    else
      throw BadPattern{"unknown character class [:" + std::string(name) + ":]"};
    for (int c = 0; c < 128; ++c)
      if (test(c)) set[static_cast<std::size_t>(c)] = true;
  }

  // An escape's byte (after the backslash) for the escapes that stand for one character.
  std::uint8_t escaped_byte(bool in_class) {
    char e = p_[pos_++];
    switch (e) {
      case 'n': return '\n';
      case 't': return '\t';
      case 'r': return '\r';
      case 'f': return '\f';
      case 'v': return '\v';
      case '0': return 0;
      case 'b':
        if (in_class) return '\b';
        break;
      case 'x': {
        if (pos_ + 2 > p_.size() || hex_value(p_[pos_]) < 0 || hex_value(p_[pos_ + 1]) < 0)
          throw BadPattern{"expected two hex digits after \\x"};
        int v = hex_value(p_[pos_]) * 16 + hex_value(p_[pos_ + 1]);
        pos_ += 2;
        return static_cast<std::uint8_t>(v);
      }
      case 'u': {
        int v = 0;
        for (int k = 0; k < 4; ++k) {
          if (at_end() || hex_value(peek()) < 0) throw BadPattern{"expected four hex digits after \\u"};
          v = v * 16 + hex_value(p_[pos_++]);
        }
        if (v > 0x7f) throw BadPattern{"\\u escapes beyond ASCII are not supported"};
        return static_cast<std::uint8_t>(v);
      }
      case 'c': {
        if (at_end() || !std::isalpha(static_cast<unsigned char>(peek())))
          throw BadPattern{"expected a letter after \\c"};
        return static_cast<std::uint8_t>(p_[pos_++] % 32);
      }
      default: break;
    }
    if (e >= '1' && e <= '9') throw BadPattern{"back-references are not supported"};
    if (is_word(static_cast<unsigned char>(e)) && e != '_') throw BadPattern{std::string("unknown escape \\") + e};
    return static_cast<std::uint8_t>(e);
  }

  Node atom(int depth) {
    Node n;
    char c = p_[pos_];
    switch (c) {
      case '(': {
        ++pos_;
        if (!at_end() && peek() == '?') {
          if (pos_ + 1 < p_.size() && p_[pos_ + 1] == ':') {
            pos_ += 2;
          } else {
            throw BadPattern{"look-ahead groups are not supported"};
          }
        }
        n = alternation(depth + 1);
        if (at_end() || peek() != ')') throw BadPattern{"missing ')'"};
        ++pos_;
        return n;
      }
      case '[': return char_class();
      case '.': {
        ++pos_;
        n.kind = Node::Kind::Class;
        n.cls = new_class();
        for (int b = 0; b < 256; ++b) classes_[n.cls][static_cast<std::size_t>(b)] = b != '\n' && b != '\r';
        return n;
      }
      case '^':
        ++pos_;
        n.kind = Node::Kind::Begin;
        return n;
      case '$':
        ++pos_;
        n.kind = Node::Kind::End;
        return n;
      case '*':
      case '+':
      case '?':
      case '{': throw BadPattern{"nothing to repeat"};
      case ']':
      case '}': throw BadPattern{std::string("unmatched '") + c + "'"};
      case '\\': {
        ++pos_;
        if (at_end()) throw BadPattern{"the pattern ends with a backslash"};
        char e = peek();
        if (e == 'd' || e == 'D' || e == 'w' || e == 'W' || e == 's' || e == 'S') {
          ++pos_;
          n.kind = Node::Kind::Class;
          n.cls = new_class();
          add_named(classes_[n.cls], e);
          return n;
        }
        if (e == 'b' || e == 'B') {
          ++pos_;
          n.kind = e == 'b' ? Node::Kind::WordBoundary : Node::Kind::NotWordBoundary;
          return n;
        }
        n.kind = Node::Kind::Byte;
        n.byte = escaped_byte(false);
        return n;
      }
      default:
        ++pos_;
        n.kind = Node::Kind::Byte;
        n.byte = static_cast<std::uint8_t>(c);
        return n;
    }
  }

  Node char_class() {
    ++pos_;  // '['
    bool negated = false;
    if (!at_end() && peek() == '^') {
      negated = true;
      ++pos_;
    }
    Node n;
    n.kind = Node::Kind::Class;
    n.cls = new_class();
    std::vector<bool> set(256, false);
    while (true) {
      if (at_end()) throw BadPattern{"missing ']'"};
      if (peek() == ']') {
        ++pos_;
        break;
      }
      // One class atom: a byte, or a named set (which cannot start a range).
      if (peek() == '[' && pos_ + 1 < p_.size() && p_[pos_ + 1] == ':') {
        std::size_t end = p_.find(":]", pos_ + 2);
        if (end == std::string_view::npos) throw BadPattern{"missing ':]'"};
        add_posix(set, p_.substr(pos_ + 2, end - pos_ - 2));
        pos_ = end + 2;
        continue;
      }
      int lo;
      if (peek() == '\\') {
        ++pos_;
        if (at_end()) throw BadPattern{"missing ']'"};
        char e = peek();
        if (e == 'd' || e == 'D' || e == 'w' || e == 'W' || e == 's' || e == 'S') {
          ++pos_;
          add_named(set, e);
          continue;
        }
        lo = escaped_byte(true);
      } else {
        lo = static_cast<unsigned char>(p_[pos_++]);
      }
      int hi = lo;
      if (pos_ + 1 < p_.size() && peek() == '-' && p_[pos_ + 1] != ']') {
        ++pos_;
        if (peek() == '\\') {
          ++pos_;
          if (at_end()) throw BadPattern{"missing ']'"};
          char e = peek();
          if (e == 'd' || e == 'D' || e == 'w' || e == 'W' || e == 's' || e == 'S')
            throw BadPattern{"a range cannot end in a character class"};
          hi = escaped_byte(true);
        } else {
          hi = static_cast<unsigned char>(p_[pos_++]);
        }
        if (hi < lo) throw BadPattern{"character range out of order"};
      }
      for (int b = lo; b <= hi; ++b) set[static_cast<std::size_t>(b)] = true;
    }
    if (negated) set.flip();
    classes_[n.cls] = std::move(set);
    return n;
  }

  std::string_view p_;
  std::size_t pos_ = 0;
  std::vector<std::vector<bool>>& classes_;
};

std::uint32_t Regex::add(Inst i) {
  if (program_.size() >= kMaxProgram) throw BadPattern{"the pattern is too large"};
  program_.push_back(i);
  return static_cast<std::uint32_t>(program_.size() - 1);
}

// Emits linear code for `n`: consuming instructions continue at the next one.
std::uint32_t Regex::emit(const Node& n) {
  auto here = [&] { return static_cast<std::uint32_t>(program_.size()); };
  std::uint32_t start = here();
  switch (n.kind) {
    case Node::Kind::Empty: break;
    case Node::Kind::Byte: add({Op::Byte, n.byte, 0, 0}); break;
    case Node::Kind::Any: add({Op::Any, 0, 0, 0}); break;
    case Node::Kind::Class: add({Op::Class, 0, n.cls, 0}); break;
    case Node::Kind::Begin: add({Op::Begin, 0, 0, 0}); break;
    case Node::Kind::End: add({Op::End, 0, 0, 0}); break;
    case Node::Kind::WordBoundary: add({Op::WordBoundary, 0, 0, 0}); break;
    case Node::Kind::NotWordBoundary: add({Op::NotWordBoundary, 0, 0, 0}); break;
    case Node::Kind::Concat:
      for (const auto& c : n.children) emit(c);
      break;
    case Node::Kind::Alt: {
      // split L1, next; L1: a; jump end; next: split ... ; last alternative falls through
      std::vector<std::uint32_t> jumps;
      for (std::size_t k = 0; k < n.children.size(); ++k) {
        if (k + 1 < n.children.size()) {
          std::uint32_t split = add({Op::Split, 0, 0, 0});
          program_[split].x = here();
          emit(n.children[k]);
          jumps.push_back(add({Op::Jump, 0, 0, 0}));
          program_[split].y = here();
        } else {
          emit(n.children[k]);
        }
      }
      for (auto j : jumps) program_[j].x = here();
      break;
    }
    case Node::Kind::Repeat: {
      const Node& c = n.children.front();
      for (int k = 0; k < n.min; ++k) emit(c);
      if (n.max < 0) {
        std::uint32_t split = add({Op::Split, 0, 0, 0});
        program_[split].x = here();
        emit(c);
        add({Op::Jump, 0, split, 0});
        program_[split].y = here();
      } else {
        for (int k = n.min; k < n.max; ++k) {
          std::uint32_t split = add({Op::Split, 0, 0, 0});
          program_[split].x = here();
          emit(c);
          program_[split].y = here();
        }
      }
      break;
    }
  }
  return start;
}

Regex::Regex(std::string_view pattern) {
  try {
    Parser parser(pattern, classes_);
    Node root = parser.parse();
    start_ = emit(root);
    add({Op::Match, 0, 0, 0});
  } catch (BadPattern& e) {
    error_ = e.why;
    program_.clear();
    classes_.clear();
  }
}

bool Regex::full_match(std::string_view text) const {
  if (!ok()) return false;
  const std::size_t n = program_.size();
  std::vector<std::uint32_t> current, next, stack;
  std::vector<std::size_t> mark(n, ~std::size_t{0});  // the position whose list holds the pc
  current.reserve(n);
  next.reserve(n);
  // Adds pc and what it reaches without consuming to `list`, for the text position `pos`.
  auto add_thread = [&](std::vector<std::uint32_t>& list, std::uint32_t pc, std::size_t pos) {
    stack.push_back(pc);
    while (!stack.empty()) {
      std::uint32_t p = stack.back();
      stack.pop_back();
      if (mark[p] == pos) continue;
      mark[p] = pos;
      const Inst& i = program_[p];
      switch (i.op) {
        case Op::Jump: stack.push_back(i.x); break;
        case Op::Split:
          stack.push_back(i.y);
          stack.push_back(i.x);
          break;
        case Op::Begin:
          if (pos == 0) stack.push_back(p + 1);
          break;
        case Op::End:
          if (pos == text.size()) stack.push_back(p + 1);
          break;
        case Op::WordBoundary:
        case Op::NotWordBoundary: {
          bool before = pos > 0 && is_word(static_cast<unsigned char>(text[pos - 1]));
          bool after = pos < text.size() && is_word(static_cast<unsigned char>(text[pos]));
          if ((before != after) == (i.op == Op::WordBoundary)) stack.push_back(p + 1);
          break;
        }
        default: list.push_back(p);
      }
    }
  };
  add_thread(current, start_, 0);
  for (std::size_t pos = 0; pos < text.size(); ++pos) {
    if (current.empty()) return false;
    auto c = static_cast<unsigned char>(text[pos]);
    next.clear();
    for (std::uint32_t p : current) {
      const Inst& i = program_[p];
      bool step = false;
      switch (i.op) {
        case Op::Byte: step = i.byte == c; break;
        case Op::Any: step = true; break;
        case Op::Class: step = classes_[i.x][c]; break;
        default: break;
      }
      if (step) add_thread(next, p + 1, pos + 1);
    }
    current.swap(next);
  }
  for (std::uint32_t p : current)
    if (program_[p].op == Op::Match) return true;
  return false;
}

}  // namespace restock::reasoner
