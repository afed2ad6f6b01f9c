// Fuzzes the collision mesh readers (sim/mesh.cc): the first byte picks
// the reader (even: STL, odd: OBJ), the rest is the file. Any input either
// parses into a mesh with triangles and finite, bounded vertices, whose
// decimated hull is at most kMaxMeshContactPoints of its own vertices, or
// throws std::runtime_error; nothing else.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string_view>

#include "sim/mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string_view bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
  vcanoid::sim::TriangleMesh m;
  try {
    m = data[0] % 2 == 0 ? vcanoid::sim::parse_stl(bytes, "fuzz.stl") : vcanoid::sim::parse_obj(bytes, "fuzz.obj");
  } catch (const std::runtime_error&) {
    return 0;
  }
  if (m.triangle_count == 0 || m.vertices.empty() || m.vertices.size() > vcanoid::sim::kMaxMeshVertices) std::abort();
  for (const auto& v : m.vertices) {
    if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2])) std::abort();
  }
  const auto hull = vcanoid::sim::hull_support_points(m.vertices);
  if (hull.empty() || hull.size() > vcanoid::sim::kMaxMeshContactPoints) std::abort();
  for (const auto& p : hull) {
    if (std::find(m.vertices.begin(), m.vertices.end(), p) == m.vertices.end()) std::abort();
  }
  return 0;
}
