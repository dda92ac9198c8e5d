#include "reasoner/parser.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <unordered_map>

#include "reasoner/value.h"

namespace restock::reasoner {

namespace {

using namespace ast;

enum class Tok {
  End,
  Ident,
  Directive,
  Number,
  Unsigned,
  Float,
  String,
  Hash,
  LParen,
  RParen,
  LBrace,
  RBrace,
  LBracket,
  RBracket,
  Comma,
  Dot,
  Colon,
  If,
  Bang,
  Semicolon,
  Pipe,
  Subtype,
  Eq,
  Ne,
  Lt,
  Le,
  Gt,
  Ge,
  Plus,
  Minus,
  Star,
  Slash,
  Percent,
  Caret,
  Underscore,
  Dollar,
  At,
  Error
};

struct Token {
  Tok kind = Tok::End;
  std::string text;
  std::uint32_t line = 1, column = 1;
  bool reported = false;  // an Error token whose problem the lexer already reported
};

const std::set<std::string>& directive_names() {
  static const std::set<std::string> names = {"decl", "input",       "output",      "printsize", "type",
                                              "comp", "init",        "functor",     "pragma",    "limitsize",
                                              "plan", "number_type", "symbol_type", "override",  "lattice"};
  return names;
}

class Lexer {
 public:
  Lexer(const std::string& text, std::shared_ptr<const std::string> file, Diagnostics& diag)
      : text_(text), file_(std::move(file)), diag_(diag) {}

  Token next() {
    skip_space();
    Token t;
    t.line = line_;
    t.column = col_;
    if (pos_ >= text_.size()) return t;
    char c = text_[pos_];
    if (is_ident_start(c)) {
      std::size_t b = pos_;
      while (pos_ < text_.size() && is_ident_char(text_[pos_])) advance();
      // A qualified name of a component's relation: `graph.edge`, `a.b.r` (no blanks around '.').
      while (pos_ + 1 < text_.size() && text_[pos_] == '.' &&
             (std::isalpha(static_cast<unsigned char>(text_[pos_ + 1])) || text_[pos_ + 1] == '_')) {
        advance();
        while (pos_ < text_.size() && is_ident_char(text_[pos_])) advance();
      }
      t.text = text_.substr(b, pos_ - b);
      t.kind = t.text == "_" ? Tok::Underscore : Tok::Ident;
      return t;
    }
    if (std::isdigit(static_cast<unsigned char>(c))) return number(t);
    if (c == '"') return string_literal(t);
    if (c == '.' && pos_ + 1 < text_.size() && std::isalpha(static_cast<unsigned char>(text_[pos_ + 1]))) {
      std::size_t b = pos_ + 1, e = b;
      while (e < text_.size() && is_ident_char(text_[e])) ++e;
      std::string word = text_.substr(b, e - b);
      if (directive_names().count(word)) {
        while (pos_ < e) advance();
        t.kind = Tok::Directive;
        t.text = word;
        return t;
      }
    }
    advance();
    auto two = [&](char second, Tok yes, Tok no) {
      if (pos_ < text_.size() && text_[pos_] == second) {
        advance();
        t.kind = yes;
      } else {
        t.kind = no;
      }
      return t;
    };
    t.text = std::string(1, c);
    switch (c) {
      case '(': t.kind = Tok::LParen; return t;
      case ')': t.kind = Tok::RParen; return t;
      case '{': t.kind = Tok::LBrace; return t;
      case '}': t.kind = Tok::RBrace; return t;
      case '[': t.kind = Tok::LBracket; return t;
      case ']': t.kind = Tok::RBracket; return t;
      case ',': t.kind = Tok::Comma; return t;
      case '.': t.kind = Tok::Dot; return t;
      case ';': t.kind = Tok::Semicolon; return t;
      case '|': t.kind = Tok::Pipe; return t;
      case '+': t.kind = Tok::Plus; return t;
      case '-': t.kind = Tok::Minus; return t;
      case '*': t.kind = Tok::Star; return t;
      case '/': t.kind = Tok::Slash; return t;
      case '%': t.kind = Tok::Percent; return t;
      case '^': t.kind = Tok::Caret; return t;
      case '$': t.kind = Tok::Dollar; return t;
      case '@': t.kind = Tok::At; return t;
      case '#': t.kind = Tok::Hash; return t;
      case '=': t.kind = Tok::Eq; return t;
      case ':': return two('-', Tok::If, Tok::Colon);
      case '!': return two('=', Tok::Ne, Tok::Bang);
      case '>': return two('=', Tok::Ge, Tok::Gt);
      case '<':
        if (pos_ < text_.size() && text_[pos_] == ':') {
          advance();
          t.kind = Tok::Subtype;
          return t;
        }
        return two('=', Tok::Le, Tok::Lt);
      default: t.kind = Tok::Error; return t;
    }
  }

  /// The rest of the current line (for preprocessor directives).
  std::string rest_of_line() {
    std::size_t b = pos_;
    while (pos_ < text_.size() && text_[pos_] != '\n') advance();
    return text_.substr(b, pos_ - b);
  }

  SourceLocation at(std::uint32_t line, std::uint32_t col) const { return {file_, line, col}; }

 private:
  static bool is_ident_start(char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_' || c == '?'; }
  static bool is_ident_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '?'; }

  void advance() {
    if (text_[pos_] == '\n') {
      ++line_;
      col_ = 1;
    } else {
      ++col_;
    }
    ++pos_;
  }

  void skip_space() {
    while (pos_ < text_.size()) {
      char c = text_[pos_];
      if (std::isspace(static_cast<unsigned char>(c))) {
        advance();
      } else if (c == '/' && pos_ + 1 < text_.size() && text_[pos_ + 1] == '/') {
        while (pos_ < text_.size() && text_[pos_] != '\n') advance();
      } else if (c == '/' && pos_ + 1 < text_.size() && text_[pos_ + 1] == '*') {
        std::uint32_t l = line_, k = col_;
        advance();
        advance();
        while (pos_ < text_.size() && !(text_[pos_] == '*' && pos_ + 1 < text_.size() && text_[pos_ + 1] == '/'))
          advance();
        if (pos_ >= text_.size()) {
          diag_.error(at(l, k), "unterminated comment");
          return;
        }
        advance();
        advance();
      } else {
        return;
      }
    }
  }

