#include "interact2ar/evaluation/report.h"

#include <cmath>
#include <map>
#include <sstream>

#include "interact2ar/evaluation/metrics.h"
#include "interact2ar/motion/statistics.h"

namespace interact2ar::evaluation {

namespace {

const nlohmann::json* cell(const nlohmann::json& results, const std::string& row, const std::string& group, const std::string& key) {
  if (!results.contains(row) || !results[row].contains(group) || !results[row][group].contains(key)) return nullptr;
  return &results[row][group][key];
}

std::string fixed(double v, int precision) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(precision);
  s << v;
  return s.str();
}

std::string interval_text(const nlohmann::json& c, int precision) {
  return fixed(c["mean"].get<double>(), precision) + " ± " + fixed(c["ci95"].get<double>(), precision);
}

std::string p_text(double p) { return p < 0.001 ? "p < 0.001" : "p = " + fixed(p, 3); }

std::string verdict(double p) {
  return (p < kSignificance ? "significant (Welch " : "not significant (Welch ") + p_text(p) + ")";
}

// "1.46× X's 0.356" (or "equal to X's 0.356" when the ratio cannot be formed).
std::string relative(double value, double other, const std::string& other_name, int precision) {
  const std::string theirs = other_name + "'s " + fixed(other, precision);
  if (other == 0 || !std::isfinite(value / other)) return "against " + theirs;
  return fixed(value / other, 2) + "× " + theirs;
}

const ReportRow* reference_row(const std::vector<ReportRow>& rows) {
  for (const ReportRow& r : rows)
    if (r.reference) return &r;
  return nullptr;
}

}  // namespace

const std::vector<ReportColumn>& distribution_columns() {
  static const std::vector<ReportColumn> c = {
      {"r_precision_top1", "R-Prec. Top-1 ↑", "high", 3, "R-Precision top-1"}, {"r_precision_top2", "Top-2 ↑", "high", 3, "R-Precision top-2"},
      {"r_precision_top3", "Top-3 ↑", "high", 3, "R-Precision top-3"}, {"fid", "FID ↓", "low", 3, "FID"},
      {"mm_dist", "MM Dist ↓", "low", 3, "MM Dist"}, {"diversity", "Diversity →", "reference", 3, "Diversity"},
      {"multimodality", "MModality ↑", "high", 3, "MultiModality"}};
  return c;
}

const std::vector<ReportColumn>& jerk_columns() {
  static const std::vector<ReportColumn> c = {{"pj", "PJ ↓", "low", 4, "Peak Jerk"}, {"auj", "AUJ ↓", "low", 3, "Area Under Jerk"}};
  return c;
}

const std::vector<ReportColumn>& statistics_columns() {
  static const std::vector<ReportColumn> c = [] {
    const std::map<std::string, std::pair<std::string, std::string>> named = {
        {"mean_speed_m_per_s", {"Speed m/s →", "mean joint speed"}},
        {"mean_acceleration_m_per_s2", {"Accel. m/s² →", "mean joint acceleration"}},
        {"mean_jerk_m_per_s3", {"Jerk m/s³ →", "mean joint jerk"}},
        {"jerk_median_m_per_s3", {"Peak jerk p50 m/s³ →", "median of the per-frame largest jerk"}},
        {"jerk_p95_m_per_s3", {"Peak jerk p95 m/s³ →", "95th percentile of the per-frame largest jerk"}},
        {"foot_skating_m_per_s", {"Skating m/s →", "foot skating"}},
        {"floor_penetration_m", {"Floor pen. m →", "floor penetration"}},
        {"person_penetration_m", {"Body pen. m →", "penetration between the people"}},
        {"closest_approach_m", {"Closest m →", "closest approach"}}};
    std::vector<ReportColumn> columns;
    for (const std::string& key : motion::statistics_keys()) {
      const auto& [title, label] = named.at(key);  // a new statistic needs its title here
      columns.push_back({key, title, "reference", 3, label});
    }
    return columns;
  }();
  return c;
}

double difference_p(const nlohmann::json& a, const nlohmann::json& b) {
  const std::vector<double> va = Interval::from_json(a, "difference_p").values, vb = Interval::from_json(b, "difference_p").values;
  if (va.size() < 2 || vb.size() < 2) return 1.0;
  return welch_test(va, vb).p;
}

