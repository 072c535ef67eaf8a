#include "server/result_writer.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <hdf5_hl.h>

#include "server/spec_validation.h"
#include "tests/server/synthetic_result.h"
#include "tests/server/test_util.h"

namespace dem {
namespace {

using testing::AddBand;
using testing::AddObservables;
using testing::SyntheticOutput;
using testing::WriteFor;

TEST(ResultWriter, WritesTheDocumentedLayout) {
  testing::TempDir dir;
  const std::string path = dir / "r.h5";
  v1::JobSpec spec = testing::TinySpec();
  auto config = SpecToConfig(spec, ServerLimits{});
  ASSERT_TRUE(config.ok());
  ASSERT_TRUE(
      WriteResultFile(path, EffectiveSpec(*config, spec), *config, SyntheticOutput(5)).ok());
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

// Version 2: strings are UTF-8, every axis has a dimension scale, the particles their ids.
TEST(ResultWriter, NamesEveryAxisAndStoresStringsAsUtf8) {
  testing::TempDir dir;
  const std::string path = dir / "r.h5";
  v1::JobSpec spec = testing::TinySpec();
  spec.set_name("b\xC3\xA9ton");  // "béton"
  ASSERT_TRUE(WriteFor(path, spec, SyntheticOutput(5)));
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  EXPECT_EQ(testing::ReadIntAttr(f, "/", "format_version"), 2);
  EXPECT_EQ(testing::ReadIntAttr(f, "/", "format_version"), kResultFormatVersion);
  for (auto [object, name] :
       {std::pair{"/", "format"}, std::pair{"spec", "name"}, std::pair{"spec", "fidelity"},
        std::pair{"/particles/position", "units"}, std::pair{"/fields/x", "units"}}) {
    EXPECT_TRUE(testing::IsUtf8StringAttr(f, object, name)) << object << " " << name;
  }
  EXPECT_EQ(testing::ReadStringAttr(f, "spec", "name"), "b\xC3\xA9ton");
  // As submitted (unset); /provenance fidelity names the preset used.
  EXPECT_EQ(testing::ReadStringAttr(f, "spec", "fidelity"), "FIDELITY_UNSPECIFIED");
  EXPECT_EQ(testing::ReadDoubles(f, "/particles/id"), (std::vector<double>{0, 1, 2, 3, 4}));
  EXPECT_EQ(testing::ReadStrings(f, "/particles/component"),
            (std::vector<std::string>{"x", "y", "z"}));
  using Names = std::vector<std::string>;
  EXPECT_EQ(testing::DimensionScales(f, "/particles/position"),
            (Names{"/particles/id", "/particles/component"}));
  EXPECT_EQ(testing::DimensionScales(f, "/particles/angular_velocity"),
            (Names{"/particles/id", "/particles/component"}));
  EXPECT_EQ(testing::DimensionScales(f, "/particles/diameter"), (Names{"/particles/id"}));
  EXPECT_EQ(testing::DimensionScales(f, "/fields/velocity"),
            (Names{"/fields/z", "/fields/y", "/fields/x", "/fields/component"}));
  for (const char* name : {"compacity", "samples", "valid"}) {
    const std::string ds = std::string("/fields/") + name;
    EXPECT_EQ(testing::DimensionScales(f, ds.c_str()),
              (Names{"/fields/z", "/fields/y", "/fields/x"}))
        << name;
    EXPECT_EQ(testing::ReadStringAttr(f, ds.c_str(), "units"), "1") << name;
  }
  EXPECT_EQ(testing::ReadStringAttr(f, "/particles/angular_velocity", "units"), "rad/s");
  EXPECT_EQ(testing::ReadStringAttr(f, "/particles/id", "units"), "1");
  H5Fclose(f);
}

TEST(ResultWriter, WritesTheObservables) {
  testing::TempDir dir;
  const std::string path = dir / "r.h5";
  v1::JobSpec spec = testing::TinySpec();
  RunOutput out = SyntheticOutput(5);
  AddObservables(out);
  ASSERT_TRUE(WriteFor(path, spec, out));
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  // The choices in /spec, repeated fields as 1-D attributes.
  EXPECT_EQ(testing::ReadDoubleVectorAttr(f, "spec", "outputs.trajectory_seeds_x").size(), 6u);
  EXPECT_EQ(testing::ReadDoubleVectorAttr(f, "spec", "outputs.topography_planes_y"),
            (std::vector<double>{0.035, 0.0, -0.035}));
  EXPECT_EQ(testing::ReadIntAttr(f, "spec", "outputs.wall_profiles"), 1);
  // /summary
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "summary", "angle_of_repose_deg"), 27.5);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "summary", "surface_speed_m_s"), 0.21);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "summary", "flowing_layer_thickness_m"), 0.012);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "summary", "recirculation_time_s"), 2.75);
  EXPECT_EQ(testing::ReadIntAttr(f, "summary", "recirculation_particles"), 99);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "summary", "recirculation_time_se_s"), 0.02);
  EXPECT_EQ(testing::ReadStringAttr(f, "summary", "recirculation_estimator"), "renewal: N W / E");
  EXPECT_EQ(testing::ReadIntAttr(f, "summary", "recirculation_entries"), 150);
  EXPECT_EQ(testing::ReadIntAttr(f, "summary", "recirculation_particles_entered"), 90);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "summary", "recirculation_window_s"), 4.125);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "summary", "recirculation_time_complete_trips_s"),
                   2.25);
  EXPECT_EQ(testing::ReadIntAttr(f, "summary", "recirculation_complete_trips_particles"), 60);
  // /trajectories: one row per seed in seed order, paths padded with NaN to the longest
  using Names = std::vector<std::string>;
  EXPECT_EQ(testing::ReadIntAttr(f, "trajectories", "count"), 2);
  EXPECT_EQ(testing::DatasetDims(f, "/trajectories/path"), (std::vector<hsize_t>{2, 6, 3}));
  EXPECT_EQ(testing::DimensionScales(f, "/trajectories/path"),
            (Names{"/trajectories/trajectory", "/trajectories/point", "/trajectories/component"}));
  EXPECT_EQ(testing::ReadDoubles(f, "/trajectories/trajectory"), (std::vector<double>{0, 1}));
  EXPECT_EQ(testing::ReadDoubles(f, "/trajectories/length"), (std::vector<double>{5, 6}));
  const std::vector<double> paths = testing::ReadDoubles(f, "/trajectories/path");
  EXPECT_DOUBLE_EQ(paths[3 * 4 + 1], 0.04);
  EXPECT_TRUE(std::isnan(paths[3 * 5]));        // trajectory 0 has 5 points
  EXPECT_DOUBLE_EQ(paths[18 + 3 * 5], -0.015);  // trajectory 1 has 6
  EXPECT_EQ(testing::ReadDoubles(f, "/trajectories/start"),
            (std::vector<double>{-0.03, 0.0, -0.06, -0.03 + 0.01, 0.0, -0.06}));
  EXPECT_EQ(testing::DimensionScales(f, "/trajectories/time"),
            (Names{"/trajectories/trajectory", "/trajectories/point"}));
  EXPECT_DOUBLE_EQ(testing::ReadDoubles(f, "/trajectories/time")[6 + 2], 0.5);
  EXPECT_DOUBLE_EQ(testing::ReadDoubles(f, "/trajectories/displacement")[0], 0.004);
  EXPECT_DOUBLE_EQ(testing::ReadDoubles(f, "/trajectories/drift")[0], -0.0005);
  EXPECT_TRUE(std::isnan(testing::ReadDoubles(f, "/trajectories/drift")[1]));
  EXPECT_DOUBLE_EQ(testing::ReadDoubles(f, "/trajectories/circulation_time")[0], 3.25);
  EXPECT_EQ(testing::ReadStringAttr(f, "/trajectories/circulation_time", "units"), "s");
  EXPECT_EQ(testing::ReadStrings(f, "/trajectories/end"),
            (std::vector<std::string>{"circulated", "left_field"}));
  EXPECT_EQ(testing::DimensionScales(f, "/trajectories/end"), (Names{"/trajectories/trajectory"}));
  // /topography/y_<plane>
  for (const char* g : {"/topography/y_0.035", "/topography/y_0", "/topography/y_-0.035"}) {
    EXPECT_EQ(testing::DatasetDims(f, (std::string(g) + "/x").c_str()), (std::vector<hsize_t>{4}))
        << g;
    EXPECT_EQ(testing::DatasetDims(f, (std::string(g) + "/surface_z").c_str()),
              (std::vector<hsize_t>{4}));
    EXPECT_EQ(testing::DatasetDims(f, (std::string(g) + "/lower_z").c_str()),
              (std::vector<hsize_t>{4}));
  }
  EXPECT_EQ(testing::DimensionScales(f, "/topography/y_0/surface_z"), (Names{"/topography/y_0/x"}));
  EXPECT_EQ(testing::DimensionScales(f, "/topography/y_0/lower_z"), (Names{"/topography/y_0/x"}));
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "/topography/y_-0.035", "plane_y_m"), -0.035);
  EXPECT_DOUBLE_EQ(testing::ReadDoubles(f, "/topography/y_-0.035/surface_z")[2], 0.003 - 0.035);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "topography", "centre_thickness_m"), 0.012);
  // /profiles
  EXPECT_EQ(testing::ReadDoubles(f, "/profiles/streamwise/streamwise"),
            (std::vector<double>{0.1, 0.2, 0.15}));
  EXPECT_EQ(testing::DatasetDims(f, "/profiles/streamwise/velocity"), (std::vector<hsize_t>{3, 3}));
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "/profiles/streamwise", "angle_deg"), 27.5);
  EXPECT_EQ(testing::ReadDoubles(f, "/profiles/free_surface_equator/y").size(), 3u);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "/profiles/free_surface_equator", "z0_m"), -0.011);
  for (const char* g : {"/profiles/wall_a", "/profiles/wall_b", "/profiles/wall_c"}) {
    EXPECT_EQ(testing::DatasetDims(f, (std::string(g) + "/distance").c_str()),
              (std::vector<hsize_t>{3}))
        << g;
    EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, g, "slip_extrapolated_m_s"), 0.03);
    EXPECT_EQ(testing::ReadDoubleVectorAttr(f, g, "wall_point"),
              (std::vector<double>{-0.05, 0.02, -0.03}));
  }
  EXPECT_EQ(testing::DimensionScales(f, "/profiles/streamwise/velocity"),
            (Names{"/profiles/streamwise/x", "/profiles/streamwise/component"}));
  EXPECT_EQ(testing::DimensionScales(f, "/profiles/streamwise/streamwise"),
            (Names{"/profiles/streamwise/x"}));
  EXPECT_EQ(testing::DimensionScales(f, "/profiles/free_surface_equator/z"),
            (Names{"/profiles/free_surface_equator/y"}));
  EXPECT_EQ(testing::DimensionScales(f, "/profiles/wall_b/velocity"),
            (Names{"/profiles/wall_b/distance"}));
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "/profiles/wall_c", "line_angle_rad"), M_PI / 4);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "/profiles/wall_c", "slip_particles_m_s"), 0.025);
  EXPECT_EQ(testing::ReadIntAttr(f, "/profiles/wall_c", "slip_particles_count"), 17);
  EXPECT_TRUE(std::isnan(testing::ReadDoubleAttr(f, "/profiles/wall_a", "slip_particles_m_s")));
  EXPECT_EQ(testing::ReadIntAttr(f, "summary", "complete"), 1);
  H5Fclose(f);
}

