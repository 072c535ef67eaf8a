#include "server/result_writer.h"

#include <gtest/gtest.h>

#include "server/spec_validation.h"
#include "tests/server/test_util.h"

namespace dem {
namespace {

RunOutput SyntheticOutput(int n) {
  RunOutput out;
  out.particle_count = n;
  out.wall_particle_count = 7;
  out.steps = 1234;
  out.simulated_time_s = 0.5;
  out.wall_time_s = 2.0;
  out.particle_steps_per_second = 617.0 * n;
  out.max_overlap_ratio = 0.012;
  out.kinetic_energy_j = 3.5e-4;
  for (int i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) {
      out.position.push_back(0.001 * i + a);
      out.velocity.push_back(-0.01 * i - a);
      out.angular_velocity.push_back(0.0);
    }
    out.diameter.push_back(0.004 + 1e-6 * i);
  }
  MeanFields& f = out.fields;
  f.nx = 4;
  f.ny = 3;
  f.nz = 2;
  f.spacing = 0.01;
  f.origin[0] = -0.015;
  f.origin[1] = -0.01;
  f.origin[2] = -0.005;
  f.window_start_s = 1.0;
  f.window_end_s = 2.0;
  const int cells = f.nx * f.ny * f.nz;
  for (int c = 0; c < cells; ++c) {
    f.compacity.push_back(0.01 * c);
    f.samples.push_back(c);
    f.valid.push_back(c % 2);
    for (int a = 0; a < 3; ++a) f.velocity.push_back(c + 0.1 * a);
  }
  return out;
}

TEST(ResultWriter, WritesTheDocumentedLayout) {
  testing::TempDir dir;
  const std::string path = dir / "r.h5";
  v1::JobSpec spec = testing::TinySpec();
  auto config = SpecToConfig(spec, ServerLimits{});
  ASSERT_TRUE(config.ok());
  ASSERT_TRUE(WriteResultFile(path, EffectiveSpec(*config, spec), *config, SyntheticOutput(5)).ok());
  EXPECT_FALSE(std::filesystem::exists(path + ".partial"));

  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "spec", "fill"), 0.05);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "spec", "tumbler_diameter"), 0.14);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "spec", "outputs.grid_cell"), 0.016);
  EXPECT_EQ(testing::ReadIntAttr(f, "summary", "particle_count"), 5);
  EXPECT_EQ(testing::ReadIntAttr(f, "summary", "wall_particle_count"), 7);
  EXPECT_EQ(testing::ReadIntAttr(f, "summary", "steps"), 1234);
  EXPECT_EQ(testing::ReadIntAttr(f, "summary", "complete"), 1);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "summary", "kinetic_energy_J"), 3.5e-4);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "summary", "max_overlap_ratio"), 0.012);
  EXPECT_EQ(testing::DatasetDims(f, "/particles/position"), (std::vector<hsize_t>{5, 3}));
  EXPECT_EQ(testing::DatasetDims(f, "/particles/velocity"), (std::vector<hsize_t>{5, 3}));
  EXPECT_EQ(testing::DatasetDims(f, "/particles/diameter"), (std::vector<hsize_t>{5}));
  std::vector<double> pos = testing::ReadDoubles(f, "/particles/position");
  EXPECT_DOUBLE_EQ(pos[3 * 4 + 2], 0.004 + 2);
  EXPECT_EQ(testing::DatasetDims(f, "/fields/velocity"), (std::vector<hsize_t>{2, 3, 4, 3}));
  EXPECT_EQ(testing::DatasetDims(f, "/fields/compacity"), (std::vector<hsize_t>{2, 3, 4}));
  std::vector<double> x = testing::ReadDoubles(f, "/fields/x");
  ASSERT_EQ(x.size(), 4u);
  EXPECT_DOUBLE_EQ(x[3], -0.015 + 0.03);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "/fields/compacity", "spacing"), 0.01);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "/fields/compacity", "window_end_s"), 2.0);
  std::vector<double> comp = testing::ReadDoubles(f, "/fields/compacity");
  EXPECT_DOUBLE_EQ(comp[(1 * 3 + 2) * 4 + 3], 0.01 * 23);
  H5Fclose(f);
}

TEST(ResultWriter, SkipsWhatWasNotAskedFor) {
  testing::TempDir dir;
  const std::string path = dir / "r.h5";
  v1::JobSpec spec = testing::TinySpec();
  spec.mutable_outputs()->set_final_particles(false);
  spec.mutable_outputs()->set_mean_fields(false);
  auto config = SpecToConfig(spec, ServerLimits{});
  ASSERT_TRUE(config.ok());
  ASSERT_TRUE(WriteResultFile(path, EffectiveSpec(*config, spec), *config, SyntheticOutput(5)).ok());
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  EXPECT_EQ(H5Lexists(f, "particles", H5P_DEFAULT), 0);
  EXPECT_EQ(H5Lexists(f, "fields", H5P_DEFAULT), 0);
  EXPECT_EQ(testing::ReadIntAttr(f, "summary", "complete"), 1);
  H5Fclose(f);
}

}  // namespace
}  // namespace dem
