// Tables and findings (evaluation/report.h): bold marks the best row, † the rows whose difference
// to it is not significant, and every finding carries the numbers it rests on.
#include <gtest/gtest.h>

#include "interact2ar/evaluation/metrics.h"
#include "interact2ar/evaluation/report.h"

namespace interact2ar::evaluation {
namespace {

nlohmann::json metric(const std::vector<double>& values) { return confidence_interval(values).to_json(); }

// Rows: ground truth, A (FID about 1.0), B (1.05, overlapping A), C (3.0, far off).
nlohmann::json results() {
  nlohmann::json r;
  r["GT"]["full"]["fid"] = metric({0.10, 0.12, 0.11, 0.09});
  r["A"]["full"]["fid"] = metric({1.00, 1.10, 0.90, 1.00});
  r["B"]["full"]["fid"] = metric({1.05, 1.20, 0.95, 1.00});
  r["C"]["full"]["fid"] = metric({3.00, 3.10, 2.90, 3.05});
  return r;
}

const std::vector<ReportRow> kRows = {{"GT", true}, {"A", false}, {"B", false}, {"C", false}};

ReportColumn fid_column() { return {"fid", "FID ↓", "low", 3, "FID"}; }

std::string line_of(const std::string& md, const std::string& row) {
  const size_t at = md.find("| " + row + " |");
  return md.substr(at, md.find('\n', at) - at);
}

TEST(Report, BoldIsTheBestAndDaggerMarksWhatIsNotSignificantlyWorse) {
  const std::string md = markdown_table(kRows, results(), "full", {fid_column()});
  EXPECT_NE(line_of(md, "A").find("**1.000 ±"), std::string::npos) << md;
  EXPECT_NE(line_of(md, "B").find("†"), std::string::npos) << md;   // overlaps A: Welch p > 0.05
  EXPECT_EQ(line_of(md, "C").find("†"), std::string::npos) << md;   // far worse: significant
  EXPECT_EQ(line_of(md, "GT").find("**"), std::string::npos) << md;  // the reference is never bold
  EXPECT_EQ(best_row(kRows, results(), "full", fid_column()), 1);
  EXPECT_GT(difference_p(results()["A"]["full"]["fid"], results()["B"]["full"]["fid"]), kSignificance);
  EXPECT_LT(difference_p(results()["A"]["full"]["fid"], results()["C"]["full"]["fid"]), kSignificance);
}

TEST(Report, FindingsCarryTheirNumbersAndVerdicts) {
  const std::vector<std::string> f = findings(kRows, results(), "full", {fid_column()}, "Under evaluator full");
  ASSERT_EQ(f.size(), 4u);  // the best, then A, B, C
  EXPECT_EQ(f[0].rfind("- Under evaluator full, the best FID is A's, 1.000 ±", 0), 0u) << f[0];
  EXPECT_NE(f[0].find("the ground truth's is 0.105 ±"), std::string::npos) << f[0];
  EXPECT_NE(f[2].find("B: FID 1.050"), std::string::npos) << f[2];
  EXPECT_NE(f[2].find("1.05× A's 1.000, not significant (Welch p = "), std::string::npos) << f[2];
  EXPECT_NE(f[3].find("3.01× A's 1.000, significant (Welch p"), std::string::npos) << f[3];
  EXPECT_NE(f[3].find("against the ground truth's 0.105, significant"), std::string::npos) << f[3];
  // Diversity is best closest to the reference, not highest.
  nlohmann::json r;
  r["GT"]["full"]["diversity"] = metric({5.0, 5.1});
  r["A"]["full"]["diversity"] = metric({9.0, 9.1});
  r["B"]["full"]["diversity"] = metric({4.8, 4.9});
  EXPECT_EQ(best_row({{"GT", true}, {"A", false}, {"B", false}}, r, "full", {"diversity", "Div", "reference", 3, "Diversity"}), 2);
}

}  // namespace
}  // namespace interact2ar::evaluation
