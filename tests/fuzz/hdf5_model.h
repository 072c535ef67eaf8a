// An HDF5 file as a tree of groups, datasets and attributes, read from and written to a file image
// in memory, and the mutations checkpoint_fuzz applies to that tree. The fuzzer changes shapes,
// types, values and presence of a checkpoint's fields, never the file's bytes: every input it makes
// is a well-formed HDF5 file, so what is fuzzed is our reader (server/checkpoint_file.cc) and the
// restore behind it, not HDF5's own parser.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <vector>

namespace dem::fuzz {

enum class Kind { kInt, kUInt, kFloat, kString };

// The value of a dataset or attribute.
struct Data {
  Kind kind = Kind::kInt;
  size_t size = 8;             // bytes per element; for a string its fixed length
  bool scalar = true;          // a scalar dataspace, else a simple one of `dims`
  std::vector<uint64_t> dims;  // rank = dims.size()
  std::vector<uint8_t> bytes;  // Elements() x size, or empty: storage never written
  uint64_t Elements() const;   // 1 for a scalar; saturates
};

struct Attribute {
  std::string name;
  Data data;
};

struct Node {
  std::string name;
  bool group = true;
  Data data;  // a dataset's
  std::vector<Attribute> attributes;
  std::vector<Node> children;  // a group's, in name order
};

// The tree of a file image; nullopt when it is not HDF5 or holds what the tree cannot (variable
// strings, compound types, ranks above 4).
std::optional<Node> ReadImage(const uint8_t* data, size_t size);
// The file image of `root` (the file's root group); empty when HDF5 refuses it.
std::vector<uint8_t> WriteImage(const Node& root);

// Applies one to three random mutations to `root`; `mutate_bytes` is libFuzzer's byte mutator
// (LLVMFuzzerMutate), used on the contents of one field.
void Mutate(Node& root, std::minstd_rand& rng, size_t (*mutate_bytes)(uint8_t*, size_t, size_t));
// Copies into `into` one field (dataset or attribute) that `from` has at the same path.
void CrossOver(Node& into, const Node& from, std::minstd_rand& rng);

}  // namespace dem::fuzz
