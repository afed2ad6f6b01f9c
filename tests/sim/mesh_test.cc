// The collision mesh readers (STL binary and ASCII, OBJ), mesh URIs and
// the decimated hull: malformed files are refused naming the file and the
// line or offset; good files give exactly their vertices.
#include "sim/mesh.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "tests/sim/mesh_files.h"
#include "tests/support/scratch.h"

namespace vcanoid::sim {
namespace {

using testing::ascii_stl;
using testing::binary_stl;
using testing::box_obj;
using testing::box_triangles;
using testing::write_file;

// The message of what `f` throws, "" when it does not throw.
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

Vec3d lowest(const std::vector<Vec3d>& v) {
  return *std::min_element(v.begin(), v.end(), [](const Vec3d& a, const Vec3d& b) { return a[2] < b[2]; });
}

TEST(MeshParse, MalformedStlIsRefusedNamingTheFileAndWhere) {
  const std::string good = ascii_stl(box_triangles({0, 0, 0}, {1, 1, 1}));
  struct Case {
    std::string text, want;
  };
  std::string bad_number = good;
  bad_number.replace(bad_number.find("vertex 0.000000 0.000000 0.000000"), 33, "vertex 0 0 zero");
  std::string two_vertices = good;
  const size_t first_vertex = two_vertices.find("      vertex");
  two_vertices.erase(first_vertex, two_vertices.find('\n', first_vertex) + 1 - first_vertex);
  for (const Case& c : {Case{bad_number, "part.stl:4: expected a finite number, found \"zero\""},
                        Case{two_vertices, "part.stl:6: a facet needs at least 3 vertices, this one has 2"},
                        Case{"solid x\n facet normal 0 0 1\n outer loop\n", "part.stl:4: expected \"vertex\" or \"endloop\", found the end"},
                        Case{"solid x\n facet normal 0 0 nan\n", "part.stl:2: expected a finite number, found \"nan\""},
                        Case{"solid x\n wall\n", "part.stl:2: expected \"facet\" or \"endsolid\", found \"wall\""},
                        Case{"solid x\nendsolid x\n", "part.stl:2: ASCII STL with no facets"},
                        Case{"", "part.stl: not an STL: 0 bytes is shorter than a binary STL header"},
                        Case{std::string(100, 'x'), "part.stl: not an STL: binary STL announces"}}) {
    const std::string e = error_of([&] { parse_stl(c.text, "part.stl"); });
    EXPECT_NE(e.find(c.want), std::string::npos) << "got: " << e << "\nwanted: " << c.want;
  }
  // Binary: one byte short, a NaN coordinate, no triangles.
  std::string bin = binary_stl(box_triangles({0, 0, 0}, {1, 1, 1}));
  EXPECT_NE(error_of([&] { parse_stl(bin.substr(0, bin.size() - 1), "part.stl"); }).find("part.stl: not an STL"),
            std::string::npos);
  std::string nan = bin;
  const float q = NAN;
  std::memcpy(&nan[84 + 50 + 12 + 4], &q, 4);  // triangle 1, vertex 0, y
  EXPECT_NE(error_of([&] { parse_stl(nan, "part.stl"); }).find("part.stl: offset 150: non-finite vertex coordinate in triangle 1"),
            std::string::npos)
      << error_of([&] { parse_stl(nan, "part.stl"); });
  EXPECT_NE(error_of([&] { parse_stl(binary_stl({}), "part.stl"); }).find("part.stl: binary STL with no triangles"),
            std::string::npos);
}

TEST(MeshParse, MalformedObjIsRefusedNamingTheFileAndLine) {
  struct Case {
    std::string text, want;
  };
  for (const Case& c : {Case{"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "part.obj:4: face refers to vertex 4, but 3 vertices"},
                        Case{"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", "part.obj:4: face refers to vertex 0"},
                        Case{"v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n", "part.obj:4: face refers to vertex -4"},
                        Case{"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "part.obj:4: a face needs at least 3 vertices, this one has 2"},
                        Case{"v 0 0\n", "part.obj:1: vertex needs 3 finite numbers, found the end of the line"},
                        Case{"# c\nv 0 inf 0\n", "part.obj:2: vertex needs 3 finite numbers, found \"inf\""},
                        Case{"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x/1\n", "part.obj:4: bad face vertex reference \"x/1\""},
                        Case{"v 0 0 0\nv 1 0 0\nv 0 1 0\n", "part.obj: OBJ with no faces"}}) {
    const std::string e = error_of([&] { parse_obj(c.text, "part.obj"); });
    EXPECT_NE(e.find(c.want), std::string::npos) << "got: " << e << "\nwanted: " << c.want;
  }
}

TEST(MeshParse, BinaryAsciiAndObjGiveTheBoxTheyHold) {
  const auto tris = box_triangles({-0.1f, -0.2f, -0.3f}, {0.1f, 0.2f, 0.3f});
  // A binary header may start with "solid": its size decides.
  const TriangleMesh b = parse_stl(binary_stl(tris, "solid lies"), "b.stl");
  EXPECT_EQ(b.triangle_count, 12u);
  EXPECT_EQ(b.vertices.size(), 36u);
  EXPECT_FLOAT_EQ(b.vertices[0][0], tris[0][0][0]);
  const TriangleMesh a = parse_stl(ascii_stl(tris), "a.stl");
  EXPECT_EQ(a.triangle_count, 12u);
  ASSERT_EQ(a.vertices.size(), 36u);
  EXPECT_NEAR(lowest(a.vertices)[2], -0.3, 1e-6);
  const TriangleMesh o = parse_obj(box_obj({-0.1f, -0.2f, -0.3f}, {0.1f, 0.2f, 0.3f}), "o.obj");
  EXPECT_EQ(o.triangle_count, 12u) << "6 quads, fan triangulated";
  EXPECT_EQ(o.vertices.size(), 8u) << "the unused vertex is not part of the surface";
  for (const Vec3d& v : o.vertices) EXPECT_NEAR(std::abs(v[2]), 0.3, 1e-6);
  // Negative (relative) references and a polygon.
  const TriangleMesh n = parse_obj("v 0 0 0\r\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 1\nf -5 -4 -3 -2\nf 1//1 2//1 5//1\n", "n.obj");
  EXPECT_EQ(n.triangle_count, 3u);
  EXPECT_EQ(n.vertices.size(), 5u);
}

TEST(MeshFile, LoadsByExtensionAndRefusesWhatIsNotAMeshFile) {
  const vcanoid::testing::ScratchDir dir("mesh");
  write_file(dir / "box.STL", binary_stl(box_triangles({0, 0, 0}, {1, 1, 1})));
  EXPECT_EQ(load_mesh_file(dir / "box.STL").triangle_count, 12u) << "upper-case extensions, as Unitree's";
  write_file(dir / "box.obj", box_obj({0, 0, 0}, {1, 1, 1}));
  EXPECT_EQ(load_mesh_file(dir / "box.obj").vertices.size(), 8u);
  EXPECT_TRUE(mesh_format_supported("a/b.Obj"));
  EXPECT_FALSE(mesh_format_supported("a/b.dae"));
  write_file(dir / "box.dae", "<COLLADA/>");
  EXPECT_NE(error_of([&] { load_mesh_file(dir / "box.dae"); }).find("unsupported mesh format \".dae\""), std::string::npos);
  std::filesystem::create_directory(dir / "folder.stl");
  EXPECT_NE(error_of([&] { load_mesh_file(dir / "folder.stl"); }).find("folder.stl: not a regular file"), std::string::npos);
  EXPECT_NE(error_of([&] { load_mesh_file(dir / "none.stl"); }).find("none.stl: No such file"), std::string::npos);
  // Over the size bound (a sparse file: nothing is written).
  write_file(dir / "huge.stl", "");
  ASSERT_EQ(::truncate((dir / "huge.stl").c_str(), static_cast<off_t>(kMaxMeshFileBytes) + 1), 0);
  EXPECT_NE(error_of([&] { load_mesh_file(dir / "huge.stl"); }).find("more than the 64 MiB"), std::string::npos);
}

TEST(MeshUri, ResolvesRelativeFileAndPackageNamesAndSaysWhatItSearched) {
  const vcanoid::testing::ScratchDir dir("mesh-uri");
  namespace fs = std::filesystem;
  fs::create_directories(dir / "robot/urdf");
  fs::create_directories(dir / "ws/bot_description/meshes");
  fs::create_directories(dir / "robot/meshes");
  write_file(dir / "ws/bot_description/meshes/a.stl", "x");
  write_file(dir / "robot/meshes/b.stl", "x");
  const std::string urdf_dir = dir / "robot/urdf";
  EXPECT_EQ(resolve_mesh_uri("../meshes/b.stl", urdf_dir, {}).path, dir / "robot/meshes/b.stl");
  EXPECT_EQ(resolve_mesh_uri("file://" + (dir / "robot/meshes/b.stl"), urdf_dir, {}).path, dir / "robot/meshes/b.stl");
  EXPECT_EQ(resolve_mesh_uri("package://bot_description/meshes/a.stl", urdf_dir, {dir / "ws"}).path,
            dir / "ws/bot_description/meshes/a.stl");
  EXPECT_EQ(resolve_mesh_uri("package://bot_description/meshes/a.stl", urdf_dir, {dir / "ws/bot_description"}).path,
            dir / "ws/bot_description/meshes/a.stl")
      << "a path entry that is the package itself";
  // The URDF's own package: robot/urdf/x.urdf with package://robot/meshes/...
  EXPECT_EQ(resolve_mesh_uri("package://robot/meshes/b.stl", urdf_dir, {}).path, dir / "robot/meshes/b.stl");
  const MeshLocation missing = resolve_mesh_uri("package://other/meshes/a.stl", urdf_dir, {dir / "ws", "/nowhere"});
  EXPECT_EQ(missing.path, "");
  EXPECT_NE(missing.why.find("package \"other\" not found with meshes/a.stl in the package path (" + (dir / "ws") +
                             ", /nowhere)"),
            std::string::npos)
      << missing.why;
  EXPECT_NE(resolve_mesh_uri("package://other/a.stl", urdf_dir, {}).why.find("set ROS_PACKAGE_PATH or pass --package-path"),
            std::string::npos);
  EXPECT_NE(resolve_mesh_uri("model://m/a.stl", urdf_dir, {}).why.find("unsupported URI scheme \"model://\""),
            std::string::npos);
  EXPECT_NE(resolve_mesh_uri("gone.stl", urdf_dir, {}).why.find("robot/urdf/gone.stl does not exist"), std::string::npos);

  ::setenv("ROS_PACKAGE_PATH", (":" + (dir / "ws") + "::/opt/ros").c_str(), 1);
  EXPECT_EQ(with_ros_package_path({"/first"}), (std::vector<std::string>{"/first", dir / "ws", "/opt/ros"}));
  ::unsetenv("ROS_PACKAGE_PATH");
  EXPECT_EQ(with_ros_package_path({}), std::vector<std::string>{});
}

TEST(MeshHull, SupportPointsAreHullVerticesBoundedAndIncludeTheLowest) {
  EXPECT_TRUE(hull_support_points({}).empty());
  // A box's 36 STL vertices (each corner several times) plus points inside.
  std::vector<Vec3d> pts;
  for (const auto& t : box_triangles({-0.1f, -0.05f, -0.02f}, {0.1f, 0.05f, 0.02f})) {
    for (const auto& v : t) pts.push_back({v[0], v[1], v[2]});
  }
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.015, 0.015);
  for (int i = 0; i < 200; ++i) pts.push_back({u(rng), u(rng), u(rng)});
  const std::vector<Vec3d> h = hull_support_points(pts);
  EXPECT_EQ(h.size(), 8u) << "exactly the box's corners";
  for (const Vec3d& p : h) {
    EXPECT_NEAR(std::abs(p[0]), 0.1, 1e-6);
    EXPECT_NEAR(std::abs(p[1]), 0.05, 1e-6);
    EXPECT_NEAR(std::abs(p[2]), 0.02, 1e-6);
  }
  // A dense sphere: bounded, deterministic, the lowest point included.
  std::vector<Vec3d> ball;
  std::normal_distribution<double> g;
  for (int i = 0; i < 20000; ++i) {
    Vec3d v{g(rng), g(rng), g(rng)};
    const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    ball.push_back({v[0] / n, v[1] / n, v[2] / n});
  }
  const std::vector<Vec3d> hb = hull_support_points(ball);
  EXPECT_LE(hb.size(), kMaxMeshContactPoints);
  EXPECT_GE(hb.size(), kMaxMeshContactPoints - 2);
  EXPECT_EQ(lowest(hb), lowest(ball));
  EXPECT_EQ(hb, hull_support_points(ball));
  EXPECT_EQ(hull_support_points(ball, 6).size(), 6u);
}

}  // namespace
}  // namespace vcanoid::sim