int best_row(const std::vector<ReportRow>& rows, const nlohmann::json& results, const std::string& group, const ReportColumn& column) {
  const ReportRow* reference = reference_row(rows);
  const nlohmann::json* target = reference ? cell(results, reference->name, group, column.key) : nullptr;
  int best = -1;
  double best_score = 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    const nlohmann::json* c = cell(results, rows[i].name, group, column.key);
    if (rows[i].reference || c == nullptr) continue;
    const double v = (*c)["mean"].get<double>();
    double score = column.better == "high" ? -v : v;
    if (column.better == "reference") {
      if (target == nullptr) continue;
      score = std::abs(v - (*target)["mean"].get<double>());
    }
    if (best < 0 || score < best_score) {
      best = static_cast<int>(i);
      best_score = score;
    }
  }
  return best;
}

std::string markdown_table(const std::vector<ReportRow>& rows, const nlohmann::json& results, const std::string& group,
                           const std::vector<ReportColumn>& columns) {
  std::vector<ReportColumn> shown;
  for (const ReportColumn& c : columns) {
    for (const ReportRow& r : rows) {
      if (cell(results, r.name, group, c.key)) {
        shown.push_back(c);
        break;
      }
    }
  }
  std::ostringstream out;
  out << "| Method |";
  for (const ReportColumn& c : shown) out << " " << c.title << " |";
  out << "\n|---|";
  for (size_t i = 0; i < shown.size(); ++i) out << "---|";
  out << "\n";
  std::vector<int> best;
  for (const ReportColumn& c : shown) best.push_back(best_row(rows, results, group, c));
  for (size_t i = 0; i < rows.size(); ++i) {
    out << "| " << rows[i].name << " |";
    for (size_t k = 0; k < shown.size(); ++k) {
      const nlohmann::json* c = cell(results, rows[i].name, group, shown[k].key);
      if (c == nullptr) {
        out << " – |";
        continue;
      }
      std::string text = interval_text(*c, shown[k].precision);
      if (best[k] == static_cast<int>(i)) {
        text = "**" + text + "**";
      } else if (best[k] >= 0 && !rows[i].reference &&
                 difference_p(*c, *cell(results, rows[static_cast<size_t>(best[k])].name, group, shown[k].key)) >= kSignificance) {
        text += " †";
      }
      out << " " << text << " |";
    }
    out << "\n";
  }
  return out.str();
}

std::vector<std::string> findings(const std::vector<ReportRow>& rows, const nlohmann::json& results, const std::string& group,
                                  const std::vector<ReportColumn>& columns, const std::string& where) {
  std::vector<std::string> out;
  const ReportRow* reference = reference_row(rows);
  for (const ReportColumn& column : columns) {
    const std::string label = column.label.empty() ? column.key : column.label;
    const int b = best_row(rows, results, group, column);
    if (b < 0) continue;
    const ReportRow& best = rows[static_cast<size_t>(b)];
    const nlohmann::json& bc = *cell(results, best.name, group, column.key);
    const int64_t replications = static_cast<int64_t>(bc.value("values", std::vector<double>()).size());
    const nlohmann::json* rc = reference ? cell(results, reference->name, group, column.key) : nullptr;
    std::string head = "- " + where + ", the best " + label + (column.better == "reference" ? " (closest to the ground truth)" : "") + " is " +
                       best.name + "'s, " + interval_text(bc, column.precision) + " (R = " + std::to_string(replications) + ")";
    if (rc) head += "; the ground truth's is " + interval_text(*rc, column.precision);
    out.push_back(head + ".");
    for (const ReportRow& row : rows) {
      const nlohmann::json* c = cell(results, row.name, group, column.key);
      if (row.reference || c == nullptr) continue;
      const double v = (*c)["mean"].get<double>();
      std::string s = "  - " + row.name + ": " + label + " " + interval_text(*c, column.precision);
      if (&row != &best) {
        s += ", " + relative(v, bc["mean"].get<double>(), best.name, column.precision) + ", " + verdict(difference_p(*c, bc));
      }
      if (rc) {
        s += (&row != &best ? "; against the ground truth's " : ", against the ground truth's ") + fixed((*rc)["mean"].get<double>(), column.precision) +
             ", " + verdict(difference_p(*c, *rc));
      }
      out.push_back(s + ".");
    }
  }
  return out;
}

}  // namespace interact2ar::evaluation
