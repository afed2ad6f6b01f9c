// Operator authorisation by passphrase (issue 20, section 6): who may do the
// privileged actions (release the e-stop, raise the speed scale or change
// the safety caps, switch a supervisor check off, flash firmware, and every
// action the grammar marks privileged).
//
// An operator enrolls once (`vcanoid operator enroll NAME`): the passphrase
// is stored only as libsodium's crypto_pwhash_str() string (argon2id, a
// random salt, the interactive cost limits), one "NAME HASH" line per
// operator in the operator file (operator_file_path()). At the console the
// operator authenticates (`login NAME`); the session stays authorised until
// `logout` or the host ends. Lock-out: kMaxFailures failed attempts in a row
// (for any name) lock every login for kLockout_s virtual seconds; a success
// resets the count. The lock-out lives in the host process: a restarted
// host starts unlocked (docs/safety.md).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace vcanoid::host {

// Where operators are stored: $VCANOID_OPERATOR_FILE, else
// $XDG_CONFIG_HOME/vcanoid/operators, else ~/.config/vcanoid/operators.
std::string operator_file_path();

// The hashed passphrase store. Throws std::runtime_error (naming the file
// and line) for a malformed file; a missing file is an empty store.
class OperatorStore {
 public:
  explicit OperatorStore(std::string path);
  const std::string& path() const { return path_; }
  bool empty() const { return hashes_.empty(); }
  bool has(const std::string& name) const { return hashes_.count(name) != 0; }
  std::vector<std::string> names() const {
    std::vector<std::string> out;
    for (const auto& [n, _] : hashes_) out.push_back(n);
    return out;
  }
  // Adds or replaces `name` and rewrites the file (mode 0600). Throws
  // std::invalid_argument for a bad name (letters, digits, '_', '-', '.')
  // or a passphrase shorter than kMinPassphrase; std::runtime_error when
  // the file cannot be written.
  void enroll(const std::string& name, const std::string& passphrase);
  // Whether `passphrase` is `name`'s (constant-time in the hash check; an
  // unknown name costs the same as a wrong passphrase).
  bool verify(const std::string& name, const std::string& passphrase) const;

  static constexpr size_t kMinPassphrase = 8;

 private:
  std::string path_;
  std::map<std::string, std::string> hashes_;
};

class OperatorAuth {
 public:
  explicit OperatorAuth(const OperatorStore& store) : store_(store) {}

  static constexpr int kMaxFailures = 5;
  static constexpr double kLockout_s = 60.0;

  // "" when `name` is now logged in; otherwise why not (wrong, locked out,
  // nobody enrolled). Never says whether the name or the passphrase was wrong.
  std::string login(const std::string& name, const std::string& passphrase, int64_t now_ns);
  void logout() { operator_.clear(); }
  bool authorised() const { return !operator_.empty(); }
  const std::string& operator_name() const { return operator_; }
  // "" when a privileged `action` may run; else the refusal for the operator.
  std::string authorise(const std::string& action) const;
  bool locked(int64_t now_ns) const { return now_ns < locked_until_ns_; }
  int failures() const { return failures_; }

 private:
  const OperatorStore& store_;
  std::string operator_;
  int failures_ = 0;
  int64_t locked_until_ns_ = 0;
};

}  // namespace vcanoid::host
