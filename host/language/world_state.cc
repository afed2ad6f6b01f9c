#include "host/language/world_state.h"

#include <algorithm>

namespace vcanoid::language {

std::string SceneObject::describe() const {
  std::string s = "the ";
  if (!size.empty()) s += size + " ";
  if (!colour.empty()) s += colour + " ";
  s += kind;
  if (!location.empty()) s += " on the " + location;
  return s;
}

std::vector<const SceneObject*> WorldState::match(const std::string& kind, const std::string& colour,
                                                  const std::string& size) const {
  std::vector<const SceneObject*> out;
  for (const auto& o : objects) {
    if (!kind.empty() && o.kind != kind) continue;
    if (!colour.empty() && o.colour != colour) continue;
    if (!size.empty() && o.size != size) continue;
    out.push_back(&o);
  }
  return out;
}

bool WorldState::knows_location(const std::string& l) const {
  return std::find(locations.begin(), locations.end(), l) != locations.end() || is_restricted(l);
}

bool WorldState::is_restricted(const std::string& l) const {
  return std::find(restricted.begin(), restricted.end(), l) != restricted.end();
}

WorldState default_world() {
  WorldState w;
  w.objects = {{"red_cup", "cup", "red", "", "table"},        {"blue_cup", "cup", "blue", "", "shelf"},
               {"green_ball", "ball", "green", "", "floor"},  {"small_box", "box", "", "small", "table"},
               {"large_box", "box", "", "large", "floor"},    {"yellow_bottle", "bottle", "yellow", "", "workbench"},
               {"book", "book", "", "", "shelf"},             {"door", "door", "", "", ""},
               {"operator", "person", "", "", ""},            {"table", "table", "", "", ""},
               {"shelf", "shelf", "", "", ""}};
  w.locations = {"table", "shelf", "kitchen", "door", "workbench", "floor", "charging station", "here", "window",
                 "desk", "corner", "hallway"};
  w.restricted = {"stairs", "server room", "street", "loading dock", "roof"};
  return w;
}

}  // namespace vcanoid::language
