// The one lookup for the data vcanoid ships (robots, scenes, the protocol
// DBC, evaluation sets), in the manner of Drake's find_resource:
//
//   1. $VCANOID_DATA_DIR, when set (a folder laid out like share/vcanoid);
//   2. <prefix>/share/vcanoid, where <prefix> is the folder above the one
//      holding the running executable: the install prefix after
//      `cmake --install`, or the build tree, which the build lays out the
//      same way (build/share/vcanoid links to the source folders).
//
// No source-tree path is compiled into any binary: a binary finds its data
// from where it is, so an installed tree keeps working when the source
// folder is moved away.
//
// Resource names are relative paths under share/vcanoid, e.g.
// "models/vcanoid_humanoid/robot.json", "dbc/vcanoid.dbc",
// "language/eval_set.jsonl".
#pragma once

#include <string>
#include <vector>

namespace vcanoid::common {

// The absolute path of resource `name`. Throws std::runtime_error naming the
// resource and every folder searched when it is found in none of them.
std::string find_resource(const std::string& name);

// The folders searched, in order (for messages and `--help` texts).
std::vector<std::string> resource_roots();

// The folder holding the running executable (/proc/self/exe), or "" when it
// cannot be read. The `vcanoid` front finds its tools there, and loadable
// modules are in ../lib/vcanoid from it (build tree and install alike).
std::string executable_dir();

}  // namespace vcanoid::common
