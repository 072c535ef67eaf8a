#include "core/analysis/field_analysis.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace dem {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPiValue = 3.14159265358979323846;
constexpr double kDegToRad = kPiValue / 180.0;
// Slack on weight comparisons: the eight trilinear weights sum to 1 only up to rounding.
constexpr double kWeightSlack = 1e-9;

const Eigen::Vector3d kNaNVector = Eigen::Vector3d::Constant(kNaN);

// Poleward sign of a start point: towards the nearer pole, +x at the equator itself.
double PolewardSign(double x) { return x < 0.0 ? -1.0 : 1.0; }

// Number of scan points from `top` down to `bottom` with the given step (inclusive of both ends
// when the step divides the range).
int ScanCount(double top, double bottom, double step) {
  if (!(step > 0.0) || !(top >= bottom)) return 0;
  return static_cast<int>(std::floor((top - bottom) / step + 1e-9)) + 1;
}

struct LineFit {
  double intercept = kNaN, slope = kNaN, rms = kNaN;
  int points = 0;
};

// Least-squares line through (u, v); NaN unless two distinct abscissae.
LineFit FitLine(const std::vector<double>& u, const std::vector<double>& v) {
  LineFit f;
  const int n = static_cast<int>(u.size());
  f.points = n;
  if (n < 2) return f;
  double mu = 0, mv = 0;
  for (int i = 0; i < n; ++i) {
    mu += u[i];
    mv += v[i];
  }
  mu /= n;
  mv /= n;
  // Centred sums: better conditioned than the raw normal equations for small offsets.
  double suu = 0, suv = 0;
  for (int i = 0; i < n; ++i) {
    suu += (u[i] - mu) * (u[i] - mu);
    suv += (u[i] - mu) * (v[i] - mv);
  }
  if (!(suu > 0.0)) return f;
  f.slope = suv / suu;
  f.intercept = mv - f.slope * mu;
  double ss = 0;
  for (int i = 0; i < n; ++i) {
    const double r = v[i] - (f.intercept + f.slope * u[i]);
    ss += r * r;
  }
  f.rms = std::sqrt(ss / n);
  return f;
}

size_t CellCount(const MeanFields& f) {
  return static_cast<size_t>(std::max(f.nx, 0)) * std::max(f.ny, 0) * std::max(f.nz, 0);
}

double GridTopZ(const MeanFields& f) { return f.origin[2] + (f.nz - 1) * f.spacing; }

}  // namespace

// ---------------------------------------------------------------------------------------------
// Interpolation

MeanFieldSampler::MeanFieldSampler(const MeanFields& fields, SamplingOptions options)
    : fields_(fields), options_(options) {
  const size_t cells = CellCount(fields);
  well_formed_ = fields.nx > 0 && fields.ny > 0 && fields.nz > 0 && fields.spacing > 0.0 &&
                 std::isfinite(fields.spacing) && fields.velocity.size() == 3 * cells &&
                 fields.compacity.size() == cells &&
                 (fields.samples.empty() || fields.samples.size() == cells) &&
                 (fields.valid.empty() || fields.valid.size() == cells);
}

Eigen::Vector3d MeanFieldSampler::Node(int ix, int iy, int iz) const {
  const double h = fields_.spacing;
  return {fields_.origin[0] + ix * h, fields_.origin[1] + iy * h, fields_.origin[2] + iz * h};
}

bool MeanFieldSampler::CompacityUsable(size_t k) const {
  return fields_.valid.empty() || fields_.valid[k] != 0;
}

bool MeanFieldSampler::VelocityUsable(size_t k) const {
  if (!options_.velocity_in_partial_cells && !fields_.valid.empty() && fields_.valid[k] == 0)
    return false;
  return fields_.samples.empty() || fields_.samples[k] >= options_.min_samples;
}

