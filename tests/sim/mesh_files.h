// Writes collision mesh files for tests: an axis-aligned box as binary
// STL, ASCII STL and OBJ (quads with v/vt/vn references), so that tests
// make the files they read and know the exact geometry.
#pragma once

#include <array>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

namespace vcanoid::sim::testing {

using Triangle = std::array<std::array<float, 3>, 3>;

// The 12 triangles of the box [lo, hi].
inline std::vector<Triangle> box_triangles(const std::array<float, 3>& lo, const std::array<float, 3>& hi) {
  auto corner = [&](int i) -> std::array<float, 3> {
    return {i & 1 ? hi[0] : lo[0], i & 2 ? hi[1] : lo[1], i & 4 ? hi[2] : lo[2]};
  };
  // Each face as 4 corner indices (bit 0 x, bit 1 y, bit 2 z).
  const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  std::vector<Triangle> out;
  for (const auto& f : faces) {
    out.push_back({corner(f[0]), corner(f[1]), corner(f[2])});
    out.push_back({corner(f[0]), corner(f[2]), corner(f[3])});
  }
  return out;
}

inline std::string binary_stl(const std::vector<Triangle>& tris, const std::string& header = "vcanoid test") {
  std::string out(80, ' ');
  out.replace(0, std::min<size_t>(header.size(), 80), header.substr(0, 80));
  auto u32 = [&](uint32_t v) {
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
  };
  auto f32 = [&](float f) {
    uint32_t u;
    std::memcpy(&u, &f, 4);
    u32(u);
  };
  u32(static_cast<uint32_t>(tris.size()));
  for (const Triangle& t : tris) {
    for (int i = 0; i < 3; ++i) f32(0.0f);  // normal: readers must not need it
    for (const auto& v : t) {
      for (float c : v) f32(c);
    }
    out += std::string(2, '\0');
  }
  return out;
}

inline std::string ascii_stl(const std::vector<Triangle>& tris) {
  std::string out = "solid box\n";
  for (const Triangle& t : tris) {
    out += "  facet normal 0 0 0\n    outer loop\n";
    for (const auto& v : t) {
      out += "      vertex " + std::to_string(v[0]) + " " + std::to_string(v[1]) + " " + std::to_string(v[2]) + "\n";
    }
    out += "    endloop\n  endfacet\n";
  }
  return out + "endsolid box\n";
}

// The box [lo, hi] as 8 vertices and 6 quads, in the "v/vt/vn" form, with
// an unused vertex far away (a reader must ignore it) and comments.
inline std::string box_obj(const std::array<float, 3>& lo, const std::array<float, 3>& hi) {
  std::string out = "# box\no box\nmtllib none.mtl\n";
  for (int i = 0; i < 8; ++i) {
    out += "v " + std::to_string(i & 1 ? hi[0] : lo[0]) + " " + std::to_string(i & 2 ? hi[1] : lo[1]) + " " +
           std::to_string(i & 4 ? hi[2] : lo[2]) + "\n";
  }
  out += "v 100 100 -100\nvt 0 0\nvn 0 0 1\ns off\n";
  const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : faces) {
    out += "f";
    for (int k : f) out += " " + std::to_string(k + 1) + "/1/1";
    out += "\n";
  }
  return out;
}

inline void write_file(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

}  // namespace vcanoid::sim::testing
