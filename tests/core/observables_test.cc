// Observables of a job (core/analysis/observables.h, core/analysis/recirculation.h): the streamed
// frame and the final values come from the same computation; what a job does not ask for is not
// computed; the recirculation time of particles with known periods; the near-wall shell.
#include "core/analysis/observables.h"
#include "tests/core/synthetic_fields.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "core/analysis/mean_field_accumulator.h"
#include "core/scene/sim_config.h"

namespace dem {
namespace {

using V3 = Eigen::Vector3d;

// Equal, or both NaN.
void ExpectSame(double a, double b) {
  if (std::isnan(a) || std::isnan(b)) {
    EXPECT_TRUE(std::isnan(a) && std::isnan(b)) << a << " vs " << b;
  } else {
    EXPECT_EQ(a, b);
  }
}

// A simple cubic lattice of spheres (pitch = diameter = a, compacity pi/6) filling the sphere of
// radius R below the plane z = z0 + tan(beta) y; particles within `layer` (vertically) of the
// plane flow downhill at `speed`, the others turn with the tumbler at omega.
Particles TiltedBed(double R, double a, double beta_deg, double z0, double layer, double speed,
                    double omega) {
  Particles p;
  const double t = std::tan(beta_deg * kPi / 180.0);
  const int n = static_cast<int>(R / a) + 1;
  for (int i = -n; i < n; ++i)
    for (int j = -n; j < n; ++j)
      for (int k = -n; k < n; ++k) {
        const V3 x((i + 0.5) * a, (j + 0.5) * a, (k + 0.5) * a);
        if (x.norm() > R - 0.5 * a) continue;
        const double depth = z0 + t * x.y() - x.z();
        if (depth <= 0.0) continue;
        const V3 v = depth < layer ? V3(speed * StreamwiseDirection(beta_deg))
                                   : V3(omega * V3(0.0, -x.z(), x.y()));
        p.Add(x, v, V3::Zero(), a, 1000.0);
      }
  return p;
}

TEST(ObservablesTest, StreamedFrameShowsTheFinalValues) {
  const double R = 0.05, h = 0.005;
  MeanFieldAccumulator acc(R, h);
  acc.Accumulate(TiltedBed(R, 0.5 * h, 30.0, -0.005, 0.01, 0.2, 1.5));
  const FieldFrame frame = acc.Frame(1.0, 2.0);
  SimConfig c;
  c.tumbler_radius = R;
  const Observables o = ComputeObservables(acc.Result(1.0, 2.0), c, nullptr);
  ASSERT_TRUE(o.computed);
  ExpectSame(frame.angle_of_repose_deg, o.angle_of_repose_deg());
  ExpectSame(frame.flowing_layer_thickness_m, o.flowing_layer_thickness_m());
  ExpectSame(frame.surface_speed_m_s, o.surface_speed_m_s());
  // And they are the bed's: a 30 degree surface, a layer about 1 cm deep at the centre (the v_y = 0
  // boundary is blurred by a cell), moving at 0.2 m/s.
  EXPECT_NEAR(frame.angle_of_repose_deg, 30.0, 1.5);
  EXPECT_GT(frame.flowing_layer_thickness_m, 0.007);
  EXPECT_LT(frame.flowing_layer_thickness_m, 0.016);
  EXPECT_NEAR(frame.surface_speed_m_s, 0.2, 0.02);
  EXPECT_EQ(frame.samples, 1);
  EXPECT_EQ(frame.slice_ny, acc.n());
}

// Solid-body rotation everywhere, compacity of a bed tilted at 25 degrees.
MeanFields SolidBodyTiltedBed(double R, double h, double omega) {
  MeanFields f = testing::CentredGrid(R, h);
  const double t = std::tan(25.0 * kPi / 180.0);
  for (int iz = 0; iz < f.nz; ++iz)
    for (int iy = 0; iy < f.ny; ++iy)
      for (int ix = 0; ix < f.nx; ++ix) {
        const size_t k = (static_cast<size_t>(iz) * f.ny + iy) * f.nx + ix;
        const V3 p(f.origin[0] + ix * h, f.origin[1] + iy * h, f.origin[2] + iz * h);
        const V3 v = omega * V3(0.0, -p.z(), p.y());
        for (int a = 0; a < 3; ++a) f.velocity[3 * k + a] = v[a];
        // A ramp two cells wide through 0.3 at the surface: linear, so the iso-line is exact.
        const double zs = t * p.y() - 0.01;
        f.compacity[k] = 0.6 * std::clamp(0.5 - (p.z() - zs) / (2.0 * h), 0.0, 1.0);
      }
  return f;
}

TEST(ObservablesTest, ComputesWhatIsAskedForAndNothingElse) {
  SimConfig c;  // R = 0.07, 15 rpm, the paper's seeds and planes
  const MeanFields f = SolidBodyTiltedBed(c.tumbler_radius, 0.005, c.omega());
  const Observables all = ComputeObservables(f, c, nullptr);
  ASSERT_TRUE(all.computed);
  EXPECT_NEAR(all.angle_of_repose_deg(), 25.0, 0.5);
  ASSERT_EQ(all.trajectories.size(), c.outputs.trajectory_seeds_x.size());
  for (size_t k = 0; k < all.trajectories.size(); ++k) {
    const Trajectory& t = all.trajectories[k];
    EXPECT_DOUBLE_EQ(t.start.x(), c.outputs.trajectory_seeds_x[k]);
    EXPECT_NEAR(t.start.norm(), c.tumbler_radius - c.outputs.trajectory_height, 1e-12);
    ASSERT_TRUE(t.circulated()) << k;
    EXPECT_LT(std::abs(t.drift_m), 1e-6);
    EXPECT_NEAR(t.circulation_time_s, 2.0 * kPi / c.omega(), 0.01 * 2.0 * kPi / c.omega());
  }
  ASSERT_EQ(all.bulk.flowing_layer.planes.size(), 3u);
  EXPECT_DOUBLE_EQ(all.bulk.flowing_layer.planes[0].plane_y_m, 0.035);
  EXPECT_EQ(all.bulk.flowing_layer.planes[1].x_m.size(), static_cast<size_t>(f.nx));
  EXPECT_TRUE(all.wall_profiles_computed);
  EXPECT_FALSE(all.wall_c.profile.distance_m.empty());
  EXPECT_TRUE(std::isnan(all.wall_c.particle_slip.slip_m_s));  // no particles given
  EXPECT_EQ(all.streamwise.x_m.size(), static_cast<size_t>(f.nx));

  SimConfig few = c;
  few.outputs.trajectories = false;
  few.outputs.topography = false;
  few.outputs.wall_profiles = false;
  const Observables some = ComputeObservables(f, few, nullptr);
  EXPECT_TRUE(some.computed);
  ExpectSame(some.angle_of_repose_deg(), all.angle_of_repose_deg());
  ExpectSame(some.flowing_layer_thickness_m(), all.flowing_layer_thickness_m());
  EXPECT_TRUE(some.trajectories.empty());
  EXPECT_TRUE(some.bulk.flowing_layer.planes.empty());
  EXPECT_FALSE(some.wall_profiles_computed);
  EXPECT_TRUE(some.wall_c.profile.distance_m.empty());

  SimConfig none = c;
  none.outputs.mean_fields = false;
  const Observables nothing = ComputeObservables(MeanFields{}, none, nullptr);
  EXPECT_FALSE(nothing.computed);
  EXPECT_TRUE(std::isnan(nothing.angle_of_repose_deg()));
  EXPECT_TRUE(nothing.trajectories.empty());
}

TEST(ObservablesTest, NearWallSnapshotsKeepTheWallShellOnly) {
  const double R = 0.07, d = 0.004;
  Particles p;
  p.Add(V3(0.0, 0.0, -(R - 0.5 * d)), V3(0.1, 0, 0), V3::Zero(), d, 1000.0);     // touching: in
  p.Add(V3(R - 1.4 * 0.5 * d, 0.0, 0.0), V3(0.2, 0, 0), V3::Zero(), d, 1000.0);  // 1.4 radii: in
  p.Add(V3(0.0, R - 2.0 * d, 0.0), V3(0.3, 0, 0), V3::Zero(), d, 1000.0);        // 4 radii: out
  NearWallSnapshots s(R);
  s.Capture(p);
  s.Capture(p);
  EXPECT_EQ(s.snapshots(), 2);
  ASSERT_EQ(s.radius().size(), 4u);
  ASSERT_EQ(s.position().size(), 12u);
  EXPECT_DOUBLE_EQ(s.velocity()[0], 0.1);
  EXPECT_DOUBLE_EQ(s.velocity()[3], 0.2);
  EXPECT_DOUBLE_EQ(s.radius()[0], 0.5 * d);
}

// Three particles over 10 s, sampled every 10 ms, reordered at every snapshot as a neighbour-list
// rebuild would: id 0 enters the layer every 1 s (in it at the start, so its first entry is
// unknown), id 1 every 2 s, id 2 enters at 1 s and then hovers between the two thresholds with
// short dips out of the layer (shorter than 0.1 revolution, 0.63 s: not trips through the bed).
TEST(RecirculationTest, MeanIntervalBetweenEntriesPerParticle) {
  const double omega = 1.0, R = 0.1;  // omega R = 0.1 m/s: enter above 0.05, leave below 0.025
  RecirculationTracker tracker(omega, R);
  Particles p;
  for (int i = 0; i < 3; ++i)
    p.Add(V3(0.01 * i, 0.02, -0.05), V3::Zero(), V3::Zero(), 0.004, 1000.0);
  for (int k = 0; k < 1000; ++k) {
    p.Permute({2, 1, 0});
    for (size_t j = 0; j < p.size(); ++j) {
      const V3& x = p.x[j];
      const V3 solid = omega * V3(0.0, -x.z(), x.y());
      double extra = 0.0;  // speed relative to the solid body, m/s
      switch (p.id[j]) {
        case 0: extra = k % 100 < 30 ? 0.2 : 0.0; break;
        case 1: extra = (k + 50) % 200 < 30 ? 0.2 : 0.0; break;
        default:  // dips out for 10 ms every 0.5 s, hovers between the thresholds otherwise
          extra = k < 100 || k % 50 == 0 ? 0.0 : (k % 2 == 0 ? 0.06 : 0.03);
          break;
      }
      p.v[j] = solid + V3(0.0, -extra, 0.0);
    }
    tracker.Observe(p, 0.01 * k);
  }
  EXPECT_EQ(tracker.observations(), 1000);
  const Recirculation r = tracker.Result();
  EXPECT_EQ(r.complete_trips_particles, 2);
  EXPECT_EQ(r.intervals, 8 + 4);  // entries at 1..9 s and at 1.5, 3.5, 5.5, 7.5, 9.5 s
  EXPECT_NEAR(r.complete_trips_time_s, 0.5 * (1.0 + 2.0), 1e-9);
  // The renewal estimate: the 3 particles, 9 + 5 + 1 entries after the first 0.1 revolution
  // (0.63 s, the first observation at least 2 pi / 10 s in), W = 9.99 - 0.63 s.
  EXPECT_EQ(r.particles, 3);
  EXPECT_EQ(r.entries, 15);
  EXPECT_EQ(r.particles_entered, 3);
  EXPECT_NEAR(r.window_s, 9.36, 1e-9);
  EXPECT_NEAR(r.time_s, 3.0 * 9.36 / 15.0, 1e-9);
  EXPECT_GT(r.time_se_s, 0.0);
}

// One entry, at 0.51 s: within the first 0.1 revolution (0.63 s), so no entry is counted in W.
TEST(RecirculationTest, NoSecondEntryGivesNaN) {
  RecirculationTracker tracker(1.0, 0.1);
  Particles p;
  p.Add(V3(0.0, 0.0, -0.05), V3::Zero(), V3::Zero(), 0.004, 1000.0);
  for (int k = 0; k < 100; ++k) {
    p.v[0] = V3(0.0, 0.05, 0.0) + (k > 50 ? V3(0.0, -0.3, 0.0) : V3::Zero());
    tracker.Observe(p, 0.01 * k);
  }
  const Recirculation r = tracker.Result();
  EXPECT_TRUE(std::isnan(r.complete_trips_time_s));
  EXPECT_EQ(r.complete_trips_particles, 0);
  EXPECT_TRUE(std::isnan(r.time_s));
  EXPECT_EQ(r.entries, 0);
  EXPECT_EQ(r.particles, 1);
}

}  // namespace
}  // namespace dem
