// The controller's C ABI (host/ctl_abi/mpic_ctl.h, libmpic_ctl.so): mpic_ctl_create makes a
// controller of exactly the requested (scalar, N, NV) for every scalar and every shape
// (N 2..6 x NV 0..2), and nothing for anything else. The handle's compile-time shape shows in
// mpic_ctl_configure: a configuration of any other size is MPIC_CTL_E_SIZE. The values that
// cross the ABI are the Python tools' tests (tests/python/test_firmware_engine.py).
#include <gtest/gtest.h>

#include <utility>

#include "mpic_ctl.h"

namespace {

/// A zero configuration of (n, nv): invalid, but not by its size when it fits the handle.
mpic_ctl_config sized(int n, int nv) {
  mpic_ctl_config c{};
  c.num_joints = n;
  c.num_virtual = nv;
  return c;
}

TEST(CtlAbi, CreateMakesTheRequestedShapeOfEveryScalar) {
  for (int scalar : {MPIC_CTL_FIXED, MPIC_CTL_FLOAT, MPIC_CTL_DOUBLE}) {
    for (int n = 2; n <= MPIC_CTL_MAX_JOINTS; ++n) {
      for (int nv = 0; nv <= MPIC_CTL_MAX_VIRTUAL; ++nv) {
        mpic_ctl* ctl = mpic_ctl_create(scalar, n, nv);
        ASSERT_NE(ctl, nullptr) << scalar << " " << n << " " << nv;
        for (int n2 = 2; n2 <= MPIC_CTL_MAX_JOINTS; ++n2) {
          for (int nv2 = 0; nv2 <= MPIC_CTL_MAX_VIRTUAL; ++nv2) {
            const mpic_ctl_config c = sized(n2, nv2);
            const int32_t e = mpic_ctl_configure(ctl, &c);
            if (n2 == n && nv2 == nv) {
              EXPECT_NE(e, MPIC_CTL_E_SIZE) << scalar << " " << n << " " << nv;
              EXPECT_NE(e, MPIC_CTL_OK);  // all zero: rate_hz 0
            } else {
              EXPECT_EQ(e, MPIC_CTL_E_SIZE) << scalar << " " << n << "," << nv << " <- " << n2 << "," << nv2;
            }
          }
        }
        mpic_ctl_destroy(ctl);
      }
    }
  }
}

TEST(CtlAbi, CreateRefusesShapesAndScalarsThatAreNotBuilt) {
  for (int scalar : {MPIC_CTL_FIXED, MPIC_CTL_FLOAT, MPIC_CTL_DOUBLE}) {
    for (const auto& nnv : {std::pair{1, 0}, std::pair{7, 1}, std::pair{3, -1}, std::pair{3, 3}, std::pair{0, 0}})
      EXPECT_EQ(mpic_ctl_create(scalar, nnv.first, nnv.second), nullptr) << scalar << " " << nnv.first;
  }
  EXPECT_EQ(mpic_ctl_create(-1, 3, 1), nullptr);
  EXPECT_EQ(mpic_ctl_create(3, 3, 1), nullptr);
  EXPECT_STREQ(mpic_ctl_error_name(MPIC_CTL_E_SIZE), "size");
  EXPECT_STREQ(mpic_ctl_error_name(99), "unknown");
}

}  // namespace
