#pragma once
// Ipopt as an independent oracle for the dense QP solver: solves
//   min 1/2 z'Hz + g'z  s.t.  lb <= z <= ub, lA <= A z <= uA
// with an interior-point method (a completely different algorithm and code base).
// Only compiled when R2R_HAVE_IPOPT is defined.
#ifdef R2R_HAVE_IPOPT
#include <coin/IpIpoptApplication.hpp>
#include <coin/IpTNLP.hpp>

#include <Eigen/Dense>
#include <cmath>

#include "r2r/qp.hpp"

namespace r2r::test {

struct IpoptQpResult {
  bool solved = false;      ///< Ipopt reported Solve_Succeeded (or Solved_To_Acceptable_Level)
  bool infeasible = false;  ///< Ipopt reported Infeasible_Problem_Detected
  int status = 0;           ///< Ipopt's ApplicationReturnStatus
  Eigen::VectorXd x;
  double objective = 0.0;
};

class QpTnlp final : public Ipopt::TNLP {
 public:
  explicit QpTnlp(const qp::QpProblem& p) : p_(p) {}
  IpoptQpResult result;

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = static_cast<Ipopt::Index>(p_.g.size());
    m = static_cast<Ipopt::Index>(p_.A.rows());
    nnz_jac = n * m;
    nnz_h = n * (n + 1) / 2;
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* xl, Ipopt::Number* xu, Ipopt::Index m,
                       Ipopt::Number* gl, Ipopt::Number* gu) override {
    for (Ipopt::Index i = 0; i < n; ++i) {
      xl[i] = big(p_.lb(i));
      xu[i] = big(p_.ub(i));
    }
    for (Ipopt::Index j = 0; j < m; ++j) {
      gl[j] = big(p_.lA(j));
      gu[j] = big(p_.uA(j));
    }
    return true;
  }
  bool get_starting_point(Ipopt::Index n, bool, Ipopt::Number* x, bool, Ipopt::Number*, Ipopt::Number*,
                          Ipopt::Index, bool, Ipopt::Number*) override {
    for (Ipopt::Index i = 0; i < n; ++i) x[i] = 0.0;
    return true;
  }
  bool eval_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number& f) override {
    Eigen::Map<const Eigen::VectorXd> z(x, n);
    f = 0.5 * z.dot(p_.H * z) + p_.g.dot(z);
    return true;
  }
  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number* gf) override {
    Eigen::Map<const Eigen::VectorXd> z(x, n);
    Eigen::Map<Eigen::VectorXd>(gf, n) = p_.H * z + p_.g;
    return true;
  }
  bool eval_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index m, Ipopt::Number* g) override {
    Eigen::Map<const Eigen::VectorXd> z(x, n);
    if (m > 0) Eigen::Map<Eigen::VectorXd>(g, m) = p_.A * z;
    return true;
  }
  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number*, bool, Ipopt::Index m, Ipopt::Index,
                  Ipopt::Index* iRow, Ipopt::Index* jCol, Ipopt::Number* values) override {
    Ipopt::Index k = 0;
    for (Ipopt::Index j = 0; j < m; ++j)
      for (Ipopt::Index i = 0; i < n; ++i, ++k) {
        if (values == nullptr) {
          iRow[k] = j;
          jCol[k] = i;
        } else {
          values[k] = p_.A(j, i);
        }
      }
    return true;
  }
  bool eval_h(Ipopt::Index n, const Ipopt::Number*, bool, Ipopt::Number obj_factor, Ipopt::Index,
              const Ipopt::Number*, bool, Ipopt::Index, Ipopt::Index* iRow, Ipopt::Index* jCol,
              Ipopt::Number* values) override {
    Ipopt::Index k = 0;
    for (Ipopt::Index i = 0; i < n; ++i)
      for (Ipopt::Index j = 0; j <= i; ++j, ++k) {
        if (values == nullptr) {
          iRow[k] = i;
          jCol[k] = j;
        } else {
          values[k] = obj_factor * p_.H(i, j);
        }
      }
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Ipopt::Index n, const Ipopt::Number* x, const Ipopt::Number*,
                         const Ipopt::Number*, Ipopt::Index, const Ipopt::Number*, const Ipopt::Number*,
                         Ipopt::Number obj, const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    result.x = Eigen::Map<const Eigen::VectorXd>(x, n);
    result.objective = obj;
  }

 private:
  static double big(double v) { return std::isinf(v) ? (v > 0 ? 1e20 : -1e20) : v; }
  const qp::QpProblem& p_;
};

inline IpoptQpResult solve_with_ipopt(const qp::QpProblem& p) {
  Ipopt::SmartPtr<QpTnlp> nlp = new QpTnlp(p);
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", 0);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetNumericValue("tol", 1e-11);
  app->Options()->SetNumericValue("constr_viol_tol", 1e-10);
  app->Options()->SetNumericValue("bound_relax_factor", 0.0);
  app->Options()->SetStringValue("mu_strategy", "adaptive");
  app->Options()->SetStringValue("hessian_constant", "yes");
  app->Options()->SetStringValue("jac_c_constant", "yes");
  app->Options()->SetStringValue("jac_d_constant", "yes");
  app->Options()->SetIntegerValue("max_iter", 3000);
  IpoptQpResult r;
  if (app->Initialize() != Ipopt::Solve_Succeeded) return r;
  const Ipopt::ApplicationReturnStatus st = app->OptimizeTNLP(Ipopt::GetRawPtr(nlp));
  r = nlp->result;
  r.status = static_cast<int>(st);
  r.solved = st == Ipopt::Solve_Succeeded || st == Ipopt::Solved_To_Acceptable_Level;
  r.infeasible = st == Ipopt::Infeasible_Problem_Detected;
  return r;
}

}  // namespace r2r::test
#endif  // R2R_HAVE_IPOPT