template <class Usable, class Accumulate>
double MeanFieldSampler::Blend(const Eigen::Vector3d& p, Usable usable,
                               Accumulate accumulate) const {
  if (!well_formed_ || !p.allFinite()) return 0.0;
  const int n[3] = {fields_.nx, fields_.ny, fields_.nz};
  int i0[3];
  double frac[3];
  for (int a = 0; a < 3; ++a) {
    const double g = (p[a] - fields_.origin[a]) / fields_.spacing;
    // Off the grid by more than a cell: no corner can be in range (also keeps the int cast sane).
    if (g < -1.0 || g > n[a]) return 0.0;
    i0[a] = static_cast<int>(std::floor(g));
    frac[a] = g - i0[a];
  }
  double weight = 0.0;
  for (int c = 0; c < 8; ++c) {
    int idx[3];
    double w = 1.0;
    for (int a = 0; a < 3; ++a) {
      const int bit = (c >> a) & 1;
      idx[a] = i0[a] + bit;
      w *= bit ? frac[a] : 1.0 - frac[a];
    }
    if (w <= 0.0) continue;  // a corner with no weight must not veto a point on a node
    bool in_range = true;
    for (int a = 0; a < 3; ++a) in_range = in_range && idx[a] >= 0 && idx[a] < n[a];
    if (!in_range) continue;
    const size_t k = (static_cast<size_t>(idx[2]) * fields_.ny + idx[1]) * fields_.nx + idx[0];
    if (!usable(k)) continue;
    accumulate(k, w);
    weight += w;
  }
  return weight;
}

double MeanFieldSampler::Compacity(const Eigen::Vector3d& p) const {
  double sum = 0.0;
  const double w = Blend(
      p, [this](size_t k) { return CompacityUsable(k); },
      [&](size_t k, double wk) { sum += wk * fields_.compacity[k]; });
  if (!(w > 0.0) || w < options_.min_weight - kWeightSlack) return kNaN;
  return sum / w;
}

Eigen::Vector3d MeanFieldSampler::Velocity(const Eigen::Vector3d& p) const {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  const double w = Blend(
      p, [this](size_t k) { return VelocityUsable(k); },
      [&](size_t k, double wk) {
        for (int a = 0; a < 3; ++a) sum[a] += wk * fields_.velocity[3 * k + a];
      });
  if (!(w > 0.0) || w < options_.min_weight - kWeightSlack) return kNaNVector;
  return sum / w;
}

Eigen::Vector3d StreamwiseDirection(double angle_deg) {
  const double b = angle_deg * kDegToRad;
  return {0.0, -std::cos(b), -std::sin(b)};
}

Eigen::Vector3d SurfaceNormal(double angle_deg) {
  const double b = angle_deg * kDegToRad;
  return {0.0, -std::sin(b), std::cos(b)};
}

// ---------------------------------------------------------------------------------------------
// Free surface and angle of repose

double FreeSurfaceHeight(const MeanFieldSampler& sampler, double x, double y,
                         const SurfaceOptions& options) {
  if (!sampler.well_formed()) return kNaN;
  const MeanFields& f = sampler.fields();
  const double step = options.scan_step_cells * f.spacing;
  const double top = GridTopZ(f), bottom = f.origin[2];
  const int count = ScanCount(top, bottom, step);
  double prev_z = kNaN, prev_c = kNaN;  // the previous scan point, NaN if undefined
  bool seen_defined = false;
  for (int i = 0; i < count; ++i) {
    const double z = top - i * step;
    const double c = sampler.Compacity({x, y, z});
    if (std::isnan(c)) {
      prev_c = kNaN;
      continue;
    }
    if (c >= options.level) {
      // The first dense point: a crossing only if the point just above was defined and dilute.
      if (!seen_defined || std::isnan(prev_c)) return kNaN;
      const double t = (prev_c - options.level) / (prev_c - c);  // prev_c < level <= c
      return prev_z + t * (z - prev_z);
    }
    seen_defined = true;
    prev_z = z;
    prev_c = c;
  }
  return kNaN;
}

