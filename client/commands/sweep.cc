// demctl sweep: the Cartesian product of list-valued spec flags, validated as a whole, then queued
// under one sweep label.
#include "client/commands.h"

#include <ctime>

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
  // Everything validated first: a bad combination queues nothing.
  std::vector<dem::v1::SubmitJobResponse> dry(requests.size());
  double eta = 0.0;
  for (size_t i = 0; i < requests.size(); ++i) {
    dem::v1::SubmitJobRequest r = requests[i];
    r.set_validate_only(true);
    const grpc::Status status = SubmitWithRetry(ctx, r, &dry[i]);
    if (!status.ok()) {
      const std::string which =
          points[i].label.empty() ? "sweep" : "sweep (" + points[i].label + ")";
      return FailStatus(ctx, which + ", nothing queued", status);
    }
    eta += dry[i].dry_run().eta_s();
  }
  int queued = 0;
  for (size_t i = 0; i < requests.size(); ++i) {
    dem::v1::SubmitJobResponse response = dry[i];
    if (!options.dry_run) {
      const grpc::Status status = SubmitWithRetry(ctx, requests[i], &response);
      if (!status.ok()) {
        ctx.err << "demctl: sweep " << label << ": " << queued << " of " << requests.size()
                << " jobs queued; the same command queues the rest once the cause is gone\n";
        return FailStatus(ctx, "sweep (" + points[i].label + ")", status);
      }
      ++queued;
    }
    if (options.json) {
      ctx.out << ToJson(response, /*one_line=*/true) << "\n";
    } else {
      ctx.out << (options.dry_run ? std::string("-") : response.job().id()) << "  "
              << (points[i].label.empty() ? "(no list flag)" : points[i].label) << "\n";
    }
  }
  ctx.out.flush();
  ctx.err << "demctl: sweep " << label << ": " << requests.size() << " jobs "
          << (options.dry_run ? "valid (dry run, none queued)" : "queued");
  if (dry.front().dry_run().throughput_jobs() > 0)
    ctx.err << ", about " << FormatDuration(eta) << " of run time in all";
  ctx.err << "\n";
  return kExitOk;
}

}  // namespace dem::client
