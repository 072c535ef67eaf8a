// Mean-field analysis on synthetic fields whose answers are known (issue 5 item 6): closed
// trajectories in solid-body rotation, a prescribed axial drift, the angle of repose of a tilted
// bed, the topography of a synthetic flowing layer, surface and streamwise velocities, and the slip
// velocity by extrapolation and from particles.
#include "core/analysis/field_analysis.h"
#include "tests/core/synthetic_fields.h"

#include <algorithm>
#include <cmath>
#include <functional>

#include <gtest/gtest.h>

namespace dem {
namespace {

constexpr double kPiT = 3.14159265358979323846;
constexpr double kR = 0.07;                          // tumbler radius, m
constexpr double kOmega = 15.0 * 2.0 * kPiT / 60.0;  // 15 rpm, rad/s

using V3 = Eigen::Vector3d;

MeanFields MakeGrid(double h, bool sample_outside = true) {
  return testing::CentredGrid(kR, h, sample_outside);
}

// Sets velocity and compacity at every node from functions of the node position.
void Fill(MeanFields& f, const std::function<V3(const V3&)>& velocity,
          const std::function<double(const V3&)>& compacity) {
  for (int iz = 0; iz < f.nz; ++iz)
    for (int iy = 0; iy < f.ny; ++iy)
      for (int ix = 0; ix < f.nx; ++ix) {
        const size_t k = (static_cast<size_t>(iz) * f.ny + iy) * f.nx + ix;
        const V3 p(f.origin[0] + ix * f.spacing, f.origin[1] + iy * f.spacing,
                   f.origin[2] + iz * f.spacing);
        if (velocity) {
          const V3 v = velocity(p);
          for (int a = 0; a < 3; ++a) f.velocity[3 * k + a] = v[a];
        }
        if (compacity) f.compacity[k] = compacity(p);
      }
}

V3 SolidBody(const V3& p) { return kOmega * V3(0.0, -p.z(), p.y()); }

// 0.6 well below z_s, 0 well above, 0.3 at z_s: a linear ramp of width w (w -> 0: a step).
double Ramp(double z, double zs, double w) {
  if (w <= 0.0) return z < zs ? 0.6 : 0.0;
  return 0.6 * std::clamp(0.5 - (z - zs) / w, 0.0, 1.0);
}

TEST(FieldAnalysisTest, TrilinearInterpolationIsExactForLinearFields) {
  MeanFields f = MakeGrid(0.005);
  const Eigen::Matrix3d a = (Eigen::Matrix3d() << 1, 2, -3, 0.5, -1, 4, 2, 0, 1).finished();
  const V3 b(0.1, -0.2, 0.3);
  Fill(
      f, [&](const V3& p) { return V3(a * p + b); },
      [](const V3& p) { return 0.3 + 2.0 * p.x() - p.z(); });
  const MeanFieldSampler s(f);
  ASSERT_TRUE(s.well_formed());
  for (const V3& p : {V3(0.0123, -0.0211, 0.0017), V3(-0.031, 0.0049, -0.0333), V3(0, 0, 0)}) {
    EXPECT_NEAR((s.Velocity(p) - (a * p + b)).norm(), 0.0, 1e-12);
    EXPECT_NEAR(s.Compacity(p), 0.3 + 2.0 * p.x() - p.z(), 1e-12);
  }
  // Outside the sphere the cells are invalid, and beyond the grid there is nothing.
  EXPECT_TRUE(std::isnan(s.Compacity(V3(0.069, 0.069, 0.0))));
  EXPECT_TRUE(std::isnan(s.Velocity(V3(0.0, 0.0, 1.0)).x()));
  EXPECT_TRUE(std::isnan(s.Velocity(V3(0.0, 0.0, 0.0 / 0.0)).x()));
}

TEST(FieldAnalysisTest, UnsampledCellsAreLeftOutAndTheRestRenormalised) {
  MeanFields f = MakeGrid(0.005);
  Fill(
      f, [](const V3&) { return V3(1.0, 0.0, 0.0); }, [](const V3&) { return 0.5; });
  // The node at the origin: empty (no samples) and carrying a bogus velocity.
  const int c = f.nx / 2;
  const size_t k = (static_cast<size_t>(c) * f.ny + c) * f.nx + c;
  f.samples[k] = 0;
  f.velocity[3 * k] = 100.0;
  f.compacity[k] = 0.0;             // empty and valid: a measured 0
  const MeanFieldSampler lax(f);    // min_weight 0.5
  const V3 p(0.003, 0.003, 0.003);  // weight 0.4^3 = 0.064 on the empty node
  EXPECT_NEAR(lax.Velocity(p).x(), 1.0, 1e-12);
  // The empty node still counts for compacity.
  EXPECT_NEAR(lax.Compacity(p), 0.5 * (1.0 - 0.064), 1e-12);
  const MeanFieldSampler strict(f, SamplingOptions{.min_weight = 1.0});
  EXPECT_TRUE(std::isnan(strict.Velocity(p).x()));
  EXPECT_NEAR(strict.Velocity(V3(0.005, 0.003, 0.003)).x(), 1.0, 1e-12);  // stencil beside it
  const V3 q(0.001, 0.001, 0.001);  // 0.8^3 = 0.512 on the empty node: less than half usable
  EXPECT_TRUE(std::isnan(lax.Velocity(q).x()));

  // A point on the last node: the corners beyond the grid carry no weight and must not veto it.
  MeanFields small;
  small.nx = small.ny = small.nz = 3;
  small.spacing = 0.01;
  small.velocity.assign(81, 2.0);
  small.compacity.assign(27, 0.4);  // valid and samples empty: all valid, all sampled
  const MeanFieldSampler edge(small, SamplingOptions{.min_weight = 1.0});
  EXPECT_NEAR(edge.Velocity(V3(0.02, 0.02, 0.02)).z(), 2.0, 1e-15);
  EXPECT_NEAR(edge.Compacity(V3(0.02, 0.0, 0.013)), 0.4, 1e-15);
  EXPECT_TRUE(std::isnan(edge.Compacity(V3(0.0201, 0.0, 0.0))));

  MeanFields bad = f;
  bad.compacity.pop_back();
  const MeanFieldSampler broken(bad);
  EXPECT_FALSE(broken.well_formed());
  EXPECT_TRUE(std::isnan(broken.Compacity(V3::Zero())));
}

TEST(FieldAnalysisTest, SolidBodyRotationGivesClosedTrajectories) {
  MeanFields f = MakeGrid(0.005);
  Fill(f, SolidBody, nullptr);
  const std::vector<V3> seeds = TrajectorySeeds({-0.03, 0.0, 0.045}, kR, 0.002);
  ASSERT_EQ(seeds.size(), 3u);
  EXPECT_NEAR(seeds[0].norm(), kR - 0.002, 1e-15);
  for (const V3& seed : seeds) {
    const Trajectory t = IntegrateTrajectory(f, seed);
    ASSERT_TRUE(t.circulated()) << seed.transpose();
    EXPECT_LT(std::abs(t.drift_m), 1e-6);
    EXPECT_LT(std::abs(t.displacement_m), 1e-6);
    EXPECT_NEAR(t.circulation_time_s, 2.0 * kPiT / kOmega, 1e-4 * 2.0 * kPiT / kOmega);
    EXPECT_LT(t.closure_m, 1e-6);
    EXPECT_NEAR(t.path.back().y(), 0.0, 1e-15);
    // Went round: the top of the circle at +r.
    double top = -1.0;
    for (const V3& p : t.path) top = std::max(top, p.z());
    EXPECT_NEAR(top, -seed.z(), 1e-4);
  }
}

TEST(FieldAnalysisTest, SolidBodyRotationStaysClosedNearTheMaskedWall) {
  // Cells cut by the wall, and empty outside it: the seed's stencil is partly missing.
  MeanFields f = MakeGrid(0.008, /*sample_outside=*/false);
  Fill(f, SolidBody, nullptr);
  for (const V3& seed : TrajectorySeeds({-0.03, 0.01}, kR, 0.004)) {
    const Trajectory t = IntegrateTrajectory(f, seed);
    ASSERT_TRUE(t.circulated()) << seed.transpose();
    EXPECT_LT(std::abs(t.drift_m), 1e-6);
    EXPECT_NEAR(t.circulation_time_s, 2.0 * kPiT / kOmega, 1e-3 * 2.0 * kPiT / kOmega);
  }
}

TEST(FieldAnalysisTest, PrescribedAxialDriftIsReturnedPolewardPositive) {
  const double c = 0.001;  // m/s towards +x
  MeanFields f = MakeGrid(0.005);
  Fill(
      f, [&](const V3& p) { return V3(SolidBody(p) + V3(c, 0, 0)); }, nullptr);
  const double period = 2.0 * kPiT / kOmega;
  // x < 0: +x is towards the equator, so the drift is negative; x > 0: poleward, positive.
  for (const double x0 : {-0.03, 0.02}) {
    const V3 seed = TrajectorySeeds({x0}, kR, 0.002).at(0);
    const Trajectory t = IntegrateTrajectory(f, seed);
    ASSERT_TRUE(t.circulated());
    const double expected = (x0 < 0 ? -1.0 : 1.0) * c * period;
    EXPECT_NEAR(t.drift_m, expected, 1e-4 * std::abs(expected)) << x0;
    EXPECT_NEAR(t.displacement_m, expected, 1e-4 * std::abs(expected)) << x0;
  }
}

TEST(FieldAnalysisTest, AxialExcursionWithoutNetDriftGivesDisplacementOnly) {
  // v_x = a y: x goes out while y > 0 (rising with the bed) and comes back while y < 0.
  const double a = 0.05;  // 1/s
  MeanFields f = MakeGrid(0.005);
  Fill(
      f, [&](const V3& p) { return V3(SolidBody(p) + V3(a * p.y(), 0, 0)); }, nullptr);
  const V3 seed = TrajectorySeeds({-0.03}, kR, 0.002).at(0);
  const double r = -seed.z();
  const Trajectory t = IntegrateTrajectory(f, seed);
  ASSERT_TRUE(t.circulated());
  // y = r sin(omega t): x - x0 = (a r / omega)(1 - cos(omega t)), largest 2 a r / omega at
  // half-way, towards +x, i.e. equatorward from x0 < 0.
  EXPECT_NEAR(t.displacement_m, -2.0 * a * r / kOmega, 1e-6);
  EXPECT_LT(std::abs(t.drift_m), 1e-6);
}

TEST(FieldAnalysisTest, TrajectoryLeavingTheFieldIsNotACirculation) {
  MeanFields f = MakeGrid(0.005);
  Fill(
      f, [](const V3&) { return V3(0.0, 0.0, -0.1); }, nullptr);  // straight down, out of the grid
  const Trajectory t = IntegrateTrajectory(f, V3(0.0, 0.0, -0.05));
  EXPECT_EQ(t.end, TrajectoryEnd::kLeftField);
  EXPECT_TRUE(std::isnan(t.drift_m));
  EXPECT_TRUE(std::isnan(t.circulation_time_s));
}

TEST(FieldAnalysisTest, TiltedBedGivesItsAngleOfRepose) {
  const double beta = 28.0, z0 = -0.02;
  const double slope = std::tan(beta * kPiT / 180.0);
  for (const double width_cells : {4.0, 0.0}) {  // smooth ramp, then a sharp step
    MeanFields f = MakeGrid(0.005);
    Fill(f, nullptr,
         [&](const V3& p) { return Ramp(p.z(), z0 + slope * p.y(), width_cells * 0.005); });
    const AngleOfRepose a = ComputeAngleOfRepose(f, kR);
    EXPECT_EQ(a.fit_points, 17);  // |y| <= 0.042 on a 5 mm grid
    if (width_cells > 0.0) {
      // The ramp spans the nodes around the crossing: the trilinear crossing is exact.
      EXPECT_NEAR(a.angle_deg, beta, 1e-9);
      EXPECT_NEAR(a.z0_m, z0, 1e-12);
      EXPECT_LT(a.rms_residual_m, 1e-12);
    } else {
      // A step is located at mid-cell: within half a cell per column.
      EXPECT_NEAR(a.angle_deg, beta, 1.0);
      EXPECT_NEAR(a.z0_m, z0, 0.0025);
    }
    // The profile covers the surface out to the wall region on both sides.
    int defined = 0;
    for (double z : a.profile.z_m) defined += std::isfinite(z) ? 1 : 0;
    EXPECT_GE(defined, 22);
  }
}

// A layer flowing downstream (v_y < 0) between the free surface and a lower boundary, the bed below
// it rising (v_y > 0); v_y is linear in depth so that its zero is known exactly.
struct SyntheticLayer {
  double beta = 28.0, z0 = -0.02, curvature = 2.0, thickness = 0.012, shear = 20.0;
  double Surface(double x, double y) const {
    return z0 + std::tan(beta * kPiT / 180.0) * y - curvature * x * x;
  }
  double Lower(double x, double y) const {
    return Surface(x, y) - thickness * (1.0 - (x / kR) * (x / kR));
  }
  MeanFields Make(double h) const {
    MeanFields f = MakeGrid(h);
    Fill(
        f, [&](const V3& p) { return V3(0.0, shear * (Lower(p.x(), p.y()) - p.z()), 0.0); },
        [&](const V3& p) { return Ramp(p.z(), Surface(p.x(), p.y()), 4.0 * h); });
    return f;
  }
};

TEST(FieldAnalysisTest, SyntheticLayerGivesItsTopography) {
  const SyntheticLayer layer;
  const MeanFields f = layer.Make(0.005);
  const FlowingLayer fl = ComputeFlowingLayer(f);
  ASSERT_EQ(fl.planes.size(), 3u);
  // Columns with a lower boundary: downstream the bed under the layer is shallow and the boundary
  // soon runs into the cells the wall cuts.
  const int min_lower[3] = {21, 23, 5};
  for (int plane = 0; plane < 3; ++plane) {
    const Topography& t = fl.planes[plane];
    int surfaces = 0, lowers = 0;
    double err_surface = 0.0, err_lower = 0.0;
    for (size_t i = 0; i < t.x_m.size(); ++i) {
      if (std::isfinite(t.surface_z_m[i])) {
        err_surface = std::max(err_surface,
                               std::abs(t.surface_z_m[i] - layer.Surface(t.x_m[i], t.plane_y_m)));
        ++surfaces;
      }
      if (std::isfinite(t.lower_z_m[i])) {
        err_lower =
            std::max(err_lower, std::abs(t.lower_z_m[i] - layer.Lower(t.x_m[i], t.plane_y_m)));
        ++lowers;
      }
    }
    EXPECT_LT(err_surface, 1e-12) << t.plane_y_m;
    EXPECT_LT(err_lower, 1e-12) << t.plane_y_m;
    EXPECT_GE(surfaces, 13) << t.plane_y_m;
    EXPECT_GE(lowers, min_lower[plane]) << t.plane_y_m;
  }
  EXPECT_NEAR(fl.centre_surface_z_m, layer.z0, 1e-12);
  EXPECT_NEAR(fl.centre_thickness_m, layer.thickness, 1e-12);
}

TEST(FieldAnalysisTest, LowerBoundaryNeedsAFlowingLayerAtTheSurface) {
  SyntheticLayer layer;
  MeanFields f = layer.Make(0.005);
  // The whole bed rises: no layer, no boundary.
  Fill(
      f, [](const V3&) { return V3(0.0, 0.1, 0.0); }, nullptr);
  const FlowingLayer fl = ComputeFlowingLayer(f);
  EXPECT_NEAR(fl.centre_surface_z_m, layer.z0, 1e-12);
  EXPECT_TRUE(std::isnan(fl.centre_lower_z_m));
  EXPECT_TRUE(std::isnan(fl.centre_thickness_m));
}

TEST(FieldAnalysisTest, SurfaceSpeedAndStreamwiseProfile) {
  const SyntheticLayer layer;
  const double h = 0.005, u0 = 0.3;
  MeanFields f = layer.Make(h);
  const V3 e_s = StreamwiseDirection(layer.beta);
  EXPECT_NEAR(e_s.dot(SurfaceNormal(layer.beta)), 0.0, 1e-15);
  // Streamwise speed U(x) = u0 (1 - (x / R)^2), with a small cross-stream part that |v| includes.
  auto u = [&](double x) { return u0 * (1.0 - (x / kR) * (x / kR)); };
  Fill(
      f, [&](const V3& p) { return V3(u(p.x()) * e_s + V3(0.01, 0, 0)); }, nullptr);
  const SurfaceSpeed s = ComputeSurfaceSpeed(f, layer.beta);
  EXPECT_EQ(s.columns, 9);
  const double mean_u = (u(-h) + u(0.0) + u(h)) / 3.0;
  EXPECT_NEAR(s.streamwise_m_s, mean_u, 1e-12);
  const double mean_speed = (2.0 * std::hypot(u(h), 0.01) + std::hypot(u(0.0), 0.01)) / 3.0;
  EXPECT_NEAR(s.speed_m_s, mean_speed, 1e-12);

  const StreamwiseProfile prof = ComputeStreamwiseProfile(f, layer.beta);
  int defined = 0;
  double err = 0.0;
  for (size_t i = 0; i < prof.x_m.size(); ++i) {
    if (!std::isfinite(prof.streamwise_m_s[i])) continue;
    ++defined;
    err = std::max(err, std::abs(prof.streamwise_m_s[i] - u(prof.x_m[i])));
    EXPECT_NEAR(prof.z_m[i], layer.Surface(prof.x_m[i], 0.0) - 0.002, 1e-12);
  }
  EXPECT_LT(err, 1e-12);
  EXPECT_GE(defined, 21);
}

TEST(FieldAnalysisTest, WallLinesLieInThePlaneBelowTheSurface) {
  const SurfacePlane plane{28.0, -0.02};
  const V3 n = SurfaceNormal(plane.angle_deg);
  const double c = plane.z0_m * std::cos(28.0 * kPiT / 180.0) - 0.002;
  for (const double phi : {-45.0, 0.0, 45.0}) {
    const WallLine l = MakeWallLine(kR, plane, phi);
    EXPECT_NEAR(l.wall_point.norm(), kR, 1e-15);
    EXPECT_NEAR(n.dot(l.wall_point), c, 1e-15);  // 2 mm below the surface, along the normal
    EXPECT_NEAR(n.dot(l.inward), 0.0, 1e-15);
    EXPECT_NEAR(n.dot(l.tangent), 0.0, 1e-15);
    EXPECT_NEAR(l.inward.dot(l.tangent), 0.0, 1e-15);
    EXPECT_LT(l.wall_point.x(), 0.0);                          // the x < 0 pole's side
    EXPECT_GT(l.tangent.dot(StreamwiseDirection(28.0)), 0.0);  // positive downstream
  }
  // b: the wall parallel to the flow; c: downstream of b.
  const WallLine b = MakeWallLine(kR, plane, 0.0);
  EXPECT_NEAR((b.tangent - StreamwiseDirection(28.0)).norm(), 0.0, 1e-15);
  EXPECT_LT(MakeWallLine(kR, plane, 45.0).wall_point.y(), b.wall_point.y());
  EXPECT_FALSE(MakeWallLine(kR, SurfacePlane{28.0, -0.09}, 0.0).wall_point.allFinite());
}

TEST(FieldAnalysisTest, SlipExtrapolationOfALinearProfileReturnsTheWallValue) {
  // Profile measured from 5 mm (the first whole cube) outwards: v = 0.12 + 8 x_w.
  std::vector<double> xw, v;
  for (int i = 0; i <= 20; ++i) {
    xw.push_back(0.001 * i);
    v.push_back(i < 5 ? 0.0 / 0.0 : 0.12 + 8.0 * 0.001 * i);
  }
  const SlipFit fit = SlipByExtrapolation(xw, v, 0.004);
  EXPECT_EQ(fit.points, 5);  // 5..9 mm
  EXPECT_NEAR(fit.slip_m_s, 0.12, 1e-12);
  EXPECT_NEAR(fit.shear_1_s, 8.0, 1e-9);
  EXPECT_TRUE(std::isnan(SlipByExtrapolation({0.005}, {0.1}, 0.004).slip_m_s));
}

TEST(FieldAnalysisTest, WallProfileOfALinearFieldExtrapolatesToItsWallValue) {
  MeanFields f = MakeGrid(0.005);
  const Eigen::Matrix3d a = (Eigen::Matrix3d() << 0, 3, 1, -2, 0, 5, 4, -1, 0).finished();
  const V3 b(0.05, -0.3, -0.1);
  Fill(
      f, [&](const V3& p) { return V3(a * p + b); }, nullptr);
  const SurfacePlane plane{28.0, -0.02};
  const WallProfiles w = ComputeWallProfiles(f, kR, plane);
  for (const WallProfile* p : {&w.a, &w.b, &w.c}) {
    const V3 at_wall = a * p->line.wall_point + b;
    EXPECT_NEAR(p->slip.slip_m_s, at_wall.dot(p->line.tangent), 1e-12) << p->angle_deg;
    EXPECT_GE(p->slip.points, 2) << p->angle_deg;
    // Whole cubes only: the profile starts away from the wall.
    ASSERT_FALSE(p->velocity_m_s.empty());
    EXPECT_TRUE(std::isnan(p->velocity_m_s.front())) << p->angle_deg;
    int defined = 0;
    for (double v : p->velocity_m_s) defined += std::isfinite(v) ? 1 : 0;
    EXPECT_GE(defined, 8) << p->angle_deg;
  }
  EXPECT_DOUBLE_EQ(w.c.angle_deg, 45.0);
}

TEST(FieldAnalysisTest, SlipFromParticlesAveragesTheNearWallOnesAtLineC) {
  const SurfacePlane plane{28.0, -0.02};
  const WallLine c = MakeWallLine(kR, plane, 45.0, WallLineOptions{.depth_m = 0.0});
  const V3 n = SurfaceNormal(plane.angle_deg);
  std::vector<double> pos, vel, rad;
  auto add = [&](const V3& p, const V3& v, double r) {
    for (int a = 0; a < 3; ++a) {
      pos.push_back(p[a]);
      vel.push_back(v[a]);
    }
    rad.push_back(r);
  };
  const double r = 0.002;
  // Selected: centre 1.2 r from the wall (along the line), 1 mm and 3 mm below the surface, and 3
  // mm along the tangent; their tangential speeds 0.10, 0.20, 0.30 (plus a normal part, ignored).
  const V3 base = c.wall_point + 1.2 * r * c.inward;
  add(base - 0.001 * n, 0.10 * c.tangent + 0.05 * c.inward, r);
  add(base - 0.003 * n, 0.20 * c.tangent, r);
  V3 lateral = base - 0.001 * n + 0.003 * c.tangent;
  lateral *= (kR - 1.2 * r) / lateral.norm();  // keep it 1.2 r from the wall
  add(lateral, 0.30 * c.tangent, r);
  // Left out: too far from the wall, above the surface, too deep, off to the side, at line a.
  add(c.wall_point + 2.0 * r * c.inward - 0.001 * n, 9.0 * c.tangent, r);
  add(base + 0.001 * n, 9.0 * c.tangent, r);
  add(base - 0.006 * n, 9.0 * c.tangent, r);
  V3 far = base - 0.001 * n + 0.02 * c.tangent;
  far *= (kR - 1.2 * r) / far.norm();
  add(far, 9.0 * c.tangent, r);
  const WallLine a = MakeWallLine(kR, plane, -45.0, WallLineOptions{.depth_m = 0.0});
  add(a.wall_point + 1.2 * r * a.inward - 0.001 * n, 9.0 * c.tangent, r);
  const ParticleSlip s = SlipFromParticles(pos, vel, rad, kR, plane, 45.0);
  EXPECT_EQ(s.count, 3);
  EXPECT_NEAR(s.slip_m_s, 0.20, 1e-12);
  const ParticleSlip none = SlipFromParticles({}, {}, {}, kR, plane, 45.0);
  EXPECT_EQ(none.count, 0);
  EXPECT_TRUE(std::isnan(none.slip_m_s));
}

}  // namespace
}  // namespace dem
