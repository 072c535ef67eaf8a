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

// Observables with recognisable numbers (their computation is tested in tests/core).
void AddObservables(RunOutput& out) {
  Observables& o = out.observables;
  o.computed = true;
  o.bulk.angle.angle_deg = 27.5;
  o.bulk.angle.z0_m = -0.011;
  o.bulk.angle.fit_points = 3;
  o.bulk.angle.profile.coordinate_m = {-0.01, 0.0, 0.01};
  o.bulk.angle.profile.z_m = {-0.016, -0.011, 0.0 / 0.0};
  o.bulk.surface_speed.speed_m_s = 0.21;
  o.bulk.flowing_layer.centre_thickness_m = 0.012;
  for (double y : {0.035, 0.0, -0.035}) {
    Topography t;
    t.plane_y_m = y;
    t.x_m = {-0.01, 0.0, 0.01, 0.02};
    t.surface_z_m = {0.001 + y, 0.002 + y, 0.003 + y, 0.0 / 0.0};
    t.lower_z_m = {-0.01, -0.011, -0.012, -0.013};
    o.bulk.flowing_layer.planes.push_back(t);
  }
  o.streamwise.angle_deg = 27.5;
  o.streamwise.depth_m = 0.002;
  o.streamwise.x_m = {-0.01, 0.0, 0.01};
  o.streamwise.z_m = {-0.013, -0.013, -0.013};
  o.streamwise.streamwise_m_s = {0.1, 0.2, 0.15};
  o.streamwise.velocity_m_s = {Eigen::Vector3d(0, -0.1, 0), Eigen::Vector3d(0, -0.2, 0),
                               Eigen::Vector3d(0, -0.15, 0)};
  o.trajectory_height_m = 0.002;
  for (int k = 0; k < 2; ++k) {
    Trajectory t;
    t.start = Eigen::Vector3d(-0.03 + 0.01 * k, 0.0, -0.06);
    for (int i = 0; i < 5 + k; ++i)
      t.path.push_back(t.start + Eigen::Vector3d(0.001 * i, 0.01 * i, 0));
    t.end = k == 0 ? TrajectoryEnd::kCirculated : TrajectoryEnd::kLeftField;
    if (k == 0) {
      t.displacement_m = 0.004;
      t.drift_m = -0.0005;
      t.circulation_time_s = 3.25;
    }
    o.trajectories.push_back(t);
  }
  o.wall_profiles_computed = true;
  o.near_wall_snapshots = 64;
  for (WallLineResult* w : {&o.wall_a, &o.wall_b, &o.wall_c}) {
    w->profile.distance_m = {0.0, 0.002, 0.004};
    w->profile.velocity_m_s = {0.0 / 0.0, 0.05, 0.07};
    w->profile.slip.slip_m_s = 0.03;
    w->profile.line.wall_point = Eigen::Vector3d(-0.05, 0.02, -0.03);
  }
  o.wall_c.profile.angle_deg = 45.0;
  o.wall_c.particle_slip.slip_m_s = 0.025;
  o.wall_c.particle_slip.count = 17;
  o.recirculation_computed = true;
  o.recirculation.time_s = 2.75;
  o.recirculation.particles = 99;
}

// Writes `out` as the result of `spec` (validated with the default limits); false if either fails.
bool WriteFor(const std::string& path, const v1::JobSpec& spec, const RunOutput& out) {
  auto config = SpecToConfig(spec, ServerLimits{});
  return config.ok() && WriteResultFile(path, EffectiveSpec(*config, spec), *config, out).ok();
}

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
  // /trajectories/<k>: n x 3 path with its numbers
  EXPECT_EQ(testing::ReadIntAttr(f, "trajectories", "count"), 2);
  EXPECT_EQ(testing::DatasetDims(f, "/trajectories/0"), (std::vector<hsize_t>{5, 3}));
  EXPECT_EQ(testing::DatasetDims(f, "/trajectories/1"), (std::vector<hsize_t>{6, 3}));
  const std::vector<double> path0 = testing::ReadDoubles(f, "/trajectories/0");
  EXPECT_DOUBLE_EQ(path0[3 * 4 + 1], 0.04);
  EXPECT_EQ(testing::ReadDoubleVectorAttr(f, "/trajectories/0", "start"),
            (std::vector<double>{-0.03, 0.0, -0.06}));
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "/trajectories/0", "displacement_m"), 0.004);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "/trajectories/0", "drift_m"), -0.0005);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "/trajectories/0", "circulation_time_s"), 3.25);
  EXPECT_EQ(testing::ReadStringAttr(f, "/trajectories/0", "end"), "circulated");
  EXPECT_EQ(testing::ReadStringAttr(f, "/trajectories/1", "end"), "left_field");
  EXPECT_TRUE(std::isnan(testing::ReadDoubleAttr(f, "/trajectories/1", "drift_m")));
  // /topography/y_<plane>
  for (const char* g : {"/topography/y_0.035", "/topography/y_0", "/topography/y_-0.035"}) {
    EXPECT_EQ(testing::DatasetDims(f, (std::string(g) + "/x").c_str()), (std::vector<hsize_t>{4}))
        << g;
    EXPECT_EQ(testing::DatasetDims(f, (std::string(g) + "/surface_z").c_str()),
              (std::vector<hsize_t>{4}));
    EXPECT_EQ(testing::DatasetDims(f, (std::string(g) + "/lower_z").c_str()),
              (std::vector<hsize_t>{4}));
  }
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
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "/profiles/wall_c", "line_angle_deg"), 45.0);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "/profiles/wall_c", "slip_particles_m_s"), 0.025);
  EXPECT_EQ(testing::ReadIntAttr(f, "/profiles/wall_c", "slip_particles_count"), 17);
  EXPECT_TRUE(std::isnan(testing::ReadDoubleAttr(f, "/profiles/wall_a", "slip_particles_m_s")));
  EXPECT_EQ(testing::ReadIntAttr(f, "summary", "complete"), 1);
  H5Fclose(f);
}

