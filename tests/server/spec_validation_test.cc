#include "server/spec_validation.h"

#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "core/scene/fidelity.h"
#include "core/scene/protocol.h"
#include "tests/server/test_util.h"

namespace dem {
namespace {

v1::JobSpec Good() {
  v1::JobSpec s;
  s.set_fill(0.3);
  s.set_rpm(15);
  s.set_d(0.004);
  return s;
}

// The error names the field and the allowed range.
void ExpectRefused(const v1::JobSpec& spec, const std::string& field, const std::string& range,
                   const ServerLimits& limits = {}) {
  StatusOr<SimConfig> c = SpecToConfig(spec, limits);
  ASSERT_FALSE(c.ok()) << "accepted a spec with bad " << field;
  EXPECT_EQ(c.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(c.status().message().find(field), std::string::npos) << c.status().message();
  EXPECT_NE(c.status().message().find(range), std::string::npos) << c.status().message();
}

TEST(SpecValidation, DefaultsMatchTheSpec) {
  StatusOr<SimConfig> c = SpecToConfig(Good(), ServerLimits{});
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_DOUBLE_EQ(c->tumbler_radius, 0.07);
  EXPECT_DOUBLE_EQ(c->collision_time, 1e-4);
  EXPECT_DOUBLE_EQ(c->dt(), 2e-6);
  EXPECT_DOUBLE_EQ(c->restitution, 0.87);
  EXPECT_DOUBLE_EQ(c->friction, 0.7);
  EXPECT_DOUBLE_EQ(c->wall_friction, 0.7);
  EXPECT_DOUBLE_EQ(c->density, 1308);
  EXPECT_DOUBLE_EQ(c->outputs.grid_cell, 0.008);
  EXPECT_EQ(c->roughness, 0.0);
  // bench-4mm: N = f (4/3) pi R^3 phi / <v_p>, with <v_p> the mean volume of diameters uniform in
  // [0.95 d, 1.05 d], i.e. (pi/6) d^3 (1 + p^2): 7,698 (the nominal volume would give 7,718).
  const double expected = 0.3 * (4.0 / 3.0) * kPi * std::pow(0.07, 3) * 0.6 /
                          (kPi / 6.0 * std::pow(0.004, 3) * (1 + 0.05 * 0.05));
  EXPECT_EQ(BedParticleCount(*c), std::llround(expected));
  EXPECT_EQ(BedParticleCount(*c), 7698);
}

TEST(SpecValidation, WallFrictionDefaultsToFriction) {
  v1::JobSpec s = Good();
  s.set_friction(0.3);
  StatusOr<SimConfig> c = SpecToConfig(s, ServerLimits{});
  ASSERT_TRUE(c.ok());
  EXPECT_DOUBLE_EQ(c->wall_friction, 0.3);
}

TEST(SpecValidation, FillOutsideRange) {
  v1::JobSpec s = Good();
  s.set_fill(0.0);
  ExpectRefused(s, "fill", "(0, 0.7]");
  s.set_fill(0.71);
  ExpectRefused(s, "fill", "(0, 0.7]");
  s.set_fill(-1);
  ExpectRefused(s, "fill", "(0, 0.7]");
  s.set_fill(0.7);
  EXPECT_TRUE(SpecToConfig(s, ServerLimits{}).ok());
}

TEST(SpecValidation, DiameterNotPositive) {
  v1::JobSpec s = Good();
  s.set_d(0.0);
  ExpectRefused(s, "d =", "[0.0005, 0.008] m");
  s.set_d(-0.004);
  ExpectRefused(s, "d =", "[0.0005, 0.008] m");
  s.set_d(0.0005);  // the lower end itself is allowed (at a fill within the particle limit)
  s.set_fill(0.05);
  EXPECT_TRUE(SpecToConfig(s, ServerLimits{}).ok());
}

TEST(SpecValidation, NegativeRpmAndRoughness) {
  v1::JobSpec s = Good();
  s.set_rpm(-1);
  ExpectRefused(s, "rpm", "[0.5, 60] rpm");
  s = Good();
  s.set_roughness(-0.001);
  ExpectRefused(s, "roughness", "[0.00025, 0.006] m (or 0 for a smooth wall)");
  s.set_roughness(0.002);
  EXPECT_TRUE(SpecToConfig(s, ServerLimits{}).ok());
}

TEST(SpecValidation, NanAndInfinityAnywhere) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (double bad : {nan, inf, -inf}) {
    v1::JobSpec s = Good();
    s.set_fill(bad);
    ExpectRefused(s, "fill", "finite");
    s = Good();
    s.set_roughness(bad);
    ExpectRefused(s, "roughness", "finite");
    s = Good();
    s.set_rpm(bad);
    ExpectRefused(s, "rpm", "finite");
    s = Good();
    s.set_d(bad);
    ExpectRefused(s, "d ", "finite");
    s = Good();
    s.set_collision_time(bad);
    ExpectRefused(s, "collision_time", "finite");
    s = Good();
    s.set_dt_fraction(bad);
    ExpectRefused(s, "dt_fraction", "finite");
    s = Good();
    s.mutable_outputs()->set_grid_cell(bad);
    ExpectRefused(s, "outputs.grid_cell", "finite");
  }
  EXPECT_TRUE(SpecToConfig(Good(), ServerLimits{}).ok())
      << "the same spec with finite values is accepted";
}

TEST(SpecValidation, ParticleCountAboveServerLimit) {
  ServerLimits limits;
  limits.max_bed_particles = 5000;
  v1::JobSpec s = Good();  // 7,718 particles
  StatusOr<SimConfig> c = SpecToConfig(s, limits);
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(c.status().message().find("particle count 7698"), std::string::npos)
      << c.status().message();
  EXPECT_NE(c.status().message().find("limit of 5000"), std::string::npos) << c.status().message();
}

TEST(SpecValidation, WallParticleCountAboveServerLimit) {
  ServerLimits limits;
  limits.max_wall_particles = 100000;
  v1::JobSpec s = Good();
  s.set_roughness(0.00025);  // about a million wall particles
  StatusOr<SimConfig> c = SpecToConfig(s, limits);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("wall particle count"), std::string::npos);
}

TEST(SpecValidation, ThreadsZeroMeansTheServersShare) {
  ServerLimits limits;
  limits.hardware_threads = 3;
  StatusOr<SimConfig> c = SpecToConfig(Good(), limits);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->threads, 3);
  v1::JobSpec s = Good();
  s.set_threads(1);
  EXPECT_EQ(SpecToConfig(s, limits)->threads, 1);
  // More than the share would oversubscribe the cores: capped at the share.
  s.set_threads(8);
  EXPECT_EQ(SpecToConfig(s, limits)->threads, 3);
}

