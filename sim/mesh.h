// Collision meshes: STL and Wavefront OBJ readers, mesh URIs, and the
// bounded set of contact points a mesh gives.
//
// Why our own readers: the simulator needs only a mesh's vertices (its
// contact points are on the convex hull), and the formats that URDFs use
// for collision are small (binary STL is a count and 50-byte records; OBJ
// and ASCII STL are lines of numbers). A mesh library (assimp) would be a
// large dependency for that. The readers bound what they accept and name
// the file with the line (text) or byte offset (binary) of what is wrong.
//
// Formats:
//   binary STL: 80-byte header, uint32 LE triangle count n, then n records
//     of 50 bytes: normal (3 float32 LE), 3 vertices (9 float32 LE), a
//     uint16 attribute. The file is exactly 84 + 50 n bytes.
//       e.g. a file of 184 bytes whose bytes 80-83 are 02 00 00 00
//   ASCII STL:  solid NAME
//                 facet normal 0 0 -1
//                   outer loop
//                     vertex 0 0 0
//                     vertex 1 0 0
//                     vertex 0 1 0
//                   endloop
//                 endfacet
//               endsolid NAME
//   OBJ: "v X Y Z [W]" vertices and "f A B C ..." faces (polygons, fan
//     triangulated), each reference "V", "V/T", "V/T/N" or "V//N", 1-based
//     or negative (relative to the last vertex so far). Every other
//     statement (vt, vn, o, g, s, usemtl, mtllib, l, p, #) is skipped.
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace vcanoid::sim {

using Vec3d = std::array<double, 3>;

// Bounds on what a collision mesh may be: real collision meshes are a few
// thousand triangles; anything near these is a visual mesh or not a mesh.
constexpr size_t kMaxMeshFileBytes = 64u << 20;
constexpr size_t kMaxMeshVertices = 4u << 20;
// At most this many contact points come from the meshes of one link.
constexpr size_t kMaxMeshContactPoints = 32;

struct TriangleMesh {
  std::vector<Vec3d> vertices;  // the vertices its triangles use (binary STL: 3 per triangle)
  size_t triangle_count = 0;
};

// Parse a whole file's bytes; `label` names the file in messages. Throw
// std::runtime_error "LABEL:LINE: what" (text) or "LABEL: offset N: what"
// (binary) for malformed input, a non-finite coordinate, no triangles, or
// more than kMaxMeshVertices.
TriangleMesh parse_stl(std::string_view bytes, const std::string& label);
TriangleMesh parse_obj(std::string_view text, const std::string& label);

// True for the file names load_mesh_file reads (.stl, .obj, any case).
bool mesh_format_supported(const std::string& path);
// Reads a regular file of at most kMaxMeshFileBytes and parses it by its
// extension. Throws std::runtime_error naming the file.
TriangleMesh load_mesh_file(const std::string& path);

// Where a URDF mesh filename points. `path` is "" when it does not resolve;
// `why` then says what was searched.
struct MeshLocation {
  std::string path;
  std::string why;
};
// Resolves a URDF <mesh filename>: a plain path (relative to `urdf_dir`),
// file://PATH, or package://NAME/REST, which is the first existing
// DIR/NAME/REST (or DIR/REST when DIR itself is named NAME) over
// `package_path`, then the URDF's own package: the nearest folder above
// the URDF that is named NAME.
MeshLocation resolve_mesh_uri(const std::string& uri, const std::string& urdf_dir,
                              const std::vector<std::string>& package_path);
// `first` followed by the folders of $ROS_PACKAGE_PATH (colon-separated,
// empty entries skipped).
std::vector<std::string> with_ros_package_path(std::vector<std::string> first);

// Points of the convex hull of `points` that are extreme along a fixed set
// of `max_points` directions (the 6 axes, then a Fibonacci sphere), each
// once: a decimated hull, bounded and deterministic. Ties go to the point
// that is further along two fixed generic directions, so every point
// returned is a hull vertex. Empty for no points.
std::vector<Vec3d> hull_support_points(const std::vector<Vec3d>& points, size_t max_points = kMaxMeshContactPoints);

}  // namespace vcanoid::sim
