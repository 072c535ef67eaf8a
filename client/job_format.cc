#include "client/job_format.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <ctime>

#include "client/units.h"

namespace dem::client {
namespace {

using dem::v1::Job;
using dem::v1::JobState;
using dem::v1::Phase;

std::string Printf(const char* format, ...) __attribute__((format(printf, 1, 2)));
std::string Printf(const char* format, ...) {
  char buffer[512];
  va_list args;
  va_start(args, format);
  const int n = std::vsnprintf(buffer, sizeof buffer, format, args);
  va_end(args);
  if (n < 0) return {};
  return std::string(buffer, std::min<size_t>(static_cast<size_t>(n), sizeof buffer - 1));
}

std::string OrNa(double value, const char* format) {
  return std::isfinite(value) ? Printf(format, value) : std::string("n/a");
}

std::string Truncate(const std::string& s, size_t width) {
  if (s.size() <= width) return s;
  return s.substr(0, width - 3) + "...";
}

}  // namespace

std::string_view StateName(JobState state) {
  switch (state) {
    case dem::v1::JOB_STATE_QUEUED: return "queued";
    case dem::v1::JOB_STATE_RUNNING: return "running";
    case dem::v1::JOB_STATE_SUCCEEDED: return "succeeded";
    case dem::v1::JOB_STATE_FAILED: return "failed";
    case dem::v1::JOB_STATE_CANCELLED: return "cancelled";
    default: return "unspecified";
  }
}

std::optional<JobState> ParseStateName(std::string_view name) {
  for (JobState s :
       {dem::v1::JOB_STATE_QUEUED, dem::v1::JOB_STATE_RUNNING, dem::v1::JOB_STATE_SUCCEEDED,
        dem::v1::JOB_STATE_FAILED, dem::v1::JOB_STATE_CANCELLED}) {
    if (StateName(s) == name) return s;
  }
  return std::nullopt;
}

bool IsTerminal(JobState state) {
  return state == dem::v1::JOB_STATE_SUCCEEDED || state == dem::v1::JOB_STATE_FAILED ||
         state == dem::v1::JOB_STATE_CANCELLED;
}

std::string_view PhaseName(Phase phase) {
  switch (phase) {
    case dem::v1::PHASE_SETTLING: return "settling";
    case dem::v1::PHASE_WARMUP: return "warmup";
    case dem::v1::PHASE_SAMPLING: return "sampling";
    case dem::v1::PHASE_WRITING: return "writing";
    default: return "-";
  }
}

std::string FormatRate(double per_second) {
  if (!std::isfinite(per_second) || per_second < 0) return "-";
  if (per_second < 999.5) return Printf("%.0f", per_second);
  static constexpr const char* kPrefixes[] = {"k", "M", "G", "T", "P"};
  double scaled = per_second / 1000;
  size_t i = 0;
  // Move up a prefix when rounding would print "1000k".
  while (scaled >= 999.5 && i + 1 < std::size(kPrefixes)) {
    scaled /= 1000;
    ++i;
  }
  return Printf(scaled < 99.95 ? "%.1f%s" : "%.0f%s", scaled, kPrefixes[i]);
}

std::string FormatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--";
  const long long s = std::llround(seconds);
  if (s < 60) return Printf("%llds", s);
  if (s < 3600) return Printf("%lldm%02llds", s / 60, s % 60);
  return Printf("%lldh%02lldm", s / 3600, (s % 3600) / 60);
}

std::string FormatBytes(long long bytes) {
  if (bytes < 1024) return Printf("%lld B", bytes);
  static constexpr const char* kUnits[] = {"KiB", "MiB", "GiB", "TiB"};
  double scaled = static_cast<double>(bytes) / 1024;
  size_t i = 0;
  while (scaled >= 1024 && i + 1 < std::size(kUnits)) {
    scaled /= 1024;
    ++i;
  }
  return Printf("%.1f %s", scaled, kUnits[i]);
}

std::string FormatUnixTime(double unix_s, bool utc) {
  if (!(unix_s > 0) || !std::isfinite(unix_s)) return "-";
  const std::time_t t = static_cast<std::time_t>(unix_s);
  std::tm tm{};
  if (utc ? gmtime_r(&t, &tm) == nullptr : localtime_r(&t, &tm) == nullptr) return "-";
  char buffer[32];
  std::strftime(buffer, sizeof buffer, utc ? "%Y-%m-%d %H:%M:%SZ" : "%Y-%m-%d %H:%M:%S", &tm);
  return buffer;
}

