// Commands against an in-process fake DemService: output, exit codes, watch reconnect, fetch
// verification.
#include "client/commands.h"

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <vector>

#include "common/sha256.h"

namespace dem::client {
namespace {

namespace fs = std::filesystem;
using dem::v1::JobEvent;

dem::v1::JobEvent Event(uint64_t seq) {
  JobEvent e;
  e.set_seq(seq);
  return e;
}
JobEvent StateEvent(uint64_t seq, dem::v1::JobState state, const std::string& message = "") {
  JobEvent e = Event(seq);
  e.set_state(state);
  e.set_message(message);
  return e;
}
JobEvent ProgressEvent(uint64_t seq, int64_t step) {
  JobEvent e = Event(seq);
  auto* p = e.mutable_progress();
  p->set_phase(dem::v1::PHASE_SAMPLING);
  p->set_step(step);
  p->set_total_steps(100);
  p->set_particle_steps_per_second(3.2e6);
  return e;
}

class FakeService final : public dem::v1::DemService::Service {
 public:
  std::string result = std::string(2'500'000, 'x') + "tail";  // three 1 MiB chunks
  std::string view;
  const std::string& View(const std::string& h5_name) {
    view = "<Xdmf>" + h5_name + ":/particles/position</Xdmf>\n";
    return view;
  }

  grpc::Status SubmitJob(grpc::ServerContext*, const dem::v1::SubmitJobRequest* request,
                         dem::v1::SubmitJobResponse* response) override {
    std::lock_guard lock(mutex_);
    last_spec = request->spec();
    if (request->spec().fill() > 0.7) {
      return {grpc::StatusCode::INVALID_ARGUMENT, "fill = 0.9 is outside (0, 0.7]"};
    }
    if (request->spec().d() < 0.001) {
      return {grpc::StatusCode::RESOURCE_EXHAUSTED,
              "particle count 2000000 is above the limit 500000"};
    }
    response->mutable_job()->set_id("j-ok");
    return grpc::Status::OK;
  }

