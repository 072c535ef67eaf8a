// Regressions of what checkpoint_fuzz (tests/fuzz/) found: a real checkpoint with one field
// changed in shape, type or value, as the fuzzer changed it, is refused with a message naming the
// field, never read out of bounds (the sanitizer build checks) nor allowed to size an allocation.
#include <hdf5.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/run/run_simulation.h"
#include "server/checkpoint_file.h"
#include "tests/server/test_util.h"

namespace dem {
namespace {

SimConfig SmallJob() {
  SimConfig c;
  c.d = 0.006;
  c.fill = 0.15;
  c.rpm = 60.0;
  c.collision_time = 5e-4;
  c.dt_fraction = 10.0;
  c.settle_time = 0.15;
  c.warmup_revolutions = 0.1;
  c.sample_revolutions = 0.1;
  c.threads = 1;
  c.outputs.frame_interval = 0.05;
  return c;
}

// Saves the first checkpoint of the sampling phase (every analyzer's state is in it) to `path_`.
class FirstSampling : public RunObserver {
 public:
  explicit FirstSampling(std::string path) : path_(std::move(path)) {}
  void OnProgress(const RunProgress&) override {}
  void OnCheckpoint(RunState& state) override {
    if (saved_ || state.phase() != RunPhase::kSampling) return;
    CheckpointHeader h;
    h.provenance.job_id = "damage";
    h.step = state.step();
    h.phase = static_cast<int64_t>(state.phase());
    saved_ = WriteCheckpoint(path_, h, state).ok();
  }
  bool saved() const { return saved_; }

 private:
  std::string path_;
  bool saved_ = false;
};

class NullObserver : public RunObserver {
 public:
  void OnProgress(const RunProgress&) override {}
};

class CheckpointDamage : public ::testing::Test {
 protected:
  // One real checkpoint for the whole suite; each test damages its own copy.
  static void SetUpTestSuite() {
    original_ = new testing::TempDir;
    FirstSampling saving(*original_ / "cp.h5");
    ASSERT_TRUE(RunSimulation(SmallJob(), &saving).ok());
    ASSERT_TRUE(saving.saved());
  }
  static void TearDownTestSuite() { delete original_; }

  void SetUp() override {
    path_ = dir_ / "cp.h5";
    std::filesystem::copy_file(*original_ / "cp.h5", path_,
                               std::filesystem::copy_options::overwrite_existing);
  }

