#include "dbc/dbc.h"

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cctype>
#include <cstring>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <utility>

namespace vcanoid::dbc {

ParseError::ParseError(std::string file, int line, int column,
                       const std::string& message)
    : std::runtime_error(file + ":" + std::to_string(line) + ":" +
                         std::to_string(column) + ": " + message),
      file_(std::move(file)),
      line_(line),
      column_(column) {}

namespace {

// ---------------------------------------------------------------- encoding

bool valid_utf8(std::string_view s) {
  size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    size_t n = 0;
    if (c < 0x80) {
      n = 0;
    } else if ((c & 0xE0) == 0xC0 && c >= 0xC2) {
      n = 1;
    } else if ((c & 0xF0) == 0xE0) {
      n = 2;
    } else if ((c & 0xF8) == 0xF0 && c <= 0xF4) {
      n = 3;
    } else {
      return false;
    }
    if (i + n >= s.size() && n > 0) return false;
    for (size_t k = 1; k <= n; ++k) {
      if ((static_cast<unsigned char>(s[i + k]) & 0xC0) != 0x80) return false;
    }
    i += n + 1;
  }
  return true;
}

void append_utf8(std::string& out, uint32_t cp) {
  if (cp < 0x80) {
    out += static_cast<char>(cp);
  } else if (cp < 0x800) {
    out += static_cast<char>(0xC0 | (cp >> 6));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else {
    out += static_cast<char>(0xE0 | (cp >> 12));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  }
}

// Windows-1252 bytes 0x80..0x9F; the five undefined ones keep their C1 code
// point (as Windows' MultiByteToWideChar does) so no byte is lost.
constexpr uint16_t kCp1252High[32] = {
    0x20AC, 0x0081, 0x201A, 0x0192, 0x201E, 0x2026, 0x2020, 0x2021,
    0x02C6, 0x2030, 0x0160, 0x2039, 0x0152, 0x008D, 0x017D, 0x008F,
    0x0090, 0x2018, 0x2019, 0x201C, 0x201D, 0x2022, 0x2013, 0x2014,
    0x02DC, 0x2122, 0x0161, 0x203A, 0x0153, 0x009D, 0x017E, 0x0178};

std::string to_utf8(std::string_view text) {
  if (text.size() >= 3 && text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  if (valid_utf8(text)) return std::string(text);
  std::string out;
  out.reserve(text.size() + text.size() / 8);
  for (char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x80) {
      out += ch;
    } else if (c < 0xA0) {
      append_utf8(out, kCp1252High[c & 0x1FU]);
    } else {
      append_utf8(out, c);
    }
  }
  return out;
}

// ------------------------------------------------------------------ parser

bool is_ident_char(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
         (c >= '0' && c <= '9') || c == '_';
}
bool is_digit(char c) { return c >= '0' && c <= '9'; }
bool is_number_start(char c) {
  return is_digit(c) || c == '-' || c == '+' || c == '.';
}

// Statements vcanoid does not model; read up to ';' and dropped.
constexpr std::string_view kTolerated[] = {
    "EV_",          "ENVVAR_DATA_",  "SGTYPE_",       "SGTYPE_VAL_",
    "BA_DEF_SGTYPE_", "BA_SGTYPE_",  "SIG_TYPE_REF_", "SIG_GROUP_",
    "SIGTYPE_VALTYPE_", "CAT_DEF_",  "CAT_",          "FILTER",
    "BA_DEF_REL_",  "BA_REL_",       "BA_DEF_DEF_REL_", "BU_SG_REL_",
    "BU_EV_REL_",   "BU_BO_REL_",    "NS_DESC_"};

// Every statement keyword: what may follow a statement whose ';' is missing,
// and what ends a BU_ node list that goes on over several lines.
bool is_keyword(std::string_view w) {
  static constexpr std::string_view kModelled[] = {
      "VERSION", "NS_", "BS_", "BU_", "BO_", "SG_", "CM_", "BA_DEF_", "BA_DEF_DEF_", "BA_",
      "VAL_", "VAL_TABLE_", "SIG_VALTYPE_", "BO_TX_BU_", "SG_MUL_VAL_"};
  return std::find(std::begin(kModelled), std::end(kModelled), w) != std::end(kModelled) ||
         std::find(std::begin(kTolerated), std::end(kTolerated), w) != std::end(kTolerated);
}

// Vector's pseudo-message for signals that belong to no frame
// (VECTOR__INDEPENDENT_SIG_MSG), as CANdb++ and Kvaser's editor write it.
bool is_pseudo_message_id(uint32_t dbc_id) { return dbc_id == 0xC0000000U || dbc_id == 0x40000000U; }

class Parser {
 public:
  Parser(std::string_view text, std::string file, const ParseOptions& options)
      : text_(to_utf8(text)), file_(std::move(file)), options_(options) {
    db_.file = file_;
  }

  Database run() {
    while (true) {
      skip_ws();
      if (eof()) break;
      statement();
    }
    db_.index();
    return std::move(db_);
  }

 private:
  // ---- positions and errors
  bool eof() const { return pos_ >= text_.size(); }
  char peek() const { return eof() ? '\0' : text_[pos_]; }

  // Line and column of a byte offset. Statements are parsed front to back,
  // so a forward-only cache keeps this linear over the whole file.
  void position(size_t at, int& line, int& column) const {
    at = std::min(at, text_.size());
    if (at < cache_pos_) {
      cache_pos_ = 0;
      cache_line_ = 1;
      cache_line_start_ = 0;
    }
    for (size_t i = cache_pos_; i < at; ++i) {
      if (text_[i] == '\n') {
        ++cache_line_;
        cache_line_start_ = i + 1;
      }
    }
    cache_pos_ = at;
    line = cache_line_;
    column = 1;
    for (size_t i = cache_line_start_; i < at; ++i) {
      if ((static_cast<unsigned char>(text_[i]) & 0xC0) != 0x80) ++column;
    }
  }
  int line_of(size_t at) const {
    int line = 0, column = 0;
    position(at, line, column);
    return line;
  }

  std::string describe(size_t at) const {
    if (at >= text_.size()) return "end of file";
    const char c = text_[at];
    if (c == '\n' || c == '\r') return "end of line";
    if (c == '"') return "a string";
    if (is_ident_char(c) || c == '-' || c == '+') {
      size_t end = at + 1;
      while (end < text_.size() && (is_ident_char(text_[end]) || text_[end] == '.'))
        ++end;
      return "'" + text_.substr(at, std::min<size_t>(end - at, 40)) + "'";
    }
    return std::string("'") + c + "'";
  }

  [[noreturn]] void fail_at(size_t at, const std::string& expected,
                            const std::string& found) const {
    int line = 0, column = 0;
    position(at, line, column);
    throw ParseError(file_, line, column, "expected " + expected + ", found " + found);
  }
  // A deviation the parser tolerates: a warning, or in strict mode an error
  // with the same text.
  void warn(size_t at, const std::string& message) {
    int line = 0, column = 0;
    position(at, line, column);
    if (options_.strict) throw ParseError(file_, line, column, message);
    db_.warnings.push_back(file_ + ":" + std::to_string(line) + ":" + std::to_string(column) +
                           ": " + message);
  }
  // A deviation that strict mode reports as "expected X, found Y"; the
  // lenient warning adds what the parser did about it.
  void deviation(size_t at, const std::string& expected, const std::string& found,
                 const std::string& action) {
    if (options_.strict) fail_at(at, expected, found);
    warn(at, "expected " + expected + ", found " + found + "; " + action);
  }
  [[noreturn]] void fail(size_t at, const std::string& expected) const {
    fail_at(at, expected, describe(at));
  }

  // ---- lexing
  void skip_ws() { skip_space(true); }
  // Whitespace that does not end the line.
  void skip_inline_ws() { skip_space(false); }
  void skip_space(bool across_lines) {
    while (!eof()) {
      const char c = text_[pos_];
      if (c == ' ' || c == '\t' || c == '\r' ||
          (across_lines && (c == '\n' || c == '\f' || c == '\v'))) {
        ++pos_;
      } else if (c == '/' && line_comment()) {
        continue;
      } else {
        break;
      }
    }
  }
  // `// text` to the end of the line, which some generators write and
  // cantools skips: skipped up to the newline, with a warning.
  bool line_comment() {
    if (pos_ + 1 >= text_.size() || text_[pos_ + 1] != '/') return false;
    warn(pos_, "'//' comment (not DBC syntax) skipped to the end of the line");
    while (!eof() && text_[pos_] != '\n') ++pos_;
    return true;
  }
  // Whether the line from `at` holds only node names.
  bool node_names_line(size_t at) const {
    bool any = false;
    while (at < text_.size() && text_[at] != '\n') {
      const char c = text_[at];
      if (c == ' ' || c == '\t' || c == '\r') {
        ++at;
        continue;
      }
      if (!is_ident_char(c) || is_digit(c) || keyword_at(at)) return false;
      while (at < text_.size() && is_ident_char(text_[at])) ++at;
      any = true;
    }
    return any;
  }
  bool keyword_at(size_t at) const {
    size_t end = at;
    while (end < text_.size() && is_ident_char(text_[end])) ++end;
    return end > at && is_keyword(std::string_view(text_).substr(at, end - at));
  }
  // The ';' that ends a statement. Some generators leave it out: then the
  // next statement's keyword (or the end of the file) ends it, with a warning.
  void end_of_statement(const char* what) {
    const size_t end_at = pos_;  // where the ';' belongs
    skip_ws();
    if (peek() == ';') {
      ++pos_;
      return;
    }
    if (eof() || keyword_at(pos_)) {
      deviation(end_at, std::string("';' after the ") + what, describe(pos_), "the statement ends here");
      return;
    }
    fail(pos_, (std::string("';' after the ") + what).c_str());
  }

  std::string ident(const char* what) {
    skip_ws();
    if (!is_ident_char(peek())) fail(pos_, what);
    const size_t start = pos_;
    while (!eof() && is_ident_char(text_[pos_])) ++pos_;
    return text_.substr(start, pos_ - start);
  }

  // Next word without consuming it ("" if none).
  std::string peek_word() {
    skip_ws();
    size_t end = pos_;
    while (end < text_.size() && is_ident_char(text_[end])) ++end;
    return text_.substr(pos_, end - pos_);
  }

  void expect(char c, const char* what) {
    skip_ws();
    if (peek() != c) fail(pos_, what);
    ++pos_;
  }
  bool accept(char c) {
    skip_ws();
    if (peek() != c) return false;
    ++pos_;
    return true;
  }

  // A number token: [+-]?digits[.digits][(e|E)[+-]digits]
  std::string number_text(const char* what) {
    skip_ws();
    const size_t start = pos_;
    size_t p = pos_;
    if (p < text_.size() && (text_[p] == '+' || text_[p] == '-')) ++p;
    size_t digits = 0;
    while (p < text_.size() && is_digit(text_[p])) ++p, ++digits;
    if (p < text_.size() && text_[p] == '.') {
      ++p;
      while (p < text_.size() && is_digit(text_[p])) ++p, ++digits;
    }
    if (digits == 0) fail(start, what);
    if (p < text_.size() && (text_[p] == 'e' || text_[p] == 'E')) {
      size_t q = p + 1;
      if (q < text_.size() && (text_[q] == '+' || text_[q] == '-')) ++q;
      if (q < text_.size() && is_digit(text_[q])) {
        p = q;
        while (p < text_.size() && is_digit(text_[p])) ++p;
      }
    }
    if (p < text_.size() && is_ident_char(text_[p])) fail(start, what);
    pos_ = p;
    return text_.substr(start, p - start);
  }

  double number(const char* what) {
    const size_t start = pos_;
    const std::string t = number_text(what);
    errno = 0;
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (errno == ERANGE || end != t.c_str() + t.size()) {
      skip_ws();
      fail_at(start, what, "'" + t + "' (out of range)");
    }
    return v;
  }

  // An integer; a value written with a fraction or exponent must be whole.
  int64_t integer(const char* what) {
    skip_ws();
    const size_t start = pos_;
    const std::string t = number_text(what);
    errno = 0;
    char* end = nullptr;
    if (t.find_first_of(".eE") == std::string::npos) {
      if (t[0] != '-') {
        const unsigned long long u = std::strtoull(t.c_str(), &end, 10);
        if (errno == 0 && end == t.c_str() + t.size() &&
            u <= static_cast<unsigned long long>(std::numeric_limits<int64_t>::max()))
          return static_cast<int64_t>(u);
        // values up to 2^64-1 (e.g. VAL_ of a 64-bit signal) wrap to int64
        if (errno == 0 && end == t.c_str() + t.size()) return static_cast<int64_t>(u);
      } else {
        const long long s = std::strtoll(t.c_str(), &end, 10);
        if (errno == 0 && end == t.c_str() + t.size()) return s;
      }
      fail_at(start, what, "'" + t + "' (out of range)");
    }
    const double d = std::strtod(t.c_str(), &end);
    if (std::floor(d) != d || std::fabs(d) > 9.2e18) fail_at(start, what, "'" + t + "'");
    return static_cast<int64_t>(d);
  }

  uint32_t unsigned32(const char* what) {
    skip_ws();
    const size_t start = pos_;
    if (!is_digit(peek())) fail(pos_, what);
    const int64_t v = integer(what);
    if (v < 0 || v > static_cast<int64_t>(UINT32_MAX))
      fail_at(start, what, "'" + std::to_string(v) + "' (out of range)");
    return static_cast<uint32_t>(v);
  }

  std::string quoted(const char* what) {
    skip_ws();
    if (peek() != '"') fail(pos_, what);
    const size_t start = pos_;
    ++pos_;
    std::string out;
    while (true) {
      if (eof()) fail_at(start, "a closing '\"' for the string started here", "end of file");
      const char c = text_[pos_++];
      if (c == '"') break;
      if (c == '\\' && peek() == '"') {
        out += '"';
        ++pos_;
        continue;
      }
      if (c == '\r' && peek() == '\n') continue;  // CRLF inside a string -> LF
      out += c;
    }
    return out;
  }

  void skip_statement(size_t start) {
    while (true) {
      if (eof()) fail_at(start, "';' ending this statement", "end of file");
      const char c = text_[pos_];
      if (c == '"') {
        quoted("a string");
        continue;
      }
      ++pos_;
      if (c == ';') return;
    }
  }

  // ---- lookups
  // A CM_, VAL_, BA_, ... naming a message, signal or node the file never
  // defines: cantools and canmatrix ignore the item, so does the lenient
  // parser (with a warning; `what` says what is ignored). nullptr then. Items
  // on what the parser dropped on purpose (the pseudo-message, a signal with
  // a bare `m`) are ignored without a second warning.
  Message* message_ref(size_t at, uint32_t dbc_id, const char* what) {
    const auto it = db_.by_dbc_id.find(dbc_id);
    if (it != db_.by_dbc_id.end()) return &db_.messages[it->second];
    if (!is_pseudo_message_id(dbc_id))
      deviation(at, "the id of a message defined by BO_", "'" + std::to_string(dbc_id) + "'",
                std::string(what) + " ignored");
    return nullptr;
  }
  Signal* signal_ref(size_t at, Message& m, const std::string& name, const char* what) {
    for (auto& s : m.signals)
      if (s.name == name) return &s;
    if (dropped_signals_.count({m.dbc_id(), name}) == 0)
      deviation(at, "a signal of message " + m.name, "'" + name + "'", std::string(what) + " ignored");
    return nullptr;
  }
  Node* node_ref(size_t at, const std::string& name, const char* what) {
    for (auto& n : db_.nodes)
      if (n.name == name) return &n;
    deviation(at, "a node defined by BU_", "'" + name + "'", std::string(what) + " ignored");
    return nullptr;
  }

  // ---- statements
  void statement() {
    const size_t at = pos_;
    if (!is_ident_char(peek())) fail(at, "a DBC keyword");
    const std::string kw = ident("a DBC keyword");
    if (kw == "VERSION") {
      db_.version = quoted("the version string");
    } else if (kw == "NS_") {
      new_symbols(at);
    } else if (kw == "BS_") {
      bit_timing();
    } else if (kw == "BU_") {
      nodes();
    } else if (kw == "VAL_TABLE_") {
      value_table();
    } else if (kw == "BO_") {
      message(at);
    } else if (kw == "CM_") {
      comment();
    } else if (kw == "BA_DEF_") {
      attribute_definition();
    } else if (kw == "BA_DEF_DEF_") {
      attribute_default();
    } else if (kw == "BA_") {
      attribute(at);
    } else if (kw == "VAL_") {
      value_descriptions();
    } else if (kw == "SIG_VALTYPE_") {
      signal_value_type(at);
    } else if (kw == "BO_TX_BU_") {
      message_transmitters(at);
    } else if (kw == "SG_MUL_VAL_") {
      extended_multiplexing(at);
    } else if (std::find(std::begin(kTolerated), std::end(kTolerated), kw) !=
               std::end(kTolerated)) {
      skip_statement(at);
    } else {
      fail_at(at, "a DBC keyword", "'" + kw + "'");
    }
  }

  void new_symbols(size_t at) {
    const int ns_line = line_of(at);
    expect(':', "':' after NS_");
    while (true) {
      skip_ws();
      if (eof() || !is_ident_char(peek())) return;
      // The list is the indented lines after NS_; the next statement starts
      // in column 1.
      const bool line_start = pos_ == 0 || text_[pos_ - 1] == '\n';
      if (line_start && line_of(pos_) != ns_line) return;
      if (peek_word() == "BS_") return;
      ident("a symbol name");
    }
  }

  void bit_timing() {
    expect(':', "':' after BS_");
    skip_inline_ws();
    if (is_digit(peek())) {
      number("the baud rate");
      expect(':', "':' after the baud rate");
      number("BTR1");
      expect(',', "',' after BTR1");
      number("BTR2");
    }
    accept(';');
  }

  void nodes() {
    expect(':', "':' after BU_");
    bool continued = false;
    while (true) {
      skip_inline_ws();
      if (is_ident_char(peek())) {
        Node n;
        n.name = ident("a node name");
        if (std::none_of(db_.nodes.begin(), db_.nodes.end(),
                         [&](const Node& o) { return o.name == n.name; }))
          db_.nodes.push_back(std::move(n));
        continue;
      }
      if (peek() == ';') {
        ++pos_;
        skip_inline_ws();
        if (!eof() && peek() != '\n') fail(pos_, "a node name or end of line");
        return;
      }
      if (!eof() && peek() != '\n') fail(pos_, "a node name or end of line");
      // The list is one line; some writers wrap it. A next line of nothing
      // but names (none a keyword, none starting with a digit) goes on with
      // the list, as cantools reads it (canmatrix keeps the first line only).
      size_t next = pos_;
      while (next < text_.size() && std::isspace(static_cast<unsigned char>(text_[next]))) ++next;
      if (next >= text_.size() || !node_names_line(next)) return;
      pos_ = next;
      if (!continued) warn(pos_, "the BU_ node list goes on over several lines; all its nodes are kept");
      continued = true;
    }
  }

  ValueDescriptions value_pairs() {
    ValueDescriptions out;
    while (true) {
      skip_ws();
      if (peek() == ';') {
        ++pos_;
        return out;
      }
      // Some generators drop the final ';' of VAL_ lines: accept the next
      // statement keyword (or the end of the file) as the end, with a warning.
      if (eof() || (is_ident_char(peek()) && !is_digit(peek()))) {
        warn(pos_, "missing ';' at the end of the value descriptions");
        return out;
      }
      if (!is_number_start(peek())) fail(pos_, "a value or ';'");
      const int64_t v = integer("a value");
      skip_ws();
      if (peek() != '"' && (eof() || peek() == ';' || keyword_at(pos_))) {
        deviation(pos_, "the value's description string", describe(pos_),
                  "value " + std::to_string(v) + " dropped");
        continue;
      }
      out[v] = quoted("the value's description string");
    }
  }

  void value_table() {
    const std::string name = ident("the value table name");
    db_.value_tables[name] = value_pairs();
  }

  void message(size_t at) {
    Message m;
    m.line = line_of(at);
    const size_t id_at = (skip_ws(), pos_);
    const uint32_t dbc_id = unsigned32("the message id");
    m.extended = (dbc_id & 0x80000000U) != 0;
    m.id = dbc_id & 0x7FFFFFFFU;
    if (is_pseudo_message_id(dbc_id)) {
      pseudo_message(id_at, dbc_id);
      return;
    }
    if (m.id > 0x1FFFFFFFU)
      fail_at(id_at, "an 11-bit id or a 29-bit id with bit 31 set",
              "'" + std::to_string(dbc_id) + "'");
    if (!m.extended && m.id > 0x7FFU) {
      warn(id_at, "id " + std::to_string(m.id) +
                      " does not fit 11 bits and lacks the extended flag (bit 31); taken as extended");
      m.extended = true;
    }
    const uint32_t key = m.dbc_id();
    if (db_.by_dbc_id.count(key) != 0)
      fail_at(id_at, "a message id not used before",
              "'" + std::to_string(dbc_id) + "' (already " +
                  db_.messages[db_.by_dbc_id[key]].name + ")");
    m.name = ident("the message name");
    expect(':', "':' after the message name");
    const size_t len_at = (skip_ws(), pos_);
    m.length = unsigned32("the message length in bytes");
    if (m.length > 64) fail_at(len_at, "a length of 0..64 bytes", "'" + std::to_string(m.length) + "'");
    m.transmitter = ident("the transmitting node");
    while (peek_word() == "SG_") {
      const size_t sg_at = pos_;
      ident("SG_");
      signal(m, sg_at);
    }
    for (const auto& s : m.signals) {
      if (s.mux_role == MuxRole::kMultiplexed && m.multiplexor() == nullptr) {
        throw ParseError(file_, s.line, 1,
                         "expected a multiplexor signal (M) in message " + m.name +
                             " for multiplexed signal " + s.name + ", found none");
      }
    }
    db_.by_dbc_id[key] = db_.messages.size();
    if (key != dbc_id) db_.by_dbc_id[dbc_id] = db_.messages.size();  // CM_/BA_ refer to it as written
    db_.messages.push_back(std::move(m));
  }

  // BO_ 3221225472 VECTOR__INDEPENDENT_SIG_MSG: 0 Vector__XXX, with the
  // signals that belong to no frame. No frame carries it: cantools and
  // canmatrix drop it, so does vcanoid (after reading it to check its
  // syntax), and the CM_, BA_ and VAL_ on it are ignored.
  void pseudo_message(size_t id_at, uint32_t dbc_id) {
    Message m;
    m.name = ident("the message name");
    expect(':', "':' after the message name");
    m.length = unsigned32("the message length in bytes");
    m.transmitter = ident("the transmitting node");
    while (peek_word() == "SG_") {
      const size_t sg_at = pos_;
      ident("SG_");
      signal(m, sg_at);
    }
    warn(id_at, "BO_ " + std::to_string(dbc_id) + " " + m.name +
                    " is Vector's pseudo-message for signals in no frame; dropped with its " +
                    std::to_string(m.signals.size()) + " signal(s)");
  }

  void signal(Message& m, size_t at) {
    Signal s;
    s.line = line_of(at);
    const size_t name_at = (skip_ws(), pos_);
    s.name = ident("the signal name");
    if (m.find_signal(s.name) != nullptr)
      fail_at(name_at, "a signal name unique in message " + m.name, "'" + s.name + "'");
    skip_ws();
    bool bare_m = false;
    if (peek() != ':') {
      const size_t mux_at = pos_;
      const std::string mux = ident("':' or a multiplexer indicator (M, mN)");
      if (mux == "m") {
        // Multiplexed, but by which value? canmatrix drops such a signal,
        // cantools refuses the file.
        deviation(mux_at, "a multiplexer indicator (M, mN or mNM)", "'m'",
                  "signal " + s.name + " dropped (no multiplexer value)");
        bare_m = true;
      } else if (mux == "M") {
        s.mux_role = MuxRole::kMultiplexor;
      } else if (mux.size() >= 2 && mux[0] == 'm' && is_digit(mux[1])) {
        size_t i = 1;
        uint64_t v = 0;
        while (i < mux.size() && is_digit(mux[i]) && v <= UINT32_MAX) v = v * 10 + static_cast<uint64_t>(mux[i++] - '0');
        if (v > UINT32_MAX || (i != mux.size() && !(i + 1 == mux.size() && mux[i] == 'M')))
          fail_at(mux_at, "a multiplexer indicator (M, mN or mNM)", "'" + mux + "'");
        s.mux_role = MuxRole::kMultiplexed;
        s.mux_value = static_cast<uint32_t>(v);
        s.also_multiplexor = i != mux.size();
      } else {
        fail_at(mux_at, "':' or a multiplexer indicator (M, mN)", "'" + mux + "'");
      }
    }
    expect(':', "':' after the signal name");
    s.start_bit = unsigned32("the start bit");
    expect('|', "'|' after the start bit");
    const size_t len_at = (skip_ws(), pos_);
    s.length = unsigned32("the signal length in bits");
    if (s.length == 0 || s.length > 64)
      fail_at(len_at, "a signal length of 1..64 bits", "'" + std::to_string(s.length) + "'");
    expect('@', "'@' after the signal length");
    if (peek() == '0' || peek() == '1') {
      s.little_endian = peek() == '1';
      ++pos_;
    } else {
      fail(pos_, "the byte order 0 (Motorola) or 1 (Intel)");
    }
    if (peek() == '+' || peek() == '-') {
      s.is_signed = peek() == '-';
      ++pos_;
    } else {
      fail(pos_, "the value type + (unsigned) or - (signed)");
    }
    expect('(', "'(' before factor,offset");
    s.factor = number("the factor");
    expect(',', "',' after the factor");
    s.offset = number("the offset");
    expect(')', "')' after the offset");
    expect('[', "'[' before min|max");
    s.min = number("the minimum");
    expect('|', "'|' after the minimum");
    s.max = number("the maximum");
    expect(']', "']' after the maximum");
    s.unit = quoted("the unit string");
    while (true) {
      skip_inline_ws();
      if (peek() == ',') {
        ++pos_;
        continue;
      }
      if (!is_ident_char(peek())) break;
      s.receivers.push_back(ident("a receiving node"));
    }
    if (s.factor == 0) fail_at(name_at, "a non-zero factor for signal " + s.name, "0");
    if (bare_m) {
      dropped_signals_.insert({m.dbc_id(), s.name});
      return;
    }
    // A signal reaching past its payload is well-formed DBC with a defect in
    // its content: check() reports it (outside-frame), the code generator
    // refuses it, and the runtime codec reads its missing bits as 0.
    m.signals.push_back(std::move(s));
  }

  void comment() {
    skip_ws();
    if (peek() == '"') {
      db_.comment = quoted("the comment string");
    } else {
      const size_t at = pos_;
      const std::string obj = ident("BU_, BO_, SG_, EV_ or a comment string");
      std::string* target = nullptr;  // stays null for an item that is ignored
      if (obj == "BU_") {
        const size_t n_at = (skip_ws(), pos_);
        if (Node* n = node_ref(n_at, ident("a node name"), "comment")) target = &n->comment;
      } else if (obj == "BO_") {
        const size_t id_at = (skip_ws(), pos_);
        if (Message* m = message_ref(id_at, unsigned32("a message id"), "comment")) target = &m->comment;
      } else if (obj == "SG_") {
        const size_t id_at = (skip_ws(), pos_);
        Message* m = message_ref(id_at, unsigned32("a message id"), "comment");
        const size_t s_at = (skip_ws(), pos_);
        if (peek() == '"') {
          // CM_ SG_ 304 "text"; (opendbc's generated Honda files)
          deviation(s_at, "a signal name", "a string", "comment ignored");
        } else {
          const std::string name = ident("a signal name");
          if (m != nullptr)
            if (Signal* s = signal_ref(s_at, *m, name, "comment")) target = &s->comment;
        }
      } else if (obj == "EV_") {
        ident("an environment variable name");
      } else {
        fail_at(at, "BU_, BO_, SG_, EV_ or a comment string", "'" + obj + "'");
      }
      std::string text = quoted("the comment string");
      if (target != nullptr) *target = std::move(text);
    }
    end_of_statement("comment");
  }

  void attribute_definition() {
    AttributeDefinition d;
    skip_ws();
    if (peek() != '"') {
      const size_t at = pos_;
      const std::string scope = ident("BU_, BO_, SG_, EV_ or the attribute name");
      if (scope == "BU_") d.scope = AttributeScope::kNode;
      else if (scope == "BO_") d.scope = AttributeScope::kMessage;
      else if (scope == "SG_") d.scope = AttributeScope::kSignal;
      else if (scope == "EV_") d.scope = AttributeScope::kEnvVar;
      else fail_at(at, "BU_, BO_, SG_, EV_ or the attribute name", "'" + scope + "'");
    }
    d.name = quoted("the attribute name");
    const size_t type_at = (skip_ws(), pos_);
    const std::string type = ident("INT, HEX, FLOAT, STRING or ENUM");
    if (type == "INT" || type == "HEX") {
      d.type = type == "INT" ? AttributeType::kInt : AttributeType::kHex;
      d.min = number("the minimum");
      d.max = number("the maximum");
    } else if (type == "FLOAT") {
      d.type = AttributeType::kFloat;
      d.min = number("the minimum");
      d.max = number("the maximum");
    } else if (type == "STRING") {
      d.type = AttributeType::kString;
    } else if (type == "ENUM") {
      d.type = AttributeType::kEnum;
      skip_ws();
      while (peek() == '"') {
        d.enum_values.push_back(quoted("an enum value"));
        if (!accept(',')) break;
        skip_ws();
      }
    } else {
      fail_at(type_at, "INT, HEX, FLOAT, STRING or ENUM", "'" + type + "'");
    }
    expect(';', "';' after the attribute definition");
    const auto existing = std::find_if(
        db_.attribute_definitions.begin(), db_.attribute_definitions.end(),
        [&](const AttributeDefinition& o) { return o.name == d.name; });
    if (existing != db_.attribute_definitions.end()) {
      *existing = std::move(d);
    } else {
      db_.attribute_definitions.push_back(std::move(d));
    }
  }

  AttributeDefinition* definition(const std::string& name) {
    for (auto& d : db_.attribute_definitions)
      if (d.name == name) return &d;
    return nullptr;
  }

  // A value for attribute `def` (may be null: undefined attribute, kept as
  // written).
  AttributeValue attribute_value(const AttributeDefinition* def) {
    skip_ws();
    const size_t at = pos_;
    if (peek() == '"') {
      std::string s = quoted("the attribute value");
      if (def != nullptr && def->type == AttributeType::kEnum) {
        const auto it = std::find(def->enum_values.begin(), def->enum_values.end(), s);
        if (it == def->enum_values.end())
          fail_at(at, "one of the enum values of " + def->name, "'\"" + s + "\"'");
        return static_cast<int64_t>(it - def->enum_values.begin());
      }
      if (def != nullptr && def->type != AttributeType::kString) {
        // Some writers quote numbers; accept them when they are numbers.
        char* end = nullptr;
        const double d = std::strtod(s.c_str(), &end);
        if (s.empty() || end != s.c_str() + s.size())
          fail_at(at, "a number for attribute " + def->name, "'\"" + s + "\"'");
        if (def->type == AttributeType::kFloat) return d;
        if (!(std::fabs(d) < 9.2e18)) fail_at(at, "an attribute value in range", "'\"" + s + "\"'");
        return static_cast<int64_t>(d);
      }
      return s;
    }
    if (!is_number_start(peek())) fail(at, "the attribute value");
    if (def != nullptr && def->type == AttributeType::kString)
      fail(at, "a string for attribute " + def->name);
    const std::string t = number_text("the attribute value");
    const bool fractional = t.find_first_of(".eE") != std::string::npos;
    if ((def != nullptr && def->type == AttributeType::kFloat) || (def == nullptr && fractional))
      return std::strtod(t.c_str(), nullptr);
    if (fractional) {
      const double d = std::strtod(t.c_str(), nullptr);
      if (std::floor(d) != d) fail_at(at, "an integer for attribute " + def->name, "'" + t + "'");
      // 21E47483905 is inf: no integer, and casting it is undefined.
      if (!(std::fabs(d) < 9.2e18)) fail_at(at, "an attribute value in range", "'" + t + "'");
      return static_cast<int64_t>(d);
    }
    errno = 0;
    const long long v = std::strtoll(t.c_str(), nullptr, 10);
    if (errno == ERANGE) fail_at(at, "an attribute value in range", "'" + t + "'");
    return static_cast<int64_t>(v);
  }

  void attribute_default() {
    const size_t at = (skip_ws(), pos_);
    const std::string name = quoted("the attribute name");
    AttributeDefinition* def = definition(name);
    if (def == nullptr) fail_at(at, "an attribute defined by BA_DEF_", "'\"" + name + "\"'");
    def->default_value = attribute_value(def);
    expect(';', "';' after the attribute default");
  }

  void attribute(size_t stmt_at) {
    const size_t at = (skip_ws(), pos_);
    const std::string name = quoted("the attribute name");
    const AttributeDefinition* def = definition(name);
    if (def == nullptr) fail_at(at, "an attribute defined by BA_DEF_", "'\"" + name + "\"'");
    skip_ws();
    Attributes* target = &db_.attributes;
    AttributeScope scope = AttributeScope::kNetwork;
    Attributes ignored;
    if (is_ident_char(peek()) && !is_digit(peek())) {
      const size_t obj_at = pos_;
      const std::string obj = ident("BU_, BO_, SG_, EV_ or the attribute value");
      target = nullptr;  // stays null for an attribute on an undefined object
      if (obj == "BU_") {
        scope = AttributeScope::kNode;
        const size_t n_at = (skip_ws(), pos_);
        if (Node* n = node_ref(n_at, ident("a node name"), "attribute")) target = &n->attributes;
      } else if (obj == "BO_") {
        scope = AttributeScope::kMessage;
        const size_t id_at = (skip_ws(), pos_);
        if (Message* m = message_ref(id_at, unsigned32("a message id"), "attribute"))
          target = &m->attributes;
      } else if (obj == "SG_") {
        scope = AttributeScope::kSignal;
        const size_t id_at = (skip_ws(), pos_);
        Message* m = message_ref(id_at, unsigned32("a message id"), "attribute");
        const size_t s_at = (skip_ws(), pos_);
        const std::string name = ident("a signal name");
        if (m != nullptr)
          if (Signal* s = signal_ref(s_at, *m, name, "attribute")) target = &s->attributes;
      } else if (obj == "EV_") {
        scope = AttributeScope::kEnvVar;
        ident("an environment variable name");
        target = &ignored;
      } else {
        fail_at(obj_at, "BU_, BO_, SG_, EV_ or the attribute value", "'" + obj + "'");
      }
    }
    if (scope != def->scope) {
      static constexpr const char* kNames[] = {"network", "BU_", "BO_", "SG_", "EV_"};
      fail_at(at, std::string("an attribute defined for ") + kNames[static_cast<int>(scope)],
              "'\"" + name + "\"' (defined for " + kNames[static_cast<int>(def->scope)] + ")");
    }
    if (target == nullptr) {
      skip_statement(stmt_at);
      return;
    }
    (*target)[name] = attribute_value(def);
    expect(';', "';' after the attribute value");
  }

  void value_descriptions() {
    skip_ws();
    if (!is_digit(peek())) {  // VAL_ on an environment variable
      ident("a message id or environment variable name");
      value_pairs();
      return;
    }
    const size_t id_at = pos_;
    Message* m = message_ref(id_at, unsigned32("a message id"), "value descriptions");
    const size_t s_at = (skip_ws(), pos_);
    const std::string name = ident("a signal name");
    Signal* s = m == nullptr ? nullptr : signal_ref(s_at, *m, name, "value descriptions");
    ValueDescriptions values = value_pairs();
    if (s != nullptr) s->value_descriptions = std::move(values);
  }

  void signal_value_type(size_t stmt_at) {
    const size_t id_at = (skip_ws(), pos_);
    Message* m = message_ref(id_at, unsigned32("a message id"), "SIG_VALTYPE_");
    const size_t s_at = (skip_ws(), pos_);
    const std::string name = ident("a signal name");
    Signal* sp = m == nullptr ? nullptr : signal_ref(s_at, *m, name, "SIG_VALTYPE_");
    if (sp == nullptr) {
      skip_statement(stmt_at);
      return;
    }
    Signal& s = *sp;
    accept(':');
    skip_ws();
    const size_t t_at = pos_;
    const int64_t t = integer("the value type 0, 1 or 2");
    if (t < 0 || t > 2) fail_at(t_at, "the value type 0, 1 (float) or 2 (double)", "'" + std::to_string(t) + "'");
    s.value_type = static_cast<ValueType>(t);
    if ((s.value_type == ValueType::kFloat32 && s.length != 32) ||
        (s.value_type == ValueType::kFloat64 && s.length != 64))
      fail_at(t_at, "a signal of 32 bits (float) or 64 bits (double)",
              "'" + s.name + "' of " + std::to_string(s.length) + " bits");
    expect(';', "';' after SIG_VALTYPE_");
  }

  // SG_MUL_VAL_ id signal multiplexor lo-hi, lo-hi ;
  void extended_multiplexing(size_t stmt_at) {
    const size_t id_at = (skip_ws(), pos_);
    Message* mp = message_ref(id_at, unsigned32("a message id"), "SG_MUL_VAL_");
    const size_t s_at = (skip_ws(), pos_);
    const std::string name = ident("a signal name");
    Signal* sp = mp == nullptr ? nullptr : signal_ref(s_at, *mp, name, "SG_MUL_VAL_");
    const size_t x_at = (skip_ws(), pos_);
    const std::string mux = ident("the multiplexor signal name");
    const Signal* xp = sp == nullptr ? nullptr : signal_ref(x_at, *mp, mux, "SG_MUL_VAL_");
    if (xp == nullptr) {
      skip_statement(stmt_at);
      return;
    }
    Message& m = *mp;
    Signal& s = *sp;
    const Signal& x = *xp;
    if (x.mux_role != MuxRole::kMultiplexor && !x.also_multiplexor)
      fail_at(x_at, "a multiplexor signal (M or mNM) of message " + m.name, "'" + mux + "'");
    if (mux == s.name) fail_at(x_at, "a multiplexor other than the signal itself", "'" + mux + "'");
    s.mux_switch = mux;
    s.mux_ranges.clear();
    while (true) {
      skip_ws();
      const size_t lo_at = pos_;
      if (!is_digit(peek())) fail(pos_, "a value range lo-hi");
      const uint64_t lo = range_bound();
      expect('-', "'-' between the range bounds");
      skip_ws();
      if (!is_digit(peek())) fail(pos_, "the upper bound of the range");
      const uint64_t hi = range_bound();
      if (hi < lo) fail_at(lo_at, "a range with lo <= hi", std::to_string(lo) + "-" + std::to_string(hi));
      s.mux_ranges.push_back({lo, hi});
      if (accept(';')) return;
      expect(',', "',' or ';' after the range");
    }
  }
  // An unsigned decimal without sign (a '-' after it is the range separator).
  uint64_t range_bound() {
    const size_t start = pos_;
    uint64_t v = 0;
    while (!eof() && is_digit(peek())) {
      const auto d = static_cast<uint64_t>(peek() - '0');
      if (v > (UINT64_MAX - d) / 10) fail_at(start, "a value that fits 64 bits", describe(start));
      v = v * 10 + d;
      ++pos_;
    }
    return v;
  }

  void message_transmitters(size_t stmt_at) {
    const size_t id_at = (skip_ws(), pos_);
    Message* mp = message_ref(id_at, unsigned32("a message id"), "BO_TX_BU_");
    if (mp == nullptr) {
      skip_statement(stmt_at);
      return;
    }
    Message& m = *mp;
    expect(':', "':' after the message id");
    while (true) {
      skip_ws();
      if (peek() == ';') {
        ++pos_;
        return;
      }
      if (peek() == ',') {
        ++pos_;
        continue;
      }
      m.extra_transmitters.push_back(ident("a node name or ';'"));
    }
  }

  std::string text_;
  std::string file_;
  ParseOptions options_;
  size_t pos_ = 0;
  Database db_;
  // Signals dropped on purpose (bare `m`), by message dbc id and name.
  std::set<std::pair<uint32_t, std::string>> dropped_signals_;
  mutable size_t cache_pos_ = 0;
  mutable int cache_line_ = 1;
  mutable size_t cache_line_start_ = 0;
};

}  // namespace

// ----------------------------------------------------------- data helpers

const Signal* Message::find_signal(std::string_view signal_name) const {
  for (const auto& s : signals)
    if (s.name == signal_name) return &s;
  return nullptr;
}

const Signal* Message::multiplexor() const {
  for (const auto& s : signals)
    if (s.mux_role == MuxRole::kMultiplexor) return &s;
  return nullptr;
}

const Message* Database::find_message(uint32_t id, bool extended) const {
  const auto it = by_dbc_id.find(id | (extended ? 0x80000000U : 0U));
  return it == by_dbc_id.end() ? nullptr : &messages[it->second];
}

const Message* Database::find_message(std::string_view name) const {
  const auto it = by_name.find(std::string(name));
  return it == by_name.end() ? nullptr : &messages[it->second];
}

const Node* Database::find_node(std::string_view name) const {
  for (const auto& n : nodes)
    if (n.name == name) return &n;
  return nullptr;
}

const AttributeDefinition* Database::find_attribute_definition(std::string_view name) const {
  for (const auto& d : attribute_definitions)
    if (d.name == name) return &d;
  return nullptr;
}

namespace {
std::optional<AttributeValue> lookup(const Database& db, const Attributes& own,
                                     std::string_view name) {
  const auto it = own.find(name);
  if (it != own.end()) return it->second;
  const AttributeDefinition* d = db.find_attribute_definition(name);
  if (d == nullptr || !d->default_value) return std::nullopt;
  return d->default_value;
}
}  // namespace

std::optional<AttributeValue> Database::message_attribute(const Message& message,
                                                          std::string_view name) const {
  return lookup(*this, message.attributes, name);
}

std::optional<AttributeValue> Database::signal_attribute(const Signal& signal,
                                                         std::string_view name) const {
  return lookup(*this, signal.attributes, name);
}

std::optional<std::string> Database::enum_name(std::string_view attribute,
                                               const AttributeValue& value) const {
  const AttributeDefinition* d = find_attribute_definition(attribute);
  if (d == nullptr || d->type != AttributeType::kEnum) return std::nullopt;
  if (const auto* s = std::get_if<std::string>(&value)) return *s;
  const auto index = as_int(value);
  if (!index || *index < 0 || static_cast<size_t>(*index) >= d->enum_values.size())
    return std::nullopt;
  return d->enum_values[static_cast<size_t>(*index)];
}

void Database::index() {
  by_dbc_id.clear();
  by_name.clear();
  for (size_t i = 0; i < messages.size(); ++i) {
    by_dbc_id[messages[i].dbc_id()] = i;
    by_name[messages[i].name] = i;
  }
}

std::optional<int64_t> as_int(const std::optional<AttributeValue>& value) {
  if (!value) return std::nullopt;
  if (const auto* i = std::get_if<int64_t>(&*value)) return *i;
  if (const auto* d = std::get_if<double>(&*value)) return static_cast<int64_t>(*d);
  return std::nullopt;
}

std::optional<double> as_double(const std::optional<AttributeValue>& value) {
  if (!value) return std::nullopt;
  if (const auto* i = std::get_if<int64_t>(&*value)) return static_cast<double>(*i);
  if (const auto* d = std::get_if<double>(&*value)) return *d;
  return std::nullopt;
}

Database parse(std::string_view text, const std::string& file, const ParseOptions& options) {
  return Parser(text, file, options).run();
}

Database load(const std::string& path, const ParseOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw std::runtime_error("cannot open DBC file '" + path + "': " + std::strerror(errno));
  }
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) {
    throw std::runtime_error("cannot read DBC file '" + path + "': " + std::strerror(errno));
  }
  return parse(buffer.str(), path, options);
}

