#include "common/module.h"

#include <dlfcn.h>

#include <cstdlib>
#include <stdexcept>

#include "common/resource.h"

namespace vcanoid::common {

std::string module_path(const std::string& name) {
  std::string dir;
  if (const char* env = std::getenv("VCANOID_MODULE_DIR"); env != nullptr && *env != '\0') {
    dir = env;
  } else {
    dir = executable_dir() + "/../lib/vcanoid";
  }
  return dir + "/" + name + ".so";
}

void* module_symbol(const std::string& name, const std::string& symbol) {
  const std::string path = module_path(name);
  // Never closed: the module lives as long as the process.
  void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    const char* why = ::dlerror();
    throw std::runtime_error("cannot load the module " + path + ": " + (why ? why : "unknown error"));
  }
  void* address = ::dlsym(handle, symbol.c_str());
  if (address == nullptr) {
    const char* why = ::dlerror();
    throw std::runtime_error("module " + path + " has no " + symbol + ": " + (why ? why : "null symbol"));
  }
  return address;
}

}  // namespace vcanoid::common
