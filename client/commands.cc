#include "client/commands.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>
#include <vector>

#include <google/protobuf/util/json_util.h>

#include "client/job_format.h"
#include "common/sha256.h"
#include "client/units.h"

namespace dem::client {
namespace {

using dem::v1::Job;
using dem::v1::JobSpec;
using dem::v1::JobState;

void SetDeadline(const Context& ctx, grpc::ClientContext& call) {
  if (ctx.timeout_s > 0) {
    call.set_deadline(std::chrono::system_clock::now() +
                      std::chrono::microseconds(static_cast<long long>(ctx.timeout_s * 1e6)));
  }
}

int Fail(Context& ctx, std::string_view message, int code) {
  ctx.err << "demctl: " << message << "\n";
  ctx.err.flush();
  return code;
}

int FailStatus(Context& ctx, std::string_view action, const grpc::Status& status) {
  return Fail(ctx, std::string(action) + ": " + DescribeStatus(status, ctx.server, ctx.timeout_s),
              ExitCodeForStatus(status));
}

std::string ToJson(const google::protobuf::Message& message) {
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  options.always_print_primitive_fields = true;
  // Field names as in dem.proto, the same spelling a --spec file uses.
  options.preserve_proto_field_names = true;
  std::string json;
  const auto status = google::protobuf::util::MessageToJsonString(message, &json, options);
  if (!status.ok()) return "{}\n";
  return json;
}

// A stream broken by the connection or by the server going away: worth resuming. demd ends open
// streams with CANCELLED when it shuts down; we never cancel our own calls before reading ends.
bool IsTransient(const grpc::Status& status) {
  return status.error_code() == grpc::StatusCode::UNAVAILABLE ||
         status.error_code() == grpc::StatusCode::CANCELLED;
}

std::chrono::milliseconds Backoff(const Context& ctx, int attempt) {
  const double s = std::min(4.0, ctx.reconnect_backoff_s * std::pow(2.0, attempt - 1));
  return std::chrono::milliseconds(static_cast<long long>(std::max(0.0, s) * 1e3));
}

// Draws watch output: on a TTY one progress line redrawn in place, other lines printed above it;
// otherwise every event is its own line.
class EventPrinter {
 public:
  explicit EventPrinter(Context& ctx) : ctx_(ctx) {}

  void Progress(const dem::v1::Progress& progress) {
    if (!ctx_.out_is_tty) {
      ctx_.out << FormatProgressLine(progress) << "\n";
      ctx_.out.flush();
      return;
    }
    line_ = FitLine(progress);
    ctx_.out << "\r" << line_ << "\x1b[K";
    ctx_.out.flush();
  }

  // A line that stays (state change, frame): printed above the live progress line.
  void Line(const std::string& text) {
    if (ctx_.out_is_tty && !line_.empty()) {
      ctx_.out << "\r\x1b[K" << text << "\n" << line_;
    } else {
      ctx_.out << text << "\n";
    }
    ctx_.out.flush();
  }

  // Ends the live line so later output starts on a fresh one.
  void Finish() {
    if (ctx_.out_is_tty && !line_.empty()) {
      ctx_.out << "\n";
      ctx_.out.flush();
    }
    line_.clear();
  }

 private:
  // A line longer than the terminal wraps and \r then redraws only its tail: shrink the bar first,
  // then cut the end.
  std::string FitLine(const dem::v1::Progress& progress) const {
    const size_t width = static_cast<size_t>(std::max(20, ctx_.terminal_columns - 1));
    for (int bar = 24; bar >= 10; bar -= 2) {
      std::string line = FormatProgressLine(progress, bar);
      if (line.size() <= width) return line;
    }
    std::string line = FormatProgressLine(progress, 0);
    if (line.size() > width) line.resize(width);
    return line;
  }

