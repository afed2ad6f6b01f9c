#include "tests/hil/hil_support.h"

#include "trace/trace.h"
#include "tests/support/process.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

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

UpRun run_up(const std::string& name, const std::string& script, const std::vector<std::string>& extra) {
  UpRun r;
  r.scratch = std::make_shared<const testing::ScratchDir>("hil-" + name);
  r.dir = r.scratch->path();
  std::ofstream(r.dir + "/script.vcs") << script;

  std::vector<std::string> args = {std::string(VCANOID_BIN_DIR) + "/vcanoid", "up", "--script", "script.vcs",
                                   "--run-dir", r.dir + "/run"};
  if (std::find(extra.begin(), extra.end(), std::string("--pace")) == extra.end()) args.insert(args.end(), {"--pace", "unpaced"});
  if (on_vcan()) args.push_back("--vcan");
  args.insert(args.end(), extra.begin(), extra.end());
  const std::string out_path = r.dir + "/output.txt";
  r.exit_code = testing::wait_exit(testing::spawn(args, out_path, r.dir));
  r.output = read_file(out_path);
  return r;
}

std::vector<bus::CandumpEntry> read_candump(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::vector<bus::CandumpEntry> out;
  std::string line;
  size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    bus::CandumpEntry e;
    bus::CandumpError err = bus::parse_candump_line(line, e);
    if (!err.ok()) throw std::runtime_error(path + ":" + std::to_string(n) + ":" + std::to_string(err.column) + ": " + err.message);
    e.timestamp_ns = trace::to_virtual_ns(e.timestamp_ns, trace::kDefaultEpochBase_s);
    e.frame.timestamp_ns = e.timestamp_ns;
    out.push_back(std::move(e));
  }
  return out;
}

size_t Csv::column(const std::string& name) const {
  for (size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return i;
  }
  throw std::runtime_error("CSV has no column " + name);
}

Csv read_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  Csv csv;
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error(path + ": empty");
  std::stringstream hs(line);
  std::string cell;
  while (std::getline(hs, cell, ',')) csv.header.push_back(cell);
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream rs(line);
    while (std::getline(rs, cell, ',')) row.push_back(std::strtod(cell.c_str(), nullptr));
    if (row.size() != csv.header.size()) throw std::runtime_error(path + ": short row");
    csv.rows.push_back(std::move(row));
  }
  return csv;
}

}  // namespace vcanoid::hil
