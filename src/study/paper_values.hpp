#pragma once
// The paper's published numbers (Tables 3 and 4, and the averages quoted in sections 5.2, 5.3 and 6),
// printed next to the reproduction.
#include <array>
#include <string>

namespace r2r::study {

struct PaperRow {
  const char* controller;  ///< our label: "lmpc", "mppi", "mppi_l1"
  std::array<double, 6> convergence_time_s;
  std::array<double, 6> max_deviation_pct;
};

struct PaperTable {
  const char* scenario;
  const char* title;
  std::array<PaperRow, 3> rows;
  // Averages quoted in the text: LMPC and MPPI-with-L1.
  double lmpc_avg_conv, lmpc_avg_dev, l1_avg_conv, l1_avg_dev;
};

inline const std::array<PaperTable, 2>& paper_tables() {
  static const std::array<PaperTable, 2> t = {{
      {"paper-tension-step", "Table 3: tension control (web 3 set-point 20 N -> 44 N)",
       {{{"lmpc", {0.65, 0.77, 0.61, 0.54, 0.50, 0.31}, {12.7, 14.3, 0.41, 11.8, 8.04, 2.59}},
         {"mppi", {0.82, 0.95, 0.90, 0.95, 0.55, 0.26}, {11.4, 13.5, 0.80, 11.1, 9.38, 3.22}},
         {"mppi_l1", {0.33, 0.29, 0.27, 0.21, 0.0, 0.0}, {9.18, 11.0, 0.18, 6.63, 0.75, 0.53}}}},
       0.56, 8.30, 0.18, 4.71},
      {"paper-speed-up", "Table 4: speed-up (v0 0.01 -> 0.10 m/s)",
       {{{"lmpc", {0.81, 1.00, 0.74, 0.63, 0.34, 0.42}, {25.1, 12.1, 6.97, 5.37, 3.33, 2.37}},
         {"mppi", {1.21, 1.32, 0.99, 1.10, 0.60, 0.27}, {25.5, 11.7, 9.53, 4.60, 4.40, 2.50}},
         {"mppi_l1", {0.31, 0.30, 0.0, 0.0, 0.0, 0.0}, {25.5, 7.87, 0.63, 0.50, 0.67, 0.90}}}},
       0.66, 9.20, 0.10, 6.01},
  }};
  return t;
}

}  // namespace r2r::study
