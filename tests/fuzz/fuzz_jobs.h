// The two tiny jobs whose checkpoints checkpoint_fuzz restores (a smooth and a rough wall, one
// thread, about 180 particles), shared with make_checkpoint_seeds, which writes the seed corpus
// from real runs of them. A checkpoint resumes only the spec it was saved for (its SHA-256), so
// the fuzzer and the seeds must agree on these texts.
#pragma once

#include <string>

#include <google/protobuf/util/json_util.h>

#include "common/status.h"
#include "dem/v1/dem.pb.h"
#include "server/spec_validation.h"

namespace dem::fuzz {

inline constexpr const char* kSmoothJob =
    R"({"fill": 0.3, "roughness": 0, "rpm": 60, "d": 0.004, "tumblerDiameter": 0.04,
        "settleTime": 0.05, "warmupRevolutions": 0.02, "sampleRevolutions": 0.04, "threads": 1,
        "fidelity": "FIDELITY_FAST", "outputs": {"frameInterval": 0.01}})";
inline constexpr const char* kRoughJob =
    R"({"fill": 0.3, "roughness": 0.002, "rpm": 60, "d": 0.004, "tumblerDiameter": 0.04,
        "settleTime": 0.05, "warmupRevolutions": 0.02, "sampleRevolutions": 0.04, "threads": 1,
        "fidelity": "FIDELITY_FAST", "outputs": {"frameInterval": 0.01}})";

struct FuzzJob {
  v1::JobSpec spec;
  SimConfig config;
};

// The job of `json`, validated as demd validates a submission (one hardware thread).
inline StatusOr<FuzzJob> MakeJob(const char* json) {
  FuzzJob job;
  if (!google::protobuf::util::JsonStringToMessage(json, &job.spec).ok())
    return InvalidArgument("fuzz job is not a JobSpec");
  ServerLimits limits;
  limits.hardware_threads = 1;
  StatusOr<SimConfig> config = SpecToConfig(job.spec, limits);
  if (!config.ok()) return config.status();
  job.config = *config;
  return job;
}

}  // namespace dem::fuzz
