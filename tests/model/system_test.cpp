#include "tubempc/model/system.hpp"

#include <gtest/gtest.h>

#include "tubempc/core/error.hpp"

using namespace tubempc;

namespace {
SystemData<2, 1, 1> valid() {
  SystemData<2, 1, 1> s;
  s.G << 0, 1;
  s.U.lo << -1;
  s.U.hi << 1;
  s.X.C = MatX<2>::Zero(2, 1);
  s.X.C(0, 0) = 1;
  s.X.c = VecX::Constant(1, 3.0);
  s.W.Q << 0.1;
  return s;
}
std::string message(const SystemData<2, 1, 1>& s) {
  try {
    validate(s, "toy");
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(SystemValidation, AcceptsValidData) { EXPECT_NO_THROW(validate(valid(), "toy")); }

TEST(SystemValidation, NamesTheOffendingItem) {
  auto s = valid();
  s.U.lo << 2;
  EXPECT_NE(message(s).find("toy.U: lo[0] = 2 > hi[0] = 1"), std::string::npos) << message(s);
  s = valid();
  s.G(1, 0) = NAN;
  EXPECT_NE(message(s).find("toy.G"), std::string::npos);
  s = valid();
  s.W.Q << -1;
  EXPECT_NE(message(s).find("positive semidefinite"), std::string::npos);
  s = valid();
  s.X.c = VecX::Constant(2, 1.0);
  EXPECT_NE(message(s).find("toy.X"), std::string::npos);
  s = valid();
  s.X.C.setZero();
  EXPECT_NE(message(s).find("zero normal"), std::string::npos);
  s = valid();
  s.U.hi << NAN;
  EXPECT_NE(message(s).find("NaN"), std::string::npos);
}

TEST(SystemValidation, RejectsNonSymmetricDisturbanceShape) {
  SystemData<2, 1, 2> s;
  s.G << 0, 1;
  s.U.lo << -1;
  s.U.hi << 1;
  s.W.Q << 1, 0.5, 0, 1;
  EXPECT_THROW(validate(s, "toy"), InvalidInput);
  s.W.Q << 1, 0, 0, 0;  // semidefinite is fine: a flat disturbance set
  EXPECT_NO_THROW(validate(s, "toy"));
}
