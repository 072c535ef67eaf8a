// Disk faults under a real `demd serve`: a full disk (RLIMIT_FSIZE, since a test cannot mount a
// small file system here), a results directory removed under the server, a damaged jobs.db. The
// job ends FAILED naming the path and the cause, nothing that looks complete is left, the server
// keeps serving; a failed checkpoint alone never fails a job; demd refuses a damaged store.
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "tests/server/demd_process.h"
#include "tests/server/test_util.h"

namespace dem {
namespace {

using std::chrono::seconds;

// About 480 particles, one revolution: a result of about 130 kB, checkpoints of about 400 kB.
// No trajectories: their length follows this tiny bed's chaotic flow (a trajectory near a
// stagnation point ran to 22,095 points, a 1.5 MB result), and the limits below need a size.
constexpr const char* kSubmit =
    "submit --fill 0.15 --roughness 0 --rpm 60 --d 8mm --fidelity fast --settle-time 0.15s "
    "--warmup-revolutions 0.1 --sample-revolutions 1 --threads 1 --no-trajectories";

std::string WaitEnded(const DemdProcess& demd, const std::string& id) {
  std::string json;
  testing::WaitFor(
      [&] {
        json = Demctl(demd.address(), "status " + id + " --json").out;
        return json.find("SUCCEEDED") != std::string::npos ||
               json.find("FAILED") != std::string::npos;
      },
      seconds(120));
  return json;
}

void ExpectNoPartial(const std::string& results) {
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(results, ec))
    EXPECT_NE(e.path().extension(), ".partial") << e.path();
}

TEST(DiskFaults, FailedCheckpointsDoNotFailTheJob) {
  testing::TempDir dir;
  // Room for the result, not for a checkpoint of the sampling phase.
  DemdProcess demd(dir / "data", 1, {"--checkpoint-interval", "100ms"}, {}, 250'000);
  const std::string id = Trim(Demctl(demd.address(), kSubmit).out);
  const std::string json = WaitEnded(demd, id);
  EXPECT_NE(json.find("SUCCEEDED"), std::string::npos) << json;
  EXPECT_NE(demd.Log().find("failed (retried at the next interval)"), std::string::npos)
      << demd.Log();
  EXPECT_FALSE(std::filesystem::exists(dir / "data/checkpoints/" + id + ".h5.tmp"));
}

TEST(DiskFaults, AFullDiskFailsTheJobNamingThePathAndTheServerGoesOn) {
  testing::TempDir dir;
  DemdProcess demd(dir / "data", 1, {"--checkpoint-interval", "10min"}, {}, 100'000);
  const std::string id = Trim(Demctl(demd.address(), kSubmit).out);
  const std::string json = WaitEnded(demd, id);
  EXPECT_NE(json.find("FAILED"), std::string::npos) << json;
  EXPECT_NE(json.find("results/" + id + ".h5"), std::string::npos) << json;
  EXPECT_NE(json.find("File too large"), std::string::npos) << json;
  EXPECT_FALSE(std::filesystem::exists(dir / "data/results/" + id + ".h5"));
  ExpectNoPartial(dir / "data/results");
  // Still serving: a listing, and another submission accepted.
  EXPECT_EQ(Demctl(demd.address(), "list").exit_code, 0);
  EXPECT_EQ(Demctl(demd.address(), kSubmit).exit_code, 0);
}

TEST(DiskFaults, DemdRunOnAFullDiskExitsOneWithThePath) {
  testing::TempDir dir;
  std::ofstream(dir / "spec.json")
      << R"({"fill": 0.15, "rpm": 60, "d": 0.008, "fidelity": "FIDELITY_FAST", "settle_time": 0.15,
            "warmup_revolutions": 0.1, "sample_revolutions": 1, "threads": 1})";
  const CommandResult r = RunCommand("cd " + dir.path().string() + " && ulimit -f 98 && " +
                                     DEMD_PATH + " run --spec spec.json --out r.h5 2>&1");
  EXPECT_EQ(r.exit_code, 1) << r.out;  // not a crash at exit (HDF5's handler is off)
  EXPECT_NE(r.out.find("cannot write result r.h5"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("File too large"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("HDF5-DIAG"), std::string::npos) << "no HDF5 error stacks";
  EXPECT_FALSE(std::filesystem::exists(dir / "r.h5"));
  EXPECT_FALSE(std::filesystem::exists(dir / "r.h5.partial"));
}

TEST(DiskFaults, ResultsDirRemovedUnderTheServer) {
  testing::TempDir dir;
  DemdProcess demd(dir / "data", 1);
  const std::string id = Trim(Demctl(demd.address(), kSubmit).out);
  ASSERT_TRUE(testing::WaitFor(
      [&] {
        return Demctl(demd.address(), "status " + id + " --json").out.find("RUNNING") !=
               std::string::npos;
      },
      seconds(30)));
  std::filesystem::remove_all(dir / "data/results");
  const std::string json = WaitEnded(demd, id);
  EXPECT_NE(json.find("FAILED"), std::string::npos) << json;
  EXPECT_NE(json.find("results/" + id + ".h5"), std::string::npos) << json;
  EXPECT_EQ(Demctl(demd.address(), "list").exit_code, 0) << "the server keeps serving";
}

TEST(DiskFaults, ADamagedJobsDbIsRefusedWithWhatToDo) {
  testing::TempDir dir;
  {
    DemdProcess demd(dir / "data", 1);
    ASSERT_EQ(Demctl(demd.address(), kSubmit).exit_code, 0);
    demd.Stop();
  }
  for (const char* damage : {"truncate", "overwrite"}) {
    SCOPED_TRACE(damage);
    const std::string db = dir / "data/jobs.db";
    if (std::string(damage) == "truncate") {
      std::filesystem::resize_file(db, std::filesystem::file_size(db) / 3);
    } else {
      std::ofstream(db, std::ios::trunc) << std::string(8192, 'x');
    }
    std::filesystem::remove(dir / "data/port");
    const CommandResult r =
        RunCommand(std::string(DEMD_PATH) + " serve --listen 127.0.0.1:0 --data-dir " +
                   (dir / "data") + " 2>&1");
    EXPECT_EQ(r.exit_code, 1) << r.out;
    EXPECT_NE(r.out.find("is damaged"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("move it aside"), std::string::npos) << r.out;
    EXPECT_TRUE(std::filesystem::exists(db)) << "kept for the user to restore";
  }
}

}  // namespace
}  // namespace dem
