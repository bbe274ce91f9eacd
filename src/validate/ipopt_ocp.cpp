// The single-shooting NLP of ipopt_ocp.hpp and its Ipopt TNLP.
#include "tubempc/validate/ipopt_ocp.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <utility>

#include "tubempc/integrator/rk4_sensitivity.hpp"

#ifdef TUBEMPC_HAVE_IPOPT
#ifndef HAVE_CSTDDEF
#define HAVE_CSTDDEF
#endif
#include <coin/IpIpoptApplication.hpp>
#include <coin/IpSolveStatistics.hpp>
#include <coin/IpTNLP.hpp>
#endif

namespace tubempc {

// ------------------------------------------------------------------------------------------
// ShootingNlp

ShootingNlp::ShootingNlp(OcpProblemView view, const VecX& xm)
    : v_(std::move(view)),
      d_(v_.dims),
      x0_(VecX::Zero(d_.nx)),
      nU_(d_.N * d_.nu),
      nc_(d_.N * (d_.steps + 1) * d_.nh + d_.nhT),
      node_(d_.nx, d_.nu, d_.nr, d_.nh),
      term_(d_.nx, d_.nu, d_.nrT, d_.nhT) {
  v_.embed(xm, x0_);
}

int ShootingNlp::rowDependence(int r) const {
  const int pathRows = nc_ - d_.nhT;
  if (r >= pathRows) return nU_;
  const int k = r / ((d_.steps + 1) * d_.nh);
  return (k + 1) * d_.nu;
}

void ShootingNlp::variableBounds(VecX& lo, VecX& hi) const {
  lo.resize(nU_);
  hi.resize(nU_);
  for (int k = 0; k < d_.N; ++k) {
    lo.segment(k * d_.nu, d_.nu) = v_.ulo(k);
    hi.segment(k * d_.nu, d_.nu) = v_.uhi(k);
  }
}

VecX ShootingNlp::stack(const std::vector<VecX>& u) {
  int n = 0;
  for (const auto& v : u) n += static_cast<int>(v.size());
  VecX U(n);
  n = 0;
  for (const auto& v : u) {
    U.segment(n, v.size()) = v;
    n += static_cast<int>(v.size());
  }
  return U;
}

std::vector<VecX> ShootingNlp::unstack(const VecX& U) const {
  std::vector<VecX> u(d_.N);
  for (int k = 0; k < d_.N; ++k) u[k] = U.segment(k * d_.nu, d_.nu);
  return u;
}

bool ShootingNlp::evaluate(const VecX& U, double* f, VecX* grad, VecX* g, MatXX* jac, VecX* glo,
                           VecX* ghi) {
  const int N = d_.N, S = d_.steps, nx = d_.nx, nu = d_.nu, nh = d_.nh;
  const double h = d_.h();
  if (U.size() != nU_ || !U.allFinite()) return false;
  const bool sens = grad || jac;
  auto dyn = [this](const VecX& x, const VecX& u, VecX& xd, MatXX* J) {
    return v_.dynamics(x, u, xd, J);
  };
  Rk4Sensitivity rk(nx, nu);
  VecX x = x0_, u(nu), gz(nx + nu), ru(d_.nru);
  MatXX Sk(nx, nx + nu), Jru(d_.nru, nu);
  // dX = d x_k / dU (columns of u_0..u_{k-1} only), dXs = d x_ks / dU.
  MatXX dX = MatXX::Zero(nx, nU_), dXs = MatXX::Zero(nx, nU_);
  double cost = 0;
  if (grad) grad->setZero(nU_);
  if (g) g->setZero(nc_);
  if (jac) jac->setZero(nc_, nU_);
  if (glo) glo->setZero(nc_);
  if (ghi) ghi->setZero(nc_);
  if (!v_.stateValid(x)) return false;

  for (int k = 0; k < N; ++k) {
    u = U.segment(k * nu, nu);
    Sk.setZero();
    Sk.leftCols(nx).setIdentity();
    for (int s = 0; s <= S; ++s) {
      if (s > 0) {
        const bool ok = sens ? rk.step(dyn, x, Sk, u, h) : rk.step(dyn, x, u, h);
        if (!ok || !x.allFinite() || !v_.stateValid(x)) return false;
      }
      if (sens) {
        // d x_ks / dU = S_x d x_k / dU + [0 .. S_u (column block k) .. 0]
        dXs.setZero();
        if (k > 0) dXs.leftCols(k * nu).noalias() = Sk.leftCols(nx) * dX.leftCols(k * nu);
        dXs.middleCols(k * nu, nu) = Sk.rightCols(nu);
      }
      if (!v_.node(k, s, x, u, node_, sens)) return false;
      if (s < S) {
        cost += h * (0.5 * node_.r.squaredNorm() + node_.c);
        if (grad) {
          gz = node_.g;
          if (d_.nr > 0) gz.noalias() += node_.Jr.transpose() * node_.r;
          gz *= h;
          grad->noalias() += dXs.transpose() * gz.head(nx);
          grad->segment(k * nu, nu) += gz.tail(nu);
        }
      }
      if (nh > 0) {
        const int r0 = row(k, s);
        if (g) g->segment(r0, nh) = node_.h;
        if (glo) glo->segment(r0, nh) = node_.hlo;
        if (ghi) ghi->segment(r0, nh) = node_.hhi;
        if (jac) {
          auto Jb = jac->middleRows(r0, nh);
          Jb.noalias() = node_.Jh.leftCols(nx) * dXs;
          Jb.middleCols(k * nu, nu) += node_.Jh.rightCols(nu);
        }
      }
    }
    if (sens) dX = dXs;
    if (d_.nru > 0) {
      if (!v_.controlResidual(k, u, ru, Jru)) return false;
      cost += 0.5 * ru.squaredNorm();
      if (grad) grad->segment(k * nu, nu).noalias() += Jru.transpose() * ru;
    }
  }
  // Terminal node x_N (dX = d x_N / dU).
  if (!v_.terminal(x, term_, sens)) return false;
  cost += term_.c;
  if (d_.nrT > 0) cost += 0.5 * term_.r.squaredNorm();
  if (grad) {
    gz = term_.g;
    if (d_.nrT > 0) gz.noalias() += term_.Jr.transpose() * term_.r;
    grad->noalias() += dX.transpose() * gz.head(nx);
  }
  if (d_.nhT > 0) {
    const int r0 = nc_ - d_.nhT;
    if (g) g->segment(r0, d_.nhT) = term_.h;
    if (glo) glo->segment(r0, d_.nhT) = term_.hlo;
    if (ghi) ghi->segment(r0, d_.nhT) = term_.hhi;
    if (jac) jac->middleRows(r0, d_.nhT).noalias() = term_.Jh.leftCols(nx) * dX;
  }
  if (f) *f = cost;
  if (!std::isfinite(cost)) return false;
  if (g && !g->allFinite()) return false;
  if (grad && !grad->allFinite()) return false;
  if (jac && !jac->allFinite()) return false;
  return true;
}

double ShootingNlp::maxViolation(const VecX& U) {
  VecX g, glo, ghi, lo, hi;
  if (!evaluate(U, nullptr, nullptr, &g, nullptr, &glo, &ghi))
    return std::numeric_limits<double>::quiet_NaN();
  variableBounds(lo, hi);
  double v = 0;
  for (int i = 0; i < nc_; ++i) v = std::max({v, glo(i) - g(i), g(i) - ghi(i)});
  for (int i = 0; i < nU_; ++i) v = std::max({v, lo(i) - U(i), U(i) - hi(i)});
  return v;
}

bool ShootingNlp::nodes(const VecX& U, std::vector<VecX>& xs) {
  if (U.size() != nU_) return false;
  auto dyn = [this](const VecX& x, const VecX& u, VecX& xd, MatXX* J) {
    return v_.dynamics(x, u, xd, J);
  };
  Rk4Sensitivity rk(d_.nx, d_.nu);
  xs.assign(d_.N + 1, x0_);
  VecX x = x0_;
  for (int k = 0; k < d_.N; ++k) {
    const VecX u = U.segment(k * d_.nu, d_.nu);
    for (int s = 0; s < d_.steps; ++s)
      if (!rk.step(dyn, x, u, d_.h())) return false;
    xs[k + 1] = x;
  }
  return true;
}

// ------------------------------------------------------------------------------------------
// Ipopt

#ifdef TUBEMPC_HAVE_IPOPT
namespace {

using Ipopt::Index;
using Ipopt::Number;

const char* returnStatusName(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Solve_Succeeded:
      return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level:
      return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected:
      return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small:
      return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates:
      return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop:
      return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found:
      return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded:
      return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed:
      return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation:
      return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded:
      return "Maximum_CpuTime_Exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom:
      return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Problem_Definition:
      return "Invalid_Problem_Definition";
    case Ipopt::Invalid_Option:
      return "Invalid_Option";
    case Ipopt::Invalid_Number_Detected:
      return "Invalid_Number_Detected";
    case Ipopt::Unrecoverable_Exception:
      return "Unrecoverable_Exception";
    case Ipopt::NonIpopt_Exception_Thrown:
      return "NonIpopt_Exception_Thrown";
    case Ipopt::Insufficient_Memory:
      return "Insufficient_Memory";
    case Ipopt::Internal_Error:
      return "Internal_Error";
  }
  return "unknown";
}

// Ipopt treats |bound| >= 1e19 as infinite (nlp_lower/upper_bound_inf).
double clipBound(double v) { return std::isfinite(v) ? v : (v > 0 ? 1e20 : -1e20); }

class OcpTnlp : public Ipopt::TNLP {
 public:
  OcpTnlp(const OcpProblemView& view, const VecX& xm, const VecX& U0, const IpoptOptions& opt)
      : nlp_(view, xm), U0_(U0), opt_(opt) {
    nlp_.variableBounds(lo_, hi_);
    // The constraint bounds come from the node evaluations: take them at the start point
    // (the problems' bounds do not depend on the state).
    boundsOk_ = nlp_.evaluate(U0_, nullptr, nullptr, nullptr, nullptr, &glo_, &ghi_);
  }

