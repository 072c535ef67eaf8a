// Where a result or checkpoint came from (/provenance in both files, docs/hdf5_layout.md): the
// build (version, git commit, compiler, ISA level, build type), the host and threads, the run's
// UTC start and end, the job id, its effective spec as JSON with every default filled in and that
// text's SHA-256, the fidelity preset, and how often the job was resumed.
#pragma once

#include <cstdint>
#include <string>

#include "core/scene/sim_config.h"
#include "dem/v1/dem.pb.h"

namespace dem {

struct Provenance {
  std::string job_id;
  std::string spec_json;
  std::string spec_sha256;
  std::string fidelity;  // REFERENCE, BALANCED or FAST (the preset the numerics came from)
  std::string host;
  int64_t threads = 0;
  // The pair loop's SIMD level, "avx2" or "avx512" (core/engine/simd_level.h): chosen per CPU at
  // run time, the same bits at either, recorded so that a timing can be told apart.
  std::string simd_level;
  int64_t resumes = 0;
  std::string start_utc, end_utc;  // ISO 8601, this run of the job (end empty in a checkpoint)
};

// The effective spec (every default filled in) in protobuf JSON with the field names of
// dem.proto: the same text for the same job on every build.
std::string EffectiveSpecJson(const v1::JobSpec& spec, const SimConfig& config);
// Everything but the end time, for a job starting now.
Provenance MakeProvenance(const std::string& job_id, const v1::JobSpec& spec,
                          const SimConfig& config);
std::string UtcNow();
// This executable's identity: the first 16 hex digits of the SHA-256 of /proc/self/exe (computed
// once). Results of equal specs are bit-identical only on the same build.
const std::string& EngineBuildId();

// How /provenance stores its strings: results as variable-length UTF-8 (h5py reads str),
// checkpoints as fixed-size strings, the only kind their reader accepts.
enum class ProvenanceStrings { kFixedSize, kVariableUtf8 };
// Writes /provenance (attributes) into an open HDF5 file; false if the group cannot be made.
bool WriteProvenance(int64_t file, const Provenance& p, ProvenanceStrings strings);

}  // namespace dem