TEST(SpecValidation, EffectiveSpecRecordsEveryDefault) {
  StatusOr<SimConfig> c = SpecToConfig(Good(), ServerLimits{});
  ASSERT_TRUE(c.ok());
  v1::JobSpec e = EffectiveSpec(*c, Good());
  EXPECT_TRUE(e.has_tumbler_diameter());
  EXPECT_DOUBLE_EQ(e.tumbler_diameter(), 0.14);
  EXPECT_DOUBLE_EQ(e.dt_fraction(), 50);
  EXPECT_DOUBLE_EQ(e.outputs().grid_cell(), 0.008);
  // Feeding the effective spec back gives the same config.
  StatusOr<SimConfig> again = SpecToConfig(e, ServerLimits{});
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(BedParticleCount(*again), BedParticleCount(*c));
  EXPECT_DOUBLE_EQ(again->dt(), c->dt());
}

// Warm-up and window left open: sized from the scene's estimated circulation time
// (core/scene/protocol.h); a spec's own values are kept; the effective spec records the derived
// ones.
TEST(SpecValidation, ProtocolDefaultsFollowTheCirculationTime) {
  StatusOr<SimConfig> c = SpecToConfig(Good(), ServerLimits{});
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_DOUBLE_EQ(c->warmup_revolutions, DefaultWarmupRevolutions(*c));
  EXPECT_DOUBLE_EQ(c->sample_revolutions, DefaultSampleRevolutions(*c));
  EXPECT_NEAR(c->sample_revolutions, 1.77, 0.02);  // two band circulations of ~2.8 s, 25% margin
  v1::JobSpec slow = Good();
  slow.set_rpm(7.5);
  StatusOr<SimConfig> s = SpecToConfig(slow, ServerLimits{});
  ASSERT_TRUE(s.ok());
  EXPECT_NEAR(s->sample_revolutions, c->sample_revolutions, 1e-12);  // same in revolutions
  v1::JobSpec no_band = Good();
  no_band.mutable_outputs()->set_band(false);
  EXPECT_DOUBLE_EQ(SpecToConfig(no_band, ServerLimits{})->sample_revolutions, 1.0);
  v1::JobSpec own = Good();
  own.set_warmup_revolutions(0.0);
  own.set_sample_revolutions(0.3);
  StatusOr<SimConfig> o = SpecToConfig(own, ServerLimits{});
  ASSERT_TRUE(o.ok());
  EXPECT_DOUBLE_EQ(o->warmup_revolutions, 0.0);
  EXPECT_DOUBLE_EQ(o->sample_revolutions, 0.3);
  const v1::JobSpec e = EffectiveSpec(*c, Good());
  EXPECT_DOUBLE_EQ(e.warmup_revolutions(), c->warmup_revolutions);
  EXPECT_DOUBLE_EQ(e.sample_revolutions(), c->sample_revolutions);
  // A bad fill is reported as such, not as a protocol that could not be derived.
  v1::JobSpec bad = Good();
  bad.set_fill(0.9);
  ExpectRefused(bad, "fill", "(0, 0.7]");
}

