#include "core/scene/protocol.h"

#include <cmath>

#include <gtest/gtest.h>

namespace dem {
namespace {

SimConfig Bench4mm() {
  SimConfig c;
  c.fill = 0.3;
  c.rpm = 15;
  c.d = 0.004;
  return c;
}

double CapFraction(double h) { return h * h * (3.0 - h) / 4.0; }  // cap of height h, radius 1

TEST(Protocol, FillSurfaceHeightCutsTheCapOfThatVolume) {
  EXPECT_NEAR(FillSurfaceHeight(0.5), 0.0, 1e-12);  // half full: the surface through the centre
  for (double f : {0.05, 0.2, 0.3, 0.5, 0.7}) {
    const double z = FillSurfaceHeight(f);
    EXPECT_NEAR(CapFraction(1.0 + z), f, 1e-12) << "fill " << f;
  }
  EXPECT_LT(FillSurfaceHeight(0.2), FillSurfaceHeight(0.3));
  EXPECT_NEAR(FillSurfaceHeight(0.3), -0.2735, 1e-4);  // h = 0.7265: 0.5278 x 2.2735 / 4 = 0.3
}

TEST(Protocol, CirculationTimeIsTheBedArcOverOmegaTimesTheMeasuredFactor) {
  SimConfig c = Bench4mm();
  const double arc = 2.0 * std::acos(-FillSurfaceHeight(0.3));
  EXPECT_NEAR(EstimatedCirculationTime(c), kCirculationFactor * arc / c.omega(), 1e-12);
  // The calibration scene itself: the measured renewal time 2.834 s, within 1%.
  EXPECT_NEAR(EstimatedCirculationTime(c), 2.834, 0.03);
  // Slower rotation, longer trips, in proportion; a fuller bed, a longer arc.
  SimConfig slow = c;
  slow.rpm = 7.5;
  EXPECT_NEAR(EstimatedCirculationTime(slow), 2.0 * EstimatedCirculationTime(c), 1e-12);
  SimConfig full = c;
  full.fill = 0.5;
  EXPECT_NEAR(EstimatedCirculationTime(full), kCirculationFactor * kPi / c.omega(), 1e-12);
  EXPECT_GT(EstimatedCirculationTime(full), EstimatedCirculationTime(c));
}

TEST(Protocol, WarmupIsOneCirculationAndAtLeastHalfARevolution) {
  SimConfig c = Bench4mm();
  const double period = 2.0 * kPi / c.omega();
  EXPECT_NEAR(DefaultWarmupRevolutions(c), EstimatedCirculationTime(c) / period, 1e-12);
  EXPECT_GT(DefaultWarmupRevolutions(c), kMinWarmupRevolutions);
  SimConfig shallow = c;
  shallow.fill = 0.02;  // a short arc: the floor holds
  EXPECT_LT(EstimatedCirculationTime(shallow) / period, kMinWarmupRevolutions);
  EXPECT_DOUBLE_EQ(DefaultWarmupRevolutions(shallow), kMinWarmupRevolutions);
}

TEST(Protocol, SampleWindowHoldsTheBandCirculationsWithMargin) {
  SimConfig c = Bench4mm();
  const double period = 2.0 * kPi / c.omega();
  ASSERT_TRUE(c.outputs.band);
  ASSERT_EQ(c.outputs.band_circulations, 2);
  const double two = DefaultSampleRevolutions(c);
  EXPECT_NEAR(two, kBandWindowMargin * 2.0 * EstimatedCirculationTime(c) / period, 1e-12);
  EXPECT_NEAR(two, 1.77, 0.02);  // bench-4mm: 2 x 2.83 s x 1.25 / 4 s
  c.outputs.band_circulations = 4;
  EXPECT_NEAR(DefaultSampleRevolutions(c), 2.0 * two, 1e-12);
  c.outputs.band = false;  // nothing to wait for: the floor
  EXPECT_DOUBLE_EQ(DefaultSampleRevolutions(c), kMinSampleRevolutions);
  SimConfig shallow = Bench4mm();
  shallow.fill = 0.02;
  EXPECT_DOUBLE_EQ(DefaultSampleRevolutions(shallow), kMinSampleRevolutions);
}

}  // namespace
}  // namespace dem
