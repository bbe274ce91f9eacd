// The high level of the hierarchical controller on the default scenario: certification of the
// re-integrated tube (control/tube_certify.hpp) is exact about the interpolated tube the low
// level uses and rejects what it must, a failed sample leaves the active tube untouched,
// update() and the low-level feedback allocate nothing, the published tube interpolates
// linearly, and the certainty-equivalent controller crosses the wall even undisturbed
// (method 8.5).
#include "tubempc/control/tube_controller.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>

#include "alloc_counter.hpp"
#include "quadrotor/bounder.hpp"
#include "support/quadrotor_config.hpp"
#include "support/quadrotor_instances.hpp"  // the shared instances
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/control/ce_controller.hpp"
#include "tubempc/core/ellipsoid.hpp"
#include "tubempc/scenario/model_registry.hpp"
#include "tubempc/sim/closed_loop.hpp"

using namespace tubempc;
using Dyn = TubeDynamics<Quadrotor, QuadrotorBounder>;
using Controller = TubeController<Dyn>;
using Tube = PublishedTube<Dyn::nx, Dyn::nu>;

namespace {

constexpr int nx = Dyn::nx, nu = Dyn::nu, nz = Dyn::nz;

// max_i C_i^T q + sqrt(C_i^T Q C_i) - c_i: (10) for one tube cross-section.
double stateExcess(const Quadrotor& m, const Vec<nx>& q, const Mat<nx, nx>& Q) {
  const auto& X = m.system().X;
  double worst = -INFINITY;
  for (int i = 0; i < X.count(); ++i) {
    const Vec<nx> C = X.C.col(i);
    worst = std::max(worst, C.dot(q) + std::sqrt(C.dot(Q * C)) - X.c(i));
  }
  return worst;
}

// max_i of the excess of ux_i -/+ sqrt(M_ii) over U: (7) for one feedback sample.
double inputExcess(const Quadrotor& m, const Tube::Sample& s) {
  const auto& U = m.system().U;
  double worst = -INFINITY;
  for (int i = 0; i < nu; ++i) {
    const double r = std::sqrt(s.M(i, i));
    worst = std::max({worst, s.ux(i) + r - U.hi(i), U.lo(i) - (s.ux(i) - r)});
  }
  return worst;
}

bool insideBox(const Quadrotor& m, const Vec<nu>& u, double tol) {
  const auto& U = m.system().U;
  return u.allFinite() && ((u - U.hi).array() <= tol).all() && ((U.lo - u).array() <= tol).all();
}

// Calls f(t) every `step` seconds over the tube's time range, tEnd included.
template <class F>
void forEachTime(const Tube& tube, double step, F f) {
  for (double t = tube.t0(); t < tube.tEnd(); t += step) f(t);
  f(tube.tEnd());
}

// The worst (10) and (7) excesses of the interpolated tube sampled every `step` seconds,
// and how many samples had an indefinite Q.
struct Sampled {
  double state = -INFINITY, input = -INFINITY;
  int samples = 0, notPd = 0;
};

Sampled sampleTube(const Quadrotor& m, const Tube& tube, double step) {
  Sampled r;
  Vec<nx> q;
  Mat<nx, nx> Q;
  Tube::Sample s;
  forEachTime(tube, step, [&](double t) {
    ++r.samples;
    tube.tubeAt(t, q, Q);
    r.notPd += Eigen::LLT<Mat<nx, nx>>(Q).info() != Eigen::Success;
    r.state = std::max(r.state, stateExcess(m, q, Q));
    tube.at(t, s);
    r.input = std::max(r.input, inputExcess(m, s));
  });
  return r;
}

// Relative distance |a - b| / |b| (Frobenius).
template <class A, class B>
double relDiff(const A& a, const B& b) {
  return (a - b).norm() / b.norm();
}

// Heap calls (allocations and frees, malloc's included) made by f().
template <class F>
std::size_t heapCalls(F f) {
  tubempc::testing::AllocationScope scope;
  f();
  return scope.heapCalls();
}

// Short form of a measured value for RecordProperty.
std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

// Every stored quantity of two tubes is bitwise equal.
void expectSameTube(const Tube& a, const Tube& b) {
  ASSERT_EQ(a.intervals(), b.intervals());
  EXPECT_EQ(a.t0(), b.t0());
  EXPECT_EQ(a.dt(), b.dt());
  EXPECT_EQ(a.id(), b.id());
  for (int k = 0; k < a.intervals(); ++k)
    for (int j = 0; j <= a.perInterval(k); ++j) {
      const Tube::Sample &sa = a.sample(k, j), &sb = b.sample(k, j);
      const bool same = sa.q == sb.q && sa.ux == sb.ux && sa.M == sb.M && sa.GtQinv == sb.GtQinv &&
                        sa.zeroTol == sb.zeroTol && a.shape(k, j) == b.shape(k, j);
      ASSERT_TRUE(same) << "sample " << k << "," << j;
    }
}

// The default scenario and the controller start from its x0, computed once (~0.3 s).
struct World {
  ScenarioConfig cfg = defaultScenario();
  Quadrotor m{quadrotorParams(cfg.model)};
  QuadrotorBounder b{m};
  TubeOcp<Dyn> ocp{Dyn(m, b), tubeSettings(cfg, m)};
  TubeControllerOptions topt;
  TubeStart st;

