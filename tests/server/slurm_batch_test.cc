// The Slurm backend's pure parts: what squeue and sbatch print, the sbatch command line, the time
// and memory asked for, the batch script (run by bash here, with a stand-in for demd run that
// exits as demd run does), and the events file a batch job streams its progress through. The
// backend against a real Slurm is tests/slurm/slurm_backend_test.sh.
#include <sys/stat.h>
#include <sys/wait.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "server/run_events.h"
#include "server/slurm/slurm_batch.h"
#include "server/subprocess.h"
#include "tests/server/test_util.h"

namespace dem {
namespace {

TEST(SlurmBatchTest, ParsesSqueueWithArraysUnfolded) {
  const auto jobs = ParseSqueue(
      "12|RUNNING|None\n13_1|COMPLETED|None\n14_[0-2,5]|PENDING|Resources\nnot a line\n");
  ASSERT_EQ(jobs.size(), 6u);
  EXPECT_EQ(jobs.at("12").state, "RUNNING");
  EXPECT_EQ(jobs.at("13_1").state, "COMPLETED");
  for (const char* id : {"14_0", "14_1", "14_2", "14_5"}) {
    EXPECT_EQ(jobs.at(id).state, "PENDING") << id;
    EXPECT_EQ(jobs.at(id).reason, "Resources") << id;
  }
  EXPECT_EQ(jobs.count("14_3"), 0u);
}

TEST(SlurmBatchTest, PhasesOfSlurmStates) {
  EXPECT_EQ(PhaseOf("PENDING"), SlurmPhase::kPending);
  EXPECT_EQ(PhaseOf("COMPLETING"), SlurmPhase::kRunning);
  for (const char* s :
       {"COMPLETED", "FAILED", "TIMEOUT", "OUT_OF_MEMORY", "NODE_FAIL", "CANCELLED", "PREEMPTED"})
    EXPECT_EQ(PhaseOf(s), SlurmPhase::kEnded) << s;
}

TEST(SlurmBatchTest, SbatchOutputAndArguments) {
  EXPECT_EQ(*ParseSbatchOutput("4711\n"), "4711");
  EXPECT_EQ(*ParseSbatchOutput("4711;cluster\n"), "4711");
  EXPECT_FALSE(ParseSbatchOutput("sbatch: error: Batch job submission failed\n").ok());
  SlurmOptions o;
  o.partition = "long";
  o.extra_args = {"--qos=paper"};
  o.signal_margin_s = 90;
  BatchRequest r{{"j-000001", "j-000002"}, 4, 1000, 30};
  const auto a = SbatchArgs(o, r, "/data", "/data/slurm/run-job.sh", "/data/slurm/array.ids");
  auto has = [&](const std::string& s) { return std::find(a.begin(), a.end(), s) != a.end(); };
  for (const char* s : {"--cpus-per-task=4", "--mem=1000M", "--time=30", "--signal=B:TERM@90",
                        "--array=0-1", "--partition=long", "--qos=paper", "--no-requeue"})
    EXPECT_TRUE(has(s)) << s;
  EXPECT_FALSE(has("--account="));
  EXPECT_EQ(a[a.size() - 2], "/data/slurm/run-job.sh");
  EXPECT_EQ(a.back(), "@/data/slurm/array.ids");
  r.job_ids.resize(1);
  const auto single = SbatchArgs(o, r, "/data", "/s.sh", "");
  EXPECT_EQ(single.back(), "j-000001");
  EXPECT_EQ(std::count_if(single.begin(), single.end(),
                          [](const std::string& s) { return s.rfind("--array", 0) == 0; }),
            0);
}

TEST(SlurmBatchTest, TimeLimitHasAMarginAndACap) {
  SlurmOptions o;
  EXPECT_EQ(TimeLimitMinutes(0, o), 10);      // 10 min for the start and the write
  EXPECT_EQ(TimeLimitMinutes(3600, o), 100);  // 1.5 h + 10 min
  o.max_time_s = 3600;
  EXPECT_EQ(TimeLimitMinutes(86400, o), 60);  // the cap
  o.max_time_s = 60;
  EXPECT_EQ(TimeLimitMinutes(86400, o), 1);
  EXPECT_EQ(MemoryMb(0), 256);
  EXPECT_EQ(MemoryMb(int64_t{1} << 30), 1280 + 256);
}

// The script with a stand-in demd that records its arguments and exits as asked: the exit code
// file gets demd run's code, also when the script's SIGTERM is passed on to it.
TEST(SlurmBatchTest, ScriptRecordsTheExitCodeAndForwardsTerm) {
  testing::TempDir dir;
  const std::string data = dir.path() / "data";
  std::filesystem::create_directories(data + "/slurm/j-000007");
  const std::string fake = dir.path() / "demd";
  // Exits 0 at once, or (FAKE_WAIT) waits for SIGTERM and exits 75 like demd run --checkpoint.
  std::ofstream(fake) << "#!/bin/bash\necho \"$@\" > " << data << "/args\n"
                      << "if [ -n \"${FAKE_WAIT:-}\" ]; then trap 'exit 75' TERM; "
                         "while :; do sleep 0.05; done; fi\nexit 0\n";
  std::filesystem::permissions(fake, std::filesystem::perms::owner_all);
  const std::string script = dir.path() / "run-job.sh";
  std::ofstream(script) << BatchScript(data, fake, 30, 1000, 2000);
  auto ran = RunCommand({"bash", script, "j-000007"});
  ASSERT_TRUE(ran.ok());
  EXPECT_EQ(ran->exit_code, 0);
  const BatchJobFiles files = FilesOf(data, "j-000007");
  std::ifstream code(files.exit_code);
  int c = -1;
  code >> c;
  EXPECT_EQ(c, 0);
  std::ifstream args_file(data + "/args");
  std::string args((std::istreambuf_iterator<char>(args_file)), {});
  const std::vector<std::string> expected = {"run --job-id j-000007",
                                             "--spec " + files.spec,
                                             "--out " + data + "/results/j-000007.h5",
                                             "--checkpoint " + data + "/checkpoints/j-000007.h5",
                                             "--checkpoint-interval 30s",
                                             "--events " + files.events,
                                             "--max-particles 1000",
                                             "--max-wall-particles 2000"};
  for (const std::string& s : expected)
    EXPECT_NE(args.find(s), std::string::npos) << s << " in " << args;

  // Slurm's --signal=B:TERM reaches the script: demd run gets it and its 75 is recorded.
  auto term = RunCommand({"bash", "-c",
                          "FAKE_WAIT=1 bash " + script +
                              " j-000007 & p=$!; sleep 0.5; "
                              "kill -TERM $p; wait $p; echo $?"});
  ASSERT_TRUE(term.ok());
  EXPECT_EQ(term->out, "75\n");
  std::ifstream code2(files.exit_code);
  code2 >> c;
  EXPECT_EQ(c, 75);
}

// Slurm may send the TERM up to a minute early, so a job with a short limit can get it before the
// script has started demd run (seen on the one-node cluster of tests/slurm: the script died with
// no exit code, and demd took the job for failed). Here the TERM comes while the script waits for
// its array map, a FIFO: it must still reach demd run (75), or, where demd run dies of it before
// it can save (143), be recorded as 75 so that the job runs again from its last checkpoint.
TEST(SlurmBatchTest, ATermBeforeDemdRunStartsIsPassedOn) {
  testing::TempDir dir;
  const std::string data = dir.path() / "data";
  std::filesystem::create_directories(data + "/slurm/j-000007");
  const std::string fake = dir.path() / "demd";
  // FAKE_WAIT: saves on SIGTERM and exits 75, like demd run; otherwise dies of it.
  std::ofstream(fake) << "#!/bin/bash\n"
                      << "[ -n \"${FAKE_WAIT:-}\" ] && trap 'exit 75' TERM\n"
                      << "while :; do sleep 0.05; done\n";
  std::filesystem::permissions(fake, std::filesystem::perms::owner_all);
  const std::string script = dir.path() / "run-job.sh";
  std::ofstream(script) << BatchScript(data, fake, 30, 1000, 2000);
  const std::string map = dir.path() / "array.ids";
  const BatchJobFiles files = FilesOf(data, "j-000007");
  for (const char* wait : {"FAKE_WAIT=1", "FAKE_WAIT="}) {
    std::filesystem::remove(map);
    ASSERT_EQ(::mkfifo(map.c_str(), 0600), 0);
    auto term =
        RunCommand({"bash", "-c",
                    std::string(wait) + " SLURM_ARRAY_TASK_ID=0 bash " + script + " @" + map +
                        " & p=$!; sleep 0.3; kill -TERM $p; sleep 0.2; echo j-000007 > " + map +
                        "; wait $p; echo $?"});
    ASSERT_TRUE(term.ok());
    EXPECT_EQ(term->out, "75\n") << wait;
    std::ifstream code(files.exit_code);
    int c = -1;
    code >> c;
    EXPECT_EQ(c, 75) << wait;
  }
}

TEST(SlurmBatchTest, EventsFileIsReadLineByLineAndSkipsATornEnd) {
  testing::TempDir dir;
  const std::string path = dir.path() / "events.jsonl";
  {
    auto w = EventFileWriter::Open(path);
    ASSERT_TRUE(w.ok());
    for (int step : {100, 200}) {
      v1::JobEvent ev;
      ev.mutable_progress()->set_step(step);
      (*w)->Write(ev);
    }
  }
  std::ofstream(path, std::ios::app) << "{\"progress\":{\"step\":\"3";  // killed mid-line
  int64_t offset = 0;
  auto events = ReadNewEvents(path, &offset);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[1].progress().step(), 200);
  EXPECT_TRUE(ReadNewEvents(path, &offset).empty()) << "the torn line waits for its newline";
  std::ofstream(path, std::ios::app) << "00\"}}\n";
  events = ReadNewEvents(path, &offset);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].progress().step(), 300);
  EXPECT_TRUE(ReadNewEvents(path, &offset).empty());
}

}  // namespace
}  // namespace dem
