#include "tests/fuzz/hdf5_model.h"

#include <hdf5.h>
#include <hdf5_hl.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>

namespace dem::fuzz {
namespace {

// Fields larger than this keep their shape but lose their contents (written as unallocated
// storage): enough for every array of the seed checkpoints, and it keeps the images small.
constexpr uint64_t kMaxBytes = 1 << 17;
// HDF5 keeps attributes in the object header (64 KiB in all).
constexpr uint64_t kMaxAttributeBytes = 4096;
constexpr int kMaxRank = 4;

// Closes an HDF5 handle of any kind at scope exit.
class Handle {
 public:
  explicit Handle(hid_t id = -1) : id_(id) {}
  ~Handle() {
    if (id_ >= 0) H5Idec_ref(id_);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
};

hid_t FileType(const Data& d) {
  switch (d.kind) {
    case Kind::kInt:
      return d.size == 1   ? H5Tcopy(H5T_STD_I8LE)
             : d.size == 2 ? H5Tcopy(H5T_STD_I16LE)
             : d.size == 4 ? H5Tcopy(H5T_STD_I32LE)
                           : H5Tcopy(H5T_STD_I64LE);
    case Kind::kUInt:
      return d.size == 1   ? H5Tcopy(H5T_STD_U8LE)
             : d.size == 2 ? H5Tcopy(H5T_STD_U16LE)
             : d.size == 4 ? H5Tcopy(H5T_STD_U32LE)
                           : H5Tcopy(H5T_STD_U64LE);
    case Kind::kFloat: return H5Tcopy(d.size == 4 ? H5T_IEEE_F32LE : H5T_IEEE_F64LE);
    case Kind::kString: {
      const hid_t t = H5Tcopy(H5T_C_S1);
      H5Tset_size(t, std::max<size_t>(1, d.size));
      return t;
    }
  }
  return -1;
}

// The memory type whose bytes Data holds: native order, same kind and size.
hid_t MemType(const Data& d) {
  switch (d.kind) {
    case Kind::kInt:
      return d.size == 1   ? H5Tcopy(H5T_NATIVE_INT8)
             : d.size == 2 ? H5Tcopy(H5T_NATIVE_INT16)
             : d.size == 4 ? H5Tcopy(H5T_NATIVE_INT32)
                           : H5Tcopy(H5T_NATIVE_INT64);
    case Kind::kUInt:
      return d.size == 1   ? H5Tcopy(H5T_NATIVE_UINT8)
             : d.size == 2 ? H5Tcopy(H5T_NATIVE_UINT16)
             : d.size == 4 ? H5Tcopy(H5T_NATIVE_UINT32)
                           : H5Tcopy(H5T_NATIVE_UINT64);
    case Kind::kFloat: return H5Tcopy(d.size == 4 ? H5T_NATIVE_FLOAT : H5T_NATIVE_DOUBLE);
    case Kind::kString: return FileType(d);
  }
  return -1;
}

// Kind, size and shape of `type` and `space`; false for what Data cannot hold.
bool Describe(hid_t type, hid_t space, Data* d) {
  const H5T_class_t c = H5Tget_class(type);
  const size_t size = H5Tget_size(type);
  if (c == H5T_INTEGER && (size == 1 || size == 2 || size == 4 || size == 8)) {
    d->kind = H5Tget_sign(type) == H5T_SGN_NONE ? Kind::kUInt : Kind::kInt;
  } else if (c == H5T_FLOAT && (size == 4 || size == 8)) {
    d->kind = Kind::kFloat;
  } else if (c == H5T_STRING && H5Tis_variable_str(type) == 0 && size > 0 && size <= kMaxBytes) {
    d->kind = Kind::kString;
  } else {
    return false;
  }
  d->size = size;
  const H5S_class_t sc = H5Sget_simple_extent_type(space);
  if (sc == H5S_SCALAR) {
    d->scalar = true;
    d->dims.clear();
    return true;
  }
  if (sc != H5S_SIMPLE) return false;
  const int rank = H5Sget_simple_extent_ndims(space);
  if (rank < 0 || rank > kMaxRank) return false;
  hsize_t dims[kMaxRank] = {};
  H5Sget_simple_extent_dims(space, dims, nullptr);
  d->scalar = false;
  d->dims.assign(dims, dims + rank);
  return true;
}

bool ReadAttribute(hid_t obj, const char* name, Attribute* out) {
  Handle a(H5Aopen(obj, name, H5P_DEFAULT));
  if (!a.ok()) return false;
  Handle type(H5Aget_type(a.get())), space(H5Aget_space(a.get()));
  out->name = name;
  if (!type.ok() || !space.ok() || !Describe(type.get(), space.get(), &out->data)) return false;
  const uint64_t bytes = out->data.Elements() * out->data.size;
  if (bytes > kMaxAttributeBytes) return false;
  out->data.bytes.assign(bytes, 0);
  Handle mem(MemType(out->data));
  return bytes == 0 || H5Aread(a.get(), mem.get(), out->data.bytes.data()) >= 0;
}

herr_t CollectAttributeName(hid_t, const char* name, const H5A_info_t*, void* names) {
  static_cast<std::vector<std::string>*>(names)->push_back(name);
  return 0;
}

bool ReadAttributes(hid_t obj, Node* node) {
  std::vector<std::string> names;
  hsize_t idx = 0;
  if (H5Aiterate2(obj, H5_INDEX_NAME, H5_ITER_INC, &idx, CollectAttributeName, &names) < 0)
    return false;
  for (const std::string& name : names) {
    Attribute a;
    if (!ReadAttribute(obj, name.c_str(), &a)) return false;
    node->attributes.push_back(std::move(a));
  }
  return true;
}

bool ReadDataset(hid_t d, Node* node) {
  node->group = false;
  Handle type(H5Dget_type(d)), space(H5Dget_space(d));
  if (!type.ok() || !space.ok() || !Describe(type.get(), space.get(), &node->data)) return false;
  const uint64_t elements = node->data.Elements();
  const uint64_t bytes = elements > kMaxBytes ? kMaxBytes + 1 : elements * node->data.size;
  // Unwritten storage stays unwritten: a shape without contents is one of the mutations.
  if (bytes > kMaxBytes || H5Dget_storage_size(d) < bytes) return ReadAttributes(d, node);
  node->data.bytes.assign(bytes, 0);
  Handle mem(MemType(node->data));
  if (bytes > 0 &&
      H5Dread(d, mem.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, node->data.bytes.data()) < 0)
    return false;
  return ReadAttributes(d, node);
}

bool ReadGroup(hid_t g, Node* node, int depth) {
  node->group = true;
  if (depth > 8 || !ReadAttributes(g, node)) return false;
  H5G_info_t info;
  if (H5Gget_info(g, &info) < 0) return false;
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    char name[256];
    const ssize_t len =
        H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, i, name, sizeof name, H5P_DEFAULT);
    if (len <= 0 || len >= static_cast<ssize_t>(sizeof name)) return false;
    Handle obj(H5Oopen(g, name, H5P_DEFAULT));
    if (!obj.ok()) return false;
    Node child;
    child.name = name;
    const H5I_type_t t = H5Iget_type(obj.get());
    const bool ok = t == H5I_GROUP     ? ReadGroup(obj.get(), &child, depth + 1)
                    : t == H5I_DATASET ? ReadDataset(obj.get(), &child)
                                       : false;
    if (!ok) return false;
    node->children.push_back(std::move(child));
  }
  return true;
}

hid_t Space(const Data& d) {
  if (d.scalar) return H5Screate(H5S_SCALAR);
  std::vector<hsize_t> dims(d.dims.begin(), d.dims.end());
  return H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
}

bool WriteAttributes(hid_t obj, const Node& node) {
  for (const Attribute& a : node.attributes) {
    Handle type(FileType(a.data)), space(Space(a.data));
    Handle at(H5Acreate2(obj, a.name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT));
    if (!at.ok()) return false;
    if (a.data.bytes.size() == a.data.Elements() * a.data.size && !a.data.bytes.empty()) {
      Handle mem(MemType(a.data));
      if (H5Awrite(at.get(), mem.get(), a.data.bytes.data()) < 0) return false;
    }
  }
  return true;
}

bool WriteGroup(hid_t g, const Node& node) {
  if (!WriteAttributes(g, node)) return false;
  for (const Node& c : node.children) {
    if (c.group) {
      Handle sub(H5Gcreate2(g, c.name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
      if (!sub.ok() || !WriteGroup(sub.get(), c)) return false;
      continue;
    }
    Handle type(FileType(c.data)), space(Space(c.data));
    Handle d(H5Dcreate2(g, c.name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT,
                        H5P_DEFAULT));
    if (!d.ok()) return false;
    if (!c.data.bytes.empty() && c.data.bytes.size() == c.data.Elements() * c.data.size) {
      Handle mem(MemType(c.data));
      if (H5Dwrite(d.get(), mem.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, c.data.bytes.data()) < 0)
        return false;
    }
    if (!WriteAttributes(d.get(), c)) return false;
  }
  return true;
}

// ---- mutations ----

struct Field {
  Data* data;
  bool attribute;
};

void Collect(Node& node, std::vector<Field>& fields, std::vector<std::pair<Node*, size_t>>& nodes) {
  for (Attribute& a : node.attributes) fields.push_back({&a.data, true});
  for (size_t k = 0; k < node.children.size(); ++k) {
    Node& c = node.children[k];
    nodes.push_back({&node, k});
    if (c.group) {
      Collect(c, fields, nodes);
    } else {
      fields.push_back({&c.data, false});
      for (Attribute& a : c.attributes) fields.push_back({&a.data, true});
    }
  }
}

template <class T>
T Pick(std::minstd_rand& rng, std::initializer_list<T> values) {
  return *(values.begin() + rng() % values.size());
}

// Contents resized to the shape (zeros appended), or dropped above the limit.
void FitBytes(Data& d, bool attribute) {
  const uint64_t elements = d.Elements();
  const uint64_t limit = attribute ? kMaxAttributeBytes : kMaxBytes;
  if (elements > limit || elements * d.size > limit) {
    d.bytes.clear();
    return;
  }
  d.bytes.resize(elements * d.size, 0);
}

uint64_t NewDim(std::minstd_rand& rng, uint64_t old) {
  switch (rng() % 8) {
    case 0: return 0;
    case 1: return 1;
    case 2: return old > 0 ? old - 1 : 0;
    case 3: return old + 1;
    case 4: return old * 2;
    case 5: return rng() % 1000;
    case 6: return uint64_t{1} << (20 + rng() % 24);  // no contents: only the shape is large
    default: return old * 3;
  }
}

void SetInteresting(Data& d, std::minstd_rand& rng) {
  const uint64_t elements = d.bytes.size() / std::max<size_t>(1, d.size);
  if (elements == 0) return;
  const int count = 1 + static_cast<int>(rng() % 4);
  for (int c = 0; c < count; ++c) {
    uint8_t* e = d.bytes.data() + (rng() % elements) * d.size;
    if (d.kind == Kind::kFloat) {
      const double inf = std::numeric_limits<double>::infinity();
      const double v = Pick<double>(rng, {std::nan(""), inf, -inf, 0.0, -0.0, 1e30, -1e30, 1e300,
                                          -1e300, 5e-324, 1.0, -1.0, 2.0, 1e-3, 1e3});
      if (d.size == 4) {
        const float f = static_cast<float>(v);
        std::memcpy(e, &f, 4);
      } else {
        std::memcpy(e, &v, 8);
      }
    } else if (d.kind == Kind::kString) {
      e[rng() % d.size] = static_cast<uint8_t>(rng());
    } else {
      const int64_t v = Pick<int64_t>(
          rng, {0, 1, -1, 2, 3, 200, 1000, 180, 181, 179, std::numeric_limits<int32_t>::max(),
                std::numeric_limits<int32_t>::min(), std::numeric_limits<int64_t>::max(),
                std::numeric_limits<int64_t>::min(), static_cast<int64_t>(rng() % 4096)});
      std::memcpy(e, &v, d.size);  // little-endian: the low bytes
    }
  }
}

void ChangeType(Data& d, bool attribute, std::minstd_rand& rng) {
  d.kind = Pick(rng, {Kind::kInt, Kind::kUInt, Kind::kFloat, Kind::kString});
  if (d.kind == Kind::kFloat) {
    d.size = Pick<size_t>(rng, {4, 8});
  } else if (d.kind == Kind::kString) {
    d.size = 1 + rng() % 80;
  } else {
    d.size = Pick<size_t>(rng, {1, 2, 4, 8});
  }
  FitBytes(d, attribute);
}

void ChangeShape(Data& d, bool attribute, std::minstd_rand& rng) {
  if (!d.scalar && !d.dims.empty() && rng() % 3 != 0) {
    uint64_t& dim = d.dims[rng() % d.dims.size()];
    dim = NewDim(rng, dim);
  } else {
    const uint64_t n = d.Elements();
    const uint64_t shapes = rng() % 5;
    d.scalar = shapes == 0;
    if (shapes == 0) d.dims.clear();
    if (shapes == 1) d.dims = {n};
    if (shapes == 2) d.dims = {std::max<uint64_t>(1, n / 3), 3};
    if (shapes == 3) d.dims = {n, 1, 2};  // rank 3
    if (shapes == 4) d.dims = {Pick<uint64_t>(rng, {0, 2, 3, 16})};
  }
  FitBytes(d, attribute);
}

void MutateBytes(Data& d, std::minstd_rand& rng, size_t (*mutate_bytes)(uint8_t*, size_t, size_t)) {
  if (d.kind == Kind::kString && d.scalar) {  // a string may change its length
    std::vector<uint8_t> b = d.bytes;
    const size_t n = b.size();
    b.resize(2 * n + 16);
    const size_t m = mutate_bytes(b.data(), n, b.size());
    d.size = std::max<size_t>(1, std::min<size_t>(m, kMaxAttributeBytes));
    b.resize(d.size, 0);
    d.bytes = std::move(b);
    return;
  }
  if (d.bytes.empty()) return;
  const size_t n = d.bytes.size();
  const size_t m = mutate_bytes(d.bytes.data(), n, n);
  if (m < n) std::fill(d.bytes.begin() + m, d.bytes.end(), 0);
  (void)rng;
}

}  // namespace

uint64_t Data::Elements() const {
  if (scalar) return 1;
  uint64_t n = 1;
  for (uint64_t d : dims) {
    if (d != 0 && n > std::numeric_limits<uint64_t>::max() / d)
      return std::numeric_limits<uint64_t>::max();
    n *= d;
  }
  return n;
}

std::optional<Node> ReadImage(const uint8_t* data, size_t size) {
  if (size < 8) return std::nullopt;
  std::vector<uint8_t> copy(data, data + size);
  Handle file(H5LTopen_file_image(copy.data(), copy.size(), 0));
  if (!file.ok()) return std::nullopt;
  Handle root(H5Gopen2(file.get(), "/", H5P_DEFAULT));
  Node node;
  node.name = "/";
  if (!root.ok() || !ReadGroup(root.get(), &node, 0)) return std::nullopt;
  return node;
}

std::vector<uint8_t> WriteImage(const Node& root) {
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS));
  H5Pset_fapl_core(fapl.get(), 1 << 16, 0);  // in memory only
  Handle file(H5Fcreate("checkpoint-fuzz-image", H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()));
  if (!file.ok()) return {};
  {
    Handle g(H5Gopen2(file.get(), "/", H5P_DEFAULT));
    if (!g.ok() || !WriteGroup(g.get(), root)) return {};
  }
  if (H5Fflush(file.get(), H5F_SCOPE_GLOBAL) < 0) return {};
  const ssize_t n = H5Fget_file_image(file.get(), nullptr, 0);
  if (n <= 0) return {};
  std::vector<uint8_t> image(static_cast<size_t>(n));
  if (H5Fget_file_image(file.get(), image.data(), image.size()) != n) return {};
  return image;
}

