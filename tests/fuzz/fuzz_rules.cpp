// libFuzzer target: the rule language's parser and analyses on arbitrary text, then evaluation of
// programs small enough to finish (no recursion through arithmetic can run away: evaluation is
// skipped for recursive programs with functors). Any crash, hang or sanitizer report is a bug.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "reasoner/analysis.h"
#include "reasoner/engine.h"
#include "reasoner/parser.h"

using namespace restock::reasoner;

namespace {

bool has_call(const ast::Expr& e) {
  if (e.kind == ast::Expr::Kind::Call || e.kind == ast::Expr::Kind::Aggregate) return true;
  for (const auto& a : e.args)
    if (has_call(a)) return true;
  return false;
}

// Recursive strata whose rules compute new values may derive without end: not evaluated.
bool may_diverge(const ast::Program& p, const Analysis& a) {
  for (const auto& s : a.strata) {
    if (!s.recursive) continue;
    for (auto c : s.clauses) {
      const ast::Clause& clause = p.clauses[c];
      for (const auto& e : clause.head.args)
        if (has_call(e)) return true;
      for (const auto& l : clause.body)
        if (l.kind == ast::Literal::Kind::Constraint && (has_call(l.lhs) || has_call(l.rhs))) return true;
    }
  }
  return false;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
  {
    ast::Program program;
    Diagnostics diag;
    parse_string(text, "fuzz.dl", program, diag);
    (void)diag.format_all();
    if (diag.has_errors()) return 0;
    Analysis analysis;
    bool ok = analyse(program, analysis, diag);
    (void)diag.format_all();
    if (!ok || may_diverge(program, analysis) || program.clauses.size() > 200) return 0;
    for (const auto& d : program.directives)
      if (d.kind == ast::IoKind::Input) return 0;  // no fact files here
  }
  Engine engine;
  engine.set_output_dir("-");
  if (!engine.load_string(text, "fuzz.dl") || !engine.evaluate()) return 0;
  std::ostringstream out;
  engine.write_outputs(out);
  return 0;
}