  World() {
    topt.iterations = 2;
    const auto uc = ceCentreInputs(CeOcp<Quadrotor>(m, ceSettings(cfg, m)), cfg.task.x0, 3);
    st = Controller(ocp, tubeRtiOptions(), topt).initialise(cfg.task.x0, uc);
  }
  /// A fresh controller started from st.
  std::unique_ptr<Controller> controller() const { return controller(topt); }
  std::unique_ptr<Controller> controller(const TubeControllerOptions& o) const {
    auto c = std::make_unique<Controller>(ocp, tubeRtiOptions(), o);
    c->start(st);
    return c;
  }
  double wall() const { return modelParams<QuadrotorParams>(cfg.model).wall; }
  VecX x0() const { return cfg.task.x0; }
};

class TubeControllerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { w_ = std::make_unique<World>(); }
  static void TearDownTestSuite() { w_.reset(); }
  static const World& w() { return *w_; }
  const Quadrotor& m() const { return w_->m; }

  /// Certifies `controls` from x at t0 into a fresh buffer of controller c.
  static CertifyReport certify(Controller& c, const VecX& x, const std::vector<VecX>& controls,
                               Tube& out, double t0 = 0.0) {
    out = c.makeBuffer();
    return c.certify(t0, x, controls, out);
  }

 private:
  inline static std::unique_ptr<World> w_;
};

}  // namespace

TEST_F(TubeControllerTest, CertifiedTubeSatisfiesTheConstraintsBetweenTheGridNodes) {
  // From x0 the tube is far from the wall ((7) is nearly active, (10) is not); moved towards
  // the wall by the certified margin (the tube's shape does not depend on x1, its centre
  // shifts with it) (10) is nearly active too.
  auto c = w().controller();
  Tube tube;
  const CertifyReport rep0 = certify(*c, w().x0(), w().st.controls, tube);
  ASSERT_EQ(rep0.status, CertifyStatus::Ok) << to_string(rep0.status);
  VecX nearWall = w().x0();
  nearWall(0) -= rep0.worstState + 1e-6;
  const struct {
    std::string name;
    VecX x;
  } starts[] = {{"", w().x0()}, {"NearWall", nearWall}};
  for (const auto& [name, x] : starts) {
    const CertifyReport rep = certify(*c, x, w().st.controls, tube);
    ASSERT_EQ(rep.status, CertifyStatus::Ok) << to_string(rep.status) << " from x1 = " << x(0);
    ASSERT_EQ(tube.intervals(), 3);
    // Off the grid (0.37 ms against the 1 ms grid): exactly what the low level evaluates.
    const Sampled sm = sampleTube(m(), tube, 0.37e-3);
    EXPECT_GT(sm.samples, 1600);
    EXPECT_EQ(sm.notPd, 0);
    EXPECT_LE(sm.state, 1e-9);
    EXPECT_LE(sm.input, 1e-9);
    // The certificate bounds what is sampled: the segment bound of (10) is an upper bound of
    // every interpolated point, and (7) is attained at a node.
    EXPECT_LE(sm.state, rep.worstState + 1e-12);
    EXPECT_LE(sm.input, rep.worstInput + 1e-12);
    if (name == "NearWall") {
      EXPECT_GT(sm.state, -1e-3);  // the check is tight there
    }
    RecordProperty("worstState" + name, num(sm.state));
    RecordProperty("worstInput" + name, num(sm.input));
  }
}

