// The JobSpec of `demctl submit`: a --spec file in protobuf JSON, then every flag over it.
#include "client/commands.h"

#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <tuple>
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

// A comma-separated list of lengths into `add` (throws UsageError naming the flag and item).
template <typename Add>
void SetLengths(const std::optional<std::string>& text, const std::string& flag, Add&& add) {
  if (!text) return;
  for (const std::string& item : SplitCommas(*text))
    add(ParseQuantity(item, Dimension::kLength, flag));
}

void SetObservables(const SpecFlags& f, dem::v1::OutputSpec& o) {
  using D = Dimension;
  if (f.trajectories) o.set_trajectories(*f.trajectories);
  if (f.topography) o.set_topography(*f.topography);
  if (f.wall_profiles) o.set_wall_profiles(*f.wall_profiles);
  if (f.recirculation) o.set_recirculation(*f.recirculation);
  if (f.band) o.set_band(*f.band);
  if (f.trajectory_seeds_x) o.clear_trajectory_seeds_x();
  SetLengths(f.trajectory_seeds_x, "--trajectory-seeds-x",
             [&](double v) { o.add_trajectory_seeds_x(v); });
  if (f.topography_planes_y) o.clear_topography_planes_y();
  SetLengths(f.topography_planes_y, "--topography-planes-y",
             [&](double v) { o.add_topography_planes_y(v); });
  SetNumber(f.trajectory_height, "--trajectory-height", D::kLength,
            [&](double v) { o.set_trajectory_height(v); });
  SetNumber(f.band_x_min, "--band-x-min", D::kLength, [&](double v) { o.set_band_x_min(v); });
  SetNumber(f.band_x_max, "--band-x-max", D::kLength, [&](double v) { o.set_band_x_max(v); });
  SetNumber(f.band_slab_half_width, "--band-slab-half-width", D::kLength,
            [&](double v) { o.set_band_slab_half_width(v); });
  if (f.band_circulations)
    o.set_band_circulations(static_cast<std::uint32_t>(
        ParseUnsigned(*f.band_circulations, "--band-circulations", 100)));
}

}  // namespace

std::vector<std::string> SplitCommas(const std::string& text) {
  std::vector<std::string> out;
  size_t start = 0;
  for (size_t comma; (comma = text.find(',', start)) != std::string::npos; start = comma + 1)
    out.push_back(text.substr(start, comma - start));
  out.push_back(text.substr(start));
  return out;
}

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
  SetObservables(f, *spec.mutable_outputs());
  return spec;
}

std::vector<std::string> UnitSlipHints(const SpecFlags& f) {
  // Flag, value, above which metres are implausible, and the unit meant.
  const std::tuple<const char*, const std::optional<std::string>&, double, const char*> lengths[] =
      {{"--d", f.d, 0.05, "mm"},
       {"--roughness", f.roughness, 0.05, "mm"},
       {"--grid-cell", f.grid_cell, 0.05, "mm"},
       {"--trajectory-height", f.trajectory_height, 0.05, "mm"},
       {"--tumbler-diameter", f.tumbler_diameter, 1.0, "cm"}};
  std::vector<std::string> hints;
  for (const auto& [flag, text, above, unit] : lengths) {
    if (!text || text->empty()) continue;
    for (const std::string& item : SplitCommas(*text)) {
      if (item.find_first_not_of("0123456789.+-eE") != std::string::npos) continue;  // has a unit
      char* end = nullptr;
      const double v = std::strtod(item.c_str(), &end);
      if (end == item.c_str() || *end != '\0' || !(v > above)) continue;
      hints.push_back(std::string(flag) + " " + item + " has no unit, so it is " + item +
                      " m: did you mean " + item + unit + "?");
    }
  }
  return hints;
}

}  // namespace dem::client
