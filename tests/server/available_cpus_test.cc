// A job's default thread count follows what the process was granted (issue 17, item 4): the
// affinity mask, OMP_NUM_THREADS and SLURM_CPUS_PER_TASK, never the host's core count.
#include "server/available_cpus.h"

#include <sched.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "tests/server/demd_process.h"
#include "tests/server/test_util.h"

namespace dem {
namespace {

TEST(AvailableCpus, TheSmallestGrantWins) {
  EXPECT_EQ(GrantedCpus(8, nullptr, nullptr).cpus, 8);
  EXPECT_EQ(GrantedCpus(8, nullptr, nullptr).source, "affinity mask");
  EXPECT_EQ(GrantedCpus(8, "3", nullptr).cpus, 3);
  EXPECT_EQ(GrantedCpus(8, "3", nullptr).source, "OMP_NUM_THREADS");
  EXPECT_EQ(GrantedCpus(8, "3", "2").cpus, 2);
  EXPECT_EQ(GrantedCpus(8, "3", "2").source, "SLURM_CPUS_PER_TASK");
  // A variable above the mask does not add CPUs; a mask of 0 (unknown) still gives one thread.
  EXPECT_EQ(GrantedCpus(2, "16", "4").cpus, 2);
  EXPECT_EQ(GrantedCpus(0, nullptr, nullptr).cpus, 1);
  for (const char* junk : {"", "0", "-2", "2x", "lots", "99999999"})
    EXPECT_EQ(GrantedCpus(4, junk, junk).cpus, 4) << "'" << junk << "' is not a grant";
}

TEST(AvailableCpus, ThisProcessCountsItsAffinityMask) {
  cpu_set_t set;
  ASSERT_EQ(sched_getaffinity(0, sizeof set, &set), 0);
  if (getenv("OMP_NUM_THREADS") == nullptr && getenv("SLURM_CPUS_PER_TASK") == nullptr) {
    EXPECT_EQ(GrantedCpus().cpus, CPU_COUNT(&set));
  }
}

// `demd run` under taskset (one CPU) and with the variables: the /spec threads it ran with.
int64_t ThreadsOfARunUnder(const testing::TempDir& dir, const std::string& prefix) {
  const std::string spec = dir / "spec.json";
  std::ofstream(spec) << R"({"fill": 0.05, "rpm": 60, "d": 0.008, "settleTime": 0.05,
                             "warmupRevolutions": 0, "sampleRevolutions": 0.01,
                             "outputs": {"meanFields": false, "finalParticles": false}})";
  const std::string out = dir / "r.h5";
  std::filesystem::remove(out);
  CommandResult r =
      RunCommand(prefix + " " + DEMD_PATH + " run --spec " + spec + " --out " + out + " 2>&1");
  EXPECT_EQ(r.exit_code, 0) << r.out;
  hid_t f = H5Fopen(out.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) return -1;
  const int64_t threads = testing::ReadIntAttr(f, "spec", "threads");
  H5Fclose(f);
  return threads;
}

TEST(AvailableCpus, DemdRunTakesItsThreadsFromTheGrant) {
  cpu_set_t mine;
  ASSERT_EQ(sched_getaffinity(0, sizeof mine, &mine), 0);
  if (CPU_COUNT(&mine) < 2 || !CPU_ISSET(0, &mine))
    GTEST_SKIP() << "needs CPU 0 and another to tell one CPU from all";
  testing::TempDir dir;
  EXPECT_EQ(ThreadsOfARunUnder(dir, "env -u OMP_NUM_THREADS -u SLURM_CPUS_PER_TASK taskset -c 0"),
            1);
  EXPECT_EQ(ThreadsOfARunUnder(dir, "env -u OMP_NUM_THREADS SLURM_CPUS_PER_TASK=1"), 1);
  EXPECT_EQ(ThreadsOfARunUnder(dir, "env -u SLURM_CPUS_PER_TASK OMP_NUM_THREADS=1"), 1);
  cpu_set_t set;
  ASSERT_EQ(sched_getaffinity(0, sizeof set, &set), 0);
  EXPECT_EQ(ThreadsOfARunUnder(dir, "env -u OMP_NUM_THREADS -u SLURM_CPUS_PER_TASK"),
            CPU_COUNT(&set));
}

}  // namespace
}  // namespace dem
