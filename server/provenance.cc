#include "server/provenance.h"

#include <hdf5.h>
#include <unistd.h>

#include <ctime>

#include <google/protobuf/util/json_util.h>

#include "common/sha256.h"
#include "common/version.h"
#include "core/engine/simd_level.h"
#include "server/hdf5_attributes.h"
#include "server/spec_validation.h"

namespace dem {
std::string UtcNow() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string EffectiveSpecJson(const v1::JobSpec& spec, const SimConfig& config) {
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
#if defined(GOOGLE_PROTOBUF_VERSION) && GOOGLE_PROTOBUF_VERSION >= 5026000
  options.always_print_fields_with_no_presence = true;
#else
  options.always_print_primitive_fields = true;
#endif
  std::string json;
  (void)google::protobuf::util::MessageToJsonString(EffectiveSpec(config, spec), &json, options);
  return json;
}

const std::string& EngineBuildId() {
  static const std::string id = [] {
    StatusOr<std::string> sha = Sha256HexOfFile("/proc/self/exe");
    return sha.ok() ? sha->substr(0, 16) : std::string("unknown");
  }();
  return id;
}

Provenance MakeProvenance(const std::string& job_id, const v1::JobSpec& spec,
                          const SimConfig& config) {
  Provenance p;
  p.job_id = job_id;
  p.spec_json = EffectiveSpecJson(spec, config);
  p.spec_sha256 = Sha256::Hex(p.spec_json);
  const v1::Fidelity f =
      spec.fidelity() == v1::FIDELITY_UNSPECIFIED ? v1::FIDELITY_REFERENCE : spec.fidelity();
  p.fidelity = v1::Fidelity_Name(f).substr(sizeof("FIDELITY_") - 1);
  char host[256] = {};
  if (gethostname(host, sizeof host - 1) == 0) p.host = host;
  p.threads = config.threads;
  p.simd_level = std::string(SimdLevelName(ResolveSimdLevel(SimdLevel::kAuto)));
  p.start_utc = UtcNow();
  return p;
}

bool WriteProvenance(int64_t file, const Provenance& p, ProvenanceStrings strings) {
  const hid_t g = H5Gcreate2(file, "provenance", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) return false;
  const auto text =
      strings == ProvenanceStrings::kVariableUtf8 ? WriteUtf8Attribute : WriteStringAttribute;
  text(g, "demd_version", std::string(ProjectVersion()));
  text(g, "git_commit", std::string(GitCommit()));
  text(g, "compiler", std::string(Compiler()));
  text(g, "isa_level", std::string(IsaLevel()));
  text(g, "build_type", std::string(BuildType()));
  text(g, "engine_build", EngineBuildId());
  text(g, "host", p.host);
  WriteInt64Attribute(g, "threads", p.threads);
  text(g, "simd_level", p.simd_level);
  text(g, "start_utc", p.start_utc);
  text(g, "end_utc", p.end_utc);
  text(g, "job_id", p.job_id);
  text(g, "spec_json", p.spec_json);
  text(g, "spec_sha256", p.spec_sha256);
  text(g, "fidelity", p.fidelity);
  WriteInt64Attribute(g, "resumes", p.resumes);
  H5Gclose(g);
  return true;
}

}  // namespace dem