// ------------------------------------------------------------- bit packing

size_t segments(const Signal& signal, Segment out[kMaxSegments]) {
  if (signal.length == 0 || signal.length > 64) return 0;
  size_t n = 0;
  uint32_t remaining = signal.length;
  if (signal.little_endian) {
    uint32_t bit = signal.start_bit;
    uint32_t shift = 0;
    while (remaining > 0 && n < kMaxSegments) {
      const uint32_t lo = bit % 8;
      const uint32_t count = std::min(8 - lo, remaining);
      out[n++] = Segment{bit / 8, lo, count, shift};
      bit += count;
      shift += count;
      remaining -= count;
    }
  } else {
    uint32_t byte = signal.start_bit / 8;
    uint32_t hi = signal.start_bit % 8;
    while (remaining > 0 && n < kMaxSegments) {
      const uint32_t count = std::min(hi + 1, remaining);
      out[n++] = Segment{byte, hi + 1 - count, count, remaining - count};
      remaining -= count;
      ++byte;
      hi = 7;
    }
  }
  return n;
}

uint32_t bytes_needed(const Signal& signal) {
  Segment seg[kMaxSegments];
  const size_t n = segments(signal, seg);
  uint32_t last = 0;
  for (size_t i = 0; i < n; ++i) last = std::max(last, seg[i].byte + 1);
  return last;
}