TEST_F(TubeControllerTest, PublishedNodesMatchAFineReintegration) {
  auto c = w().controller();
  Tube tube;
  ASSERT_EQ(certify(*c, w().x0(), w().st.controls, tube).status, CertifyStatus::Ok);
  // The published nodes are the tube ODE's solution: an independent RK4 re-integration with
  // 10 substeps per grid step from (x0, eps I) agrees at every node (the grid's own RK4
  // error is what remains).
  const Dyn& dyn = c->ocp().tubeDynamics();
  Vec<nz> z = Dyn::Layout::packState<double>(
      Vec<nx>(w().x0()), Mat<nx, nx>(w().cfg.tube.eps * Mat<nx, nx>::Identity()));
  const int sub = 10;
  const double hf = tube.h() / sub;
  double worstQ = 0, worstq = 0;
  for (int k = 0; k < tube.intervals(); ++k) {
    const Vec<Dyn::nv> v = w().st.controls[static_cast<std::size_t>(k)];
    const auto F = [&](const Vec<nz>& zz, Vec<nz>& zd) { return dyn.rhs<double>(zz, v, zd); };
    for (int j = 0; j <= tube.perInterval(k); ++j) {
      for (int i = 0; j > 0 && i < sub; ++i) ASSERT_TRUE(rk4Step<nz>(F, z, hf, z));
      Mat<nx, nx> Qf;
      unpackSym<nx>(z.tail<Dyn::nQ>(), Qf);
      worstq = std::max(worstq, relDiff(tube.sample(k, j).q, z.head<nx>()));
      worstQ = std::max(worstQ, relDiff(tube.shape(k, j), Qf));
    }
  }
  EXPECT_LE(worstq, 1e-9);
  EXPECT_LE(worstQ, 1e-9);
  RecordProperty("worstRelQ", num(worstQ));
  RecordProperty("worstRelq", num(worstq));
}

TEST_F(TubeControllerTest, CertificationRejectsAnInputOnItsBound) {
  auto c = w().controller();
  const auto& U = m().system().U;
  std::vector<VecX> u = w().st.controls;
  u[0](Dyn::Layout::kUx) = U.hi(0);  // u_x on the bound leaves no room for K Q K^T > 0
  Tube tube;
  const CertifyReport rep = certify(*c, w().x0(), u, tube);
  EXPECT_EQ(rep.status, CertifyStatus::InputBound) << to_string(rep.status);
  EXPECT_EQ(rep.interval, 0);
  EXPECT_EQ(rep.node, 0);
  EXPECT_GT(rep.worstInput, 0.0);
}

TEST_F(TubeControllerTest, CertificationRejectsATubeThatCrossesTheWall) {
  // x1 = wall - 1e-4 is inside X, but the tube starts as E(x, eps I) of half-width
  // sqrt(eps) = 1e-2 > 1e-4: it already crosses the wall at t0, so (10) fails on the very
  // first segment; (7) at the first node still holds (u_x is the plan's, Q tiny).
  auto c = w().controller();
  VecX x = w().x0();
  x(0) = w().wall() - 1e-4;
  Tube tube;
  const CertifyReport rep = certify(*c, x, w().st.controls, tube);
  EXPECT_EQ(rep.status, CertifyStatus::StateConstraint) << to_string(rep.status);
  EXPECT_EQ(rep.interval, 0);
  EXPECT_EQ(rep.node, 1);
  // At least the excess of the start cross-section, sqrt(eps) - 1e-4; Q grows a little
  // over the first millisecond.
  const double atStart = std::sqrt(w().cfg.tube.eps) - 1e-4;
  EXPECT_GE(rep.worstState, atStart - 1e-12);
  EXPECT_LE(rep.worstState, 1.1 * atStart);
  EXPECT_LE(rep.worstInput, 0.0);
}

TEST_F(TubeControllerTest, CertificationNeverAcceptsANaNControl) {
  using L = Dyn::Layout;
  auto c = w().controller();
  Tube tube;
  for (int k = 0; k < 3; ++k)
    for (int e : {L::kLambda, L::kKappa, L::kUx, L::kUx + 2, L::kIndex(0, 6), L::kIndex(2, 5)}) {
      std::vector<VecX> u = w().st.controls;
      u[static_cast<std::size_t>(k)](e) = NAN;
      const CertifyStatus st = certify(*c, w().x0(), u, tube).status;
      EXPECT_TRUE(st == CertifyStatus::IntegrationFailed ||
                  st == CertifyStatus::NotPositiveDefinite || st == CertifyStatus::InputBound)
          << "interval " << k << " entry " << e << ": " << to_string(st);
    }
}

