// Runs a libFuzzer harness without libFuzzer (gcc builds): every file of the
// seed corpus folders given on the command line, then a fixed set of
// generated inputs (empty, every single byte, seeded random buffers and
// mutations of the corpus). A crash, sanitizer report or abort fails the test;
// the harness itself decides what is wrong with an input.
#include <dirent.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace {

std::vector<std::string> read_corpus(const char* dir) {
  std::vector<std::string> out;
  DIR* d = ::opendir(dir);
  if (d == nullptr) return out;
  while (dirent* e = ::readdir(d)) {
    std::string name = e->d_name;
    if (name == "." || name == "..") continue;
    std::ifstream in(std::string(dir) + "/" + name, std::ios::binary);
    out.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  ::closedir(d);
  return out;
}

void run(const std::string& s) { LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(s.data()), s.size()); }

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> corpus;
  for (int i = 1; i < argc; ++i) {
    auto c = read_corpus(argv[i]);
    corpus.insert(corpus.end(), c.begin(), c.end());
  }
  size_t n = 0;
  for (const auto& c : corpus) run(c), ++n;
  run(std::string());
  for (int b = 0; b < 256; ++b) run(std::string(1, static_cast<char>(b))), ++n;
  std::mt19937 rng(12345);  // seeded: the same inputs every run
  for (int i = 0; i < 2000; ++i) {
    std::string s(rng() % 512, '\0');
    for (auto& ch : s) ch = static_cast<char>(rng());
    run(s), ++n;
  }
  for (int i = 0; i < 4000 && !corpus.empty(); ++i) {
    std::string s = corpus[rng() % corpus.size()];
    const int edits = 1 + static_cast<int>(rng() % 8);
    for (int e = 0; e < edits && !s.empty(); ++e) {
      const size_t at = rng() % s.size();
      switch (rng() % 4) {
        case 0: s[at] = static_cast<char>(rng()); break;
        case 1: s.erase(at, 1 + rng() % 16); break;
        case 2: s.insert(at, std::string(1 + rng() % 8, static_cast<char>(rng()))); break;
        case 3: s.resize(at); break;
      }
    }
    run(s), ++n;
  }
  std::printf("replayed %zu inputs (%zu from the corpus): no crash\n", n, corpus.size());
  return 0;
}
