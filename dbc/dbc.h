// DBC (Vector CAN database) parser and runtime signal codec.
//
// Why hand-written: no Debian package offers a C++ DBC parser (cantools is
// Python, opendbc's parser is not packaged), and vcanoid must generate its
// firmware codecs at build time from C++. Modelled on opendbc's C++ era: the
// database is plain data with lookup maps, bit packing lives in free
// functions, and a load error names FILE:LINE:COLUMN.
//
// Grammar handled (what real files use): VERSION, NS_ block, BS_, BU_, BO_ and
// SG_ (including multiplexing `M`, `mN` and extended `mNM`), VAL_TABLE_, VAL_,
// SIG_VALTYPE_, SG_MUL_VAL_, CM_ on the network / BU_ / BO_ / SG_ / EV_ (strings may span
// lines), BA_DEF_ / BA_DEF_DEF_ / BA_ for network, BU_, BO_, SG_ and EV_ with
// INT, HEX, FLOAT, STRING and ENUM types, BO_TX_BU_. SIG_GROUP_, EV_,
// ENVVAR_DATA_, SGTYPE_, CAT_DEF_, FILTER, the *_REL_ attribute
// statements and the other rarely used statements are tolerated: read up to
// their terminating ';' and dropped.
//
// Lenient by default: the deviations real files have (Vector's
// VECTOR__INDEPENDENT_SIG_MSG, items on undefined messages or signals, a
// wrapped BU_ list, a missing ';', a bare `m`, `//` comments, ...; the list
// is in docs/dbc.md) are read as cantools and canmatrix read them, each with
// a warning in Database::warnings; ParseOptions::strict refuses them.
//
// Text may be UTF-8 or Windows-1252: a file that is not valid UTF-8 is read as
// cp1252 and its strings converted to UTF-8. A leading UTF-8 BOM is skipped.
//
// Bit numbering (as in the DBC format): bit b of a payload is bit (b % 8) of
// byte (b / 8), LSB = bit 0.
//   Intel (@1): start_bit is the signal's least significant bit; the signal
//     occupies bits start_bit .. start_bit + length - 1.
//   Motorola (@0): start_bit is the signal's most significant bit; going
//     towards the LSB it runs down to bit 0 of that byte, then continues at
//     bit 7 of the next byte.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>
#include <variant>
#include <vector>

namespace vcanoid::dbc {

// A syntax or semantic error in a DBC text. what() reads
// "FILE:LINE:COLUMN: expected X, found Y" (LINE and COLUMN from 1, COLUMN in
// characters); a deviation refused by a strict parse reads
// "FILE:LINE:COLUMN: " and the text its warning would have.
class ParseError : public std::runtime_error {
 public:
  ParseError(std::string file, int line, int column, const std::string& message);
  const std::string& file() const { return file_; }
  int line() const { return line_; }
  int column() const { return column_; }

 private:
  std::string file_;
  int line_;
  int column_;
};

// An attribute value as written: integers (INT, HEX, ENUM index) as int64_t,
// FLOAT as double, STRING as std::string. ENUM values written as a string are
// converted to their index when the definition is known.
using AttributeValue = std::variant<int64_t, double, std::string>;
using Attributes = std::map<std::string, AttributeValue, std::less<>>;
// Raw value -> description, from VAL_ or VAL_TABLE_.
using ValueDescriptions = std::map<int64_t, std::string>;

enum class AttributeScope : uint8_t { kNetwork, kNode, kMessage, kSignal, kEnvVar };
enum class AttributeType : uint8_t { kInt, kHex, kFloat, kString, kEnum };

struct AttributeDefinition {
  std::string name;
  AttributeScope scope = AttributeScope::kNetwork;
  AttributeType type = AttributeType::kInt;
  double min = 0;  // INT / HEX / FLOAT
  double max = 0;
  std::vector<std::string> enum_values;        // ENUM
  std::optional<AttributeValue> default_value;  // from BA_DEF_DEF_
};

enum class MuxRole : uint8_t {
  kNone,         // plain signal
  kMultiplexor,  // `M`: selects which multiplexed signals are present
  kMultiplexed,  // `mN`: present only when the multiplexor value is N
};

enum class ValueType : uint8_t { kInteger = 0, kFloat32 = 1, kFloat64 = 2 };

struct Signal {
  std::string name;
  uint32_t start_bit = 0;
  uint32_t length = 0;  // 1..64 bits
  bool little_endian = true;  // Intel @1; false: Motorola @0
  bool is_signed = false;
  double factor = 1;
  double offset = 0;
  double min = 0;  // physical range; [0|0] means "not given"
  double max = 0;
  std::string unit;
  std::vector<std::string> receivers;
  MuxRole mux_role = MuxRole::kNone;
  uint32_t mux_value = 0;         // kMultiplexed: the selecting value
  bool also_multiplexor = false;  // extended multiplexing `mNM`
  // Extended multiplexing (SG_MUL_VAL_): the signal is present when the
  // multiplexor signal `mux_switch` holds a value in one of the ranges.
  // Empty when the file has no SG_MUL_VAL_ for this signal.
  struct MuxRange {
    uint64_t lo = 0;
    uint64_t hi = 0;
    bool operator==(const MuxRange&) const = default;
  };
  std::string mux_switch;
  std::vector<MuxRange> mux_ranges;
  ValueDescriptions value_descriptions;
  std::string comment;
  Attributes attributes;
  ValueType value_type = ValueType::kInteger;
  int line = 0;  // where the SG_ was declared
};

struct Message {
  uint32_t id = 0;        // 11- or 29-bit identifier without the flag
  bool extended = false;  // bit 31 of the DBC id
  std::string name;
  uint32_t length = 0;  // bytes
  std::string transmitter;
  std::vector<std::string> extra_transmitters;  // BO_TX_BU_
  std::vector<Signal> signals;
  std::string comment;
  Attributes attributes;
  int line = 0;

