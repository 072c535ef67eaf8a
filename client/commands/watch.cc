// demctl watch ID: follows a job's events to its end, resuming broken streams.
#include "client/commands.h"

#include <algorithm>
#include <string>
#include <thread>

#include "client/commands/command_util.h"
#include "client/job_format.h"

namespace dem::client {
namespace {

using dem::v1::Job;
using dem::v1::JobState;

// Draws watch output: on a TTY one progress line redrawn in place, other lines printed above it;
// otherwise every event is its own line. With ctx.ndjson, only each JobEvent as one JSON line.
class EventPrinter {
 public:
  explicit EventPrinter(Context& ctx) : ctx_(ctx) {}

  void Json(const dem::v1::JobEvent& event) {
    if (!ctx_.ndjson) return;
    ctx_.out << ToJson(event, /*one_line=*/true) << "\n";
    ctx_.out.flush();
  }

  void Progress(const dem::v1::Progress& progress) {
    if (ctx_.ndjson) return;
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
    if (ctx_.ndjson) return;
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

}  // namespace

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
    grpc::ClientContext call;
    PrepareStream(ctx, call);  // a job may run for hours: the stream is renewed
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
      printer.Json(event);
      switch (event.kind_case()) {
        case dem::v1::JobEvent::kProgress: printer.Progress(event.progress()); break;
        case dem::v1::JobEvent::kFrame: printer.Line(FormatFrameLine(event.frame())); break;
        case dem::v1::JobEvent::kState:
          printer.Line(StateLine(event.state()) +
                       (event.message().empty() || IsTerminal(event.state())
                            ? ""
                            : " (" + event.message() + ")"));
          if (IsTerminal(event.state())) {
            terminal = event.state();
            terminal_message = event.message();
          }
          break;
        default: break;
      }
    }
    status = reader->Finish();
    if (terminal) {
      printer.Finish();
      return ReportTerminal(ctx, id, *terminal, terminal_message);
    }
    if (IsRenewal(status)) {
      failures = 0;
      continue;  // the stream's deadline: reopen from next_seq at once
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
      return Fail(ctx,
                  action + ": gave up after " + std::to_string(ctx.max_reconnects) +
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
      printer.Line(job.resumes() > 0
                       ? "state    resumed by the server from its checkpoint at step " +
                             std::to_string(job.checkpoint_step()) + " (resume " +
                             std::to_string(job.resumes()) + ")"
                       : "state    restarted by the server (attempt " + std::to_string(attempts) +
                             ")");
    }
  }
}

}  // namespace dem::client
