// World::Visit, the checkpoint of a World (core/engine/archive.h), in a file of its own: with
// -ffp-contract=fast (GCC's default) the compiler's choice of fused multiply-adds in world.cc can
// follow from whatever else that file holds, so code added there changed the step's bits (the
// state hash of dem_step_bench, measured). The step's file stays as it was.
#include <string>

#include "core/engine/world.h"

namespace dem {

void World::Visit(Archive& ar) {
  const size_t n_before = p_.size();
  ar.Field("time", time_);
  ar.Field("steps", steps_);
  ar.Field("tumbler_angle", theta_);
  ar.Field("tumbler_angular_velocity", omega_);
  ar.Field("skin", skin_);
  ar.Field("max_radius", r_max_);
  ar.Field("max_overlap_ratio", max_overlap_ratio_);
  {
    ArchiveGroup g(ar, "particles");
    p_.Visit(ar);
  }
  const size_t n = p_.size();
  if (ar.loading() && n != n_before)
    ar.Fail("world: " + std::to_string(n) + " particles saved, the scene has " +
            std::to_string(n_before));
  {
    ArchiveGroup g(ar, "neighbor_list");
    list_.Visit(ar, n);
  }
  if (smooth_) {
    ArchiveGroup g(ar, "smooth_wall");
    smooth_->Visit(ar);
    if (ar.loading() && smooth_->zeta.size() != n) ar.Fail("smooth_wall: zeta size");
  }
  if (rough_) {
    ArchiveGroup g(ar, "rough_wall_contacts");
    rough_->Visit(ar, n);
  }
  for (size_t k = 0; k < planes_.size(); ++k) {
    ArchiveGroup g(ar, ("plane_" + std::to_string(k)).c_str());
    planes_[k].Visit(ar);
  }
  if (!ar.loading()) return;
  // The saved state was taken between steps of a prepared World: lists and forces are current.
  ready_ = true;
  forces_valid_ = true;
}

}  // namespace dem
