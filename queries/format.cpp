#include "queries/format.h"

#include <algorithm>

#include <nlohmann/json.hpp>

#include "reasoner/value.h"

namespace restock::queries {

bool parse_format(const std::string& text, Format& out) {
  if (text == "table")
    out = Format::Table;
  else if (text == "csv")
    out = Format::Csv;
  else if (text == "json")
    out = Format::Json;
  else
    return false;
  return true;
}

namespace {

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

/// The columns a UTF-8 text takes on a terminal: one per character, none for continuation bytes
/// and the zero-width no-break space (a byte order mark inside a tag).
std::size_t display_width(const std::string& s) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    auto c = static_cast<unsigned char>(s[i]);
    if ((c & 0xC0) == 0x80) continue;
    if (c == 0xEF && i + 2 < s.size() && static_cast<unsigned char>(s[i + 1]) == 0xBB &&
        static_cast<unsigned char>(s[i + 2]) == 0xBF)
      continue;
    ++n;
  }
  return n;
}

}  // namespace

void print_aligned(std::ostream& out, const std::vector<std::vector<std::string>>& rows, const std::string& indent,
                   bool rule) {
  std::vector<std::size_t> width;
  for (const auto& r : rows)
    for (std::size_t i = 0; i < r.size(); ++i) {
      if (width.size() <= i) width.push_back(0);
      width[i] = std::max(width[i], display_width(r[i]));
    }
  auto line = [&](const std::vector<std::string>& cells) {
    std::string text;
    for (std::size_t i = 0; i < cells.size(); ++i) {
      text += cells[i];
      if (i + 1 < cells.size()) text += std::string(width[i] - display_width(cells[i]) + 2, ' ');
    }
    out << indent << text << "\n";
  };
  for (std::size_t k = 0; k < rows.size(); ++k) {
    line(rows[k]);
    if (k == 0 && rule) {
      std::vector<std::string> dashes;
      for (auto w : width) dashes.push_back(std::string(w, '-'));
      line(dashes);
    }
  }
}

void print_answers(std::ostream& out, const reasoner::QueryResult& result, reasoner::Engine& engine, Format format) {
  using reasoner::BaseType;
  const auto& vars = result.variables;
  if (vars.empty()) {
    bool yes = !result.rows.empty();
    if (format == Format::Json)
      out << (yes ? "true" : "false") << "\n";
    else
      out << (yes ? "yes" : "no") << "\n";
    return;
  }
  std::vector<std::vector<std::string>> cells;
  for (const auto& row : result.rows) {
    std::vector<std::string> line;
    for (std::size_t i = 0; i < row.size(); ++i) line.push_back(engine.format_value(row[i], result.types[i]));
    cells.push_back(std::move(line));
  }
  switch (format) {
    case Format::Table: {
      std::vector<std::vector<std::string>> rows = {vars};
      rows.insert(rows.end(), cells.begin(), cells.end());
      print_aligned(out, rows, "", true);
      out << "(" << cells.size() << (cells.size() == 1 ? " row" : " rows") << ")\n";
      return;
    }
    case Format::Csv: {
      for (std::size_t i = 0; i < vars.size(); ++i) out << (i ? "," : "") << csv_field(vars[i]);
      out << "\n";
      for (const auto& line : cells) {
        for (std::size_t i = 0; i < line.size(); ++i) out << (i ? "," : "") << csv_field(line[i]);
        out << "\n";
      }
      return;
    }
    case Format::Json: {
      nlohmann::json rows = nlohmann::json::array();
      for (const auto& row : result.rows) {
        nlohmann::json o = nlohmann::json::object();
        for (std::size_t i = 0; i < row.size(); ++i) {
          switch (result.types[i]) {
            case BaseType::Symbol:
            case BaseType::Record: o[vars[i]] = engine.format_value(row[i], result.types[i]); break;
            case BaseType::Number: o[vars[i]] = reasoner::as_number(row[i]); break;
            case BaseType::Unsigned: o[vars[i]] = row[i]; break;
            case BaseType::Float: o[vars[i]] = std::stod(engine.format_value(row[i], BaseType::Float)); break;
          }
        }
        rows.push_back(std::move(o));
      }
      out << rows.dump(2) << "\n";
      return;
    }
  }
}

}  // namespace restock::queries