TEST(SpecValidation, ObservableDefaultsAreThePapers) {
  StatusOr<SimConfig> c = SpecToConfig(Good(), ServerLimits{});
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_TRUE(c->outputs.trajectories);
  EXPECT_TRUE(c->outputs.topography);
  EXPECT_TRUE(c->outputs.wall_profiles);
  EXPECT_TRUE(c->outputs.recirculation);
  EXPECT_DOUBLE_EQ(c->outputs.trajectory_height, 0.002);
  const std::vector<double> seeds = {-0.05, -0.04, -0.03, -0.02, -0.01, 0.0};
  ASSERT_EQ(c->outputs.trajectory_seeds_x.size(), seeds.size());
  for (size_t i = 0; i < seeds.size(); ++i)
    EXPECT_NEAR(c->outputs.trajectory_seeds_x[i], seeds[i], 1e-15);
  ASSERT_EQ(c->outputs.topography_planes_y.size(), 3u);
  EXPECT_NEAR(c->outputs.topography_planes_y[0], 0.035, 1e-15);
  EXPECT_EQ(c->outputs.topography_planes_y[1], 0.0);
  EXPECT_NEAR(c->outputs.topography_planes_y[2], -0.035, 1e-15);
}

TEST(SpecValidation, ObservableDefaultsScaleWithTheTumbler) {
  v1::JobSpec s = Good();
  s.set_tumbler_diameter(0.28);
  StatusOr<SimConfig> c = SpecToConfig(s, ServerLimits{});
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_NEAR(c->outputs.trajectory_seeds_x.front(), -0.1, 1e-15);
  EXPECT_NEAR(c->outputs.topography_planes_y.front(), 0.07, 1e-15);
  EXPECT_DOUBLE_EQ(c->outputs.trajectory_height, 0.002);  // a distance from the wall, in mm
}

