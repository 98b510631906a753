// Lockstep: `r2r line-server` + `r2r control` reproduce `r2r run` (same scenario, controller, seed):
// the state and torque columns bit for bit (docs/fieldbus.md, "Lockstep equivalence").
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "fieldbus_test_util.hpp"
#include "r2r/fieldbus/control_service.hpp"
#include "r2r/fieldbus/line_server.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"
#include "temp_dir_test.hpp"

using namespace r2r_test::fieldbus;
namespace fb = r2r::fieldbus;

namespace {
class FieldbusLockstep : public r2r_test::TempDirTest {
 protected:
  FieldbusLockstep() : TempDirTest("fieldbus-lockstep") {}
};

/// Every state, torque, reference and time cell equal as text (shortest round-trip form: equal
/// text is the identical double).
void expect_same_trajectory(const Csv& a, const Csv& b, int n) {
  ASSERT_EQ(a.rows.size(), b.rows.size());
  std::vector<std::string> cols = {"t", "v0"};
  for (const char* p : {"T", "v", "u", "Tref", "vref"})
    for (int i = 1; i <= n; ++i) cols.push_back(p + std::to_string(i));
  for (const std::string& c : cols) {
    const int ia = a.col(c), ib = b.col(c);
    for (std::size_t r = 0; r < a.rows.size(); ++r)
      ASSERT_EQ(a.rows[r][static_cast<std::size_t>(ia)], b.rows[r][static_cast<std::size_t>(ib)]) << "column " << c << " row " << r;
  }
}
}  // namespace

TEST_F(FieldbusLockstep, MppiOverModbusReproducesRunBitForBit) {
  const std::string sc = scenario("paper-tension-step.toml");
  Child server({"line-server", "-s", sc, "--listen", "127.0.0.1:0", "--mode", "lockstep", "--seed", "11",
                "--port-file", (dir_ / "port").string(), "--log", (dir_ / "server.csv").string()},
               dir_ / "srv.out", dir_ / "srv.err");
  const int port = wait_port(dir_ / "port");
  ASSERT_GT(port, 0) << slurp(dir_ / "srv.err");
  Child control({"control", "-s", sc, "-c", "mppi", "--seed", "11", "--connect", "127.0.0.1:" + std::to_string(port),
                 "-o", (dir_ / "control.csv").string()},
                dir_ / "ctl.out", dir_ / "ctl.err");
  ASSERT_EQ(control.wait(60), 0) << slurp(dir_ / "ctl.err");
  ASSERT_EQ(server.wait(10), 0) << slurp(dir_ / "srv.err");
  Child run({"run", "-s", sc, "-c", "mppi", "--seed", "11", "-o", (dir_ / "run.csv").string()}, dir_ / "run.out",
            dir_ / "run.err");
  ASSERT_EQ(run.wait(60), 0) << slurp(dir_ / "run.err");
  const Csv a = read_csv(dir_ / "control.csv"), b = read_csv(dir_ / "run.csv");
  ASSERT_EQ(a.rows.size(), 300u);  // 3 s at 0.01 s
  expect_same_trajectory(a, b, 6);
  // The service's own columns are there, and nothing fell back.
  for (std::size_t r = 0; r < a.rows.size(); ++r) {
    EXPECT_EQ(a.rows[r][static_cast<std::size_t>(a.col("fallback"))], "0");
    EXPECT_EQ(a.rows[r][static_cast<std::size_t>(a.col("comm"))], "ok");
  }
  // The server applied every command as it came (source controller), never a safe action.
  const Csv s = read_csv(dir_ / "server.csv");
  ASSERT_EQ(s.rows.size(), 300u);
  for (std::size_t r = 0; r < s.rows.size(); ++r) ASSERT_EQ(s.rows[r][static_cast<std::size_t>(s.col("source"))], "controller");
}

TEST_F(FieldbusLockstep, LmpcInProcessMatchesRunClosedLoop) {
  r2r::io::ScenarioFile f = r2r::io::load_scenario(scenario("paper-tension-step.toml"));
  f.scenario.duration = 1.0;
  f.scenario.plant.seed = 5;
  auto ctrl = r2r::io::make_controller("lmpc", f);
  const InProcessLoop loop(f.scenario, fb::ServerMode::kLockstep, *ctrl);
  const fb::LineServer& server = loop.server;
  const fb::ControlResult& r = loop.result;
  auto ref_ctrl = r2r::io::make_controller("lmpc", f);
  const r2r::Trajectory tr = r2r::run_closed_loop(f.scenario, *ref_ctrl);
  ASSERT_TRUE(r.server_finished);
  ASSERT_EQ(r.tr.steps(), tr.steps());
  EXPECT_TRUE(r.tr.x == tr.x);  // exact equality of every double
  EXPECT_TRUE(r.tr.u == tr.u);
  EXPECT_TRUE(r.tr.x_ref == tr.x_ref);
  EXPECT_EQ(r.fallbacks, 0);
  EXPECT_EQ(server.stats().steps, 100);
}