SurfaceProfile FreeSurfaceProfile(const MeanFieldSampler& sampler, PlaneAxis axis, double plane_m,
                                  const SurfaceOptions& options) {
  SurfaceProfile out;
  out.axis = axis;
  out.plane_m = plane_m;
  if (!sampler.well_formed()) return out;
  const MeanFields& f = sampler.fields();
  // Plane x = const: columns along y; plane y = const: columns along x.
  const int a = axis == PlaneAxis::kX ? 1 : 0;
  const int n = a == 1 ? f.ny : f.nx;
  out.coordinate_m.reserve(n);
  out.z_m.reserve(n);
  for (int i = 0; i < n; ++i) {
    const double s = f.origin[a] + i * f.spacing;
    const double x = axis == PlaneAxis::kX ? plane_m : s;
    const double y = axis == PlaneAxis::kX ? s : plane_m;
    out.coordinate_m.push_back(s);
    out.z_m.push_back(FreeSurfaceHeight(sampler, x, y, options));
  }
  return out;
}

AngleOfRepose ComputeAngleOfRepose(const MeanFields& fields, double tumbler_radius,
                                   const AngleOfReposeOptions& options) {
  AngleOfRepose out;
  const MeanFieldSampler sampler(fields, options.surface.sampling);
  out.profile = FreeSurfaceProfile(sampler, PlaneAxis::kX, options.plane_x_m, options.surface);
  const double section2 = tumbler_radius * tumbler_radius - options.plane_x_m * options.plane_x_m;
  if (!(section2 > 0.0)) return out;
  const double half_width = options.fit_fraction * std::sqrt(section2);
  std::vector<double> ys, zs;
  for (size_t i = 0; i < out.profile.z_m.size(); ++i) {
    const double y = out.profile.coordinate_m[i], z = out.profile.z_m[i];
    if (std::abs(y) <= half_width + 1e-12 && std::isfinite(z)) {
      ys.push_back(y);
      zs.push_back(z);
    }
  }
  out.fit_points = static_cast<int>(ys.size());
  if (out.fit_points < 3) return out;
  const LineFit fit = FitLine(ys, zs);
  if (!std::isfinite(fit.slope)) return out;
  out.angle_deg = std::atan(fit.slope) / kDegToRad;
  out.z0_m = fit.intercept;
  out.rms_residual_m = fit.rms;
  return out;
}

// ---------------------------------------------------------------------------------------------
// Flowing-layer topography

double LowerBoundaryHeight(const MeanFieldSampler& velocity_sampler, double x, double y,
                           double z_surface, const FlowingLayerOptions& options) {
  if (!velocity_sampler.well_formed() || !std::isfinite(z_surface)) return kNaN;
  const MeanFields& f = velocity_sampler.fields();
  const double step = options.surface.scan_step_cells * f.spacing;
  const double onset = options.onset_depth_cells * f.spacing;
  const int count = ScanCount(z_surface, f.origin[2], step);
  bool in_layer = false;
  double prev_z = kNaN, prev_v = kNaN;
  for (int i = 0; i < count; ++i) {
    const double z = z_surface - i * step;
    const double v = velocity_sampler.Velocity({x, y, z})[1];
    if (std::isnan(v)) {
      if (in_layer) return kNaN;  // a gap inside the layer: the change cannot be located
    } else if (v < 0.0) {
      in_layer = true;
    } else if (in_layer) {
      const double t = prev_v / (prev_v - v);  // prev_v < 0 <= v
      return prev_z + t * (z - prev_z);
    }
    if (!in_layer && z_surface - z > onset + 1e-12) return kNaN;
    prev_z = z;
    prev_v = v;
  }
  return kNaN;
}

FlowingLayer ComputeFlowingLayer(const MeanFields& fields, const FlowingLayerOptions& options) {
  FlowingLayer out;
  const MeanFieldSampler compacity(fields, options.surface.sampling);
  const MeanFieldSampler velocity(fields, options.velocity_sampling);
  if (!compacity.well_formed()) return out;
  for (double plane_y : options.planes_y_m) {
    Topography t;
    t.plane_y_m = plane_y;
    for (int ix = 0; ix < fields.nx; ++ix) {
      const double x = fields.origin[0] + ix * fields.spacing;
      const double zs = FreeSurfaceHeight(compacity, x, plane_y, options.surface);
      t.x_m.push_back(x);
      t.surface_z_m.push_back(zs);
      t.lower_z_m.push_back(LowerBoundaryHeight(velocity, x, plane_y, zs, options));
    }
    out.planes.push_back(std::move(t));
  }
  out.centre_surface_z_m = FreeSurfaceHeight(compacity, 0.0, 0.0, options.surface);
  out.centre_lower_z_m = LowerBoundaryHeight(velocity, 0.0, 0.0, out.centre_surface_z_m, options);
  out.centre_thickness_m = out.centre_surface_z_m - out.centre_lower_z_m;
  return out;
}

