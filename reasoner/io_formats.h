// Input and output formats beyond tab-separated files: SQLite tables (`IO=sqlite`) and
// gzip-compressed fact files (`compress=true`). Values travel as text, read and written by the
// same rules as fact files (value.h).
#pragma once

#include <string>
#include <vector>

#include "reasoner/value.h"

namespace restock::reasoner {

/// Reads every row of `table` (a table or a view) in the SQLite database at `path`, each column
/// as its text (NULL as ""). False with `error` when the database or table cannot be read or a row
/// has another number of columns than `columns` (0: any number).
bool sqlite_read_table(const std::string& path, const std::string& table, std::size_t columns,
                       std::vector<std::vector<std::string>>& rows, std::string& error);

/// Replaces `table` in the SQLite database at `path` (created if missing) by `rows`: one column
/// per name, INTEGER for number and unsigned, REAL for float, TEXT otherwise.
bool sqlite_write_table(const std::string& path, const std::string& table, const std::vector<std::string>& names,
                        const std::vector<BaseType>& types, const std::vector<std::vector<std::string>>& rows,
                        std::string& error);

/// The decompressed content of a gzip file (a plain file reads as it is).
bool gunzip_file(const std::string& path, std::string& out, std::string& error);

}  // namespace restock::reasoner
