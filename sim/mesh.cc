#include "sim/mesh.h"

#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>

namespace vcanoid::sim {
namespace {

namespace fs = std::filesystem;

[[noreturn]] void fail_at_line(const std::string& label, size_t line, const std::string& what) {
  throw std::runtime_error(label + ":" + std::to_string(line) + ": " + what);
}

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }

// Whitespace-separated tokens with the line each starts on.
class Tokens {
 public:
  explicit Tokens(std::string_view s) : s_(s) {}
  // The next token, "" at the end.
  std::string_view next() {
    while (pos_ < s_.size() && is_space(s_[pos_])) {
      if (s_[pos_] == '\n') ++line_;
      ++pos_;
    }
    const size_t b = pos_;
    while (pos_ < s_.size() && !is_space(s_[pos_])) ++pos_;
    return s_.substr(b, pos_ - b);
  }
  void skip_line() {
    while (pos_ < s_.size() && s_[pos_] != '\n') ++pos_;
  }
  size_t line() const { return line_; }

 private:
  std::string_view s_;
  size_t pos_ = 0;
  size_t line_ = 1;
};

// A whole token as a finite number (from_chars: no locale, no allocation).
bool parse_number(std::string_view t, double& out) {
  if (!t.empty() && t[0] == '+') t.remove_prefix(1);  // from_chars takes no '+'
  const auto r = std::from_chars(t.data(), t.data() + t.size(), out);
  return r.ec == std::errc() && r.ptr == t.data() + t.size() && std::isfinite(out);
}

std::string shown(std::string_view t) {
  std::string s(t.substr(0, 40));
  for (char& c : s) {
    if (!std::isprint(static_cast<unsigned char>(c))) c = '?';
  }
  return "\"" + s + (t.size() > 40 ? "...\"" : "\"");
}

void add_vertex(TriangleMesh& m, const Vec3d& v, const std::string& label, size_t line) {
  if (m.vertices.size() >= kMaxMeshVertices) {
    fail_at_line(label, line, "more than " + std::to_string(kMaxMeshVertices) + " vertices (not a collision mesh)");
  }
  m.vertices.push_back(v);
}

bool starts_with_solid(std::string_view b) {
  size_t i = 0;
  while (i < b.size() && is_space(b[i])) ++i;
  return b.substr(i, 5) == "solid";
}

uint32_t read_u32_le(const unsigned char* p) {
  return static_cast<uint32_t>(p[0]) | static_cast<uint32_t>(p[1]) << 8 | static_cast<uint32_t>(p[2]) << 16 |
         static_cast<uint32_t>(p[3]) << 24;
}

float read_f32_le(const unsigned char* p) {
  const uint32_t u = read_u32_le(p);
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}

TriangleMesh parse_binary_stl(std::string_view bytes, const std::string& label, uint32_t n) {
  TriangleMesh m;
  if (n == 0) throw std::runtime_error(label + ": binary STL with no triangles");
  if (static_cast<uint64_t>(n) * 3 > kMaxMeshVertices) {
    throw std::runtime_error(label + ": binary STL of " + std::to_string(n) + " triangles, more than " +
                             std::to_string(kMaxMeshVertices / 3) + " (not a collision mesh)");
  }
  m.vertices.reserve(static_cast<size_t>(n) * 3);
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  for (uint32_t t = 0; t < n; ++t) {
    const size_t rec = 84 + static_cast<size_t>(t) * 50;
    for (int k = 0; k < 3; ++k) {
      Vec3d v;
      for (int c = 0; c < 3; ++c) {
        const size_t at = rec + 12 + static_cast<size_t>(k) * 12 + static_cast<size_t>(c) * 4;
        v[c] = read_f32_le(b + at);
        if (!std::isfinite(v[c])) {
          throw std::runtime_error(label + ": offset " + std::to_string(at) +
                                   ": non-finite vertex coordinate in triangle " + std::to_string(t));
        }
      }
      m.vertices.push_back(v);
    }
  }
  m.triangle_count = n;
  return m;
}

TriangleMesh parse_ascii_stl(std::string_view text, const std::string& label) {
  TriangleMesh m;
  Tokens tk(text);
  if (tk.next() != "solid") fail_at_line(label, tk.line(), "ASCII STL must start with \"solid\"");
  tk.skip_line();  // the solid's name
  auto expect = [&](std::string_view want) {
    const std::string_view t = tk.next();
    if (t != want) {
      fail_at_line(label, tk.line(), "expected \"" + std::string(want) + "\", found " + (t.empty() ? "the end" : shown(t)));
    }
  };
  auto number = [&]() {
    const std::string_view t = tk.next();
    double v = 0;
    if (!parse_number(t, v)) fail_at_line(label, tk.line(), "expected a finite number, found " + (t.empty() ? "the end" : shown(t)));
    return v;
  };
  for (;;) {
    const std::string_view t = tk.next();
    if (t == "endsolid" || t.empty()) break;  // some exporters omit endsolid
    if (t != "facet") fail_at_line(label, tk.line(), "expected \"facet\" or \"endsolid\", found " + shown(t));
    expect("normal");
    for (int i = 0; i < 3; ++i) number();
    expect("outer");
    expect("loop");
    size_t n = 0;
    std::string_view w;
    while ((w = tk.next()) == "vertex") {
      const size_t line = tk.line();
      Vec3d v;
      for (double& c : v) c = number();
      add_vertex(m, v, label, line);
      ++n;
    }
    if (w != "endloop") fail_at_line(label, tk.line(), "expected \"vertex\" or \"endloop\", found " + (w.empty() ? "the end" : shown(w)));
    if (n < 3) fail_at_line(label, tk.line(), "a facet needs at least 3 vertices, this one has " + std::to_string(n));
    expect("endfacet");
    m.triangle_count += n - 2;
  }
  if (m.triangle_count == 0) fail_at_line(label, tk.line(), "ASCII STL with no facets");
  return m;
}

std::string lower_extension(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

}  // namespace

TriangleMesh parse_stl(std::string_view bytes, const std::string& label) {
  // Binary when the size matches the announced count: binary files may
  // start with "solid" too (many exporters write it into the header).
  if (bytes.size() >= 84) {
    const uint32_t n = read_u32_le(reinterpret_cast<const unsigned char*>(bytes.data()) + 80);
    if (84 + static_cast<uint64_t>(n) * 50 == bytes.size()) return parse_binary_stl(bytes, label, n);
    if (!starts_with_solid(bytes)) {
      throw std::runtime_error(label + ": not an STL: binary STL announces " + std::to_string(n) + " triangles (" +
                               std::to_string(84 + static_cast<uint64_t>(n) * 50) + " bytes) but the file has " +
                               std::to_string(bytes.size()) + " bytes, and ASCII STL starts with \"solid\"");
    }
  } else if (!starts_with_solid(bytes)) {
    throw std::runtime_error(label + ": not an STL: " + std::to_string(bytes.size()) +
                             " bytes is shorter than a binary STL header (84) and it does not start with \"solid\"");
  }
  return parse_ascii_stl(bytes, label);
}

TriangleMesh parse_obj(std::string_view text, const std::string& label) {
  std::vector<Vec3d> all;
  std::vector<bool> used;
  size_t triangles = 0;
  size_t line_no = 0;
  for (size_t b = 0; b < text.size();) {
    size_t e = text.find('\n', b);
    if (e == std::string_view::npos) e = text.size();
    const std::string_view line = text.substr(b, e - b);
    b = e + 1;
    ++line_no;
    Tokens tk(line.substr(0, std::min(line.find('#'), line.size())));
    const std::string_view key = tk.next();
    if (key == "v") {
      Vec3d v;
      for (double& c : v) {
        const std::string_view t = tk.next();
        if (!parse_number(t, c)) {
          fail_at_line(label, line_no, "vertex needs 3 finite numbers, found " + (t.empty() ? "the end of the line" : shown(t)));
        }
      }
      if (all.size() >= kMaxMeshVertices) {
        fail_at_line(label, line_no, "more than " + std::to_string(kMaxMeshVertices) + " vertices (not a collision mesh)");
      }
      all.push_back(v);
      used.push_back(false);
    } else if (key == "f") {
      size_t n = 0;
      for (std::string_view t = tk.next(); !t.empty(); t = tk.next()) {
        const std::string_view ref = t.substr(0, std::min(t.find('/'), t.size()));
        long long i = 0;
        const auto r = std::from_chars(ref.data(), ref.data() + ref.size(), i);
        if (r.ec != std::errc() || r.ptr != ref.data() + ref.size()) {
          fail_at_line(label, line_no, "bad face vertex reference " + shown(t));
        }
        // Negative: relative to the vertices so far; positive: 1-based.
        const long long count = static_cast<long long>(all.size());
        const long long index = i < 0 ? count + i : i - 1;
        if (i == 0 || index < 0 || index >= count) {
          fail_at_line(label, line_no, "face refers to vertex " + std::to_string(i) + ", but " + std::to_string(count) +
                                           " vertices are defined so far");
        }
        used[static_cast<size_t>(index)] = true;
        ++n;
      }
      if (n < 3) fail_at_line(label, line_no, "a face needs at least 3 vertices, this one has " + std::to_string(n));
      triangles += n - 2;
    }
  }
  if (triangles == 0) throw std::runtime_error(label + ": OBJ with no faces (\"f\" lines)");
  TriangleMesh m;
  m.triangle_count = triangles;
  for (size_t i = 0; i < all.size(); ++i) {
    if (used[i]) m.vertices.push_back(all[i]);
  }
  return m;
}

bool mesh_format_supported(const std::string& path) {
  const std::string e = lower_extension(path);
  return e == ".stl" || e == ".obj";
}

TriangleMesh load_mesh_file(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) throw std::runtime_error(path + ": " + std::strerror(errno));
  // A device or a FIFO named *.stl could block or never end.
  if (!S_ISREG(st.st_mode)) throw std::runtime_error(path + ": not a regular file");
  if (static_cast<uint64_t>(st.st_size) > kMaxMeshFileBytes) {
    throw std::runtime_error(path + ": " + std::to_string(st.st_size) + " bytes, more than the " +
                             std::to_string(kMaxMeshFileBytes >> 20) + " MiB a collision mesh may have");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open: " + std::strerror(errno));
  std::string bytes;
  bytes.resize(static_cast<size_t>(st.st_size));
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  bytes.resize(static_cast<size_t>(in.gcount()));
  const std::string e = lower_extension(path);
  if (e == ".stl") return parse_stl(bytes, path);
  if (e == ".obj") return parse_obj(bytes, path);
  throw std::runtime_error(path + ": unsupported mesh format \"" + e + "\" (only .stl and .obj are read)");
}

MeshLocation resolve_mesh_uri(const std::string& uri, const std::string& urdf_dir,
                              const std::vector<std::string>& package_path) {
  auto exists = [](const fs::path& p) {
    std::error_code ec;
    return fs::is_regular_file(p, ec);
  };
  auto local = [&](const std::string& p) -> MeshLocation {
    fs::path f(p);
    if (f.is_relative()) f = fs::path(urdf_dir.empty() ? "." : urdf_dir) / f;
    f = f.lexically_normal();
    if (exists(f)) return {f.string(), ""};
    return {"", f.string() + " does not exist"};
  };
  static const std::string kPackage = "package://", kFile = "file://";
  if (uri.rfind(kFile, 0) == 0) return local(uri.substr(kFile.size()));
  if (uri.rfind(kPackage, 0) != 0) {
    const size_t colon = uri.find("://");
    if (colon != std::string::npos) return {"", "unsupported URI scheme \"" + uri.substr(0, colon) + "://\""};
    return local(uri);
  }
  const std::string rest = uri.substr(kPackage.size());
  const size_t slash = rest.find('/');
  const std::string name = rest.substr(0, slash);
  const std::string inside = slash == std::string::npos ? "" : rest.substr(slash + 1);
  if (name.empty() || inside.empty()) return {"", "package URI without a package name and a path"};
  std::string searched;
  for (const std::string& dir : package_path) {
    const fs::path d(dir);
    for (const fs::path& c : {d / name / inside, d.filename() == name ? d / inside : fs::path()}) {
      if (!c.empty() && exists(c)) return {c.lexically_normal().string(), ""};
    }
    searched += (searched.empty() ? "" : ", ") + dir;
  }
  // The URDF's own package: the usual NAME/urdf/robot.urdf + NAME/meshes.
  std::error_code ec;
  for (fs::path d = fs::absolute(urdf_dir.empty() ? "." : urdf_dir, ec); !d.empty(); d = d.parent_path()) {
    if (d.filename() == name && exists(d / inside)) return {(d / inside).lexically_normal().string(), ""};
    if (d == d.parent_path()) break;
  }
  return {"", "package \"" + name + "\" not found with " + inside + " in the package path (" +
                  (searched.empty() ? std::string("empty: set ROS_PACKAGE_PATH or pass --package-path") : searched) +
                  ") nor above the URDF"};
}

std::vector<std::string> with_ros_package_path(std::vector<std::string> first) {
  const char* env = std::getenv("ROS_PACKAGE_PATH");
  const std::string all = env ? env : "";
  for (size_t b = 0; b < all.size();) {
    size_t e = all.find(':', b);
    if (e == std::string::npos) e = all.size();
    if (e > b) first.push_back(all.substr(b, e - b));
    b = e + 1;
  }
  return first;
}

std::vector<Vec3d> hull_support_points(const std::vector<Vec3d>& points, size_t max_points) {
  std::vector<Vec3d> out;
  if (points.empty() || max_points == 0) return out;
  std::vector<Vec3d> dirs = {{0, 0, -1}, {0, 0, 1}, {1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}};
  dirs.resize(std::min(dirs.size(), max_points));
  // Fibonacci sphere: evenly spread, none exactly on an axis.
  const size_t n = max_points > dirs.size() ? max_points - dirs.size() : 0;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (size_t i = 0; i < n; ++i) {
    const double z = 1.0 - (2.0 * static_cast<double>(i) + 1.0) / static_cast<double>(n);
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double a = golden * static_cast<double>(i);
    dirs.push_back({r * std::cos(a), r * std::sin(a), z});
  }
  auto dot = [](const Vec3d& a, const Vec3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; };
  const Vec3d t1{0.5773, 0.3219, 0.1132}, t2{-0.2417, 0.6389, 0.4271};  // generic, independent
  std::vector<size_t> chosen;
  for (const Vec3d& d : dirs) {
    size_t best = 0;
    for (size_t i = 1; i < points.size(); ++i) {
      const Vec3d& p = points[i];
      const Vec3d& q = points[best];
      const double a = dot(d, p), b = dot(d, q);
      if (a > b || (a == b && (dot(t1, p) > dot(t1, q) || (dot(t1, p) == dot(t1, q) && dot(t2, p) > dot(t2, q))))) {
        best = i;
      }
    }
    if (std::find_if(chosen.begin(), chosen.end(), [&](size_t c) { return points[c] == points[best]; }) == chosen.end()) {
      chosen.push_back(best);
    }
  }
  for (size_t c : chosen) out.push_back(points[c]);
  return out;
}

}  // namespace vcanoid::sim