uint64_t extract_raw(const uint8_t* data, size_t len, const Signal& signal) {
  Segment seg[kMaxSegments];
  const size_t n = segments(signal, seg);
  uint64_t raw = 0;
  for (size_t i = 0; i < n; ++i) {
    if (seg[i].byte >= len) continue;
    const uint64_t mask = (1ULL << seg[i].bit_count) - 1;
    raw |= ((static_cast<uint64_t>(data[seg[i].byte]) >> seg[i].byte_shift) & mask)
           << seg[i].value_shift;
  }
  return raw;
}

void insert_raw(uint8_t* data, size_t len, const Signal& signal, uint64_t raw) {
  Segment seg[kMaxSegments];
  const size_t n = segments(signal, seg);
  for (size_t i = 0; i < n; ++i) {
    if (seg[i].byte >= len) continue;
    const uint32_t mask = ((1U << seg[i].bit_count) - 1) << seg[i].byte_shift;
    const auto bits = static_cast<uint32_t>((raw >> seg[i].value_shift) << seg[i].byte_shift);
    data[seg[i].byte] = static_cast<uint8_t>((data[seg[i].byte] & ~mask) | (bits & mask));
  }
}

int64_t raw_min(const Signal& signal) {
  if (!signal.is_signed || signal.length == 0) return 0;
  if (signal.length >= 64) return std::numeric_limits<int64_t>::min();
  return -(int64_t{1} << (signal.length - 1));
}