// A band of recognisable numbers on a 4 x 3 (x, z) grid.
void AddBand(RunOutput& out) {
  Observables& o = out.observables;
  o.band_computed = true;
  BandDeformation& b = o.band;
  b.nx = 4;
  b.nz = 3;
  b.origin[0] = -0.015;
  b.origin[1] = -0.02;
  b.spacing = 0.01;
  for (int c = 0; c < b.nx * b.nz; ++c) {
    b.initial_compacity.push_back(0.05f * c);
    b.compacity.push_back(0.5f - 0.03f * c);
  }
  b.x_min_m = -0.04;
  b.x_max_m = -0.03;
  b.slab_half_width_m = 0.006;
  b.tagged_particles = 321;
  b.tag_time_s = 1.25;
  b.initial_time_s = 1.3;
  b.time_s = 5.45;
  b.interval_s = 0.1;
  b.snapshots = 43;
  b.circulations_requested = 2;
  b.circulations = 2.0;
  b.circulation_time_s = 2.1;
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
  for (const char* a : {"angle_of_repose_deg", "surface_speed_m_s", "flowing_layer_thickness_m",
                        "recirculation_time_s"})
    EXPECT_TRUE(std::isnan(testing::ReadDoubleAttr(f, "summary", a))) << a;
  for (const char* g : {"trajectories", "topography", "profiles", "band"})
    EXPECT_EQ(H5Lexists(f, g, H5P_DEFAULT), 0) << g;
  H5Fclose(f);
}

// The smallest XML reader that the test needs: elements with attributes and text, checked for
// balance. Enough for the XDMF the writer produces (no CDATA, no entities but the five).
struct XmlElement {
  std::string name, text;
  std::map<std::string, std::string> attributes;
  std::vector<XmlElement> children;
};

bool ParseXml(const std::string& s, XmlElement* root, std::string* error) {
  std::vector<XmlElement> stack(1);
  size_t i = 0;
  while (i < s.size()) {
    const size_t lt = s.find('<', i);
    if (lt == std::string::npos) break;
    stack.back().text += s.substr(i, lt - i);
    const size_t gt = s.find('>', lt);
    if (gt == std::string::npos) return *error = "unterminated tag", false;
    std::string tag = s.substr(lt + 1, gt - lt - 1);
    i = gt + 1;
    if (tag.empty()) return *error = "empty tag", false;
    if (tag[0] == '?' || tag[0] == '!') continue;  // declaration, doctype
    if (tag[0] == '/') {
      if (stack.size() < 2 || stack.back().name != tag.substr(1))
        return *error = "unbalanced </" + tag.substr(1) + ">", false;
      XmlElement done = std::move(stack.back());
      stack.pop_back();
      stack.back().children.push_back(std::move(done));
      continue;
    }
    const bool self_closing = tag.back() == '/';
    if (self_closing) tag.pop_back();
    XmlElement e;
    size_t k = tag.find_first_of(" \t\n");
    e.name = tag.substr(0, k);
    while (k != std::string::npos && k < tag.size()) {
      k = tag.find_first_not_of(" \t\n", k);
      if (k == std::string::npos) break;
      const size_t eq = tag.find('=', k);
      if (eq == std::string::npos || eq + 1 >= tag.size() || tag[eq + 1] != '"')
        return *error = "bad attribute in <" + e.name + ">", false;
      const size_t close = tag.find('"', eq + 2);
      if (close == std::string::npos) return *error = "unterminated attribute", false;
      e.attributes[tag.substr(k, eq - k)] = tag.substr(eq + 2, close - eq - 2);
      k = close + 1;
    }
    if (self_closing) {
      stack.back().children.push_back(std::move(e));
    } else {
      stack.push_back(std::move(e));
    }
  }
  if (stack.size() != 1) return *error = "unclosed <" + stack.back().name + ">", false;
  if (stack[0].children.size() != 1) return *error = "not one root element", false;
  *root = std::move(stack[0].children[0]);
  return true;
}

