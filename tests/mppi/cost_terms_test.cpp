// Built-in cost terms: batched values by hand, Bryson's rule, and the declared kinds
// (CostTerm::describe) from which the fast rollout picks its fused kernel.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "mppi_test_util.hpp"
#include "r2r/cost.hpp"
#include "r2r/error.hpp"
#include "r2r/mppi.hpp"

namespace r2r {
namespace {

// A user term without a declared kind: cost = T_1.
class FirstTension final : public CostTerm {
 public:
  std::string name() const override { return "first_tension"; }
  void evaluate(const CostBatch& b, float* out) const override {
    for (int s = 0; s < b.count; ++s) out[s] = b.T(0)[s];
  }
};

TEST(CostTerms, BatchedValuesByHand) {
  // N = 2, three samples. x_ref = [10, 20, 1, 2].
  const int n = 2, stride = 16;
  std::vector<float> x(4 * stride, 0.f);
  const float T1[3] = {10.f, 13.f, 5.f}, T2[3] = {20.f, 19.f, 30.f}, v1[3] = {1.f, 1.5f, 1.f}, v2[3] = {2.f, 2.f, 0.f};
  for (int s = 0; s < 3; ++s) {
    x[0 * stride + s] = T1[s];
    x[1 * stride + s] = T2[s];
    x[2 * stride + s] = v1[s];
    x[3 * stride + s] = v2[s];
  }
  const float xr[4] = {10.f, 20.f, 1.f, 2.f};
  CostBatch b;
  b.n = n;
  b.count = 3;
  b.stride = stride;
  b.x = x.data();
  b.x_ref = xr;
  float out[16];
  Eigen::VectorXd q(4);
  q << 1.0, 2.0, 10.0, 0.5;
  QuadraticTracking(q).evaluate(b, out);
  EXPECT_FLOAT_EQ(out[0], 0.f);
  EXPECT_FLOAT_EQ(out[1], 1 * 9 + 2 * 1 + 10 * 0.25f + 0);          // 13.5
  EXPECT_FLOAT_EQ(out[2], 1 * 25 + 2 * 100 + 0 + 0.5f * 4);         // 227
  L1Tension().evaluate(b, out);
  EXPECT_FLOAT_EQ(out[1], 3 + 1);
  EXPECT_FLOAT_EQ(out[2], 5 + 10);
  TensionBand(2.0).evaluate(b, out);  // max(0, |e| - 2)
  EXPECT_FLOAT_EQ(out[0], 0.f);
  EXPECT_FLOAT_EQ(out[1], 1.f + 0.f);
  EXPECT_FLOAT_EQ(out[2], 3.f + 8.f);
  TensionBand(2.0, true).evaluate(b, out);  // spans outside +-2
  EXPECT_FLOAT_EQ(out[1], 1.f);
  EXPECT_FLOAT_EQ(out[2], 2.f);
  TensionLimits(8.0, 25.0).evaluate(b, out);  // T < 8 or T > 25
  EXPECT_FLOAT_EQ(out[0], 0.f);
  EXPECT_FLOAT_EQ(out[1], 0.f);
  EXPECT_FLOAT_EQ(out[2], 2.f);
  // Double forms agree.
  const double xd[4] = {5, 30, 1, 0}, xrd[4] = {10, 20, 1, 2};
  EXPECT_DOUBLE_EQ(QuadraticTracking(q).evaluate_reference(n, xd, xrd, nullptr, nullptr, nullptr, 1, false, 0.01), 227.0);
  EXPECT_DOUBLE_EQ(TensionLimits(8, 25).evaluate_reference(n, xd, xrd, nullptr, nullptr, nullptr, 1, false, 0.01), 2.0);
  EXPECT_DOUBLE_EQ(TensionBand(2.0).evaluate_reference(n, xd, xrd, nullptr, nullptr, nullptr, 1, false, 0.01), 11.0);
  EXPECT_DOUBLE_EQ(L1Tension().evaluate_reference(n, xd, xrd, nullptr, nullptr, nullptr, 1, false, 0.01), 15.0);
  // The default double form (via the batched float form) works for user terms.
  FirstTension ct;
  EXPECT_DOUBLE_EQ(ct.evaluate_reference(n, xd, xrd, nullptr, nullptr, nullptr, 1, false, 0.01), 5.0);
}

TEST(CostTerms, BrysonRule) {
  // Q_ii = w_i / x_max_i^2: 3e5 / 30^2 = 333.33..., 1 / 0.01^2 = 1e4.
  const Eigen::VectorXd q = bryson_q(2, 30.0, 3e5, 0.01, 1.0);
  EXPECT_NEAR(q[0], 333.3333333333, 1e-9);
  EXPECT_NEAR(q[1], 333.3333333333, 1e-9);
  EXPECT_NEAR(q[2], 1e4, 1e-8);
  EXPECT_THROW(bryson_q(Eigen::VectorXd::Ones(2), Eigen::VectorXd::Ones(3)), ConfigError);
  EXPECT_THROW(bryson_q(Eigen::VectorXd::Zero(2), Eigen::VectorXd::Ones(2)), ConfigError);
  EXPECT_THROW(TensionLimits(5.0, 5.0), ConfigError);
  EXPECT_THROW(TensionBand(-1.0), ConfigError);
}

TEST(CostTerms, BuiltInTermsDeclareTheirKind) {
  Eigen::VectorXd q(4);
  q << 1, 2, 3, 4;
  const CostTermDescription d = QuadraticTracking(q).describe();
  EXPECT_EQ(d.kind, CostTermKind::kQuadratic);
  EXPECT_EQ(d.q, (std::vector<double>{1, 2, 3, 4}));
  EXPECT_EQ(L1Tension().describe().kind, CostTermKind::kL1Tension);
  EXPECT_EQ(TensionBand(0.5).describe().kind, CostTermKind::kCustom);
  EXPECT_EQ(TensionLimits(5, 60).describe().kind, CostTermKind::kCustom);
}

// The same formula declared (fused on the avx512 backend) and undeclared (a wrapper that only
// forwards evaluate(): always the batched interface) gives the same costs and control.
class Undeclared final : public CostTerm {
 public:
  explicit Undeclared(std::shared_ptr<const CostTerm> t) : t_(std::move(t)) {}
  std::string name() const override { return "wrapped_" + t_->name(); }
  void evaluate(const CostBatch& b, float* out) const override { t_->evaluate(b, out); }