uint64_t raw_max(const Signal& signal) {
  if (signal.length == 0) return 0;
  if (signal.is_signed) return (uint64_t{1} << (std::min(signal.length, 64U) - 1)) - 1;
  if (signal.length >= 64) return std::numeric_limits<uint64_t>::max();
  return (uint64_t{1} << signal.length) - 1;
}

double raw_to_physical(const Signal& signal, uint64_t raw) {
  if (signal.value_type == ValueType::kFloat32) {
    return static_cast<double>(std::bit_cast<float>(static_cast<uint32_t>(raw))) *
               signal.factor + signal.offset;
  }
  if (signal.value_type == ValueType::kFloat64) {
    return std::bit_cast<double>(raw) * signal.factor + signal.offset;
  }
  double value = 0;
  if (signal.length == 0) {
    value = 0;  // a zero-bit signal carries nothing (the parser never makes one)
  } else if (signal.is_signed && signal.length < 64) {
    const uint64_t sign = uint64_t{1} << (signal.length - 1);
    raw &= (sign << 1) - 1;
    value = static_cast<double>(static_cast<int64_t>(raw ^ sign) - static_cast<int64_t>(sign));
  } else if (signal.is_signed) {
    value = static_cast<double>(static_cast<int64_t>(raw));
  } else {
    value = static_cast<double>(raw);
  }
  return value * signal.factor + signal.offset;
}

