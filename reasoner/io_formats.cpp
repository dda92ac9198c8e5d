#include "reasoner/io_formats.h"

#include <sqlite3.h>
#include <zlib.h>

#include <memory>

namespace restock::reasoner {

namespace {

struct DbCloser {
  void operator()(sqlite3* db) const { sqlite3_close(db); }
};
struct StmtCloser {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using Db = std::unique_ptr<sqlite3, DbCloser>;
using Stmt = std::unique_ptr<sqlite3_stmt, StmtCloser>;

std::string quote_identifier(const std::string& name) {
  std::string out = "\"";
  for (char c : name) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

bool open_db(const std::string& path, int flags, Db& db, std::string& error) {
  sqlite3* raw = nullptr;
  int rc = sqlite3_open_v2(path.c_str(), &raw, flags, nullptr);
  db.reset(raw);
  if (rc != SQLITE_OK) {
    error = "cannot open SQLite database '" + path + "': " + (raw ? sqlite3_errmsg(raw) : sqlite3_errstr(rc));
    return false;
  }
  return true;
}

}  // namespace

bool sqlite_read_table(const std::string& path, const std::string& table, std::size_t columns,
                       std::vector<std::vector<std::string>>& rows, std::string& error) {
  Db db;
  if (!open_db(path, SQLITE_OPEN_READONLY, db, error)) return false;
  std::string sql = "SELECT * FROM " + quote_identifier(table);
  sqlite3_stmt* raw = nullptr;
  if (sqlite3_prepare_v2(db.get(), sql.c_str(), -1, &raw, nullptr) != SQLITE_OK) {
    error = "cannot read table '" + table + "' of SQLite database '" + path + "': " + sqlite3_errmsg(db.get());
    return false;
  }
  Stmt stmt(raw);
  if (columns == 0) columns = static_cast<std::size_t>(sqlite3_column_count(raw));
  if (static_cast<std::size_t>(sqlite3_column_count(raw)) != columns) {
    error = "table '" + table + "' of SQLite database '" + path + "' has " + std::to_string(sqlite3_column_count(raw)) +
            " columns, the relation " + std::to_string(columns);
    return false;
  }
  int rc;
  while ((rc = sqlite3_step(raw)) == SQLITE_ROW) {
    std::vector<std::string> row;
    for (std::size_t i = 0; i < columns; ++i) {
      const unsigned char* text = sqlite3_column_text(raw, static_cast<int>(i));
      row.emplace_back(text ? reinterpret_cast<const char*>(text) : "");
    }
    rows.push_back(std::move(row));
  }
  if (rc != SQLITE_DONE) {
    error = "reading table '" + table + "' of SQLite database '" + path + "': " + sqlite3_errmsg(db.get());
    return false;
  }
  return true;
}

bool sqlite_write_table(const std::string& path, const std::string& table, const std::vector<std::string>& names,
                        const std::vector<BaseType>& types, const std::vector<std::vector<std::string>>& rows,
                        std::string& error) {
  Db db;
  if (!open_db(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, db, error)) return false;
  auto exec = [&](const std::string& sql) {
    char* message = nullptr;
    if (sqlite3_exec(db.get(), sql.c_str(), nullptr, nullptr, &message) == SQLITE_OK) return true;
    error = "writing table '" + table + "' of SQLite database '" + path + "': " + (message ? message : "?");
    sqlite3_free(message);
    return false;
  };
  std::string columns, marks;
  for (std::size_t i = 0; i < names.size(); ++i) {
    const char* type = types[i] == BaseType::Float                                      ? "REAL"
                       : types[i] == BaseType::Number || types[i] == BaseType::Unsigned ? "INTEGER"
                                                                                        : "TEXT";
    columns += (i ? ", " : "") + quote_identifier(names[i]) + " " + type;
    marks += i ? ", ?" : "?";
  }
  if (!exec("BEGIN") || !exec("DROP TABLE IF EXISTS " + quote_identifier(table)) ||
      !exec("CREATE TABLE " + quote_identifier(table) + " (" + columns + ")"))
    return false;
  std::string sql = "INSERT INTO " + quote_identifier(table) + " VALUES (" + marks + ")";
  sqlite3_stmt* raw = nullptr;
  if (sqlite3_prepare_v2(db.get(), sql.c_str(), -1, &raw, nullptr) != SQLITE_OK) {
    error = "writing table '" + table + "' of SQLite database '" + path + "': " + sqlite3_errmsg(db.get());
    return false;
  }
  Stmt stmt(raw);
  for (const auto& row : rows) {
    sqlite3_reset(raw);
    for (std::size_t i = 0; i < row.size(); ++i) {
      int col = static_cast<int>(i + 1);
      if (types[i] == BaseType::Float)
        sqlite3_bind_double(raw, col, std::stod(row[i]));
      else if (types[i] == BaseType::Number || types[i] == BaseType::Unsigned)
        sqlite3_bind_int64(raw, col, std::stoll(row[i]));
      else
        sqlite3_bind_text(raw, col, row[i].c_str(), static_cast<int>(row[i].size()), SQLITE_TRANSIENT);
    }
    if (sqlite3_step(raw) != SQLITE_DONE) {
      error = "writing table '" + table + "' of SQLite database '" + path + "': " + sqlite3_errmsg(db.get());
      return false;
    }
  }
  return exec("COMMIT");
}

bool gunzip_file(const std::string& path, std::string& out, std::string& error) {
  gzFile f = gzopen(path.c_str(), "rb");
  if (!f) {
    error = "cannot open compressed fact file '" + path + "'";
    return false;
  }
  char buffer[1 << 16];
  int n;
  while ((n = gzread(f, buffer, sizeof buffer)) > 0) out.append(buffer, static_cast<std::size_t>(n));
  bool ok = n == 0;
  if (!ok) {
    int code = 0;
    error = "cannot decompress fact file '" + path + "': " + gzerror(f, &code);
  }
  gzclose(f);
  return ok;
}

}  // namespace restock::reasoner
