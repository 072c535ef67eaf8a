// The real thing on loopback: `demd serve` as a child process, driven by the real `demctl`, the
// result opened with HDF5. Also the restart contract of demd across a SIGTERM.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <fstream>

#include <gtest/gtest.h>

#include "common/sha256.h"
#include "dem/v1/dem.grpc.pb.h"
#include "tests/server/demd_process.h"
#include "tests/server/test_util.h"
#include "tests/server/xdmf_check.h"

namespace dem {
namespace {

using std::chrono::seconds;

std::string TinySubmit(const std::string& sample_revolutions = "0.02") {
  return "submit --fill 0.05 --roughness 0 --rpm 60 --d 8mm --settle-time 0.05s "
         "--warmup-revolutions 0 "
         "--threads 1 --name e2e --sample-revolutions " +
         sample_revolutions;
}

TEST(EndToEnd, SubmitWatchFetchOpen) {
  testing::TempDir dir;
  DemdProcess demd(dir / "data", 1);
  ASSERT_GT(demd.port(), 0) << "demd did not start; see " << (dir / "data/demd.log");

  CommandResult submit = Demctl(demd.address(), TinySubmit());
  ASSERT_EQ(submit.exit_code, 0) << submit.out;
  const std::string id = Trim(submit.out);
  ASSERT_EQ(id.rfind("j-", 0), 0u) << "submit prints the id alone: '" << submit.out << "'";

  CommandResult watch = Demctl(demd.address(), "watch " + id);
  EXPECT_EQ(watch.exit_code, 0) << watch.out;
  EXPECT_NE(watch.out.find("succeeded"), std::string::npos) << watch.out;

  const std::string out = dir / "result.h5";
  CommandResult fetch = Demctl(demd.address(), "fetch " + id + " -o " + out);
  ASSERT_EQ(fetch.exit_code, 0) << fetch.out;
  CommandResult status = Demctl(demd.address(), "status " + id + " --json");
  ASSERT_EQ(status.exit_code, 0);
  auto sha = Sha256HexOfFile(out);
  ASSERT_TRUE(sha.ok());
  EXPECT_NE(status.out.find(*sha), std::string::npos)
      << "status must report the fetched file's SHA-256";

  hid_t f = H5Fopen(out.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  const int64_t n = testing::ReadIntAttr(f, "summary", "particle_count");
  EXPECT_GT(n, 100);
  EXPECT_EQ(testing::ReadIntAttr(f, "summary", "wall_particle_count"), 0);
  EXPECT_GT(testing::ReadIntAttr(f, "summary", "steps"), 10000);
  EXPECT_GT(testing::ReadDoubleAttr(f, "summary", "particle_steps_per_second"), 0.0);
  EXPECT_GT(testing::ReadDoubleAttr(f, "summary", "kinetic_energy_J"), 0.0);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "spec", "d"), 0.008);
  EXPECT_DOUBLE_EQ(testing::ReadDoubleAttr(f, "spec", "rpm"), 60);
  // The observables' groups are there by default, and the server put the XDMF next to the result.
  EXPECT_EQ(testing::ReadIntAttr(f, "trajectories", "count"), 6);
  EXPECT_GT(H5Lexists(f, "/profiles/streamwise", H5P_DEFAULT), 0);
  EXPECT_GT(H5Lexists(f, "/topography/y_0", H5P_DEFAULT), 0);
  EXPECT_TRUE(std::filesystem::exists(dir / ("data/results/" + id + ".xmf")));
  EXPECT_FALSE(std::filesystem::exists(dir / ("data/results/" + id + ".h5.partial")));
  // fetch wrote the view next to the file, naming it, every array of it in the file.
  const std::string view = testing::ReadTextFile(dir / "result.xmf");
  EXPECT_EQ(testing::ExpectViewMatchesFile(view, out, "result.h5"), 9);
  EXPECT_NE(fetch.out.find("result.xmf: " + std::to_string(view.size()) + " bytes, sha256 " +
                           Sha256::Hex(view) + " (verified)"),
            std::string::npos)
      << fetch.out;
  EXPECT_EQ(testing::DatasetDims(f, "/particles/position"), (std::vector<hsize_t>{hsize_t(n), 3}));
  std::vector<double> pos = testing::ReadDoubles(f, "/particles/position");
  for (size_t i = 0; i < pos.size(); i += 3) {
    const double r = std::sqrt(pos[i] * pos[i] + pos[i + 1] * pos[i + 1] + pos[i + 2] * pos[i + 2]);
    ASSERT_LT(r, 0.07) << "particle " << i / 3 << " outside the tumbler";
  }
  H5Fclose(f);

