// `demctl plot` on a real result: `demd run` writes a small job's .h5 (and its .xmf next to it),
// the real demctl runs client/plot/dem_plot.py on it, and every figure is a PNG file. Skipped only
// when the interpreter demctl would use cannot import matplotlib and h5py.
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>

#include "client/commands.h"
#include "tests/server/test_util.h"

namespace dem {
namespace {

int Shell(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

bool PlottingAvailable() {
  return Shell(client::PlotInterpreter() + " -c 'import matplotlib, h5py' > /dev/null 2>&1") == 0;
}

bool IsPng(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[8] = {};
  in.read(magic, 8);
  return in.gcount() == 8 && std::string(magic, 8) == std::string("\x89PNG\r\n\x1a\n", 8);
}

TEST(DemctlPlot, DrawsEveryFigureOfARealResult) {
  if (!PlottingAvailable())
    GTEST_SKIP() << client::PlotInterpreter() << " cannot import matplotlib and h5py";
  testing::TempDir dir;
  std::string json;
  ASSERT_TRUE(google::protobuf::util::MessageToJsonString(testing::TinySpec(0.05), &json).ok());
  std::ofstream(dir / "spec.json") << json;
  const std::string result = dir / "r.h5";
  ASSERT_EQ(Shell(std::string(DEMD_PATH) + " run --spec " + (dir / "spec.json") + " --out " +
                  result + " > " + (dir / "demd.log") + " 2>&1"),
            0)
      << "see " << (dir / "demd.log");
  EXPECT_TRUE(std::filesystem::exists(dir / "r.xmf"));  // demd run writes it next to --out
  hid_t f = H5Fopen(result.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  const bool has_band = H5Lexists(f, "band", H5P_DEFAULT) > 0;
  H5Fclose(f);
  EXPECT_TRUE(has_band) << "the band is on by default";

  const std::string plots = dir / "plots";
  const std::string listing = dir / "plot.out";
  ASSERT_EQ(Shell(std::string(DEMCTL_PATH) + " plot " + result + " -o " + plots + " > " + listing),
            0);
  std::ifstream printed(listing);
  const std::string out((std::istreambuf_iterator<char>(printed)),
                        std::istreambuf_iterator<char>());
  for (const char* name : {"trajectories_top.png", "trajectories_side.png", "topography.png",
                           "profiles.png", "compacity_x0.png", "band.png"}) {
    const std::string path = plots + "/" + name;
    EXPECT_TRUE(IsPng(path)) << path;
    EXPECT_GT(std::filesystem::file_size(path), 1000u) << path;
    EXPECT_NE(out.find(path), std::string::npos) << out;  // each path printed
  }
}

TEST(DemctlPlot, RefusesWhatIsNotAResult) {
  testing::TempDir dir;
  EXPECT_EQ(Shell(std::string(DEMCTL_PATH) + " plot " + (dir / "missing.h5") + " 2> /dev/null"), 2);
  if (!PlottingAvailable())
    GTEST_SKIP() << client::PlotInterpreter() << " cannot import matplotlib and h5py";
  std::ofstream(dir / "junk.h5") << "not hdf5";
  EXPECT_EQ(Shell(std::string(DEMCTL_PATH) + " plot " + (dir / "junk.h5") + " -o " + (dir / "p") +
                  " 2> /dev/null"),
            2);
  EXPECT_FALSE(std::filesystem::exists(dir / "p/compacity_x0.png"));
}

// band.png comes with /band and only with it.
TEST(DemctlPlot, BandFigureOnlyWithTheBand) {
  if (!PlottingAvailable())
    GTEST_SKIP() << client::PlotInterpreter() << " cannot import matplotlib and h5py";
  testing::TempDir dir;
  v1::JobSpec spec = testing::TinySpec(0.05);
  spec.mutable_outputs()->set_band(false);
  std::string json;
  ASSERT_TRUE(google::protobuf::util::MessageToJsonString(spec, &json).ok());
  std::ofstream(dir / "spec.json") << json;
  const std::string result = dir / "r.h5";
  ASSERT_EQ(Shell(std::string(DEMD_PATH) + " run --spec " + (dir / "spec.json") + " --out " +
                  result + " > " + (dir / "demd.log") + " 2>&1"),
            0)
      << "see " << (dir / "demd.log");
  ASSERT_EQ(
      Shell(std::string(DEMCTL_PATH) + " plot " + result + " -o " + (dir / "p") + " > /dev/null"),
      0);
  EXPECT_TRUE(IsPng(dir / "p/compacity_x0.png"));
  EXPECT_FALSE(std::filesystem::exists(dir / "p/band.png"));
}

}  // namespace
}  // namespace dem
