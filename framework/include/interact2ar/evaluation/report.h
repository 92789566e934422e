// Tables and findings from an evaluation's results: what `evaluate` writes as table.md and
// findings.md, from the numbers in results.json alone, so no sentence can say more than the
// table beside it.
//
// results[row][group][metric] is an Interval's JSON (metrics.h: mean, ci95, values per
// replication). In a table the best non-reference value of each column is bold; a value marked
// † is not significantly different from it (Welch's test over replications, p >= alpha). The
// findings are sentences, each with the numbers it rests on: the best row of every column, how
// every other row compares with it, and how every row compares with the reference row.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "interact2ar/export.h"

namespace interact2ar::evaluation {

// The significance level of the tables' marks and the findings' wording.
inline constexpr double kSignificance = 0.05;

struct INTERACT2AR_API ReportRow {
  std::string name;
  bool reference = false;  // the ground truth: shown, never bold, compared against
};

struct INTERACT2AR_API ReportColumn {
  std::string key, title;
  std::string better;  // "high", "low", "reference" (closest to the reference row)
  int precision = 3;
  std::string label;   // for sentences ("FID"); the key when empty
};

// The columns of the distribution metrics (R-Precision top-1..3, FID, MM Dist, Diversity,
// MultiModality) and of the transition metrics (Peak Jerk, Area Under Jerk), in table order.
INTERACT2AR_API const std::vector<ReportColumn>& distribution_columns();
INTERACT2AR_API const std::vector<ReportColumn>& jerk_columns();
// The columns of the motion statistics (motion/statistics.h keys), each best closest to the data.
INTERACT2AR_API const std::vector<ReportColumn>& statistics_columns();

// The best non-reference row of a column (-1 when no row has the metric).
INTERACT2AR_API int best_row(const std::vector<ReportRow>& rows, const nlohmann::json& results, const std::string& group,
                             const ReportColumn& column);

// Two-sided Welch p-value between two rows' replications of one metric (1 when either has fewer
// than 2 replications: no evidence of a difference).
INTERACT2AR_API double difference_p(const nlohmann::json& a, const nlohmann::json& b);

// Markdown table: rows `rows`, the columns that some row has, "mean ± ci95", bold and † marks.
INTERACT2AR_API std::string markdown_table(const std::vector<ReportRow>& rows, const nlohmann::json& results, const std::string& group,
                                           const std::vector<ReportColumn>& columns);

// The findings of one group (an evaluator, or the jerk metrics), `where` naming it in sentences
// ("under the full-body evaluator").
INTERACT2AR_API std::vector<std::string> findings(const std::vector<ReportRow>& rows, const nlohmann::json& results, const std::string& group,
                                                  const std::vector<ReportColumn>& columns, const std::string& where);

}  // namespace interact2ar::evaluation
