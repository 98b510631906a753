// The CPU ISA paths of the fast MPPI (MppiSettings::isa, src/core/mppi/backend.hpp): both built
// into one library where the compiler flags allow AVX-512, selected at run time, agreeing with each
// other to float rounding; a path that cannot run here is refused naming mppi.isa.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "mppi/backend.hpp"
#include "mppi/workspace.hpp"
#include "mppi_test_util.hpp"
#include "r2r/build_info.hpp"
#include "r2r/cost.hpp"
#include "r2r/error.hpp"
#include "r2r/mppi.hpp"

namespace r2r {
namespace {

MppiSettings small_settings(MppiIsa isa) {
  MppiSettings s;
  s.samples = 512;
  s.horizon = 5;  // H = 6
  s.seed = 3;
  s.isa = isa;
  return s;
}

TEST(MppiIsa, PortableIsAlwaysBuiltAndAutoResolvesToABuiltPath) {
  EXPECT_NE(mppi_isas_built().find("portable"), std::string::npos) << mppi_isas_built();
  EXPECT_TRUE(mppi_isa_available(MppiIsa::kPortable));
  EXPECT_STREQ(mppi_resolve_isa(MppiIsa::kPortable), "portable");
  EXPECT_STREQ(mppi_resolve_isa(MppiIsa::kAuto), mppi_backend());
  EXPECT_NE(mppi_isas_built().find(mppi_backend()), std::string::npos);
  // Unforced (no R2R_TEST_MPPI_ISA), auto is avx512 exactly where it can run.
  const char* forced = std::getenv("R2R_TEST_MPPI_ISA");
  if (forced == nullptr || *forced == '\0') {
    EXPECT_STREQ(mppi_backend(), mppi_detail::avx512_built() && mppi_detail::avx512_supported_by_cpu() ? "avx512" : "portable");
  }
  EXPECT_EQ(build_info().mppi_isas, mppi_isas_built());
  EXPECT_NE(build_info_line().find(std::string("MPPI backend ") + mppi_backend() + " of " + mppi_isas_built()),
            std::string::npos)
      << build_info_line();
}

TEST(MppiIsa, TheWorkspaceRunsTheRequestedPath) {
  const LineModel model{LineParams::paper(2)};
  const CostSpec cost = CostSpec::quadratic(Eigen::VectorXd::Ones(4));
  const mppi_detail::Workspace p(model, 0.01, small_settings(MppiIsa::kPortable), cost);
  EXPECT_STREQ(p.backend->name, "portable");
  const mppi_detail::Workspace a(model, 0.01, small_settings(MppiIsa::kAuto), cost);
  EXPECT_STREQ(a.backend->name, mppi_backend());
  if (mppi_isa_available(MppiIsa::kAvx512)) {
    const mppi_detail::Workspace v(model, 0.01, small_settings(MppiIsa::kAvx512), cost);
    EXPECT_STREQ(v.backend->name, "avx512");
  }
}

TEST(MppiIsa, UnavailablePathIsRefusedNamingTheKey) {
  if (mppi_isa_available(MppiIsa::kAvx512)) GTEST_SKIP() << "this build and CPU run avx512";
  try {
    small_settings(MppiIsa::kAvx512).validate(2);
    FAIL() << "isa = avx512 accepted without the path";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("mppi.isa = \"avx512\""), std::string::npos) << e.what();
  }
}

// The same problem on both paths: the same noise and algorithm, so the costs and the torque agree
// to float rounding (they need not be bit-identical: fused vs generic rollout, vector vs loop math).
TEST(MppiIsa, BothPathsAgreeToFloatRounding) {
  if (!mppi_isa_available(MppiIsa::kAvx512)) GTEST_SKIP() << "only the portable path is built or runs here";
  const LineModel model{LineParams::paper(6)};
  const ReferencePoint ref = test::eq_point(model, test::paper_tensions(), 0.01);
  Eigen::VectorXd x(12);
  x.head(6) = ref.T;
  x.tail(6) = ref.v;
  x[2] += 3.0;
  const CostSpec cost = CostSpec::quadratic(bryson_q(6, 30.0, 3e5, 0.01, 1.0));
  MppiController avx(model, 0.01, small_settings(MppiIsa::kAvx512), cost);
  MppiController portable(model, 0.01, small_settings(MppiIsa::kPortable), cost);
  const std::vector<ReferencePoint> refs = test::constant_reference(ref, 6);  // in.reference views it
  ControlInput in;
  in.x = &x;
  in.reference = refs;
  const Eigen::VectorXd ua = avx.step(in).u;
  const Eigen::VectorXd up = portable.step(in).u;
  ASSERT_EQ(avx.last_diagnostics().status, ControlStatus::kOk);
  ASSERT_EQ(portable.last_diagnostics().status, ControlStatus::kOk);
  const auto sa = avx.last_costs();
  const auto sp = portable.last_costs();
  ASSERT_EQ(sa.size(), sp.size());
  for (std::size_t k = 0; k < sa.size(); ++k) ASSERT_NEAR(sa[k], sp[k], 1e-4 * std::abs(sp[k]) + 1e-4) << k;
  for (int r = 0; r < 6; ++r) {
    EXPECT_TRUE(std::isfinite(ua[r]));
    EXPECT_NEAR(ua[r], up[r], 2e-3 * (1.0 + std::abs(up[r]))) << r;
  }
}

}  // namespace
}  // namespace r2r
