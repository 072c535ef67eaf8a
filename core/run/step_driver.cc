#include "core/run/step_driver.h"

#include <cmath>
#include <sstream>
#include <string>

namespace dem {
namespace {

// Farthest particle centre from the tumbler centre (the origin), m.
double MaxCentreRadius(const Particles& p) {
  double r2 = 0.0;
  for (size_t i = 0; i < p.size(); ++i) r2 = std::max(r2, p.x[i].squaredNorm());
  return std::sqrt(r2);
}

}  // namespace

Status StepDriver::CheckInterval() {
  const double ratio = world_->TakeMaxOverlapRatio();
  interval_overlap_ = std::max(interval_overlap_, ratio);
  max_overlap_ = std::max(max_overlap_, ratio);
  kinetic_energy_ = world_->KineticEnergy();
  Status s = guard_->Check(world_->particles(), ratio, kinetic_energy_, world_->step_count(),
                           world_->time());
  if (!s.ok()) return s;
  max_centre_radius_ = std::max(max_centre_radius_, MaxCentreRadius(world_->particles()));
  if (phase_ != RunPhase::kSettling)
    max_rotating_energy_ = std::max(max_rotating_energy_, kinetic_energy_);
  return Status::Ok();
}

Status StepDriver::PollStop() const {
  if (observer_ == nullptr || !observer_->StopRequested()) return Status::Ok();
  std::ostringstream m;
  m << "stopped on request at step " << world_->step_count() << " (t = " << world_->time() << " s)";
  return Cancelled(m.str());
}

Status StepDriver::Drain(int64_t steps) {
  chunk_done_ = steps;
  if (checkpoint_) checkpoint_();
  std::ostringstream m;
  m << "drained at step " << world_->step_count() << " (t = " << world_->time() << " s)";
  return Cancelled(m.str());
}

void StepDriver::Visit(Archive& ar) {
  int phase = static_cast<int>(phase_);
  ar.Field("phase", phase);
  phase_ = static_cast<RunPhase>(phase);
  ar.Field("phase_steps", taken_);
  ar.Field("chunk_steps", chunk_done_);
  ar.Field("total_steps", total_steps_);
  ar.Field("rotation_start_s", rotation_start_);
  ar.Field("kinetic_energy_J", kinetic_energy_);
  ar.Field("interval_overlap_ratio", interval_overlap_);
  ar.Field("max_overlap_ratio", max_overlap_);
  ar.Field("max_centre_radius_m", max_centre_radius_);
  ar.Field("max_rotating_energy_J", max_rotating_energy_);
  if (!ar.loading()) return;
  if (phase < static_cast<int>(RunPhase::kSettling) ||
      phase > static_cast<int>(RunPhase::kSampling))
    ar.Fail("run: phase " + std::to_string(phase) + " is not 1, 2 or 3");
  // Advance counts the phase's steps left from these (a drain at a chunk's last step saves
  // chunk_steps = kGuardInterval); out of range they overflow it.
  if (taken_ < 0 || chunk_done_ < 0 || chunk_done_ > kGuardInterval)
    ar.Fail("run: phase_steps " + std::to_string(taken_) + " or chunk_steps " +
            std::to_string(chunk_done_) + " out of range");
  ar.CheckCount("run: phase_steps", taken_);
  ar.CheckCount("run: total_steps", total_steps_);
  last_report_step_ = world_->step_count();
}

void StepDriver::Finish() {
  total_steps_ = world_->step_count();
  Report(true);
}

void StepDriver::Report(bool force) {
  if (observer_ == nullptr) return;
  const Clock::time_point now = Clock::now();
  const double since = Seconds(last_report_, now);
  if (!force && since < 1.0) return;
  RunProgress pr;
  pr.phase = phase_;
  pr.step = world_->step_count();
  pr.total_steps = total_steps_;
  pr.simulated_time_s = world_->time();
  pr.wall_time_s = Seconds(start_, now);
  pr.particle_steps_per_second = since > 0.0
                                     ? static_cast<double>(world_->particles().size()) *
                                           static_cast<double>(pr.step - last_report_step_) / since
                                     : 0.0;
  pr.kinetic_energy_j = kinetic_energy_;
  pr.max_overlap_ratio = interval_overlap_;
  pr.revolutions = phase_ == RunPhase::kSettling
                       ? 0.0
                       : (world_->time() - rotation_start_) * config_.omega() / (2.0 * kPi);
  observer_->OnProgress(pr);
  last_report_ = now;
  last_report_step_ = pr.step;
  interval_overlap_ = 0.0;
}

}  // namespace dem
