// What scripts lean on (issue 16), through a real demd on loopback and the real demctl: every bad
// field at once as google.rpc.BadRequest, dry runs that queue nothing and estimate from measured
// throughput, and sweeps under one label that queue all or nothing and can be rerun.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <sstream>

#include "common/sha256.h"
#include "dem/v1/dem.grpc.pb.h"
#include "google/protobuf/util/json_util.h"
#include "google/rpc/error_details.pb.h"
#include "google/rpc/status.pb.h"
#include "server/spec_validation.h"
#include "tests/server/demd_process.h"
#include "tests/server/test_util.h"

namespace dem {
namespace {

std::unique_ptr<v1::DemService::Stub> Stub(const DemdProcess& demd) {
  return v1::DemService::NewStub(
      grpc::CreateChannel(demd.address(), grpc::InsecureChannelCredentials()));
}

grpc::Status Submit(v1::DemService::Stub& stub, const v1::SubmitJobRequest& req,
                    v1::SubmitJobResponse* resp) {
  grpc::ClientContext call;
  call.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  return stub.SubmitJob(&call, req, resp);
}

// The tiny scene of the sweep tests (test_util.h TinySpec as demctl flags), without the window.
constexpr char kTinySweepFlags[] =
    "--rpm 60 --d 8mm --threads 1 --settle-time 0.05s --warmup-revolutions 0 ";

std::vector<v1::Job> ListAll(v1::DemService::Stub& stub, const std::string& sweep = "") {
  v1::ListJobsRequest req;
  req.set_sweep(sweep);
  v1::ListJobsResponse resp;
  grpc::ClientContext call;
  EXPECT_TRUE(stub.ListJobs(&call, req, &resp).ok());
  return {resp.jobs().begin(), resp.jobs().end()};
}

TEST(SpecValidationAll, EveryBadFieldIsReportedOnce) {
  v1::JobSpec spec = testing::TinySpec();
  spec.set_fill(0.9);
  spec.set_rpm(-1);
  spec.set_restitution(2);
  spec.mutable_outputs()->set_frame_interval(0);
  spec.mutable_outputs()->add_topography_planes_y(0.5);  // outside R = 0.07
  auto c = SpecToConfig(spec, {});
  ASSERT_FALSE(c.ok());
  std::vector<std::string> fields;
  for (const FieldViolation& v : c.status().violations()) {
    fields.push_back(v.field);
    EXPECT_NE(c.status().message().find(v.description), std::string::npos) << v.description;
  }
  EXPECT_EQ(fields,
            (std::vector<std::string>{"fill", "rpm", "restitution", "outputs.frame_interval",
                                      "outputs.topography_planes_y[0]"}));
  EXPECT_EQ(c.status().message().rfind("5 fields are invalid: fill = 0.9", 0), 0u)
      << c.status().message();
  // A range in units of d is not checked against a bad d: that d's violation says what to fix.
  v1::JobSpec bad_d = testing::TinySpec();
  bad_d.set_d(-1);
  bad_d.mutable_outputs()->set_grid_cell(1e-6);
  auto d = SpecToConfig(bad_d, {});
  ASSERT_EQ(d.status().violations().size(), 1u) << d.status().message();
  EXPECT_EQ(d.status().violations()[0].field, "d");
  // One bad field keeps the message it always had.
  v1::JobSpec one = testing::TinySpec();
  one.set_fill(0.9);
  EXPECT_EQ(SpecToConfig(one, {}).status().message(),
            "fill = 0.9 is outside the allowed range (0, 0.7]");
}

TEST(Scripting, BadFieldsComeAsBadRequestDetailsAndDemctlPrintsEach) {
  testing::TempDir dir;
  DemdProcess demd(dir / "data", 1);
  ASSERT_GT(demd.port(), 0);
  auto stub = Stub(demd);
  v1::SubmitJobRequest req;
  *req.mutable_spec() = testing::TinySpec();
  req.mutable_spec()->set_fill(0.9);
  req.mutable_spec()->set_d(0.1);
  req.set_sweep("has space");
  v1::SubmitJobResponse resp;
  const grpc::Status s = Submit(*stub, req, &resp);
  ASSERT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  google::rpc::Status details;
  ASSERT_TRUE(details.ParseFromString(s.error_details()));
  EXPECT_EQ(details.code(), grpc::StatusCode::INVALID_ARGUMENT);
  ASSERT_EQ(details.details_size(), 1);
  google::rpc::BadRequest bad;
  ASSERT_TRUE(details.details(0).UnpackTo(&bad));
  std::set<std::string> fields;
  for (const auto& v : bad.field_violations()) fields.insert(v.field());
  EXPECT_EQ(fields, (std::set<std::string>{"sweep", "fill", "d"}));

  CommandResult r =
      Demctl(demd.address(), "submit --fill 0.9 --rpm 200 --d 4mm --restitution 3 2>&1 >/dev/null");
  EXPECT_EQ(r.exit_code, 5) << r.out;
  EXPECT_NE(r.out.find("3 fields are invalid:\n  fill = 0.9"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\n  rpm = 200 is outside the allowed range [0.5, 60] rpm"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("\n  restitution = 3"), std::string::npos) << r.out;
  EXPECT_TRUE(ListAll(*stub).empty()) << "a refused job is not queued";
}

TEST(Scripting, DryRunQueuesNothingAndEstimatesFromMeasuredThroughput) {
  testing::TempDir dir;
  DemdProcess demd(dir / "data", 1);
  ASSERT_GT(demd.port(), 0);
  auto stub = Stub(demd);
  v1::SubmitJobRequest req;
  *req.mutable_spec() = testing::TinySpec();
  req.set_validate_only(true);
  v1::SubmitJobResponse dry;
  ASSERT_TRUE(Submit(*stub, req, &dry).ok());
  ASSERT_TRUE(dry.has_dry_run());
  EXPECT_FALSE(dry.has_job());
  const v1::DryRun d = dry.dry_run();  // a copy: `dry` is reused below
  EXPECT_GT(d.particle_count(), 0);
  EXPECT_GT(d.total_steps(), 1000);
  EXPECT_EQ(d.estimated_particle_steps(), d.particle_count() * d.total_steps());
  EXPECT_GT(d.memory_estimate_bytes(), 0);
  EXPECT_TRUE(d.effective_spec().has_density()) << "defaults are filled in";
  EXPECT_EQ(d.throughput_jobs(), 0) << "no job has run yet";
  EXPECT_EQ(d.eta_s(), 0.0);
  EXPECT_TRUE(ListAll(*stub).empty()) << "a dry run queues nothing";

  // The real submission agrees with the dry run; once it has run, the ETA has a measured rate.
  req.set_validate_only(false);
  v1::SubmitJobResponse real;
  ASSERT_TRUE(Submit(*stub, req, &real).ok());
  EXPECT_EQ(real.job().particle_count(), d.particle_count());
  EXPECT_EQ(real.job().estimated_particle_steps(), d.estimated_particle_steps());
  EXPECT_EQ(real.job().memory_estimate_bytes(), d.memory_estimate_bytes());
  EXPECT_EQ(real.job().spec_sha256(), d.spec_sha256());
  ASSERT_EQ(Demctl(demd.address(), "watch " + real.job().id() + " >/dev/null").exit_code, 0);
  req.set_validate_only(true);
  ASSERT_TRUE(Submit(*stub, req, &dry).ok());
  EXPECT_EQ(dry.dry_run().throughput_jobs(), 1);
  EXPECT_GT(dry.dry_run().particle_steps_per_second(), 0.0);
  EXPECT_DOUBLE_EQ(dry.dry_run().eta_s(), static_cast<double>(d.estimated_particle_steps()) /
                                              dry.dry_run().particle_steps_per_second());
  EXPECT_EQ(dry.dry_run().cached_from(), real.job().id()) << "the identical job's result";
  EXPECT_EQ(ListAll(*stub).size(), 1u);

  CommandResult r = Demctl(demd.address(),
                           "submit --dry-run --fill 0.05 --rpm 60 --d 8mm --threads 1 "
                           "--settle-time 0.05s --warmup-revolutions 0 --sample-revolutions 0.02");
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("valid: " + std::to_string(d.particle_count()) + " particles"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("particle-steps/s (mean of the last 1 jobs on this server)"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("\"density\": 1308"), std::string::npos) << r.out;
  EXPECT_EQ(ListAll(*stub).size(), 1u);
}

TEST(Scripting, SweepQueuesTheProductUnderOneLabelAllOrNothingAndReruns) {
  testing::TempDir dir;
  DemdProcess demd(dir / "data", 1);
  ASSERT_GT(demd.port(), 0);
  auto stub = Stub(demd);
  const std::string base =
      std::string("sweep --label walls ") + kTinySweepFlags + "--sample-revolutions 0.02 ";
  // One combination out of range (fill 0.9): nothing is queued, and it is named.
  CommandResult bad = Demctl(demd.address(), base + "--fill 0.05,0.9 --roughness 0,6mm 2>&1");
  EXPECT_EQ(bad.exit_code, 5) << bad.out;
  EXPECT_NE(
      bad.out.find("sweep (fill=0.9 roughness=0), nothing queued: invalid argument: fill = 0.9"),
      std::string::npos)
      << bad.out;
  EXPECT_TRUE(ListAll(*stub).empty());

  CommandResult ok = Demctl(demd.address(), base + "--fill 0.05,0.06 --roughness 0,6mm");
  ASSERT_EQ(ok.exit_code, 0) << ok.out;
  EXPECT_NE(ok.out.find("  fill=0.06 roughness=6mm\n"), std::string::npos) << ok.out;
  const std::vector<v1::Job> jobs = ListAll(*stub, "walls");
  ASSERT_EQ(jobs.size(), 4u);
  std::set<std::pair<double, double>> points;
  for (const v1::Job& j : jobs) {
    EXPECT_EQ(j.sweep(), "walls");
    points.emplace(j.spec().fill(), j.spec().roughness());
  }
  EXPECT_EQ(points, (std::set<std::pair<double, double>>{
                        {0.05, 0.0}, {0.05, 0.006}, {0.06, 0.0}, {0.06, 0.006}}));
  // The same command again: the same four jobs, none added.
  CommandResult again = Demctl(demd.address(), base + "--fill 0.05,0.06 --roughness 0,6mm");
  ASSERT_EQ(again.exit_code, 0) << again.out;
  EXPECT_EQ(again.out, ok.out);
  EXPECT_EQ(ListAll(*stub).size(), 4u);
  CommandResult listed = Demctl(demd.address(), "list --sweep walls");
  EXPECT_EQ(std::count(listed.out.begin(), listed.out.end(), '\n'), 5) << listed.out;
  EXPECT_NE(listed.out.find("rough 6mm"), std::string::npos) << listed.out;
  EXPECT_EQ(Demctl(demd.address(), "list --sweep other").out.find("j-"), std::string::npos);
}

// A rerun of a sweep whose job was cancelled says so (it used to print "1 jobs queued" and return
// the cancelled job), and --requeue queues that point again, once however often it is rerun.
TEST(Scripting, SweepRerunNamesCancelledJobsAndRequeuesThemOnce) {
  testing::TempDir dir;
  DemdProcess demd(dir / "data", 1);
  ASSERT_GT(demd.port(), 0);
  auto stub = Stub(demd);
  // Long enough (100 revolutions) that neither job ends during the test; one worker runs the
  // first and leaves the second queued.
  const std::string sweep = std::string("sweep --label keep ") + kTinySweepFlags +
                            "--sample-revolutions 100 --fill 0.05 --roughness 0,6mm";
  CommandResult first = Demctl(demd.address(), sweep + " 2>&1");
  ASSERT_EQ(first.exit_code, 0) << first.out;
  EXPECT_NE(first.out.find(": 2 jobs queued"), std::string::npos) << first.out;
  std::string rough_id;
  for (const v1::Job& j : ListAll(*stub, "keep"))
    if (j.spec().roughness() > 0) rough_id = j.id();
  ASSERT_FALSE(rough_id.empty());
  ASSERT_EQ(Demctl(demd.address(), "cancel " + rough_id).exit_code, 0);

  CommandResult again = Demctl(demd.address(), sweep + " 2>&1");
  ASSERT_EQ(again.exit_code, 0) << again.out;
  EXPECT_NE(again.out.find(": 0 jobs queued, 2 already there (1 cancelled, 1 "), std::string::npos)
      << again.out;
  EXPECT_NE(again.out.find("1 of its jobs were cancelled or failed and are not run again; "
                           "--requeue queues them again"),
            std::string::npos)
      << again.out;
  EXPECT_NE(again.out.find(rough_id + "  roughness=6mm\n"), std::string::npos) << again.out;
  EXPECT_EQ(ListAll(*stub, "keep").size(), 2u);

  CommandResult requeued = Demctl(demd.address(), sweep + " --requeue 2>&1");
  ASSERT_EQ(requeued.exit_code, 0) << requeued.out;
  EXPECT_NE(requeued.out.find(": 1 jobs queued, 1 already there (1 "), std::string::npos)
      << requeued.out;
  EXPECT_EQ(requeued.out.find("are not run again"), std::string::npos) << requeued.out;
  std::vector<v1::Job> jobs = ListAll(*stub, "keep");
  ASSERT_EQ(jobs.size(), 3u);
  v1::Job newest;
  for (const v1::Job& j : jobs)
    if (j.spec().roughness() > 0 && j.id() != rough_id) newest = j;
  ASSERT_FALSE(newest.id().empty());
  EXPECT_EQ(newest.state(), v1::JOB_STATE_QUEUED);
  EXPECT_DOUBLE_EQ(newest.spec().roughness(), 0.006);
  EXPECT_NE(requeued.out.find(newest.id() + "  roughness=6mm\n"), std::string::npos)
      << requeued.out;

  // The requeue is idempotent: the same command finds the new job instead of adding a fourth.
  CommandResult twice = Demctl(demd.address(), sweep + " --requeue 2>&1");
  ASSERT_EQ(twice.exit_code, 0) << twice.out;
  EXPECT_NE(twice.out.find(": 0 jobs queued, 2 already there ("), std::string::npos) << twice.out;
  EXPECT_EQ(ListAll(*stub, "keep").size(), 3u);
  for (const v1::Job& j : ListAll(*stub, "keep"))
    if (j.state() != v1::JOB_STATE_CANCELLED) Demctl(demd.address(), "cancel " + j.id());
}

// The dry run that a sweep makes of every point first must not count a point's own job against
// the quotas: a rerun of a sweep that fills the daily quota queues nothing and must pass. And it
// counts the points before it: a sweep that fits the daily quota only in part queues nothing.
TEST(Scripting, SweepRerunIsNotRefusedByTheQuotaItsOwnJobsFill) {
  const std::string sweep = std::string("sweep --label full ") + kTinySweepFlags +
                            "--sample-revolutions 100 --fill 0.05 --seed 1";
  int64_t estimate = 0;
  {
    testing::TempDir dir;
    DemdProcess probe(dir / "data", 1);
    ASSERT_GT(probe.port(), 0);
    CommandResult dry = Demctl(probe.address(), sweep + " --dry-run --json");
    ASSERT_EQ(dry.exit_code, 0) << dry.out;
    v1::SubmitJobResponse r;
    ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(dry.out, &r).ok()) << dry.out;
    estimate = r.dry_run().estimated_particle_steps();
  }
  ASSERT_GT(estimate, 0);
  testing::TempDir dir;
  DemdProcess demd(dir / "data", 1,
                   {"--max-user-particle-steps-per-day", std::to_string(estimate * 3 / 2)});
  ASSERT_GT(demd.port(), 0);
  auto stub = Stub(demd);
  // Seeds 1 and 2 need twice the estimate of a quota of one and a half: refused at seed 2.
  CommandResult two = Demctl(demd.address(), sweep + ",2 2>&1");
  EXPECT_EQ(two.exit_code, 5) << two.out;
  EXPECT_NE(two.out.find("sweep (seed=2), nothing queued"), std::string::npos) << two.out;
  EXPECT_NE(two.out.find("this batch's earlier points"), std::string::npos) << two.out;
  EXPECT_TRUE(ListAll(*stub).empty()) << "nothing queued";
  CommandResult first = Demctl(demd.address(), sweep + " 2>&1");
  ASSERT_EQ(first.exit_code, 0) << first.out;
  CommandResult again = Demctl(demd.address(), sweep + " 2>&1");
  EXPECT_EQ(again.exit_code, 0) << again.out;
  EXPECT_NE(again.out.find(": 0 jobs queued, 1 already there"), std::string::npos) << again.out;
  // Another point is a new job, and the quota refuses it.
  CommandResult other = Demctl(demd.address(), sweep + "0 2>&1");  // --seed 10
  EXPECT_NE(other.exit_code, 0) << other.out;
  EXPECT_NE(other.out.find("--max-user-particle-steps-per-day"), std::string::npos) << other.out;
  for (const v1::Job& j : ListAll(*stub)) Demctl(demd.address(), "cancel " + j.id());
}

// A sweep whose points together pass a quota is refused at validation, before any is queued:
// each point's dry run counts the jobs of the points before it (batch_*_before).
TEST(Scripting, SweepThatFitsItsQuotasOnlyInPartQueuesNothing) {
  const std::string flags = std::string(kTinySweepFlags) + "--sample-revolutions 100 --fill 0.05 ";
  testing::TempDir dir;
  DemdProcess demd(dir / "data", 1, {"--max-queued-per-user", "3"});
  ASSERT_GT(demd.port(), 0);
  auto stub = Stub(demd);
  // Four points under a queue quota of three: the fourth point's dry run counts the first three.
  CommandResult four =
      Demctl(demd.address(), "sweep --label four " + flags + "--seed 1,2,3,4 2>&1");
  EXPECT_EQ(four.exit_code, 5) << four.out;
  EXPECT_NE(four.out.find("sweep (seed=4), nothing queued"), std::string::npos) << four.out;
  EXPECT_NE(four.out.find("has 0 jobs queued and this batch's earlier points 3 more"),
            std::string::npos)
      << four.out;
  EXPECT_TRUE(ListAll(*stub).empty()) << "nothing queued";
  // Points that replay earlier jobs count for nothing: with two queued (or one of them running),
  // a sweep of those two and a third fits the quota of three.
  ASSERT_EQ(Demctl(demd.address(), "sweep --label four " + flags + "--seed 1,2").exit_code, 0);
  CommandResult again = Demctl(demd.address(), "sweep --label four " + flags + "--seed 1,2,3 2>&1");
  EXPECT_EQ(again.exit_code, 0) << again.out;
  EXPECT_NE(again.out.find(": 1 jobs queued, 2 already there"), std::string::npos) << again.out;
  EXPECT_EQ(ListAll(*stub).size(), 3u);

  // The fields themselves: negative is INVALID_ARGUMENT naming the field.
  v1::SubmitJobRequest req;
  *req.mutable_spec() = testing::TinySpec();
  req.set_validate_only(true);
  req.set_batch_jobs_before(-1);
  v1::SubmitJobResponse resp;
  const grpc::Status bad = Submit(*stub, req, &resp);
  EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(bad.error_message().find("batch_jobs_before = -1 must be >= 0"), std::string::npos)
      << bad.error_message();
  for (const v1::Job& j : ListAll(*stub)) Demctl(demd.address(), "cancel " + j.id());
}

TEST(Scripting, WaitWatchJsonHintsAndCompletion) {
  testing::TempDir dir;
  DemdProcess demd(dir / "data", 1);
  ASSERT_GT(demd.port(), 0);
  const std::string tiny =
      "submit --fill 0.05 --rpm 60 --d 8mm --threads 1 --settle-time 0.05s "
      "--warmup-revolutions 0 --sample-revolutions ";
  CommandResult long_job = Demctl(demd.address(), tiny + "5");
  ASSERT_EQ(long_job.exit_code, 0) << long_job.out;
  const std::string long_id = Trim(long_job.out);
  CommandResult timed_out = Demctl(demd.address(), "wait " + long_id + " --timeout 0.3 2>&1");
  EXPECT_EQ(timed_out.exit_code, 10) << timed_out.out;
  EXPECT_NE(timed_out.out.find("after 0.3 s (--timeout)"), std::string::npos) << timed_out.out;
  ASSERT_EQ(Demctl(demd.address(), "cancel " + long_id + " --json").exit_code, 0);
  EXPECT_EQ(Demctl(demd.address(), "wait " + long_id).exit_code, 1) << "cancelled";

  const std::string id = Trim(Demctl(demd.address(), tiny + "0.02").out);
  CommandResult waited = Demctl(demd.address(), "wait " + id + " --json");
  ASSERT_EQ(waited.exit_code, 0) << waited.out;
  EXPECT_EQ(std::count(waited.out.begin(), waited.out.end(), '\n'), 1) << waited.out;
  EXPECT_NE(waited.out.find("\"state\":\"JOB_STATE_SUCCEEDED\""), std::string::npos) << waited.out;
  // watch --json: NDJSON, one JobEvent per line, the last one the terminal state.
  CommandResult watched = Demctl(demd.address(), "watch " + id + " --json");
  ASSERT_EQ(watched.exit_code, 0) << watched.out;
  std::istringstream lines(watched.out);
  std::string line, last;
  int n = 0;
  while (std::getline(lines, line)) {
    ++n;
    EXPECT_TRUE(line.front() == '{' && line.back() == '}' &&
                line.find("\"seq\":") != std::string::npos)
        << line;
    last = line;
  }
  EXPECT_GE(n, 3);
  EXPECT_NE(last.find("\"state\":\"JOB_STATE_SUCCEEDED\""), std::string::npos) << last;

  // fetch --json: one line per file written, the result and its XDMF view.
  const std::string fetched = dir / "r.h5";
  CommandResult fetch = Demctl(demd.address(), "fetch " + id + " -o " + fetched + " --json");
  ASSERT_EQ(fetch.exit_code, 0) << fetch.out;
  EXPECT_EQ(std::count(fetch.out.begin(), fetch.out.end(), '\n'), 2) << fetch.out;
  EXPECT_EQ(fetch.out.rfind("{\"path\":\"" + fetched + "\",\"size_bytes\":", 0), 0u) << fetch.out;
  EXPECT_NE(fetch.out.find(".xmf\",\"size_bytes\":"), std::string::npos) << fetch.out;
  EXPECT_NE(fetch.out.find("\"sha256\":\"" + *Sha256HexOfFile(fetched) + "\",\"verified\":true}"),
            std::string::npos)
      << fetch.out;

  // A bare number where a length is meant: a hint beside the server's range error.
  CommandResult slip = Demctl(demd.address(), "submit --fill 0.3 --rpm 15 --d 4 2>&1");
  EXPECT_EQ(slip.exit_code, 5) << slip.out;
  EXPECT_NE(slip.out.find("hint: --d 4 has no unit, so it is 4 m: did you mean 4mm?"),
            std::string::npos)
      << slip.out;

  // The completion script knows every subcommand and flag, and bash reads it.
  CommandResult completion = Demctl(demd.address(), "completion bash");
  ASSERT_EQ(completion.exit_code, 0);
  for (const char* word : {"sweep)", "wait)", "--trajectory-seeds-x", "--no-band", "--dry-run",
                           "--label", "--sweep", "complete -F _demctl demctl"})
    EXPECT_NE(completion.out.find(word), std::string::npos) << word;
  const std::string script = dir / "demctl.bash";
  std::ofstream(script) << completion.out;
  EXPECT_EQ(RunCommand("bash -n " + script).exit_code, 0);
}

TEST(Scripting, CompareFetchesAndPutsObservablesSideBySide) {
  testing::TempDir dir;
  DemdProcess demd(dir / "data", 1);
  ASSERT_GT(demd.port(), 0);
  const std::string tiny =
      "--fill 0.05 --rpm 60 --d 8mm --threads 1 --settle-time 0.05s --warmup-revolutions 0 "
      "--sample-revolutions 0.05 --fidelity fast";
  CommandResult sweep = Demctl(demd.address(), "sweep --label cmp --roughness 0,6mm " + tiny);
  ASSERT_EQ(sweep.exit_code, 0) << sweep.out;
  std::vector<std::string> ids;
  std::istringstream lines(sweep.out);
  for (std::string id, rest; lines >> id && std::getline(lines, rest);) ids.push_back(id);
  ASSERT_EQ(ids.size(), 2u) << sweep.out;
  for (const std::string& id : ids) ASSERT_EQ(Demctl(demd.address(), "wait " + id).exit_code, 0);
  const std::string out = dir / "cmp";
  CommandResult cmp =
      Demctl(demd.address(), "compare " + ids[0] + " " + ids[1] + " -o " + out + " 2>&1");
  ASSERT_EQ(cmp.exit_code, 0) << cmp.out;
  EXPECT_EQ(cmp.out.rfind("observable", 0), 0u) << cmp.out;
  EXPECT_NE(cmp.out.find(ids[0]), std::string::npos) << cmp.out;
  EXPECT_NE(cmp.out.find("\nspec.roughness "), std::string::npos) << cmp.out;
  EXPECT_NE(cmp.out.find("0.006"), std::string::npos) << cmp.out;
  EXPECT_NE(cmp.out.find("\nangle_of_repose_deg "), std::string::npos) << cmp.out;
  for (const char* png :
       {"compare_trajectories_top.png", "compare_topography.png", "compare_profiles.png"})
    EXPECT_GT(std::filesystem::file_size(out + "/" + png), 1000u) << png;
  // Again, as JSON: the fetched files are the server's, so they are kept, not fetched again.
  const auto fetched = std::filesystem::last_write_time(out + "/" + ids[0] + ".h5");
  CommandResult json =
      Demctl(demd.address(), "compare " + ids[0] + " " + ids[1] + " -o " + out + " --json");
  ASSERT_EQ(json.exit_code, 0) << json.out;
  EXPECT_EQ(std::filesystem::last_write_time(out + "/" + ids[0] + ".h5"), fetched);
  EXPECT_NE(json.out.find("\"figures\": ["), std::string::npos) << json.out;
  EXPECT_NE(json.out.find("\"label\": \"" + ids[1] + "\""), std::string::npos) << json.out;
  EXPECT_EQ(Demctl(demd.address(), "compare " + ids[0] + " 2>/dev/null").exit_code, 2);
}

}  // namespace
}  // namespace dem