TEST(ResultWriter, WritesTheBand) {
  testing::TempDir dir;
  const std::string path = dir / "r.h5";
  v1::JobSpec spec = testing::TinySpec();
  RunOutput out = SyntheticOutput(5);
  AddBand(out);
  ASSERT_TRUE(WriteFor(path, spec, out));
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  EXPECT_EQ(testing::ReadIntAttr(f, "spec", "outputs.band"), 1);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "spec", "outputs.band_x_min"), -0.04);
  EXPECT_EQ(testing::ReadIntAttr(f, "spec", "outputs.band_circulations"), 2);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "spec", "outputs.band_slab_half_width"), 0.012);
  // (nz, nx), x fastest, stored as float.
  EXPECT_EQ(testing::DatasetDims(f, "/band/compacity"), (std::vector<hsize_t>{3, 4}));
  EXPECT_EQ(testing::DatasetDims(f, "/band/initial_compacity"), (std::vector<hsize_t>{3, 4}));
  const std::vector<double> comp = testing::ReadDoubles(f, "/band/compacity");
  ASSERT_EQ(comp.size(), 12u);
  EXPECT_FLOAT_EQ(comp[2 * 4 + 1], 0.5f - 0.03f * 9);
  EXPECT_FLOAT_EQ(testing::ReadDoubles(f, "/band/initial_compacity")[7], 0.05f * 7);
  hid_t ds = H5Dopen2(f, "/band/compacity", H5P_DEFAULT);
  hid_t type = H5Dget_type(ds);
  EXPECT_EQ(H5Tget_class(type), H5T_FLOAT);
  EXPECT_EQ(H5Tget_size(type), 4u);
  H5Tclose(type);
  // x and z attached as dimension scales, cell centres from origin and spacing.
  hid_t xs = H5Dopen2(f, "/band/x", H5P_DEFAULT);
  hid_t zs = H5Dopen2(f, "/band/z", H5P_DEFAULT);
  EXPECT_GT(H5DSis_attached(ds, zs, 0), 0);
  EXPECT_GT(H5DSis_attached(ds, xs, 1), 0);
  H5Dclose(zs);
  H5Dclose(xs);
  H5Dclose(ds);
  const std::vector<double> x = testing::ReadDoubles(f, "/band/x");
  ASSERT_EQ(x.size(), 4u);
  EXPECT_DOUBLE_EQ(x[3], -0.015 + 0.03);
  const std::vector<double> z = testing::ReadDoubles(f, "/band/z");
  ASSERT_EQ(z.size(), 3u);
  EXPECT_DOUBLE_EQ(z[2], -0.02 + 0.02);
  EXPECT_EQ(testing::ReadDoubleVectorAttr(f, "band", "origin"),
            (std::vector<double>{-0.015, -0.02}));
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "band", "spacing"), 0.01);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "band", "x_min"), -0.04);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "band", "x_max"), -0.03);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "band", "tag_time_s"), 1.25);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "band", "initial_time_s"), 1.3);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "band", "time_s"), 5.45);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "/band/compacity", "time_s"), 5.45);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "band", "circulations"), 2.0);
  EXPECT_EQ(testing::ReadIntAttr(f, "band", "circulations_requested"), 2);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "band", "circulation_time_s"), 2.1);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "band", "slab_half_width_m"), 0.006);
  EXPECT_EQ(testing::ReadIntAttr(f, "band", "tagged_particles"), 321);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "band", "interval_s"), 0.1);
  EXPECT_EQ(testing::ReadIntAttr(f, "band", "snapshots"), 43);
  EXPECT_EQ(testing::ReadIntAttr(f, "summary", "complete"), 1);
  H5Fclose(f);
}