  // Bad input: refused with the field and range, and the server keeps serving.
  CommandResult bad = Demctl(demd.address(), "submit --fill 0.9 --rpm 15 --d 4mm 2>&1");
  EXPECT_EQ(bad.exit_code, 5) << bad.out;
  EXPECT_NE(bad.out.find("fill"), std::string::npos) << bad.out;
  EXPECT_NE(bad.out.find("(0, 0.7]"), std::string::npos) << bad.out;
  CommandResult list = Demctl(demd.address(), "list");
  EXPECT_EQ(list.exit_code, 0);
  EXPECT_NE(list.out.find(id), std::string::npos);
  EXPECT_EQ(Demctl(demd.address(), "status j-999999").exit_code, 4);
}

// FetchResult on the wire: xdmf_for renames the file in the view, a bad name is refused by name.
TEST(EndToEnd, FetchTheXdmfViewOverTheWire) {
  testing::TempDir dir;
  DemdProcess demd(dir / "data", 1);
  ASSERT_GT(demd.port(), 0);
  const std::string id = Trim(Demctl(demd.address(), TinySubmit()).out);
  ASSERT_EQ(Demctl(demd.address(), "watch " + id).exit_code, 0);
  const std::string h5 = dir / "copy.h5";
  ASSERT_EQ(Demctl(demd.address(), "fetch " + id + " --no-xdmf -o " + h5).exit_code, 0);
  EXPECT_FALSE(std::filesystem::exists(dir / "copy.xmf"));

  auto stub = v1::DemService::NewStub(
      grpc::CreateChannel(demd.address(), grpc::InsecureChannelCredentials()));
  auto fetch = [&](const std::string& name, std::string* text) {
    grpc::ClientContext ctx;
    v1::FetchResultRequest f;
    f.set_id(id);
    f.set_xdmf_for(name);
    auto reader = stub->FetchResult(&ctx, f);
    v1::ResultChunk chunk;
    while (reader->Read(&chunk)) *text += chunk.data();
    return reader->Finish();
  };
  std::string view;
  ASSERT_TRUE(fetch("copy.h5", &view).ok());
  EXPECT_EQ(testing::ExpectViewMatchesFile(view, h5, "copy.h5"), 9);
  std::string none;
  const grpc::Status bad = fetch("../copy.h5", &none);
  EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(bad.error_message().find("xdmf_for"), std::string::npos) << bad.error_message();
  EXPECT_TRUE(none.empty());
}

TEST(EndToEnd, RestartKeepsFinishedJobsAndRerunsTheRest) {
  testing::TempDir dir;
  std::string done, running, queued;
  {
    DemdProcess demd(dir / "data", 1);
    ASSERT_GT(demd.port(), 0);
    done = Trim(Demctl(demd.address(), TinySubmit()).out);
    ASSERT_EQ(Demctl(demd.address(), "watch " + done).exit_code, 0);
    running = Trim(Demctl(demd.address(), TinySubmit("0.3")).out);
    queued = Trim(Demctl(demd.address(), TinySubmit()).out);
    ASSERT_TRUE(testing::WaitFor(
        [&] {
          return Demctl(demd.address(), "status " + running + " --json").out.find("RUNNING") !=
                 std::string::npos;
        },
        seconds(30)));
    const int status = demd.Stop();
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "demd exits cleanly on SIGTERM";
  }
  DemdProcess demd(dir / "data", 1);
  ASSERT_GT(demd.port(), 0);
  EXPECT_NE(Demctl(demd.address(), "list").out.find(done), std::string::npos);
  EXPECT_EQ(Demctl(demd.address(), "fetch " + done + " -o " + (dir / "again.h5")).exit_code, 0);
  EXPECT_EQ(Demctl(demd.address(), "watch " + queued).exit_code, 0);
  EXPECT_EQ(Demctl(demd.address(), "watch " + running).exit_code, 0);
  const std::string json = Demctl(demd.address(), "status " + running + " --json").out;
  EXPECT_NE(json.find("SUCCEEDED"), std::string::npos) << json;
  EXPECT_NE(json.find("\"attempts\": 2"), std::string::npos) << json;
}

}  // namespace
}  // namespace dem
