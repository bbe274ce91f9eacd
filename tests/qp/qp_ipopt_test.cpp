// Cross-check against Ipopt (an interior-point NLP solver, so an independent algorithm) on
// random QPs: same x, objective and multipliers.
#include <gtest/gtest.h>

#ifdef TUBEMPC_HAVE_IPOPT
// pkg-config's -DHAVE_CSTDDEF does not reach this target (Ipopt is a PRIVATE dependency of
// the library); Ipopt's headers need it.
#ifndef HAVE_CSTDDEF
#define HAVE_CSTDDEF
#endif
#include <coin/IpIpoptApplication.hpp>
#include <coin/IpTNLP.hpp>

#include "qp/random_qp.hpp"
#include "tubempc/qp/qp_solver.hpp"

using namespace tubempc;
using namespace tubempc::qptest;

namespace {

using Ipopt::Index;
using Ipopt::Number;

// The QP as an Ipopt TNLP: dense Jacobian A, dense lower triangle of H.
class QpTnlp : public Ipopt::TNLP {
 public:
  explicit QpTnlp(const DenseQp& qp)
      : qp_(qp),
        H_(qp.H.selfadjointView<Eigen::Upper>()),
        x(qp.nv()),
        zL(qp.nv()),
        zU(qp.nv()),
        lambda(qp.nc()) {}

  bool get_nlp_info(Index& n, Index& m, Index& nnzJ, Index& nnzH, IndexStyleEnum& style) override {
    n = qp_.nv();
    m = qp_.nc();
    nnzJ = n * m;
    nnzH = n * (n + 1) / 2;
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Index n, Number* xl, Number* xu, Index m, Number* gl, Number* gu) override {
    auto clip = [](double v) { return std::isfinite(v) ? v : (v > 0 ? 1e20 : -1e20); };
    for (Index i = 0; i < n; ++i) xl[i] = clip(qp_.lb(i)), xu[i] = clip(qp_.ub(i));
    for (Index j = 0; j < m; ++j) gl[j] = clip(qp_.lbA(j)), gu[j] = clip(qp_.ubA(j));
    return true;
  }
  bool get_starting_point(Index n, bool, Number* x0, bool, Number*, Number*, Index, bool,
                          Number*) override {
    for (Index i = 0; i < n; ++i) x0[i] = 0.0;
    return true;
  }
  bool eval_f(Index n, const Number* xp, bool, Number& f) override {
    const Eigen::Map<const VecX> xv(xp, n);
    f = 0.5 * xv.dot(H_ * xv) + qp_.g.dot(xv);
    return true;
  }
  bool eval_grad_f(Index n, const Number* xp, bool, Number* gr) override {
    const Eigen::Map<const VecX> xv(xp, n);
    Eigen::Map<VecX>(gr, n) = H_ * xv + qp_.g;
    return true;
  }
  bool eval_g(Index n, const Number* xp, bool, Index m, Number* gv) override {
    Eigen::Map<VecX>(gv, m) = qp_.A * Eigen::Map<const VecX>(xp, n);
    return true;
  }
  bool eval_jac_g(Index n, const Number*, bool, Index m, Index, Index* iRow, Index* jCol,
                  Number* values) override {
    Index k = 0;
    for (Index j = 0; j < m; ++j)
      for (Index i = 0; i < n; ++i, ++k) {
        if (values)
          values[k] = qp_.A(j, i);
        else
          iRow[k] = j, jCol[k] = i;
      }
    return true;
  }
  bool eval_h(Index n, const Number*, bool, Number objFactor, Index, const Number*, bool, Index,
              Index* iRow, Index* jCol, Number* values) override {
    Index k = 0;
    for (Index r = 0; r < n; ++r)
      for (Index c = 0; c <= r; ++c, ++k) {
        if (values)
          values[k] = objFactor * H_(r, c);
        else
          iRow[k] = r, jCol[k] = c;
      }
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn st, Index n, const Number* xp, const Number* zl,
                         const Number* zu, Index m, const Number*, const Number* lam, Number f,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    status = st;
    x = Eigen::Map<const VecX>(xp, n);
    zL = Eigen::Map<const VecX>(zl, n);
    zU = Eigen::Map<const VecX>(zu, n);
    lambda = Eigen::Map<const VecX>(lam, m);
    obj = f;
  }