double ProgressPercent(const dem::v1::Progress& progress) {
  if (progress.total_steps() <= 0) return 0;
  const double p =
      100.0 * static_cast<double>(progress.step()) / static_cast<double>(progress.total_steps());
  return std::clamp(p, 0.0, 100.0);
}

std::string FormatProgressLine(const dem::v1::Progress& progress, int bar_width) {
  const double percent = ProgressPercent(progress);
  std::string line = Printf("%-8.*s ", static_cast<int>(PhaseName(progress.phase()).size()),
                            PhaseName(progress.phase()).data());
  if (bar_width > 0) {
    // Round down so the bar is full only at 100%.
    const int filled = std::min(bar_width, static_cast<int>(percent / 100.0 * bar_width));
    line.push_back('[');
    line.append(static_cast<size_t>(filled), '#');
    line.append(static_cast<size_t>(bar_width - filled), '.');
    line += "] ";
  }
  line += Printf("%5.1f%%  t=%.3f s", percent, progress.simulated_time_s());
  if (progress.revolutions() > 0) line += Printf("  rev %.2f", progress.revolutions());
  line += "  ETA " + FormatDuration(progress.eta_s());
  line += "  " + FormatRate(progress.particle_steps_per_second()) + " p-steps/s";
  line += "  KE " + OrNa(progress.kinetic_energy_j(), "%.3g J");
  return line;
}

std::string FormatFrameLine(const dem::v1::MeanFieldFrame& frame) {
  std::string line = Printf("frame    samples %lld", static_cast<long long>(frame.samples()));
  line += "  angle " + OrNa(frame.angle_of_repose_deg(), "%.1f deg");
  line += "  flowing layer " + OrNa(frame.flowing_layer_thickness_m() * 1e3, "%.1f mm");
  line += "  surface speed " + OrNa(frame.surface_speed_m_s(), "%.3g m/s");
  line += Printf("  window %.2f-%.2f s", frame.window_start_s(), frame.window_end_s());
  return line;
}

std::string Printable(std::string_view text) {
  std::string out;
  for (size_t i = 0; i < text.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    // C1 controls (U+0080..U+009F) are 0xC2 0x80..0x9F in UTF-8; some terminals obey them too.
    const bool c1 = c == 0xC2 && i + 1 < text.size() &&
                    static_cast<unsigned char>(text[i + 1]) >= 0x80 &&
                    static_cast<unsigned char>(text[i + 1]) <= 0x9F;
    if (c < 0x20 || c == 0x7F || c1) {
      out += Printf("\\x%02x", c1 ? static_cast<unsigned char>(text[++i]) : c);
    } else {
      out += text[i];
    }
  }
  return out;
}