TEST(SpecValidation, ObservablesNeedTheMeanFields) {
  v1::JobSpec s = Good();
  s.mutable_outputs()->set_mean_fields(false);
  StatusOr<SimConfig> c = SpecToConfig(s, ServerLimits{});
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_FALSE(c->outputs.trajectories);  // unset: follow mean_fields
  EXPECT_FALSE(c->outputs.topography);
  EXPECT_FALSE(c->outputs.wall_profiles);
  EXPECT_TRUE(c->outputs.recirculation);  // from the particles, no field needed
  for (const char* field : {"trajectories", "topography", "wall_profiles"}) {
    v1::JobSpec bad = s;
    const auto* f = bad.outputs().GetDescriptor()->FindFieldByName(field);
    ASSERT_NE(f, nullptr);
    bad.mutable_outputs()->GetReflection()->SetBool(bad.mutable_outputs(), f, true);
    ExpectRefused(bad, std::string("outputs.") + field, "needs outputs.mean_fields");
  }
  s.mutable_outputs()->set_trajectories(false);  // explicitly off is fine
  EXPECT_TRUE(SpecToConfig(s, ServerLimits{}).ok());
}

TEST(SpecValidation, TrajectorySeedsAndHeightInRange) {
  v1::JobSpec s = Good();
  s.mutable_outputs()->add_trajectory_seeds_x(-0.03);
  s.mutable_outputs()->add_trajectory_seeds_x(-0.0685);  // beyond R - h = 0.068
  ExpectRefused(s, "outputs.trajectory_seeds_x[1]", "(-0.068, 0.068) m");
  s.mutable_outputs()->set_trajectory_seeds_x(1, 0.0675);
  StatusOr<SimConfig> c = SpecToConfig(s, ServerLimits{});
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_EQ(c->outputs.trajectory_seeds_x, (std::vector<double>{-0.03, 0.0675}));
  s.mutable_outputs()->set_trajectory_height(0.004);  // now R - h = 0.066
  ExpectRefused(s, "outputs.trajectory_seeds_x[1]", "(-0.066, 0.066) m");

  v1::JobSpec h = Good();
  for (double bad : {0.0, -0.001, 0.036}) {
    h.mutable_outputs()->set_trajectory_height(bad);
    ExpectRefused(h, "outputs.trajectory_height", "(0, 0.035] m");
  }
  h.mutable_outputs()->set_trajectory_height(std::numeric_limits<double>::quiet_NaN());
  ExpectRefused(h, "outputs.trajectory_height", "finite");
  h.mutable_outputs()->set_trajectory_height(0.004);
  EXPECT_TRUE(SpecToConfig(h, ServerLimits{}).ok());
  // Default seeds that a large height leaves no room for are dropped (R - h = 0.045 m).
  h.mutable_outputs()->set_trajectory_height(0.025);
  StatusOr<SimConfig> high = SpecToConfig(h, ServerLimits{});
  ASSERT_TRUE(high.ok()) << high.status().message();
  EXPECT_EQ(high->outputs.trajectory_seeds_x.size(), 5u);
  EXPECT_NEAR(high->outputs.trajectory_seeds_x.front(), -0.04, 1e-15);

  v1::JobSpec many = Good();
  for (int i = 0; i < 65; ++i) many.mutable_outputs()->add_trajectory_seeds_x(-0.001 * (i % 60));
  ExpectRefused(many, "outputs.trajectory_seeds_x", "at most 64");
}

