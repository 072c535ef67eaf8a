// demctl wait ID [--timeout S]: blocks until the job ends, for scripts (`demctl wait ID && ...`).
#include "client/commands.h"

#include <algorithm>
#include <chrono>
#include <sstream>
#include <thread>

#include "client/commands/command_util.h"
#include "client/job_format.h"

namespace dem::client {

int RunWait(Context& ctx, const std::string& id, double timeout_s) {
  using Clock = std::chrono::steady_clock;
  const std::string action = "wait " + id;
  const Clock::time_point start = Clock::now();
  const auto waited = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  // Polling, not a stream: a short job answers within 0.2 s, a day-long one costs a call every 5 s.
  double pause_s = 0.2;
  dem::v1::Job job;
  grpc::Status status = GetJob(ctx, id, &job, /*wait_for_server=*/false);
  if (!status.ok()) return FailStatus(ctx, action, status);
  while (!IsTerminal(job.state())) {
    if (timeout_s > 0 && waited() >= timeout_s) {
      std::ostringstream m;
      m << action << ": still " << StateName(job.state()) << " after " << timeout_s
        << " s (--timeout)";
      return Fail(ctx, m.str(), kExitTimedOut);
    }
    double sleep_s = pause_s;
    if (timeout_s > 0) sleep_s = std::min(sleep_s, std::max(0.0, timeout_s - waited()));
    std::this_thread::sleep_for(std::chrono::duration<double>(sleep_s));
    pause_s = std::min(5.0, pause_s * 1.5);
    status = GetJob(ctx, id, &job, /*wait_for_server=*/true);  // rides out a server restart
    if (!status.ok()) return FailReconnect(ctx, action, status);
  }
  if (ctx.ndjson) {
    ctx.out << ToJson(job, /*one_line=*/true) << "\n";
  } else {
    ctx.out << StateLine(job.state()) << "\n";
  }
  ctx.out.flush();
  return ReportTerminal(ctx, id, job.state(), job.message());
}

}  // namespace dem::client
