// Realtime mode for 10 s on this machine: period jitter and deadline statistics, reported.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <iostream>
#include <thread>

#include "fieldbus_test_util.hpp"
#include "r2r/fieldbus/control_service.hpp"
#include "r2r/fieldbus/line_server.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"

using namespace r2r_test::fieldbus;
namespace fb = r2r::fieldbus;

namespace {
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}
}  // namespace

TEST(FieldbusRealtime, TenSecondsOfLmpcWithJitterAndDeadlineStatistics) {
  const RealtimePaperRun run("lmpc", 10.0);
  const fb::LineServer& server = run.loop.server;
  const fb::ControlResult& r = run.loop.result;
  const double dt = run.f.scenario.dt;
  const fb::JitterStats j = fb::period_jitter(r, dt);
  std::vector<double> late, compute;
  long from_controller = 0;
  for (const fb::ServerLogRow& row : server.log()) {
    late.push_back(row.late_s);
    from_controller += row.source == 'c';
  }
  for (double c : r.tr.compute_time_s) compute.push_back(c);
  const double n = static_cast<double>(server.log().size());
  std::cout << "[ realtime ] 10 s of lmpc at dt = 10 ms: " << r.tr.steps() << " periods; client period jitter |cycle - dt| median "
            << j.median * 1e3 << " ms, p99 " << j.p99 * 1e3 << " ms, max " << j.max * 1e3 << " ms; server tick lateness median "
            << quantile(late, 0.5) * 1e3 << " ms, p99 " << quantile(late, 0.99) * 1e3 << " ms, max " << quantile(late, 1.0) * 1e3
            << " ms; controller step median " << quantile(compute, 0.5) * 1e3 << " ms, p99 " << quantile(compute, 0.99) * 1e3
            << " ms; " << r.deadline_misses << " deadline misses, " << r.fallbacks << " fallbacks, " << r.skipped_steps
            << " skipped steps; " << from_controller << " / " << n << " plant steps on a fresh command\n";
  RecordProperty("jitter_median_ms", std::to_string(j.median * 1e3));
  RecordProperty("jitter_p99_ms", std::to_string(j.p99 * 1e3));
  RecordProperty("deadline_misses", std::to_string(r.deadline_misses));
  EXPECT_TRUE(r.server_finished);
  EXPECT_EQ(server.stats().steps, 1000);
  EXPECT_EQ(server.stats().rejected, 0);
  EXPECT_GE(r.tr.steps(), 900);
  EXPECT_GE(static_cast<double>(from_controller), 0.9 * n);  // the loop kept up (loose: a shared CI machine)
  EXPECT_LT(j.median, 0.5 * dt);
  EXPECT_LT(quantile(late, 0.5), 0.5 * dt);
  EXPECT_TRUE(r.tr.u.allFinite());
  EXPECT_LE(r.tr.u.cwiseAbs().maxCoeff(), 50.0);
}
