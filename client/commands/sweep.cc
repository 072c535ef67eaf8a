// demctl sweep: the Cartesian product of list-valued spec flags, validated as a whole, then queued
// under one sweep label.
#include "client/commands.h"

#include <ctime>
#include <map>

#include "client/commands/command_util.h"
#include "client/job_format.h"
#include "client/units.h"
#include "common/sha256.h"

namespace dem::client {
namespace {

using Flag = std::optional<std::string> SpecFlags::*;

// The flags that may take lists, with their names; --spec and --name never do (a name may hold a
// comma).
const std::vector<std::pair<const char*, Flag>>& SweepableFlags() {
  static const std::vector<std::pair<const char*, Flag>> flags = {
      {"fill", &SpecFlags::fill},
      {"roughness", &SpecFlags::roughness},
      {"rpm", &SpecFlags::rpm},
      {"d", &SpecFlags::d},
      {"tumbler-diameter", &SpecFlags::tumbler_diameter},
      {"warmup-revolutions", &SpecFlags::warmup_revolutions},
      {"sample-revolutions", &SpecFlags::sample_revolutions},
      {"seed", &SpecFlags::seed},
      {"collision-time", &SpecFlags::collision_time},
      {"dt-fraction", &SpecFlags::dt_fraction},
      {"restitution", &SpecFlags::restitution},
      {"friction", &SpecFlags::friction},
      {"wall-friction", &SpecFlags::wall_friction},
      {"density", &SpecFlags::density},
      {"packing", &SpecFlags::packing},
      {"polydispersity", &SpecFlags::polydispersity},
      {"settle-time", &SpecFlags::settle_time},
      {"threads", &SpecFlags::threads},
      {"grid-cell", &SpecFlags::grid_cell},
      {"frame-interval", &SpecFlags::frame_interval},
      {"fidelity", &SpecFlags::fidelity},
  };
  return flags;
}

// A sweep of more jobs than this is a typo more often than a plan (the server's queue quota is
// 100 per user by default).
constexpr size_t kMaxSweepJobs = 1000;

struct Point {
  SpecFlags flags;
  std::string label;  // "fill=0.2 roughness=1mm"
};

// Throws UsageError for an empty list item or too many combinations.
std::vector<Point> Expand(const SpecFlags& base) {
  std::vector<Point> points{{base, ""}};
  for (const auto& [name, member] : SweepableFlags()) {
    if (!(base.*member)) continue;
    const std::vector<std::string> values = SplitCommas(*(base.*member));
    for (const std::string& v : values)
      if (v.empty()) throw UsageError(std::string("--") + name + ": empty item in the list");
    if (values.size() > 1 && points.size() * values.size() > kMaxSweepJobs) {
      throw UsageError("the sweep has more than " + std::to_string(kMaxSweepJobs) +
                       " combinations; split it into several sweeps");
    }
    std::vector<Point> next;
    for (const Point& p : points) {
      for (const std::string& v : values) {
        Point q = p;
        q.flags.*member = v;
        if (values.size() > 1)
          q.label += (q.label.empty() ? "" : " ") + std::string(name) + "=" + v;
        next.push_back(std::move(q));
      }
    }
    points = std::move(next);
  }
  return points;
}

std::string DefaultLabel() {
  char buf[32];
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  std::strftime(buf, sizeof buf, "sweep-%Y%m%dT%H%M%SZ", &tm);
  return buf;
}

// At most this many runs of one point: each --requeue of a cancelled point adds one.
constexpr int kMaxRequeues = 100;

bool Stopped(const dem::v1::Job& job) {
  return job.state() == dem::v1::JOB_STATE_CANCELLED || job.state() == dem::v1::JOB_STATE_FAILED;
}

// Submits one point. Its request_id returns the job an earlier run of the sweep made for it; with
// `requeue`, a cancelled or failed one is followed by a request_id salted with its id, so that
// the requeue is itself idempotent: running the command again finds the same new job.
grpc::Status SubmitPoint(Context& ctx, dem::v1::SubmitJobRequest request, bool requeue,
                         dem::v1::SubmitJobResponse* response) {
  const std::string base = request.request_id();
  for (int run = 0;; ++run) {
    const grpc::Status status = SubmitWithRetry(ctx, request, response);
    if (!status.ok() || !requeue || !response->replayed() || !Stopped(response->job()))
      return status;
    if (run == kMaxRequeues) {
      return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                          "this point was requeued " + std::to_string(kMaxRequeues) +
                              " times; submit it with demctl submit instead");
    }
    request.set_request_id(base + "-after-" + response->job().id());
  }
}

// What a run of the sweep did: jobs queued now, and those already there by state.
struct SweepTally {
  int queued = 0;
  double queued_eta_s = 0.0;
  int stopped = 0;                     // already there, cancelled or failed
  std::map<std::string, int> already;  // state name -> count

