#include "planner/plan.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace restock::planner {

double Plan::makespan() const {
  double end = 0;
  for (const auto& s : steps) end = std::max(end, s.time + s.duration);
  return end;
}

namespace {

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The whole of `text` (blanks around it aside) as a finite number, as VAL reads plan numbers:
// `0.000xyz` or `5.000abc` is not one.
bool read_number(const std::string& text, double& out) {
  std::size_t b = text.find_first_not_of(" \t\r");
  std::size_t e = text.find_last_not_of(" \t\r");
  if (b == std::string::npos) return false;
  std::string t = text.substr(b, e - b + 1);
  if (t.find_first_not_of("0123456789.+-eE") != std::string::npos) return false;  // no "inf", "nan", "0x"
  char* end = nullptr;
  errno = 0;
  out = std::strtod(t.c_str(), &end);
  return end == t.c_str() + t.size() && errno == 0 && std::isfinite(out);
}

bool only_blanks(const std::string& text) { return text.find_first_not_of(" \t\r") == std::string::npos; }

}  // namespace

bool parse_plan_string(const std::string& text, const std::string& name, Plan& out, reasoner::Diagnostics& diag) {
  auto file = std::make_shared<const std::string>(name);
  diag.remember_source(name, text);
  std::istringstream in(text);
  std::string line;
  std::uint32_t n = 0;
  bool ok = true;
  while (std::getline(in, line)) {
    ++n;
    std::size_t comment = line.find(';');
    std::string body = line.substr(0, comment);
    std::size_t first = body.find_first_not_of(" \t\r");
    if (first == std::string::npos) continue;
    auto fail = [&](std::size_t col, const std::string& message) {
      diag.error(reasoner::SourceLocation{file, n, static_cast<std::uint32_t>(col + 1)}, message);
      ok = false;
    };
    PlanStep step;
    step.location = reasoner::SourceLocation{file, n, static_cast<std::uint32_t>(first + 1)};
    std::size_t colon = body.find(':', first);
    std::size_t open = body.find('(', first);
    if (colon == std::string::npos || open == std::string::npos || colon > open) {
      fail(first, "expected a plan step 'TIME: (action args...)  [DURATION]'");
      continue;
    }
    if (!read_number(body.substr(first, colon - first), step.time)) {
      fail(first, "the start time '" + body.substr(first, colon - first) + "' is not a number");
      continue;
    }
    if (!only_blanks(body.substr(colon + 1, open - colon - 1))) {
      fail(colon + 1, "expected '(' after the start time's ':'");
      continue;
    }
    std::size_t close = body.find(')', open);
    if (close == std::string::npos) {
      fail(open, "expected ')' to close the action");
      continue;
    }
    std::istringstream words(body.substr(open + 1, close - open - 1));
    std::string w;
    if (!(words >> w)) {
      fail(open, "the step names no action");
      continue;
    }
    step.action = lower(w);
    while (words >> w) step.args.push_back(lower(w));
    std::size_t lb = body.find('[', close);
    std::size_t after = close + 1;
    step.duration_given = lb != std::string::npos;
    if (lb != std::string::npos) {
      if (!only_blanks(body.substr(close + 1, lb - close - 1))) {
        fail(close + 1, "unexpected text between the action and its duration");
        continue;
      }
      std::size_t rb = body.find(']', lb);
      if (rb == std::string::npos) {
        fail(lb, "expected ']' after the duration");
        continue;
      }
      if (!read_number(body.substr(lb + 1, rb - lb - 1), step.duration)) {
        fail(lb + 1, "the duration '" + body.substr(lb + 1, rb - lb - 1) + "' is not a number");
        continue;
      }
      after = rb + 1;
    }
    if (!only_blanks(body.substr(after))) {
      fail(after, "unexpected text after the step");
      continue;
    }
    out.steps.push_back(std::move(step));
  }
  return ok;
}

bool parse_plan_file(const std::string& path, Plan& out, reasoner::Diagnostics& diag) {
  std::ifstream in(path);
  if (!in) {
    diag.error(reasoner::SourceLocation{std::make_shared<const std::string>(path), 0, 0}, "cannot read the plan");
    return false;
  }
  std::stringstream text;
  text << in.rdbuf();
  return parse_plan_string(text.str(), path, out, diag);
}

std::string format_plan(const Plan& plan) {
  std::vector<const PlanStep*> order;
  for (const auto& s : plan.steps) order.push_back(&s);
  std::stable_sort(order.begin(), order.end(), [](const PlanStep* a, const PlanStep* b) { return a->time < b->time; });
  std::string out;
  char buf[64];
  for (const PlanStep* s : order) {
    std::snprintf(buf, sizeof buf, "%.3f: (", s->time);
    out += buf;
    out += s->action;
    for (const auto& a : s->args) out += " " + a;
    std::snprintf(buf, sizeof buf, ")  [%.3f]\n", s->duration);
    out += buf;
  }
  return out;
}

}  // namespace restock::planner
