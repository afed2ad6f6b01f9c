#include "dbc/dbc_writer.h"

#include <charconv>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace vcanoid::dbc {
namespace {

std::string num(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string str(const std::string& s, const std::string& what) {
  if (!s.empty() && s.back() == '\\')
    throw std::runtime_error("cannot write " + what + ": a DBC string cannot end in a backslash");
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '\\';
    out += c;
  }
  out += '"';
  return out;
}

const char* scope_keyword(AttributeScope s) {
  switch (s) {
    case AttributeScope::kNetwork: return "";
    case AttributeScope::kNode: return "BU_ ";
    case AttributeScope::kMessage: return "BO_ ";
    case AttributeScope::kSignal: return "SG_ ";
    case AttributeScope::kEnvVar: return "EV_ ";
  }
  return "";
}

std::string value_text(const AttributeValue& v, const std::string& what) {
  if (const auto* i = std::get_if<int64_t>(&v)) return std::to_string(*i);
  if (const auto* d = std::get_if<double>(&v)) return num(*d);
  return str(std::get<std::string>(v), what);
}

// BA_DEF_DEF_ of an ENUM is conventionally its name; BA_ its index.
std::string default_text(const AttributeDefinition& d, const AttributeValue& v) {
  if (d.type == AttributeType::kEnum) {
    if (const auto* i = std::get_if<int64_t>(&v)) {
      if (*i >= 0 && static_cast<size_t>(*i) < d.enum_values.size())
        return str(d.enum_values[static_cast<size_t>(*i)], "default of " + d.name);
    }
  }
  return value_text(v, "default of " + d.name);
}

void value_pairs(std::ostringstream& out, const ValueDescriptions& v, const std::string& what) {
  for (const auto& [raw, text] : v) out << ' ' << raw << ' ' << str(text, what);
  out << " ;\n";
}

}  // namespace

