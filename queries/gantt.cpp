#include "queries/gantt.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <fmt/format.h>

namespace restock::queries {

namespace {

std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

// Colours by kind of action: moving, picking, placing; others from a fixed palette.
std::string colour(const std::string& action) {
  if (action.rfind("move", 0) == 0) return "#4e79a7";
  if (action.rfind("pick", 0) == 0) return "#f28e2b";
  if (action.rfind("place", 0) == 0) return "#59a14f";
  static const char* palette[] = {"#e15759", "#76b7b2", "#edc948", "#b07aa1", "#ff9da7", "#9c755f"};
  std::size_t h = 0;
  for (char c : action) h = h * 31 + static_cast<unsigned char>(c);
  return palette[h % 6];
}

double nice_step(double span) {
  double raw = span / 8;
  double p = std::pow(10, std::floor(std::log10(std::max(raw, 1e-9))));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (raw <= m * p) return m * p;
  return 10 * p;
}

}  // namespace

std::string gantt_svg(const planner::Plan& plan, const std::vector<std::string>& robots,
                      const std::set<std::string>& products, const std::string& title, const planner::Plan* executed) {
  std::vector<std::string> rows = robots;
  auto row_of = [&](const planner::PlanStep& s) -> std::size_t {
    for (const auto& a : s.args)
      for (std::size_t r = 0; r < robots.size(); ++r)
        if (a == robots[r]) return r;
    return robots.size();
  };
  bool other = false;
  for (const auto& s : plan.steps) other = other || row_of(s) == robots.size();
  if (other) rows.push_back("(no robot)");

  const double makespan = std::max({plan.makespan(), executed ? executed->makespan() : 0.0, 1e-6});
  const int left = 110, right = 30, top = 50, row_h = executed ? 58 : 46, bar_h = 34, width = 1100;
  const double scale = (width - left - right) / makespan;
  const int height = top + static_cast<int>(rows.size()) * row_h + 70;
  std::string svg = fmt::format(
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\" "
      "font-family=\"DejaVu Sans, Arial, sans-serif\">\n"
      "  <rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n"
      "  <text x=\"{}\" y=\"24\" font-size=\"16\" font-weight=\"bold\">{}</text>\n",
      width, height, width, height, left, escape(title));
  // Time axis with gridlines.
  double step = nice_step(makespan);
  for (double t = 0; t <= makespan + 1e-9; t += step) {
    double x = left + t * scale;
    svg += fmt::format(
        "  <line x1=\"{:.1f}\" y1=\"{}\" x2=\"{:.1f}\" y2=\"{}\" stroke=\"#dddddd\"/>\n"
        "  <text x=\"{:.1f}\" y=\"{}\" font-size=\"11\" text-anchor=\"middle\" fill=\"#555555\">{:g}</text>\n",
        x, top - 6, x, top + rows.size() * row_h, x, top + rows.size() * row_h + 16, t);
  }
  svg += fmt::format("  <text x=\"{}\" y=\"{}\" font-size=\"11\" fill=\"#555555\">time (s), makespan {:.3f}</text>\n",
                     left, top + rows.size() * row_h + 34, plan.makespan());
  for (std::size_t r = 0; r < rows.size(); ++r) {
    int y = top + static_cast<int>(r) * row_h;
    svg += fmt::format("  <text x=\"{}\" y=\"{}\" font-size=\"13\" text-anchor=\"end\">{}</text>\n", left - 10,
                       y + row_h / 2 + 4, escape(rows[r]));
  }
  std::map<std::string, std::string> legend;
  for (const auto& s : plan.steps) {
    std::size_t r = row_of(s);
    int y = top + static_cast<int>(r) * row_h + (row_h - bar_h) / 2;
    double x = left + s.time * scale;
    double w = std::max(s.duration * scale, 2.0);
    std::string product;
    for (const auto& a : s.args)
      if (products.count(a)) product = a;
    std::string full = "(" + s.action;
    for (const auto& a : s.args) full += " " + a;
    full += ")";
    legend[s.action.rfind("place", 0) == 0 ? "place" : s.action] = colour(s.action);
    svg += fmt::format(
        "  <g class=\"step\">\n"
        "    <rect class=\"bar\" x=\"{:.2f}\" y=\"{}\" width=\"{:.2f}\" height=\"{}\" rx=\"3\" fill=\"{}\" "
        "stroke=\"#ffffff\"><title>{:.3f}: {}  [{:.3f}]</title></rect>\n",
        x, y, w, bar_h, colour(s.action), s.time, escape(full), s.duration);
    // Inside the bar: the action, and under it the product, shortened to what fits (about 6.5 px
    // a character at 11 px, 5.5 at 9 px); the full step is in the bar's tooltip.
    if (w > 6.5 * static_cast<double>(s.action.size()) + 6)
      svg += fmt::format("    <text x=\"{:.2f}\" y=\"{}\" font-size=\"11\" fill=\"#ffffff\">{}</text>\n", x + 4, y + 13,
                         escape(s.action));
    if (!product.empty()) {
      std::string shown = product;
      while (w < 5.5 * static_cast<double>(shown.size()) + 6 && shown.find('_') != std::string::npos)
        shown = shown.substr(shown.find('_') + 1);
      if (w >= 5.5 * static_cast<double>(shown.size()) + 6)
        svg += fmt::format("    <text x=\"{:.2f}\" y=\"{}\" font-size=\"9\" fill=\"#ffffff\">{}</text>\n", x + 4,
                           y + 26, escape(shown));
    }
    svg += "  </g>\n";
  }
  if (executed) {
    for (const auto& s : executed->steps) {
      std::size_t r = row_of(s);
      int y = top + static_cast<int>(r) * row_h + (46 - bar_h) / 2 + bar_h + 3;
      std::string full = "(" + s.action;
      for (const auto& a : s.args) full += " " + a;
      full += ")";
      svg += fmt::format(
          "  <rect class=\"executed\" x=\"{:.2f}\" y=\"{}\" width=\"{:.2f}\" height=\"9\" fill=\"{}\" "
          "fill-opacity=\"0.55\" stroke=\"#333333\" stroke-width=\"0.5\"><title>executed {:.3f}: {}  "
          "[{:.3f}]</title></rect>\n",
          left + s.time * scale, y, std::max(s.duration * scale, 2.0), colour(s.action), s.time, escape(full),
          s.duration);
    }
    legend["(thin lane: executed)"] = "#bbbbbb";
  }
  int lx = left;
  int ly = height - 14;
  for (const auto& [name, c] : legend) {
    svg += fmt::format(
        "  <rect x=\"{}\" y=\"{}\" width=\"12\" height=\"12\" fill=\"{}\"/>\n"
        "  <text x=\"{}\" y=\"{}\" font-size=\"12\">{}</text>\n",
        lx, ly - 10, c, lx + 16, ly, escape(name));
    lx += 30 + 8 * static_cast<int>(name.size());
  }
  svg += "</svg>\n";
  return svg;
}

}  // namespace restock::queries
