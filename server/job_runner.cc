#include "server/job_runner.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "common/sha256.h"
#include "server/provenance.h"
#include "server/result_writer.h"
#include "server/spec_validation.h"

namespace dem {

Status CheckWritable(const std::string& path) {
  const std::string probe = path + ".partial";
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) return Internal("cannot write " + path + ": " + std::strerror(errno));
  ::close(fd);
  ::unlink(probe.c_str());
  return Status::Ok();
}

StatusOr<ResultFileInfo> RunJobToFile(const v1::JobSpec& spec, const SimConfig& config,
                                      const std::string& out_path, RunObserver* observer,
                                      const RunJobOptions& options) {
  if (Status s = CheckWritable(out_path); !s.ok()) return s;
  Provenance provenance = MakeProvenance(options.job_id, spec, config);
  provenance.resumes = options.resumes;
  StatusOr<RunOutput> out = RunSimulation(config, observer, options.resume);
  if (!out.ok()) return out.status();
  if (options.writing) options.writing();
  provenance.end_utc = UtcNow();
  Status written =
      WriteResultFile(out_path, EffectiveSpec(config, spec), config, *out, &provenance);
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