std::string write(const Database& db) {
  std::ostringstream out;
  out << "VERSION " << str(db.version, "VERSION") << "\n\n\n";
  out << "NS_ :\n";
  for (const char* s : {"NS_DESC_", "CM_", "BA_DEF_", "BA_", "VAL_", "CAT_DEF_", "CAT_",
                        "FILTER", "BA_DEF_DEF_", "EV_DATA_", "ENVVAR_DATA_", "SGTYPE_",
                        "SGTYPE_VAL_", "BA_DEF_SGTYPE_", "BA_SGTYPE_", "SIG_TYPE_REF_",
                        "VAL_TABLE_", "SIG_GROUP_", "SIG_VALTYPE_", "SIGTYPE_VALTYPE_",
                        "BO_TX_BU_", "BA_DEF_REL_", "BA_REL_", "BA_DEF_DEF_REL_",
                        "BU_SG_REL_", "BU_EV_REL_", "BU_BO_REL_", "SG_MUL_VAL_"})
    out << '\t' << s << '\n';
  out << "\nBS_:\n\nBU_:";
  for (const auto& n : db.nodes) out << ' ' << n.name;
  out << "\n\n";
  for (const auto& [name, table] : db.value_tables) {
    out << "VAL_TABLE_ " << name;
    value_pairs(out, table, "value table " + name);
  }
  out << '\n';

  for (const auto& m : db.messages) {
    out << "\nBO_ " << m.dbc_id() << ' ' << m.name << ": " << m.length << ' ' << m.transmitter
        << '\n';
    for (const auto& s : m.signals) {
      out << " SG_ " << s.name;
      if (s.mux_role == MuxRole::kMultiplexor) {
        out << " M";
      } else if (s.mux_role == MuxRole::kMultiplexed) {
        out << " m" << s.mux_value << (s.also_multiplexor ? "M" : "");
      }
      out << " : " << s.start_bit << '|' << s.length << '@' << (s.little_endian ? '1' : '0')
          << (s.is_signed ? '-' : '+') << " (" << num(s.factor) << ',' << num(s.offset) << ") ["
          << num(s.min) << '|' << num(s.max) << "] "
          << str(s.unit, "unit of " + m.name + "." + s.name) << ' ';
      for (size_t i = 0; i < s.receivers.size(); ++i) out << (i ? "," : "") << s.receivers[i];
      out << '\n';
    }
  }
  out << "\n\n";
  for (const auto& m : db.messages) {
    if (m.extra_transmitters.empty()) continue;
    out << "BO_TX_BU_ " << m.dbc_id() << " :";
    for (size_t i = 0; i < m.extra_transmitters.size(); ++i)
      out << (i ? "," : " ") << m.extra_transmitters[i];
    out << ";\n";
  }

  if (!db.comment.empty()) out << "CM_ " << str(db.comment, "the network comment") << ";\n";
  for (const auto& n : db.nodes)
    if (!n.comment.empty())
      out << "CM_ BU_ " << n.name << ' ' << str(n.comment, "comment of node " + n.name) << ";\n";
  for (const auto& m : db.messages) {
    if (!m.comment.empty())
      out << "CM_ BO_ " << m.dbc_id() << ' ' << str(m.comment, "comment of " + m.name) << ";\n";
    for (const auto& s : m.signals)
      if (!s.comment.empty())
        out << "CM_ SG_ " << m.dbc_id() << ' ' << s.name << ' '
            << str(s.comment, "comment of " + m.name + "." + s.name) << ";\n";
  }

  for (const auto& d : db.attribute_definitions) {
    out << "BA_DEF_ " << scope_keyword(d.scope) << ' ' << str(d.name, "attribute name") << ' ';
    switch (d.type) {
      case AttributeType::kInt: out << "INT " << num(d.min) << ' ' << num(d.max); break;
      case AttributeType::kHex: out << "HEX " << num(d.min) << ' ' << num(d.max); break;
      case AttributeType::kFloat: out << "FLOAT " << num(d.min) << ' ' << num(d.max); break;
      case AttributeType::kString: out << "STRING "; break;
      case AttributeType::kEnum:
        out << "ENUM ";
        for (size_t i = 0; i < d.enum_values.size(); ++i)
          out << (i ? "," : "") << str(d.enum_values[i], "enum value of " + d.name);
        break;
    }
    out << ";\n";
  }
  for (const auto& d : db.attribute_definitions)
    if (d.default_value)
      out << "BA_DEF_DEF_  " << str(d.name, "attribute name") << ' '
          << default_text(d, *d.default_value) << ";\n";
  const auto attrs = [&](const Attributes& a, const std::string& object) {
    for (const auto& [name, value] : a)
      out << "BA_ " << str(name, "attribute name") << ' ' << object
          << value_text(value, "attribute " + name) << ";\n";
  };
  attrs(db.attributes, "");
  for (const auto& n : db.nodes) attrs(n.attributes, "BU_ " + n.name + " ");
  for (const auto& m : db.messages) {
    attrs(m.attributes, "BO_ " + std::to_string(m.dbc_id()) + " ");
    for (const auto& s : m.signals)
      attrs(s.attributes, "SG_ " + std::to_string(m.dbc_id()) + " " + s.name + " ");
  }

  for (const auto& m : db.messages)
    for (const auto& s : m.signals)
      if (!s.value_descriptions.empty()) {
        out << "VAL_ " << m.dbc_id() << ' ' << s.name;
        value_pairs(out, s.value_descriptions, "value description of " + m.name + "." + s.name);
      }
  for (const auto& m : db.messages)
    for (const auto& s : m.signals)
      if (s.value_type != ValueType::kInteger)
        out << "SIG_VALTYPE_ " << m.dbc_id() << ' ' << s.name << " : "
            << static_cast<int>(s.value_type) << ";\n";
  for (const auto& m : db.messages)
    for (const auto& s : m.signals)
      if (!s.mux_ranges.empty()) {
        out << "SG_MUL_VAL_ " << m.dbc_id() << ' ' << s.name << ' ' << s.mux_switch;
        for (size_t i = 0; i < s.mux_ranges.size(); ++i)
          out << (i ? ", " : " ") << s.mux_ranges[i].lo << '-' << s.mux_ranges[i].hi;
        out << ";\n";
      }
  return out.str();
}

