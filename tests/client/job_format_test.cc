#include "client/job_format.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace dem::client {
namespace {

dem::v1::Progress SampleProgress() {
  dem::v1::Progress p;
  p.set_phase(dem::v1::PHASE_SAMPLING);
  p.set_step(500);
  p.set_total_steps(1000);
  p.set_simulated_time_s(1.25);
  p.set_eta_s(185);
  p.set_particle_steps_per_second(3.2e6);
  p.set_kinetic_energy_j(1.23e-5);
  p.set_revolutions(0.5);
  return p;
}

TEST(JobFormat, ProgressLineExact) {
  EXPECT_EQ(FormatProgressLine(SampleProgress(), 10),
            "sampling [#####.....]  50.0%  t=1.250 s  rev 0.50  ETA 3m05s  3.2M p-steps/s  "
            "KE 1.23e-05 J");
}

TEST(JobFormat, ProgressLineWithoutBarAndUnknowns) {
  dem::v1::Progress p;
  p.set_phase(dem::v1::PHASE_SETTLING);
  p.set_eta_s(-1);
  p.set_kinetic_energy_j(std::numeric_limits<double>::quiet_NaN());
  // No total yet: 0%, no bar, no revolutions before rotation, ETA unknown.
  EXPECT_EQ(FormatProgressLine(p, 0), "settling   0.0%  t=0.000 s  ETA --  0 p-steps/s  KE n/a");
}

TEST(JobFormat, BarIsFullOnlyAtTheEndAndPercentClamped) {
  dem::v1::Progress p = SampleProgress();
  p.set_step(999);
  EXPECT_NE(FormatProgressLine(p, 10).find("[#########.]"), std::string::npos);
  p.set_step(1200);  // the total is an estimate: never show more than 100%
  EXPECT_DOUBLE_EQ(ProgressPercent(p), 100.0);
  EXPECT_NE(FormatProgressLine(p, 10).find("[##########] 100.0%"), std::string::npos);
}

TEST(JobFormat, Rates) {
  EXPECT_EQ(FormatRate(3.2e6), "3.2M");
  EXPECT_EQ(FormatRate(850), "850");
  EXPECT_EQ(FormatRate(12500), "12.5k");
  EXPECT_EQ(FormatRate(150e6), "150M");
  EXPECT_EQ(FormatRate(1.5e9), "1.5G");
  EXPECT_EQ(FormatRate(999999), "1.0M");  // not "1000k"
  EXPECT_EQ(FormatRate(-1), "-");
}

TEST(JobFormat, DurationsAndBytes) {
  EXPECT_EQ(FormatDuration(5.4), "5s");
  EXPECT_EQ(FormatDuration(185), "3m05s");
  EXPECT_EQ(FormatDuration(3720), "1h02m");
  EXPECT_EQ(FormatDuration(-1), "--");
  EXPECT_EQ(FormatBytes(12), "12 B");
  EXPECT_EQ(FormatBytes(1536), "1.5 KiB");
  EXPECT_EQ(FormatBytes(3 * 1024 * 1024), "3.0 MiB");
}

TEST(JobFormat, StateNamesRoundTrip) {
  for (auto s :
       {dem::v1::JOB_STATE_QUEUED, dem::v1::JOB_STATE_RUNNING, dem::v1::JOB_STATE_SUCCEEDED,
        dem::v1::JOB_STATE_FAILED, dem::v1::JOB_STATE_CANCELLED}) {
    EXPECT_EQ(ParseStateName(StateName(s)), s);
  }
  EXPECT_EQ(StateName(dem::v1::JOB_STATE_CANCELLED), "cancelled");
  EXPECT_FALSE(ParseStateName("unspecified").has_value());
  EXPECT_FALSE(ParseStateName("Running").has_value());
  EXPECT_TRUE(IsTerminal(dem::v1::JOB_STATE_FAILED));
  EXPECT_FALSE(IsTerminal(dem::v1::JOB_STATE_RUNNING));
}

TEST(JobFormat, FrameLine) {
  dem::v1::MeanFieldFrame f;
  f.set_samples(12);
  f.set_angle_of_repose_deg(27.34);
  f.set_flowing_layer_thickness_m(0.0121);
  f.set_surface_speed_m_s(std::nan(""));
  f.set_window_start_s(2);
  f.set_window_end_s(3.25);
  EXPECT_EQ(FormatFrameLine(f),
            "frame    samples 12  angle 27.3 deg  flowing layer 12.1 mm  surface speed n/a  "
            "window 2.00-3.25 s");
}

TEST(JobFormat, SummaryOfFinishedJob) {
  dem::v1::Job job;
  job.set_id("j-000017");
  job.set_state(dem::v1::JOB_STATE_SUCCEEDED);
  job.mutable_spec()->set_fill(0.3);
  job.mutable_spec()->set_rpm(15);
  job.mutable_spec()->set_d(0.004);
  job.mutable_spec()->set_name("smooth");
  job.set_particle_count(5123);
  *job.mutable_progress() = SampleProgress();
  job.set_result_size_bytes(2048);
  job.set_result_sha256("ab12");
  const std::string s = FormatJobSummary(job);
  EXPECT_NE(s.find("job        j-000017  \"smooth\"\n"), std::string::npos) << s;
  EXPECT_NE(s.find("state      succeeded\n"), std::string::npos) << s;
  EXPECT_NE(s.find("progress   done, 500 steps\n"), std::string::npos) << s;
  EXPECT_NE(s.find("particles  5123 bed, 0 wall\n"), std::string::npos) << s;
  EXPECT_NE(s.find("spec       fill 0.3, rpm 15, d 4 mm, smooth wall\n"), std::string::npos) << s;
  EXPECT_NE(s.find("result     2048 bytes (2.0 KiB), sha256 ab12\n"), std::string::npos) << s;
  EXPECT_EQ(s.find("ETA"), std::string::npos) << "no ETA for a finished job\n" << s;
  EXPECT_EQ(s.find("message"), std::string::npos) << s;
}

TEST(JobFormat, SummaryOfRunningAndFailedJobs) {
  dem::v1::Job job;
  job.set_id("j-2");
  job.set_state(dem::v1::JOB_STATE_RUNNING);
  *job.mutable_progress() = SampleProgress();
  job.mutable_spec()->set_roughness(0.002);
  std::string s = FormatJobSummary(job);
  EXPECT_NE(s.find("state      running (sampling)\n"), std::string::npos) << s;
  EXPECT_NE(s.find("ETA 3m05s"), std::string::npos) << s;
  EXPECT_NE(s.find("progress   50.0%  step 500 of 1000\n"), std::string::npos) << s;
  EXPECT_NE(s.find("roughness 2 mm"), std::string::npos) << s;
  job.set_state(dem::v1::JOB_STATE_FAILED);
  job.set_message("overlap guard: 0.12 d at step 400");
  s = FormatJobSummary(job);
  EXPECT_NE(s.find("message    overlap guard: 0.12 d at step 400\n"), std::string::npos) << s;
}

TEST(JobFormat, TableAlignsColumns) {
  std::vector<dem::v1::Job> jobs(2);
  jobs[0].set_id("j-000002");
  jobs[0].set_state(dem::v1::JOB_STATE_RUNNING);
  jobs[0].mutable_progress()->set_step(425);
  jobs[0].mutable_progress()->set_total_steps(1000);
  jobs[0].set_particle_count(12345);
  jobs[0].mutable_spec()->set_name("long run");
  jobs[0].mutable_spec()->set_fill(0.3);
  jobs[0].mutable_spec()->set_rpm(15);
  jobs[0].mutable_spec()->set_d(0.002);
  jobs[0].mutable_spec()->set_roughness(0.0025);
  jobs[0].mutable_spec()->set_fidelity(dem::v1::FIDELITY_FAST);
  jobs[0].set_sweep("walls");
  jobs[0].set_created_unix_s(1700000000);
  jobs[1].set_id("j-000001");
  jobs[1].set_state(dem::v1::JOB_STATE_QUEUED);
  jobs[1].set_particle_count(7);
  jobs[1].mutable_spec()->set_fill(0.2);
  jobs[1].mutable_spec()->set_rpm(2.5);
  jobs[1].mutable_spec()->set_d(0.004);
  jobs[1].set_created_unix_s(1700000000);
  EXPECT_EQ(
      FormatJobTable(jobs, /*utc=*/true),
      "ID        STATE    PROGRESS  FILL  RPM  D_MM  WALL         FIDELITY   PARTICLES  SWEEP  "
      "NAME      CREATED\n"
      "j-000002  running  42%       0.3   15   2     rough 2.5mm  fast       12345      walls  "
      "long run  2023-11-14 22:13:20Z\n"
      "j-000001  queued   -         0.2   2.5  4     smooth       reference  7          -      "
      "-         2023-11-14 22:13:20Z\n");
}

}  // namespace
TEST(JobFormat, NamesCannotReachTheTerminal) {
  EXPECT_EQ(Printable("plain caf\xc3\xa9"), "plain caf\xc3\xa9");
  EXPECT_EQ(Printable("a\x1b[2Jb"), "a\\x1b[2Jb");
  EXPECT_EQ(Printable("t\x07\x7f"), "t\\x07\\x7f");
  EXPECT_EQ(Printable("c1 \xc2\x9b"), "c1 \\x9b");
  dem::v1::Job job;
  job.set_id("j-000001");
  job.mutable_spec()->set_name("\x1b]0;owned\x07");
  const std::string table = FormatJobTable({job});
  EXPECT_EQ(table.find('\x1b'), std::string::npos) << table;
  EXPECT_EQ(FormatJobSummary(job).find('\x1b'), std::string::npos);
}

}  // namespace dem::client