  Token number(Token t) {
    std::size_t b = pos_;
    bool is_float = false;
    if (text_[pos_] == '0' && pos_ + 1 < text_.size() && (text_[pos_ + 1] == 'x' || text_[pos_ + 1] == 'b')) {
      advance();
      advance();
      while (pos_ < text_.size() && std::isxdigit(static_cast<unsigned char>(text_[pos_]))) advance();
    } else {
      while (pos_ < text_.size() && std::isdigit(static_cast<unsigned char>(text_[pos_]))) advance();
      if (pos_ + 1 < text_.size() && text_[pos_] == '.' && std::isdigit(static_cast<unsigned char>(text_[pos_ + 1]))) {
        is_float = true;
        advance();
        while (pos_ < text_.size() && std::isdigit(static_cast<unsigned char>(text_[pos_]))) advance();
      }
      if (pos_ < text_.size() && (text_[pos_] == 'e' || text_[pos_] == 'E')) {
        std::size_t save = pos_;
        std::uint32_t sl = line_, sc = col_;
        advance();
        if (pos_ < text_.size() && (text_[pos_] == '+' || text_[pos_] == '-')) advance();
        if (pos_ < text_.size() && std::isdigit(static_cast<unsigned char>(text_[pos_]))) {
          is_float = true;
          while (pos_ < text_.size() && std::isdigit(static_cast<unsigned char>(text_[pos_]))) advance();
        } else {
          pos_ = save;
          line_ = sl;
          col_ = sc;
        }
      }
    }
    t.text = text_.substr(b, pos_ - b);
    t.kind = is_float ? Tok::Float : Tok::Number;
    if (!is_float && pos_ < text_.size() && text_[pos_] == 'u') {
      advance();
      t.kind = Tok::Unsigned;
    }
    return t;
  }

  Token string_literal(Token t) {
    advance();  // opening quote
    std::string value;
    while (pos_ < text_.size() && text_[pos_] != '"') {
      char c = text_[pos_];
      if (c == '\n') break;
      if (c == '\\' && pos_ + 1 < text_.size()) {
        advance();
        char e = text_[pos_];
        switch (e) {
          case 'n': value += '\n'; break;
          case 't': value += '\t'; break;
          case 'r': value += '\r'; break;
          case '"': value += '"'; break;
          case '\\': value += '\\'; break;
          default: value += '\\'; value += e;
        }
        advance();
        continue;
      }
      value += c;
      advance();
    }
    if (pos_ >= text_.size() || text_[pos_] != '"') {
      diag_.error(at(t.line, t.column), "unterminated string literal");
      t.kind = Tok::Error;
      t.reported = true;
      return t;
    }
    advance();
    t.kind = Tok::String;
    t.text = value;
    return t;
  }

