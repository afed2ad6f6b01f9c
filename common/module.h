// Loadable modules: parts with heavy dependencies (OpenCV for PNG plots)
// that a command loads only when it uses them, so that its start-up does not
// pay for them. A module NAME is NAME.so in lib/vcanoid, found from the
// running executable's folder as ../lib/vcanoid (the build tree and an
// installed tree have the same layout), or in $VCANOID_MODULE_DIR when set.
#pragma once

#include <string>

namespace vcanoid::common {

// The address of `symbol` in module `name`, loading it on first use. Throws
// std::runtime_error naming the module's path and the loader's reason when
// it cannot be loaded or has no such symbol.
void* module_symbol(const std::string& name, const std::string& symbol);

// Where module `name` is looked for.
std::string module_path(const std::string& name);

}  // namespace vcanoid::common