namespace {

template <typename T>
std::string show(const T& v) {
  std::ostringstream o;
  o << v;
  return o.str();
}
std::string show(const AttributeValue& v) { return value_text(v, "value"); }
std::string show(bool v) { return v ? "true" : "false"; }
std::string show(double v) { return num(v); }
std::string show(const std::vector<std::string>& v) {
  std::string out = "[";
  for (size_t i = 0; i < v.size(); ++i) out += (i ? "," : "") + v[i];
  return out + "]";
}

#define VCANOID_DIFF(where, field, a, b)                                                  \
  do {                                                                                    \
    if (!((a) == (b))) return (where) + ": " field " " + show(a) + " vs " + show(b); \
  } while (0)

std::string diff_attributes(const std::string& where, const Attributes& a, const Attributes& b) {
  for (const auto& [name, value] : a) {
    const auto it = b.find(name);
    if (it == b.end()) return where + ": attribute " + name + " only in the first";
    if (!(it->second == value))
      return where + ": attribute " + name + " " + show(value) + " vs " + show(it->second);
  }
  for (const auto& [name, value] : b)
    if (a.find(name) == a.end()) return where + ": attribute " + name + " only in the second";
  return "";
}

std::string diff_values(const std::string& where, const ValueDescriptions& a,
                        const ValueDescriptions& b) {
  if (a == b) return "";
  for (const auto& [raw, text] : a) {
    const auto it = b.find(raw);
    if (it == b.end()) return where + ": value " + std::to_string(raw) + " only in the first";
    if (it->second != text)
      return where + ": value " + std::to_string(raw) + " '" + text + "' vs '" + it->second + "'";
  }
  return where + ": the second has more values";
}

std::string diff_signal(const std::string& where, const Signal& a, const Signal& b) {
  VCANOID_DIFF(where, "name", a.name, b.name);
  VCANOID_DIFF(where, "start bit", a.start_bit, b.start_bit);
  VCANOID_DIFF(where, "length", a.length, b.length);
  VCANOID_DIFF(where, "little endian", a.little_endian, b.little_endian);
  VCANOID_DIFF(where, "signed", a.is_signed, b.is_signed);
  VCANOID_DIFF(where, "factor", a.factor, b.factor);
  VCANOID_DIFF(where, "offset", a.offset, b.offset);
  VCANOID_DIFF(where, "min", a.min, b.min);
  VCANOID_DIFF(where, "max", a.max, b.max);
  VCANOID_DIFF(where, "unit", a.unit, b.unit);
  VCANOID_DIFF(where, "receivers", a.receivers, b.receivers);
  VCANOID_DIFF(where, "mux role", static_cast<int>(a.mux_role), static_cast<int>(b.mux_role));
  VCANOID_DIFF(where, "mux value", a.mux_value, b.mux_value);
  VCANOID_DIFF(where, "also multiplexor", a.also_multiplexor, b.also_multiplexor);
  VCANOID_DIFF(where, "mux switch", a.mux_switch, b.mux_switch);
  VCANOID_DIFF(where, "mux ranges", a.mux_ranges.size(), b.mux_ranges.size());
  for (size_t i = 0; i < a.mux_ranges.size(); ++i) {
    VCANOID_DIFF(where, "mux range lo", a.mux_ranges[i].lo, b.mux_ranges[i].lo);
    VCANOID_DIFF(where, "mux range hi", a.mux_ranges[i].hi, b.mux_ranges[i].hi);
  }
  VCANOID_DIFF(where, "comment", a.comment, b.comment);
  VCANOID_DIFF(where, "value type", static_cast<int>(a.value_type), static_cast<int>(b.value_type));
  if (auto d = diff_values(where, a.value_descriptions, b.value_descriptions); !d.empty()) return d;
  return diff_attributes(where, a.attributes, b.attributes);
}

std::string diff_message(const Message& a, const Message& b) {
  char id[32];
  std::snprintf(id, sizeof id, "0x%X", a.id);
  const std::string where = std::string("message ") + id + " " + a.name;
  VCANOID_DIFF(where, "id", a.id, b.id);
  VCANOID_DIFF(where, "extended", a.extended, b.extended);
  VCANOID_DIFF(where, "name", a.name, b.name);
  VCANOID_DIFF(where, "length", a.length, b.length);
  VCANOID_DIFF(where, "transmitter", a.transmitter, b.transmitter);
  VCANOID_DIFF(where, "extra transmitters", a.extra_transmitters, b.extra_transmitters);
  VCANOID_DIFF(where, "comment", a.comment, b.comment);
  VCANOID_DIFF(where, "signal count", a.signals.size(), b.signals.size());
  for (size_t i = 0; i < a.signals.size(); ++i)
    if (auto d = diff_signal(where + " signal " + a.signals[i].name, a.signals[i], b.signals[i]);
        !d.empty())
      return d;
  return diff_attributes(where, a.attributes, b.attributes);
}

}  // namespace

