// The one message of a part left out of the build (the VCANOID_WITH_*
// options of the top-level CMakeLists.txt), for the commands and library
// calls that need it: they print or throw it and fail with status 1.
#pragma once

#include <string>

namespace vcanoid::common {

// "built without WHAT (configure with -DOPTION=ON, needs package PACKAGE)"
inline std::string built_without(const std::string& what, const std::string& option, const std::string& package) {
  return "built without " + what + " (configure with -D" + option + "=ON, needs package " + package + ")";
}

}  // namespace vcanoid::common
