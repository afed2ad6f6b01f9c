#include "dbc/dbcgen.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "common/format.h"

namespace vcanoid::dbc {
namespace {

bool is_alnum(char c) { return std::isalnum(static_cast<unsigned char>(c)) != 0; }
bool is_upper(char c) { return c >= 'A' && c <= 'Z'; }
bool is_lower(char c) { return c >= 'a' && c <= 'z'; }
char to_lower(char c) { return is_upper(c) ? static_cast<char>(c - 'A' + 'a') : c; }
char to_upper(char c) { return is_lower(c) ? static_cast<char>(c - 'a' + 'A') : c; }

const std::set<std::string>& cpp_keywords() {
  static const std::set<std::string> k = {
      "alignas", "alignof", "and", "and_eq", "asm", "auto", "bitand", "bitor", "bool",
      "break", "case", "catch", "char", "char8_t", "char16_t", "char32_t", "class",
      "compl", "concept", "const", "consteval", "constexpr", "constinit", "const_cast",
      "continue", "co_await", "co_return", "co_yield", "decltype", "default", "delete",
      "do", "double", "dynamic_cast", "else", "enum", "explicit", "export", "extern",
      "false", "float", "for", "friend", "goto", "if", "inline", "int", "long", "mutable",
      "namespace", "new", "noexcept", "not", "not_eq", "nullptr", "operator", "or",
      "or_eq", "private", "protected", "public", "register", "reinterpret_cast",
      "requires", "return", "short", "signed", "sizeof", "static", "static_assert",
      "static_cast", "struct", "switch", "template", "this", "thread_local", "throw",
      "true", "try", "typedef", "typeid", "typename", "union", "unsigned", "using",
      "virtual", "void", "volatile", "wchar_t", "while", "xor", "xor_eq", "id"};
  return k;
}

// Splits on anything that is not a letter or digit.
std::vector<std::string> words(std::string_view s) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (is_alnum(c)) {
      cur += c;
    } else if (!cur.empty()) {
      out.push_back(cur);
      cur.clear();
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

std::string fmt_double(double v) {
  if (std::isinf(v)) return v > 0 ? "(1.0 / 0.0)" : "(-1.0 / 0.0)";
  std::string s = common::format_g(v, 17);
  if (s.find_first_of(".eE") == std::string::npos) s += ".0";
  return s;
}

std::string fmt_range(double v) { return common::format_g(v, 15); }

std::string fmt_int(int64_t v) {
  if (v == std::numeric_limits<int64_t>::min()) return "(-9223372036854775807LL - 1)";
  return std::to_string(v) + "LL";
}
std::string fmt_uint(uint64_t v) { return std::to_string(v) + "ULL"; }

// Largest double not above x (x an integer as long double).
double floor_double(long double x) {
  double d = static_cast<double>(x);
  if (static_cast<long double>(d) > x) d = std::nextafter(d, -std::numeric_limits<double>::infinity());
  return d;
}
double ceil_double(long double x) {
  double d = static_cast<double>(x);
  if (static_cast<long double>(d) < x) d = std::nextafter(d, std::numeric_limits<double>::infinity());
  return d;
}

[[noreturn]] void fail(const Database& db, int line, const std::string& what) {
  throw std::runtime_error(db.file + ":" + std::to_string(line) + ": " + what);
}

struct Field {
  const Signal* sig = nullptr;
  std::string name;
  std::string ctype;
  bool is_double = false;
  bool is_float_type = false;  // SIG_VALTYPE_ float/double
  bool reject = false;
  // Integer fields: physical == raw; effective bounds and the C type's bounds.
  int64_t ilo = 0, ihi = 0, tlo = 0, thi = 0;        // signed
  uint64_t ulo = 0, uhi = 0, utlo = 0, uthi = 0;     // unsigned
  // Double fields with integer value type: allowed raw range (as doubles).
  double raw_lo = 0, raw_hi = 0;
  // Float-type fields: the DBC physical range, if given.
  bool has_phys_range = false;
  double phys_lo = 0, phys_hi = 0;
  std::string enum_name;
};

std::string uint_type(uint32_t bits) {
  if (bits <= 8) return "uint8_t";
  if (bits <= 16) return "uint16_t";
  if (bits <= 32) return "uint32_t";
  return "uint64_t";
}
uint32_t type_bits(uint32_t bits) { return bits <= 8 ? 8 : bits <= 16 ? 16 : bits <= 32 ? 32 : 64; }

Field make_field(const Database& db, const Signal& s) {
  Field f;
  f.sig = &s;
  f.name = field_name(s);
  const auto policy = db.signal_attribute(s, "VcanoidRangePolicy");
  if (policy) {
    const auto name = db.enum_name("VcanoidRangePolicy", *policy);
    f.reject = (name && *name == "reject") ||
               (std::holds_alternative<std::string>(*policy) &&
                std::get<std::string>(*policy) == "reject");
  }
  const bool dbc_range = !(s.min == 0 && s.max == 0) && s.min <= s.max;
  f.is_float_type = s.value_type != ValueType::kInteger;
  f.is_double = f.is_float_type || s.factor != 1 || s.offset != 0;
  if (f.is_float_type) {
    f.ctype = "double";
    f.has_phys_range = dbc_range;
    f.phys_lo = s.min;
    f.phys_hi = s.max;
    return f;
  }
  const long double rmin = static_cast<long double>(raw_min(s));
  const long double rmax = static_cast<long double>(raw_max(s));
  if (f.is_double) {
    f.ctype = "double";
    long double lo = rmin, hi = rmax;
    if (dbc_range) {
      const long double f_ = s.factor, o = s.offset;
      long double a = (static_cast<long double>(s.min) - o) / f_;
      long double b = (static_cast<long double>(s.max) - o) / f_;
      if (a > b) std::swap(a, b);
      // tolerate the decimal noise of DBC bounds such as 3.2767 / 0.0001
      const long double la = std::ceil(a - 1e-6L), lb = std::floor(b + 1e-6L);
      if (la <= lb && lb >= rmin && la <= rmax) {
        lo = std::max(la, rmin);
        hi = std::min(lb, rmax);
      }
    }
    f.raw_lo = ceil_double(lo) + 0.0;  // no "-0.0" in the output
    f.raw_hi = floor_double(hi) + 0.0;
    return f;
  }
  const uint32_t tb = type_bits(s.length);
  if (s.is_signed) {
    f.ctype = "int" + std::to_string(tb) + "_t";
    f.tlo = tb == 64 ? std::numeric_limits<int64_t>::min() : -(int64_t{1} << (tb - 1));
    f.thi = tb == 64 ? std::numeric_limits<int64_t>::max() : (int64_t{1} << (tb - 1)) - 1;
    f.ilo = raw_min(s);
    f.ihi = static_cast<int64_t>(raw_max(s));
    if (dbc_range) {
      const long double a = std::ceil(static_cast<long double>(s.min));
      const long double b = std::floor(static_cast<long double>(s.max));
      if (a <= b && b >= f.ilo && a <= f.ihi) {
        f.ilo = std::max<int64_t>(f.ilo, static_cast<int64_t>(std::max(a, static_cast<long double>(f.ilo))));
        f.ihi = std::min<int64_t>(f.ihi, static_cast<int64_t>(std::min(b, static_cast<long double>(f.ihi))));
      }
    }
  } else {
    f.ctype = uint_type(s.length);
    f.utlo = 0;
    f.uthi = tb == 64 ? std::numeric_limits<uint64_t>::max() : (uint64_t{1} << tb) - 1;
    f.ulo = 0;
    f.uhi = raw_max(s);
    if (dbc_range) {
      const long double a = std::max(0.0L, std::ceil(static_cast<long double>(s.min)));
      const long double b = std::floor(static_cast<long double>(s.max));
      if (a <= b && b >= 0 && a <= static_cast<long double>(f.uhi)) {
        f.ulo = static_cast<uint64_t>(a);
        if (b < static_cast<long double>(f.uhi)) f.uhi = static_cast<uint64_t>(b);
      }
    }
  }
  return f;
}

struct EnumDef {
  std::string name;
  std::string underlying;
  std::vector<std::pair<std::string, int64_t>> values;
};

EnumDef make_enum(const std::string& name, const Signal& s) {
  EnumDef e;
  e.name = name;
  int64_t lo = 0, hi = 0;
  std::set<std::string> used;
  for (const auto& [value, text] : s.value_descriptions) {
    lo = std::min(lo, value);
    hi = std::max(hi, value);
    std::string n = "k" + camel_case(text);
    if (n == "k") n = "kValue" + std::to_string(value < 0 ? -value : value);
    if (used.count(n) != 0) n += "_" + std::to_string(value < 0 ? -value : value);
    while (used.count(n) != 0) n += "_";
    used.insert(n);
    e.values.emplace_back(n, value);
  }
  if (lo >= 0) {
    e.underlying = hi <= 0xFF ? "uint8_t" : hi <= 0xFFFF ? "uint16_t" : hi <= 0xFFFFFFFFLL ? "uint32_t" : "uint64_t";
  } else {
    e.underlying = (lo >= -128 && hi <= 127) ? "int8_t"
                   : (lo >= -32768 && hi <= 32767) ? "int16_t"
                   : (lo >= INT32_MIN && hi <= INT32_MAX) ? "int32_t" : "int64_t";
  }
  return e;
}

struct MessageDef {
  const Message* msg = nullptr;
  std::string name;
  std::vector<Field> fields;  // multiplexor first
  const Field* mux = nullptr;
  bool fd = false, per_node = false, e2e = false;
  uint32_t cycle_ms = 0;
};

std::string comment_line(const Signal& s) {
  std::ostringstream o;
  o << s.name;
  if (s.mux_role == MuxRole::kMultiplexor) o << " M";
  if (s.mux_role == MuxRole::kMultiplexed) o << " m" << s.mux_value;
  o << " : " << s.start_bit << "|" << s.length << "@" << (s.little_endian ? 1 : 0)
    << (s.is_signed ? "-" : "+") << " (" << fmt_double(s.factor) << "," << fmt_double(s.offset)
    << ") [" << fmt_range(s.min) << "|" << fmt_range(s.max) << "] \"";
  for (char c : s.unit) o << ((c >= 0x20 && c < 0x7F && c != '\\') ? c : '?');
  o << "\"";
  if (s.value_type == ValueType::kFloat32) o << " float";
  if (s.value_type == ValueType::kFloat64) o << " double";
  return o.str();
}

class Emitter {
 public:
  Emitter(const Database& db, const GenOptions& opt) : db_(db), opt_(opt) {}

  GeneratedCode run() {
    build();
    GeneratedCode out;
    const bool split = !opt_.header_include.empty();
    const std::string inl = split ? "" : "inline ";
    std::string base = db_.file;
    if (const auto slash = base.find_last_of('/'); slash != std::string::npos) base = base.substr(slash + 1);

    std::ostringstream h;
    h << "// Generated by vcanoid-dbcgen from " << base << ". Do not edit.\n"
      << "// No exceptions, no heap, no OS headers: usable by the firmware core.\n"
      << "#pragma once\n\n#include <cstddef>\n#include <cstdint>\n\n#include \"dbc/e2e.h\"\n\n"
      << "namespace " << opt_.cpp_namespace << " {\n\n"
      << "using ::vcanoid::e2e::E2EReceiver;\nusing ::vcanoid::e2e::E2EStatus;\n"
      << "using ::vcanoid::e2e::e2e_crc;\n\n"
      << "// kOk: done. kSaturated: encoded, some value was clamped to its range.\n"
      << "// kOutOfRange: encode: a value of a \"reject\" signal (or a NaN) was out of\n"
      << "//   range, data untouched; decode: out is filled but some field lies outside\n"
      << "//   its DBC range. kBadLength: buffer too short (encode) or len != kLength\n"
      << "//   (decode), nothing written.\n"
      << "enum class CodecStatus : uint8_t { kOk = 0, kSaturated = 1, kOutOfRange = 2, kBadLength = 3 };\n\n";
    for (const auto& e : enums_) {
      h << "enum class " << e.name << " : " << e.underlying << " {";
      for (size_t i = 0; i < e.values.size(); ++i) {
        h << (i ? ", " : " ") << e.values[i].first << " = "
          << (e.values[i].second < 0 ? std::to_string(e.values[i].second)
                                     : std::to_string(static_cast<uint64_t>(e.values[i].second)));
      }
      h << " };\n";
    }
    if (!enums_.empty()) h << "\n";

    std::ostringstream defs;
    for (const auto& m : messages_) {
      struct_decl(h, m);
      h << "CodecStatus encode(const " << m.name << "& msg, uint8_t* data, size_t len);\n"
        << "CodecStatus decode(const uint8_t* data, size_t len, " << m.name << "& out);\n";
      if (m.e2e)
        h << "CodecStatus encode_e2e(" << m.name
          << "& msg, uint32_t data_id, uint8_t counter, uint8_t* data, size_t len);\n";
      h << "\n";
      encode_def(defs, m, inl);
      decode_def(defs, m, inl);
      if (m.e2e) e2e_def(defs, m, inl);
    }
    // Every message type in DBC order, for code (and tests) that must cover
    // all of them without naming each.
    h << "template <typename T>\nstruct MessageTag {\n  using type = T;\n};\n"
      << "inline constexpr size_t kMessageCount = " << messages_.size() << ";\n"
      << "// f(MessageTag<M>{}) for every message M, in DBC order.\n"
      << "template <typename F>\nconstexpr void for_each_message(F&& f) {\n";
    for (const auto& m : messages_) h << "  f(MessageTag<" << m.name << ">{});\n";
    if (messages_.empty()) h << "  (void)f;\n";
    h << "}\n\n";
    const std::string helpers =
        "namespace detail {\n"
        "// Round half away from zero without libm.\n" +
        inl + "double round_nearest(double r) {\n"
        "  if (!(r > -4.0e18 && r < 4.0e18)) return r;  // already integral at this size\n"
        "  const double t = static_cast<double>(static_cast<int64_t>(r));\n"
        "  if (r - t >= 0.5) return t + 1.0;\n"
        "  if (t - r >= 0.5) return t - 1.0;\n"
        "  return t;\n"
        "}\n" + inl + "uint32_t float_bits(float f) {\n"
        "  uint32_t u = 0;\n  __builtin_memcpy(&u, &f, sizeof u);\n  return u;\n}\n" +
        inl + "uint64_t double_bits(double d) {\n"
        "  uint64_t u = 0;\n  __builtin_memcpy(&u, &d, sizeof u);\n  return u;\n}\n" +
        inl + "float bits_float(uint32_t u) {\n"
        "  float f = 0;\n  __builtin_memcpy(&f, &u, sizeof f);\n  return f;\n}\n" +
        inl + "double bits_double(uint64_t u) {\n"
        "  double d = 0;\n  __builtin_memcpy(&d, &u, sizeof d);\n  return d;\n}\n"
        "}  // namespace detail\n\n";
    if (split) {
      std::ostringstream c;
      c << "// Generated by vcanoid-dbcgen from " << base << ". Do not edit.\n"
        << "#include \"" << opt_.header_include << "\"\n\n"
        << "namespace " << opt_.cpp_namespace << " {\n\n"
        << "#pragma GCC diagnostic push\n#pragma GCC diagnostic ignored \"-Wunused-function\"\n"
        << "namespace {\n" << helpers << "}  // namespace\n"
        << "#pragma GCC diagnostic pop\n\n"
        << defs.str() << "}  // namespace " << opt_.cpp_namespace << "\n";
      out.source = c.str();
    } else {
      h << helpers << defs.str();
    }
    h << "}  // namespace " << opt_.cpp_namespace << "\n";
    out.header = h.str();
    return out;
  }

 private:
  void build() {
    std::set<std::string> used = {"CodecStatus", "E2EReceiver", "E2EStatus", "detail", "MessageTag"};
    for (const auto& msg : db_.messages) {
      MessageDef m;
      m.msg = &msg;
      m.name = camel_case(msg.name);
      if (m.name.empty() || std::isdigit(static_cast<unsigned char>(m.name[0]))) m.name = "Msg" + m.name;
      if (used.count(m.name) != 0) m.name += std::to_string(msg.id);
      used.insert(m.name);
      const auto fmt = db_.message_attribute(msg, "VFrameFormat");
      if (fmt) {
        const auto n = db_.enum_name("VFrameFormat", *fmt);
        m.fd = n && n->size() >= 3 && n->substr(n->size() - 3) == "_FD";
      }
      m.cycle_ms = static_cast<uint32_t>(std::max<int64_t>(0, as_int(db_.message_attribute(msg, "GenMsgCycleTime")).value_or(0)));
      m.per_node = as_int(db_.message_attribute(msg, "VcanoidPerNode")).value_or(0) != 0;
      m.e2e = as_int(db_.message_attribute(msg, "VcanoidE2E")).value_or(0) != 0;
      std::set<std::string> fields_used;
      std::vector<Field> fields;
      for (const auto& s : msg.signals) {
        if (bytes_needed(s) > msg.length)
          fail(db_, s.line, "signal " + msg.name + "." + s.name + " reaches past the " +
                                std::to_string(msg.length) + "-byte payload");
        if (s.also_multiplexor && (s.factor != 1 || s.offset != 0 || s.is_signed || s.value_type != ValueType::kInteger))
          fail(db_, s.line, "multiplexor " + msg.name + "." + s.name + " must be a plain integer");
        Field f = make_field(db_, s);
        if (fields_used.count(f.name) != 0 || f.name == "k") f.name += "_" + std::to_string(fields.size());
        fields_used.insert(f.name);
        if (!s.value_descriptions.empty()) {
          std::string en = m.name + camel_case(s.name);
          while (used.count(en) != 0) en += "Values";
          used.insert(en);
          enums_.push_back(make_enum(en, s));
          f.enum_name = en;
        }
        if (s.mux_role == MuxRole::kMultiplexor) {
          if (f.is_double) fail(db_, s.line, "multiplexor " + msg.name + "." + s.name + " must be a plain integer");
          fields.insert(fields.begin(), f);
        } else {
          fields.push_back(f);
        }
      }
      // Extended multiplexing: every multiplexed signal names its switch
      // (SG_MUL_VAL_); switches are decoded before the signals they select.
      const bool extended_mux = std::any_of(msg.signals.begin(), msg.signals.end(),
                                            [](const Signal& x) { return x.also_multiplexor; }) ||
                                std::any_of(msg.signals.begin(), msg.signals.end(),
                                            [](const Signal& x) { return !x.mux_switch.empty(); });
      if (extended_mux) {
        for (const auto& s : msg.signals)
          if (s.mux_role == MuxRole::kMultiplexed && s.mux_switch.empty())
            fail(db_, s.line, "signal " + msg.name + "." + s.name +
                                  ": extended multiplexing needs an SG_MUL_VAL_ naming its multiplexor");
        const auto rank = [&](const Signal& x) {
          int r = 0;
          const Signal* cur = &x;
          while (cur->mux_role == MuxRole::kMultiplexed) {
            if (++r > 64) fail(db_, x.line, "signal " + msg.name + "." + x.name + ": multiplexor cycle");
            cur = msg.find_signal(cur->mux_switch);
          }
          return (x.mux_role == MuxRole::kMultiplexor || x.also_multiplexor) ? r : 1000;
        };
        std::stable_sort(fields.begin(), fields.end(),
                         [&](const Field& a, const Field& b) { return rank(*a.sig) < rank(*b.sig); });
      }
      m.fields = std::move(fields);
      if (!m.fields.empty() && m.fields.front().sig->mux_role == MuxRole::kMultiplexor) m.mux = &m.fields.front();
      if (m.e2e) {
        const Signal* crc = msg.find_signal("E2E_CRC");
        const Signal* ctr = msg.find_signal("E2E_COUNTER");
        if (crc == nullptr || !crc->little_endian || crc->start_bit != 0 || crc->length != 8 ||
            crc->is_signed || ctr == nullptr || ctr->length != 4 || ctr->is_signed ||
            crc->factor != 1 || crc->offset != 0 || ctr->factor != 1 || ctr->offset != 0 ||
            crc->mux_role == MuxRole::kMultiplexed || ctr->mux_role == MuxRole::kMultiplexed)
          fail(db_, msg.line, "message " + msg.name +
                                  " has VcanoidE2E = 1 but no E2E_CRC : 0|8@1+ and 4-bit E2E_COUNTER");
      }
      messages_.push_back(std::move(m));
    }
    // Fix the mux pointers after the vector settled.
    for (auto& m : messages_)
      m.mux = (!m.fields.empty() && m.fields.front().sig->mux_role == MuxRole::kMultiplexor) ? &m.fields.front() : nullptr;
  }

  void struct_decl(std::ostringstream& h, const MessageDef& m) const {
    const Message& msg = *m.msg;
    if (!msg.comment.empty()) h << "// " << one_line(msg.comment) << "\n";
    h << "// BO_ " << msg.dbc_id() << " " << msg.name << ": " << msg.length << " " << msg.transmitter << "\n";
    h << "struct " << m.name << " {\n";
    char idbuf[32];
    std::snprintf(idbuf, sizeof idbuf, "0x%X", msg.id);
    h << "  static constexpr uint32_t kId = " << idbuf << "U;\n"
      << "  static constexpr bool kExtended = " << (msg.extended ? "true" : "false") << ";\n"
      << "  static constexpr uint8_t kLength = " << msg.length << ";\n"
      << "  static constexpr bool kFd = " << (m.fd ? "true" : "false") << ";\n"
      << "  static constexpr uint32_t kCycleTime_ms = " << m.cycle_ms << ";\n"
      << "  static constexpr bool kPerNode = " << (m.per_node ? "true" : "false") << ";\n"
      << "  static constexpr bool kE2E = " << (m.e2e ? "true" : "false") << ";\n"
      << "  static constexpr const char* kName = \"" << msg.name << "\";\n";
    if (m.per_node)
      h << "  static constexpr uint32_t id(uint8_t node) { return kId + node; }\n";
    for (const auto& f : m.fields) {
      h << "  " << f.ctype << " " << f.name << " = 0;  // " << comment_line(*f.sig);
      if (f.reject) h << " reject";
      if (!f.enum_name.empty()) h << ", values: " << f.enum_name;
      h << "\n";
    }
    h << "};\n";
  }

  static std::string one_line(const std::string& s) {
    std::string o;
    for (char c : s) o += (c == '\n' || c == '\r') ? ' ' : c;
    return o;
  }

  // raw -> payload bytes of buf
  static void put_bits(std::ostringstream& o, const Signal& s, const std::string& ind) {
    Segment seg[kMaxSegments];
    const size_t n = segments(s, seg);
    for (size_t i = 0; i < n; ++i) {
      const unsigned mask = ((1U << seg[i].bit_count) - 1U) << seg[i].byte_shift;
      char mbuf[16];
      std::snprintf(mbuf, sizeof mbuf, "0x%02XU", mask);
      std::string bits = "raw";
      if (seg[i].value_shift) bits = "(raw >> " + std::to_string(seg[i].value_shift) + ")";
      o << ind << "buf[" << seg[i].byte << "] = static_cast<uint8_t>(";
      if (mask == 0xFFU) {
        o << bits << " & 0xFFU);\n";
        continue;
      }
      o << "(buf[" << seg[i].byte << "] & ~" << mbuf << ") | ((static_cast<unsigned>(" << bits << ")";
      if (seg[i].byte_shift) o << " << " << seg[i].byte_shift;
      o << ") & " << mbuf << "));\n";
    }
  }
  static void get_bits(std::ostringstream& o, const Signal& s, const std::string& ind) {
    Segment seg[kMaxSegments];
    const size_t n = segments(s, seg);
    o << ind << "uint64_t raw = 0;\n";
    for (size_t i = 0; i < n; ++i) {
      char mbuf[16];
      std::snprintf(mbuf, sizeof mbuf, "0x%02XU", (1U << seg[i].bit_count) - 1U);
      o << ind << "raw |= static_cast<uint64_t>(";
      if (seg[i].bit_count == 8) {
        o << "data[" << seg[i].byte << "])";
      } else {
        o << "(static_cast<unsigned>(data[" << seg[i].byte << "])";
        if (seg[i].byte_shift) o << " >> " << seg[i].byte_shift;
        o << ") & " << mbuf << ")";
      }
      if (seg[i].value_shift) o << " << " << seg[i].value_shift;
      o << ";\n";
    }
  }
  static std::string raw_mask(const Signal& s) {
    return s.length >= 64 ? "0xFFFFFFFFFFFFFFFFULL" : fmt_uint((uint64_t{1} << s.length) - 1);
  }
  static std::string sign_extend_expr(const Signal& s) {
    if (s.length >= 64) return "static_cast<int64_t>(raw)";
    const uint64_t sign = uint64_t{1} << (s.length - 1);
    return "static_cast<int64_t>(raw ^ " + fmt_uint(sign) + ") - " + fmt_int(static_cast<int64_t>(sign));
  }

  void encode_field(std::ostringstream& o, const Field& f, const std::string& ind) const {
    const Signal& s = *f.sig;
    const std::string sat = f.reject ? "return CodecStatus::kOutOfRange;"
                                     : "status = CodecStatus::kSaturated;";
    o << ind << "{  // " << comment_line(s) << "\n";
    const std::string in = ind + "  ";
    if (f.is_float_type) {
      o << in << "double v = msg." << f.name << ";\n"
        << in << "if (v != v) return CodecStatus::kOutOfRange;  // NaN never encodes\n";
      if (f.has_phys_range) {
        o << in << "if (v < " << fmt_double(f.phys_lo) << " || v > " << fmt_double(f.phys_hi) << ") {\n";
        if (f.reject) {
          o << in << "  return CodecStatus::kOutOfRange;\n";
        } else {
          o << in << "  v = v < " << fmt_double(f.phys_lo) << " ? " << fmt_double(f.phys_lo) << " : "
            << fmt_double(f.phys_hi) << ";\n"
            << in << "  status = CodecStatus::kSaturated;\n";
        }
        o << in << "}\n";
      }
      std::string scaled = "v";
      if (s.offset != 0) scaled = "(" + scaled + " - " + fmt_double(s.offset) + ")";
      if (s.factor != 1) scaled = scaled + " / " + fmt_double(s.factor);
      if (s.value_type == ValueType::kFloat32)
        o << in << "const uint64_t raw = detail::float_bits(static_cast<float>(" << scaled << "));\n";
      else
        o << in << "const uint64_t raw = detail::double_bits(" << scaled << ");\n";
    } else if (f.is_double) {
      std::string scaled = "v";
      if (s.offset != 0) scaled = "(" + scaled + " - " + fmt_double(s.offset) + ")";
      if (s.factor != 1) scaled = scaled + " / " + fmt_double(s.factor);
      o << in << "const double v = msg." << f.name << ";\n"
        << in << "if (v != v) return CodecStatus::kOutOfRange;  // NaN never encodes\n"
        << in << "double r = detail::round_nearest(" << scaled << ");\n"
        << in << "if (r < " << fmt_double(f.raw_lo) << " || r > " << fmt_double(f.raw_hi) << ") {\n";
      if (f.reject) {
        o << in << "  return CodecStatus::kOutOfRange;\n";
      } else {
        o << in << "  r = r < " << fmt_double(f.raw_lo) << " ? " << fmt_double(f.raw_lo) << " : "
          << fmt_double(f.raw_hi) << ";\n"
          << in << "  status = CodecStatus::kSaturated;\n";
      }
      o << in << "}\n";
      if (s.is_signed)
        o << in << "const uint64_t raw = static_cast<uint64_t>(static_cast<int64_t>(r)) & " << raw_mask(s) << ";\n";
      else
        o << in << "const uint64_t raw = static_cast<uint64_t>(r);\n";
    } else {
      o << in << f.ctype << " v = msg." << f.name << ";\n";
      std::vector<std::pair<std::string, std::string>> checks;  // condition, bound
      if (s.is_signed) {
        if (f.ilo > f.tlo) checks.emplace_back("v < static_cast<" + f.ctype + ">(" + fmt_int(f.ilo) + ")", "static_cast<" + f.ctype + ">(" + fmt_int(f.ilo) + ")");
        if (f.ihi < f.thi) checks.emplace_back("v > static_cast<" + f.ctype + ">(" + fmt_int(f.ihi) + ")", "static_cast<" + f.ctype + ">(" + fmt_int(f.ihi) + ")");
      } else {
        if (f.ulo > f.utlo) checks.emplace_back("v < static_cast<" + f.ctype + ">(" + fmt_uint(f.ulo) + ")", "static_cast<" + f.ctype + ">(" + fmt_uint(f.ulo) + ")");
        if (f.uhi < f.uthi) checks.emplace_back("v > static_cast<" + f.ctype + ">(" + fmt_uint(f.uhi) + ")", "static_cast<" + f.ctype + ">(" + fmt_uint(f.uhi) + ")");
      }
      for (const auto& [cond, bound] : checks) {
        o << in << "if (" << cond << ") {\n";
        if (f.reject) {
          o << in << "  return CodecStatus::kOutOfRange;\n";
        } else {
          o << in << "  v = " << bound << ";\n" << in << "  " << sat << "\n";
        }
        o << in << "}\n";
      }
      if (s.is_signed)
        o << in << "const uint64_t raw = static_cast<uint64_t>(static_cast<int64_t>(v)) & " << raw_mask(s) << ";\n";
      else
        o << in << "const uint64_t raw = static_cast<uint64_t>(v);\n";
    }
    put_bits(o, s, in);
    o << ind << "}\n";
  }

  void decode_field(std::ostringstream& o, const Field& f, const std::string& ind) const {
    const Signal& s = *f.sig;
    o << ind << "{  // " << comment_line(s) << "\n";
    const std::string in = ind + "  ";
    get_bits(o, s, in);
    auto scale = [&](const std::string& x) {
      std::string e = x;
      if (s.factor != 1) e = e + " * " + fmt_double(s.factor);
      if (s.offset != 0) e = e + " + " + fmt_double(s.offset);
      return e;
    };
    if (f.is_float_type) {
      const std::string x = s.value_type == ValueType::kFloat32
                                ? "static_cast<double>(detail::bits_float(static_cast<uint32_t>(raw)))"
                                : "detail::bits_double(raw)";
      o << in << "const double v = " << scale(x) << ";\n"
        << in << "msg." << f.name << " = v;\n"
        << in << "if (v != v";
      if (f.has_phys_range) o << " || v < " << fmt_double(f.phys_lo) << " || v > " << fmt_double(f.phys_hi);
      o << ") status = CodecStatus::kOutOfRange;\n";
    } else if (f.is_double) {
      if (s.is_signed) {
        o << in << "const int64_t n = " << sign_extend_expr(s) << ";\n";
      } else {
        o << in << "const uint64_t n = raw;\n";
      }
      o << in << "msg." << f.name << " = " << scale("static_cast<double>(n)") << ";\n";
      const double rmin = static_cast<double>(raw_min(s));
      const double rmax = static_cast<double>(raw_max(s));
      std::vector<std::string> conds;
      if (f.raw_lo > rmin) conds.push_back("static_cast<double>(n) < " + fmt_double(f.raw_lo));
      if (f.raw_hi < rmax) conds.push_back("static_cast<double>(n) > " + fmt_double(f.raw_hi));
      if (!conds.empty()) {
        o << in << "if (" << conds[0];
        for (size_t i = 1; i < conds.size(); ++i) o << " || " << conds[i];
        o << ") status = CodecStatus::kOutOfRange;\n";
      }
    } else {
      if (s.is_signed) {
        o << in << "const " << f.ctype << " v = static_cast<" << f.ctype << ">(" << sign_extend_expr(s) << ");\n";
      } else {
        o << in << "const " << f.ctype << " v = static_cast<" << f.ctype << ">(raw);\n";
      }
      o << in << "msg." << f.name << " = v;\n";
      std::vector<std::string> conds;
      if (s.is_signed) {
        if (f.ilo > raw_min(s)) conds.push_back("v < static_cast<" + f.ctype + ">(" + fmt_int(f.ilo) + ")");
        if (f.ihi < static_cast<int64_t>(raw_max(s))) conds.push_back("v > static_cast<" + f.ctype + ">(" + fmt_int(f.ihi) + ")");
      } else {
        if (f.ulo > 0) conds.push_back("v < static_cast<" + f.ctype + ">(" + fmt_uint(f.ulo) + ")");
        if (f.uhi < raw_max(s)) conds.push_back("v > static_cast<" + f.ctype + ">(" + fmt_uint(f.uhi) + ")");
      }
      if (!conds.empty()) {
        o << in << "if (" << conds[0];
        for (size_t i = 1; i < conds.size(); ++i) o << " || " << conds[i];
        o << ") status = CodecStatus::kOutOfRange;\n";
      }
    }
    o << ind << "}\n";
  }

  const Field* field_of(const MessageDef& m, const std::string& signal) const {
    for (const auto& f : m.fields)
      if (f.sig->name == signal) return &f;
    return nullptr;
  }

  // When a multiplexed field is present: its multiplexor holds its value (or
  // one in its SG_MUL_VAL_ ranges) and, for nested multiplexors, that
  // multiplexor is itself present.
  std::string mux_cond(const MessageDef& m, const Field& f, const std::string& obj) const {
    if (f.sig->mux_switch.empty())
      return obj + "." + m.mux->name + " == static_cast<" + m.mux->ctype + ">(" +
             std::to_string(f.sig->mux_value) + ")";
    const Field* sw = field_of(m, f.sig->mux_switch);
    std::string any;
    for (const auto& r : f.sig->mux_ranges) {
      const std::string v = obj + "." + sw->name;
      std::string c;
      if (r.lo == r.hi) {
        c = v + " == " + std::to_string(r.lo) + "U";
      } else if (r.lo == 0) {
        c = v + " <= " + std::to_string(r.hi) + "U";
      } else {
        c = "(" + v + " >= " + std::to_string(r.lo) + "U && " + v + " <= " + std::to_string(r.hi) + "U)";
      }
      any += (any.empty() ? "" : " || ") + c;
    }
    std::string out = "(" + (any.empty() ? std::string("false") : any) + ")";
    if (sw->sig->mux_role == MuxRole::kMultiplexed) out = "(" + mux_cond(m, *sw, obj) + ") && " + out;
    return out;
  }
  bool conditional(const MessageDef& m, const Field& f) const {
    return f.sig->mux_role == MuxRole::kMultiplexed && (m.mux != nullptr || !f.sig->mux_switch.empty());
  }

  void encode_def(std::ostringstream& o, const MessageDef& m, const std::string& inl) const {
    const uint32_t len = m.msg->length;
    o << inl << "CodecStatus encode(const " << m.name << "& msg, uint8_t* data, size_t len) {\n";
    if (len > 0) {
      o << "  if (data == nullptr || len < static_cast<size_t>(" << m.name << "::kLength)) return CodecStatus::kBadLength;\n"
        << "  uint8_t buf[" << len << "] = {};\n";
    } else {
      o << "  (void)data;\n  (void)len;\n";
    }
    if (m.fields.empty()) o << "  (void)msg;\n";
    o << "  CodecStatus status = CodecStatus::kOk;\n";
    for (const auto& f : m.fields) {
      if (conditional(m, f)) {
        o << "  if (" << mux_cond(m, f, "msg") << ") {\n";
        encode_field(o, f, "    ");
        o << "  }\n";
      } else {
        encode_field(o, f, "  ");
      }
    }
    if (len > 0) o << "  for (size_t i = 0; i < sizeof buf; ++i) data[i] = buf[i];\n";
    o << "  return status;\n}\n\n";
  }

  void decode_def(std::ostringstream& o, const MessageDef& m, const std::string& inl) const {
    o << inl << "CodecStatus decode(const uint8_t* data, size_t len, " << m.name << "& out) {\n"
      << "  if (len != static_cast<size_t>(" << m.name << "::kLength)";
    if (m.msg->length > 0) o << " || data == nullptr";
    o << ") return CodecStatus::kBadLength;\n";
    if (m.fields.empty()) o << "  (void)data;\n";
    o << "  " << m.name << " msg;\n  CodecStatus status = CodecStatus::kOk;\n";
    for (const auto& f : m.fields) {
      std::ostringstream tmp;
      if (conditional(m, f)) {
        o << "  if (" << mux_cond(m, f, "msg") << ") {\n";
        decode_field(tmp, f, "    ");
        o << tmp.str() << "  }\n";
      } else {
        decode_field(tmp, f, "  ");
        o << tmp.str();
      }
    }
    o << "  out = msg;\n  return status;\n}\n\n";
  }

  void e2e_def(std::ostringstream& o, const MessageDef& m, const std::string& inl) const {
    o << inl << "CodecStatus encode_e2e(" << m.name
      << "& msg, uint32_t data_id, uint8_t counter, uint8_t* data, size_t len) {\n"
      << "  msg.e2e_counter = counter;\n"
      << "  const CodecStatus status = encode(msg, data, len);\n"
      << "  if (status == CodecStatus::kOutOfRange || status == CodecStatus::kBadLength) return status;\n"
      << "  msg.e2e_crc = ::vcanoid::e2e::e2e_crc(data_id, data, " << m.name << "::kLength);\n"
      << "  data[0] = msg.e2e_crc;\n"
      << "  return status;\n}\n\n";
  }

  const Database& db_;
  const GenOptions& opt_;
  std::vector<MessageDef> messages_;
  std::vector<EnumDef> enums_;
};

}  // namespace

std::string camel_case(std::string_view name) {
  std::string out;
  for (const auto& w : words(name)) {
    const bool all_upper = std::none_of(w.begin(), w.end(), is_lower);
    out += to_upper(w[0]);
    for (size_t i = 1; i < w.size(); ++i) out += all_upper ? to_lower(w[i]) : w[i];
  }
  return out;
}

std::string snake_case(std::string_view name) {
  std::string out;
  for (size_t i = 0; i < name.size(); ++i) {
    const char c = name[i];
    if (!is_alnum(c)) {
      if (!out.empty() && out.back() != '_') out += '_';
      continue;
    }
    if (is_upper(c) && i > 0 && is_lower(name[i - 1]) && !out.empty() && out.back() != '_') out += '_';
    out += to_lower(c);
  }
  while (!out.empty() && out.back() == '_') out.pop_back();
  return out;
}

std::string unit_suffix(std::string_view unit) {
  std::string out;
  for (char c : unit) {
    if (c == '/' || c == '.' || c == ' ') {
      out += '_';
    } else if (is_alnum(c) || c == '_') {
      out += c;
    }
  }
  std::string collapsed;
  for (char c : out) {
    if (c == '_' && (collapsed.empty() || collapsed.back() == '_')) continue;
    collapsed += c;
  }
  while (!collapsed.empty() && collapsed.back() == '_') collapsed.pop_back();
  return collapsed;
}

std::string field_name(const Signal& signal) {
  std::string n = snake_case(signal.name);
  if (n.empty()) n = "signal";
  const std::string u = unit_suffix(signal.unit);
  if (!u.empty()) n += "_" + u;
  if (std::isdigit(static_cast<unsigned char>(n[0]))) n = "s_" + n;
  if (cpp_keywords().count(n) != 0) n += "_";
  return n;
}

GeneratedCode generate(const Database& db, const GenOptions& options) {
  return Emitter(db, options).run();
}

}  // namespace vcanoid::dbc