uint64_t physical_to_raw(const Signal& signal, double physical) {
  if (std::isnan(physical)) return 0;
  const double scaled = (physical - signal.offset) / signal.factor;
  if (signal.value_type == ValueType::kFloat32) {
    return std::bit_cast<uint32_t>(static_cast<float>(scaled));
  }
  if (signal.value_type == ValueType::kFloat64) return std::bit_cast<uint64_t>(scaled);
  const double rounded = std::round(scaled);
  const auto lo = static_cast<double>(raw_min(signal));
  const auto hi = static_cast<double>(raw_max(signal));
  if (rounded <= lo) {
    const int64_t v = raw_min(signal);
    return signal.length >= 64 ? static_cast<uint64_t>(v)
                               : static_cast<uint64_t>(v) & ((uint64_t{1} << signal.length) - 1);
  }
  if (rounded >= hi) return raw_max(signal);
  if (signal.is_signed) {
    const auto v = static_cast<int64_t>(rounded);
    return signal.length >= 64 ? static_cast<uint64_t>(v)
                               : static_cast<uint64_t>(v) & ((uint64_t{1} << signal.length) - 1);
  }
  return static_cast<uint64_t>(rounded);
}

double decode_physical(const uint8_t* data, size_t len, const Signal& signal) {
  return raw_to_physical(signal, extract_raw(data, len, signal));
}

void encode_physical(uint8_t* data, size_t len, const Signal& signal, double physical) {
  insert_raw(data, len, signal, physical_to_raw(signal, physical));
}

}  // namespace vcanoid::dbc
