// Checks of an XDMF view for the tests: the smallest XML reader they need, and the view against
// the HDF5 file it names.
#pragma once

#include <gtest/gtest.h>
#include <hdf5.h>

#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include "tests/server/test_util.h"

namespace dem::testing {

// The smallest XML reader that the test needs: elements with attributes and text, checked for
// balance. Enough for the XDMF the writer produces (no CDATA, no entities but the five).
struct XmlElement {
  std::string name, text;
  std::map<std::string, std::string> attributes;
  std::vector<XmlElement> children;
};

inline bool ParseXml(const std::string& s, XmlElement* root, std::string* error) {
  std::vector<XmlElement> stack(1);
  size_t i = 0;
  while (i < s.size()) {
    const size_t lt = s.find('<', i);
    if (lt == std::string::npos) break;
    stack.back().text += s.substr(i, lt - i);
    const size_t gt = s.find('>', lt);
    if (gt == std::string::npos) return *error = "unterminated tag", false;
    std::string tag = s.substr(lt + 1, gt - lt - 1);
    i = gt + 1;
    if (tag.empty()) return *error = "empty tag", false;
    if (tag[0] == '?' || tag[0] == '!') continue;  // declaration, doctype
    if (tag[0] == '/') {
      if (stack.size() < 2 || stack.back().name != tag.substr(1))
        return *error = "unbalanced </" + tag.substr(1) + ">", false;
      XmlElement done = std::move(stack.back());
      stack.pop_back();
      stack.back().children.push_back(std::move(done));
      continue;
    }
    const bool self_closing = tag.back() == '/';
    if (self_closing) tag.pop_back();
    XmlElement e;
    size_t k = tag.find_first_of(" \t\n");
    e.name = tag.substr(0, k);
    while (k != std::string::npos && k < tag.size()) {
      k = tag.find_first_not_of(" \t\n", k);
      if (k == std::string::npos) break;
      const size_t eq = tag.find('=', k);
      if (eq == std::string::npos || eq + 1 >= tag.size() || tag[eq + 1] != '"')
        return *error = "bad attribute in <" + e.name + ">", false;
      const size_t close = tag.find('"', eq + 2);
      if (close == std::string::npos) return *error = "unterminated attribute", false;
      e.attributes[tag.substr(k, eq - k)] = tag.substr(eq + 2, close - eq - 2);
      k = close + 1;
    }
    if (self_closing) {
      stack.back().children.push_back(std::move(e));
    } else {
      stack.push_back(std::move(e));
    }
  }
  if (stack.size() != 1) return *error = "unclosed <" + stack.back().name + ">", false;
  if (stack[0].children.size() != 1) return *error = "not one root element", false;
  *root = std::move(stack[0].children[0]);
  return true;
}

inline void CollectDataItems(const XmlElement& e, std::vector<const XmlElement*>* out) {
  if (e.name == "DataItem") out->push_back(&e);
  for (const XmlElement& c : e.children) CollectDataItems(c, out);
}

inline std::string ReadTextFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Every HDF data item of the view `text` names `h5_name` by file name alone and a dataset of the
// file at `h5_path` with the item's dimensions. Returns the number of HDF items (-1: no XML).
inline int ExpectViewMatchesFile(const std::string& text, const std::string& h5_path,
                                 const std::string& h5_name) {
  XmlElement root;
  std::string error;
  EXPECT_TRUE(ParseXml(text, &root, &error)) << error << "\n" << text;
  if (!error.empty()) return -1;
  std::vector<const XmlElement*> items;
  CollectDataItems(root, &items);
  hid_t f = H5Fopen(h5_path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(f, 0) << h5_path;
  if (f < 0) return -1;
  int hdf_items = 0;
  for (const XmlElement* item : items) {
    if (item->attributes.at("Format") != "HDF") continue;
    ++hdf_items;
    std::string ref = item->text;
    ref.erase(0, ref.find_first_not_of(" \n\t"));
    ref.erase(ref.find_last_not_of(" \n\t") + 1);
    const size_t colon = ref.find(':');
    EXPECT_NE(colon, std::string::npos) << ref;
    if (colon == std::string::npos) continue;
    EXPECT_EQ(ref.substr(0, colon), h5_name);
    const std::string dataset = ref.substr(colon + 1);
    EXPECT_GT(H5Lexists(f, dataset.c_str(), H5P_DEFAULT), 0) << dataset;
    std::string dims;
    for (hsize_t d : DatasetDims(f, dataset.c_str()))
      dims += (dims.empty() ? "" : " ") + std::to_string(d);
    EXPECT_EQ(item->attributes.at("Dimensions"), dims) << dataset;
  }
  H5Fclose(f);
  return hdf_items;
}

}  // namespace dem::testing