std::string FormatJobSummary(const Job& job) {
  std::string out;
  const auto row = [&out](const char* key, const std::string& value) {
    out += Printf("%-10s %s\n", key, value.c_str());
  };
  const auto& p = job.progress();
  const auto& spec = job.spec();

  row("job",
      job.spec().name().empty() ? job.id() : job.id() + "  \"" + Printable(spec.name()) + "\"");
  if (!job.owner().empty()) row("owner", Printable(job.owner()));
  std::string state(StateName(job.state()));
  if (job.state() == dem::v1::JOB_STATE_RUNNING && p.phase() != dem::v1::PHASE_UNSPECIFIED) {
    state += " (" + std::string(PhaseName(p.phase())) + ")";
  }
  row("state", state);
  if (job.state() != dem::v1::JOB_STATE_QUEUED) {
    // total_steps is an estimate (settling may end early), so a finished job can stop short of it.
    if (job.state() == dem::v1::JOB_STATE_SUCCEEDED) {
      row("progress", Printf("done, %lld steps", static_cast<long long>(p.step())));
    } else {
      row("progress",
          Printf("%.1f%%  step %lld of %lld", ProgressPercent(p), static_cast<long long>(p.step()),
                 static_cast<long long>(p.total_steps())));
    }
    std::string time = Printf("simulated %.3f s, wall %s", p.simulated_time_s(),
                              FormatDuration(p.wall_time_s()).c_str());
    if (p.revolutions() > 0) time += Printf(", %.2f revolutions", p.revolutions());
    if (job.state() == dem::v1::JOB_STATE_RUNNING) time += ", ETA " + FormatDuration(p.eta_s());
    row("time", time);
    row("rate", FormatRate(p.particle_steps_per_second()) + " particle-steps/s, KE " +
                    OrNa(p.kinetic_energy_j(), "%.3g J") + ", max overlap " +
                    OrNa(p.max_overlap_ratio(), "%.3g") + " d");
  }
  row("particles", Printf("%lld bed, %lld wall", static_cast<long long>(job.particle_count()),
                          static_cast<long long>(job.wall_particle_count())));
  std::string spec_line =
      Printf("fill %g, rpm %g, d %s, ", spec.fill(), spec.rpm(), FormatLength(spec.d()).c_str());
  spec_line +=
      spec.roughness() == 0 ? "smooth wall" : "roughness " + FormatLength(spec.roughness());
  if (spec.has_tumbler_diameter())
    spec_line += ", tumbler " + FormatLength(spec.tumbler_diameter());
  row("spec", spec_line);
  if (!job.spec_sha256().empty()) row("spec hash", job.spec_sha256());
  if (!job.message().empty()) row("message", job.message());
  if (job.state() == dem::v1::JOB_STATE_SUCCEEDED || job.result_size_bytes() > 0) {
    row("result",
        Printf("%lld bytes (%s), sha256 %s", static_cast<long long>(job.result_size_bytes()),
               FormatBytes(job.result_size_bytes()).c_str(), job.result_sha256().c_str()));
  }
  row("created", FormatUnixTime(job.created_unix_s()));
  if (job.started_unix_s() > 0) row("started", FormatUnixTime(job.started_unix_s()));
  if (job.finished_unix_s() > 0) row("finished", FormatUnixTime(job.finished_unix_s()));
  if (!job.batch_job_id().empty()) row("slurm job", job.batch_job_id());
  if (job.attempts() > 1) row("attempts", std::to_string(job.attempts()));
  if (job.resumes() > 0) row("resumes", std::to_string(job.resumes()) + " (from its checkpoint)");
  if (job.settled_bed_reused()) row("settling", "skipped (settled bed of an earlier job reused)");
  if (!job.cached_from().empty())
    row("cached", "result of the identical job " + job.cached_from() + ", not computed again");
  if (job.checkpoint_step() > 0)
    row("checkpoint", Printf("step %lld, t = %.4g s", static_cast<long long>(job.checkpoint_step()),
                             job.checkpoint_time_s()));
  return out;
}

namespace {

// A length in mm, short: 0.004 -> "4", 0.0025 -> "2.5".
std::string Millimetres(double metres) { return Printf("%g", metres * 1e3); }

std::string_view FidelityName(dem::v1::Fidelity f) {
  switch (f) {
    case dem::v1::FIDELITY_BALANCED: return "balanced";
    case dem::v1::FIDELITY_FAST: return "fast";
    default: return "reference";  // unset means reference
  }
}

}  // namespace

std::string FormatJobTable(const std::vector<Job>& jobs, bool utc) {
  constexpr size_t kColumns = 12;
  std::vector<std::array<std::string, kColumns>> rows;
  rows.push_back({"ID", "STATE", "PROGRESS", "FILL", "RPM", "D_MM", "WALL", "FIDELITY", "PARTICLES",
                  "SWEEP", "NAME", "CREATED"});
  for (const Job& job : jobs) {
    const dem::v1::JobSpec& spec = job.spec();
    const std::string progress =
        job.state() == dem::v1::JOB_STATE_QUEUED ? "-"
        : job.state() == dem::v1::JOB_STATE_SUCCEEDED
            ? "100%"
            : Printf("%.0f%%", std::floor(ProgressPercent(job.progress())));
    const std::string wall =
        spec.roughness() == 0.0 ? "smooth" : "rough " + Millimetres(spec.roughness()) + "mm";
    rows.push_back({job.id(), std::string(StateName(job.state())), progress,
                    Printf("%g", spec.fill()), Printf("%g", spec.rpm()), Millimetres(spec.d()),
                    wall, std::string(FidelityName(spec.fidelity())),
                    std::to_string(job.particle_count()),
                    job.sweep().empty() ? "-" : Truncate(Printable(job.sweep()), 24),
                    spec.name().empty() ? "-" : Truncate(Printable(spec.name()), 32),
                    FormatUnixTime(job.created_unix_s(), utc)});
  }
  std::array<size_t, kColumns> width{};
  for (const auto& r : rows) {
    for (size_t c = 0; c < r.size(); ++c) width[c] = std::max(width[c], r[c].size());
  }
  std::string out;
  for (const auto& r : rows) {
    std::string line;
    for (size_t c = 0; c < r.size(); ++c) {
      line += r[c];
      if (c + 1 < r.size()) line += std::string(width[c] - r[c].size() + 2, ' ');
    }
    out += line + "\n";
  }
  return out;
}

}  // namespace dem::client