void Mutate(Node& root, std::minstd_rand& rng, size_t (*mutate_bytes)(uint8_t*, size_t, size_t)) {
  const int count = 1 + static_cast<int>(rng() % 3);
  for (int c = 0; c < count; ++c) {
    std::vector<Field> fields;
    std::vector<std::pair<Node*, size_t>> nodes;
    Collect(root, fields, nodes);
    if (fields.empty()) return;
    Field f = fields[rng() % fields.size()];
    switch (rng() % 10) {
      case 0:
      case 1: SetInteresting(*f.data, rng); break;
      case 2:
      case 3: MutateBytes(*f.data, rng, mutate_bytes); break;
      case 4:
      case 5: ChangeShape(*f.data, f.attribute, rng); break;
      case 6: ChangeType(*f.data, f.attribute, rng); break;
      case 7: {  // another field's value in this one's place
        const Field g = fields[rng() % fields.size()];
        if (g.data != f.data) {
          *f.data = *g.data;
          FitBytes(*f.data, f.attribute);
        }
        break;
      }
      case 8: {  // a group or dataset removed
        if (nodes.empty()) break;
        auto [parent, k] = nodes[rng() % nodes.size()];
        parent->children.erase(parent->children.begin() + static_cast<std::ptrdiff_t>(k));
        break;
      }
      default: {  // an attribute removed
        std::vector<std::pair<std::vector<Attribute>*, size_t>> attrs;
        if (!root.attributes.empty())
          attrs.push_back({&root.attributes, rng() % root.attributes.size()});
        for (auto [parent, k] : nodes) {
          Node& n = parent->children[k];
          if (!n.attributes.empty()) attrs.push_back({&n.attributes, rng() % n.attributes.size()});
        }
        if (attrs.empty()) break;
        auto [list, k] = attrs[rng() % attrs.size()];
        list->erase(list->begin() + static_cast<std::ptrdiff_t>(k));
        break;
      }
    }
  }
}

namespace {

// Paths of every field: "group/dataset" and "group/dataset@attribute".
void Paths(const Node& node, const std::string& prefix,
           std::vector<std::pair<std::string, const Data*>>& out) {
  for (const Attribute& a : node.attributes) out.push_back({prefix + "@" + a.name, &a.data});
  for (const Node& c : node.children) {
    const std::string p = prefix + "/" + c.name;
    if (!c.group) out.push_back({p, &c.data});
    Paths(c, p, out);
  }
}

}  // namespace

void CrossOver(Node& into, const Node& from, std::minstd_rand& rng) {
  std::vector<std::pair<std::string, const Data*>> a, b;
  Paths(into, "", a);
  Paths(from, "", b);
  if (a.empty() || b.empty()) return;
  const auto& [path, data] = b[rng() % b.size()];
  for (auto& [p, d] : a) {
    if (p == path) {
      *const_cast<Data*>(d) = *data;
      return;
    }
  }
}

}  // namespace dem::fuzz