TEST_F(TubeControllerTest, FailedSampleKeepsTheActiveTubeAndItsFeedbackValid) {
  auto c = w().controller();
  Tube active;
  ASSERT_EQ(certify(*c, w().x0(), w().st.controls, active).status, CertifyStatus::Ok);
  const Tube before = active;
  // 1 mm from the wall at 3 m/s towards it: no tube from (x, eps I) can satisfy (10).
  VecX x = w().x0();
  x(0) = w().wall() - 1e-3;
  x(3) = 3.0;
  Tube back = c->makeBuffer();
  const TubeUpdate up = c->update(0.2, x, back);
  EXPECT_NE(up, TubeUpdate::Published) << to_string(up);
  EXPECT_NE(c->certification().status, CertifyStatus::Ok);
  RecordProperty("update",
                 std::string(to_string(up)) + ": " + to_string(c->certification().status));
  expectSameTube(active, before);

  // The kept tube's feedback stays finite and inside U for states inside (and on) the tube.
  std::mt19937_64 rng(7);
  Vec<nx> q;
  Mat<nx, nx> Q;
  Vec<nu> u;
  Tube::Sample scratch;
  int outside = 0, evaluated = 0;
  forEachTime(active, 3.7e-3, [&](double t) {
    active.tubeAt(t, q, Q);
    const Mat<nx, nx> Lq = ellipsoidFactor<nx>(Q);
    for (int i = 0; i < 20; ++i) {
      const Vec<nx> xi = i % 2 ? sampleInside<nx>(q, Lq, rng) : sampleBoundary<nx>(q, Lq, rng);
      active.feedback(t, xi, u, scratch);
      ++evaluated;
      outside += !insideBox(m(), u, 1e-9);
    }
  });
  EXPECT_EQ(outside, 0) << "of " << evaluated;
}

TEST_F(TubeControllerTest, NonFiniteMeasurementReturnsAStatusAndTouchesNothing) {
  // A NaN or infinite measurement computes nothing and publishes nothing; the low level
  // keeps its certified tube, and the next finite measurement is served as usual.
  auto c = w().controller();
  Tube active;
  ASSERT_EQ(certify(*c, w().x0(), w().st.controls, active).status, CertifyStatus::Ok);
  Tube back = c->makeBuffer();
  const Tube untouched = back;
  for (double bad : {std::nan(""), HUGE_VAL, -HUGE_VAL}) {
    VecX x = w().x0();
    x(4) = bad;
    EXPECT_EQ(c->update(0.0, x, {0.05, &active}, back), TubeUpdate::InvalidMeasurement);
    EXPECT_EQ(c->rtiStatus(), RtiStatus::InvalidMeasurement);
    EXPECT_EQ(c->iterationsDone(), 0);
    expectSameTube(back, untouched);
  }
  EXPECT_EQ(c->update(0.0, w().x0(), {0.05, &active}, back), TubeUpdate::Published);
  EXPECT_DOUBLE_EQ(back.t0(), 0.05);
}

TEST_F(TubeControllerTest, EmptyBufferAnswersWithoutCrashing) {
  // A buffer that never held a certified tube (valid() false): every query answers, none
  // indexes a sample that does not exist (it used to read before the buffer's start).
  auto c = w().controller();
  const Tube empty = c->makeBuffer();
  ASSERT_FALSE(empty.valid());
  EXPECT_FALSE(empty.covers(0.0));
  Vec<10> q, g, x = w().x0();
  Mat<10, 10> Q;
  empty.tubeAt(0.1, q, Q);
  EXPECT_EQ(Q.norm(), 0.0);
  EXPECT_EQ(empty.ratio(0.1, x, g), INFINITY);
  Vec<3> lo, hi, u;
  empty.inputEnvelope(0.0, 0.05, lo, hi);
  EXPECT_TRUE((lo.array() > hi.array()).all());  // the empty box
  Tube::Sample scratch;
  empty.feedback(0.1, x, u, scratch);
  EXPECT_TRUE(u.allFinite());
  // As the active tube of a hand-over it is ignored (it covers nothing).
  Tube back = c->makeBuffer();
  EXPECT_NE(c->update(0.0, w().x0(), {0.05, &empty}, back), TubeUpdate::InvalidMeasurement);
}

