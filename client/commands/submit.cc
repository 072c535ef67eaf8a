// demctl submit: builds the spec, submits it and prints the id (watches with --watch), or prints
// the dry run (--dry-run).
#include "client/commands.h"

#include <openssl/rand.h>

#include <sstream>
#include <thread>

#include "client/commands/command_util.h"
#include "client/job_format.h"
#include "client/units.h"

namespace dem::client {

std::string RandomRequestId() {
  unsigned char bytes[16];
  if (RAND_bytes(bytes, sizeof bytes) != 1) return "";
  static const char* hex = "0123456789abcdef";
  std::string id = "demctl-";
  for (unsigned char b : bytes) {
    id += hex[b >> 4];
    id += hex[b & 15];
  }
  return id;
}

grpc::Status SubmitWithRetry(Context& ctx, const dem::v1::SubmitJobRequest& request,
                             dem::v1::SubmitJobResponse* response) {
  grpc::Status status;
  // A reply lost to a broken connection is retried with the same request_id: the server returns
  // the job the first try created, if it did.
  for (int attempt = 1;; ++attempt) {
    grpc::ClientContext call;
    PrepareCall(ctx, call);
    status = ctx.stub.SubmitJob(&call, request, response);
    if (status.error_code() != grpc::StatusCode::UNAVAILABLE || attempt > ctx.max_reconnects) break;
    std::this_thread::sleep_for(Backoff(ctx, attempt));
  }
  return status;
}

std::string FormatDryRun(const dem::v1::DryRun& d) {
  std::ostringstream s;
  s << "valid: " << d.particle_count() << " particles";
  if (d.wall_particle_count() > 0) s << ", about " << d.wall_particle_count() << " wall particles";
  s << "\nsteps      about " << d.total_steps() << " (" << FormatRate(d.estimated_particle_steps())
    << " particle-steps)\n";
  s << "memory     about " << FormatBytes(d.memory_estimate_bytes()) << " (" << d.memory_breakdown()
    << ")\n";
  if (d.throughput_jobs() > 0) {
    s << "run time   about " << FormatDuration(d.eta_s()) << " at "
      << FormatRate(d.particle_steps_per_second()) << " particle-steps/s (mean of the last "
      << d.throughput_jobs() << " jobs on this server)\n";
  } else {
    s << "run time   unknown: no job has run on this server yet to measure its throughput\n";
  }
  s << "queue      " << d.jobs_ahead() << " jobs queued or running\n";
  if (!d.cached_from().empty())
    s << "cached     submitting returns the result of the identical job " << d.cached_from()
      << " at once (--new-run to run it again)\n";
  s << "effective spec:\n" << ToJson(d.effective_spec());
  return s.str();
}

int RunSubmit(Context& ctx, const SubmitOptions& options) {
  for (const std::string& hint : UnitSlipHints(options.spec))
    ctx.err << "demctl: hint: " << hint << "\n";
  dem::v1::SubmitJobRequest request;
  try {
    *request.mutable_spec() = BuildSpec(options.spec);
  } catch (const UsageError& e) {
    return Fail(ctx, e.what(), kExitUsage);
  }
  request.set_new_run(options.new_run);
  request.set_request_id(options.request_id.empty() ? RandomRequestId() : options.request_id);
  request.set_validate_only(options.dry_run);
  request.set_sweep(options.sweep);
  dem::v1::SubmitJobResponse response;
  const grpc::Status status = SubmitWithRetry(ctx, request, &response);
  if (!status.ok()) return FailStatus(ctx, "submit", status);
  if (options.json) {
    ctx.out << ToJson(response);
  } else if (options.dry_run) {
    ctx.out << FormatDryRun(response.dry_run());
  } else {
    ctx.out << response.job().id() << "\n";
  }
  if (options.dry_run || options.json) {
    ctx.out.flush();
    return kExitOk;
  }
  ctx.out.flush();
  if (response.replayed()) {
    ctx.err << "demctl: request id " << request.request_id() << " already made job "
            << response.job().id() << " (" << StateName(response.job().state())
            << "); nothing queued\n";
  }
  if (!options.watch) return kExitOk;
  return RunWatch(ctx, response.job().id(), 0);
}

}  // namespace dem::client
