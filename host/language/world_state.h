// What the language pipeline knows about the robot and its scene: the
// objects it can see, the places it knows, which of them are restricted,
// what it holds, and whether the e-stop is latched. Preconditions are
// checked against this.
#pragma once

#include <string>
#include <vector>

namespace vcanoid::language {

struct SceneObject {
  std::string id;      // "red_cup"
  std::string kind;    // canonical noun: "cup"
  std::string colour;  // canonical colour or ""
  std::string size;    // "small", "large" or ""
  std::string location;
  std::string describe() const;  // "the red cup on the table"
};

struct WorldState {
  std::vector<SceneObject> objects;
  std::vector<std::string> locations;   // known, allowed
  std::vector<std::string> restricted;  // known, never a destination
  std::string holding;                  // object id, "" when the hand is empty
  bool estopped = false;

  // Objects that match every given attribute ("" matches anything).
  std::vector<const SceneObject*> match(const std::string& kind, const std::string& colour,
                                        const std::string& size) const;
  bool knows_location(const std::string& l) const;
  bool is_restricted(const std::string& l) const;
};

// The default scene of `vcanoid plan` and the evaluation set: a red and a
// blue cup, a green ball, a small and a large box, a yellow bottle, a book;
// places table, shelf, kitchen, door, workbench, floor, charging station,
// here; restricted stairs, server room, street, loading dock.
WorldState default_world();

}  // namespace vcanoid::language