TEST_F(TubeControllerTest, UpdateAndFeedbackAllocateNothing) {
  auto c = w().controller();
  Tube back = c->makeBuffer();
  const VecX x0 = w().x0();
  ASSERT_EQ(c->update(0.0, x0, back), TubeUpdate::Published);  // warm-up
  const Tube active = back;
  // A shifted sample from the state the tube predicted, with low-level feedback meanwhile.
  const VecX xp = active.sample(1, 0).q;
  const Vec<nx> xs = xp;
  Vec<nu> u;
  Tube::Sample scratch;
  TubeUpdate shifted;
  EXPECT_EQ(heapCalls([&] {
              shifted = c->update(0.2, xp, back);
              for (int n = 0; n < 1000; ++n) active.feedback(0.2 + n * 1e-4, xs, u, scratch);
            }),
            0u);
  EXPECT_TRUE(u.allFinite());
  RecordProperty("shiftedSample",
                 std::string(to_string(shifted)) + ": " + to_string(c->certification().status));
  // The warm-up's sample again: it publishes, so the measured call ran the RTIs and a
  // certification over the whole grid.
  c->start(w().st);
  TubeUpdate again;
  EXPECT_EQ(heapCalls([&] { again = c->update(0.0, x0, back); }), 0u);
  EXPECT_EQ(again, TubeUpdate::Published) << to_string(c->certification().status);
}

TEST_F(TubeControllerTest, DelayedHandoverWithItsBackupTailAllocatesNothing) {
  // The shipped options: the hand-over set (interval enclosure, fusion) and the certified
  // backup tail run inside update() too.
  auto c = w().controller(tubeControllerOptions(w().cfg));
  ASSERT_GT(tubeControllerOptions(w().cfg).tail.intervals, 0);
  Tube active = c->makeBuffer(), back = c->makeBuffer();
  ASSERT_EQ(c->certify(0.0, w().x0(), w().st.controls, active).status, CertifyStatus::Ok);
  TubeUpdate up;
  const VecX x0 = w().x0();  // outside the measured call: x0() returns a copy
  EXPECT_EQ(heapCalls([&] { up = c->update(0.0, x0, {0.05, &active}, back); }), 0u);
  EXPECT_EQ(up, TubeUpdate::Published) << to_string(c->certification().status);
  EXPECT_GT(back.intervals(), back.horizonIntervals());  // it carries its tail
}

TEST_F(TubeControllerTest, CeUpdateAllocatesNothing) {
  const CeOcp<Quadrotor> ce(m(), ceSettings(w().cfg, m()));
  CeController<Quadrotor> cc(ce, RtiOptions{}, 1, true);
  const VecX x = w().x0();
  cc.initialise(x);
  ASSERT_TRUE(cc.update(x));  // warm-up
  EXPECT_EQ(heapCalls([&] {
              for (int i = 0; i < 3; ++i) cc.update(x);
            }),
            0u);
}

TEST_F(TubeControllerTest, PublishedTubeInterpolatesLinearlyBetweenNodes) {
  auto c = w().controller();
  Tube tube;
  const double t0 = 0.4;  // absolute time: the tube does not start at 0
  ASSERT_EQ(certify(*c, w().x0(), w().st.controls, tube, t0).status, CertifyStatus::Ok);
  const double h = tube.h();
  struct Point {
    int k, j;
    double th;
  };
  Vec<nx> q;
  Mat<nx, nx> Q;
  for (const Point p : {Point{0, 0, 0.25}, Point{0, 123, 0.6}, Point{1, 57, 0.5},
                        Point{2, 199, 0.9}, Point{1, 0, 1e-3}}) {
    const double t = t0 + p.k * tube.dt() + (p.j + p.th) * h;
    tube.tubeAt(t, q, Q);
    const Vec<nx> qe = (1 - p.th) * tube.sample(p.k, p.j).q + p.th * tube.sample(p.k, p.j + 1).q;
    const Mat<nx, nx> Qe = (1 - p.th) * tube.shape(p.k, p.j) + p.th * tube.shape(p.k, p.j + 1);
    EXPECT_LE(relDiff(q, qe), 1e-12) << p.k << "," << p.j;
    EXPECT_LE(relDiff(Q, Qe), 1e-12) << p.k << "," << p.j;
  }
  // u_x jumps at an interval boundary: each side holds its own interval's centre input.
  Tube::Sample s;
  for (int k = 1; k < 3; ++k) {
    const VecX uPrev = w().st.controls[k - 1].segment<nu>(Dyn::Layout::kUx);
    const VecX uNext = w().st.controls[k].segment<nu>(Dyn::Layout::kUx);
    tube.at(t0 + k * tube.dt() - 1e-7, s);
    EXPECT_LE((s.ux - uPrev).norm(), 1e-12);
    tube.at(t0 + k * tube.dt() + 1e-7, s);
    EXPECT_LE((s.ux - uNext).norm(), 1e-12);
  }
  EXPECT_TRUE(tube.covers(t0));
  EXPECT_TRUE(tube.covers(tube.tEnd()));
  EXPECT_TRUE(tube.covers(t0 + 0.3));
  EXPECT_FALSE(tube.covers(t0 - 1e-6));
  EXPECT_FALSE(tube.covers(tube.tEnd() + 1e-6));
  EXPECT_FALSE(tube.covers(0.0));
}

