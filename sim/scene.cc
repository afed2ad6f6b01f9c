#include "sim/scene.h"
#include "common/resource.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <stdexcept>

namespace vcanoid::sim {
namespace {

using nlohmann::json;

[[noreturn]] void fail(const std::string& file, const std::string& what) { throw std::runtime_error(file + ": " + what); }

std::vector<double> numbers(const json& o, const char* key, size_t n_min, size_t n_max, const std::string& file,
                            const std::string& where) {
  auto it = o.find(key);
  if (it == o.end()) fail(file, where + ": missing field \"" + key + "\"");
  if (!it->is_array() || it->size() < n_min || it->size() > n_max) {
    fail(file, where + ": \"" + key + "\" must be an array of " + std::to_string(n_min) +
                   (n_min == n_max ? "" : ".." + std::to_string(n_max)) + " numbers");
  }
  std::vector<double> v;
  for (const auto& x : *it) {
    if (!x.is_number() || !std::isfinite(x.get<double>())) fail(file, where + ": \"" + key + "\" holds a non-number");
    v.push_back(x.get<double>());
  }
  return v;
}

// Uniform in [a, b] from 53 random bits: the same on every standard library.
double uniform(std::mt19937_64& rng, double a, double b) {
  const double u = static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);
  return a + (b - a) * u;
}

}  // namespace

double SceneObject::half_height_m() const {
  switch (kind) {
    case CollisionShape::Kind::kBox: return size[2] / 2;
    case CollisionShape::Kind::kSphere: return size[0];
    case CollisionShape::Kind::kCylinder: return size[1] / 2;
  }
  return 0;
}

int Scene::find(const std::string& name) const {
  for (size_t i = 0; i < objects.size(); ++i) {
    if (objects[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

Scene load_scene(const std::string& path, int64_t seed_override) {
  std::ifstream in(path);
  if (!in) fail(path, "cannot open scene file");
  std::stringstream ss;
  ss << in.rdbuf();
  json doc;
  try {
    doc = json::parse(ss.str());
  } catch (const json::parse_error& e) {
    fail(path, std::string("bad JSON: ") + e.what());
  }
  if (!doc.is_object()) fail(path, "top level must be an object");
  Scene sc;
  sc.path = path;
  if (doc.contains("seed")) {
    if (!doc["seed"].is_number_unsigned()) fail(path, "\"seed\" must be an integer >= 0");
    sc.seed = doc["seed"].get<uint64_t>();
  }
  if (seed_override >= 0) sc.seed = static_cast<uint64_t>(seed_override);
  std::mt19937_64 rng(sc.seed);
  const json& objs = doc.value("objects", json::array());
  if (!objs.is_array()) fail(path, "\"objects\" must be an array");
  for (size_t i = 0; i < objs.size(); ++i) {
    const json& o = objs[i];
    std::string where = "objects[" + std::to_string(i) + "]";
    if (!o.is_object() || !o.contains("name") || !o["name"].is_string()) fail(path, where + ": needs a \"name\" string");
    SceneObject ob;
    ob.name = o["name"].get<std::string>();
    where += " (\"" + ob.name + "\")";
    if (sc.find(ob.name) >= 0) fail(path, where + ": name used twice");
    const std::string shape = o.value("shape", "");
    std::vector<double> size;
    if (shape == "box") {
      ob.kind = CollisionShape::Kind::kBox;
      size = numbers(o, "size", 3, 3, path, where);
    } else if (shape == "sphere") {
      ob.kind = CollisionShape::Kind::kSphere;
      size = numbers(o, "size", 1, 1, path, where);
    } else if (shape == "cylinder") {
      ob.kind = CollisionShape::Kind::kCylinder;
      size = numbers(o, "size", 2, 2, path, where);
    } else {
      fail(path, where + ": \"shape\" must be box, sphere or cylinder");
    }
    for (size_t k = 0; k < size.size(); ++k) {
      if (!(size[k] > 0)) fail(path, where + ": sizes must be > 0");
      ob.size[k] = size[k];
    }
    if (o.contains("mass")) {
      if (!o["mass"].is_number() || !(o["mass"].get<double>() >= 0)) fail(path, where + ": \"mass\" must be >= 0");
      ob.mass_kg = o["mass"].get<double>();
    }
    if (o.contains("color")) {
      auto c = numbers(o, "color", 3, 3, path, where);
      for (int k = 0; k < 3; ++k) {
        if (c[k] < 0 || c[k] > 255) fail(path, where + ": \"color\" components must be 0..255");
        ob.rgb[k] = static_cast<uint8_t>(c[k]);
      }
    }
    if (o.contains("yaw")) ob.yaw_rad = numbers(o, "yaw", 1, 1, path, where)[0];
    bool z_given = false;
    if (o.contains("xyz")) {
      auto p = numbers(o, "xyz", 3, 3, path, where);
      ob.xyz = {p[0], p[1], p[2]};
      z_given = true;
    } else {
      auto p = numbers(o, "xy", 2, 2, path, where);
      ob.xyz = {p[0], p[1], 0};
    }
    if (o.contains("random")) {
      const json& r = o["random"];
      if (!r.is_object()) fail(path, where + ": \"random\" must be an object of ranges");
      const char* keys[] = {"x", "y", "yaw"};
      for (int k = 0; k < 3; ++k) {
        if (!r.contains(keys[k])) continue;
        auto range = numbers(r, keys[k], 2, 2, path, where + ".random");
        if (range[0] > range[1]) fail(path, where + ": random range \"" + keys[k] + "\" has min > max");
        const double v = uniform(rng, range[0], range[1]);
        if (k < 2) ob.xyz[k] = v;
        else ob.yaw_rad = v;
      }
    }
    if (ob.mass_kg == 0 && (ob.kind != CollisionShape::Kind::kBox || ob.yaw_rad != 0)) {
      fail(path, where + ": a static object (mass 0) must be an unrotated box");
    }
    if (!z_given) {
      double base = 0;
      const std::string on = o.value("on", "floor");
      if (on != "floor") {
        const int s = sc.find(on);
        if (s < 0) fail(path, where + ": \"on\": no earlier object \"" + on + "\"");
        base = sc.objects[s].xyz[2] + sc.objects[s].half_height_m();
      }
      ob.xyz[2] = base + ob.half_height_m();
    }
    sc.objects.push_back(ob);
  }
  return sc;
}

std::string default_scene_path() {
  return common::find_resource("models/scenes/default.json");
}

}  // namespace vcanoid::sim