  const DenseQp& qp_;
  MatXX H_;
  Ipopt::SolverReturn status = Ipopt::INTERNAL_ERROR;
  VecX x, zL, zU, lambda;
  double obj = 0;
};

}  // namespace

TEST(DenseQpIpopt, AgreesWithIpoptOnRandomQps) {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetNumericValue("tol", 1e-11);
  app->Options()->SetNumericValue("bound_relax_factor", 0.0);
  app->Options()->SetIntegerValue("print_level", 0);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetStringValue("hessian_constant", "yes");
  app->Options()->SetStringValue("jac_c_constant", "yes");
  app->Options()->SetStringValue("jac_d_constant", "yes");
  app->Options()->SetIntegerValue("max_iter", 500);
  ASSERT_EQ(app->Initialize(), Ipopt::Solve_Succeeded);

  struct Case {
    int nv, nc, count;
  };
  int compared = 0;
  double worstX = 0, worstF = 0, worstY = 0;
  for (const Case c : {Case{4, 6, 8}, Case{18, 40, 10}, Case{40, 80, 6}, Case{105, 200, 4}}) {
    DenseQpSolver solver(c.nv, c.nc);
    QpSolution sol(c.nv, c.nc);
    for (int s = 0; s < c.count; ++s) {
      RandomQpSpec sp;
      sp.nv = c.nv;
      sp.nc = c.nc;
      sp.cond = std::pow(10.0, s % 4);
      sp.eqFraction = 0.1;
      sp.weakFraction = 0.0;  // strict complementarity: multipliers are unique
      const PlantedQp P = randomFeasibleQp(sp, 4242 + 13 * c.nv + s);
      ASSERT_EQ(solver.solve(P.qp, sol), QpStatus::Optimal);
      Ipopt::SmartPtr<QpTnlp> nlp = new QpTnlp(P.qp);
      const Ipopt::ApplicationReturnStatus ist = app->OptimizeTNLP(nlp);
      ASSERT_TRUE(ist == Ipopt::Solve_Succeeded || ist == Ipopt::Solved_To_Acceptable_Level)
          << c.nv << "x" << c.nc << " #" << s << " ipopt status " << ist;
      const double xs = 1 + nlp->x.lpNorm<Eigen::Infinity>();
      const double dx = (sol.x - nlp->x).lpNorm<Eigen::Infinity>() / xs;
      const double fq = objective(P.qp, sol.x);
      const double df = std::abs(fq - nlp->obj) / (1 + std::abs(nlp->obj));
      // Ipopt: grad f + A^T lambda - zL + zU = 0, i.e. our y with yBound = zU - zL.
      // Ipopt 3.11 removes fixed variables (lb == ub) and reports zero bound multipliers
      // for them; recover theirs from stationarity at Ipopt's own point.
      VecX yb = nlp->zU - nlp->zL;
      const VecX gradL = nlp->H_ * nlp->x + P.qp.g + P.qp.A.transpose() * nlp->lambda;
      for (int i = 0; i < c.nv; ++i)
        if (P.qp.lb(i) == P.qp.ub(i)) yb(i) = -gradL(i);
      const double ys = 1 + std::max(sol.yBound.lpNorm<Eigen::Infinity>(),
                                     c.nc ? sol.yConstr.lpNorm<Eigen::Infinity>() : 0.0);
      const double dy = std::max((sol.yBound - yb).lpNorm<Eigen::Infinity>(),
                                 (sol.yConstr - nlp->lambda).lpNorm<Eigen::Infinity>()) /
                        ys;
      EXPECT_LT(dx, 1e-6) << c.nv << "x" << c.nc << " #" << s;
      EXPECT_LT(df, 1e-8) << c.nv << "x" << c.nc << " #" << s;
      EXPECT_LT(dy, 1e-5) << c.nv << "x" << c.nc << " #" << s;
      EXPECT_LE(fq, nlp->obj + 1e-9 * (1 + std::abs(nlp->obj)));  // never worse than Ipopt
      worstX = std::max(worstX, dx), worstF = std::max(worstF, df), worstY = std::max(worstY, dy);
      ++compared;
    }
  }
  std::printf("[ info ] %d QPs vs Ipopt: max rel diff x %.1e, f %.1e, y %.1e\n", compared, worstX,
              worstF, worstY);
  EXPECT_GE(compared, 20);
}

#else
TEST(DenseQpIpopt, AgreesWithIpoptOnRandomQps) { GTEST_SKIP() << "built without Ipopt"; }
#endif
