// Analysis of time-averaged mean fields (an analyzer: reads MeanFields and particle arrays only).
// Everything the paper derives from the mean velocity and compacity fields: the free surface and
// the dynamic angle of repose, the flowing-layer topography, mean trajectories with their
// displacement and drift, the surface speed, the streamwise profile, near-wall velocity profiles at
// lines a, b, c and the slip velocity (SPEC "Observables", D'Ortona et al. section III).
//
// Frame (SPEC "Geometry and frame"): sphere of radius R centred at the origin, rotation about +x
// with angular velocity omega x-hat (solid body v = omega (0, -z, y)), gravity -z; the free surface
// is higher at y > 0 (upstream) and flows towards y < 0 (downstream); x = 0 is the equator.
// Units are SI throughout (m, s, m/s); angles are degrees where the name says so. A result that
// cannot be determined (no surface in a column, a trajectory that leaves the sampled region, too
// few points for a fit) is NaN, never a made-up number.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/analysis/mean_fields.h"

namespace dem {

// ---------------------------------------------------------------------------------------------
// Interpolation

// Which cells may contribute to an interpolated value. Compacity uses the valid cells (fully inside
// the sphere; a cell cut by the wall has its compacity diluted by the volume outside), including
// empty ones, whose 0 is a measurement. Velocity uses valid cells with at least min_samples
// contributions (an empty cell has no velocity), or also the cells cut by the wall when
// velocity_in_partial_cells (their mass-weighted mean is unbiased, only its location is).
struct SamplingOptions {
  int64_t min_samples = 1;
  bool velocity_in_partial_cells = false;
  // The value is defined when the usable corners carry at least this fraction of the trilinear
  // weight; the missing weight is redistributed (renormalised). 1 requires all eight corners, as
  // the paper's "only cubes completely inside the sphere are used".
  double min_weight = 0.5;
};

// Trilinear interpolation between cell centres (node (ix,iy,iz) at origin + spacing * (ix,iy,iz)).
// Keeps a reference to `fields`, which must outlive it. An empty `valid` means every cell is valid,
// an empty `samples` every cell sampled.
class MeanFieldSampler {
 public:
  explicit MeanFieldSampler(const MeanFields& fields, SamplingOptions options = {});

  // Array sizes agree with nx, ny, nz and spacing > 0; otherwise every query returns NaN.
  bool well_formed() const { return well_formed_; }
  const MeanFields& fields() const { return fields_; }
  const SamplingOptions& options() const { return options_; }
  double spacing() const { return fields_.spacing; }
  Eigen::Vector3d Node(int ix, int iy, int iz) const;

  double Compacity(const Eigen::Vector3d& p) const;          // NaN where undefined
  Eigen::Vector3d Velocity(const Eigen::Vector3d& p) const;  // m/s; all NaN where undefined

 private:
  bool CompacityUsable(size_t k) const;
  bool VelocityUsable(size_t k) const;
  // Weighted sum over the usable corners of p; returns the usable weight (0 when p is off-grid).
  template <class Usable, class Accumulate>
  double Blend(const Eigen::Vector3d& p, Usable usable, Accumulate accumulate) const;

