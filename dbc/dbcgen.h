// C++ code generator for DBC databases (the library behind vcanoid-dbcgen).
//
// For every message it emits a plain struct (CamelCase of the message name),
// its constants (kId, kExtended, kLength, kFd, kCycleTime_ms, kPerNode, kE2E,
// kName, and id(node) for per-node messages), and pure codec functions over
// fixed-size buffers:
//   CodecStatus encode(const Msg&, uint8_t* data, size_t len);
//   CodecStatus decode(const uint8_t* data, size_t len, Msg& out);
//   CodecStatus encode_e2e(Msg&, uint32_t data_id, uint8_t counter, uint8_t*, size_t);  // kE2E only
// and one enum class per signal with value descriptions (<Message><Signal>).
// The generated code uses no exceptions, no heap and no OS headers: the
// firmware core links it. Bit positions come from dbc::segments(), the same
// function the runtime codec uses. docs/dbc.md documents the rules
// (field names and types, range policy, rounding, multiplexing).
#pragma once

#include <string>
#include <string_view>

#include "dbc/dbc.h"

namespace vcanoid::dbc {

struct GenOptions {
  std::string cpp_namespace = "vcanoid::protocol";
  // When non-empty, the definitions go into GeneratedCode::source, which
  // includes the header as `#include "<header_include>"`. When empty,
  // everything is emitted inline into the header.
  std::string header_include;
};

struct GeneratedCode {
  std::string header;
  std::string source;  // empty in header-only mode
};

// Throws std::runtime_error naming FILE:LINE for what it cannot generate: a
// signal outside its payload, extended multiplexing, a non-integer
// multiplexor, or an E2E message without a conforming E2E_CRC/E2E_COUNTER.
GeneratedCode generate(const Database& db, const GenOptions& options);

// Naming rules, exposed for tests.
std::string camel_case(std::string_view name);   // JOINT_CMD -> JointCmd
std::string snake_case(std::string_view name);   // TorqueFF -> torque_ff
std::string unit_suffix(std::string_view unit);  // "Nm.s/rad" -> "Nm_s_rad"
std::string field_name(const Signal& signal);    // TORQUE_FF, "Nm" -> torque_ff_Nm

}  // namespace vcanoid::dbc