  grpc::Status GetJob(grpc::ServerContext*, const dem::v1::GetJobRequest* request,
                      dem::v1::Job* job) override {
    if (request->id() == "j-slow") {
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
    if (request->id().rfind("j-", 0) != 0 || request->id() == "j-missing") {
      return {grpc::StatusCode::NOT_FOUND, "no job " + request->id()};
    }
    int watch_calls_so_far = 0;
    {
      std::lock_guard lock(mutex_);
      watch_calls_so_far = watch_calls;
    }
    if (request->id() == "j-vanish" && watch_calls_so_far > 0) {
      return {grpc::StatusCode::UNAVAILABLE, "connection refused"};
    }
    // j-rerun: the server restarted it after the first stream broke.
    job->set_attempts(request->id() == "j-rerun" && watch_calls_so_far > 0 ? 2 : 1);
    job->set_id(request->id());
    job->set_state(request->id() == "j-ended-quietly" ? dem::v1::JOB_STATE_SUCCEEDED
                                                      : dem::v1::JOB_STATE_RUNNING);
    job->mutable_spec()->set_fill(0.3);
    job->set_particle_count(4321);
    return grpc::Status::OK;
  }

  grpc::Status ListJobs(grpc::ServerContext*, const dem::v1::ListJobsRequest* request,
                        dem::v1::ListJobsResponse* response) override {
    std::lock_guard lock(mutex_);
    last_list = *request;
    auto* job = response->add_jobs();
    job->set_id("j-000001");
    job->set_state(dem::v1::JOB_STATE_SUCCEEDED);
    job->set_particle_count(99);
    return grpc::Status::OK;
  }

  grpc::Status CancelJob(grpc::ServerContext*, const dem::v1::CancelJobRequest* request,
                         dem::v1::Job* job) override {
    if (request->id() == "j-done")
      return {grpc::StatusCode::FAILED_PRECONDITION, "job j-done has already ended"};
    job->set_id(request->id());
    job->set_state(request->id() == "j-queued" ? dem::v1::JOB_STATE_CANCELLED
                                               : dem::v1::JOB_STATE_RUNNING);
    return grpc::Status::OK;
  }

  grpc::Status WatchJob(grpc::ServerContext*, const dem::v1::WatchJobRequest* request,
                        grpc::ServerWriter<JobEvent>* writer) override {
    int call = 0;
    {
      std::lock_guard lock(mutex_);
      call = watch_calls++;
      watch_from_seqs.push_back(request->from_seq());
    }
    const std::string& id = request->id();
    if (id == "j-missing") return {grpc::StatusCode::NOT_FOUND, "no job j-missing"};
    if (id == "j-ok" || id == "j-fail" || id == "j-cancel") {
      writer->Write(StateEvent(1, dem::v1::JOB_STATE_RUNNING));
      writer->Write(ProgressEvent(2, 50));
      JobEvent frame = Event(3);
      frame.mutable_frame()->set_samples(4);
      frame.mutable_frame()->set_angle_of_repose_deg(27.5);
      writer->Write(frame);
      writer->Write(ProgressEvent(4, 100));
      if (id == "j-ok") writer->Write(StateEvent(5, dem::v1::JOB_STATE_SUCCEEDED));
      if (id == "j-fail")
        writer->Write(StateEvent(5, dem::v1::JOB_STATE_FAILED, "overlap guard tripped"));
      if (id == "j-cancel")
        writer->Write(StateEvent(5, dem::v1::JOB_STATE_CANCELLED, "cancelled by user"));
      return grpc::Status::OK;
    }
    if (id == "j-flaky") {
      // First stream breaks after seq 3; the resumed one must start at 4.
      const uint64_t from = call == 0 ? 1 : request->from_seq();
      for (uint64_t seq = from; seq <= 5; ++seq) {
        if (call == 0 && seq == 4) return {grpc::StatusCode::UNAVAILABLE, "server shutting down"};
        writer->Write(seq == 5 ? StateEvent(5, dem::v1::JOB_STATE_SUCCEEDED)
                               : ProgressEvent(seq, static_cast<int64_t>(seq) * 20));
      }
      return grpc::Status::OK;
    }
    if (id == "j-restart") {
      // demd ends open streams with CANCELLED when it shuts down; the client resumes after it.
      if (call == 0) {
        writer->Write(ProgressEvent(1, 10));
        return {grpc::StatusCode::CANCELLED, "server is shutting down"};
      }
      writer->Write(StateEvent(request->from_seq(), dem::v1::JOB_STATE_SUCCEEDED));
      return grpc::Status::OK;
    }
    if (id == "j-rerun") {
      if (call == 0) {
        for (uint64_t seq = 1; seq <= 6; ++seq)
          writer->Write(ProgressEvent(seq, 10 * static_cast<int64_t>(seq)));
        return {grpc::StatusCode::UNAVAILABLE, "connection reset"};
      }
      // The new attempt numbers its events from 1 again.
      writer->Write(ProgressEvent(1, 5));
      writer->Write(StateEvent(2, dem::v1::JOB_STATE_SUCCEEDED));
      return grpc::Status::OK;
    }
    if (id == "j-vanish") {
      writer->Write(ProgressEvent(1, 10));
      return {grpc::StatusCode::UNAVAILABLE, "connection reset"};
    }
    if (id == "j-down") {
      // Breaks every time after one event: the client must give up after max_reconnects.
      if (call == 0) writer->Write(ProgressEvent(1, 10));
      return {grpc::StatusCode::UNAVAILABLE, "gone"};
    }
    if (id == "j-ended-quietly") {
      // Stream ends without a terminal event (e.g. events lost in a restart): GetJob decides.
      writer->Write(ProgressEvent(1, 10));
      return grpc::Status::OK;
    }
    return {grpc::StatusCode::INTERNAL, "unexpected id"};
  }

  grpc::Status FetchResult(grpc::ServerContext*, const dem::v1::FetchResultRequest* request,
                           grpc::ServerWriter<dem::v1::ResultChunk>* writer) override {
    int call = 0;
    {
      std::lock_guard lock(mutex_);
      call = fetch_calls++;
      fetch_offsets.push_back(request->offset());
    }
    const std::string& id = request->id();
    if (id == "j-running")
      return {grpc::StatusCode::FAILED_PRECONDITION, "job j-running is running, not succeeded"};
    if (id == "j-missing") return {grpc::StatusCode::NOT_FOUND, "no job j-missing"};
    // The XDMF view names the file it was asked for; j-old is a server that predates xdmf_for.
    const bool view = !request->xdmf_for().empty() && id != "j-old";
    if (view && id == "j-noview") return {grpc::StatusCode::NOT_FOUND, "job j-noview has no view"};
    const std::string& result = view ? View(request->xdmf_for()) : this->result;
    std::string sha = Sha256::Hex(result);
    int64_t size = static_cast<int64_t>(result.size());
    if (id == "j-badsha") sha[0] = sha[0] == '0' ? '1' : '0';
    if (id == "j-short") size += 10;
    const size_t kChunk = 1 << 20;
    for (size_t offset = static_cast<size_t>(request->offset()); offset < result.size();
         offset += kChunk) {
      if (id == "j-flaky" && call == 0 && offset >= kChunk) {
        return {grpc::StatusCode::UNAVAILABLE, "connection reset"};
      }
      dem::v1::ResultChunk chunk;
      chunk.set_total_size(size);
      chunk.set_sha256(sha);
      chunk.set_offset(static_cast<int64_t>(offset));
      chunk.set_data(result.substr(offset, kChunk));
      if (id == "j-gap" && offset == kChunk) chunk.set_offset(static_cast<int64_t>(offset) + 1);
      writer->Write(chunk);
    }
    return grpc::Status::OK;
  }

  std::mutex mutex_;
  dem::v1::JobSpec last_spec;
  dem::v1::ListJobsRequest last_list;
  int watch_calls = 0;
  std::vector<uint64_t> watch_from_seqs;
  int fetch_calls = 0;
  std::vector<int64_t> fetch_offsets;
};

class CommandsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    grpc::ServerBuilder builder;
    builder.RegisterService(&service_);
    server_ = builder.BuildAndStart();
    ASSERT_NE(server_, nullptr);
    stub_ = dem::v1::DemService::NewStub(server_->InProcessChannel(grpc::ChannelArguments()));
    ctx_ = std::make_unique<Context>(Context{*stub_, out_, err_});
    ctx_->reconnect_backoff_s = 0.01;  // keep reconnect tests fast
    ctx_->reconnect_window_s = 2;
    dir_ = fs::temp_directory_path() / ("demctl_commands_test_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override {
    server_->Shutdown();
    fs::remove_all(dir_);
  }
  // Files in the download directory, sorted (to check that no temporary file is left behind).
  std::vector<std::string> DirEntries() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_))
      names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }

  FakeService service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<dem::v1::DemService::Stub> stub_;
  std::ostringstream out_, err_;
  std::unique_ptr<Context> ctx_;
  fs::path dir_;
};

