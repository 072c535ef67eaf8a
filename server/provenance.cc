#include "server/provenance.h"

#include <hdf5.h>
#include <unistd.h>

#include <ctime>

#include <google/protobuf/util/json_util.h>

#include "common/sha256.h"
#include "common/version.h"
#include "server/spec_validation.h"

namespace dem {
namespace {

void StringAttr(hid_t obj, const char* name, const std::string& value) {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.empty() ? 1 : value.size());
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  if (a >= 0) {
    H5Awrite(a, type, value.c_str());
    H5Aclose(a);
  }
  H5Sclose(space);
  H5Tclose(type);
}

void IntAttr(hid_t obj, const char* name, int64_t value) {
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(obj, name, H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT);
  if (a >= 0) {
    H5Awrite(a, H5T_NATIVE_INT64, &value);
    H5Aclose(a);
  }
  H5Sclose(space);
}

}  // namespace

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
  p.start_utc = UtcNow();
  return p;
}

bool WriteProvenance(int64_t file, const Provenance& p) {
  const hid_t g = H5Gcreate2(file, "provenance", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) return false;
  StringAttr(g, "demd_version", std::string(ProjectVersion()));
  StringAttr(g, "git_commit", std::string(GitCommit()));
  StringAttr(g, "compiler", std::string(Compiler()));
  StringAttr(g, "isa_level", std::string(IsaLevel()));
  StringAttr(g, "build_type", std::string(BuildType()));
  StringAttr(g, "engine_build", EngineBuildId());
  StringAttr(g, "host", p.host);
  IntAttr(g, "threads", p.threads);
  StringAttr(g, "start_utc", p.start_utc);
  StringAttr(g, "end_utc", p.end_utc);
  StringAttr(g, "job_id", p.job_id);
  StringAttr(g, "spec_json", p.spec_json);
  StringAttr(g, "spec_sha256", p.spec_sha256);
  StringAttr(g, "fidelity", p.fidelity);
  IntAttr(g, "resumes", p.resumes);
  H5Gclose(g);
  return true;
}

}  // namespace dem