  bool boundsOk() const { return boundsOk_; }
  ShootingNlp& nlp() { return nlp_; }

  bool get_nlp_info(Index& n, Index& m, Index& nnzJ, Index& nnzH, IndexStyleEnum& style) override {
    n = nlp_.numVariables();
    m = nlp_.numConstraints();
    nnzJ = 0;
    for (Index r = 0; r < m; ++r) nnzJ += nlp_.rowDependence(r);
    nnzH = opt_.exactHessianFd ? n * (n + 1) / 2 : 0;
    style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* xl, Number* xu, Index m, Number* gl, Number* gu) override {
    for (Index i = 0; i < n; ++i) xl[i] = clipBound(lo_(i)), xu[i] = clipBound(hi_(i));
    for (Index j = 0; j < m; ++j) gl[j] = clipBound(glo_(j)), gu[j] = clipBound(ghi_(j));
    return true;
  }

  bool get_starting_point(Index n, bool initX, Number* x, bool initZ, Number*, Number*, Index,
                          bool initLambda, Number*) override {
    if (!initX || initZ || initLambda) return false;
    for (Index i = 0; i < n; ++i) x[i] = U0_(i);
    return true;
  }

  bool eval_f(Index n, const Number* x, bool, Number& f) override {
    if (!update(n, x)) return false;
    f = f_;
    return true;
  }
  bool eval_grad_f(Index n, const Number* x, bool, Number* gr) override {
    if (!update(n, x)) return false;
    Eigen::Map<VecX>(gr, n) = grad_;
    return true;
  }
  bool eval_g(Index n, const Number* x, bool, Index m, Number* g) override {
    if (!update(n, x)) return false;
    Eigen::Map<VecX>(g, m) = g_;
    return true;
  }
  bool eval_jac_g(Index n, const Number* x, bool, Index m, Index, Index* iRow, Index* jCol,
                  Number* values) override {
    Index e = 0;
    if (!values) {
      for (Index r = 0; r < m; ++r)
        for (Index c = 0; c < nlp_.rowDependence(r); ++c) iRow[e] = r, jCol[e] = c, ++e;
      return true;
    }
    if (!update(n, x)) return false;
    for (Index r = 0; r < m; ++r)
      for (Index c = 0; c < nlp_.rowDependence(r); ++c) values[e++] = jac_(r, c);
    return true;
  }