  // Runs `edit` on the copy opened for writing.
  void Edit(const std::function<void(hid_t)>& edit) {
    const hid_t f = H5Fopen(path_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    edit(f);
    H5Fclose(f);
  }

  // The copy opened and restored as a resume does: the first error, or "" when it resumed.
  std::string Resume() {
    StatusOr<std::unique_ptr<CheckpointReader>> reader = CheckpointReader::Open(path_);
    if (!reader.ok()) return reader.status().message();
    NullObserver quiet;
    const StatusOr<RunOutput> out = RunSimulation(SmallJob(), &quiet, reader->get());
    return out.ok() ? "" : out.status().message();
  }

  static testing::TempDir* original_;
  testing::TempDir dir_;
  std::string path_;
};

testing::TempDir* CheckpointDamage::original_ = nullptr;

// Replaces the attribute `name` of `obj` by one of `count` elements of `type` (zeros).
void ReplaceAttribute(hid_t obj, const char* name, hid_t type, hsize_t count) {
  ASSERT_GE(H5Adelete(obj, name), 0) << name;
  const hid_t space = H5Screate_simple(1, &count, nullptr);
  const hid_t a = H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(a, 0);
  std::vector<char> zeros(count * H5Tget_size(type), 0);
  H5Awrite(a, type, zeros.data());
  H5Aclose(a);
  H5Sclose(space);
}

// Replaces the dataset `path` by one of shape `dims`, doubles, written only when `write`.
void ReplaceDataset(hid_t file, const char* path, std::vector<hsize_t> dims, bool write) {
  ASSERT_GE(H5Ldelete(file, path, H5P_DEFAULT), 0) << path;
  const hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
  const hid_t d =
      H5Dcreate2(file, path, H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(d, 0);
  if (write) {
    hsize_t n = 1;
    for (hsize_t k : dims) n *= k;
    std::vector<double> zeros(n, 0.0);
    H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, zeros.data());
  }
  H5Dclose(d);
  H5Sclose(space);
}

// Reads the dataset `path` as `mem` values, lets `change` edit them and writes them back.
template <class T>
void ChangeValues(hid_t file, const char* path, hid_t mem,
                  const std::function<void(std::vector<T>&)>& change) {
  const hid_t d = H5Dopen2(file, path, H5P_DEFAULT);
  ASSERT_GE(d, 0) << path;
  const hid_t space = H5Dget_space(d);
  std::vector<T> v(static_cast<size_t>(H5Sget_simple_extent_npoints(space)));
  ASSERT_GE(H5Dread(d, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
  change(v);
  ASSERT_GE(H5Dwrite(d, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
  H5Sclose(space);
  H5Dclose(d);
}

// Sets the scalar attribute `name` of the group `group` to `value`, written as `mem` (HDF5
// converts it to the attribute's stored type).
void SetAttribute(hid_t file, const char* group, const char* name, hid_t mem, const void* value) {
  const hid_t g = H5Gopen2(file, group, H5P_DEFAULT);
  ASSERT_GE(g, 0) << group;
  const hid_t a = H5Aopen(g, name, H5P_DEFAULT);
  ASSERT_GE(a, 0) << name;
  H5Awrite(a, mem, value);
  H5Aclose(a);
  H5Gclose(g);
}
void SetInt64(hid_t file, const char* group, const char* name, int64_t value) {
  SetAttribute(file, group, name, H5T_NATIVE_INT64, &value);
}
void SetDouble(hid_t file, const char* group, const char* name, double value) {
  SetAttribute(file, group, name, H5T_NATIVE_DOUBLE, &value);
}

TEST_F(CheckpointDamage, TheUndamagedCopyResumes) { EXPECT_EQ(Resume(), ""); }

// Found as signed overflows (UBSan): resumes + 1 in JobCheckpointer::OpenForResume, and the steps
// left of a phase in StepDriver::Advance from a restored phase_steps.
TEST_F(CheckpointDamage, CountsAtTheEndsOfTheirTypeAreRefused) {
  Edit([](hid_t f) { SetInt64(f, "provenance", "resumes", INT64_MAX); });
  std::string e = Resume();
  EXPECT_NE(e.find("header out of range (resumes 9223372036854775807"), std::string::npos) << e;
  SetUp();
  Edit([](hid_t f) { SetInt64(f, "state/protocol", "phase_steps", INT64_MIN); });
  e = Resume();
  EXPECT_NE(e.find("phase_steps -9223372036854775808"), std::string::npos) << e;
  SetUp();
  Edit([](hid_t f) { SetInt64(f, "state/protocol", "chunk_steps", 201); });
  e = Resume();
  EXPECT_NE(e.find("chunk_steps 201 out of range"), std::string::npos) << e;
}

// Found as a signed overflow (UBSan, 2026-12-24): the window's step counter of the analyzers,
// restored as INT64_MAX, advanced at the next step (SamplingAnalyzers::OnSteps).
TEST_F(CheckpointDamage, SamplingCountersPastTheWindowAreRefused) {
  Edit([](hid_t f) { SetInt64(f, "state/sampling", "sampled", INT64_MAX); });
  std::string e = Resume();
  EXPECT_NE(e.find("sampling counters out of range (sampled 9223372036854775807"),
            std::string::npos)
      << e;
  SetUp();
  Edit([](hid_t f) { SetInt64(f, "state/sampling", "check_index", -1); });
  e = Resume();
  EXPECT_NE(e.find("check_index -1"), std::string::npos) << e;
  // The other counts that a run goes on incrementing (Archive::CheckCount).
  SetUp();
  Edit([](hid_t f) { SetInt64(f, "state/world", "steps", INT64_MAX); });
  e = Resume();
  EXPECT_NE(e.find("world: steps = 9223372036854775807 out of range"), std::string::npos) << e;
  SetUp();
  Edit([](hid_t f) { SetInt64(f, "state/sampling/band", "current_samples", INT64_MAX); });
  e = Resume();
  EXPECT_NE(e.find("band: current_samples = 9223372036854775807 out of range"), std::string::npos)
      << e;
}

// Found as a NaN cast to an integer (UBSan, 2026-12-25): the band's interval index, floored from
// a restored time. The world's clock and the band's times must be finite.
TEST_F(CheckpointDamage, NonFiniteTimesAreRefused) {
  const double nan = std::nan("");
  Edit([&](hid_t f) { SetDouble(f, "state/world", "time", nan); });
  std::string e = Resume();
  EXPECT_NE(e.find("world: time = nan is not finite"), std::string::npos) << e;
  SetUp();
  Edit([](hid_t f) { SetDouble(f, "state/world", "tumbler_angular_velocity", -HUGE_VAL); });
  e = Resume();
  EXPECT_NE(e.find("world: tumbler_angular_velocity = -inf is not finite"), std::string::npos) << e;
  SetUp();
  Edit([](hid_t f) { SetDouble(f, "state/world", "time", -1.0); });
  e = Resume();
  EXPECT_NE(e.find("world: time below 0"), std::string::npos) << e;
  SetUp();
  Edit([&](hid_t f) {
    SetInt64(f, "state/sampling/band", "tagged", 1);
    SetDouble(f, "state/sampling/band", "tag_time_s", nan);
  });
  e = Resume();
  EXPECT_NE(e.find("band: tag_time_s = nan is not finite"), std::string::npos) << e;
  SetUp();
  Edit([](hid_t f) { SetDouble(f, "state/sampling/band", "current_time_sum", HUGE_VAL); });
  e = Resume();
  EXPECT_NE(e.find("band: current_time_sum = inf is not finite"), std::string::npos) << e;
}

// Found as a stack-buffer-overflow: H5Aread wrote every element into room for one string.
TEST_F(CheckpointDamage, AStringAttributeOfSeveralStringsIsRefused) {
  Edit([](hid_t f) {
    const hid_t g = H5Gopen2(f, "checkpoint", H5P_DEFAULT);
    const hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, 8);
    ReplaceAttribute(g, "bed_key", type, 64);
    H5Tclose(type);
    H5Gclose(g);
  });
  const std::string e = Resume();
  EXPECT_NE(e.find("no valid /checkpoint header"), std::string::npos) << e;
}

// Found as a stack-buffer-overflow: an attribute of 16 integers read into one int64_t.
TEST_F(CheckpointDamage, AScalarAttributeOfSeveralValuesIsRefused) {
  Edit([](hid_t f) {
    const hid_t g = H5Gopen2(f, "checkpoint", H5P_DEFAULT);
    ReplaceAttribute(g, "step", H5T_STD_I64LE, 16);
    H5Gclose(g);
  });
  const std::string header = Resume();
  EXPECT_NE(header.find("no valid /checkpoint header"), std::string::npos) << header;
  SetUp();  // a fresh copy
  Edit([](hid_t f) {
    const hid_t g = H5Gopen2(f, "state/sampling/recirculation", H5P_DEFAULT);
    ReplaceAttribute(g, "observations", H5T_STD_I64LE, 16);
    H5Gclose(g);
  });
  const std::string state = Resume();
  EXPECT_NE(state.find("recirculation/observations"), std::string::npos) << state;
}

// Found as an allocation of 4 TiB: the rows of a dataset come from its header, which a damaged
// file sets at will, with no storage behind them.
TEST_F(CheckpointDamage, RowsBeyondWhatTheFileStoresAreRefused) {
  Edit([](hid_t f) { ReplaceDataset(f, "state/world/particles/x", {hsize_t{1} << 40, 3}, false); });
  const std::string e = Resume();
  EXPECT_NE(e.find("particles/x"), std::string::npos) << e;
  EXPECT_NE(e.find("more than the file stores"), std::string::npos) << e;
}

// The restore checks what the next step indexes by, so that a damaged value ends the resume with
// the field's name instead of reading out of bounds: a neighbour list partner past the particles,
// ids that are no permutation, a wall candidate past the particles, another skin.
// Found by reading the reader for the fuzzer: a rank-3 dataset had its three dims written into room
// for two. The write is inside HDF5, which ASan does not see, so only the refusal shows here.
TEST_F(CheckpointDamage, ARankThreeArrayIsRefused) {
  Edit([](hid_t f) { ReplaceDataset(f, "state/world/particles/v", {2, 3, 2}, true); });
  const std::string e = Resume();
  EXPECT_NE(e.find("particles/v has the wrong shape"), std::string::npos) << e;
}

TEST_F(CheckpointDamage, IndicesTheStepFollowsAreChecked) {
  struct Case {
    const char* path;
    std::function<void(std::vector<int64_t>&)> change;
    const char* expect;
  };
  const Case cases[] = {
      {"state/world/neighbor_list/j", [](auto& v) { v.at(v.size() - 1) = 1 << 20; },
       "neighbor_list"},
      {"state/world/neighbor_list/start", [](auto& v) { v[1] = v.back() + 7; }, "neighbor_list"},
      // Found by checkpoint_fuzz in the check itself: a row ending past j before the last row.
      {"state/world/neighbor_list/start", [](auto& v) { v[1] = v.back() + 1000; }, "neighbor_list"},
      {"state/world/particles/id", [](auto& v) { v[4] = v[3]; }, "ids are not a permutation"},
      {"state/world/particles/id", [](auto& v) { v[0] = -1; }, "ids are not a permutation"},
      {"state/world/smooth_wall/candidates", [](auto& v) { v.at(v.size() - 1) = 1 << 20; },
       "smooth_wall"},
  };
  for (const Case& c : cases) {
    SetUp();
    Edit([&](hid_t f) { ChangeValues<int64_t>(f, c.path, H5T_NATIVE_INT64, c.change); });
    const std::string e = Resume();
    EXPECT_NE(e.find(c.expect), std::string::npos) << c.path << ": " << e;
  }
  SetUp();
  Edit([](hid_t f) {
    ChangeValues<double>(f, "state/world/particles/radius", H5T_NATIVE_DOUBLE,
                         [](auto& v) { v[5] *= 2.0; });
  });
  EXPECT_NE(Resume().find("differs from this job's scene"), std::string::npos);
  SetUp();
  Edit([](hid_t f) {
    const hid_t g = H5Gopen2(f, "state/world", H5P_DEFAULT);
    const double skin = 0.5;
    ASSERT_GE(H5Adelete(g, "skin"), 0);
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t a = H5Acreate2(g, "skin", H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, H5T_NATIVE_DOUBLE, &skin);
    H5Aclose(a);
    H5Sclose(space);
    H5Gclose(g);
  });
  EXPECT_NE(Resume().find("skin or largest radius"), std::string::npos);
}

}  // namespace
}  // namespace dem
