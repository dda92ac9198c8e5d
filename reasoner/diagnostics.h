// Source locations and the diagnostics (errors, warnings) that point at them.
#pragma once

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace restock::reasoner {

/// A position in a source text: file name, 1-based line and column.
struct SourceLocation {
  std::shared_ptr<const std::string> file;  // shared by every location of one file
  std::uint32_t line = 0;
  std::uint32_t column = 0;

  bool known() const { return file != nullptr && line > 0; }
  /// "file:line:col", or "file" when only the file is known, or "<unknown>".
  std::string str() const;
};

enum class Severity { Error, Warning, Note };

struct Diagnostic {
  Severity severity = Severity::Error;
  SourceLocation location;
  std::string message;
  std::vector<std::pair<SourceLocation, std::string>> notes;  // e.g. "previous declaration here"
};

/// Collects diagnostics of a load or a run; remembers source texts so messages can quote the line.
class Diagnostics {
 public:
  void error(const SourceLocation& where, std::string message);
  void warning(const SourceLocation& where, std::string message);
  /// Attach a note to the most recent diagnostic.
  void note(const SourceLocation& where, std::string message);

  void remember_source(const std::string& file, std::string text);

  bool has_errors() const { return error_count_ > 0; }
  std::size_t error_count() const { return error_count_; }
  const std::vector<Diagnostic>& all() const { return items_; }
  void clear();

  /// Drop warnings (the CLI's -w).
  void set_warnings_enabled(bool enabled) { warnings_enabled_ = enabled; }

  /// Lines longer than this are quoted as a window of this many characters around the column.
  static constexpr std::size_t kQuoteWidth = 160;
  /// "file:line:col: error: message" with the source line and a caret under the column.
  std::string format(const Diagnostic& d, bool with_source_line = true) const;
  /// All diagnostics, in the order reported, each formatted.
  std::string format_all(bool with_source_line = true) const;

 private:
  std::vector<Diagnostic> items_;
  std::vector<std::pair<std::string, std::string>> sources_;  // file -> text
  std::size_t error_count_ = 0;
  bool warnings_enabled_ = true;
  bool last_dropped_ = false;  // a note after a dropped warning is dropped too
};

/// Thrown by the library API when a program or a request cannot be accepted; what() is the
/// formatted diagnostics.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace restock::reasoner