  // Lower triangle of d/dU (objFactor grad f + jac^T lambda) by central differences of the
  // exact first derivatives, symmetrised.
  bool eval_h(Index n, const Number* x, bool, Number objFactor, Index m, const Number* lambda, bool,
              Index, Index* iRow, Index* jCol, Number* values) override {
    if (!opt_.exactHessianFd) return false;
    Index e = 0;
    if (!values) {
      for (Index r = 0; r < n; ++r)
        for (Index c = 0; c <= r; ++c) iRow[e] = r, jCol[e] = c, ++e;
      return true;
    }
    const Eigen::Map<const VecX> U(x, n);
    const Eigen::Map<const VecX> lam(lambda, m);
    MatXX H(n, n);
    VecX Up = U, gp, gm, cp;
    MatXX Jp, Jm;
    for (Index j = 0; j < n; ++j) {
      const double d = opt_.fdStep * std::max(1.0, std::abs(U(j)));
      Up(j) = U(j) + d;
      if (!nlp_.evaluate(Up, nullptr, &gp, nullptr, &Jp)) return false;
      Up(j) = U(j) - d;
      if (!nlp_.evaluate(Up, nullptr, &gm, nullptr, &Jm)) return false;
      Up(j) = U(j);
      H.col(j) = (objFactor * (gp - gm) + (Jp - Jm).transpose() * lam) / (2.0 * d);
    }
    for (Index r = 0; r < n; ++r)
      for (Index c = 0; c <= r; ++c) values[e++] = 0.5 * (H(r, c) + H(c, r));
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number* zL,
                         const Number* zU, Index m, const Number*, const Number* lambda, Number obj,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    xSol = Eigen::Map<const VecX>(x, n);
    zLSol = Eigen::Map<const VecX>(zL, n);
    zUSol = Eigen::Map<const VecX>(zU, n);
    lambdaSol = Eigen::Map<const VecX>(lambda, m);
    objSol = obj;
    finalized = true;
  }

