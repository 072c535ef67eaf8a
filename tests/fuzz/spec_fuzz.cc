// libFuzzer target: a JobSpec in protobuf JSON, parsed as demd and demctl parse it
// (JsonStringToMessage), validated (SpecToConfig) and, when accepted, filled in (EffectiveSpec) and
// printed as /spec records it. Any text must end in a refusal or an accepted config; an accepted
// one must be a fixed point: its effective spec validates again to the same effective spec.
#include <google/protobuf/util/json_util.h>
#include <google/protobuf/util/message_differencer.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "dem/v1/dem.pb.h"
#include "server/provenance.h"
#include "server/spec_validation.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string json(reinterpret_cast<const char*>(data), size);
  dem::v1::JobSpec spec;
  if (!google::protobuf::util::JsonStringToMessage(json, &spec).ok()) return 0;
  dem::ServerLimits limits;
  limits.hardware_threads = 2;
  dem::StatusOr<dem::SimConfig> config = dem::SpecToConfig(spec, limits);
  if (!config.ok()) {
    if (config.status().message().empty()) std::abort();  // a refusal always says why
    return 0;
  }
  const dem::v1::JobSpec effective = dem::EffectiveSpec(*config, spec);
  (void)dem::EffectiveSpecJson(spec, *config);
  dem::StatusOr<dem::SimConfig> again = dem::SpecToConfig(effective, limits);
  if (!again.ok()) {
    std::fprintf(stderr, "spec_fuzz: the effective spec is refused: %s\n",
                 again.status().message().c_str());
    std::abort();
  }
  if (!google::protobuf::util::MessageDifferencer::Equals(effective,
                                                          dem::EffectiveSpec(*again, effective))) {
    std::fprintf(stderr, "spec_fuzz: the effective spec is not a fixed point\n");
    std::abort();
  }
  return 0;
}