  const MeanFields& fields_;
  SamplingOptions options_;
  bool well_formed_ = false;
};

// Unit vectors of a free surface at angle of repose beta (degrees, higher at y > 0): the streamwise
// (downhill, normal to the axis) direction (0, -cos b, -sin b) and the upward normal
// (0, -sin b, cos b).
Eigen::Vector3d StreamwiseDirection(double angle_deg);
Eigen::Vector3d SurfaceNormal(double angle_deg);

// ---------------------------------------------------------------------------------------------
// Free surface and angle of repose

struct SurfaceOptions {
  double level = 0.3;             // iso-compacity of the free surface (paper: 0.3)
  double scan_step_cells = 0.25;  // step of the downward scan, in cells; 1/n keeps the grid nodes
  SamplingOptions sampling;       // compacity: valid cells, at least half the weight
};

// Height (m) of the upper `level` crossing in the vertical column through (x, y): scanning down
// from the top of the grid, the first place where compacity goes from below `level` to at least
// `level`, linearly interpolated between scan points (exact for the trilinear field when the step
// divides a cell). NaN when the column has no such crossing, or when its first defined point is
// already at or above the level (the surface hides against the wall, unresolved).
double FreeSurfaceHeight(const MeanFieldSampler& sampler, double x, double y,
                         const SurfaceOptions& options = {});

enum class PlaneAxis { kX, kY };  // plane x = value (profile z over y) or y = value (z over x)

// z over the in-plane horizontal coordinate, one entry per grid column (the cell centres along that
// axis), NaN where FreeSurfaceHeight is.
struct SurfaceProfile {
  PlaneAxis axis = PlaneAxis::kX;
  double plane_m = 0.0;
  std::vector<double> coordinate_m;  // y for a plane x = const, x for a plane y = const
  std::vector<double> z_m;
};
SurfaceProfile FreeSurfaceProfile(const MeanFieldSampler& sampler, PlaneAxis axis, double plane_m,
                                  const SurfaceOptions& options = {});

struct AngleOfReposeOptions {
  double plane_x_m = 0.0;  // the equator
  // Fit the columns with |y| <= fit_fraction * sqrt(R^2 - plane_x^2): the central part, away from
  // the wall where the surface curves and a monolayer may cling (paper Fig. "angle").
  double fit_fraction = 0.6;
  SurfaceOptions surface;
};

// Least-squares line z = z0 + tan(beta) y through the surface profile of the plane x = plane_x.
struct AngleOfRepose {
  double angle_deg = 0.0 / 0.0;       // beta, positive when the surface is higher at y > 0
  double z0_m = 0.0 / 0.0;            // fitted surface height at y = 0
  double rms_residual_m = 0.0 / 0.0;  // scatter of the profile about the line (flatness)
  int fit_points = 0;                 // NaN results unless >= 3
  SurfaceProfile profile;             // the whole profile, including the unfitted ends
};
AngleOfRepose ComputeAngleOfRepose(const MeanFields& fields, double tumbler_radius,
                                   const AngleOfReposeOptions& options = {});

// The mean free surface as a plane (from ComputeAngleOfRepose): z = z0 + tan(angle) y, taken as
// independent of x. Its normal offset from the origin is z0 cos(angle).
struct SurfacePlane {
  double angle_deg = 0.0 / 0.0;
  double z0_m = 0.0 / 0.0;
};
inline SurfacePlane PlaneOf(const AngleOfRepose& a) { return {a.angle_deg, a.z0_m}; }

// ---------------------------------------------------------------------------------------------
// Flowing-layer topography

struct FlowingLayerOptions {
  std::vector<double> planes_y_m = {0.035, 0.0, -0.035};  // top, middle, bottom of the flow
  SurfaceOptions surface;
  SamplingOptions velocity_sampling;  // velocity: valid sampled cells, at least half the weight
  // The layer must start (v_y < 0) within this depth below the free surface, so that a column whose
  // top still rises with the bed does not pick up a deeper, unrelated sign change.
  double onset_depth_cells = 1.0;
};

// Lower boundary of the flowing layer in the column (x, y): scanning down from z_surface, the first
// change of v_y from negative (flowing downstream) to >= 0 (the bed rising with the tumbler),
// linearly interpolated. NaN when z_surface is NaN, v_y never turns negative within the onset
// depth, the velocity is undefined before the change, or no change is found.
double LowerBoundaryHeight(const MeanFieldSampler& velocity_sampler, double x, double y,
                           double z_surface, const FlowingLayerOptions& options = {});

struct Topography {
  double plane_y_m = 0.0;
  std::vector<double> x_m;          // grid columns (cell centres along x)
  std::vector<double> surface_z_m;  // upper iso-compacity contour, NaN where undefined
  std::vector<double> lower_z_m;    // v_y = 0, NaN where undefined
};

struct FlowingLayer {
  std::vector<Topography> planes;         // in the order of options.planes_y_m
  double centre_surface_z_m = 0.0 / 0.0;  // column x = 0, y = 0
  double centre_lower_z_m = 0.0 / 0.0;
  double centre_thickness_m = 0.0 / 0.0;  // vertical: surface - lower boundary
};
FlowingLayer ComputeFlowingLayer(const MeanFields& fields, const FlowingLayerOptions& options = {});

// ---------------------------------------------------------------------------------------------
// Mean trajectories

struct TrajectoryOptions {
  double step_cells = 0.1;  // each RK2 step moves about this fraction of a cell
  double max_dt_s = 0.05;   // step cap where the mean flow is slow
  int64_t max_steps = 2000000;
  double max_time_s = 1000.0;
  // Seeds sit a few mm from the wall, inside cells the wall cuts: accept those cells' velocity and
  // any stencil with a usable corner, else the path could not start.
  SamplingOptions sampling{.min_samples = 1, .velocity_in_partial_cells = true, .min_weight = 0.01};
};

enum class TrajectoryEnd {
  kCirculated,  // crossed y = 0 below the axis (z < 0) towards +y, after crossing it towards -y
  kLeftField,   // the velocity became undefined (outside the sampled region)
  kMaxSteps,
  kMaxTime,
};

struct Trajectory {
  Eigen::Vector3d start = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> path;  // m; start first, the interpolated crossing of y = 0 last
  std::vector<double> time_s;         // per path point, from 0
  TrajectoryEnd end = TrajectoryEnd::kLeftField;
  // One circulation (kCirculated only; NaN otherwise). Poleward-positive: multiplied by
  // sign(start x), +1 at the equator.
  double circulation_time_s = 0.0 / 0.0;
  double displacement_m = 0.0 / 0.0;  // the axial excursion x - x_start of largest magnitude
  double drift_m = 0.0 / 0.0;         // x_end - x_start
  double closure_m = 0.0 / 0.0;       // |end - start| in the y-z plane: how far from closed
  bool circulated() const { return end == TrajectoryEnd::kCirculated; }
};

// Integrates dx/dt = v(x) through the mean velocity field with the explicit midpoint rule (RK2)
// from `start` for one circulation. The step is step_cells * spacing / |v|, capped at max_dt_s.
Trajectory IntegrateTrajectory(const MeanFields& fields, const Eigen::Vector3d& start,
                               const TrajectoryOptions& options = {});

// Seed points in the fixed bed below the axis at y = 0, at distance `height_above_wall_m` from the
// wall measured along the wall normal (the sphere's radius): (x, 0, -sqrt((R - h)^2 - x^2)).
// Skips an x with |x| >= R - h (no such point).
std::vector<Eigen::Vector3d> TrajectorySeeds(const std::vector<double>& x_m, double tumbler_radius,
                                             double height_above_wall_m = 0.002);

// ---------------------------------------------------------------------------------------------
// Surface speed and streamwise profile

struct SurfaceSpeedOptions {
  double depth_m = 0.002;    // below the local free surface, vertically
  int patch_half_cells = 1;  // columns x, y in {-k..k} * spacing around the centre
  SurfaceOptions surface;
  SamplingOptions velocity_sampling;
};

struct SurfaceSpeed {
  double speed_m_s = 0.0 / 0.0;       // mean |v| over the patch
  double streamwise_m_s = 0.0 / 0.0;  // mean v . StreamwiseDirection(angle); NaN if angle is NaN
  int columns = 0;                    // columns with a surface and a defined velocity
};
// Mean speed in the top of the flow around x = 0, y = 0 (the running value of the WatchJob frames).
SurfaceSpeed ComputeSurfaceSpeed(const MeanFields& fields, double angle_deg,
                                 const SurfaceSpeedOptions& options = {});

struct StreamwiseProfileOptions {
  double plane_y_m = 0.0;  // mid-length of the flowing layer
  double depth_m = 0.002;  // below the local free surface of each column, vertically
  SurfaceOptions surface;
  SamplingOptions velocity_sampling;
};

// Streamwise velocity (normal to the axis, in the surface plane: v . StreamwiseDirection(angle),
// positive downhill) versus x, 2 mm below the free surface in the plane y = 0 (paper Fig.
// "meanprofile"). One entry per grid column; NaN where the surface or the velocity is undefined.
struct StreamwiseProfile {
  double plane_y_m = 0.0, depth_m = 0.0, angle_deg = 0.0 / 0.0;
  std::vector<double> x_m;
  std::vector<double> z_m;  // where the velocity was taken
  std::vector<double> streamwise_m_s;
  std::vector<Eigen::Vector3d> velocity_m_s;
};
StreamwiseProfile ComputeStreamwiseProfile(const MeanFields& fields, double angle_deg,
                                           const StreamwiseProfileOptions& options = {});

// ---------------------------------------------------------------------------------------------
// Near-wall profiles at lines a, b, c and the slip velocity
//
// Reading of the paper's Fig. "diagparois" (not reproduced in the text): the measuring plane is
// parallel to the mean free surface, `depth_m` below it along its normal; it cuts the sphere in a
// circle. Lines a, b, c are radii of that circle, running from the wall inwards, on one pole's side
// of the equator. A line is given by its angle phi, at the circle's centre, from the poleward axial
// direction, positive towards downstream: b (phi = 0) at mid-length of the flow, where the wall is
// parallel to the mean flow; a (phi < 0) upstream, where particles leave the wall; c (phi > 0)
// downstream, where they run into it. Defaults +-45 degrees place a and c at +-0.71 of the circle's
// radius along the stream from its centre; for R = 0.07 m, beta = 28 deg, z0 = -0.02 m their wall
// points lie at y = +0.051 and -0.033 m (c next to the downstream plane y = -0.035 m), b at
// +0.009 m. The velocity v_f is the in-plane component perpendicular to the line, positive
// downstream.

struct WallLineAngles {
  double a_deg = -45.0, b_deg = 0.0, c_deg = 45.0;
};

struct WallLine {
  Eigen::Vector3d wall_point = Eigen::Vector3d::Constant(0.0 / 0.0);  // on the wall circle, m
  Eigen::Vector3d inward = Eigen::Vector3d::Constant(0.0 / 0.0);      // unit, along the line
  Eigen::Vector3d tangent = Eigen::Vector3d::Constant(0.0 / 0.0);     // unit, in-plane, downstream
  double circle_radius_m = 0.0 / 0.0;
};

struct WallLineOptions {
  double depth_m = 0.002;      // below the free-surface plane, along its normal
  double pole_side = -1.0;     // -1: the x < 0 half (where the paper's trajectories start), +1
  double wall_radius_m = 0.0;  // where the wall is; 0 means the tumbler radius
};

// The line at angle phi; NaN members when the plane misses the sphere or the surface is NaN.
WallLine MakeWallLine(double tumbler_radius, const SurfacePlane& surface, double angle_deg,
                      const WallLineOptions& options = {});

struct WallProfileOptions {
  WallLineOptions line;
  double max_distance_m = 0.03;  // profile from the wall to this in-plane distance
  double step_cells = 0.25;
  double fit_extent_cells = 2.0;  // slip fit over the first defined points within this range
  SamplingOptions velocity_sampling{.min_weight = 1.0};  // whole cubes only, as the paper
};

// Least-squares line v = slip + shear * x_w over the finite points with
// x_w <= (first finite x_w) + fit_extent_m: the near-wall end of a profile, extrapolated to
// the wall.
struct SlipFit {
  double slip_m_s = 0.0 / 0.0;   // value at x_w = 0
  double shear_1_s = 0.0 / 0.0;  // dv/dx_w
  int points = 0;                // NaN results unless >= 2 distinct distances
};
SlipFit SlipByExtrapolation(const std::vector<double>& distance_m, const std::vector<double>& v_m_s,
                            double fit_extent_m);

struct WallProfile {
  double angle_deg = 0.0 / 0.0;
  WallLine line;
  std::vector<double> distance_m;    // x_w: in-plane distance from the wall along the line
  std::vector<double> velocity_m_s;  // v_f, NaN where the velocity is undefined
  SlipFit slip;                      // linear extrapolation of v_f to x_w = 0
};
WallProfile ComputeWallProfile(const MeanFields& fields, double tumbler_radius,
                               const SurfacePlane& surface, double angle_deg,
                               const WallProfileOptions& options = {});

struct WallProfiles {
  WallProfile a, b, c;
};
WallProfiles ComputeWallProfiles(const MeanFields& fields, double tumbler_radius,
                                 const SurfacePlane& surface, const WallLineAngles& angles = {},
                                 const WallProfileOptions& options = {});

struct ParticleSlipOptions {
  WallLineOptions line;                 // pole side and wall radius (its depth_m is not used)
  double wall_distance_radii = 1.5;     // centre within this many own radii of the wall
  double surface_band_m = 0.004;        // 0 <= depth below the free-surface plane <= this
  double lateral_half_width_m = 0.005;  // in-plane distance from the line
};

struct ParticleSlip {
  double slip_m_s = 0.0 / 0.0;  // mean v . tangent of line c over the selected particles
  int64_t count = 0;
};
// The paper's second slip estimate: the mean velocity of the particles within 1.5 radii of the wall
// near the free surface at line `angle_deg`. position and velocity are flat N x 3 (m, m/s; the
// layout of RunOutput and /particles), radius N (m: half of RunOutput::diameter). Several snapshots
// may be concatenated for a time average. Bed particles only: fixed wall particles would count as
// zero slip.
ParticleSlip SlipFromParticles(const std::vector<double>& position,
                               const std::vector<double>& velocity,
                               const std::vector<double>& radius, double tumbler_radius,
                               const SurfacePlane& surface, double angle_deg,
                               const ParticleSlipOptions& options = {});

}  // namespace dem
