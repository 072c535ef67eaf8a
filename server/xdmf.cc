#include "server/xdmf.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace dem {
namespace {

constexpr const char* kHdfItem = "Format=\"HDF\">";

std::string XmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string Number(double v, int digits) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

// One of the three numbers of ORIGIN_DXDYDZ, written in the file itself.
std::string XmlItem(const char* name, double a, double b, double c) {
  return std::string("        <DataItem Name=\"") + name +
         "\" Dimensions=\"3\" NumberType=\"Float\" Precision=\"8\" Format=\"XML\">" +
         Number(a, 17) + " " + Number(b, 17) + " " + Number(c, 17) + "</DataItem>\n";
}

// A data item read from `dataset` of the .h5 (`file`, already escaped).
std::string HdfItem(const std::string& file, const std::string& dims, const char* number,
                    int precision, const std::string& dataset) {
  return "<DataItem Dimensions=\"" + dims + "\" NumberType=\"" + number + "\" Precision=\"" +
         std::to_string(precision) + "\" " + kHdfItem + file + ":" + dataset + "</DataItem>";
}

// A node attribute of the grid: Scalar or Vector.
std::string Attribute(const std::string& name, const char* type, const std::string& item) {
  return "      <Attribute Name=\"" + name + "\" AttributeType=\"" + type +
         "\" Center=\"Node\">\n        " + item + "\n      </Attribute>\n";
}

std::string FieldsGrid(const std::string& file, const MeanFields& m) {
  // XDMF lists array dimensions slowest first, as the datasets are stored (z, y, x); origin and
  // spacing of ORIGIN_DXDYDZ follow the same order. Grid nodes are the cell centres.
  const std::string dims =
      std::to_string(m.nz) + " " + std::to_string(m.ny) + " " + std::to_string(m.nx);
  const auto item = [&](const char* name, const char* number, int precision, bool vector) {
    return HdfItem(file, dims + (vector ? " 3" : ""), number, precision,
                   std::string("/fields/") + name);
  };
  std::string x = "    <Grid Name=\"mean_fields\" GridType=\"Uniform\">\n";
  x += "      <Time Value=\"" + Number(m.window_end_s, 9) + "\"/>\n";
  x += "      <Topology TopologyType=\"3DCoRectMesh\" Dimensions=\"" + dims + "\"/>\n";
  x += "      <Geometry GeometryType=\"ORIGIN_DXDYDZ\">\n";
  x += XmlItem("Origin", m.origin[2], m.origin[1], m.origin[0]);
  x += XmlItem("Spacing", m.spacing, m.spacing, m.spacing);
  x += "      </Geometry>\n";
  x += Attribute("compacity", "Scalar", item("compacity", "Float", 8, false));
  x += Attribute("velocity", "Vector", item("velocity", "Float", 8, true));
  x += Attribute("samples", "Scalar", item("samples", "Int", 8, false));
  x += Attribute("valid", "Scalar", item("valid", "UChar", 1, false));
  x += "    </Grid>\n";
  return x;
}

// Unconnected points: a Polyvertex of one node per particle, its connectivity implicit.
std::string ParticlesGrid(const std::string& file, const XdmfContent& c) {
  const std::string n = std::to_string(c.particles);
  const auto item = [&](const char* name, const char* number, bool vector) {
    return HdfItem(file, n + (vector ? " 3" : ""), number, 8, std::string("/particles/") + name);
  };
  std::string x = "    <Grid Name=\"particles\" GridType=\"Uniform\">\n";
  x += "      <Time Value=\"" + Number(c.particles_time_s, 9) + "\"/>\n";
  x += "      <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" + n +
       "\" NodesPerElement=\"1\"/>\n";
  x += "      <Geometry GeometryType=\"XYZ\">\n        " + item("position", "Float", true) +
       "\n      </Geometry>\n";
  x += Attribute("velocity", "Vector", item("velocity", "Float", true));
  if (c.angular_velocity)
    x += Attribute("angular_velocity", "Vector", item("angular_velocity", "Float", true));
  x += Attribute("diameter", "Scalar", item("diameter", "Float", false));
  x += Attribute("id", "Scalar", item("id", "Int", false));
  x += "    </Grid>\n";
  return x;
}

}  // namespace

std::string XdmfPathFor(const std::string& result_path) {
  return std::filesystem::path(result_path).replace_extension(".xmf").string();
}

std::string XdmfText(const std::string& h5_file_name, const XdmfContent& content) {
  const std::string file = XmlEscape(h5_file_name);
  std::string x;
  x += "<?xml version=\"1.0\" ?>\n";
  x += "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n";
  x += "<Xdmf Version=\"2.0\" xmlns:xi=\"http://www.w3.org/2001/XInclude\">\n";
  x += "  <Domain>\n";
  if (content.fields != nullptr) x += FieldsGrid(file, *content.fields);
  if (content.particles > 0) x += ParticlesGrid(file, content);
  x += "  </Domain>\n";
  x += "</Xdmf>\n";
  return x;
}

std::string WithHdf5FileName(const std::string& text, const std::string& h5_file_name) {
  // Every HDF item reads "FILE:/dataset"; the dataset paths hold no ':'.
  const std::string file = XmlEscape(h5_file_name);
  std::string out;
  size_t done = 0;
  for (size_t at = text.find(kHdfItem); at != std::string::npos; at = text.find(kHdfItem, at)) {
    at += std::char_traits<char>::length(kHdfItem);
    const size_t colon = text.find(":/", at);
    const size_t close = text.find('<', at);
    if (colon == std::string::npos || colon > close) continue;
    out.append(text, done, at - done);
    out += file;
    done = at = colon;
  }
  return out + text.substr(done);
}

Status WriteXdmfFile(const std::string& xmf_path, const std::string& text) {
  const std::string tmp = xmf_path + ".partial";
  {
    std::ofstream x(tmp, std::ios::trunc);
    x << text;
    x.close();
    if (!x) return Internal("cannot write " + tmp);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, xmf_path, ec);
  if (ec) return Internal("cannot rename " + tmp + " to " + xmf_path + ": " + ec.message());
  return Status::Ok();
}

StatusOr<std::string> ReadXdmfFile(const std::string& xmf_path) {
  std::ifstream in(xmf_path, std::ios::binary);
  if (!in) return NotFound("no XDMF view " + xmf_path);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return Internal("cannot read " + xmf_path);
  return text;
}

}  // namespace dem