 private:
  std::shared_ptr<const CostTerm> t_;
};

TEST(CostTerms, DeclaredAndUndeclaredFormulasGiveTheSameStep) {
  const LineModel model(LineParams::paper(6));
  const ReferencePoint ref = test::eq_point(model, test::paper_tensions(), 0.01);
  Eigen::VectorXd x(12);
  x.head(6) = ref.T;
  x.tail(6) = ref.v;
  x[1] += 2.0;
  const auto refs = test::constant_reference(ref, 9);
  ControlInput in;
  in.x = &x;
  in.reference = refs;
  const Eigen::VectorXd q = bryson_q(6, 30.0, 3e5, 0.01, 1.0);
  const CostSpec declared = CostSpec::quadratic_l1(q, q[0]);
  CostSpec undeclared;
  for (const auto& e : declared.stage) undeclared.add(std::make_shared<Undeclared>(e.term), e.weight);
  MppiSettings s;
  s.samples = 600;
  MppiController a(model, 0.01, s, declared), b(model, 0.01, s, undeclared);
  const Eigen::VectorXd ua = a.step(in).u, ub = b.step(in).u;
  for (std::size_t k = 0; k < a.last_costs().size(); ++k)
    ASSERT_NEAR(a.last_costs()[k], b.last_costs()[k], 1e-5 * std::abs(b.last_costs()[k])) << k;
  EXPECT_LT((ua - ub).cwiseAbs().maxCoeff(), 1e-3);
}

}  // namespace
}  // namespace r2r