TEST(SpecValidation, TopographyPlanesInsideTheTumbler) {
  v1::JobSpec s = Good();
  s.mutable_outputs()->add_topography_planes_y(0.02);
  s.mutable_outputs()->add_topography_planes_y(-0.07);
  ExpectRefused(s, "outputs.topography_planes_y[1]", "(-0.07, 0.07) m");
  s.mutable_outputs()->set_topography_planes_y(1, -0.0699);
  StatusOr<SimConfig> c = SpecToConfig(s, ServerLimits{});
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_EQ(c->outputs.topography_planes_y, (std::vector<double>{0.02, -0.0699}));
  s.mutable_outputs()->set_topography_planes_y(0, std::numeric_limits<double>::infinity());
  ExpectRefused(s, "outputs.topography_planes_y[0]", "finite");
  v1::JobSpec many = Good();
  for (int i = 0; i < 17; ++i) many.mutable_outputs()->add_topography_planes_y(0.001 * i);
  ExpectRefused(many, "outputs.topography_planes_y", "at most 16");
}

TEST(SpecValidation, EffectiveSpecRecordsTheObservableChoices) {
  v1::JobSpec s = Good();
  s.mutable_outputs()->set_wall_profiles(false);
  StatusOr<SimConfig> c = SpecToConfig(s, ServerLimits{});
  ASSERT_TRUE(c.ok());
  const v1::JobSpec e = EffectiveSpec(*c, s);
  EXPECT_TRUE(e.outputs().has_trajectories() && e.outputs().trajectories());
  EXPECT_TRUE(e.outputs().has_wall_profiles() && !e.outputs().wall_profiles());
  EXPECT_EQ(e.outputs().trajectory_seeds_x_size(), 6);
  EXPECT_EQ(e.outputs().topography_planes_y_size(), 3);
  EXPECT_DOUBLE_EQ(e.outputs().trajectory_height(), 0.002);
  StatusOr<SimConfig> again = SpecToConfig(e, ServerLimits{});
  ASSERT_TRUE(again.ok()) << again.status().message();
  EXPECT_EQ(again->outputs.trajectory_seeds_x, c->outputs.trajectory_seeds_x);
  EXPECT_EQ(again->outputs.topography_planes_y, c->outputs.topography_planes_y);
  EXPECT_FALSE(again->outputs.wall_profiles);
}

TEST(SpecValidation, BandDefaultsAreThePapersScaledWithTheTumbler) {
  StatusOr<SimConfig> c = SpecToConfig(Good(), ServerLimits{});
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_TRUE(c->outputs.band);
  EXPECT_NEAR(c->outputs.band_x_min, -0.04, 1e-15);
  EXPECT_NEAR(c->outputs.band_x_max, -0.03, 1e-15);
  EXPECT_EQ(c->outputs.band_circulations, 2);
  EXPECT_DOUBLE_EQ(c->outputs.band_slab_half_width, 0.006);  // 1.5 d
  v1::JobSpec big = Good();
  big.set_tumbler_diameter(0.28);
  c = SpecToConfig(big, ServerLimits{});
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_NEAR(c->outputs.band_x_min, -0.08, 1e-15);
  EXPECT_NEAR(c->outputs.band_x_max, -0.06, 1e-15);
  EXPECT_DOUBLE_EQ(c->outputs.band_slab_half_width, 0.006);  // particle layers, not scaled
}