std::string first_difference(const Database& a, const Database& b) {
  const std::string db = "database";
  VCANOID_DIFF(db, "version", a.version, b.version);
  VCANOID_DIFF(db, "comment", a.comment, b.comment);
  VCANOID_DIFF(db, "node count", a.nodes.size(), b.nodes.size());
  for (size_t i = 0; i < a.nodes.size(); ++i) {
    const std::string where = "node " + a.nodes[i].name;
    VCANOID_DIFF(where, "name", a.nodes[i].name, b.nodes[i].name);
    VCANOID_DIFF(where, "comment", a.nodes[i].comment, b.nodes[i].comment);
    if (auto d = diff_attributes(where, a.nodes[i].attributes, b.nodes[i].attributes); !d.empty())
      return d;
  }
  VCANOID_DIFF(db, "message count", a.messages.size(), b.messages.size());
  for (size_t i = 0; i < a.messages.size(); ++i)
    if (auto d = diff_message(a.messages[i], b.messages[i]); !d.empty()) return d;
  VCANOID_DIFF(db, "value table count", a.value_tables.size(), b.value_tables.size());
  for (const auto& [name, table] : a.value_tables) {
    const auto it = b.value_tables.find(name);
    if (it == b.value_tables.end()) return "value table " + name + " only in the first";
    if (auto d = diff_values("value table " + name, table, it->second); !d.empty()) return d;
  }
  VCANOID_DIFF(db, "attribute definition count", a.attribute_definitions.size(),
               b.attribute_definitions.size());
  for (size_t i = 0; i < a.attribute_definitions.size(); ++i) {
    const auto& x = a.attribute_definitions[i];
    const auto& y = b.attribute_definitions[i];
    const std::string where = "attribute definition " + x.name;
    VCANOID_DIFF(where, "name", x.name, y.name);
    VCANOID_DIFF(where, "scope", static_cast<int>(x.scope), static_cast<int>(y.scope));
    VCANOID_DIFF(where, "type", static_cast<int>(x.type), static_cast<int>(y.type));
    VCANOID_DIFF(where, "min", x.min, y.min);
    VCANOID_DIFF(where, "max", x.max, y.max);
    VCANOID_DIFF(where, "enum values", x.enum_values, y.enum_values);
    VCANOID_DIFF(where, "has default", x.default_value.has_value(), y.default_value.has_value());
    if (x.default_value) VCANOID_DIFF(where, "default", *x.default_value, *y.default_value);
  }
  return diff_attributes("network", a.attributes, b.attributes);
}

#undef VCANOID_DIFF

}  // namespace vcanoid::dbc