  void Add(const dem::v1::SubmitJobResponse& response, double eta_s) {
    if (!response.replayed()) {
      ++queued;
      queued_eta_s += eta_s;
      return;
    }
    ++already[std::string(StateName(response.job().state()))];
    if (Stopped(response.job())) ++stopped;
  }
  std::string Summary() const {
    std::string s = std::to_string(queued) + " jobs queued";
    if (already.empty()) return s;
    int n = 0;
    std::string states;
    for (const auto& [state, count] : already) {
      n += count;
      states += (states.empty() ? "" : ", ") + std::to_string(count) + " " + state;
    }
    return s + ", " + std::to_string(n) + " already there (" + states + ")";
  }
};

}  // namespace

int RunSweep(Context& ctx, const SweepOptions& options) {
  for (const std::string& hint : UnitSlipHints(options.spec))
    ctx.err << "demctl: hint: " << hint << "\n";
  std::vector<dem::v1::SubmitJobRequest> requests;
  std::vector<Point> points;
  const std::string label = options.label.empty() ? DefaultLabel() : options.label;
  try {
    points = Expand(options.spec);
    for (const Point& p : points) {
      dem::v1::SubmitJobRequest r;
      *r.mutable_spec() = BuildSpec(p.flags);
      r.set_sweep(label);
      r.set_new_run(options.new_run);
      // Same label and spec, same id: a rerun of the sweep returns the jobs already queued.
      r.set_request_id(label + "-" + Sha256::Hex(r.spec().SerializeAsString()).substr(0, 32));
      requests.push_back(std::move(r));
    }
  } catch (const UsageError& e) {
    return Fail(ctx, e.what(), kExitUsage);
  }
  // Everything validated first: a bad combination queues nothing. Each point's quotas are
  // checked with the jobs that the points before it would queue (batch_*_before), so a sweep that
  // fits its quotas only in part is refused here too.
  std::vector<dem::v1::SubmitJobResponse> dry(requests.size());
  double eta = 0.0;
  int32_t jobs_before = 0;
  int64_t steps_before = 0;
  for (size_t i = 0; i < requests.size(); ++i) {
    dem::v1::SubmitJobRequest r = requests[i];
    r.set_validate_only(true);
    r.set_batch_jobs_before(jobs_before);
    r.set_batch_particle_steps_before(steps_before);
    const grpc::Status status = SubmitWithRetry(ctx, r, &dry[i]);
    if (!status.ok()) {
      const std::string which =
          points[i].label.empty() ? "sweep" : "sweep (" + points[i].label + ")";
      return FailStatus(ctx, which + ", nothing queued", status);
    }
    const dem::v1::DryRun& d = dry[i].dry_run();
    // A replayed or cached point queues nothing.
    if (d.replays().empty() && (options.new_run || d.cached_from().empty())) {
      ++jobs_before;
      steps_before += d.estimated_particle_steps();
    }
    eta += d.eta_s();
  }
  SweepTally tally;
  for (size_t i = 0; i < requests.size(); ++i) {
    dem::v1::SubmitJobResponse response = dry[i];
    if (!options.dry_run) {
      const grpc::Status status = SubmitPoint(ctx, requests[i], options.requeue, &response);
      if (!status.ok()) {
        ctx.err << "demctl: sweep " << label << ": " << i << " of " << requests.size()
                << " points submitted; the same command queues the rest once the cause is gone\n";
        return FailStatus(ctx, "sweep (" + points[i].label + ")", status);
      }
      tally.Add(response, dry[i].dry_run().eta_s());
    }
    if (options.json) {
      ctx.out << ToJson(response, /*one_line=*/true) << "\n";
    } else {
      ctx.out << (options.dry_run ? std::string("-") : response.job().id()) << "  "
              << (points[i].label.empty() ? "(no list flag)" : points[i].label) << "\n";
    }
  }
  ctx.out.flush();
  ctx.err << "demctl: sweep " << label << ": ";
  if (options.dry_run) {
    ctx.err << requests.size() << " jobs valid (dry run, none queued)";
  } else {
    ctx.err << tally.Summary();
    eta = tally.queued_eta_s;
  }
  if (dry.front().dry_run().throughput_jobs() > 0 && eta > 0)
    ctx.err << ", about " << FormatDuration(eta) << " of run time in all";
  ctx.err << "\n";
  if (tally.stopped > 0 && !options.requeue) {
    ctx.err << "demctl: sweep " << label << ": " << tally.stopped
            << " of its jobs were cancelled or failed and are not run again; --requeue queues "
               "them again\n";
  }
  return kExitOk;
}

}  // namespace dem::client