SubmitOptions ValidSubmit() {
  SubmitOptions o;
  o.spec.fill = "0.3";
  o.spec.rpm = "15";
  o.spec.d = "4mm";
  return o;
}

TEST_F(CommandsTest, SubmitPrintsOnlyTheId) {
  EXPECT_EQ(RunSubmit(*ctx_, ValidSubmit()), kExitOk);
  EXPECT_EQ(out_.str(), "j-ok\n");
  EXPECT_EQ(err_.str(), "");
  EXPECT_DOUBLE_EQ(service_.last_spec.d(), 0.004);
}

TEST_F(CommandsTest, SubmitRefusedByServerPrintsItsMessage) {
  SubmitOptions o = ValidSubmit();
  o.spec.fill = "0.9";
  EXPECT_EQ(RunSubmit(*ctx_, o), kExitRejected);
  EXPECT_EQ(out_.str(), "");
  EXPECT_EQ(err_.str(), "demctl: submit: invalid argument: fill = 0.9 is outside (0, 0.7]\n");
  o.spec.fill = "0.3";
  o.spec.d = "0.1mm";
  EXPECT_EQ(RunSubmit(*ctx_, o), kExitRejected);
  EXPECT_NE(err_.str().find("resource exhausted: particle count"), std::string::npos) << err_.str();
}