void CollectDataItems(const XmlElement& e, std::vector<const XmlElement*>* out) {
  if (e.name == "DataItem") out->push_back(&e);
  for (const XmlElement& c : e.children) CollectDataItems(c, out);
}

TEST(ResultWriter, XdmfNextToTheResultDescribesTheFields) {
  testing::TempDir dir;
  const std::string path = dir / "j-000042.h5";
  v1::JobSpec spec = testing::TinySpec();
  auto config = SpecToConfig(spec, ServerLimits{});
  ASSERT_TRUE(config.ok());
  ASSERT_TRUE(
      WriteResultFile(path, EffectiveSpec(*config, spec), *config, SyntheticOutput(5)).ok());
  const std::string xmf = dir / "j-000042.xmf";
  EXPECT_EQ(XdmfPathFor(path), xmf);
  ASSERT_TRUE(std::filesystem::exists(xmf));
  EXPECT_FALSE(std::filesystem::exists(xmf + ".partial"));
  std::ifstream in(xmf);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());

  XmlElement root;
  std::string error;
  ASSERT_TRUE(ParseXml(text, &root, &error)) << error << "\n" << text;
  EXPECT_EQ(root.name, "Xdmf");
  ASSERT_EQ(root.children.size(), 1u);
  ASSERT_EQ(root.children[0].name, "Domain");
  ASSERT_EQ(root.children[0].children.size(), 1u);
  const XmlElement& grid = root.children[0].children[0];
  EXPECT_EQ(grid.name, "Grid");
  std::map<std::string, const XmlElement*> by_name;
  for (const XmlElement& c : grid.children) by_name[c.name] = &c;
  ASSERT_TRUE(by_name.count("Topology"));
  EXPECT_EQ(by_name["Topology"]->attributes.at("TopologyType"), "3DCoRectMesh");
  EXPECT_EQ(by_name["Topology"]->attributes.at("Dimensions"), "2 3 4");  // nz ny nx
  ASSERT_TRUE(by_name.count("Geometry"));
  EXPECT_EQ(by_name["Geometry"]->attributes.at("GeometryType"), "ORIGIN_DXDYDZ");
  ASSERT_EQ(by_name["Geometry"]->children.size(), 2u);
  std::istringstream origin(by_name["Geometry"]->children[0].text);
  double oz, oy, ox;
  origin >> oz >> oy >> ox;
  EXPECT_DOUBLE_EQ(oz, -0.005);  // z first, like the dimensions
  EXPECT_DOUBLE_EQ(ox, -0.015);

  std::vector<std::string> attributes;
  for (const XmlElement& c : grid.children)
    if (c.name == "Attribute") attributes.push_back(c.attributes.at("Name"));
  EXPECT_NE(std::find(attributes.begin(), attributes.end(), "compacity"), attributes.end());
  EXPECT_NE(std::find(attributes.begin(), attributes.end(), "velocity"), attributes.end());

  // Every HDF data item names the result by file name alone and a dataset of its dimensions.
  std::vector<const XmlElement*> items;
  CollectDataItems(root, &items);
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  int hdf_items = 0;
  for (const XmlElement* item : items) {
    if (item->attributes.at("Format") != "HDF") continue;
    ++hdf_items;
    std::string ref = item->text;
    ref.erase(0, ref.find_first_not_of(" \n\t"));
    ref.erase(ref.find_last_not_of(" \n\t") + 1);
    const size_t colon = ref.find(':');
    ASSERT_NE(colon, std::string::npos) << ref;
    EXPECT_EQ(ref.substr(0, colon), "j-000042.h5");
    const std::string dataset = ref.substr(colon + 1);
    ASSERT_GT(H5Lexists(f, dataset.c_str(), H5P_DEFAULT), 0) << dataset;
    std::string dims;
    for (hsize_t d : testing::DatasetDims(f, dataset.c_str()))
      dims += (dims.empty() ? "" : " ") + std::to_string(d);
    EXPECT_EQ(item->attributes.at("Dimensions"), dims) << dataset;
  }
  EXPECT_EQ(hdf_items, 4);
  H5Fclose(f);
}

TEST(ResultWriter, NoXdmfWithoutMeanFields) {
  testing::TempDir dir;
  const std::string path = dir / "r.h5";
  v1::JobSpec spec = testing::TinySpec();
  spec.mutable_outputs()->set_mean_fields(false);
  auto config = SpecToConfig(spec, ServerLimits{});
  ASSERT_TRUE(config.ok());
  ASSERT_TRUE(
      WriteResultFile(path, EffectiveSpec(*config, spec), *config, SyntheticOutput(5)).ok());
  EXPECT_TRUE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(dir / "r.xmf"));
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