// ---------------------------------------------------------------------------------------------
// Mean trajectories

Trajectory IntegrateTrajectory(const MeanFields& fields, const Eigen::Vector3d& start,
                               const TrajectoryOptions& options) {
  Trajectory out;
  out.start = start;
  out.path.push_back(start);
  out.time_s.push_back(0.0);
  const MeanFieldSampler sampler(fields, options.sampling);
  if (!sampler.well_formed()) return out;
  const double step_length = options.step_cells * fields.spacing;
  Eigen::Vector3d p = start;
  double t = 0.0;
  // One circulation: the path goes up with the bed, crosses y = 0 towards -y in the flowing layer,
  // and ends when it crosses y = 0 again towards +y below the axis. Requiring the -y crossing first
  // keeps a start exactly on y = 0 (or noise there) from ending the path at once.
  bool crossed_downstream = false;
  out.end = TrajectoryEnd::kMaxSteps;
  for (int64_t step = 0; step < options.max_steps; ++step) {
    if (t >= options.max_time_s) {
      out.end = TrajectoryEnd::kMaxTime;
      break;
    }
    const Eigen::Vector3d k1 = sampler.Velocity(p);
    if (!k1.allFinite()) {
      out.end = TrajectoryEnd::kLeftField;
      break;
    }
    const double speed = k1.norm();
    double dt = speed > 0.0 ? step_length / speed : options.max_dt_s;
    dt = std::min({dt, options.max_dt_s, options.max_time_s - t});
    const Eigen::Vector3d k2 = sampler.Velocity(p + 0.5 * dt * k1);
    if (!k2.allFinite()) {
      out.end = TrajectoryEnd::kLeftField;
      break;
    }
    const Eigen::Vector3d next = p + dt * k2;
    if (p.y() > 0.0 && next.y() <= 0.0) crossed_downstream = true;
    if (crossed_downstream && p.y() < 0.0 && next.y() >= 0.0) {
      const double s = p.y() / (p.y() - next.y());
      const Eigen::Vector3d cross = p + s * (next - p);
      if (cross.z() < 0.0) {
        out.path.push_back(cross);
        out.time_s.push_back(t + s * dt);
        out.end = TrajectoryEnd::kCirculated;
        break;
      }
    }
    p = next;
    t += dt;
    out.path.push_back(p);
    out.time_s.push_back(t);
  }
  if (!out.circulated()) return out;
  const double sign = PolewardSign(start.x());
  double excursion = 0.0;
  for (const Eigen::Vector3d& q : out.path)
    if (std::abs(q.x() - start.x()) > std::abs(excursion)) excursion = q.x() - start.x();
  const Eigen::Vector3d& end = out.path.back();
  out.circulation_time_s = out.time_s.back();
  out.displacement_m = sign * excursion;
  out.drift_m = sign * (end.x() - start.x());
  out.closure_m = std::hypot(end.y() - start.y(), end.z() - start.z());
  return out;
}

std::vector<Eigen::Vector3d> TrajectorySeeds(const std::vector<double>& x_m, double tumbler_radius,
                                             double height_above_wall_m) {
  std::vector<Eigen::Vector3d> seeds;
  const double r = tumbler_radius - height_above_wall_m;
  for (double x : x_m) {
    if (!(std::abs(x) < r)) continue;
    seeds.emplace_back(x, 0.0, -std::sqrt(r * r - x * x));
  }
  return seeds;
}

// ---------------------------------------------------------------------------------------------
// Surface speed and streamwise profile