  VecX xSol, zLSol, zUSol, lambdaSol;
  double objSol = 0;
  bool finalized = false;

 private:
  // One rollout with sensitivities per new point; Ipopt asks for f, grad, g, jac separately.
  bool update(Index n, const Number* x) {
    const Eigen::Map<const VecX> U(x, n);
    if (cacheValid_ && cacheU_.size() == n && cacheU_ == U) return cacheOk_;
    cacheU_ = U;
    cacheValid_ = true;
    cacheOk_ = nlp_.evaluate(cacheU_, &f_, &grad_, &g_, &jac_);
    return cacheOk_;
  }

  ShootingNlp nlp_;
  VecX U0_;
  IpoptOptions opt_;
  VecX lo_, hi_, glo_, ghi_;
  bool boundsOk_ = false;
  VecX cacheU_;
  bool cacheValid_ = false, cacheOk_ = false;
  double f_ = 0;
  VecX grad_, g_;
  MatXX jac_;
};

}  // namespace

IpoptResult solveWithIpopt(const OcpProblemView& view, const VecX& xm,
                           const std::vector<VecX>& uInit, const IpoptOptions& opt) {
  IpoptResult res;
  const auto t0 = std::chrono::steady_clock::now();
  if (static_cast<int>(uInit.size()) != view.dims.N) {
    res.status = "uInit must have N entries";
    return res;
  }
  const VecX U0 = ShootingNlp::stack(uInit);
  Ipopt::SmartPtr<OcpTnlp> tnlp = new OcpTnlp(view, xm, U0, opt);
  if (!tnlp->boundsOk()) {
    res.status = "evaluation failed at the initial controls";
    return res;
  }
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  auto o = app->Options();
  o->SetIntegerValue("print_level", opt.printLevel);
  o->SetStringValue("sb", "yes");
  o->SetNumericValue("tol", opt.tol);
  o->SetNumericValue("acceptable_tol", opt.acceptableTol);
  o->SetIntegerValue("acceptable_iter", 15);
  o->SetNumericValue("constr_viol_tol", opt.constrViolTol);
  o->SetNumericValue("acceptable_constr_viol_tol", std::max(opt.constrViolTol, 1e-8));
  o->SetNumericValue("acceptable_obj_change_tol", opt.acceptableObjChangeTol);
  o->SetNumericValue("acceptable_compl_inf_tol", opt.acceptableComplInfTol);
  o->SetNumericValue("dual_inf_tol", std::max(opt.tol, 1e-10));
  o->SetNumericValue("compl_inf_tol", std::max(opt.tol, 1e-10));
  o->SetNumericValue("bound_relax_factor", opt.boundRelaxFactor);
  o->SetIntegerValue("max_iter", opt.maxIter);
  o->SetStringValue("hessian_approximation", opt.exactHessianFd ? "exact" : "limited-memory");
  if (!opt.exactHessianFd) o->SetIntegerValue("limited_memory_max_history", 20);
  Ipopt::ApplicationReturnStatus st = app->Initialize("");
  if (st != Ipopt::Solve_Succeeded) {
    res.status = std::string("Initialize: ") + returnStatusName(st);
    return res;
  }
  st = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(tnlp)));
  res.status = returnStatusName(st);
  res.ok = st == Ipopt::Solve_Succeeded || st == Ipopt::Solved_To_Acceptable_Level;
  if (Ipopt::IsValid(app->Statistics())) res.iterations = app->Statistics()->IterationCount();
  if (tnlp->finalized) {
    ShootingNlp& nlp = tnlp->nlp();
    const VecX& U = tnlp->xSol;
    res.u = nlp.unstack(U);
    double f = tnlp->objSol;
    if (!nlp.objective(U, f)) res.ok = false;
    res.cost = f;
    nlp.nodes(U, res.x);
    res.maxConstraintViolation = nlp.maxViolation(U);
    res.lambda = tnlp->lambdaSol;
    res.zL = tnlp->zLSol;
    res.zU = tnlp->zUSol;
  } else {
    res.ok = false;
  }
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

