#pragma once
// The sparse QPs of the LMPC-L1 shape that the solver tests draw (tests/qp/test_sparse_qp.cpp,
// tests/property/qp_properties_test.cpp): a diagonal Hessian, bounds, equality rows and bound
// pairs z_k >= |z_j - c| (SparseQpSolver's input), and the same problem for the dense solver.
#include <Eigen/Dense>
#include <cstddef>
#include <vector>

#include "r2r/qp.hpp"
#include "r2r/sparse_qp.hpp"
#include "util/infinity.hpp"

namespace r2r_test {

struct SparseTestProblem {
  int n = 0;
  Eigen::VectorXd h, g, beq, lb, ub, c;
  r2r::qp::SparseRowMatrix aeq;
  std::vector<r2r::qp::SparseQpSolver::Pair> pairs;
};

/// H = diag(h), the equalities as rows lA = uA = beq, each pair as two rows z_k - z_j >= -c and
/// z_k + z_j >= c.
inline r2r::qp::QpProblem dense_form(const SparseTestProblem& s) {
  using r2r::util::kInf;
  r2r::qp::QpProblem p;
  const int m = static_cast<int>(s.aeq.rows()), np = static_cast<int>(s.pairs.size());
  p.H = s.h.asDiagonal();
  p.g = s.g;
  p.lb = s.lb;
  p.ub = s.ub;
  p.A = Eigen::MatrixXd::Zero(m + 2 * np, s.n);
  p.lA.resize(m + 2 * np);
  p.uA.resize(m + 2 * np);
  p.A.topRows(m) = Eigen::MatrixXd(s.aeq);
  p.lA.head(m) = s.beq;
  p.uA.head(m) = s.beq;
  for (int q = 0; q < np; ++q) {
    const int j = s.pairs[static_cast<std::size_t>(q)].value, k = s.pairs[static_cast<std::size_t>(q)].bound;
    p.A(m + 2 * q, k) = 1.0;
    p.A(m + 2 * q, j) = -1.0;
    p.lA[m + 2 * q] = -s.c[q];
    p.uA[m + 2 * q] = kInf;
    p.A(m + 2 * q + 1, k) = 1.0;
    p.A(m + 2 * q + 1, j) = 1.0;
    p.lA[m + 2 * q + 1] = s.c[q];
    p.uA[m + 2 * q + 1] = kInf;
  }
  return p;
}

}  // namespace r2r_test