TEST_F(CommandsTest, SubmitBadUnitIsUsageErrorAndSendsNothing) {
  SubmitOptions o = ValidSubmit();
  o.spec.d = "4 inch";
  EXPECT_EQ(RunSubmit(*ctx_, o), kExitUsage);
  EXPECT_EQ(err_.str().rfind("demctl: --d: \"4 inch\" has an unknown unit", 0), 0u) << err_.str();
  EXPECT_FALSE(service_.last_spec.has_tumbler_diameter());
  EXPECT_EQ(service_.last_spec.d(), 0.0) << "nothing should have reached the server";
}

TEST_F(CommandsTest, SubmitThenWatch) {
  SubmitOptions o = ValidSubmit();
  o.watch = true;
  EXPECT_EQ(RunSubmit(*ctx_, o), kExitOk);
  EXPECT_EQ(out_.str().rfind("j-ok\n", 0), 0u);
  EXPECT_NE(out_.str().find("state    succeeded\n"), std::string::npos) << out_.str();
}

TEST_F(CommandsTest, StatusHumanAndJsonAndNotFound) {
  EXPECT_EQ(RunStatus(*ctx_, "j-7", false), kExitOk);
  EXPECT_NE(out_.str().find("state      running\n"), std::string::npos) << out_.str();
  EXPECT_NE(out_.str().find("particles  4321 bed"), std::string::npos) << out_.str();
  out_.str("");
  EXPECT_EQ(RunStatus(*ctx_, "j-7", true), kExitOk);
  EXPECT_NE(out_.str().find("\"state\": \"JOB_STATE_RUNNING\""), std::string::npos) << out_.str();
  EXPECT_NE(out_.str().find("\"particle_count\": \"4321\""), std::string::npos) << out_.str();
  EXPECT_EQ(RunStatus(*ctx_, "j-missing", false), kExitNotFound);
  EXPECT_EQ(err_.str(), "demctl: status j-missing: not found: no job j-missing\n");
}

TEST_F(CommandsTest, StatusDeadline) {
  ctx_->timeout_s = 0.05;
  EXPECT_EQ(RunStatus(*ctx_, "j-slow", false), kExitUnavailable);
  EXPECT_NE(err_.str().find("within 0.05 s (--timeout)"), std::string::npos) << err_.str();
}

TEST_F(CommandsTest, ListFiltersByStateAndRefusesUnknownState) {
  ListOptions o;
  o.state = "failed";
  o.limit = 5;
  EXPECT_EQ(RunList(*ctx_, o), kExitOk);
  EXPECT_EQ(service_.last_list.state(), dem::v1::JOB_STATE_FAILED);
  EXPECT_EQ(service_.last_list.limit(), 5);
  EXPECT_EQ(out_.str().rfind("ID ", 0), 0u) << out_.str();
  EXPECT_NE(out_.str().find("j-000001  succeeded  100%"), std::string::npos) << out_.str();
  o.state = "done";
  EXPECT_EQ(RunList(*ctx_, o), kExitUsage);
  EXPECT_NE(err_.str().find("--state: \"done\" is not a job state"), std::string::npos);
}

TEST_F(CommandsTest, CancelStatesAndEndedJob) {
  EXPECT_EQ(RunCancel(*ctx_, "j-queued"), kExitOk);
  EXPECT_EQ(RunCancel(*ctx_, "j-running"), kExitOk);
  EXPECT_EQ(out_.str(), "j-queued cancelled\nj-running cancelling\n");
  EXPECT_EQ(RunCancel(*ctx_, "j-done"), kExitPrecondition);
  EXPECT_EQ(err_.str(),
            "demctl: cancel j-done: failed precondition: job j-done has already ended\n");
}

TEST_F(CommandsTest, WatchSucceededPipeOutput) {
  EXPECT_EQ(RunWatch(*ctx_, "j-ok"), kExitOk);
  const std::string out = out_.str();
  EXPECT_EQ(out.find('\r'), std::string::npos) << "no redraws when stdout is not a TTY";
  EXPECT_NE(out.find("state    running\n"), std::string::npos) << out;
  EXPECT_NE(out.find("sampling [############............]  50.0%"), std::string::npos) << out;
  EXPECT_NE(out.find("3.2M p-steps/s"), std::string::npos) << out;
  EXPECT_NE(out.find("frame    samples 4  angle 27.5 deg"), std::string::npos) << out;
  EXPECT_NE(out.find("state    succeeded\n"), std::string::npos) << out;
  EXPECT_EQ(err_.str(), "");
}

