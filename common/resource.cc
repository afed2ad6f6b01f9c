#include "common/resource.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>

namespace vcanoid::common {
namespace fs = std::filesystem;

std::string executable_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : exe.parent_path().string();
}

std::vector<std::string> resource_roots() {
  std::vector<std::string> roots;
  if (const char* env = std::getenv("VCANOID_DATA_DIR"); env != nullptr && *env != '\0') roots.emplace_back(env);
  if (const std::string dir = executable_dir(); !dir.empty()) {
    roots.push_back((fs::path(dir).parent_path() / "share" / "vcanoid").string());
  }
  return roots;
}

std::string find_resource(const std::string& name) {
  if (name.empty() || fs::path(name).is_absolute()) {
    throw std::runtime_error("resource name must be a relative path: '" + name + "'");
  }
  const std::vector<std::string> roots = resource_roots();
  std::string searched;
  for (const std::string& root : roots) {
    const fs::path p = fs::path(root) / name;
    std::error_code ec;
    if (fs::exists(p, ec)) return fs::weakly_canonical(p, ec).string();
    searched += (searched.empty() ? "" : ", ") + root;
  }
  throw std::runtime_error("shipped data '" + name + "' not found (searched: " +
                           (searched.empty() ? std::string("nothing") : searched) +
                           "); set VCANOID_DATA_DIR to a folder laid out like share/vcanoid");
}

}  // namespace vcanoid::common