  Context& ctx_;
  std::string line_;
};

// GetJob with the unary deadline, or, after a broken stream, waiting up to reconnect_window_s for
// the server to come back (wait_for_ready rides out the channel's own reconnect backoff, which
// otherwise fails calls at once for a while after the server was seen down).
grpc::Status GetJob(Context& ctx, const std::string& id, Job* job, bool wait_for_server) {
  grpc::ClientContext call;
  if (wait_for_server) {
    call.set_wait_for_ready(true);
    call.set_deadline(std::chrono::system_clock::now() +
                      std::chrono::milliseconds(static_cast<long long>(ctx.reconnect_window_s * 1e3)));
  } else {
    SetDeadline(ctx, call);
  }
  dem::v1::GetJobRequest request;
  request.set_id(id);
  return ctx.stub.GetJob(&call, request, job);
}

int FailReconnect(Context& ctx, const std::string& action, const grpc::Status& status) {
  if (status.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED ||
      status.error_code() == grpc::StatusCode::UNAVAILABLE) {
    std::ostringstream s;
    s << action << ": server at " << ctx.server << " did not come back within "
      << ctx.reconnect_window_s << " s";
    return Fail(ctx, s.str(), kExitUnavailable);
  }
  return FailStatus(ctx, action, status);
}

std::string StateLine(JobState state) { return "state    " + std::string(StateName(state)); }

// Exit code and stderr message for a job that reached `state`.
int ReportTerminal(Context& ctx, const std::string& id, JobState state, const std::string& message) {
  switch (state) {
    case dem::v1::JOB_STATE_SUCCEEDED:
      return kExitOk;
    case dem::v1::JOB_STATE_FAILED:
      return Fail(ctx, "job " + id + " failed" + (message.empty() ? "" : ": " + message),
                  kExitJobFailed);
    default:
      return Fail(ctx, "job " + id + " was cancelled" + (message.empty() ? "" : ": " + message),
                  kExitJobFailed);
  }
}

// Writes all of `data` to fd, retrying on short writes and EINTR.
bool WriteAll(int fd, std::string_view data) {
  while (!data.empty()) {
    const ssize_t n = ::write(fd, data.data(), data.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data.remove_prefix(static_cast<size_t>(n));
  }
  return true;
}

// Owns the temporary download file and removes it unless it was renamed into place.
class TempFile {
 public:
  TempFile() = default;
  ~TempFile() {
    if (fd_ >= 0) ::close(fd_);
    if (!path_.empty()) ::unlink(path_.c_str());
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;

  // Creates "<target>.part-XXXXXX" in the target's directory so the final rename stays on one
  // file system and is atomic.
  bool Create(const std::string& target) {
    std::string pattern = target + ".part-XXXXXX";
    std::vector<char> buffer(pattern.begin(), pattern.end());
    buffer.push_back('\0');
    fd_ = ::mkstemp(buffer.data());
    if (fd_ < 0) return false;
    path_ = buffer.data();
    return true;
  }

  // Flushes, gives the file the permissions a plain create would have (mkstemp makes it 0600),
  // closes and renames it to target.
  bool Commit(const std::string& target) {
    const mode_t mask = ::umask(0);
    ::umask(mask);
    if (::fchmod(fd_, 0666 & ~mask) != 0 || ::fsync(fd_) != 0) return false;
    const int fd = fd_;
    fd_ = -1;
    if (::close(fd) != 0) return false;
    if (::rename(path_.c_str(), target.c_str()) != 0) return false;
    path_.clear();
    return true;
  }

  int fd() const { return fd_; }
  const std::string& path() const { return path_; }

 private:
  int fd_ = -1;
  std::string path_;
};

template <typename Setter>
void SetNumber(const std::optional<std::string>& text, std::string_view flag, Dimension dimension,
               Setter&& set) {
  if (text) set(ParseQuantity(*text, dimension, flag));
}

}  // namespace

std::string ExitCodeHelp() {
  return "Exit codes:\n"
         "  0  success (watch: job SUCCEEDED; fetch: file written and verified)\n"
         "  1  watched job ended FAILED or CANCELLED (message on stderr); fetched file failed\n"
         "     size or SHA-256 verification (nothing written)\n"
         "  2  usage: bad command line, flag value or unit, unreadable or malformed --spec file\n"
         "  3  server unreachable (UNAVAILABLE) or no answer within --timeout (DEADLINE_EXCEEDED)\n"
         "  4  no such job (NOT_FOUND)\n"
         "  5  server refused the request (INVALID_ARGUMENT, OUT_OF_RANGE, RESOURCE_EXHAUSTED);\n"
         "     its message names the field and the allowed range\n"
         "  6  job not in a state for this (FAILED_PRECONDITION): fetch of an unfinished job,\n"
         "     cancel of an ended one\n"
         "  7  local I/O error writing the fetch output; plot could not run its script or draw\n"
         "  8  any other server error (INTERNAL, UNIMPLEMENTED, ...)\n"
         "Errors are printed on stderr as 'demctl: <message>'.\n"
         "The server address is --server, else $DEMCTL_SERVER, else 127.0.0.1:50051.";
}

int ExitCodeForStatus(const grpc::Status& status) {
  switch (status.error_code()) {
    case grpc::StatusCode::OK: return kExitOk;
    case grpc::StatusCode::UNAVAILABLE:
    case grpc::StatusCode::DEADLINE_EXCEEDED: return kExitUnavailable;
    case grpc::StatusCode::NOT_FOUND: return kExitNotFound;
    case grpc::StatusCode::INVALID_ARGUMENT:
    case grpc::StatusCode::OUT_OF_RANGE:
    case grpc::StatusCode::RESOURCE_EXHAUSTED: return kExitRejected;
    case grpc::StatusCode::FAILED_PRECONDITION: return kExitPrecondition;
    default: return kExitServerError;
  }
}

std::string DescribeStatus(const grpc::Status& status, std::string_view server, double timeout_s) {
  const std::string& m = status.error_message();
  const auto with = [&m](const char* what) { return m.empty() ? std::string(what) : std::string(what) + ": " + m; };
  switch (status.error_code()) {
    case grpc::StatusCode::OK: return "ok";
    case grpc::StatusCode::UNAVAILABLE:
      return "cannot reach server at " + std::string(server) + (m.empty() ? "" : " (" + m + ")");
    case grpc::StatusCode::DEADLINE_EXCEEDED: {
      std::ostringstream s;
      s << "no answer from server at " << server << " within " << timeout_s << " s (--timeout)";
      return s.str();
    }
    case grpc::StatusCode::NOT_FOUND: return with("not found");
    case grpc::StatusCode::INVALID_ARGUMENT: return with("invalid argument");
    case grpc::StatusCode::OUT_OF_RANGE: return with("out of range");
    case grpc::StatusCode::RESOURCE_EXHAUSTED: return with("resource exhausted");
    case grpc::StatusCode::FAILED_PRECONDITION: return with("failed precondition");
    case grpc::StatusCode::UNIMPLEMENTED: return with("not implemented by the server");
    case grpc::StatusCode::CANCELLED: return with("call cancelled");
    default: {
      std::ostringstream s;
      s << "server error " << static_cast<int>(status.error_code());
      return with(s.str().c_str());
    }
  }
}

JobSpec ParseSpecJson(std::string_view json, std::string_view source) {
  JobSpec spec;
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  const auto status = google::protobuf::util::JsonStringToMessage(
      google::protobuf::StringPiece(json.data(), json.size()), &spec, options);
  if (!status.ok()) {
    throw UsageError("--spec " + std::string(source) + ": not a JobSpec in protobuf JSON: " +
                     std::string(status.message()));
  }
  return spec;
}

JobSpec BuildSpec(const SpecFlags& f, std::istream* stdin_stream) {
  JobSpec spec;
  if (f.spec_file) {
    std::string text;
    if (*f.spec_file == "-") {
      std::istream& in = stdin_stream ? *stdin_stream : std::cin;
      text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    } else {
      std::ifstream in(*f.spec_file, std::ios::binary);
      if (!in) throw UsageError("--spec " + *f.spec_file + ": cannot read: " + std::strerror(errno));
      text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    spec = ParseSpecJson(text, *f.spec_file);
  } else {
    std::string missing;
    for (const auto& [value, flag] : {std::pair{&f.fill, "--fill"}, std::pair{&f.rpm, "--rpm"},
                                      std::pair{&f.d, "--d"}}) {
      if (!*value) missing += missing.empty() ? flag : std::string(", ") + flag;
    }
    if (!missing.empty()) {
      throw UsageError("submit: missing " + missing +
                       " (--fill, --rpm and --d are required unless --spec FILE is given)");
    }
  }

  using D = Dimension;
  SetNumber(f.fill, "--fill", D::kDimensionless, [&](double v) { spec.set_fill(v); });
  SetNumber(f.roughness, "--roughness", D::kLength, [&](double v) { spec.set_roughness(v); });
  SetNumber(f.rpm, "--rpm", D::kDimensionless, [&](double v) { spec.set_rpm(v); });
  SetNumber(f.d, "--d", D::kLength, [&](double v) { spec.set_d(v); });
  SetNumber(f.tumbler_diameter, "--tumbler-diameter", D::kLength,
            [&](double v) { spec.set_tumbler_diameter(v); });
  SetNumber(f.warmup_revolutions, "--warmup-revolutions", D::kDimensionless,
            [&](double v) { spec.set_warmup_revolutions(v); });
  SetNumber(f.sample_revolutions, "--sample-revolutions", D::kDimensionless,
            [&](double v) { spec.set_sample_revolutions(v); });
  if (f.seed) spec.set_seed(ParseUnsigned(*f.seed, "--seed"));
  SetNumber(f.collision_time, "--collision-time", D::kTime,
            [&](double v) { spec.set_collision_time(v); });
  SetNumber(f.dt_fraction, "--dt-fraction", D::kDimensionless,
            [&](double v) { spec.set_dt_fraction(v); });
  SetNumber(f.restitution, "--restitution", D::kDimensionless,
            [&](double v) { spec.set_restitution(v); });
  SetNumber(f.friction, "--friction", D::kDimensionless, [&](double v) { spec.set_friction(v); });
  SetNumber(f.wall_friction, "--wall-friction", D::kDimensionless,
            [&](double v) { spec.set_wall_friction(v); });
  SetNumber(f.density, "--density", D::kDimensionless, [&](double v) { spec.set_density(v); });
  SetNumber(f.packing, "--packing", D::kDimensionless, [&](double v) { spec.set_packing(v); });
  SetNumber(f.polydispersity, "--polydispersity", D::kDimensionless,
            [&](double v) { spec.set_polydispersity(v); });
  SetNumber(f.settle_time, "--settle-time", D::kTime, [&](double v) { spec.set_settle_time(v); });
  if (f.threads) spec.set_threads(static_cast<std::uint32_t>(ParseUnsigned(*f.threads, "--threads", UINT32_MAX)));
  if (f.name) spec.set_name(*f.name);
  if (f.fidelity) {
    if (*f.fidelity == "reference") {
      spec.set_fidelity(dem::v1::FIDELITY_REFERENCE);
    } else if (*f.fidelity == "balanced") {
      spec.set_fidelity(dem::v1::FIDELITY_BALANCED);
    } else if (*f.fidelity == "fast") {
      spec.set_fidelity(dem::v1::FIDELITY_FAST);
    } else {
      throw UsageError("--fidelity " + *f.fidelity + ": expected reference, balanced or fast");
    }
  }
  SetNumber(f.grid_cell, "--grid-cell", D::kLength,
            [&](double v) { spec.mutable_outputs()->set_grid_cell(v); });
  SetNumber(f.frame_interval, "--frame-interval", D::kTime,
            [&](double v) { spec.mutable_outputs()->set_frame_interval(v); });
  if (f.final_particles) spec.mutable_outputs()->set_final_particles(*f.final_particles);
  if (f.mean_fields) spec.mutable_outputs()->set_mean_fields(*f.mean_fields);
  return spec;
}

int RunSubmit(Context& ctx, const SubmitOptions& options) {
  dem::v1::SubmitJobRequest request;
  try {
    *request.mutable_spec() = BuildSpec(options.spec);
  } catch (const UsageError& e) {
    return Fail(ctx, e.what(), kExitUsage);
  }
  grpc::ClientContext call;
  SetDeadline(ctx, call);
  dem::v1::SubmitJobResponse response;
  const grpc::Status status = ctx.stub.SubmitJob(&call, request, &response);
  if (!status.ok()) return FailStatus(ctx, "submit", status);
  ctx.out << response.job().id() << "\n";
  ctx.out.flush();
  if (!options.watch) return kExitOk;
  return RunWatch(ctx, response.job().id(), 0);
}

int RunStatus(Context& ctx, const std::string& id, bool json) {
  grpc::ClientContext call;
  SetDeadline(ctx, call);
  dem::v1::GetJobRequest request;
  request.set_id(id);
  Job job;
  const grpc::Status status = ctx.stub.GetJob(&call, request, &job);
  if (!status.ok()) return FailStatus(ctx, "status " + id, status);
  ctx.out << (json ? ToJson(job) : FormatJobSummary(job));
  ctx.out.flush();
  return kExitOk;
}

int RunList(Context& ctx, const ListOptions& options) {
  dem::v1::ListJobsRequest request;
  if (options.state) {
    const auto state = ParseStateName(*options.state);
    if (!state) {
      return Fail(ctx, "--state: \"" + *options.state +
                           "\" is not a job state; expected queued, running, succeeded, failed or "
                           "cancelled",
                  kExitUsage);
    }
    request.set_state(*state);
  }
  request.set_limit(options.limit);
  grpc::ClientContext call;
  SetDeadline(ctx, call);
  dem::v1::ListJobsResponse response;
  const grpc::Status status = ctx.stub.ListJobs(&call, request, &response);
  if (!status.ok()) return FailStatus(ctx, "list", status);
  if (options.json) {
    ctx.out << ToJson(response);
  } else {
    ctx.out << FormatJobTable({response.jobs().begin(), response.jobs().end()});
  }
  ctx.out.flush();
  return kExitOk;
}

int RunWatch(Context& ctx, const std::string& id, std::uint64_t from_seq) {
  const std::string action = "watch " + id;
  // Asking first gives a plain NOT_FOUND / unreachable error, and the attempt count that tells a
  // server-side restart of the job apart from a mere reconnect.
  Job job;
  grpc::Status status = GetJob(ctx, id, &job, /*wait_for_server=*/false);
  if (!status.ok()) return FailStatus(ctx, action, status);
  int attempts = job.attempts();

  EventPrinter printer(ctx);
  std::uint64_t next_seq = from_seq;
  int failures = 0;
  for (;;) {
    grpc::ClientContext call;  // no deadline: a job may run for hours
    dem::v1::WatchJobRequest request;
    request.set_id(id);
    request.set_from_seq(next_seq);
    auto reader = ctx.stub.WatchJob(&call, request);
    dem::v1::JobEvent event;
    std::optional<JobState> terminal;
    std::string terminal_message;
    while (reader->Read(&event)) {
      failures = 0;
      if (event.seq() > 0) next_seq = event.seq() + 1;
      switch (event.kind_case()) {
        case dem::v1::JobEvent::kProgress:
          printer.Progress(event.progress());
          break;
        case dem::v1::JobEvent::kFrame:
          printer.Line(FormatFrameLine(event.frame()));
          break;
        case dem::v1::JobEvent::kState:
          printer.Line(StateLine(event.state()));
          if (IsTerminal(event.state())) {
            terminal = event.state();
            terminal_message = event.message();
          }
          break;
        default:
          break;
      }
    }
    status = reader->Finish();
    if (terminal) {
      printer.Finish();
      return ReportTerminal(ctx, id, *terminal, terminal_message);
    }
    // Not transient (NOT_FOUND, INVALID_ARGUMENT, ...): report it. A clean end without a terminal
    // state (server going down, or our seq beyond what it holds after a restart) and a broken
    // connection are both resumed.
    if (!status.ok() && !IsTransient(status)) {
      printer.Finish();
      return FailStatus(ctx, action, status);
    }
    printer.Finish();
    if (++failures > ctx.max_reconnects) {
      return Fail(ctx, action + ": gave up after " + std::to_string(ctx.max_reconnects) +
                           " reconnects in a row" +
                           (status.ok() ? std::string(": the stream keeps ending before the job")
                                        : ": " + DescribeStatus(status, ctx.server, ctx.timeout_s)),
                  kExitUnavailable);
    }
    if (!status.ok()) {
      ctx.err << "demctl: " << action << ": stream broken (" << status.error_message()
              << "), reconnecting from seq " << next_seq << " (attempt " << failures << " of "
              << ctx.max_reconnects << ")\n";
      ctx.err.flush();
    }
    std::this_thread::sleep_for(Backoff(ctx, failures));
    status = GetJob(ctx, id, &job, /*wait_for_server=*/true);
    if (!status.ok()) return FailReconnect(ctx, action, status);
    if (IsTerminal(job.state())) {
      printer.Line(StateLine(job.state()));
      printer.Finish();
      return ReportTerminal(ctx, id, job.state(), job.message());
    }
    if (job.attempts() > attempts) {
      // The server restarted and runs the job again; its events start over, so must we.
      attempts = job.attempts();
      next_seq = 0;
      printer.Line("state    restarted by the server (attempt " + std::to_string(attempts) + ")");
    }
  }
}

int RunCancel(Context& ctx, const std::string& id) {
  grpc::ClientContext call;
  SetDeadline(ctx, call);
  dem::v1::CancelJobRequest request;
  request.set_id(id);
  Job job;
  const grpc::Status status = ctx.stub.CancelJob(&call, request, &job);
  if (!status.ok()) return FailStatus(ctx, "cancel " + id, status);
  // A running job stops within a few hundred steps, so the answer may still say running.
  ctx.out << job.id() << " "
          << (job.state() == dem::v1::JOB_STATE_CANCELLED ? "cancelled" : "cancelling") << "\n";
  ctx.out.flush();
  return kExitOk;
}

int RunFetch(Context& ctx, const FetchOptions& options) {
  const std::string target = options.output.empty() ? options.id + ".h5" : options.output;
  const std::string action = "fetch " + options.id;
  TempFile temp;
  if (!temp.Create(target)) {
    return Fail(ctx, action + ": cannot create a temporary file next to " + target + ": " +
                         std::strerror(errno),
                kExitLocalIo);
  }

  Sha256 sha;
  std::int64_t written = 0;
  std::optional<std::int64_t> total;
  std::string expected_sha;
  int failures = 0;
  for (;;) {
    grpc::ClientContext call;
    dem::v1::FetchResultRequest request;
    request.set_id(options.id);
    request.set_offset(written);  // resumes a broken download where it stopped
    auto reader = ctx.stub.FetchResult(&call, request);
    dem::v1::ResultChunk chunk;
    std::string bad;  // why the stream was abandoned
    int bad_code = kExitJobFailed;
    bool got_data = false;
    while (reader->Read(&chunk)) {
      got_data = true;
      if (!total) {
        total = chunk.total_size();
        expected_sha = chunk.sha256();
      } else if (chunk.total_size() != *total || chunk.sha256() != expected_sha) {
        bad = "the server changed the file's size or SHA-256 during the transfer";
        break;
      }
      if (chunk.offset() != written) {
        bad = "chunk at offset " + std::to_string(chunk.offset()) + ", expected " +
              std::to_string(written);
        break;
      }
      if (written + static_cast<std::int64_t>(chunk.data().size()) > *total) {
        bad = "the server sent more than the announced " + std::to_string(*total) + " bytes";
        break;
      }
      if (!WriteAll(temp.fd(), chunk.data())) {
        bad = "cannot write " + temp.path() + ": " + std::strerror(errno);
        bad_code = kExitLocalIo;
        break;
      }
      sha.Update(chunk.data());
      written += static_cast<std::int64_t>(chunk.data().size());
    }
    if (!bad.empty()) {
      call.TryCancel();
      reader->Finish();
      return Fail(ctx, action + ": " + bad + "; nothing written to " + target, bad_code);
    }
    const grpc::Status status = reader->Finish();
    if (status.ok()) break;
    if (got_data) failures = 0;
    if (!IsTransient(status) || !total ||
        failures >= ctx.max_reconnects) {
      return FailStatus(ctx, action, status);
    }
    ++failures;
    ctx.err << "demctl: " << action << ": stream broken (" << status.error_message()
            << "), resuming at byte " << written << " (attempt " << failures << " of "
            << ctx.max_reconnects << ")\n";
    ctx.err.flush();
    std::this_thread::sleep_for(Backoff(ctx, failures));
    Job job;
    const grpc::Status probe = GetJob(ctx, options.id, &job, /*wait_for_server=*/true);
    if (!probe.ok()) return FailReconnect(ctx, action, probe);
  }

  if (!total) return Fail(ctx, action + ": the server sent no data; nothing written", kExitJobFailed);
  if (written != *total) {
    return Fail(ctx, action + ": size mismatch: received " + std::to_string(written) +
                         " bytes, the server announced " + std::to_string(*total) +
                         "; nothing written to " + target,
                kExitJobFailed);
  }
  const std::string actual_sha = sha.HexDigest();
  std::string expected_lower = expected_sha;
  std::transform(expected_lower.begin(), expected_lower.end(), expected_lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (actual_sha != expected_lower) {
    return Fail(ctx, action + ": SHA-256 mismatch: received " + actual_sha + ", the server announced " +
                         (expected_sha.empty() ? "(none)" : expected_sha) + "; nothing written to " +
                         target,
                kExitJobFailed);
  }
  if (!temp.Commit(target)) {
    return Fail(ctx, action + ": cannot move the download to " + target + ": " + std::strerror(errno),
                kExitLocalIo);
  }
  ctx.out << target << ": " << written << " bytes, sha256 " << actual_sha << " (verified)\n";
  ctx.out.flush();
  return kExitOk;
}

std::string FindPlotScript() {
  namespace fs = std::filesystem;
  std::vector<fs::path> candidates;
  if (const char* env = std::getenv("DEMCTL_PLOT_SCRIPT"); env != nullptr && *env) candidates.push_back(env);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    candidates.push_back(exe.parent_path() / "dem_plot.py");
    candidates.push_back(exe.parent_path() / ".." / "share" / "tumbler_dem" / "dem_plot.py");
  }
#ifdef DEM_PLOT_SOURCE
  candidates.push_back(DEM_PLOT_SOURCE);
#endif
  for (const fs::path& p : candidates)
    if (fs::is_regular_file(p, ec)) return p.string();
  return "";
}

std::string PlotInterpreter() {
  if (const char* env = std::getenv("DEMCTL_PYTHON"); env != nullptr && *env) return env;
  if (::access("/usr/bin/python3", X_OK) == 0) return "/usr/bin/python3";
  return "python3";
}

int RunPlot(std::ostream& err, const PlotOptions& options) {
  auto fail = [&](const std::string& message, int code) {
    err << "demctl: plot: " << message << "\n";
    err.flush();
    return code;
  };
  if (options.input.empty()) return fail("no result file given", kExitUsage);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(options.input, ec))
    return fail("cannot read " + options.input + ": no such file", kExitUsage);
  const std::string script = FindPlotScript();
  if (script.empty()) {
    return fail("cannot find dem_plot.py next to demctl or in the source tree; set "
                "DEMCTL_PLOT_SCRIPT",
                kExitLocalIo);
  }
  const std::string python = PlotInterpreter();
  std::cout.flush();
  const pid_t pid = ::fork();
  if (pid < 0) return fail(std::string("cannot fork: ") + std::strerror(errno), kExitLocalIo);
  if (pid == 0) {
    // The child writes the file list to demctl's stdout and its errors to demctl's stderr.
    ::execlp(python.c_str(), python.c_str(), script.c_str(), options.input.c_str(), "-o",
             options.output_dir.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (!WIFEXITED(status)) return fail(python + " " + script + " was killed", kExitLocalIo);
  switch (WEXITSTATUS(status)) {
    case 0: return kExitOk;
    case 2: return kExitUsage;  // the script said why
    case 127: return fail("cannot run " + python + " (set DEMCTL_PYTHON)", kExitLocalIo);
    default:
      return fail(script + " failed (exit " + std::to_string(WEXITSTATUS(status)) +
                      "); it needs python3 with matplotlib, h5py and numpy (Debian: "
                      "python3-matplotlib python3-h5py, scripts/install-deps)",
                  kExitLocalIo);
  }
}

}  // namespace dem::client
