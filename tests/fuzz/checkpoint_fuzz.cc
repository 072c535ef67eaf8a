// libFuzzer target: a checkpoint file read as a resume reads it. The input is written to a file,
// JobCheckpointer::OpenForResume opens it for one of two tiny jobs (tests/fuzz/fuzz_jobs.h; the
// spec's SHA-256 in the header picks which, as in demd), and RunSimulation restores the job from it
// and steps once before draining. The scene is built once per job and copied for each input, where
// demd builds it for each resume (the same World, and seconds saved per input). Any input must end
// in a refusal with a Status or in that step; no crash, no out-of-bounds access and no allocation
// sized by a header field.
//
// The mutations are structure-aware (tests/fuzz/hdf5_model.h): each input is a well-formed HDF5
// file whose groups, datasets and attributes are changed in shape, type, value and presence, so
// the fuzzing aims at our reader and the restore rather than at HDF5's parser of damaged files
// (HDF5 1.10 is known to crash on some of those; not ours to fix). DEM_FUZZ_RAW_BYTES=1 mutates
// the raw bytes instead, to look at that layer on purpose.
#include <hdf5.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "core/run/run_simulation.h"
#include "server/checkpoint_file.h"
#include "server/job_checkpointer.h"
#include "tests/fuzz/fuzz_jobs.h"
#include "tests/fuzz/hdf5_model.h"

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);

namespace dem::fuzz {
namespace {

using dem::JobCheckpointer;
using dem::Scene;
using dem::World;

// Stops the resumed run after its first step, as a drain would (nothing is saved).
class OneStepObserver : public RunObserver {
 public:
  void OnProgress(const RunProgress&) override {}
  bool DrainRequested() override { return true; }
};

// One of the two jobs: its checkpointer (the spec's header check) and its scene, built once (the
// rough wall takes seconds to generate under the sanitizers) and copied for each input.
struct Job {
  FuzzJob job;
  std::unique_ptr<JobCheckpointer> checkpointer;
  Scene scene;
};

Scene Copy(const Scene& s) {
  Scene c;
  c.world = std::make_unique<World>(*s.world);
  c.species = s.species;
  c.bed_particles = s.bed_particles;
  c.d_max = s.d_max;
  c.d_min = s.d_min;
  c.skin = s.skin;
  c.region_height = s.region_height;
  return c;
}

struct Target {
  std::string path;
  Job jobs[2];
};

Target* g_target = nullptr;
bool g_raw = false;
bool g_verbose = false;  // DEM_FUZZ_VERBOSE=1: print why each input ended, to replay a finding

}  // namespace
}  // namespace dem::fuzz

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  using namespace dem::fuzz;
  spdlog::set_level(spdlog::level::off);
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // failures are expected; each is a return value
  g_raw = std::getenv("DEM_FUZZ_RAW_BYTES") != nullptr;
  g_verbose = std::getenv("DEM_FUZZ_VERBOSE") != nullptr;
  const char* tmp = std::getenv("TMPDIR");
  g_target = new Target;
  g_target->path =
      std::string(tmp ? tmp : "/tmp") + "/checkpoint_fuzz." + std::to_string(::getpid()) + ".h5";
  const char* specs[2] = {kSmoothJob, kRoughJob};
  for (int k = 0; k < 2; ++k) {
    dem::StatusOr<FuzzJob> job = MakeJob(specs[k]);
    dem::StatusOr<Scene> scene =
        job.ok() ? dem::BuildScene(job->config, job->config.threads) : job.status();
    if (!scene.ok()) {
      std::fprintf(stderr, "checkpoint_fuzz: fuzz job %d: %s\n", k,
                   scene.status().message().c_str());
      std::abort();
    }
    Job& j = g_target->jobs[k];
    j.job = *job;
    j.scene = std::move(*scene);
    j.checkpointer =
        std::make_unique<JobCheckpointer>(g_target->path, 1e9, "fuzz", j.job.spec, j.job.config);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace dem::fuzz;
  {
    std::ofstream out(g_target->path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  for (Job& job : g_target->jobs) {
    std::unique_ptr<dem::CheckpointReader> reader = job.checkpointer->OpenForResume();
    if (g_verbose && !job.checkpointer->rejected().empty())
      std::fprintf(stderr, "refused: %s\n", job.checkpointer->rejected().c_str());
    if (!reader) continue;
    OneStepObserver observer;
    const dem::StatusOr<dem::RunOutput> out =
        dem::RunSimulation(job.job.config, Copy(job.scene), &observer, reader.get());
    if (g_verbose) std::fprintf(stderr, "run: %s\n", out.status().message().c_str());
    break;
  }
  ::unlink(g_target->path.c_str());
  return 0;
}

extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size,
                                          unsigned int seed) {
  using namespace dem::fuzz;
  if (g_raw) return LLVMFuzzerMutate(data, size, max_size);
  std::minstd_rand rng(seed);
  std::optional<Node> root = ReadImage(data, size);
  if (!root) return size;  // not a checkpoint image: left as it is (the seeds all are)
  Mutate(*root, rng, LLVMFuzzerMutate);
  const std::vector<uint8_t> image = WriteImage(*root);
  if (image.empty() || image.size() > max_size) return size;
  std::copy(image.begin(), image.end(), data);
  return image.size();
}

extern "C" size_t LLVMFuzzerCustomCrossOver(const uint8_t* data1, size_t size1,
                                            const uint8_t* data2, size_t size2, uint8_t* out,
                                            size_t max_out_size, unsigned int seed) {
  using namespace dem::fuzz;
  std::minstd_rand rng(seed);
  std::optional<Node> a = ReadImage(data1, size1), b = ReadImage(data2, size2);
  if (!a || !b) return 0;
  CrossOver(*a, *b, rng);
  const std::vector<uint8_t> image = WriteImage(*a);
  if (image.empty() || image.size() > max_out_size) return 0;
  std::copy(image.begin(), image.end(), out);
  return image.size();
}