TEST_F(TubeControllerTest, CertaintyEquivalentLoopCrossesTheWallUndisturbed) {
  // Method 8.5: certainty-equivalent MPC crosses the wall even without disturbances, while
  // the inputs it applies stay inside the box.
  const ScenarioConfig& cfg = w().cfg;
  const CeOcp<Quadrotor> ce(m(), ceSettings(cfg, m()));
  CeController<Quadrotor> cc(ce, RtiOptions{}, cfg.ce.loop.iterations, cfg.ce.loop.shift);
  cc.initialise(w().x0());
  ClosedLoopOptions o;
  o.disturbance = SimDisturbance::None;
  o.duration = 6.0;
  o.finePeriod = 1e-3;
  const LoopTiming lt{cfg.ce.loop.period, cfg.ce.loop.delay};
  const RunResult r = runCeLoop(cc, m(), w().x0(), cfg.task.xref, lt, o);
  EXPECT_TRUE(r.violated());
  EXPECT_GT(r.constraintMax.at(0), 0.0);  // x1 - wall
  EXPECT_EQ(r.inputViolations, 0);
  RecordProperty("maxX1MinusWall", num(r.constraintMax.at(0)));
}

// certifyTube asks `inside` at the end of the horizon and of each tail interval; the first yes
// ends the tube there (the invariant set's law takes over), so a tail that would fail past
// that point no longer stops the tube, and the part certified is the same tube bitwise.
TEST_F(TubeControllerTest, ATubeStopsWhereItsCrossSectionLiesInTheInvariantSet) {
  TubeControllerOptions o = tubeControllerOptions(w().cfg);
  ASSERT_GT(o.tail.intervals, 4);
  const int N = w().ocp.dims().N;
  const double dt = w().ocp.dims().dt;
  VecX zx(Dyn::nz);
  w().ocp.embed(w().x0(), zx);
  const Vec<nz> z0 = zx;
  const auto& dyn = w().ocp.tubeDynamics();
  Tube full(N, o.perInterval, o.tail.intervals, o.tail.perInterval), cut = full;
  const CertifyReport ref = certifyTube(dyn, z0, w().st.controls, N, dt, 0.0, 1, full, o.tail);
  ASSERT_EQ(ref.status, CertifyStatus::Ok);
  EXPECT_EQ(ref.setAfter, 0);
  int asked = 0;
  const auto third = [&](const Vec<nx>&, const Mat<nx, nx>&) { return ++asked == 3; };
  const CertifyReport rep =
      certifyTube(dyn, z0, w().st.controls, N, dt, 0.0, 1, cut, o.tail, third);
  ASSERT_EQ(rep.status, CertifyStatus::Ok);
  EXPECT_EQ(asked, 3);
  EXPECT_EQ(rep.setAfter, N + 2);
  for (int k = 0; k < N + 2; ++k)
    for (int j = 0; j <= full.perInterval(k); ++j) {
      ASSERT_EQ(cut.sample(k, j).q, full.sample(k, j).q) << k << "," << j;
      ASSERT_EQ(cut.shape(k, j), full.shape(k, j)) << k << "," << j;
    }
  // A tail at the input bound fails (7); inside the set at the horizon's end it is not needed.
  o.tail.input = m().system().U.hi;
  const CertifyReport bad = certifyTube(dyn, z0, w().st.controls, N, dt, 0.0, 1, full, o.tail);
  EXPECT_EQ(bad.status, CertifyStatus::InputBound);
  EXPECT_GE(bad.interval, N);
  const auto always = [](const Vec<nx>&, const Mat<nx, nx>&) { return true; };
  const CertifyReport ok =
      certifyTube(dyn, z0, w().st.controls, N, dt, 0.0, 1, cut, o.tail, always);
  EXPECT_EQ(ok.status, CertifyStatus::Ok);
  EXPECT_EQ(ok.setAfter, N);
}
