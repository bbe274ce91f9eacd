// The scenario doctor scales any model's W through the [model] keys it tags (scalesW,
// scenario/disturbance_scale.hpp): for every registered model, scaling by s makes its Q_w exactly
// s times larger, so a semi-axis tagged as a shape entry (or the reverse) fails here.
#include "tubempc/scenario/disturbance_scale.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "tubempc/core/error.hpp"
#include "tubempc/scenario/model_registry.hpp"

using tubempc::ModelEntry;
using tubempc::registeredModels;

TEST(DisturbanceScale, EveryModelsTaggedKeysScaleItsQwExactly) {
  for (const ModelEntry* e : registeredModels()) {
    const tubempc::ScenarioConfig base = e->defaults();
    for (double s : {0.25, 3.0}) {
      tubempc::ScenarioConfig c = base;
      const auto changed = tubempc::scaleDisturbance(c, s);
      EXPECT_FALSE(changed.empty()) << e->name;
      for (const std::string& k : changed) EXPECT_EQ(k.rfind("model.", 0), 0u) << k;
      const tubempc::ModelInfo a = e->info(base), b = e->info(c);
      ASSERT_GT(a.Qw.size(), 0) << e->name;
      EXPECT_LE((b.Qw - s * a.Qw).norm(), 1e-12 * s * a.Qw.norm()) << e->name << " s = " << s;
      EXPECT_EQ(b.qw, a.qw) << e->name;  // the centre stays
    }
  }
}

TEST(DisturbanceScale, RejectsAScaleThatIsNotPositive) {
  tubempc::ScenarioConfig c = registeredModels().front()->defaults();
  for (double s : {0.0, -1.0, double(NAN), double(INFINITY)})
    EXPECT_THROW(tubempc::scaleDisturbance(c, s), tubempc::InvalidInput) << s;
}
