#include "host/operator_auth.h"

#include <sodium.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace vcanoid::host {
namespace {

void init_sodium() {
  if (sodium_init() < 0) throw std::runtime_error("libsodium: sodium_init failed");
}

bool valid_name(const std::string& n) {
  if (n.empty() || n.size() > 64) return false;
  for (char c : n) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-' && c != '.') return false;
  }
  return true;
}

}  // namespace

std::string operator_file_path() {
  if (const char* f = std::getenv("VCANOID_OPERATOR_FILE"); f && *f) return f;
  if (const char* x = std::getenv("XDG_CONFIG_HOME"); x && *x) return std::string(x) + "/vcanoid/operators";
  const char* home = std::getenv("HOME");
  return std::string(home && *home ? home : ".") + "/.config/vcanoid/operators";
}

OperatorStore::OperatorStore(std::string path) : path_(std::move(path)) {
  init_sodium();
  std::ifstream in(path_);
  if (!in) return;  // nobody enrolled yet
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream w(line);
    std::string name, hash, rest;
    if (!(w >> name >> hash) || (w >> rest) || !valid_name(name) || hash.rfind("$argon2", 0) != 0 ||
        hash.size() >= crypto_pwhash_STRBYTES) {
      throw std::runtime_error(path_ + ":" + std::to_string(n) + ": expected 'NAME $argon2id$...' (vcanoid operator enroll)");
    }
    hashes_[name] = hash;
  }
}

void OperatorStore::enroll(const std::string& name, const std::string& passphrase) {
  if (!valid_name(name)) throw std::invalid_argument("operator name '" + name + "': letters, digits, '_', '-', '.' only");
  if (passphrase.size() < kMinPassphrase) {
    throw std::invalid_argument("passphrase: at least " + std::to_string(kMinPassphrase) + " characters");
  }
  char hash[crypto_pwhash_STRBYTES];
  if (crypto_pwhash_str(hash, passphrase.data(), passphrase.size(), crypto_pwhash_OPSLIMIT_INTERACTIVE,
                        crypto_pwhash_MEMLIMIT_INTERACTIVE) != 0) {
    throw std::runtime_error("crypto_pwhash_str: out of memory");
  }
  hashes_[name] = hash;
  const std::filesystem::path p(path_);
  std::error_code ec;
  if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path(), ec);
  const std::string tmp = path_ + ".tmp";
  {
    const mode_t old = ::umask(077);
    std::ofstream out(tmp, std::ios::trunc);
    ::umask(old);
    if (!out) throw std::runtime_error(tmp + ": cannot write: " + std::strerror(errno));
    out << "# vcanoid operators: NAME and crypto_pwhash_str (argon2id) of the passphrase; never the passphrase\n";
    for (const auto& [n, h] : hashes_) out << n << " " << h << "\n";
    if (!out.flush()) throw std::runtime_error(tmp + ": write failed: " + std::strerror(errno));
  }
  ::chmod(tmp.c_str(), 0600);
  std::filesystem::rename(tmp, path_, ec);
  if (ec) throw std::runtime_error(path_ + ": cannot replace: " + ec.message());
}

bool OperatorStore::verify(const std::string& name, const std::string& passphrase) const {
  auto it = hashes_.find(name);
  if (it == hashes_.end()) {
    // The same work as a real check, so the time does not tell names apart.
    static const std::string dummy = [] {
      char h[crypto_pwhash_STRBYTES];
      if (crypto_pwhash_str(h, "x", 1, crypto_pwhash_OPSLIMIT_INTERACTIVE, crypto_pwhash_MEMLIMIT_INTERACTIVE) != 0) {
        throw std::runtime_error("crypto_pwhash_str: out of memory");
      }
      return std::string(h);
    }();
    if (crypto_pwhash_str_verify(dummy.c_str(), passphrase.data(), passphrase.size()) == 0) return false;
    return false;  // either way: the name is unknown
  }
  return crypto_pwhash_str_verify(it->second.c_str(), passphrase.data(), passphrase.size()) == 0;
}

std::string OperatorAuth::login(const std::string& name, const std::string& passphrase, int64_t now_ns) {
  if (locked(now_ns)) {
    return "login locked for " + std::to_string(static_cast<int>((locked_until_ns_ - now_ns + 999'999'999) / 1'000'000'000)) +
           " more s after " + std::to_string(kMaxFailures) + " failed attempts";
  }
  if (store_.empty()) return "no operator is enrolled (vcanoid operator enroll NAME; file " + store_.path() + ")";
  if (!store_.verify(name, passphrase)) {
    operator_.clear();
    if (++failures_ >= kMaxFailures) {
      failures_ = 0;
      locked_until_ns_ = now_ns + static_cast<int64_t>(kLockout_s * 1e9);
      return "login failed; " + std::to_string(kMaxFailures) + " failures in a row: locked for " +
             std::to_string(static_cast<int>(kLockout_s)) + " s";
    }
    return "login failed (" + std::to_string(failures_) + " of " + std::to_string(kMaxFailures) + " before lock-out)";
  }
  failures_ = 0;
  operator_ = name;
  return "";
}

std::string OperatorAuth::authorise(const std::string& action) const {
  if (authorised()) return "";
  return action + " is privileged: 'login NAME' first (an enrolled operator; docs/safety.md)";
}

}  // namespace vcanoid::host
