#include "tests/hil/hil_support.h"

#include "trace/trace.h"
#include "common/resource.h"
#include "dbc/dbc.h"
#include "tests/support/process.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <tuple>

namespace vcanoid::hil {

bool on_vcan() {
  const char* b = std::getenv("VCANOID_HIL_BACKEND");
  return b != nullptr && std::string(b) == "vcan";
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

namespace {

// A folder of links to the robot's binaries whose vcanoid-host starts the
// sidecars, then execs the real host, and in which each binary named in
// `wrappers` is a script: its lines, then exec of the real binary.
std::string sidecar_bin(const std::string& dir, const std::vector<std::string>& sidecars,
                        const std::map<std::string, std::string>& wrappers) {
  const std::string bin = dir + "/bin", real = VCANOID_BIN_DIR;
  if (::mkdir(bin.c_str(), 0755) != 0) throw std::runtime_error("mkdir " + bin + ": " + std::strerror(errno));
  // Every vcanoid* executable but the host: the vcanoid front execs its
  // vcanoid-<command> tools from its own folder.
  for (const auto& e : std::filesystem::directory_iterator(real)) {
    const std::string exe = e.path().filename().string();
    if (exe.rfind("vcanoid", 0) != 0 || exe == "vcanoid-host" || wrappers.count(exe) || !e.is_regular_file()) continue;
    const std::string from = e.path().string(), to = bin + "/" + exe;
    if (::link(from.c_str(), to.c_str()) != 0 && ::symlink(from.c_str(), to.c_str()) != 0) {
      throw std::runtime_error("link " + from + " -> " + to + ": " + std::strerror(errno));
    }
  }
  // The binaries find their data from where they are (common/resource.h):
  // the folder above bin/ has share/vcanoid.
  const std::string share_from = real + "/../share", share_to = dir + "/share";
  if (::symlink(share_from.c_str(), share_to.c_str()) != 0) {
    throw std::runtime_error("symlink " + share_from + " -> " + share_to + ": " + std::strerror(errno));
  }
  // The launcher calls: vcanoid-host --robot R --clock C --bus NAME=SPEC ... [--script S]
  std::string sh = R"(#!/bin/sh
clock=
prev=
for a in "$@"; do
  [ "$prev" = --clock ] && clock=$a
  prev=$a
done
)";
  sh += "bin=" + real + "\n";
  for (const auto& s : sidecars) sh += "( " + s + " ) >> " + dir + "/sidecar.txt 2>&1 &\n";
  sh += "exec " + real + "/vcanoid-host \"$@\"\n";
  auto write_script = [](const std::string& path, const std::string& text) {
    std::ofstream(path) << text;
    if (::chmod(path.c_str(), 0755) != 0) throw std::runtime_error("chmod " + path + ": " + std::strerror(errno));
  };
  write_script(bin + "/vcanoid-host", sh);
  for (const auto& [exe, lines] : wrappers) {
    write_script(bin + "/" + exe, "#!/bin/sh\n" + lines + "\nexec " + real + "/" + exe + " \"$@\"\n");
  }
  return bin;
}

UpRun run(const std::string& name, const std::string& script, const std::vector<std::string>& extra, bool own_run_dir,
          const std::vector<std::string>& sidecars, const std::map<std::string, std::string>& wrappers = {}) {
  UpRun r;
  r.scratch = std::make_shared<const testing::ScratchDir>("hil-" + name);
  r.dir = r.scratch->path();
  std::ofstream(r.dir + "/script.vcs") << script;
  const std::string bin =
      sidecars.empty() && wrappers.empty() ? std::string(VCANOID_BIN_DIR) : sidecar_bin(r.dir, sidecars, wrappers);

  std::vector<std::string> args = {bin + "/vcanoid", "up", "--script", "script.vcs"};
  if (own_run_dir) args.insert(args.end(), {"--run-dir", r.dir + "/run"});
  if (std::find(extra.begin(), extra.end(), std::string("--pace")) == extra.end()) args.insert(args.end(), {"--pace", "unpaced"});
  if (on_vcan()) args.push_back("--vcan");
  args.insert(args.end(), extra.begin(), extra.end());
  const std::string out_path = r.dir + "/output.txt";
  r.exit_code = testing::wait_exit(testing::spawn(args, out_path, r.dir));
  r.output = read_file(out_path);
  return r;
}

}  // namespace

UpRun run_up(const std::string& name, const std::string& script, const std::vector<std::string>& extra) {
  return run(name, script, extra, true, {});
}

UpRun run_up_in_tmp(const std::string& name, const std::string& script, const std::vector<std::string>& extra) {
  return run(name, script, extra, false, {});
}

UpRun run_up_with(const std::string& name, const std::string& script, const std::vector<std::string>& extra,
                  const std::vector<std::string>& sidecars) {
  return run(name, script, extra, true, sidecars);
}

UpRun run_up_wrapped(const std::string& name, const std::string& script, const std::vector<std::string>& extra,
                     const std::map<std::string, std::string>& wrappers) {
  return run(name, script, extra, true, {}, wrappers);
}

std::string run_dir_of(const UpRun& r) {
  const std::string key = "  run dir  ";  // the process table's line
  const size_t at = r.output.find(key);
  if (at == std::string::npos) return "";
  const size_t b = r.output.find_first_not_of(' ', at + key.size());
  return r.output.substr(b, r.output.find_first_of(" \n", b) - b);
}

AdmittedScan scan_admitted(const std::string& recording, const std::vector<std::string>& admitted_logs) {
  const dbc::Database db = dbc::load(common::find_resource("dbc/vcanoid.dbc"));
  struct Key {
    std::string bus;
    uint32_t id;
    std::string data;
    bool operator<(const Key& o) const { return std::tie(bus, id, data) < std::tie(o.bus, o.id, o.data); }
  };
  auto key_of = [](const bus::CandumpEntry& e) {
    return Key{e.iface, e.frame.id(), std::string(reinterpret_cast<const char*>(e.frame.data), e.frame.len)};
  };
  AdmittedScan out;
  std::map<Key, std::vector<int64_t>> admitted;  // when each was admitted, in order
  for (const auto& path : admitted_logs) {
    for (const auto& e : read_candump(path)) {
      admitted[key_of(e)].push_back(e.timestamp_ns);
      ++out.admitted;
    }
  }
  for (auto& [_, times] : admitted) std::sort(times.begin(), times.end());
  std::map<Key, size_t> used;
  for (const auto& e : read_candump(recording)) {
    if (e.frame.is_error()) continue;
    const dbc::Message* m = db.find_message(e.frame.id());
    // Per-node messages: base + node, the bases 64-aligned.
    if (m == nullptr) m = db.find_message(e.frame.id() & ~0x3Fu);
    if (m == nullptr) throw std::runtime_error(recording + ": a frame the DBC does not know: " + std::to_string(e.frame.id()));
    if (m->transmitter != "HOST") continue;
    ++out.host_frames[m->name];
    const Key k = key_of(e);
    auto it = admitted.find(k);
    size_t& n = used[k];
    if (it == admitted.end() || n >= it->second.size() || it->second[n] > e.timestamp_ns) {
      if (out.unadmitted++ == 0) {
        out.first_unadmitted = e.iface + " " + m->name + " at " + std::to_string(e.timestamp_ns * 1e-9);
      }
      continue;
    }
    ++n;
  }
  return out;
}

}  // namespace vcanoid::hil