TEST_F(CommandsTest, WatchOnTtyRedrawsOneLine) {
  ctx_->out_is_tty = true;
  ctx_->terminal_columns = 200;
  EXPECT_EQ(RunWatch(*ctx_, "j-ok"), kExitOk);
  const std::string out = out_.str();
  EXPECT_NE(out.find("\r"), std::string::npos) << out;
  // The frame is printed above the live line, which is then redrawn.
  EXPECT_NE(out.find("\r\x1b[Kframe    samples 4"), std::string::npos) << out;
  EXPECT_EQ(out.back(), '\n') << "the live line is ended before exit";
}

TEST_F(CommandsTest, WatchOnNarrowTtyFitsTheLine) {
  ctx_->out_is_tty = true;
  ctx_->terminal_columns = 40;
  EXPECT_EQ(RunWatch(*ctx_, "j-ok"), kExitOk);
  std::string out = out_.str();
  // Every redrawn progress line fits in 39 columns so \r redraws it whole.
  size_t pos = 0;
  while ((pos = out.find("\rsampling", pos)) != std::string::npos) {
    const size_t end = out.find("\x1b[K", pos);
    ASSERT_NE(end, std::string::npos);
    EXPECT_LE(end - pos - 1, 39u) << out.substr(pos, end - pos);
    pos = end;
  }
}

TEST_F(CommandsTest, WatchFailedAndCancelledExitOneWithMessage) {
  EXPECT_EQ(RunWatch(*ctx_, "j-fail"), kExitJobFailed);
  EXPECT_EQ(err_.str(), "demctl: job j-fail failed: overlap guard tripped\n");
  err_.str("");
  EXPECT_EQ(RunWatch(*ctx_, "j-cancel"), kExitJobFailed);
  EXPECT_EQ(err_.str(), "demctl: job j-cancel was cancelled: cancelled by user\n");
}

TEST_F(CommandsTest, WatchNotFound) {
  EXPECT_EQ(RunWatch(*ctx_, "j-missing"), kExitNotFound);
  EXPECT_EQ(err_.str(), "demctl: watch j-missing: not found: no job j-missing\n");
}

TEST_F(CommandsTest, WatchResumesAfterUnavailableFromLastSeqPlusOne) {
  EXPECT_EQ(RunWatch(*ctx_, "j-flaky", 0), kExitOk);
  ASSERT_EQ(service_.watch_from_seqs.size(), 2u);
  EXPECT_EQ(service_.watch_from_seqs[0], 0u);
  EXPECT_EQ(service_.watch_from_seqs[1], 4u);
  EXPECT_NE(err_.str().find(
                "stream broken (server shutting down), reconnecting from seq 4 (attempt 1 of 5)"),
            std::string::npos)
      << err_.str();
  EXPECT_NE(out_.str().find("state    succeeded"), std::string::npos);
}

TEST_F(CommandsTest, WatchResumesAfterServerShutdownCancel) {
  EXPECT_EQ(RunWatch(*ctx_, "j-restart"), kExitOk) << err_.str();
  EXPECT_EQ(service_.watch_from_seqs, (std::vector<uint64_t>{0, 2}));
}

TEST_F(CommandsTest, WatchGivesUpAfterMaxReconnects) {
  ctx_->max_reconnects = 2;
  EXPECT_EQ(RunWatch(*ctx_, "j-down", 7), kExitUnavailable);
  EXPECT_EQ(service_.watch_calls, 3);
  EXPECT_EQ(service_.watch_from_seqs[0], 7u);
  EXPECT_EQ(service_.watch_from_seqs[1], 2u);
  EXPECT_NE(err_.str().find(
                "demctl: watch j-down: gave up after 2 reconnects in a row: cannot reach server"),
            std::string::npos)
      << err_.str();
}

