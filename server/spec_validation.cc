#include "server/spec_validation.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>
#include <string>
#include <thread>

#include "core/scene/fidelity.h"
#include "core/scene/protocol.h"
#include "server/available_cpus.h"

namespace dem {

Status InvalidSpec(std::vector<FieldViolation> violations) {
  if (violations.empty()) return Status::Ok();
  std::string message = violations.front().description;
  if (violations.size() > 1) {
    message = std::to_string(violations.size()) + " fields are invalid: ";
    for (size_t i = 0; i < violations.size(); ++i)
      message += (i ? "; " : "") + violations[i].description;
  }
  return InvalidArgument(std::move(message)).WithViolations(std::move(violations));
}

namespace {

std::string Fmt(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

// Checks lo (<|<=) value (<|<=) hi; `lo_open` / `hi_open` make that end exclusive.
struct Range {
  double lo, hi;
  bool lo_open = false, hi_open = false;
  const char* unit = "";
  std::string Describe() const {
    std::string u = *unit ? std::string(" ") + unit : "";
    return std::string(lo_open ? "(" : "[") + Fmt(lo) + ", " + Fmt(hi) + (hi_open ? ")" : "]") + u;
  }
  bool Contains(double v) const {
    return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
};

// Collects every violation, so that a spec with several bad fields is answered once with all of
// them. A check that needs another field's value (a range in units of d, a list bounded by R) is
// skipped while that field is itself bad: its violation is already reported and says what to fix.
class Validator {
 public:
  void Check(const std::string& field, double value, const Range& range) {
    if (!std::isfinite(value)) {
      Fail(field, field + " must be a finite number (got " + Fmt(value) + "); allowed range " +
                      range.Describe());
    } else if (!range.Contains(value)) {
      Fail(field, field + " = " + Fmt(value) + " is outside the allowed range " + range.Describe());
    }
  }
  void Fail(std::string field, std::string message) {
    violations_.push_back({std::move(field), std::move(message)});
  }
  bool ok() const { return violations_.empty(); }
  // No violation yet for `field` (or for an element of it, "field[i]").
  bool Valid(const std::string& field) const {
    for (const FieldViolation& f : violations_)
      if (f.field == field || f.field.rfind(field + "[", 0) == 0) return false;
    return true;
  }
  Status status() const { return InvalidSpec(violations_); }

 private:
  std::vector<FieldViolation> violations_;
};

// Byte offset of the first C0, DEL or C1 (U+0080..U+009F) character, or -1.
int FirstControlCharacter(const std::string& s) {
  for (size_t i = 0; i < s.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c < 0x20 || c == 0x7f) return static_cast<int>(i);
    if (c == 0xc2 && i + 1 < s.size() && static_cast<unsigned char>(s[i + 1]) >= 0x80 &&
        static_cast<unsigned char>(s[i + 1]) <= 0x9f)
      return static_cast<int>(i);
  }
  return -1;
}

// The SPEC's default planes and seeds are for R = 0.07 m; other tumblers get them scaled.
constexpr double kPaperRadius = 0.07;
constexpr int kMaxSeeds = 64;
constexpr int kMaxPlanes = 16;

// outputs.trajectories ... outputs.band_slab_half_width, after tumbler_diameter, d and mean_fields.
void ObservableChoices(const v1::OutputSpec& o, SimConfig& c, Validator& v) {
  // Lengths here are bounded by R and d: unchecked until those are valid.
  if (!v.Valid("tumbler_diameter") || !v.Valid("d")) return;
  OutputConfig& out = c.outputs;
  const double r = c.tumbler_radius;
  const double scale = r / kPaperRadius;
  // Unset: on with the mean fields. Explicitly on without them: refused, not silently dropped.
  auto field_choice = [&](const char* field, bool has, bool value) {
    if (has && value && !out.mean_fields)
      v.Fail(field,
             std::string(field) + " needs outputs.mean_fields: it is derived from the mean fields");
    return has ? value : out.mean_fields;
  };
  out.trajectories = field_choice("outputs.trajectories", o.has_trajectories(), o.trajectories());
  out.topography = field_choice("outputs.topography", o.has_topography(), o.topography());
  out.wall_profiles =
      field_choice("outputs.wall_profiles", o.has_wall_profiles(), o.wall_profiles());
  out.recirculation = o.has_recirculation() ? o.recirculation() : true;

  const double h = o.has_trajectory_height() ? o.trajectory_height() : 0.002;
  v.Check("outputs.trajectory_height", h, {0.0, 0.5 * r, true, false, "m (R / 2)"});
  out.trajectory_height = h;
  if (o.trajectory_seeds_x_size() > kMaxSeeds) {
    v.Fail("outputs.trajectory_seeds_x",
           "outputs.trajectory_seeds_x has " + std::to_string(o.trajectory_seeds_x_size()) +
               " entries; at most " + std::to_string(kMaxSeeds) + " are allowed");
  }
  if (o.trajectory_seeds_x_size() == 0) {
    // A large trajectory_height leaves no room for the outer defaults: drop them, so that the
    // effective list matches /trajectories one for one.
    out.trajectory_seeds_x.clear();
    for (double x : {-0.05, -0.04, -0.03, -0.02, -0.01, 0.0})
      if (std::abs(x * scale) < r - h) out.trajectory_seeds_x.push_back(x * scale);
  } else {
    out.trajectory_seeds_x.assign(o.trajectory_seeds_x().begin(), o.trajectory_seeds_x().end());
    const double lim = r - h;
    for (int i = 0; i < o.trajectory_seeds_x_size(); ++i) {
      const std::string field = "outputs.trajectory_seeds_x[" + std::to_string(i) + "]";
      v.Check(field, o.trajectory_seeds_x(i),
              {-lim, lim, true, true, "m (|x| < R - trajectory_height)"});
    }
  }
  if (o.topography_planes_y_size() > kMaxPlanes) {
    v.Fail("outputs.topography_planes_y",
           "outputs.topography_planes_y has " + std::to_string(o.topography_planes_y_size()) +
               " entries; at most " + std::to_string(kMaxPlanes) + " are allowed");
  }
  if (o.topography_planes_y_size() == 0) {
    out.topography_planes_y = {0.035 * scale, 0.0, -0.035 * scale};
  } else {
    out.topography_planes_y.assign(o.topography_planes_y().begin(), o.topography_planes_y().end());
    for (int i = 0; i < o.topography_planes_y_size(); ++i) {
      const std::string field = "outputs.topography_planes_y[" + std::to_string(i) + "]";
      v.Check(field, o.topography_planes_y(i), {-r, r, true, true, "m (|y| < R)"});
    }
  }

  // The band is shown after whole circulations timed by the measured recirculation time: asked for
  // without it, refused rather than silently dropped or silently turning recirculation on.
  if (o.has_band() && o.band() && !out.recirculation)
    v.Fail("outputs.band",
           "outputs.band needs outputs.recirculation: the band is shown after a whole number of "
           "circulations, timed by the measured recirculation time");
  out.band = o.has_band() ? o.band() : out.recirculation;
  const double x_min = o.has_band_x_min() ? o.band_x_min() : -0.04 * scale;
  const double x_max = o.has_band_x_max() ? o.band_x_max() : -0.03 * scale;
  v.Check("outputs.band_x_min", x_min, {-r, r, true, true, "m (|x| < R)"});
  v.Check("outputs.band_x_max", x_max, {-r, r, true, true, "m (|x| < R)"});
  if (v.Valid("outputs.band_x_min") && v.Valid("outputs.band_x_max") && !(x_min < x_max))
    v.Fail("outputs.band_x_min", "outputs.band_x_min = " + Fmt(x_min) +
                                     " m must be below outputs.band_x_max = " + Fmt(x_max) + " m");
  out.band_x_min = x_min;
  out.band_x_max = x_max;
  const double n = o.has_band_circulations() ? o.band_circulations() : 2;
  v.Check("outputs.band_circulations", n, {1, 10});
  // Converted only once in range: a uint32 up to 4e9 does not fit an int.
  if (v.Valid("outputs.band_circulations")) out.band_circulations = static_cast<int>(n);
  // 0 = 1.5 d: three particle layers, enough to count and still a cut through the middle. Below
  // d / 2 the slab is thinner than a particle and holds mostly noise.
  const double w = o.has_band_slab_half_width() ? o.band_slab_half_width() : 0.0;
  if (!std::isfinite(w) || w != 0.0)
    v.Check("outputs.band_slab_half_width", w,
            {0.5 * c.d, 0.5 * r, false, false, "m (d / 2 to R / 2, or 0 for 1.5 d)"});
  out.band_slab_half_width = w != 0.0 ? w : 1.5 * c.d;
}

}  // namespace

namespace {

// An optional field: its value when set, else `fallback`; checked either way.
double Optional(Validator& v, const char* field, bool has, double value, double fallback,
                const Range& range) {
  const double x = has ? value : fallback;
  v.Check(field, x, range);
  return x;
}

// The scene: fill, wall, speed, size, tumbler, seed.
void SceneFields(const v1::JobSpec& spec, Validator& v, SimConfig& c) {
  v.Check("fill", spec.fill(), {0.0, 0.7, true, false});
  c.fill = spec.fill();
  // roughness: 0 (smooth) or [0.25, 6] mm.
  if (!std::isfinite(spec.roughness()) || spec.roughness() != 0.0) {
    v.Check("roughness", spec.roughness(),
            {0.00025, 0.006, false, false, "m (or 0 for a smooth wall)"});
  }
  c.roughness = spec.roughness();
  v.Check("rpm", spec.rpm(), {0.5, 60.0, false, false, "rpm"});
  c.rpm = spec.rpm();
  v.Check("d", spec.d(), {0.0005, 0.008, false, false, "m"});
  c.d = spec.d();
  c.tumbler_radius = 0.5 * Optional(v, "tumbler_diameter", spec.has_tumbler_diameter(),
                                    spec.tumbler_diameter(), 0.14, {0.02, 0.5, false, false, "m"});
  c.seed = spec.has_seed() ? spec.seed() : 1;
}

FidelityPreset PresetOf(const v1::JobSpec& spec, Validator& v) {
  switch (spec.fidelity()) {
    case v1::FIDELITY_UNSPECIFIED:
    case v1::FIDELITY_REFERENCE: return FidelityPreset::kReference;
    case v1::FIDELITY_BALANCED: return FidelityPreset::kBalanced;
    case v1::FIDELITY_FAST: return FidelityPreset::kFast;
    default:
      v.Fail("fidelity", "fidelity = " + std::to_string(static_cast<int>(spec.fidelity())) +
                             " is not one of REFERENCE (1), BALANCED (2), FAST (3)");
      return FidelityPreset::kReference;
  }
}

// The contact law's numerics (from the preset unless given) and the material.
void NumericsAndMaterial(const v1::JobSpec& spec, Validator& v, SimConfig& c) {
  const FidelityPreset preset = PresetOf(spec, v);
  const NumericalSetting numerics = PresetSetting(preset);
  c.collision_time = Optional(v, "collision_time", spec.has_collision_time(), spec.collision_time(),
                              numerics.collision_time, {1e-5, 1e-2, false, false, "s"});
  // The lower end of dt_fraction is a stability limit, checked with its explanation later.
  c.dt_fraction = Optional(v, "dt_fraction", spec.has_dt_fraction(), spec.dt_fraction(),
                           numerics.dt_fraction, {1.0, 1000.0});
  // Below 0.05, k_n (which grows with ln^2 e at a given tc) outruns every preset's time step.
  c.restitution =
      Optional(v, "restitution", spec.has_restitution(), spec.restitution(), 0.87, {0.05, 1.0});
  c.friction = Optional(v, "friction", spec.has_friction(), spec.friction(), 0.7, {0.0, 2.0});
  c.wall_friction = Optional(v, "wall_friction", spec.has_wall_friction(), spec.wall_friction(),
                             c.friction, {0.0, 2.0});
  c.density = Optional(v, "density", spec.has_density(), spec.density(), 1308.0,
                       {100.0, 20000.0, false, false, "kg/m^3"});
  c.packing = Optional(v, "packing", spec.has_packing(), spec.packing(), 0.6, {0.3, 0.74});
  c.polydispersity = Optional(v, "polydispersity", spec.has_polydispersity(), spec.polydispersity(),
                              0.05, {0.0, 0.2});
  // A preset's collision time is capped at the scene's stable limit (core/scene/fidelity.h); an
  // explicit collision_time is taken as given and checked later.
  if (!spec.has_collision_time() && v.ok())
    c.collision_time = PresetSetting(preset, c).collision_time;
}

// Never more than the job's share of the cores: the engine's threads meet at barriers every step,
// and a thread that has to wait for a core stalls all the others (measured 20x slower).
void Threads(const v1::JobSpec& spec, const ServerLimits& limits, Validator& v, SimConfig& c) {
  const double threads = spec.has_threads() ? spec.threads() : 0;
  v.Check("threads", threads, {0, 256});
  c.threads = threads == 0
                  ? limits.hardware_threads
                  : std::min(static_cast<int>(threads), std::max(1, limits.hardware_threads));
}

void Outputs(const v1::JobSpec& spec, Validator& v, SimConfig& c) {
  const v1::OutputSpec& o = spec.outputs();
  c.outputs.final_particles = o.has_final_particles() ? o.final_particles() : true;
  c.outputs.mean_fields = o.has_mean_fields() ? o.mean_fields() : true;
  if (v.Valid("d")) {
    const double lo = 0.5 * c.d;
    c.outputs.grid_cell = Optional(v, "outputs.grid_cell", o.has_grid_cell(), o.grid_cell(),
                                   std::clamp(2.0 * c.d, lo, 0.02), {lo, 0.02, false, false, "m"});
  }
  c.outputs.frame_interval = Optional(v, "outputs.frame_interval", o.has_frame_interval(),
                                      o.frame_interval(), 0.25, {0.01, 100.0, false, false, "s"});
  ObservableChoices(o, c, v);
}

// Warm-up and sampling: the spec's, else derived from the scene's estimated circulation time and
// what the outputs need (core/scene/protocol.h). Run after the scene and the outputs.
void Protocol(const v1::JobSpec& spec, Validator& v, SimConfig& c) {
  const bool scene_ok = v.Valid("fill") && v.Valid("rpm") && v.Valid("outputs.band_circulations");
  c.warmup_revolutions =
      Optional(v, "warmup_revolutions", spec.has_warmup_revolutions(), spec.warmup_revolutions(),
               scene_ok ? DefaultWarmupRevolutions(c) : 1.0, {0.0, 1000.0});
  c.sample_revolutions =
      Optional(v, "sample_revolutions", spec.has_sample_revolutions(), spec.sample_revolutions(),
               scene_ok ? DefaultSampleRevolutions(c) : 1.0, {0.01, 1000.0});
}

// What the ranges alone do not catch: numerics refused here with the nearest stable setting,
// rather than queued to be stopped by a guard (core/scene/fidelity.h); geometry; the job's size.
// Run once every field is in range (they need all of them).
void CheckDerived(const SimConfig& c, const ServerLimits& limits, Validator& v) {
  if (limits.check_fidelity) {
    // CheckFidelity's messages begin with the field they are about (dt_fraction, collision_time).
    if (Status f = CheckFidelity(c); !f.ok())
      v.Fail(f.message().substr(0, f.message().find(' ')), f.message());
  }
  if (c.d > 0.25 * c.tumbler_radius) {
    v.Fail("d", "d = " + Fmt(c.d) + " m is too large for tumbler_diameter = " +
                    Fmt(2 * c.tumbler_radius) + " m: d must be at most tumbler_diameter / 8");
    return;  // the counts below assume a bed that fits
  }
  const int64_t n = BedParticleCount(c);
  if (n < 1) {
    v.Fail("fill", "fill = " + Fmt(c.fill) + " gives no particle for d = " + Fmt(c.d) +
                       " m; raise fill or lower d");
  }
  if (n > limits.max_bed_particles) {
    v.Fail("fill", "particle count " + std::to_string(n) +
                       " (from fill, d, tumbler_diameter, packing) is above this server's "
                       "limit of " +
                       std::to_string(limits.max_bed_particles) +
                       " (demd --max-particles); lower fill or raise d");
  }
  const int64_t nw = EstimatedWallParticleCount(c);
  if (nw > limits.max_wall_particles) {
    v.Fail("roughness", "wall particle count about " + std::to_string(nw) + " (from roughness " +
                            Fmt(c.roughness) + " m) is above this server's limit of " +
                            std::to_string(limits.max_wall_particles) +
                            " (demd --max-wall-particles); raise roughness");
  }
}

}  // namespace

StatusOr<SimConfig> SpecToConfig(const v1::JobSpec& spec, const ServerLimits& limits) {
  Validator v;
  SimConfig c;
  SceneFields(spec, v, c);
  NumericsAndMaterial(spec, v, c);
  c.settle_time = Optional(v, "settle_time", spec.has_settle_time(), spec.settle_time(), 1.0,
                           {0.01, 10.0, false, false, "s"});
  Threads(spec, limits, v, c);
  Outputs(spec, v, c);
  Protocol(spec, v, c);
  if (spec.name().size() > 200)
    v.Fail("name", "name is " + std::to_string(spec.name().size()) +
                       " characters long; at most 200 are allowed");
  if (const int at = FirstControlCharacter(spec.name()); at >= 0)
    v.Fail("name", "name has a control character at byte " + std::to_string(at) +
                       " (terminal escapes are refused); allowed: printable UTF-8");
  if (!v.ok()) return v.status();
  CheckDerived(c, limits, v);
  if (!v.ok()) return v.status();
  return c;
}

v1::JobSpec EffectiveSpec(const SimConfig& c, const v1::JobSpec& spec) {
  v1::JobSpec e = spec;
  e.set_tumbler_diameter(2 * c.tumbler_radius);
  e.set_warmup_revolutions(c.warmup_revolutions);
  e.set_sample_revolutions(c.sample_revolutions);
  e.set_seed(c.seed);
  e.set_collision_time(c.collision_time);
  e.set_dt_fraction(c.dt_fraction);
  e.set_restitution(c.restitution);
  e.set_friction(c.friction);
  e.set_wall_friction(c.wall_friction);
  e.set_density(c.density);
  e.set_packing(c.packing);
  e.set_polydispersity(c.polydispersity);
  e.set_settle_time(c.settle_time);
  e.set_threads(static_cast<uint32_t>(c.threads));
  v1::OutputSpec* o = e.mutable_outputs();
  o->set_final_particles(c.outputs.final_particles);
  o->set_mean_fields(c.outputs.mean_fields);
  o->set_grid_cell(c.outputs.grid_cell);
  o->set_frame_interval(c.outputs.frame_interval);
  o->set_trajectories(c.outputs.trajectories);
  o->clear_trajectory_seeds_x();
  for (double x : c.outputs.trajectory_seeds_x) o->add_trajectory_seeds_x(x);
  o->set_trajectory_height(c.outputs.trajectory_height);
  o->set_topography(c.outputs.topography);
  o->clear_topography_planes_y();
  for (double y : c.outputs.topography_planes_y) o->add_topography_planes_y(y);
  o->set_wall_profiles(c.outputs.wall_profiles);
  o->set_recirculation(c.outputs.recirculation);
  o->set_band(c.outputs.band);
  o->set_band_x_min(c.outputs.band_x_min);
  o->set_band_x_max(c.outputs.band_x_max);
  o->set_band_circulations(static_cast<uint32_t>(c.outputs.band_circulations));
  o->set_band_slab_half_width(c.outputs.band_slab_half_width);
  return e;
}

int HardwareThreads() { return GrantedCpus().cpus; }

}  // namespace dem