  // The id as written in a DBC file (bit 31 set for extended ids).
  uint32_t dbc_id() const { return id | (extended ? 0x80000000U : 0U); }
  const Signal* find_signal(std::string_view signal_name) const;
  const Signal* multiplexor() const;  // nullptr if not multiplexed
};

struct Node {
  std::string name;
  std::string comment;
  Attributes attributes;
};

struct Database {
  std::string file;  // as given to parse()/load(), for messages
  std::string version;
  std::vector<Node> nodes;
  std::vector<Message> messages;  // in file order
  std::map<std::string, ValueDescriptions, std::less<>> value_tables;
  std::vector<AttributeDefinition> attribute_definitions;
  Attributes attributes;  // network (BA_ without object)
  std::string comment;    // network CM_
  // Deviations from the format that real files have and that do not stop a
  // lenient parse, each as "FILE:LINE:COLUMN: message" (docs/dbc.md lists
  // them): e.g. an 11-bit-flagged id above 0x7FF (taken as extended),
  // Vector's VECTOR__INDEPENDENT_SIG_MSG (dropped), a CM_/VAL_/BA_ naming an
  // undefined message or signal (ignored). Empty after a strict parse, which
  // throws at the first one instead. Defects of content in well-formed text
  // (a signal reaching past its payload, overlapping signals) are not parse
  // warnings: check() (dbc/dbc_check.h) reports them.
  std::vector<std::string> warnings;

  // Lookup maps into messages, rebuilt by index().
  std::unordered_map<uint32_t, size_t> by_dbc_id;  // key: Message::dbc_id()
  std::unordered_map<std::string, size_t> by_name;

  const Message* find_message(uint32_t id, bool extended = false) const;
  const Message* find_message(std::string_view name) const;
  const Node* find_node(std::string_view name) const;
  const AttributeDefinition* find_attribute_definition(std::string_view name) const;

  // The value of an attribute on an object: its own BA_ if set, else the
  // BA_DEF_DEF_ default, else nullopt (attribute not defined or no default).
  std::optional<AttributeValue> message_attribute(const Message& message,
                                                  std::string_view name) const;
  std::optional<AttributeValue> signal_attribute(const Signal& signal,
                                                 std::string_view name) const;
  // For ENUM attributes: the enumerator name of a value (index or string).
  std::optional<std::string> enum_name(std::string_view attribute,
                                       const AttributeValue& value) const;

  // Rebuilds the lookup maps after messages changed.
  void index();
};

struct ParseOptions {
  // Lenient (false, the default): the deviations real files have become
  // Database::warnings and the parse goes on. Strict: the first one throws a
  // ParseError at its position.
  bool strict = false;
};

// Parses DBC text. `file` is only used in error messages.
Database parse(std::string_view text, const std::string& file = "<string>",
               const ParseOptions& options = {});
// Reads and parses a file; a file that cannot be read throws
// std::runtime_error naming it and the errno text.
Database load(const std::string& path, const ParseOptions& options = {});

// Numeric helpers for attribute values (ints and floats convert, strings do
// not).
std::optional<int64_t> as_int(const std::optional<AttributeValue>& value);
std::optional<double> as_double(const std::optional<AttributeValue>& value);

// One run of contiguous bits of a signal inside one payload byte: raw value
// bits [value_shift, value_shift + bit_count) live in byte `byte` at bits
// [byte_shift, byte_shift + bit_count). A signal is at most 9 segments. Shared
// by the runtime codec and the code generator so both pack identically.
struct Segment {
  uint32_t byte = 0;
  uint32_t byte_shift = 0;
  uint32_t bit_count = 0;
  uint32_t value_shift = 0;
};
inline constexpr size_t kMaxSegments = 9;
// Fills out[0..n) and returns n (0 if length is 0 or > 64).
size_t segments(const Signal& signal, Segment out[kMaxSegments]);
// The number of payload bytes a signal needs (1 + index of its last byte).
uint32_t bytes_needed(const Signal& signal);

// Raw (unsigned, not sign-extended) value of a signal. Bytes at or beyond
// len read as 0.
uint64_t extract_raw(const uint8_t* data, size_t len, const Signal& signal);
// Writes the low `length` bits of raw into the signal's bits; other bits are
// kept. Bytes at or beyond len are not written.
void insert_raw(uint8_t* data, size_t len, const Signal& signal, uint64_t raw);

// Raw <-> physical: sign extension for signed signals, factor/offset for
// integers, bit-exact reinterpretation for float32/float64 value types.
double raw_to_physical(const Signal& signal, uint64_t raw);
// Rounds to the nearest raw step and saturates to the raw range the signal
// can hold (not to the DBC [min|max]). NaN encodes as raw 0.
uint64_t physical_to_raw(const Signal& signal, double physical);

double decode_physical(const uint8_t* data, size_t len, const Signal& signal);
void encode_physical(uint8_t* data, size_t len, const Signal& signal, double physical);

// Raw range of a signal as signed/unsigned integers.
int64_t raw_min(const Signal& signal);
uint64_t raw_max(const Signal& signal);

}  // namespace vcanoid::dbc