TEST_F(CommandsTest, WatchFollowsAJobRestartedByTheServerFromSeqZero) {
  EXPECT_EQ(RunWatch(*ctx_, "j-rerun"), kExitOk) << err_.str();
  EXPECT_EQ(service_.watch_from_seqs, (std::vector<uint64_t>{0, 0}));
  EXPECT_NE(out_.str().find("state    restarted by the server (attempt 2)\n"), std::string::npos)
      << out_.str();
  EXPECT_NE(out_.str().find("state    succeeded"), std::string::npos) << out_.str();
}

TEST_F(CommandsTest, WatchServerNotComingBack) {
  EXPECT_EQ(RunWatch(*ctx_, "j-vanish"), kExitUnavailable);
  EXPECT_EQ(service_.watch_calls, 1);
  EXPECT_NE(err_.str().find(
                "demctl: watch j-vanish: server at 127.0.0.1:50051 did not come back within 2 s"),
            std::string::npos)
      << err_.str();
}

TEST_F(CommandsTest, WatchStreamEndingWithoutTerminalAsksGetJob) {
  EXPECT_EQ(RunWatch(*ctx_, "j-ended-quietly"), kExitOk);
  EXPECT_NE(out_.str().find("state    succeeded"), std::string::npos) << out_.str();
}

