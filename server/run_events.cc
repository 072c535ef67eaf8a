#include "server/run_events.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>

#include <google/protobuf/util/json_util.h>

namespace dem {

v1::Progress ProgressToProto(const RunProgress& p) {
  v1::Progress out;
  out.set_phase(static_cast<v1::Phase>(p.phase));
  out.set_step(p.step);
  out.set_total_steps(p.total_steps);
  out.set_simulated_time_s(p.simulated_time_s);
  out.set_wall_time_s(p.wall_time_s);
  const double rate = p.step > 0 ? p.wall_time_s / static_cast<double>(p.step) : 0.0;
  out.set_eta_s(
      p.step > 0 ? rate * static_cast<double>(std::max<int64_t>(0, p.total_steps - p.step)) : -1.0);
  out.set_particle_steps_per_second(p.particle_steps_per_second);
  out.set_kinetic_energy_j(p.kinetic_energy_j);
  out.set_max_overlap_ratio(p.max_overlap_ratio);
  out.set_revolutions(p.revolutions);
  return out;
}

v1::MeanFieldFrame FrameToProto(const FieldFrame& f) {
  v1::MeanFieldFrame out;
  out.set_window_start_s(f.window_start_s);
  out.set_window_end_s(f.window_end_s);
  out.set_samples(f.samples);
  out.set_angle_of_repose_deg(f.angle_of_repose_deg);
  out.set_flowing_layer_thickness_m(f.flowing_layer_thickness_m);
  out.set_surface_speed_m_s(f.surface_speed_m_s);
  out.set_slice_ny(f.slice_ny);
  out.set_slice_nz(f.slice_nz);
  out.set_slice_cell(f.slice_cell);
  out.mutable_slice_compacity()->Add(f.slice_compacity.begin(), f.slice_compacity.end());
  out.mutable_slice_vy()->Add(f.slice_vy.begin(), f.slice_vy.end());
  out.mutable_slice_vz()->Add(f.slice_vz.begin(), f.slice_vz.end());
  return out;
}

StatusOr<std::unique_ptr<EventFileWriter>> EventFileWriter::Open(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "a");
  if (f == nullptr)
    return InvalidArgument("cannot append to " + path + ": " + std::strerror(errno));
  return std::unique_ptr<EventFileWriter>(new EventFileWriter(f));
}

EventFileWriter::~EventFileWriter() { std::fclose(file_); }

void EventFileWriter::Write(const v1::JobEvent& event) {
  std::string line;
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = false;
  if (!google::protobuf::util::MessageToJsonString(event, &line, options).ok()) return;
  line += '\n';
  std::fwrite(line.data(), 1, line.size(), file_);
  std::fflush(file_);
}

std::vector<v1::JobEvent> ReadNewEvents(const std::string& path, int64_t* offset) {
  std::vector<v1::JobEvent> events;
  std::ifstream in(path, std::ios::binary);
  if (!in) return events;
  in.seekg(*offset);
  std::string chunk((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  size_t start = 0;
  for (size_t nl; (nl = chunk.find('\n', start)) != std::string::npos; start = nl + 1) {
    v1::JobEvent ev;
    if (google::protobuf::util::JsonStringToMessage(chunk.substr(start, nl - start), &ev).ok())
      events.push_back(std::move(ev));
  }
  *offset += static_cast<int64_t>(start);
  return events;
}

}  // namespace dem
