#include "server/job_checkpointer.h"

#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <string>

#include <spdlog/spdlog.h>

#include "common/sha256.h"
#include "common/version.h"
#include "server/provenance.h"
#include "server/spec_validation.h"

namespace dem {
StatusOr<double> ParseDurationSeconds(std::string_view text) {
  const std::string t(text);
  char* end = nullptr;
  const double value = std::strtod(t.c_str(), &end);
  const std::string unit(end);
  double scale = -1.0;
  if (unit.empty() || unit == "s") scale = 1.0;
  if (unit == "ms") scale = 1e-3;
  if (unit == "min" || unit == "m") scale = 60.0;
  if (unit == "h") scale = 3600.0;
  if (end == t.c_str() || scale < 0.0 || !std::isfinite(value) || value <= 0.0)
    return InvalidArgument("duration '" + t +
                           "': expected a positive number with ms, s, min or h (e.g. 30s, 10min)");
  return value * scale;
}

std::string SettledBedKey(const SimConfig& c) {
  std::string text;
  char buf[64];
  for (double v : {c.tumbler_radius, c.fill, c.roughness, c.d, c.polydispersity, c.packing,
                   c.density, c.restitution, c.friction, c.wall_friction, c.collision_time,
                   c.dt_fraction, c.settle_time}) {
    std::snprintf(buf, sizeof buf, "%a,", v);  // exact: every bit of the value
    text += buf;
  }
  text += std::to_string(c.seed) + "," + std::to_string(c.threads) + "," +
          std::string(GitCommit()) + "," + std::string(IsaLevel());
  return Sha256::Hex(text);
}

JobCheckpointer::JobCheckpointer(std::string path, double interval_s, std::string job_id,
                                 const v1::JobSpec& spec, const SimConfig& config,
                                 std::string beds_dir)
    : path_(std::move(path)),
      interval_s_(interval_s),
      last_save_(std::chrono::steady_clock::now()) {
  header_.bed_key = SettledBedKey(config);
  if (!beds_dir.empty())
    bed_path_ = (std::filesystem::path(beds_dir) / (header_.bed_key + ".h5")).string();
  header_.provenance = MakeProvenance(job_id, spec, config);
}

std::unique_ptr<CheckpointReader> JobCheckpointer::OpenForResume() {
  StatusOr<std::unique_ptr<CheckpointReader>> r = CheckpointReader::Open(path_);
  if (!r.ok()) {
    if (r.status().code() != StatusCode::kNotFound) {
      rejected_ = r.status().message();
      spdlog::warn("checkpoint {} not used: {}", path_, rejected_);
    }
    return nullptr;
  }
  const CheckpointHeader& h = (*r)->header();
  if (h.provenance.spec_sha256 != header_.provenance.spec_sha256) {
    rejected_ = path_ + " is a checkpoint of another spec (sha256 " + h.provenance.spec_sha256 +
                ", this job's " + header_.provenance.spec_sha256 + ")";
    spdlog::warn("checkpoint not used: {}", rejected_);
    return nullptr;
  }
  resumes_ = h.provenance.resumes + 1;
  last_step_ = h.step;
  last_time_s_ = h.time_s;
  return std::move(*r);
}

std::unique_ptr<CheckpointReader> JobCheckpointer::OpenSettledBed() {
  if (bed_path_.empty()) return nullptr;
  StatusOr<std::unique_ptr<CheckpointReader>> r = CheckpointReader::Open(bed_path_);
  if (!r.ok()) {
    if (r.status().code() != StatusCode::kNotFound)
      spdlog::warn("settled bed {} not used: {}", bed_path_, r.status().message());
    return nullptr;
  }
  const CheckpointHeader& h = (*r)->header();
  if (h.bed_key != header_.bed_key || h.phase != static_cast<int64_t>(RunPhase::kWarmup)) {
    spdlog::warn("settled bed {} not used: key or phase differ", bed_path_);
    return nullptr;
  }
  last_step_ = h.step;
  last_time_s_ = h.time_s;
  return std::move(*r);
}

bool JobCheckpointer::Due() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - last_save_).count() >=
         interval_s_;
}

void JobCheckpointer::Save(RunState& state) {
  last_save_ = std::chrono::steady_clock::now();
  CheckpointHeader h = header_;
  h.provenance.resumes = resumes_;
  h.step = state.step();
  h.phase = static_cast<int64_t>(state.phase());
  h.time_s = state.time();
  h.written_utc = UtcNow();
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(path_).parent_path(), ec);
  const auto t0 = std::chrono::steady_clock::now();
  Status s = WriteCheckpoint(path_, h, state);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!s.ok()) {
    spdlog::warn("checkpoint of job {} failed (retried at the next interval): {}",
                 h.provenance.job_id, s.message());
    return;
  }
  ++saves_;
  last_step_ = h.step;
  last_time_s_ = h.time_s;
  if (!bed_path_.empty() && state.phase() == RunPhase::kWarmup && state.at_phase_start())
    ShareSettledBed();
  spdlog::info("checkpoint of job {}: step {} (t = {:.6g} s) in {:.3f} s", h.provenance.job_id,
               h.step, h.time_s, secs);
}

// The checkpoint just written at the start of the warm-up is the settled bed: linked (or copied)
// into the beds dir under its key, atomically, unless another job got there first.
void JobCheckpointer::ShareSettledBed() {
  std::error_code ec;
  if (std::filesystem::exists(bed_path_, ec)) return;
  std::filesystem::create_directories(std::filesystem::path(bed_path_).parent_path(), ec);
  const std::string tmp = bed_path_ + ".tmp";
  std::filesystem::remove(tmp, ec);
  std::filesystem::create_hard_link(path_, tmp, ec);
  if (ec) std::filesystem::copy_file(path_, tmp, ec);
  if (!ec) std::filesystem::rename(tmp, bed_path_, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    spdlog::warn("settled bed of job {} not shared: {}", header_.provenance.job_id, ec.message());
    return;
  }
  spdlog::info("settled bed of job {} shared as {}", header_.provenance.job_id, bed_path_);
}

void JobCheckpointer::Remove() {
  std::error_code ec;
  std::filesystem::remove(path_, ec);
  std::filesystem::remove(path_ + ".tmp", ec);
}

}  // namespace dem