TEST(SpecValidation, BandFieldsInRange) {
  auto with = [](auto set) {
    v1::JobSpec s = Good();
    set(s.mutable_outputs());
    return s;
  };
  ExpectRefused(with([](v1::OutputSpec* o) { o->set_band_x_min(-0.07); }), "outputs.band_x_min",
                "(-0.07, 0.07) m");
  ExpectRefused(with([](v1::OutputSpec* o) { o->set_band_x_max(0.08); }), "outputs.band_x_max",
                "(-0.07, 0.07) m");
  ExpectRefused(with([](v1::OutputSpec* o) { o->set_band_x_max(std::nan("")); }),
                "outputs.band_x_max", "finite");
  // -0.02 is above the default band_x_max -0.03: both named.
  const v1::JobSpec crossed = with([](v1::OutputSpec* o) { o->set_band_x_min(-0.02); });
  ExpectRefused(crossed, "outputs.band_x_min = -0.02 m",
                "must be below outputs.band_x_max = -0.03");
  for (uint32_t n : {0u, 11u, 4000000000u})  // the last does not fit an int
    ExpectRefused(with([n](v1::OutputSpec* o) { o->set_band_circulations(n); }),
                  "outputs.band_circulations", "[1, 10]");
  for (double w : {0.001, -0.003, 0.036})
    ExpectRefused(with([w](v1::OutputSpec* o) { o->set_band_slab_half_width(w); }),
                  "outputs.band_slab_half_width",
                  "[0.002, 0.035] m (d / 2 to R / 2, or 0 for 1.5 d)");
  StatusOr<SimConfig> c = SpecToConfig(with([](v1::OutputSpec* o) {
                                         o->set_band_x_min(0.01);
                                         o->set_band_x_max(0.02);
                                         o->set_band_circulations(10);
                                         o->set_band_slab_half_width(0.002);
                                       }),
                                       ServerLimits{});
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_DOUBLE_EQ(c->outputs.band_x_min, 0.01);
  EXPECT_DOUBLE_EQ(c->outputs.band_x_max, 0.02);
  EXPECT_EQ(c->outputs.band_circulations, 10);
  EXPECT_DOUBLE_EQ(c->outputs.band_slab_half_width, 0.002);
}

TEST(SpecValidation, BandNeedsRecirculation) {
  v1::JobSpec s = Good();
  s.mutable_outputs()->set_recirculation(false);
  StatusOr<SimConfig> c = SpecToConfig(s, ServerLimits{});
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_FALSE(c->outputs.band);  // unset: follows recirculation
  s.mutable_outputs()->set_band(true);
  ExpectRefused(s, "outputs.band", "needs outputs.recirculation");
  v1::JobSpec no_fields = Good();
  no_fields.mutable_outputs()->set_mean_fields(false);
  c = SpecToConfig(no_fields, ServerLimits{});
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_TRUE(c->outputs.band);  // from the particles, on the grid only
}

TEST(SpecValidation, EffectiveSpecRecordsTheBand) {
  v1::JobSpec s = Good();
  s.mutable_outputs()->set_band_circulations(3);
  StatusOr<SimConfig> c = SpecToConfig(s, ServerLimits{});
  ASSERT_TRUE(c.ok());
  const v1::JobSpec e = EffectiveSpec(*c, s);
  EXPECT_TRUE(e.outputs().has_band() && e.outputs().band());
  EXPECT_NEAR(e.outputs().band_x_min(), -0.04, 1e-15);
  EXPECT_NEAR(e.outputs().band_x_max(), -0.03, 1e-15);
  EXPECT_EQ(e.outputs().band_circulations(), 3u);
  EXPECT_DOUBLE_EQ(e.outputs().band_slab_half_width(), 0.006);
  StatusOr<SimConfig> again = SpecToConfig(e, ServerLimits{});
  ASSERT_TRUE(again.ok()) << again.status().message();
  EXPECT_EQ(again->outputs.band_x_min, c->outputs.band_x_min);
  EXPECT_EQ(again->outputs.band_slab_half_width, c->outputs.band_slab_half_width);
  EXPECT_EQ(again->outputs.band_circulations, 3);
}

}  // namespace
}  // namespace dem