IpoptCallbackValues evaluateIpoptCallbacks(const OcpProblemView& view, const VecX& xm,
                                           const VecX& U, const IpoptOptions& opt, double objFactor,
                                           const VecX& lambda) {
  IpoptCallbackValues v;
  Ipopt::SmartPtr<OcpTnlp> tnlp = new OcpTnlp(view, xm, U, opt);
  if (!tnlp->boundsOk()) return v;
  Index n, m, nnzJ, nnzH;
  Ipopt::TNLP::IndexStyleEnum style;
  if (!tnlp->get_nlp_info(n, m, nnzJ, nnzH, style)) return v;
  v.xl.resize(n), v.xu.resize(n), v.gl.resize(m), v.gu.resize(m);
  tnlp->get_bounds_info(n, v.xl.data(), v.xu.data(), m, v.gl.data(), v.gu.data());
  v.grad.resize(n);
  v.g.resize(m);
  bool ok = tnlp->eval_f(n, U.data(), true, v.f);
  ok = ok && tnlp->eval_grad_f(n, U.data(), false, v.grad.data());
  ok = ok && tnlp->eval_g(n, U.data(), false, m, v.g.data());
  std::vector<Index> iRow(nnzJ), jCol(nnzJ);
  std::vector<Number> val(nnzJ);
  ok = ok && tnlp->eval_jac_g(n, nullptr, false, m, nnzJ, iRow.data(), jCol.data(), nullptr);
  ok = ok && tnlp->eval_jac_g(n, U.data(), false, m, nnzJ, nullptr, nullptr, val.data());
  v.jac = MatXX::Zero(m, n);
  for (Index e = 0; e < nnzJ; ++e) v.jac(iRow[e], jCol[e]) += val[e];
  if (ok && opt.exactHessianFd) {
    const VecX lam = lambda.size() == m ? lambda : VecX::Zero(m);
    std::vector<Index> hr(nnzH), hc(nnzH);
    std::vector<Number> hv(nnzH);
    ok = tnlp->eval_h(n, nullptr, false, objFactor, m, lam.data(), false, nnzH, hr.data(),
                      hc.data(), nullptr);
    ok = ok && tnlp->eval_h(n, U.data(), false, objFactor, m, lam.data(), true, nnzH, nullptr,
                            nullptr, hv.data());
    v.hess = MatXX::Zero(n, n);
    for (Index e = 0; e < nnzH; ++e) {
      v.hess(hr[e], hc[e]) = hv[e];
      v.hess(hc[e], hr[e]) = hv[e];
    }
  }
  v.ok = ok;
  return v;
}

#else  // !TUBEMPC_HAVE_IPOPT

IpoptResult solveWithIpopt(const OcpProblemView&, const VecX&, const std::vector<VecX>&,
                           const IpoptOptions&) {
  IpoptResult res;
  res.status = "Ipopt not available";
  return res;
}

IpoptCallbackValues evaluateIpoptCallbacks(const OcpProblemView&, const VecX&, const VecX&,
                                           const IpoptOptions&, double, const VecX&) {
  return {};
}

#endif

}  // namespace tubempc
