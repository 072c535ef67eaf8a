// Nothing is lost: a real `demd serve` killed with SIGKILL at five points (before the first
// checkpoint, in the middle of a checkpoint write, mid-sampling, in the middle of the result
// write, after completion) and started again finishes the job with the arrays of an
// uninterrupted `demd run` of the same spec and thread count, bit for bit. And `demd run
// --checkpoint` stopped by SIGTERM exits 75 and resumes when run again.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <string>

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "core/engine/simd_level.h"
#include "server/checkpoint_file.h"
#include "tests/server/demd_process.h"
#include "tests/server/test_util.h"

namespace dem {
namespace {

using std::chrono::seconds;

// About 480 particles on one thread at the fast preset; a one-revolution window (about 3 s).
constexpr const char* kSpec =
    R"({"fill": 0.15, "roughness": 0.004, "rpm": 60, "d": 0.008, "fidelity": "FIDELITY_FAST",
        "settle_time": 0.15, "warmup_revolutions": 0.1, "sample_revolutions": 1.0,
        "threads": 1, "name": "resume", "outputs": {"band_x_min": -0.03, "band_x_max": 0.0}})";

// Same arrays and the same physical summary (wall time and rate aside).
void ExpectSameResult(const std::string& reference, const std::string& result) {
  ASSERT_TRUE(std::filesystem::exists(result)) << result;
  for (const char* group : {"/particles", "/fields", "/trajectories", "/band", "/topography"}) {
    const CommandResult d =
        RunCommand("h5diff -q " + reference + " " + result + " " + group + " " + group + " 2>&1");
    EXPECT_EQ(d.exit_code, 0) << group << " differs: " << d.out;
  }
  hid_t a = H5Fopen(reference.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  hid_t b = H5Fopen(result.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  for (const char* name :
       {"simulated_time_s", "max_overlap_ratio", "kinetic_energy_J", "max_kinetic_energy_J",
        "max_centre_radius_m", "settle_time_s", "final_skin_m", "angle_of_repose_deg",
        "surface_speed_m_s", "recirculation_time_s", "recirculation_time_se_s",
        "recirculation_time_complete_trips_s"}) {
    const double x = testing::ReadDoubleAttr(a, "summary", name);
    const double y = testing::ReadDoubleAttr(b, "summary", name);
    EXPECT_TRUE(std::memcmp(&x, &y, sizeof x) == 0) << name << ": " << x << " vs " << y;
  }
  for (const char* name : {"steps", "list_builds", "settle_capped", "bed_lattice_placement"}) {
    const int64_t x = testing::ReadIntAttr(a, "summary", name);
    EXPECT_GE(x, 0) << name << " is missing";
    EXPECT_EQ(x, testing::ReadIntAttr(b, "summary", name)) << name;
  }
  H5Fclose(a);
  H5Fclose(b);
}

class ResumeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::ofstream(dir_ / "spec.json") << kSpec;
    reference_ = dir_ / "reference.h5";
    const CommandResult r =
        RunCommand(std::string(DEMD_PATH) + " run --spec " + (dir_ / "spec.json") + " --out " +
                   reference_ + " > " + (dir_ / "ref.log") + " 2>&1");
    ASSERT_EQ(r.exit_code, 0) << "see " << (dir_ / "ref.log");
  }

  // Submits the spec to `demd` and returns the job id.
  std::string Submit(const DemdProcess& demd) {
    const CommandResult r = Demctl(demd.address(), "submit --spec " + (dir_ / "spec.json"));
    EXPECT_EQ(r.exit_code, 0);
    return Trim(r.out);
  }
  std::string Status(const DemdProcess& demd, const std::string& id) {
    return Demctl(demd.address(), "status " + id + " --json").out;
  }
  std::string data() const { return dir_ / "data"; }
  std::string CheckpointOf(const std::string& id) const {
    return data() + "/checkpoints/" + id + ".h5";
  }

  // Restarts demd on the data dir, waits for the job and compares its result with the reference.
  void FinishAndCompare(const std::string& id, int expected_resumes) {
    DemdProcess demd(data(), 1, {"--checkpoint-interval", "200ms"});
    ASSERT_GT(demd.port(), 0);
    ASSERT_EQ(Demctl(demd.address(), "watch " + id + " > /dev/null").exit_code, 0) << demd.Log();
    const std::string json = Status(demd, id);
    EXPECT_NE(json.find("SUCCEEDED"), std::string::npos) << json;
    EXPECT_NE(json.find("\"resumes\": " + std::to_string(expected_resumes)), std::string::npos)
        << json;
    const std::string result = data() + "/results/" + id + ".h5";
    ExpectSameResult(reference_, result);
    // Provenance: the job, its spec hash as the server reports it, the resumes, the build.
    hid_t f = H5Fopen(result.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    EXPECT_EQ(testing::ReadStringAttr(f, "provenance", "job_id"), id);
    const std::string hash = testing::ReadStringAttr(f, "provenance", "spec_sha256");
    EXPECT_EQ(hash.size(), 64u);
    EXPECT_NE(json.find("\"spec_sha256\": \"" + hash + "\""), std::string::npos) << json;
    EXPECT_EQ(testing::ReadIntAttr(f, "provenance", "resumes"), expected_resumes);
    EXPECT_EQ(testing::ReadIntAttr(f, "provenance", "threads"), 1);
    EXPECT_FALSE(testing::ReadStringAttr(f, "provenance", "git_commit").empty());
    // demd inherits this process's environment (DEM_SIMD) and CPU, so the same level.
    EXPECT_EQ(testing::ReadStringAttr(f, "provenance", "simd_level"),
              SimdLevelName(ResolveSimdLevel(SimdLevel::kAuto)));
    EXPECT_NE(testing::ReadStringAttr(f, "provenance", "spec_json").find("\"rpm\":60"),
              std::string::npos);
    H5Fclose(f);
    EXPECT_FALSE(std::filesystem::exists(CheckpointOf(id))) << "removed once the job ended";
    for (const auto& e : std::filesystem::directory_iterator(data() + "/results"))
      EXPECT_NE(e.path().extension(), ".partial") << e.path();
  }

  testing::TempDir dir_;
  std::string reference_;
};

TEST_F(ResumeTest, KilledBeforeTheFirstCheckpointStartsOver) {
  std::string id;
  {
    DemdProcess demd(data(), 1, {"--checkpoint-interval", "200ms"}, {"DEMD_FAILPOINT=job-started"});
    id = Submit(demd);
    ASSERT_TRUE(testing::WaitFor(
        [&] { return demd.Log().find("failpoint job-started") != std::string::npos; },
        seconds(30)));
    EXPECT_FALSE(std::filesystem::exists(CheckpointOf(id)));
    demd.Kill();
  }
  FinishAndCompare(id, 0);
}

TEST_F(ResumeTest, KilledDuringACheckpointWriteResumesFromThePreviousOne) {
  std::string id;
  {
    DemdProcess demd(data(), 1, {"--checkpoint-interval", "200ms"},
                     {"DEMD_FAILPOINT=checkpoint-write:3"});
    id = Submit(demd);
    ASSERT_TRUE(testing::WaitFor(
        [&] { return demd.Log().find("failpoint checkpoint-write reached") != std::string::npos; },
        seconds(60)));
    demd.Kill();
  }
  EXPECT_TRUE(std::filesystem::exists(CheckpointOf(id) + ".tmp")) << "the write was cut";
  ASSERT_TRUE(CheckpointReader::Open(CheckpointOf(id)).ok()) << "the previous one is intact";
  FinishAndCompare(id, 1);
}

TEST_F(ResumeTest, KilledMidSamplingResumesFromTheLastCheckpoint) {
  std::string id;
  {
    DemdProcess demd(data(), 1, {"--checkpoint-interval", "200ms"});
    id = Submit(demd);
    int64_t first_sampling_step = -1;
    ASSERT_TRUE(testing::WaitFor(
        [&] {
          auto r = CheckpointReader::Open(CheckpointOf(id));
          if (!r.ok() || (*r)->header().phase != 3) return false;
          if (first_sampling_step < 0) first_sampling_step = (*r)->header().step;
          return (*r)->header().step > first_sampling_step;
        },
        seconds(60)))
        << demd.Log();
    demd.Kill();
  }
  FinishAndCompare(id, 1);
}

TEST_F(ResumeTest, KilledDuringTheResultWriteResumesAndWritesItAgain) {
  std::string id;
  {
    DemdProcess demd(data(), 1, {"--checkpoint-interval", "200ms"},
                     {"DEMD_FAILPOINT=result-write"});
    id = Submit(demd);
    ASSERT_TRUE(testing::WaitFor(
        [&] { return demd.Log().find("failpoint result-write reached") != std::string::npos; },
        seconds(60)));
    demd.Kill();
  }
  EXPECT_TRUE(std::filesystem::exists(data() + "/results/" + id + ".h5.partial"));
  FinishAndCompare(id, 1);
}

TEST_F(ResumeTest, KilledAfterCompletionKeepsTheResult) {
  std::string id, sha;
  {
    DemdProcess demd(data(), 1, {"--checkpoint-interval", "200ms"});
    id = Submit(demd);
    ASSERT_EQ(Demctl(demd.address(), "watch " + id + " > /dev/null").exit_code, 0);
    demd.Kill();
  }
  FinishAndCompare(id, 0);
}

TEST_F(ResumeTest, SigtermDrainsAtTheCurrentStepAndTheNextServerResumes) {
  std::string id;
  int64_t sampling_start = 0;
  {
    DemdProcess demd(data(), 1, {"--checkpoint-interval", "10min"});
    id = Submit(demd);
    // The phase change into sampling writes a checkpoint; stop right after it.
    ASSERT_TRUE(testing::WaitFor(
        [&] {
          auto r = CheckpointReader::Open(CheckpointOf(id));
          if (r.ok() && (*r)->header().phase == 3) sampling_start = (*r)->header().step;
          return sampling_start > 0;
        },
        seconds(60)));
    const int status = demd.Stop();
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << demd.Log();
    EXPECT_NE(demd.Log().find("drained in"), std::string::npos);
  }
  // No interval checkpoint is due: the latest one is the drain's, at the step the job had reached.
  auto saved = CheckpointReader::Open(CheckpointOf(id));
  ASSERT_TRUE(saved.ok());
  EXPECT_EQ((*saved)->header().phase, 3);
  EXPECT_GT((*saved)->header().step, sampling_start);
  saved->reset();
  FinishAndCompare(id, 1);
}

TEST_F(ResumeTest, AJobOfAnotherRpmReusesTheSettledBedBitForBit) {
  std::string other = kSpec;
  other.replace(other.find("\"rpm\": 60"), 9, "\"rpm\": 45");
  std::ofstream(dir_ / "rpm45.json") << other;
  const std::string fresh = dir_ / "rpm45-fresh.h5";
  ASSERT_EQ(RunCommand(std::string(DEMD_PATH) + " run --spec " + (dir_ / "rpm45.json") + " --out " +
                       fresh + " > /dev/null 2>&1")
                .exit_code,
            0);
  DemdProcess demd(data(), 1);
  const std::string first = Submit(demd);  // rpm 60: settles, shares its bed
  ASSERT_EQ(Demctl(demd.address(), "watch " + first + " > /dev/null").exit_code, 0);
  EXPECT_EQ(Status(demd, first).find("\"settled_bed_reused\": true"), std::string::npos);
  const std::string second =
      Trim(Demctl(demd.address(), "submit --spec " + (dir_ / "rpm45.json")).out);
  ASSERT_EQ(Demctl(demd.address(), "watch " + second + " > /dev/null").exit_code, 0);
  EXPECT_NE(Status(demd, second).find("\"settled_bed_reused\": true"), std::string::npos)
      << Status(demd, second);
  ExpectSameResult(fresh, data() + "/results/" + second + ".h5");
  // Another wall settles afresh.
  std::string rough = kSpec;
  rough.replace(rough.find("\"roughness\": 0.004"), 18, "\"roughness\": 0.003");
  std::ofstream(dir_ / "rough.json") << rough;
  const std::string third =
      Trim(Demctl(demd.address(), "submit --spec " + (dir_ / "rough.json")).out);
  ASSERT_EQ(Demctl(demd.address(), "watch " + third + " > /dev/null").exit_code, 0);
  EXPECT_EQ(Status(demd, third).find("\"settled_bed_reused\": true"), std::string::npos);
}

TEST_F(ResumeTest, ADrainingServerRefusesSubmissionsAndStillAnswers) {
  DemdProcess demd(data(), 1, {}, {"DEMD_FAILPOINT=drain"});
  const std::string id = Submit(demd);
  ASSERT_EQ(Demctl(demd.address(), "watch " + id + " > /dev/null").exit_code, 0);
  EXPECT_EQ(HealthStatus(demd.address()), 1) << "SERVING";
  const pid_t pid = demd.pid();
  kill(pid, SIGTERM);  // the drain blocks at its failpoint: the server stays in it
  ASSERT_TRUE(testing::WaitFor(
      [&] { return demd.Log().find("failpoint drain reached") != std::string::npos; },
      seconds(30)));
  const CommandResult refused =
      Demctl(demd.address(), "submit --spec " + (dir_ / "spec.json") + " --new-run 2>&1");
  EXPECT_EQ(refused.exit_code, 3) << refused.out;  // UNAVAILABLE
  EXPECT_NE(refused.out.find("shutting down"), std::string::npos) << refused.out;
  EXPECT_NE(Status(demd, id).find("SUCCEEDED"), std::string::npos) << "reads still answered";
  EXPECT_EQ(HealthStatus(demd.address()), 2) << "NOT_SERVING while draining";
  demd.Kill();
}

TEST_F(ResumeTest, ForegroundRunCheckpointsOnSigtermAndResumes) {
  const std::string cp = dir_ / "run.h5.ckpt";
  const std::string out = dir_ / "out.h5";
  const std::string cmd = std::string(DEMD_PATH) + " run --spec " + (dir_ / "spec.json") +
                          " --out " + out + " --checkpoint " + cp + " --checkpoint-interval 100ms";
  pid_t pid = fork();
  if (pid == 0) {
    freopen((dir_ / "run1.log").c_str(), "w", stderr);
    freopen((dir_ / "run1.out").c_str(), "w", stdout);
    execl("/bin/sh", "sh", "-c", ("exec " + cmd).c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  // Stop it once it is sampling (a checkpoint of phase 3 exists).
  ASSERT_TRUE(testing::WaitFor(
      [&] {
        auto r = CheckpointReader::Open(cp);
        return r.ok() && (*r)->header().phase == 3;
      },
      seconds(60)));
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 75) << "checkpointed: run me again";
  EXPECT_FALSE(std::filesystem::exists(out));
  const CommandResult again = RunCommand(cmd + " > " + (dir_ / "run2.log") + " 2>&1");
  EXPECT_EQ(again.exit_code, 0);
  std::ifstream log(dir_ / "run2.log");
  const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("resuming"), std::string::npos) << text;
  ExpectSameResult(reference_, out);
  EXPECT_FALSE(std::filesystem::exists(cp)) << "removed after the result was written";
}

TEST_F(ResumeTest, ForegroundRunRefusesACheckpointOfAnotherSpec) {
  const std::string cp = dir_ / "other.ckpt";
  // A checkpoint of this spec ...
  pid_t pid = fork();
  if (pid == 0) {
    freopen("/dev/null", "w", stderr);
    execl(DEMD_PATH, DEMD_PATH, "run", "--spec", (dir_ / "spec.json").c_str(), "--out",
          (dir_ / "x.h5").c_str(), "--checkpoint", cp.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  ASSERT_TRUE(testing::WaitFor([&] { return CheckpointReader::Open(cp).ok(); }, seconds(60)));
  kill(pid, SIGTERM);
  waitpid(pid, nullptr, 0);
  // ... offered to another one.
  std::string other = kSpec;
  other.replace(other.find("\"rpm\": 60"), 9, "\"rpm\": 30");
  std::ofstream(dir_ / "other.json") << other;
  const CommandResult r =
      RunCommand(std::string(DEMD_PATH) + " run --spec " + (dir_ / "other.json") + " --out " +
                 (dir_ / "y.h5") + " --checkpoint " + cp + " 2>&1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("another spec"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(cp)) << "kept: the user decides";
}

}  // namespace
}  // namespace dem