TEST_F(CommandsTest, FetchVerifiesAndRenames) {
  const std::string target = (dir_ / "result.h5").string();
  EXPECT_EQ(RunFetch(*ctx_, {"j-good", target}), kExitOk) << err_.str();
  std::ifstream in(target, std::ios::binary);
  const std::string got((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(got, service_.result);
  EXPECT_EQ(DirEntries(), (std::vector<std::string>{"result.h5", "result.xmf"}));
  EXPECT_NE(
      out_.str().find("2500004 bytes, sha256 " + Sha256::Hex(service_.result) + " (verified)"),
      std::string::npos)
      << out_.str();
  // Permissions of a plain file, not mkstemp's 0600.
  EXPECT_NE(fs::status(target).permissions() & fs::perms::owner_read, fs::perms::none);
  EXPECT_NE(fs::status(target).permissions() & (fs::perms::group_read | fs::perms::others_read),
            fs::perms::none);
}

TEST_F(CommandsTest, FetchWritesTheViewNamingTheFetchedFile) {
  const std::string target = (dir_ / "run 1.h5").string();
  EXPECT_EQ(RunFetch(*ctx_, {"j-good", target}), kExitOk) << err_.str();
  std::ifstream in(dir_ / "run 1.xmf");
  const std::string view((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(view, "<Xdmf>run 1.h5:/particles/position</Xdmf>\n");
  EXPECT_NE(out_.str().find((dir_ / "run 1.xmf").string() + ": " + std::to_string(view.size()) +
                            " bytes, sha256 " + Sha256::Hex(view) + " (verified)"),
            std::string::npos)
      << out_.str();
  EXPECT_EQ(XdmfTargetFor("a/b.h5"), "a/b.xmf");
  EXPECT_EQ(XdmfTargetFor("result"), "result.xmf");
}

TEST_F(CommandsTest, FetchWithoutTheView) {
  const std::string target = (dir_ / "r.h5").string();
  FetchOptions options{"j-good", target};
  options.xdmf = false;
  EXPECT_EQ(RunFetch(*ctx_, options), kExitOk) << err_.str();
  EXPECT_EQ(DirEntries(), std::vector<std::string>{"r.h5"});
  EXPECT_EQ(service_.fetch_calls, 1);
  // A job without a view: a note, not a failure.
  EXPECT_EQ(RunFetch(*ctx_, {"j-noview", (dir_ / "n.h5").string()}), kExitOk) << err_.str();
  EXPECT_NE(err_.str().find("no XDMF view"), std::string::npos) << err_.str();
  EXPECT_EQ(DirEntries(), (std::vector<std::string>{"n.h5", "r.h5"}));
  // A server that ignores xdmf_for sends the result again: refused, never stored as the view.
  EXPECT_EQ(RunFetch(*ctx_, {"j-old", (dir_ / "o.h5").string()}), kExitServerError);
  EXPECT_NE(err_.str().find("predates FetchResultRequest.xdmf_for"), std::string::npos)
      << err_.str();
  EXPECT_EQ(DirEntries(), (std::vector<std::string>{"n.h5", "o.h5", "r.h5"}));
  // An output named like its own view.
  EXPECT_EQ(RunFetch(*ctx_, {"j-good", (dir_ / "v.xmf").string()}), kExitUsage);
  EXPECT_EQ(DirEntries(), (std::vector<std::string>{"n.h5", "o.h5", "r.h5"}));
}

TEST_F(CommandsTest, FetchShaMismatchLeavesNothing) {
  const std::string target = (dir_ / "result.h5").string();
  std::ofstream(target) << "old";  // an existing file must survive a failed download
  EXPECT_EQ(RunFetch(*ctx_, {"j-badsha", target}), kExitJobFailed);
  EXPECT_NE(err_.str().find("SHA-256 mismatch"), std::string::npos) << err_.str();
  EXPECT_EQ(DirEntries(), std::vector<std::string>{"result.h5"});
  std::ifstream in(target);
  std::string old;
  in >> old;
  EXPECT_EQ(old, "old");
}

TEST_F(CommandsTest, FetchSizeMismatchAndGapFail) {
  const std::string target = (dir_ / "r.h5").string();
  EXPECT_EQ(RunFetch(*ctx_, {"j-short", target}), kExitJobFailed);
  EXPECT_NE(err_.str().find("size mismatch: received 2500004 bytes, the server announced 2500014"),
            std::string::npos)
      << err_.str();
  EXPECT_EQ(RunFetch(*ctx_, {"j-gap", target}), kExitJobFailed);
  EXPECT_NE(err_.str().find("chunk at offset 1048577, expected 1048576"), std::string::npos)
      << err_.str();
  EXPECT_TRUE(DirEntries().empty());
}

TEST_F(CommandsTest, FetchUnfinishedJobAndUnknownJob) {
  const std::string target = (dir_ / "r.h5").string();
  EXPECT_EQ(RunFetch(*ctx_, {"j-running", target}), kExitPrecondition);
  EXPECT_EQ(
      err_.str(),
      "demctl: fetch j-running: failed precondition: job j-running is running, not succeeded\n");
  EXPECT_EQ(RunFetch(*ctx_, {"j-missing", target}), kExitNotFound);
  EXPECT_TRUE(DirEntries().empty());
}

TEST_F(CommandsTest, FetchResumesAtByteOffset) {
  const std::string target = (dir_ / "r.h5").string();
  EXPECT_EQ(RunFetch(*ctx_, {"j-flaky", target}), kExitOk) << err_.str();
  EXPECT_EQ(service_.fetch_offsets, (std::vector<int64_t>{0, 1 << 20, 0}));  // then the view
  EXPECT_EQ(fs::file_size(target), service_.result.size());
}

TEST_F(CommandsTest, FetchIntoMissingDirectoryIsLocalIoError) {
  EXPECT_EQ(RunFetch(*ctx_, {"j-good", (dir_ / "no" / "such" / "r.h5").string()}), kExitLocalIo);
  EXPECT_NE(err_.str().find("cannot create a temporary file"), std::string::npos) << err_.str();
}

TEST(ExitCodes, StatusMapping) {
  EXPECT_EQ(ExitCodeForStatus(grpc::Status(grpc::StatusCode::UNAVAILABLE, "")), 3);
  EXPECT_EQ(ExitCodeForStatus(grpc::Status(grpc::StatusCode::DEADLINE_EXCEEDED, "")), 3);
  EXPECT_EQ(ExitCodeForStatus(grpc::Status(grpc::StatusCode::NOT_FOUND, "")), 4);
  EXPECT_EQ(ExitCodeForStatus(grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "")), 5);
  EXPECT_EQ(ExitCodeForStatus(grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED, "")), 5);
  EXPECT_EQ(ExitCodeForStatus(grpc::Status(grpc::StatusCode::FAILED_PRECONDITION, "")), 6);
  EXPECT_EQ(ExitCodeForStatus(grpc::Status(grpc::StatusCode::INTERNAL, "")), 8);
  EXPECT_NE(ExitCodeHelp().find("6  job not in a state"), std::string::npos);
}

}  // namespace
}  // namespace dem::client