SurfaceSpeed ComputeSurfaceSpeed(const MeanFields& fields, double angle_deg,
                                 const SurfaceSpeedOptions& options) {
  SurfaceSpeed out;
  const MeanFieldSampler compacity(fields, options.surface.sampling);
  const MeanFieldSampler velocity(fields, options.velocity_sampling);
  if (!compacity.well_formed()) return out;
  const Eigen::Vector3d e_s = StreamwiseDirection(angle_deg);
  const int k = std::max(options.patch_half_cells, 0);
  double speed = 0.0, streamwise = 0.0;
  for (int i = -k; i <= k; ++i)
    for (int j = -k; j <= k; ++j) {
      const double x = i * fields.spacing, y = j * fields.spacing;
      const double zs = FreeSurfaceHeight(compacity, x, y, options.surface);
      if (std::isnan(zs)) continue;
      const Eigen::Vector3d v = velocity.Velocity({x, y, zs - options.depth_m});
      if (!v.allFinite()) continue;
      speed += v.norm();
      streamwise += v.dot(e_s);
      ++out.columns;
    }
  if (out.columns == 0) return out;
  out.speed_m_s = speed / out.columns;
  out.streamwise_m_s = streamwise / out.columns;  // NaN when angle_deg is
  return out;
}

StreamwiseProfile ComputeStreamwiseProfile(const MeanFields& fields, double angle_deg,
                                           const StreamwiseProfileOptions& options) {
  StreamwiseProfile out;
  out.plane_y_m = options.plane_y_m;
  out.depth_m = options.depth_m;
  out.angle_deg = angle_deg;
  const MeanFieldSampler compacity(fields, options.surface.sampling);
  const MeanFieldSampler velocity(fields, options.velocity_sampling);
  if (!compacity.well_formed()) return out;
  const Eigen::Vector3d e_s = StreamwiseDirection(angle_deg);
  for (int ix = 0; ix < fields.nx; ++ix) {
    const double x = fields.origin[0] + ix * fields.spacing;
    const double zs = FreeSurfaceHeight(compacity, x, options.plane_y_m, options.surface);
    const double z = zs - options.depth_m;
    const Eigen::Vector3d v =
        std::isnan(zs) ? kNaNVector : velocity.Velocity({x, options.plane_y_m, z});
    out.x_m.push_back(x);
    out.z_m.push_back(z);
    out.velocity_m_s.push_back(v);
    out.streamwise_m_s.push_back(v.allFinite() ? v.dot(e_s) : kNaN);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Near-wall profiles and slip

WallLine MakeWallLine(double tumbler_radius, const SurfacePlane& surface, double angle_deg,
                      const WallLineOptions& options) {
  WallLine line;
  const double wall = options.wall_radius_m > 0.0 ? options.wall_radius_m : tumbler_radius;
  if (!std::isfinite(surface.angle_deg) || !std::isfinite(surface.z0_m) ||
      !std::isfinite(angle_deg) || !(wall > 0.0))
    return line;
  const Eigen::Vector3d n = SurfaceNormal(surface.angle_deg);
  const Eigen::Vector3d e_s = StreamwiseDirection(surface.angle_deg);
  const Eigen::Vector3d e_x = Eigen::Vector3d::UnitX();
  // The measuring plane n . p = c: the surface plane through (0, 0, z0) lowered by depth.
  const double c = surface.z0_m * std::cos(surface.angle_deg * kDegToRad) - options.depth_m;
  const double r2 = wall * wall - c * c;
  if (!(r2 > 0.0)) return line;
  const double r = std::sqrt(r2);
  const double side = options.pole_side < 0.0 ? -1.0 : 1.0;
  const double phi = angle_deg * kDegToRad;
  // Outward radius: poleward axial at phi = 0, tilted downstream for phi > 0.
  const Eigen::Vector3d u = side * std::cos(phi) * e_x + std::sin(phi) * e_s;
  line.circle_radius_m = r;
  line.wall_point = c * n + r * u;
  line.inward = -u;
  line.tangent = std::cos(phi) * e_s - side * std::sin(phi) * e_x;  // along the wall, downstream
  return line;
}

SlipFit SlipByExtrapolation(const std::vector<double>& distance_m, const std::vector<double>& v_m_s,
                            double fit_extent_m) {
  SlipFit out;
  const size_t n = std::min(distance_m.size(), v_m_s.size());
  double first = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < n; ++i)
    if (std::isfinite(distance_m[i]) && std::isfinite(v_m_s[i]))
      first = std::min(first, distance_m[i]);
  if (!std::isfinite(first)) return out;
  std::vector<double> u, v;
  for (size_t i = 0; i < n; ++i)
    if (std::isfinite(distance_m[i]) && std::isfinite(v_m_s[i]) &&
        distance_m[i] <= first + fit_extent_m + 1e-12) {
      u.push_back(distance_m[i]);
      v.push_back(v_m_s[i]);
    }
  const LineFit fit = FitLine(u, v);
  out.points = fit.points;
  out.slip_m_s = fit.intercept;
  out.shear_1_s = fit.slope;
  return out;
}

WallProfile ComputeWallProfile(const MeanFields& fields, double tumbler_radius,
                               const SurfacePlane& surface, double angle_deg,
                               const WallProfileOptions& options) {
  WallProfile out;
  out.angle_deg = angle_deg;
  out.line = MakeWallLine(tumbler_radius, surface, angle_deg, options.line);
  const MeanFieldSampler velocity(fields, options.velocity_sampling);
  if (!velocity.well_formed() || !out.line.wall_point.allFinite()) return out;
  const double step = options.step_cells * fields.spacing;
  const int count = ScanCount(options.max_distance_m, 0.0, step);
  for (int i = 0; i < count; ++i) {
    const double xw = i * step;
    const Eigen::Vector3d v = velocity.Velocity(out.line.wall_point + xw * out.line.inward);
    out.distance_m.push_back(xw);
    out.velocity_m_s.push_back(v.allFinite() ? v.dot(out.line.tangent) : kNaN);
  }
  out.slip = SlipByExtrapolation(out.distance_m, out.velocity_m_s,
                                 options.fit_extent_cells * fields.spacing);
  return out;
}

WallProfiles ComputeWallProfiles(const MeanFields& fields, double tumbler_radius,
                                 const SurfacePlane& surface, const WallLineAngles& angles,
                                 const WallProfileOptions& options) {
  return {ComputeWallProfile(fields, tumbler_radius, surface, angles.a_deg, options),
          ComputeWallProfile(fields, tumbler_radius, surface, angles.b_deg, options),
          ComputeWallProfile(fields, tumbler_radius, surface, angles.c_deg, options)};
}

ParticleSlip SlipFromParticles(const std::vector<double>& position,
                               const std::vector<double>& velocity,
                               const std::vector<double>& radius, double tumbler_radius,
                               const SurfacePlane& surface, double angle_deg,
                               const ParticleSlipOptions& options) {
  ParticleSlip out;
  // The line's geometry at the free surface itself (depth 0): its tangent and in-plane axes do not
  // depend on the depth, and the band below the surface is selected separately.
  WallLineOptions line_options = options.line;
  line_options.depth_m = 0.0;
  const WallLine line = MakeWallLine(tumbler_radius, surface, angle_deg, line_options);
  if (!line.wall_point.allFinite()) return out;
  const double wall =
      options.line.wall_radius_m > 0.0 ? options.line.wall_radius_m : tumbler_radius;
  const Eigen::Vector3d n = SurfaceNormal(surface.angle_deg);
  const double c_surface = surface.z0_m * std::cos(surface.angle_deg * kDegToRad);
  const size_t count = std::min({position.size() / 3, velocity.size() / 3, radius.size()});
  double sum = 0.0;
  for (size_t i = 0; i < count; ++i) {
    const Eigen::Vector3d p(position[3 * i], position[3 * i + 1], position[3 * i + 2]);
    if (wall - p.norm() > options.wall_distance_radii * radius[i]) continue;
    const double depth = c_surface - n.dot(p);
    if (depth < 0.0 || depth > options.surface_band_m) continue;
    // In-plane coordinates about the circle's centre (c n is orthogonal to inward and tangent).
    if (p.dot(-line.inward) <= 0.0) continue;  // the other end of the diameter
    if (std::abs(p.dot(line.tangent)) > options.lateral_half_width_m) continue;
    const Eigen::Vector3d v(velocity[3 * i], velocity[3 * i + 1], velocity[3 * i + 2]);
    sum += v.dot(line.tangent);
    ++out.count;
  }
  if (out.count > 0) out.slip_m_s = sum / static_cast<double>(out.count);
  return out;
}

}  // namespace dem
