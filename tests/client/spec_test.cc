// Building a JobSpec from submit's flags and from a --spec JSON file with flags over it.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "client/commands.h"
#include "client/units.h"

namespace dem::client {
namespace {

std::string WriteTemp(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("demctl_spec_test_" + std::to_string(::getpid()) + "_" + name);
  std::ofstream(path) << text;
  return path.string();
}

std::string UsageErrorOf(const SpecFlags& flags) {
  try {
    BuildSpec(flags);
  } catch (const UsageError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(BuildSpec, FromFlagsWithUnits) {
  SpecFlags f;
  f.fill = "0.3";
  f.roughness = "0";
  f.rpm = "15";
  f.d = "4mm";
  f.tumbler_diameter = "14cm";
  f.collision_time = "100us";
  f.settle_time = "0.5s";
  f.seed = "7";
  f.threads = "2";
  f.grid_cell = "8mm";
  f.frame_interval = "250ms";
  f.final_particles = false;
  f.name = "run A";
  const dem::v1::JobSpec spec = BuildSpec(f);
  EXPECT_DOUBLE_EQ(spec.fill(), 0.3);
  EXPECT_DOUBLE_EQ(spec.rpm(), 15);
  EXPECT_DOUBLE_EQ(spec.d(), 0.004);
  EXPECT_DOUBLE_EQ(spec.tumbler_diameter(), 0.14);
  EXPECT_DOUBLE_EQ(spec.collision_time(), 1e-4);
  EXPECT_DOUBLE_EQ(spec.settle_time(), 0.5);
  EXPECT_EQ(spec.seed(), 7u);
  EXPECT_EQ(spec.threads(), 2u);
  EXPECT_DOUBLE_EQ(spec.outputs().grid_cell(), 0.008);
  EXPECT_DOUBLE_EQ(spec.outputs().frame_interval(), 0.25);
  EXPECT_TRUE(spec.outputs().has_final_particles());
  EXPECT_FALSE(spec.outputs().final_particles());
  EXPECT_EQ(spec.name(), "run A");
  // Flags not given stay unset, so the server applies its documented defaults.
  EXPECT_FALSE(spec.has_warmup_revolutions());
  EXPECT_FALSE(spec.has_friction());
  EXPECT_FALSE(spec.outputs().has_mean_fields());
}

TEST(BuildSpec, RequiredFlagsWithoutSpecFile) {
  SpecFlags f;
  f.fill = "0.3";
  EXPECT_EQ(UsageErrorOf(f),
            "submit: missing --rpm, --d (--fill, --rpm and --d are required unless --spec FILE is "
            "given)");
}

TEST(BuildSpec, FidelityByName) {
  SpecFlags f;
  f.fill = "0.3";
  f.rpm = "15";
  f.d = "4mm";
  f.fidelity = "fast";
  EXPECT_EQ(BuildSpec(f).fidelity(), dem::v1::FIDELITY_FAST);
  f.fidelity = "balanced";
  EXPECT_EQ(BuildSpec(f).fidelity(), dem::v1::FIDELITY_BALANCED);
  f.fidelity = "quick";
  EXPECT_EQ(UsageErrorOf(f), "--fidelity quick: expected reference, balanced or fast");
}

TEST(BuildSpec, BadUnitNamesTheFlag) {
  SpecFlags f;
  f.fill = "0.3";
  f.rpm = "15";
  f.d = "4 s";
  EXPECT_EQ(UsageErrorOf(f).rfind("--d: \"4 s\" has an unknown unit \"s\"", 0), 0u)
      << UsageErrorOf(f);
}

TEST(BuildSpec, JsonFileWithFlagOverrides) {
  // Both proto names and lowerCamel JSON names are accepted by the protobuf JSON mapping.
  const std::string path = WriteTemp("override.json", R"({
    "fill": 0.25, "rpm": 10, "d": 0.003, "roughness": 0.001,
    "tumblerDiameter": 0.2, "seed": "99", "name": "from file",
    "outputs": {"final_particles": false, "frame_interval": 0.5}
  })");
  SpecFlags f;
  f.spec_file = path;
  f.rpm = "15";
  f.d = "2mm";
  f.final_particles = true;
  const dem::v1::JobSpec spec = BuildSpec(f);
  std::filesystem::remove(path);
  EXPECT_DOUBLE_EQ(spec.fill(), 0.25);        // from the file
  EXPECT_DOUBLE_EQ(spec.roughness(), 0.001);  // from the file
  EXPECT_DOUBLE_EQ(spec.tumbler_diameter(), 0.2);
  EXPECT_EQ(spec.seed(), 99u);
  EXPECT_EQ(spec.name(), "from file");
  EXPECT_DOUBLE_EQ(spec.rpm(), 15);               // flag over file
  EXPECT_DOUBLE_EQ(spec.d(), 0.002);              // flag over file
  EXPECT_TRUE(spec.outputs().final_particles());  // --final-particles over file's false
  EXPECT_DOUBLE_EQ(spec.outputs().frame_interval(), 0.5);
}

TEST(BuildSpec, SpecFromStdin) {
  std::istringstream in(R"({"fill": 0.4, "rpm": 30, "d": 0.005})");
  SpecFlags f;
  f.spec_file = "-";
  const dem::v1::JobSpec spec = BuildSpec(f, &in);
  EXPECT_DOUBLE_EQ(spec.fill(), 0.4);
  EXPECT_DOUBLE_EQ(spec.d(), 0.005);
}

TEST(BuildSpec, BadJsonFilesAreUsageErrors) {
  SpecFlags f;
  f.spec_file = WriteTemp("typo.json", R"({"fill": 0.3, "rmp": 15})");
  const std::string typo = UsageErrorOf(f);
  std::filesystem::remove(*f.spec_file);
  EXPECT_EQ(typo.rfind("--spec " + *f.spec_file + ": not a JobSpec in protobuf JSON", 0), 0u)
      << typo;
  EXPECT_NE(typo.find("rmp"), std::string::npos) << typo;

  f.spec_file = WriteTemp("broken.json", "{\"fill\": ");
  EXPECT_NE(UsageErrorOf(f).find("not a JobSpec"), std::string::npos);
  std::filesystem::remove(*f.spec_file);

  f.spec_file = "/nonexistent/dir/job.json";
  EXPECT_EQ(UsageErrorOf(f),
            "--spec /nonexistent/dir/job.json: cannot read: No such file or directory");
}

}  // namespace
}  // namespace dem::client
