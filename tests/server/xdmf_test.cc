// The XDMF view next to a result: the mean fields and the final particles, every array read from
// the .h5 it names; the same view renamed for another file name.
#include "server/xdmf.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/server/synthetic_result.h"
#include "tests/server/test_util.h"
#include "tests/server/xdmf_check.h"

namespace dem {
namespace {

using testing::XmlElement;

std::map<std::string, const XmlElement*> ByName(const XmlElement& grid) {
  std::map<std::string, const XmlElement*> by_name;
  for (const XmlElement& c : grid.children) by_name[c.name] = &c;
  return by_name;
}

std::vector<std::string> AttributeNames(const XmlElement& grid) {
  std::vector<std::string> names;
  for (const XmlElement& c : grid.children)
    if (c.name == "Attribute") names.push_back(c.attributes.at("Name"));
  return names;
}

TEST(Xdmf, NextToTheResultShowsTheFieldsAndTheParticles) {
  testing::TempDir dir;
  const std::string path = dir / "j-000042.h5";
  ASSERT_TRUE(testing::WriteFor(path, testing::TinySpec(), testing::SyntheticOutput(5)));
  const std::string xmf = dir / "j-000042.xmf";
  EXPECT_EQ(XdmfPathFor(path), xmf);
  ASSERT_TRUE(std::filesystem::exists(xmf));
  EXPECT_FALSE(std::filesystem::exists(xmf + ".partial"));
  const std::string text = testing::ReadTextFile(xmf);
  // Fields: compacity, velocity, samples, valid; particles: position, velocity, angular velocity,
  // diameter, id.
  EXPECT_EQ(testing::ExpectViewMatchesFile(text, path, "j-000042.h5"), 9);

  XmlElement root;
  std::string error;
  ASSERT_TRUE(testing::ParseXml(text, &root, &error)) << error;
  EXPECT_EQ(root.name, "Xdmf");
  ASSERT_EQ(root.children.size(), 1u);
  ASSERT_EQ(root.children[0].name, "Domain");
  ASSERT_EQ(root.children[0].children.size(), 2u);
  const XmlElement& fields = root.children[0].children[0];
  EXPECT_EQ(fields.attributes.at("Name"), "mean_fields");
  auto f = ByName(fields);
  ASSERT_TRUE(f.count("Topology") && f.count("Geometry"));
  EXPECT_EQ(f["Topology"]->attributes.at("TopologyType"), "3DCoRectMesh");
  EXPECT_EQ(f["Topology"]->attributes.at("Dimensions"), "2 3 4");  // nz ny nx
  EXPECT_EQ(f["Geometry"]->attributes.at("GeometryType"), "ORIGIN_DXDYDZ");
  ASSERT_EQ(f["Geometry"]->children.size(), 2u);
  std::istringstream origin(f["Geometry"]->children[0].text);
  double oz, oy, ox;
  origin >> oz >> oy >> ox;
  EXPECT_DOUBLE_EQ(oz, -0.005);  // z first, like the dimensions
  EXPECT_DOUBLE_EQ(ox, -0.015);
  EXPECT_EQ(AttributeNames(fields),
            (std::vector<std::string>{"compacity", "velocity", "samples", "valid"}));

  const XmlElement& particles = root.children[0].children[1];
  EXPECT_EQ(particles.attributes.at("Name"), "particles");
  auto p = ByName(particles);
  ASSERT_TRUE(p.count("Topology") && p.count("Geometry"));
  EXPECT_EQ(p["Topology"]->attributes.at("TopologyType"), "Polyvertex");
  EXPECT_EQ(p["Topology"]->attributes.at("NumberOfElements"), "5");
  EXPECT_EQ(p["Geometry"]->attributes.at("GeometryType"), "XYZ");
  ASSERT_EQ(p["Geometry"]->children.size(), 1u);
  EXPECT_NE(p["Geometry"]->children[0].text.find(":/particles/position"), std::string::npos);
  EXPECT_EQ(AttributeNames(particles),
            (std::vector<std::string>{"velocity", "angular_velocity", "diameter", "id"}));
}

TEST(Xdmf, ParticlesAloneWithoutMeanFieldsAndNothingWithoutEither) {
  testing::TempDir dir;
  v1::JobSpec spec = testing::TinySpec();
  spec.mutable_outputs()->set_mean_fields(false);
  ASSERT_TRUE(testing::WriteFor(dir / "r.h5", spec, testing::SyntheticOutput(5)));
  const std::string text = testing::ReadTextFile(dir / "r.xmf");
  EXPECT_EQ(testing::ExpectViewMatchesFile(text, dir / "r.h5", "r.h5"), 5);
  EXPECT_EQ(text.find("mean_fields"), std::string::npos);

  spec.mutable_outputs()->set_final_particles(false);
  ASSERT_TRUE(testing::WriteFor(dir / "s.h5", spec, testing::SyntheticOutput(5)));
  EXPECT_TRUE(std::filesystem::exists(dir / "s.h5"));
  EXPECT_FALSE(std::filesystem::exists(dir / "s.xmf"));
}

TEST(Xdmf, RenamedForAnotherFileNameChangesOnlyTheFileName) {
  MeanFields m;
  m.nx = m.ny = m.nz = 2;
  m.spacing = 0.01;
  XdmfContent content;
  content.fields = &m;
  content.particles = 3;
  const std::string text = XdmfText("j-000001.h5", content);
  const std::string renamed = WithHdf5FileName(text, "my run & <1>.h5");
  EXPECT_EQ(renamed.find("j-000001.h5"), std::string::npos);
  std::string back = renamed;
  for (size_t at = back.find("my run &amp; &lt;1&gt;.h5"); at != std::string::npos;
       at = back.find("my run &amp; &lt;1&gt;.h5", at))
    back.replace(at, 25, "j-000001.h5");
  EXPECT_EQ(back, text);
  EXPECT_EQ(WithHdf5FileName(renamed, "j-000001.h5"), text);
}

}  // namespace
}  // namespace dem
