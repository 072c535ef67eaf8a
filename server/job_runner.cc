#include "server/job_runner.h"

#include <filesystem>

#include <spdlog/spdlog.h>

#include "common/sha256.h"
#include "server/result_writer.h"
#include "server/spec_validation.h"

namespace dem {

StatusOr<ResultFileInfo> RunJobToFile(const v1::JobSpec& spec, const SimConfig& config,
                                      const std::string& out_path, RunObserver* observer) {
  StatusOr<RunOutput> out = RunSimulation(config, observer);
  if (!out.ok()) return out.status();
  Status written = WriteResultFile(out_path, EffectiveSpec(config, spec), config, *out);
  if (!written.ok()) return written;
  StatusOr<std::string> sha = Sha256HexOfFile(out_path);
  if (!sha.ok()) return sha.status();
  ResultFileInfo info;
  info.size_bytes = static_cast<int64_t>(std::filesystem::file_size(out_path));
  info.sha256 = *sha;
  info.particle_count = out->particle_count;
  info.wall_particle_count = out->wall_particle_count;
  spdlog::info("result {} written: {} bytes, sha256 {}", out_path, info.size_bytes, info.sha256);
  return info;
}

}  // namespace dem
