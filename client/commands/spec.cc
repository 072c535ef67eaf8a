// The JobSpec of `demctl submit`: a --spec file in protobuf JSON, then every flag over it.
#include "client/commands.h"

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iostream>
#include <utility>

#include <google/protobuf/util/json_util.h>

#include "client/units.h"

namespace dem::client {
namespace {

using dem::v1::JobSpec;

template <typename Setter>
void SetNumber(const std::optional<std::string>& text, std::string_view flag, Dimension dimension,
               Setter&& set) {
  if (text) set(ParseQuantity(*text, dimension, flag));
}

}  // namespace

JobSpec ParseSpecJson(std::string_view json, std::string_view source) {
  JobSpec spec;
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  const auto status =
      google::protobuf::util::JsonStringToMessage(std::string(json), &spec, options);
  if (!status.ok()) {
    throw UsageError("--spec " + std::string(source) +
                     ": not a JobSpec in protobuf JSON: " + std::string(status.message()));
  }
  return spec;
}

JobSpec BuildSpec(const SpecFlags& f, std::istream* stdin_stream) {
  JobSpec spec;
  if (f.spec_file) {
    std::string text;
    if (*f.spec_file == "-") {
      std::istream& in = stdin_stream ? *stdin_stream : std::cin;
      text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    } else {
      std::ifstream in(*f.spec_file, std::ios::binary);
      if (!in)
        throw UsageError("--spec " + *f.spec_file + ": cannot read: " + std::strerror(errno));
      text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    spec = ParseSpecJson(text, *f.spec_file);
  } else {
    std::string missing;
    for (const auto& [value, flag] :
         {std::pair{&f.fill, "--fill"}, std::pair{&f.rpm, "--rpm"}, std::pair{&f.d, "--d"}}) {
      if (!*value) missing += missing.empty() ? flag : std::string(", ") + flag;
    }
    if (!missing.empty()) {
      throw UsageError("submit: missing " + missing +
                       " (--fill, --rpm and --d are required unless --spec FILE is given)");
    }
  }

  using D = Dimension;
  SetNumber(f.fill, "--fill", D::kDimensionless, [&](double v) { spec.set_fill(v); });
  SetNumber(f.roughness, "--roughness", D::kLength, [&](double v) { spec.set_roughness(v); });
  SetNumber(f.rpm, "--rpm", D::kDimensionless, [&](double v) { spec.set_rpm(v); });
  SetNumber(f.d, "--d", D::kLength, [&](double v) { spec.set_d(v); });
  SetNumber(f.tumbler_diameter, "--tumbler-diameter", D::kLength,
            [&](double v) { spec.set_tumbler_diameter(v); });
  SetNumber(f.warmup_revolutions, "--warmup-revolutions", D::kDimensionless,
            [&](double v) { spec.set_warmup_revolutions(v); });
  SetNumber(f.sample_revolutions, "--sample-revolutions", D::kDimensionless,
            [&](double v) { spec.set_sample_revolutions(v); });
  if (f.seed) spec.set_seed(ParseUnsigned(*f.seed, "--seed"));
  SetNumber(f.collision_time, "--collision-time", D::kTime,
            [&](double v) { spec.set_collision_time(v); });
  SetNumber(f.dt_fraction, "--dt-fraction", D::kDimensionless,
            [&](double v) { spec.set_dt_fraction(v); });
  SetNumber(f.restitution, "--restitution", D::kDimensionless,
            [&](double v) { spec.set_restitution(v); });
  SetNumber(f.friction, "--friction", D::kDimensionless, [&](double v) { spec.set_friction(v); });
  SetNumber(f.wall_friction, "--wall-friction", D::kDimensionless,
            [&](double v) { spec.set_wall_friction(v); });
  SetNumber(f.density, "--density", D::kDimensionless, [&](double v) { spec.set_density(v); });
  SetNumber(f.packing, "--packing", D::kDimensionless, [&](double v) { spec.set_packing(v); });
  SetNumber(f.polydispersity, "--polydispersity", D::kDimensionless,
            [&](double v) { spec.set_polydispersity(v); });
  SetNumber(f.settle_time, "--settle-time", D::kTime, [&](double v) { spec.set_settle_time(v); });
  if (f.threads)
    spec.set_threads(
        static_cast<std::uint32_t>(ParseUnsigned(*f.threads, "--threads", UINT32_MAX)));
  if (f.name) spec.set_name(*f.name);
  if (f.fidelity) {
    if (*f.fidelity == "reference") {
      spec.set_fidelity(dem::v1::FIDELITY_REFERENCE);
    } else if (*f.fidelity == "balanced") {
      spec.set_fidelity(dem::v1::FIDELITY_BALANCED);
    } else if (*f.fidelity == "fast") {
      spec.set_fidelity(dem::v1::FIDELITY_FAST);
    } else {
      throw UsageError("--fidelity " + *f.fidelity + ": expected reference, balanced or fast");
    }
  }
  SetNumber(f.grid_cell, "--grid-cell", D::kLength,
            [&](double v) { spec.mutable_outputs()->set_grid_cell(v); });
  SetNumber(f.frame_interval, "--frame-interval", D::kTime,
            [&](double v) { spec.mutable_outputs()->set_frame_interval(v); });
  if (f.final_particles) spec.mutable_outputs()->set_final_particles(*f.final_particles);
  if (f.mean_fields) spec.mutable_outputs()->set_mean_fields(*f.mean_fields);
  return spec;
}

}  // namespace dem::client