  const std::string& text_;
  std::shared_ptr<const std::string> file_;
  Diagnostics& diag_;
  std::size_t pos_ = 0;
  std::uint32_t line_ = 1, col_ = 1;
};

struct SyntaxError {};

bool is_builtin_functor(const std::string& name, Functor& f) {
  static const std::vector<std::pair<std::string, Functor>> table = {
      {"cat", Functor::Cat},
      {"strlen", Functor::Strlen},
      {"substr", Functor::Substr},
      {"to_number", Functor::ToNumber},
      {"to_string", Functor::ToString},
      {"to_float", Functor::ToFloat},
      {"to_unsigned", Functor::ToUnsigned},
      {"min", Functor::Min},
      {"max", Functor::Max},
      {"ord", Functor::Ord},
      {"range", Functor::Range},
      {"autoinc", Functor::Autoinc},
      {"sin", Functor::Sin},
      {"cos", Functor::Cos},
      {"tan", Functor::Tan},
      {"asin", Functor::Asin},
      {"acos", Functor::Acos},
      {"atan", Functor::Atan},
      {"sinh", Functor::Sinh},
      {"cosh", Functor::Cosh},
      {"tanh", Functor::Tanh},
      {"asinh", Functor::Asinh},
      {"acosh", Functor::Acosh},
      {"atanh", Functor::Atanh},
      {"log", Functor::Log},
      {"exp", Functor::Exp},
  };
  for (const auto& [n, fn] : table) {
    if (n == name) {
      f = fn;
      return true;
    }
  }
  return false;
}

bool ident_start(char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_'; }
bool ident_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

// Object-like macros, as the C preprocessor Soufflé runs over programs has them: a line
// `#define NAME text` defines NAME (the line itself becomes blank, so line numbers stay), and
// every later NAME outside strings and comments is replaced by its text. Function-like macros
// (`#define F(x) ...`) are left for the parser to report.
std::string expand_defines(const std::string& text) {
  if (text.find("#define") == std::string::npos) return text;
  std::map<std::string, std::string> macros;
  std::string out;
  out.reserve(text.size());
  bool in_comment = false;  // inside /* ... */
  std::size_t pos = 0;
  auto substitute = [&](const std::string& line) {
    std::string result;
    std::size_t i = 0;
    while (i < line.size()) {
      char c = line[i];
      if (in_comment) {
        if (c == '*' && i + 1 < line.size() && line[i + 1] == '/') {
          in_comment = false;
          result += "*/";
          i += 2;
        } else {
          result += c;
          ++i;
        }
      } else if (c == '/' && i + 1 < line.size() && line[i + 1] == '/') {
        result += line.substr(i);
        break;
      } else if (c == '/' && i + 1 < line.size() && line[i + 1] == '*') {
        in_comment = true;
        result += "/*";
        i += 2;
      } else if (c == '"') {
        std::size_t j = i + 1;
        while (j < line.size() && line[j] != '"') j += line[j] == '\\' ? 2 : 1;
        j = std::min(j + 1, line.size());
        result += line.substr(i, j - i);
        i = j;
      } else if (ident_start(c) && (i == 0 || !ident_char(line[i - 1]))) {
        std::size_t j = i;
        while (j < line.size() && (ident_char(line[j]) || line[j] == '?')) ++j;
        std::string word = line.substr(i, j - i);
        auto it = macros.find(word);
        result += it == macros.end() ? word : it->second;
        i = j;
      } else {
        result += c;
        ++i;
      }
    }
    return result;
  };
  while (pos <= text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(pos, end - pos);
    std::size_t b = line.find_first_not_of(" \t");
    bool defined = false;
    if (!in_comment && b != std::string::npos && line.compare(b, 7, "#define") == 0) {
      std::size_t n = line.find_first_not_of(" \t", b + 7);
      if (n != std::string::npos && n > b + 7 && ident_start(line[n])) {
        std::size_t e = n;
        while (e < line.size() && ident_char(line[e])) ++e;
        if (e >= line.size() || line[e] != '(') {
          std::string body = e < line.size() ? line.substr(e) : "";
          std::size_t bb = body.find_first_not_of(" \t");
          body = bb == std::string::npos ? "" : body.substr(bb);
          while (!body.empty() && (body.back() == ' ' || body.back() == '\t' || body.back() == '\r')) body.pop_back();
          macros[line.substr(n, e - n)] = substitute(body);
          defined = true;
        }
      }
    }
    out += defined ? "" : substitute(line);
    if (end < text.size()) out += '\n';
    pos = end + 1;
  }
  return out;
}

std::string read_whole_file(const std::string& path, bool& ok) {
  std::ifstream in(path, std::ios::binary);
  ok = static_cast<bool>(in);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class Parser {
 public:
  Parser(const std::string& text, std::shared_ptr<const std::string> file, Program& program, Diagnostics& diag,
         const ParseOptions& options, std::set<std::string>& active_files)
      : lexer_(text, file, diag),
        file_(std::move(file)),
        program_(&program),
        diag_(diag),
        options_(options),
        active_(active_files) {
    tok_ = lexer_.next();
  }

  void parse_program() {
    while (tok_.kind != Tok::End) {
      try {
        item();
      } catch (SyntaxError&) {
        depth_ = 0;
        recover();
      }
    }
  }

  std::optional<Atom> single_atom() {
    try {
      if (tok_.kind != Tok::Ident) fail("expected an atom such as name(\"a\", X)");
      Atom a = atom(next());
      if (tok_.kind == Tok::Dot) next();
      if (tok_.kind != Tok::End) fail("unexpected '" + tok_.text + "' after the atom");
      return a;
    } catch (SyntaxError&) {
      return std::nullopt;
    }
  }

  std::optional<std::vector<Literal>> query() {
    try {
      auto alternatives = disjunction();
      if (tok_.kind == Tok::Dot) next();
      if (tok_.kind != Tok::End) fail("unexpected '" + tok_.text + "' in the query");
      if (alternatives.size() != 1) fail("a query is a conjunction: ';' is not allowed here");
      return alternatives.front();
    } catch (SyntaxError&) {
      return std::nullopt;
    }
  }

 private:
  SourceLocation here() const { return lexer_.at(tok_.line, tok_.column); }

  [[noreturn]] void fail(const std::string& message) {
    if (tok_.kind == Tok::Error && tok_.reported) throw SyntaxError{};
    fail_at(here(), message);
  }
  [[noreturn]] void fail_at(const SourceLocation& at, const std::string& message) {
    diag_.error(at, message);
    throw SyntaxError{};
  }

  Token next() {
    Token t = tok_;
    tok_ = lexer_.next();
    return t;
  }

  static std::string describe(const Token& t) {
    switch (t.kind) {
      case Tok::End: return "end of input";
      case Tok::String: return "string \"" + t.text + "\"";
      case Tok::Directive: return "'." + t.text + "'";
      default: return "'" + t.text + "'";
    }
  }

  Token expect(Tok kind, const char* what) {
    if (tok_.kind != kind) fail(std::string("expected ") + what + ", found " + describe(tok_));
    return next();
  }

  // Skip to just after the next '.' that ends a clause, or to the next directive.
  // A clause starting at the first column of a later line is a new item too: an unterminated
  // string or a missing '.' then costs only its own line.
  void recover() {
    int depth = 0;
    std::uint32_t error_line = tok_.line;
    while (tok_.kind != Tok::End) {
      if (tok_.line > error_line && tok_.column == 1 && tok_.kind == Tok::Ident) return;
      if (tok_.kind == Tok::LParen || tok_.kind == Tok::LBrace) ++depth;
      if (tok_.kind == Tok::RParen || tok_.kind == Tok::RBrace) --depth;
      if (tok_.kind == Tok::Directive || tok_.kind == Tok::Hash) return;
      if (tok_.kind == Tok::RBrace && depth <= 0 && component_depth_ > 0) return;  // the component's end
      if (tok_.kind == Tok::Dot && depth <= 0) {
        next();
        return;
      }
      next();
    }
  }

  void item() {
    switch (tok_.kind) {
      case Tok::Directive: directive(); return;
      case Tok::Hash: preprocessor(); return;
      case Tok::Ident: clause(); return;
      default: fail("expected a declaration, a fact or a rule, found " + describe(tok_));
    }
  }

  void preprocessor() {
    SourceLocation at = here();
    next();
    if (tok_.kind != Tok::Ident) fail("expected a preprocessor directive after '#'");
    std::string word = next().text;
    if (word != "include") {
      lexer_.rest_of_line();
      tok_ = lexer_.next();
      if (word == "define") fail_at(at, "function-like macros are not supported (only #include and #define NAME text)");
      fail_at(at, "preprocessor directive '#" + word + "' is not supported (only #include and #define NAME text)");
    }
    if (tok_.kind != Tok::String) fail("expected a quoted file name after #include");
    Token name = next();
    include(name.text, lexer_.at(name.line, name.column));
  }

  void include(const std::string& name, const SourceLocation& at) {
    namespace fs = std::filesystem;
    std::vector<fs::path> candidates;
    fs::path self(*file_);
    candidates.push_back(self.parent_path() / name);
    for (const auto& dir : options_.include_dirs) candidates.push_back(fs::path(dir) / name);
    for (const auto& c : candidates) {
      std::error_code ec;
      if (!fs::is_regular_file(c, ec)) continue;
      std::string canonical = fs::weakly_canonical(c, ec).string();
      if (active_.count(canonical)) {
        diag_.error(at, "#include \"" + name + "\" includes itself (directly or through other files)");
        return;
      }
      bool ok = false;
      std::string text = read_whole_file(c.string(), ok);
      auto file = std::make_shared<const std::string>(c.lexically_normal().string());
      diag_.remember_source(*file, text);
      program_->files.push_back(*file);
      active_.insert(canonical);
      std::string expanded = expand_defines(text);
      Parser inner(expanded, file, *program_, diag_, options_, active_);
      inner.parse_program();
      active_.erase(canonical);
      return;
    }
    diag_.error(at, "cannot find included file \"" + name + "\"");
  }

  void directive() {
    Token d = next();
    SourceLocation at = lexer_.at(d.line, d.column);
    if (d.text == "decl") return declaration();
    if (d.text == "type" || d.text == "number_type" || d.text == "symbol_type") return type_declaration(d.text);
    if (d.text == "input" || d.text == "output" || d.text == "printsize") return io_directive(d.text);
    if (d.text == "pragma") return pragma(at);
    if (d.text == "comp") return component(at);
    if (d.text == "functor" && tok_.kind == Tok::Ident) {
      Token name = next();
      lexer_.rest_of_line();
      tok_ = lexer_.next();
      fail_at(lexer_.at(name.line, name.column),
              "user-defined functor '" + name.text + "' (.functor) is not supported: restock does not call C code");
    }
    if (d.text == "init") return init(at);
    if (d.text == "override") {
      if (component_depth_ == 0) fail_at(at, "'.override' can only stand in a component");
      Token name = expect(Tok::Ident, "a relation name after .override");
      program_->overrides.emplace_back(name.text, lexer_.at(name.line, name.column));
      return;
    }
    diag_.error(at, "directive '." + d.text + "' is not supported by restock");
    // Skip what belongs to it: the rest of the line, or a whole { ... } block (components).
    int depth = 0;
    std::uint32_t line = d.line;
    while (tok_.kind != Tok::End) {
      if (tok_.kind == Tok::LBrace) ++depth;
      if (tok_.kind == Tok::RBrace && --depth <= 0) {
        next();
        return;
      }
      if (depth == 0 && tok_.line != line) return;
      next();
    }
  }

  // `.pragma "key" "value"` (or `.pragma "key"`): the command-line options of Soufflé written in the
  // program. None changes what a program derives here (magic-set and inlining transformations,
  // provenance, profiling, job counts only choose how Soufflé evaluates), so they are read and kept
  // for `Program::pragmas`; an unknown key gets one warning.
  void pragma(const SourceLocation& at) {
    Token key = expect(Tok::String, "a quoted pragma name after .pragma");
    std::string value;
    if (tok_.kind == Tok::String) value = next().text;
    static const std::set<std::string> known = {"magic-transform",
                                                "magic-transform-exclude",
                                                "inline-exclude",
                                                "disable-transformers",
                                                "enable-transformers",
                                                "legacy",
                                                "provenance",
                                                "jobs",
                                                "profile",
                                                "profile-use",
                                                "index-stats",
                                                "verbose",
                                                "fact-dir",
                                                "output-dir",
                                                "include-dir",
                                                "library-dir",
                                                "libraries",
                                                "macro",
                                                "debug-report",
                                                "warn",
                                                "no-warn",
                                                "generate",
                                                "dl-program",
                                                "emit-statistics",
                                                "auto-schedule",
                                                "parse-errors",
                                                "show",
                                                "RamSIPS",
                                                "swig",
                                                "compile",
                                                "wno",
                                                "generate-many",
                                                "extra",
                                                "live-profile"};
    if (!known.count(key.text))
      diag_.warning(lexer_.at(key.line, key.column), "unknown pragma '" + key.text + "' (ignored)");
    program_->pragmas.emplace_back(key.text, value);
    (void)at;
  }

  // Name<arg, ...>: a component with its type or relation arguments.
  ComponentRef component_ref(const char* what) {
    Token name = expect(Tok::Ident, what);
    ComponentRef ref;
    ref.name = name.text;
    ref.location = lexer_.at(name.line, name.column);
    if (tok_.kind == Tok::Lt) {
      next();
      do {
        ref.args.push_back(expect(Tok::Ident, "a type or relation name as a component argument").text);
      } while (tok_.kind == Tok::Comma && (next(), true));
      expect(Tok::Gt, "'>' to close the component's arguments");
    }
    return ref;
  }

  // .comp Name<T, ...> : Base<...>, ... { items }
  void component(const SourceLocation& at) {
    auto comp = std::make_shared<Component>();
    ComponentRef head = component_ref("a component name after .comp");
    comp->name = head.name;
    comp->params = head.args;
    comp->location = head.location;
    (void)at;
    if (tok_.kind == Tok::Colon) {
      next();
      do {
        comp->bases.push_back(component_ref("a base component name after ':'"));
      } while (tok_.kind == Tok::Comma && (next(), true));
    }
    expect(Tok::LBrace, "'{' to open the component's body");
    Program* outer = program_;
    program_ = &comp->body;
    ++component_depth_;
    while (tok_.kind != Tok::RBrace && tok_.kind != Tok::End) {
      try {
        item();
      } catch (SyntaxError&) {
        depth_ = 0;
        recover();
      }
    }
    --component_depth_;
    program_ = outer;
    expect(Tok::RBrace, "'}' to close the component's body");
    program_->components.push_back(std::move(comp));
  }

  // .init instance = Component<args>
  void init(const SourceLocation& at) {
    Token name = expect(Tok::Ident, "an instance name after .init");
    ComponentInit i;
    i.instance = name.text;
    i.location = lexer_.at(name.line, name.column);
    (void)at;
    expect(Tok::Eq, "'=' after the instance name");
    i.component = component_ref("a component name after '='");
    program_->inits.push_back(std::move(i));
  }

  void declaration() {
    // Several relations may be declared at once: .decl a(x:number), b(y:symbol)
    do {
      // Soufflé's `.decl a, b(x: T)` declares several relations with one attribute list.
      std::vector<Token> names = {expect(Tok::Ident, "a relation name")};
      while (tok_.kind == Tok::Comma) {
        next();
        names.push_back(expect(Tok::Ident, "a relation name after ','"));
      }
      Token name = names.front();
      RelationDecl decl;
      decl.name = name.text;
      decl.location = lexer_.at(name.line, name.column);
      expect(Tok::LParen, "'(' after the relation name");
      if (tok_.kind != Tok::RParen) {
        do {
          Token attr = expect(Tok::Ident, "an attribute name");
          expect(Tok::Colon, "':' and a type after the attribute name");
          if (tok_.kind == Tok::LBracket) fail("a record type is declared with .type NAME = [...] and named here");
          Token type = expect(Tok::Ident, "a type name");
          decl.attributes.push_back(
              {attr.text, type.text, lexer_.at(type.line, type.column), lexer_.at(attr.line, attr.column)});
        } while (tok_.kind == Tok::Comma && (next(), true));
      }
      expect(Tok::RParen, "')' to close the attribute list");
      // Storage qualifiers: btree and brie only choose a data structure in Soufflé.
      while (tok_.kind == Tok::Ident) {
        // Evaluation hints that do not change what is derived: inlining, magic sets, overriding.
        static const std::set<std::string> neutral = {"btree",     "brie",  "btree_delete", "inline",
                                                      "no_inline", "magic", "no_magic",     "overridable"};
        if (neutral.count(tok_.text)) {
          if (tok_.text == "overridable") decl.overridable = true;
          next();
          continue;
        }
        if (tok_.text == "eqrel") {
          decl.eqrel = true;
          decl.qualifier_location = here();
          next();
          continue;
        }
        if (tok_.text == "choice" && next_is(Tok::Minus)) {
          decl.qualifier_location = here();
          next();
          next();
          if (tok_.kind != Tok::Ident || tok_.text != "domain") fail("expected 'choice-domain'");
          next();
          // choice-domain a, (b, c), ...: a comma followed by `name(` starts the next declaration.
          do {
            std::vector<std::string> domain;
            if (tok_.kind == Tok::LParen) {
              next();
              do {
                domain.push_back(expect(Tok::Ident, "an attribute name").text);
              } while (tok_.kind == Tok::Comma && (next(), true));
              expect(Tok::RParen, "')' to close the choice domain");
            } else {
              domain.push_back(expect(Tok::Ident, "an attribute name after choice-domain").text);
            }
            decl.choice_domains.push_back(std::move(domain));
          } while (tok_.kind == Tok::Comma && !comma_starts_declaration() && (next(), true));
          continue;
        }
        if (!next_is(Tok::LParen)) fail("unknown relation qualifier '" + tok_.text + "'");
        break;  // the next clause starts here
      }
      for (const auto& n : names) {
        RelationDecl copy = decl;
        copy.name = n.text;
        copy.location = lexer_.at(n.line, n.column);
        program_->relations.push_back(std::move(copy));
      }
    } while (tok_.kind == Tok::Comma && (next(), true));
  }

  void type_declaration(const std::string& word) {
    Token name = expect(Tok::Ident, "a type name");
    TypeDecl t;
    t.name = name.text;
    t.location = lexer_.at(name.line, name.column);
    if (word == "number_type" || word == "symbol_type") {
      t.supertypes.push_back(word == "number_type" ? "number" : "symbol");
    } else if (tok_.kind == Tok::Subtype) {
      next();
      t.supertypes.push_back(expect(Tok::Ident, "a base type after '<:'").text);
    } else if (tok_.kind == Tok::Eq) {
      next();
      if (tok_.kind == Tok::LBracket) {
        // A record type: [name: type, ...]
        next();
        t.is_record = true;
        t.fields = fields(Tok::RBracket, "']' to close the record type");
      } else if (tok_.kind == Tok::Ident && next_is(Tok::LBrace)) {
        // An algebraic data type: Branch {name: type, ...} | Branch {} | ...
        t.is_adt = true;
        do {
          Token b = expect(Tok::Ident, "a branch name");
          Branch branch;
          branch.name = b.text;
          branch.location = lexer_.at(b.line, b.column);
          expect(Tok::LBrace, "'{' after the branch name");
          branch.fields = fields(Tok::RBrace, "'}' to close the branch's fields");
          t.branches.push_back(std::move(branch));
        } while (tok_.kind == Tok::Pipe && (next(), true));
      } else {
        t.is_union = true;
        t.supertypes.push_back(expect(Tok::Ident, "a type name").text);
        while (tok_.kind == Tok::Pipe) {
          next();
          t.supertypes.push_back(expect(Tok::Ident, "a type name after '|'").text);
        }
      }
    } else {
      fail("expected '<:' or '=' after the type name");
    }
    program_->types.push_back(std::move(t));
  }

  // name: type, ... up to `close` (consumed).
  std::vector<Field> fields(Tok close, const char* what) {
    std::vector<Field> out;
    if (tok_.kind != close) {
      do {
        Token name = expect(Tok::Ident, "a field name");
        expect(Tok::Colon, "':' and a type after the field name");
        Token type = expect(Tok::Ident, "a type name");
        out.push_back({name.text, type.text, lexer_.at(type.line, type.column)});
      } while (tok_.kind == Tok::Comma && (next(), true));
    }
    expect(close, what);
    return out;
  }

  void io_directive(const std::string& word) {
    IoKind kind = word == "input" ? IoKind::Input : word == "output" ? IoKind::Output : IoKind::PrintSize;
    do {
      Token name = expect(Tok::Ident, "a relation name");
      IoDirective d;
      d.kind = kind;
      d.relation = name.text;
      d.location = lexer_.at(name.line, name.column);
      if (tok_.kind == Tok::LParen) {
        next();
        if (tok_.kind != Tok::RParen) {
          do {
            Token key = expect(Tok::Ident, "a parameter name");
            expect(Tok::Eq, "'=' after the parameter name");
            std::string value;
            if (tok_.kind == Tok::String || tok_.kind == Tok::Ident || tok_.kind == Tok::Number) {
              value = next().text;
            } else {
              fail("expected a parameter value (a name, a number or a quoted string)");
            }
            d.params.emplace_back(key.text, value);
          } while (tok_.kind == Tok::Comma && (next(), true));
        }
        expect(Tok::RParen, "')' to close the parameters");
      }
      program_->directives.push_back(std::move(d));
    } while (tok_.kind == Tok::Comma && (next(), true));
  }

  void clause() {
    SourceLocation at = here();
    std::vector<Atom> heads;
    heads.push_back(atom(next()));
    while (tok_.kind == Tok::Comma) {
      next();
      if (tok_.kind != Tok::Ident) fail("expected another head atom after ','");
      heads.push_back(atom(next()));
    }
    std::vector<std::vector<Literal>> bodies = {{}};
    if (tok_.kind == Tok::If) {
      next();
      bodies = disjunction();
    }
    if (tok_.kind != Tok::Dot) fail("expected '.' at the end of the clause, found " + describe(tok_));
    next();
    for (const auto& head : heads) {
      for (const auto& body : bodies) {
        Clause c;
        c.head = head;
        c.body = body;
        c.location = at;
        c.id = static_cast<std::uint32_t>(program_->clauses.size());
        program_->clauses.push_back(std::move(c));
      }
    }
  }

  // body := conj (';' conj)*, where a conj may contain parenthesised sub-bodies; result is in DNF.
  std::vector<std::vector<Literal>> disjunction() {
    std::vector<std::vector<Literal>> result = conjunction();
    while (tok_.kind == Tok::Semicolon) {
      next();
      auto more = conjunction();
      result.insert(result.end(), more.begin(), more.end());
    }
    return result;
  }

  std::vector<std::vector<Literal>> conjunction() {
    std::vector<std::vector<Literal>> result = {{}};
    while (true) {
      std::vector<std::vector<Literal>> part;
      if (tok_.kind == Tok::LParen && paren_is_subbody()) {
        Nest nest(*this);
        next();
        part = disjunction();
        expect(Tok::RParen, "')' to close the parenthesised body");
      } else if (tok_.kind == Tok::Bang && next_is(Tok::LParen)) {
        // `!( body )`: by De Morgan, the negation of a disjunction of conjunctions.
        Nest nest(*this);
        next();
        next();
        auto inner = disjunction();
        expect(Tok::RParen, "')' to close the negated body");
        part = negate(inner);
      } else {
        part = {{literal()}};
      }
      std::vector<std::vector<Literal>> product;
      for (const auto& a : result)
        for (const auto& b : part) {
          auto c = a;
          c.insert(c.end(), b.begin(), b.end());
          product.push_back(std::move(c));
        }
      result = std::move(product);
      if (result.size() > 4096) fail("this body expands into more than 4096 alternatives");
      if (tok_.kind != Tok::Comma) break;
      next();
    }
    return result;
  }

  // A '(' at literal position opens a sub-body, unless the parenthesis is the start of an
  // arithmetic expression such as `(X + 1) < Y` or `(X + 1) band 2 = 2`: look past the matching
  // ')' for an operator. One look-ahead records the answer for every '(' it passes, so nested
  // parentheses are scanned once: parsing stays linear.
  static bool starts_expression_tail(const Token& t) {
    switch (t.kind) {
      case Tok::Eq:
      case Tok::Ne:
      case Tok::Lt:
      case Tok::Le:
      case Tok::Gt:
      case Tok::Ge:
      case Tok::Plus:
      case Tok::Minus:
      case Tok::Star:
      case Tok::Slash:
      case Tok::Percent:
      case Tok::Caret: return true;
      case Tok::Ident:
        return t.text == "lor" || t.text == "land" || t.text == "bor" || t.text == "bxor" || t.text == "band" ||
               t.text == "bshl" || t.text == "bshr";
      default: return false;
    }
  }

  static std::uint64_t paren_key(const Token& t) { return (std::uint64_t{t.line} << 32) | t.column; }

  bool paren_is_subbody() {
    std::uint64_t key = paren_key(tok_);
    if (auto it = paren_subbody_.find(key); it != paren_subbody_.end()) return it->second;
    Lexer probe = lexer_;
    std::vector<std::uint64_t> open = {key}, closed;
    while (!open.empty() || !closed.empty()) {
      Token t = probe.next();
      for (auto k : closed) paren_subbody_[k] = !starts_expression_tail(t);
      closed.clear();
      if (t.kind == Tok::End) {
        for (auto k : open) paren_subbody_[k] = true;
        break;
      }
      if (t.kind == Tok::LParen) open.push_back(paren_key(t));
      if (t.kind == Tok::RParen && !open.empty()) {
        closed.push_back(open.back());
        open.pop_back();
      }
    }
    return paren_subbody_[key];
  }

  // With tok_ at ',': whether `name(` follows (another relation of the same .decl).
  bool comma_starts_declaration() {
    Lexer probe = lexer_;
    Token a = probe.next();
    Token b = probe.next();
    return a.kind == Tok::Ident && (b.kind == Tok::LParen || b.kind == Tok::Comma);
  }

  // With tok_ at '(': whether the token after the matching ')' continues an expression.
  bool operator_after_parens() {
    Lexer probe = lexer_;
    int depth = 1;
    while (depth > 0) {
      Token t = probe.next();
      if (t.kind == Tok::End) return false;
      if (t.kind == Tok::LParen) ++depth;
      if (t.kind == Tok::RParen) --depth;
    }
    return starts_expression_tail(probe.next());
  }

  bool next_is(Tok kind) {
    Lexer probe = lexer_;
    return probe.next().kind == kind;
  }

  static Literal negated(Literal l) {
    switch (l.kind) {
      case Literal::Kind::Positive: l.kind = Literal::Kind::Negative; break;
      case Literal::Kind::Negative: l.kind = Literal::Kind::Positive; break;
      case Literal::Kind::True: l.kind = Literal::Kind::False; break;
      case Literal::Kind::False: l.kind = Literal::Kind::True; break;
      case Literal::Kind::Constraint: l.op = ast::negate(l.op); break;
    }
    return l;
  }

  // not (C1 or C2 or ...) = (not C1) and (not C2) ...; not (a and b) = (not a) or (not b).
  std::vector<std::vector<Literal>> negate(const std::vector<std::vector<Literal>>& dnf) {
    std::vector<std::vector<Literal>> result = {{}};
    for (const auto& conj : dnf) {
      std::vector<std::vector<Literal>> product;
      for (const auto& a : result)
        for (const auto& l : conj) {
          auto c = a;
          c.push_back(negated(l));
          product.push_back(std::move(c));
        }
      if (conj.empty()) product.clear();  // not true: false
      result = std::move(product);
      if (result.size() > 4096) fail("this body expands into more than 4096 alternatives");
    }
    if (result.empty()) {
      Literal f;
      f.kind = Literal::Kind::False;
      f.location = here();
      result = {{f}};
    }
    return result;
  }

  Literal literal() {
    Literal l;
    l.location = here();
    if (tok_.kind == Tok::Bang) {
      next();
      if (tok_.kind != Tok::Ident) fail("expected an atom after '!'");
      if ((tok_.text == "match" || tok_.text == "contains") && next_is(Tok::LParen)) {
        Literal test = literal();
        test.op = ast::negate(test.op);
        test.location = l.location;
        return test;
      }
      l.kind = Literal::Kind::Negative;
      l.atom = atom(next());
      return l;
    }
    if (tok_.kind == Tok::Ident && (tok_.text == "true" || tok_.text == "false")) {
      l.kind = tok_.text == "true" ? Literal::Kind::True : Literal::Kind::False;
      next();
      return l;
    }
    if (tok_.kind == Tok::Ident && (tok_.text == "match" || tok_.text == "contains")) {
      Token word = next();
      if (tok_.kind == Tok::LParen) {
        next();
        l.kind = Literal::Kind::Constraint;
        l.op = word.text == "match" ? CompareOp::Match : CompareOp::Contains;
        l.lhs = expression();
        expect(Tok::Comma, "',' between the two arguments");
        l.rhs = expression();
        expect(Tok::RParen, "')'");
        return l;
      }
      return constraint_after(l, variable_or_call(word));
    }
    // `bnot X > 0`, `lnot(X) = 1`: a unary word operator starts an expression, not an atom.
    if (tok_.kind == Tok::Ident && (tok_.text == "bnot" || tok_.text == "lnot"))
      return constraint_after(l, expression());
    if (tok_.kind == Tok::Ident) {
      Token name = next();
      Functor f;
      // A functor's name followed by a parenthesis is an atom when no operator follows the
      // matching ')': a relation may be named `ord` or `range`.
      if (tok_.kind == Tok::LParen &&
          ((!is_builtin_functor(name.text, f) && !is_aggregate_word(name.text)) || !operator_after_parens())) {
        l.kind = Literal::Kind::Positive;
        l.atom = atom(name);
        return l;
      }
      return constraint_after(l, primary_from_ident(name));
    }
    return constraint_after(l, expression());
  }

  Literal constraint_after(Literal l, Expr first) {
    Expr lhs = continue_expression(std::move(first));
    l.kind = Literal::Kind::Constraint;
    switch (tok_.kind) {
      case Tok::Eq: l.op = CompareOp::Eq; break;
      case Tok::Ne: l.op = CompareOp::Ne; break;
      case Tok::Lt: l.op = CompareOp::Lt; break;
      case Tok::Le: l.op = CompareOp::Le; break;
      case Tok::Gt: l.op = CompareOp::Gt; break;
      case Tok::Ge: l.op = CompareOp::Ge; break;
      default: fail("expected a comparison (= != < <= > >=) after the expression, found " + describe(tok_));
    }
    next();
    l.lhs = std::move(lhs);
    l.rhs = expression();
    return l;
  }

  Atom atom(const Token& name) {
    Atom a;
    a.relation = name.text;
    a.location = lexer_.at(name.line, name.column);
    expect(Tok::LParen, "'(' after the relation name");
    if (tok_.kind != Tok::RParen) {
      do {
        a.args.push_back(expression());
      } while (tok_.kind == Tok::Comma && (next(), true));
    }
    expect(Tok::RParen, "')' to close the atom's arguments");
    return a;
  }

  // Expressions, lowest precedence first: lor, land, bor, bxor, band, shifts, + -, * / %, ^, unary.
  Expr expression() { return binary(0); }

  Expr continue_expression(Expr first) { return binary_rest(0, std::move(first)); }

  struct BinOp {
    int level;
    Functor f;
  };

  bool binop(BinOp& op) const {
    switch (tok_.kind) {
      case Tok::Plus: op = {6, Functor::Add}; return true;
      case Tok::Minus: op = {6, Functor::Sub}; return true;
      case Tok::Star: op = {7, Functor::Mul}; return true;
      case Tok::Slash: op = {7, Functor::Div}; return true;
      case Tok::Percent: op = {7, Functor::Mod}; return true;
      case Tok::Caret: op = {8, Functor::Pow}; return true;
      case Tok::Ident: {
        // Soufflé's word operators, lowest precedence first.
        static const std::pair<const char*, BinOp> words[] = {
            {"lor", {0, Functor::LOr}},   {"land", {1, Functor::LAnd}}, {"bor", {2, Functor::BOr}},
            {"bxor", {3, Functor::BXor}}, {"band", {4, Functor::BAnd}}, {"bshl", {5, Functor::BShl}},
            {"bshr", {5, Functor::BShr}}};
        for (const auto& [word, o] : words)
          if (tok_.text == word) {
            op = o;
            return true;
          }
        return false;
      }
      default: return false;
    }
  }

  Expr binary(int min_level) { return binary_rest(min_level, unary()); }

  Expr binary_rest(int min_level, Expr lhs) {
    BinOp op;
    int saved_depth = depth_;
    while (binop(op) && op.level >= min_level) {
      SourceLocation at = here();
      // Each operator makes the tree one deeper (a + b + c is ((a + b) + c)).
      if (++depth_ > kMaxDepth) too_deep();
      next();
      // ^ is right-associative; everything else left-associative.
      Expr rhs = op.f == Functor::Pow ? binary(op.level) : binary(op.level + 1);
      Expr call;
      call.kind = Expr::Kind::Call;
      call.functor = op.f;
      call.location = at;
      call.args.push_back(std::move(lhs));
      call.args.push_back(std::move(rhs));
      lhs = std::move(call);
    }
    depth_ = saved_depth;
    return lhs;
  }

  Expr unary() {
    Nest nest(*this);
    if (tok_.kind == Tok::Minus) {
      SourceLocation at = here();
      next();
      // As in Soufflé, '^' binds tighter than unary minus: -2^2 is -4.
      Expr inner = binary_rest(8, unary());
      if (inner.kind == Expr::Kind::NumberLit || inner.kind == Expr::Kind::FloatLit) {
        inner.integer = -inner.integer;
        inner.real = -inner.real;
        inner.text = "-" + inner.text;
        inner.location = at;
        return inner;
      }
      Expr call;
      call.kind = Expr::Kind::Call;
      call.functor = Functor::Neg;
      call.location = at;
      call.args.push_back(std::move(inner));
      return call;
    }
    if (tok_.kind == Tok::Ident && (tok_.text == "bnot" || tok_.text == "lnot")) {
      SourceLocation at = here();
      Functor f = tok_.text == "bnot" ? Functor::BNot : Functor::LNot;
      next();
      Expr call;
      call.kind = Expr::Kind::Call;
      call.functor = f;
      call.location = at;
      call.args.push_back(unary());
      return call;
    }
    return primary();
  }

  static bool is_aggregate_word(const std::string& w) {
    return w == "count" || w == "sum" || w == "min" || w == "max" || w == "mean";
  }

  Expr primary() {
    SourceLocation at = here();
    Expr e;
    e.location = at;
    switch (tok_.kind) {
      case Tok::Underscore:
        next();
        e.kind = Expr::Kind::Wildcard;
        return e;
      case Tok::String:
        e.kind = Expr::Kind::StringLit;
        e.text = next().text;
        return e;
      case Tok::Number:
      case Tok::Unsigned:
      case Tok::Float: return numeric_literal(next(), at);
      case Tok::LParen: {
        next();
        Expr inner = expression();
        expect(Tok::RParen, "')'");
        return inner;
      }
      case Tok::Ident: return primary_from_ident(next());
      case Tok::Dollar: {
        // An ADT value: $Branch(args) or $Branch.
        next();
        if (tok_.kind != Tok::Ident)
          fail_at(at, "expected a branch name after '$' (an ADT constructor such as $Leaf(1))");
        Expr call;
        call.kind = Expr::Kind::Call;
        call.functor = Functor::Adt;
        call.location = at;
        call.text = next().text;
        if (tok_.kind == Tok::LParen) {
          next();
          if (tok_.kind != Tok::RParen) {
            do {
              call.args.push_back(expression());
            } while (tok_.kind == Tok::Comma && (next(), true));
          }
          expect(Tok::RParen, "')' to close the constructor's arguments");
        }
        return call;
      }
      case Tok::At: {
        next();
        std::string name = tok_.kind == Tok::Ident ? tok_.text : "";
        fail_at(at, "user-defined functor '@" + name + "' is not supported: restock does not call C code");
      }
      case Tok::LBracket: {
        // A record: [a, b, ...]
        next();
        Expr call;
        call.kind = Expr::Kind::Call;
        call.functor = Functor::Record;
        call.location = at;
        if (tok_.kind != Tok::RBracket) {
          do {
            call.args.push_back(expression());
          } while (tok_.kind == Tok::Comma && (next(), true));
        }
        expect(Tok::RBracket, "']' to close the record");
        return call;
      }
      default: fail("expected an expression, found " + describe(tok_));
    }
  }

  Expr numeric_literal(const Token& t, const SourceLocation& at) {
    Expr e;
    e.location = at;
    e.text = t.text;
    try {
      if (t.kind == Tok::Float) {
        e.kind = Expr::Kind::FloatLit;
        // The same rule as a float field of a fact file: finite as a 32-bit float.
        Value checked = 0;
        std::string why = read_numeric(t.text, BaseType::Float, checked);
        if (!why.empty()) fail_at(at, "float '" + t.text + "' " + why);
        e.real = std::stod(t.text);
        return e;
      }
      e.kind = t.kind == Tok::Unsigned ? Expr::Kind::UnsignedLit : Expr::Kind::NumberLit;
      std::string digits = t.text;
      int base = 10;
      if (digits.size() > 2 && digits[0] == '0' && (digits[1] == 'x' || digits[1] == 'b')) {
        base = digits[1] == 'x' ? 16 : 2;
        digits = digits.substr(2);
      }
      std::size_t used = 0;
      unsigned long long v = std::stoull(digits, &used, base);
      if (used != digits.size()) fail_at(at, "malformed number '" + t.text + "'");
      e.integer = static_cast<std::int64_t>(v);
      // Whether it fits depends on the column: type analysis checks number and unsigned ranges.
      if (v > 4294967295ULL) fail_at(at, "number '" + t.text + "' does not fit in 32 bits");

    } catch (std::out_of_range&) {
      fail_at(at, "number '" + t.text + "' is out of range");
    } catch (std::invalid_argument&) {
      fail_at(at, "malformed number '" + t.text + "'");
    }
    return e;
  }

  Expr variable_or_call(const Token& name) { return primary_from_ident(name); }

  Expr primary_from_ident(const Token& name) {
    SourceLocation at = lexer_.at(name.line, name.column);
    Functor f;
    bool is_functor = is_builtin_functor(name.text, f);
    if (is_aggregate_word(name.text) && !(tok_.kind == Tok::LParen && is_functor)) return aggregate(name, at);
    if (tok_.kind == Tok::LParen) {
      if (!is_functor) fail_at(at, "'" + name.text + "' is not a functor; an atom cannot be used as a value here");
      next();
      Expr call;
      call.kind = Expr::Kind::Call;
      call.functor = f;
      call.location = at;
      if (tok_.kind != Tok::RParen) {
        do {
          call.args.push_back(expression());
        } while (tok_.kind == Tok::Comma && (next(), true));
      }
      expect(Tok::RParen, "')' to close the functor's arguments");
      check_functor_arity(call, name.text);
      return call;
    }
    Expr v;
    v.kind = Expr::Kind::Variable;
    v.text = name.text;
    v.location = at;
    if (name.text == "nil") {
      v.kind = Expr::Kind::Call;
      v.functor = Functor::Nil;
      v.text.clear();
    }
    return v;
  }

  void check_functor_arity(const Expr& call, const std::string& name) {
    std::size_t n = call.args.size();
    bool ok = true;
    switch (call.functor) {
      case Functor::Cat: ok = n >= 1; break;
      case Functor::Min:
      case Functor::Max: ok = n >= 1; break;
      case Functor::Substr: ok = n == 3; break;
      case Functor::Range: ok = n == 2 || n == 3; break;
      case Functor::Autoinc: ok = n == 0; break;
      default: ok = n == 1;
    }
    if (!ok) fail_at(call.location, "wrong number of arguments (" + std::to_string(n) + ") for functor '" + name + "'");
  }

  Expr aggregate(const Token& word, const SourceLocation& at) {
    Nest nest(*this);
    auto agg = std::make_shared<Aggregate>();
    agg->location = at;
    const std::string& w = word.text;
    agg->op = w == "count" ? AggregateOp::Count
              : w == "sum" ? AggregateOp::Sum
              : w == "min" ? AggregateOp::Min
              : w == "max" ? AggregateOp::Max
                           : AggregateOp::Mean;
    if (agg->op != AggregateOp::Count) agg->target = std::make_unique<Expr>(expression());
    expect(Tok::Colon, "':' after the aggregate");
    if (tok_.kind == Tok::LBrace) {
      next();
      auto alternatives = disjunction();
      if (alternatives.size() != 1) fail_at(at, "disjunction ';' inside an aggregate body is not supported");
      agg->body = std::move(alternatives.front());
      expect(Tok::RBrace, "'}' to close the aggregate body");
    } else if (tok_.kind == Tok::Ident) {
      Literal l;
      l.location = here();
      l.kind = Literal::Kind::Positive;
      l.atom = atom(next());
      agg->body.push_back(std::move(l));
    } else {
      fail("expected '{' or an atom after the aggregate's ':'");
    }
    Expr e;
    e.kind = Expr::Kind::Aggregate;
    e.location = at;
    e.aggregate = std::move(agg);
    return e;
  }

  // Nesting (parentheses, unary operators, functor calls, aggregates, sub-bodies, operator
  // chains) is limited so that no later recursive pass can exhaust the stack.
  static constexpr int kMaxDepth = 400;
  [[noreturn]] void too_deep() {
    fail("the expression or body nests too deeply (more than " + std::to_string(kMaxDepth) + " levels)");
  }
  struct Nest {
    Parser& p;
    explicit Nest(Parser& parser) : p(parser) {
      if (++p.depth_ > kMaxDepth) {
        --p.depth_;
        p.too_deep();
      }
    }
    ~Nest() { --p.depth_; }
    Nest(const Nest&) = delete;
    Nest& operator=(const Nest&) = delete;
  };
  int depth_ = 0;
  int component_depth_ = 0;
  std::unordered_map<std::uint64_t, bool> paren_subbody_;

  Lexer lexer_;
  std::shared_ptr<const std::string> file_;
  Program* program_;  // where items go: the program, or the body of the component being read
  Diagnostics& diag_;
  const ParseOptions& options_;
  std::set<std::string>& active_;
  Token tok_;
};

}  // namespace

bool parse_string(const std::string& text, const std::string& name, Program& program, Diagnostics& diag,
                  const ParseOptions& options) {
  std::size_t errors = diag.error_count();
  auto file = std::make_shared<const std::string>(name);
  diag.remember_source(name, text);
  program.files.push_back(name);
  std::set<std::string> active;
  std::error_code ec;
  active.insert(std::filesystem::weakly_canonical(name, ec).string());
  std::string expanded = expand_defines(text);
  Parser p(expanded, file, program, diag, options, active);
  p.parse_program();
  return diag.error_count() == errors;
}

bool parse_file(const std::string& path, Program& program, Diagnostics& diag, const ParseOptions& options) {
  bool ok = false;
  std::string text = read_whole_file(path, ok);
  if (!ok || std::filesystem::is_directory(path)) {
    diag.error(SourceLocation{std::make_shared<const std::string>(path), 0, 0}, "cannot read file");
    return false;
  }
  return parse_string(text, path, program, diag, options);
}

std::optional<Atom> parse_atom(const std::string& text, const std::string& name, Diagnostics& diag) {
  Program scratch;
  std::set<std::string> active;
  ParseOptions options;
  auto file = std::make_shared<const std::string>(name);
  diag.remember_source(name, text);
  Parser p(text, file, scratch, diag, options, active);
  return p.single_atom();
}

std::optional<std::vector<Literal>> parse_query(const std::string& text, const std::string& name, Diagnostics& diag) {
  Program scratch;
  std::set<std::string> active;
  ParseOptions options;
  auto file = std::make_shared<const std::string>(name);
  diag.remember_source(name, text);
  Parser p(text, file, scratch, diag, options, active);
  return p.query();
}

}  // namespace restock::reasoner
