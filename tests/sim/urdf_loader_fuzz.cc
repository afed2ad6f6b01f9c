// Fuzzes the URDF loader's own code (sim/urdf_model.cc on urdfdom's graph):
// any input either loads into a well-formed tree or throws
// std::runtime_error; nothing else (no crash, no other exception).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "sim/urdf_model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string xml(reinterpret_cast<const char*>(data), size);
  vcanoid::sim::UrdfModel m;
  try {
    m = vcanoid::sim::load_urdf_model_from_string(xml, "fuzz.urdf");
  } catch (const std::runtime_error&) {
    return 0;
  }
  if (m.links.empty() || m.links[0].parent != -1) std::abort();
  for (size_t i = 1; i < m.links.size(); ++i) {
    const auto& l = m.links[i];
    if (l.parent < 0 || static_cast<size_t>(l.parent) >= i) std::abort();  // parents first
    if (l.mass_kg < 0 || std::isnan(l.mass_kg)) std::abort();
    if (m.find_joint(l.joint_name) < 0) std::abort();
  }
  (void)m.actuated_joints();
  return 0;
}
