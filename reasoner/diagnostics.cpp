#include "reasoner/diagnostics.h"

#include <algorithm>
#include <sstream>

namespace restock::reasoner {

std::string SourceLocation::str() const {
  if (!file) return "<unknown>";
  if (line == 0) return *file;
  return *file + ":" + std::to_string(line) + ":" + std::to_string(column);
}

void Diagnostics::error(const SourceLocation& where, std::string message) {
  items_.push_back({Severity::Error, where, std::move(message), {}});
  ++error_count_;
  last_dropped_ = false;
}

void Diagnostics::warning(const SourceLocation& where, std::string message) {
  last_dropped_ = !warnings_enabled_;
  if (!warnings_enabled_) return;
  items_.push_back({Severity::Warning, where, std::move(message), {}});
}

void Diagnostics::note(const SourceLocation& where, std::string message) {
  if (items_.empty() || last_dropped_) return;
  items_.back().notes.emplace_back(where, std::move(message));
}

void Diagnostics::remember_source(const std::string& file, std::string text) {
  for (auto& [name, body] : sources_) {
    if (name == file) {
      body = std::move(text);
      return;
    }
  }
  sources_.emplace_back(file, std::move(text));
}

void Diagnostics::clear() {
  items_.clear();
  error_count_ = 0;
}

namespace {

const char* severity_word(Severity s) {
  switch (s) {
    case Severity::Error: return "error";
    case Severity::Warning: return "warning";
    case Severity::Note: return "note";
  }
  return "error";
}

}  // namespace

std::string Diagnostics::format(const Diagnostic& d, bool with_source_line) const {
  std::ostringstream out;
  auto quote = [&](const SourceLocation& at) {
    if (!with_source_line || !at.known()) return;
    for (const auto& [name, text] : sources_) {
      if (name != *at.file) continue;
      std::size_t begin = 0;
      for (std::uint32_t l = 1; l < at.line && begin != std::string::npos; ++l) {
        begin = text.find('\n', begin);
        if (begin != std::string::npos) ++begin;
      }
      if (begin == std::string::npos || begin > text.size()) return;
      std::size_t end = text.find('\n', begin);
      std::string line = text.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
      // A long line is quoted as a window around the column, with "..." where it is cut.
      std::size_t column = at.column > 0 ? at.column - 1 : 0;
      std::string prefix, suffix;
      if (line.size() > kQuoteWidth) {
        std::size_t from = column > kQuoteWidth / 2 ? column - kQuoteWidth / 2 : 0;
        if (from > line.size()) from = line.size();
        std::size_t to = std::min(line.size(), from + kQuoteWidth);
        if (from > 0) prefix = "...";
        if (to < line.size()) suffix = "...";
        line = line.substr(from, to - from);
        column -= from;
      }
      out << "  " << prefix << line << suffix << "\n  " << std::string(prefix.size(), ' ');
      for (std::size_t c = 0; c < column && c < line.size(); ++c) out << (line[c] == '\t' ? '\t' : ' ');
      out << "^\n";
      return;
    }
  };
  if (d.location.file) out << d.location.str() << ": ";
  out << severity_word(d.severity) << ": " << d.message << "\n";
  quote(d.location);
  for (const auto& [where, text] : d.notes) {
    out << where.str() << ": note: " << text << "\n";
    quote(where);
  }
  return out.str();
}

std::string Diagnostics::format_all(bool with_source_line) const {
  std::string all;
  for (const auto& d : items_) all += format(d, with_source_line);
  return all;
}

}  // namespace restock::reasoner
