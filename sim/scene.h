// A scene: objects around the robot (a table, a red cup, a blue box, a ball)
// with mass and ground contact, placed explicitly or at random from a seed.
//
// Scene file (JSON; schema in docs/sim.md):
//   {"seed": 7, "objects": [
//     {"name": "table", "shape": "box", "size": [0.6, 0.8, 0.7], "mass": 0,
//      "color": [150, 110, 70], "xy": [1.4, 0]},
//     {"name": "red_cup", "shape": "cylinder", "size": [0.04, 0.1], "mass": 0.25,
//      "color": [220, 20, 20], "xy": [1.2, 0], "on": "table"},
//     {"name": "ball", "shape": "sphere", "size": [0.08], "mass": 0.4,
//      "color": [240, 200, 30], "xy": [0.8, 0.6],
//      "random": {"x": [0.7, 0.9], "y": [0.5, 0.7], "yaw": [-1, 1]}}]}
// mass 0 makes an object static: an unrotated box whose top is a raised
// floor for everything above it (objects rest on a static table).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "sim/urdf_model.h"

namespace vcanoid::sim {

struct SceneObject {
  std::string name;
  CollisionShape::Kind kind = CollisionShape::Kind::kBox;
  Vec3d size{0, 0, 0};  // as CollisionShape::size
  double mass_kg = 0;   // 0: static
  std::array<uint8_t, 3> rgb{128, 128, 128};
  Vec3d xyz{0, 0, 0};   // centre of the shape, ground frame
  double yaw_rad = 0;
  double half_height_m() const;
};

struct Scene {
  std::string path;
  uint64_t seed = 0;
  std::vector<SceneObject> objects;
  int find(const std::string& name) const;  // -1 if unknown
};

// A shape placed in the world, for drawing (robot links and scene objects).
struct RenderShape {
  CollisionShape::Kind kind = CollisionShape::Kind::kBox;
  Mat3d R_GS{{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
  Vec3d p_GS{0, 0, 0};
  Vec3d size{0, 0, 0};
  std::array<uint8_t, 3> rgb{160, 160, 160};
  std::string owner;  // link or object name
};

// Reads a scene file; objects with "random" ranges are placed from `seed`
// (the file's "seed" unless seed_override >= 0). Throws std::runtime_error
// naming the file, the object and the problem.
Scene load_scene(const std::string& path, int64_t seed_override = -1);

// sim/models/scenes/default.json (installed or in the source tree).
std::string default_scene_path();

}  // namespace vcanoid::sim