namespace dem {
namespace {

// Presets set both numerical knobs; an explicit knob overrides its preset value.
TEST(SpecValidationFidelity, PresetsAndOverrides) {
  v1::JobSpec s = Good();
  s.set_fidelity(v1::FIDELITY_FAST);
  StatusOr<SimConfig> c = SpecToConfig(s, ServerLimits{});
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_DOUBLE_EQ(c->collision_time, PresetSetting(FidelityPreset::kFast).collision_time);
  EXPECT_DOUBLE_EQ(c->dt_fraction, PresetSetting(FidelityPreset::kFast).dt_fraction);
  s.set_dt_fraction(40);
  c = SpecToConfig(s, ServerLimits{});
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_DOUBLE_EQ(c->dt_fraction, 40);
  EXPECT_DOUBLE_EQ(c->collision_time, PresetSetting(FidelityPreset::kFast).collision_time);
  s.set_fidelity(static_cast<v1::Fidelity>(7));
  ExpectRefused(s, "fidelity", "REFERENCE (1), BALANCED (2), FAST (3)");
}

// A preset is never refused: on a 1 mm bed, whose stable limit is below the fast preset's 1e-3 s,
// fast gets the limit rounded down (and keeps its dt fraction); an explicit collision time above
// the limit is still refused.
TEST(SpecValidationFidelity, PresetCollisionTimeCappedAtTheSceneLimit) {
  v1::JobSpec s = Good();
  s.set_d(0.001);
  s.set_fill(0.05);
  s.set_fidelity(v1::FIDELITY_FAST);
  StatusOr<SimConfig> c = SpecToConfig(s, ServerLimits{});
  ASSERT_TRUE(c.ok()) << c.status().message();
  const double limit = MaxStableCollisionTime(*c);
  EXPECT_LT(limit, 1e-3);
  EXPECT_LE(c->collision_time, limit);
  EXPECT_GT(c->collision_time, 0.9 * limit);
  EXPECT_DOUBLE_EQ(c->dt_fraction, PresetSetting(FidelityPreset::kFast).dt_fraction);
  s.set_fidelity(v1::FIDELITY_REFERENCE);
  c = SpecToConfig(s, ServerLimits{});
  ASSERT_TRUE(c.ok());
  EXPECT_DOUBLE_EQ(c->collision_time, 1e-4);  // within the limit: the paper's value
  s.set_collision_time(1e-3);
  ExpectRefused(s, "collision_time = 0.001 s", "nearest stable setting");
}

// Too few steps per collision: refused at submission with the nearest stable setting, which itself
// is accepted.
TEST(SpecValidationFidelity, UnderResolvedContactRefusedWithNearestStableSetting) {
  v1::JobSpec s = Good();
  s.set_dt_fraction(5);
  ExpectRefused(s, "dt_fraction = 5", "nearest stable setting: dt_fraction = 10");
  s.set_dt_fraction(10);
  EXPECT_TRUE(SpecToConfig(s, ServerLimits{}).ok());
  // Only `demd run --unchecked-fidelity` (the stability sweep) gets past it.
  ServerLimits unchecked;
  unchecked.check_fidelity = false;
  s.set_dt_fraction(5);
  EXPECT_TRUE(SpecToConfig(s, unchecked).ok());
}

// Too soft: the suggested collision time is the scene's limit rounded down, and is accepted; the
// limit scales with d (a 1 mm bed needs stiffer contacts than a 4 mm one).
TEST(SpecValidationFidelity, SoftContactRefusedWithNearestStableSetting) {
  v1::JobSpec s = Good();
  s.set_collision_time(5e-3);
  StatusOr<SimConfig> refused = SpecToConfig(s, ServerLimits{});
  ASSERT_FALSE(refused.ok());
  const std::string m = refused.status().message();
  EXPECT_NE(m.find("collision_time = 0.005 s"), std::string::npos) << m;
  const std::string key = "nearest stable setting: collision_time = ";
  const size_t at = m.find(key);
  ASSERT_NE(at, std::string::npos) << m;
  const double suggested = std::stod(m.substr(at + key.size()));
  EXPECT_GT(suggested, 1e-3);  // the fast preset stays allowed for bench-4mm
  EXPECT_LT(suggested, 5e-3);
  s.set_collision_time(suggested);
  EXPECT_TRUE(SpecToConfig(s, ServerLimits{}).ok());
  SimConfig small;
  small.d = 0.001;
  SimConfig big;
  big.d = 0.004;
  EXPECT_NEAR(MaxStableCollisionTime(small) / MaxStableCollisionTime(big), 0.25, 1e-12);
}

}  // namespace
}  // namespace dem