TEST(ResultWriter, ObservablesNotComputedAreNaNOrAbsent) {
  testing::TempDir dir;
  const std::string path = dir / "r.h5";
  v1::JobSpec spec = testing::TinySpec();
  spec.mutable_outputs()->set_trajectories(false);
  spec.mutable_outputs()->set_topography(false);
  spec.mutable_outputs()->set_wall_profiles(false);
  auto config = SpecToConfig(spec, ServerLimits{});
  ASSERT_TRUE(config.ok());
  RunOutput out = SyntheticOutput(5);  // observables left at their defaults: nothing computed
  ASSERT_TRUE(WriteResultFile(path, EffectiveSpec(*config, spec), *config, out).ok());
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  for (const char* a :
       {"angle_of_repose_deg", "surface_speed_m_s", "flowing_layer_thickness_m",
        "recirculation_time_s", "recirculation_time_se_s", "recirculation_time_complete_trips_s"})
    EXPECT_TRUE(std::isnan(testing::ReadDoubleAttr(f, "summary", a))) << a;
  for (const char* g : {"trajectories", "topography", "profiles", "band"})
    EXPECT_EQ(H5Lexists(f, g, H5P_DEFAULT), 0) << g;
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
  ASSERT_TRUE(
      WriteResultFile(path, EffectiveSpec(*config, spec), *config, SyntheticOutput(5)).ok());
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  EXPECT_EQ(H5Lexists(f, "particles", H5P_DEFAULT), 0);
  EXPECT_EQ(H5Lexists(f, "fields", H5P_DEFAULT), 0);
  EXPECT_EQ(testing::ReadIntAttr(f, "summary", "complete"), 1);
  H5Fclose(f);
}

}  // namespace
}  // namespace dem
