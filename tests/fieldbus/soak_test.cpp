// Soak: three minutes of realtime MPPI over Modbus. Runs only with R2R_SOAK=1 (ctest label `soak`,
// excluded by the test presets; `ctest --preset release -L soak` runs it).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <iostream>
#include <thread>

#include "fieldbus_test_util.hpp"
#include "r2r/fieldbus/control_service.hpp"
#include "r2r/fieldbus/line_server.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"

using namespace r2r_test::fieldbus;
namespace fb = r2r::fieldbus;

TEST(FieldbusSoak, ThreeMinutesRealtimeMppi) {
  const char* on = std::getenv("R2R_SOAK");
  if (!on || std::string(on) != "1") GTEST_SKIP() << "soak test: set R2R_SOAK=1 (ctest -L soak)";
  const RealtimePaperRun run("mppi", 180.0);
  const fb::LineServer& server = run.loop.server;
  const fb::ControlResult& r = run.loop.result;
  const fb::JitterStats j = fb::period_jitter(r, run.f.scenario.dt);
  std::cout << "[ soak ] " << r.tr.steps() << " periods, jitter median " << j.median * 1e3 << " ms p99 " << j.p99 * 1e3
            << " ms max " << j.max * 1e3 << " ms, " << r.deadline_misses << " misses, " << server.stats().held_steps
            << " held, " << server.stats().safe_steps << " safe steps\n";
  long fresh = 0;
  for (const fb::ServerLogRow& row : server.log()) fresh += row.source == 'c';
  std::cout << "[ soak ] " << server.stats().watchdog_trips << " watchdog trips, " << r.reconnects << " reconnects, " << fresh
            << " / 18000 plant steps on a fresh command\n";
  // On a loaded machine the service may stall past the watchdog (a trip, then recovery): the soak
  // asserts that the loop always recovers and never sends anything unsafe, not that it never stalls.
  EXPECT_TRUE(r.server_finished);
  EXPECT_FALSE(r.gave_up);
  EXPECT_EQ(server.stats().steps, 18000);
  EXPECT_EQ(server.stats().rejected, 0);
  EXPECT_GE(fresh, 0.9 * 18000);
  EXPECT_TRUE(r.tr.u.allFinite());
  EXPECT_LE(r.tr.u.cwiseAbs().maxCoeff(), 50.0);
  EXPECT_TRUE(r.tr.x.allFinite());
}
