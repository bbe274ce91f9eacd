// Every bounder is tested by sampling E(q, Q): the linearisation remainder of the
// quadrotor must lie in E(0, Omega(q, Q)) (method section 6 and its Fix).
#include "tubempc/tube/bounder.hpp"

#include <gtest/gtest.h>

#include "quadrotor/bounder.hpp"
#include "test_util.hpp"
#include "tubempc/model/derivatives.hpp"

using namespace tubempc;
using Form = QuadrotorBounder::Form;

static_assert(NonlinearityBounder<QuadrotorBounder, Quadrotor>);

namespace {
// Remainder f(xi, w) - f(q, q_w) - A (xi - q) - B (w - q_w), and its E(0, Omega) ratio
// on the nonzero block (x4, x5); the other components must vanish.
struct Remainder {
  double ratio;
  double otherComponents;
};
Remainder remainder(const Quadrotor& m, const Vec<10>& q, const Vec<10>& xi, const Vec<3>& w,
                    const Mat<10, 10>& Om) {
  Mat<10, 10> A;
  Mat<10, 3> B;
  Vec<10> fq, fxi;
  linearize(m, q, Vec<3>::Zero().eval(), A, B, &fq);
  m.f<double>(xi, w, fxi);
  const Vec<10> r = fxi - fq - A * (xi - q) - B * w;
  Remainder out{0.0, 0.0};
  for (int i = 0; i < 10; ++i) {
    if (i == 3 || i == 4)
      out.ratio += Om(i, i) > 0 ? r(i) * r(i) / Om(i, i) : (r(i) == 0 ? 0 : INFINITY);
    else
      out.otherComponents = std::max(out.otherComponents, std::abs(r(i)));
  }
  return out;
}

// A random tube cross-section: tilted centre and a correlated shape, inside Lemma 1's domain.
void randomTube(std::mt19937_64& rng, Vec<10>& q, Mat<10, 10>& Q) {
  std::uniform_real_distribution<double> u(-1, 1), s(-4, -1);
  for (int i = 0; i < 10; ++i) q(i) = u(rng);
  q(6) *= 0.8;
  q(7) *= 0.8;
  Q = tubempc::testing::randomSpd<10>(rng, 1e-8, std::pow(10.0, s(rng)));
  if (u(rng) > 0) {  // half of the cases: x7 and x8 almost perfectly correlated
    Vec<10> v = Vec<10>::Zero();
    v(6) = 1.0;
    v(7) = u(rng);
    Q += 100.0 * Q.diagonal().maxCoeff() * v * v.transpose();
    Q *= 0.01;  // keep |q_j| + D_j inside Lemma 1's domain most of the time
  }
}
}  // namespace

class RigorousBounder : public ::testing::TestWithParam<Form> {};

TEST_P(RigorousBounder, RemainderLiesInOmegaForThousandsOfSamples) {
  Quadrotor m;
  QuadrotorBounder b(m, GetParam());
  std::mt19937_64 rng(11);
  const Mat<3, 3> Lw = ellipsoidFactor<3>(m.system().W.Q);
  double worst = 0.0;
  int tubes = 0;
  for (int t = 0; t < 2000; ++t) {
    Vec<10> q;
    Mat<10, 10> Q;
    randomTube(rng, q, Q);
    Mat<10, 10> Om;
    if (!b.omega<double>(q, Q, Om)) continue;  // outside Lemma 1's domain
    ++tubes;
    const Mat<10, 10> L = ellipsoidFactor<10>(Q);
    for (int s = 0; s < 30; ++s) {
      Vec<10> xi = s < 10 ? sampleInside<10>(q, L, rng) : sampleBoundary<10>(q, L, rng);
      if (s == 0) xi = q + Q.col(6) / std::sqrt(Q(6, 6));  // extreme x7
      if (s == 1) xi = q + Q.col(7) / std::sqrt(Q(7, 7));  // extreme x8
      if (s == 2) xi = q - Q.col(6) / std::sqrt(Q(6, 6));
      const Vec<3> w = sampleInside<3>(Vec<3>::Zero().eval(), Lw, rng);
      const Remainder r = remainder(m, q, xi, w, Om);
      worst = std::max(worst, r.ratio);
      ASSERT_LE(r.ratio, 1.0 + 1e-9) << "tube " << t << " sample " << s;
      ASSERT_LT(r.otherComponents, 1e-12);
    }
  }
  EXPECT_GT(tubes, 1500);
  EXPECT_GT(worst, 0.9);  // the bound is nearly attained: the test exercises its edge
}

INSTANTIATE_TEST_SUITE_P(Forms, RigorousBounder, ::testing::Values(Form::Volume, Form::Trace),
                         [](const auto& info) { return QuadrotorBounder::formName(info.param); });

TEST(PrintedBounder, FailsForATiltedTube) {
  // Pitch and roll perfectly correlated: the extreme point drives n4 and n5 to their
  // bounds together, outside the inscribed ellipse diag(om4^2, om5^2) (Fix, method section 6).
  Quadrotor m;
  Vec<10> q = Vec<10>::Zero();
  q(6) = q(7) = 0.4;
  Mat<10, 10> Q = 1e-4 * Mat<10, 10>::Identity();
  const double D = 0.3;
  Q(6, 6) = Q(7, 7) = D * D;
  Q(6, 7) = Q(7, 6) = 0.999 * D * D;
  const Vec<10> xi = q + Q.col(6) / D;  // x7 - q7 = D, x8 - q8 = 0.999 D
  Mat<10, 10> Om;
  ASSERT_TRUE(QuadrotorBounder(m, Form::Printed).omega<double>(q, Q, Om));
  EXPECT_GT(remainder(m, q, xi, Vec<3>::Zero(), Om).ratio, 1.9);
  for (Form f : {Form::Volume, Form::Trace}) {
    ASSERT_TRUE(QuadrotorBounder(m, f).omega<double>(q, Q, Om));
    EXPECT_LE(remainder(m, q, xi, Vec<3>::Zero(), Om).ratio, 1.0);
  }
}

TEST(QuadrotorBounderDomain, RefusesOutsideLemma1) {
  Quadrotor m;
  QuadrotorBounder b(m);
  Vec<10> q = Vec<10>::Zero();
  Mat<10, 10> Q = 1e-2 * Mat<10, 10>::Identity();
  Mat<10, 10> Om;
  EXPECT_TRUE(b.omega<double>(q, Q, Om));
  q(7) = 1.5;  // |q8| + D8 = 1.6 > pi/2
  EXPECT_FALSE(b.omega<double>(q, Q, Om));
  EXPECT_EQ(QuadrotorBounder::parseForm("volume"), Form::Volume);
  EXPECT_THROW(QuadrotorBounder::parseForm("box"), InvalidInput);
}

TEST(QuadrotorBounderForms, TraceFormHasTheSmallestTraceVolumeFormTheSmallestVolume) {
  Quadrotor m;
  Vec<10> q = Vec<10>::Zero();
  q(6) = 0.3;
  q(7) = -0.05;
  Mat<10, 10> Q = 1e-2 * Mat<10, 10>::Identity();
  Mat<10, 10> Ov, Ot;
  QuadrotorBounder(m, Form::Volume).omega<double>(q, Q, Ov);
  QuadrotorBounder(m, Form::Trace).omega<double>(q, Q, Ot);
  EXPECT_LT(Ot.trace(), Ov.trace());
  EXPECT_LT(Ov(3, 3) * Ov(4, 4), Ot(3, 3) * Ot(4, 4));
}
