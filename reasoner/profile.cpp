#include "reasoner/profile.h"

#include <fstream>
#include <ostream>
#include <sstream>

namespace restock::reasoner {

namespace {

constexpr const char* kHeader = "# restock profile v1";

std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\t' || c == '\n' || c == '\r') c = ' ';
  return s;
}

}  // namespace

void Profile::add_rule(std::uint32_t clause, double seconds, std::uint64_t tuples) {
  if (clause >= rules.size()) rules.resize(clause + 1);
  Rule& r = rules[clause];
  r.seconds += seconds;
  r.runs += 1;
  r.tuples += tuples;
}

void Profile::write(std::ostream& out, const ast::Program& program, const Analysis& analysis) const {
  out << kHeader << "\n";
  std::vector<int> stratum_of_clause(program.clauses.size(), -1);
  for (std::size_t s = 0; s < analysis.strata.size(); ++s) {
    for (auto c : analysis.strata[s].clauses)
      if (c < stratum_of_clause.size()) stratum_of_clause[c] = static_cast<int>(s);
    Stratum st = s < strata.size() ? strata[s] : Stratum{};
    std::string relations;
    for (auto r : analysis.strata[s].relations)
      relations += (relations.empty() ? "" : " ") + analysis.relations[r].name;
    out << "stratum\t" << s << "\t" << st.seconds << "\t" << st.iterations << "\t" << st.evaluations << "\t"
        << relations << "\t\n";
  }
  for (std::size_t c = 0; c < rules.size() && c < program.clauses.size(); ++c) {
    const Rule& r = rules[c];
    if (r.runs == 0) continue;
    const ast::Clause& clause = program.clauses[c];
    out << "rule\t" << c << "\t" << r.seconds << "\t" << r.runs << "\t" << r.tuples << "\t"
        << one_line(clause.location.str()) << "\t" << one_line(ast::to_string(clause)) << "\n";
  }
}

bool read_profile(const std::string& path, std::vector<ProfileEntry>& entries, std::string& error) {
  std::ifstream in(path);
  if (!in) {
    error = path + ": cannot read the profile";
    return false;
  }
  std::string line;
  std::size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (n == 1) {
      if (line != kHeader) {
        error = path + ":1: not a restock profile (written by restock reason -p FILE)";
        return false;
      }
      continue;
    }
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream s(line);
    std::string field;
    while (std::getline(s, field, '\t')) f.push_back(field);
    while (f.size() < 7) f.emplace_back();
    ProfileEntry e;
    e.kind = f[0];
    e.id = f[1];
    try {
      e.seconds = std::stod(f[2]);
      e.count = std::stoull(f[3]);
      e.tuples = std::stoull(f[4]);
    } catch (const std::exception&) {
      error = path + ":" + std::to_string(n) + ": malformed profile line";
      return false;
    }
    if (e.kind != "rule" && e.kind != "stratum") {
      error = path + ":" + std::to_string(n) + ": malformed profile line";
      return false;
    }
    e.where = f[5];
    e.text = f[6];
    entries.push_back(std::move(e));
  }
  if (n == 0) {
    error = path + ": empty file, not a restock profile";
    return false;
  }
  return true;
}

}  // namespace restock::reasoner
