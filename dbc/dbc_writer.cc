#include "dbc/dbc_writer.h"

#include <charconv>
#include <cstdio>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <type_traits>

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
  if constexpr (std::is_enum_v<T>)
    o << static_cast<int>(v);
  else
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

// One field that first_difference() compares: its name in the text and how
// to read it from the object (a member pointer, or a function such as
// size_of()), so that each field is named once.
template <typename Get>
struct Field {
  const char* name;
  Get get;
};
template <typename Get>
Field(const char*, Get) -> Field<Get>;

template <typename T, typename C>
auto size_of(C T::*member) {
  return [member](const T& x) { return (x.*member).size(); };
}

// "where: NAME A vs B" for the first of `fields` (in the order given) on
// which a and b differ; "" when they agree on all of them.
template <typename T, typename... Get>
std::string diff_fields(const std::string& where, const T& a, const T& b, const Field<Get>&... fields) {
  std::string d;
  const auto same = [&](const auto& f) {
    const auto& x = std::invoke(f.get, a);
    const auto& y = std::invoke(f.get, b);
    if (x == y) return true;
    d = where + ": " + f.name + " " + show(x) + " vs " + show(y);
    return false;
  };
  (same(fields) && ...);
  return d;
}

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
  using S = Signal;
  if (auto d = diff_fields(where, a, b, Field{"name", &S::name}, Field{"start bit", &S::start_bit},
                           Field{"length", &S::length}, Field{"little endian", &S::little_endian},
                           Field{"signed", &S::is_signed}, Field{"factor", &S::factor}, Field{"offset", &S::offset},
                           Field{"min", &S::min}, Field{"max", &S::max}, Field{"unit", &S::unit},
                           Field{"receivers", &S::receivers}, Field{"mux role", &S::mux_role},
                           Field{"mux value", &S::mux_value}, Field{"also multiplexor", &S::also_multiplexor},
                           Field{"mux switch", &S::mux_switch}, Field{"mux ranges", size_of(&S::mux_ranges)});
      !d.empty())
    return d;
  for (size_t i = 0; i < a.mux_ranges.size(); ++i)
    if (auto d = diff_fields(where, a.mux_ranges[i], b.mux_ranges[i], Field{"mux range lo", &S::MuxRange::lo},
                             Field{"mux range hi", &S::MuxRange::hi});
        !d.empty())
      return d;
  if (auto d = diff_fields(where, a, b, Field{"comment", &S::comment}, Field{"value type", &S::value_type});
      !d.empty())
    return d;
  if (auto d = diff_values(where, a.value_descriptions, b.value_descriptions); !d.empty()) return d;
  return diff_attributes(where, a.attributes, b.attributes);
}

std::string diff_message(const Message& a, const Message& b) {
  using M = Message;
  char id[32];
  std::snprintf(id, sizeof id, "0x%X", a.id);
  const std::string where = std::string("message ") + id + " " + a.name;
  if (auto d = diff_fields(where, a, b, Field{"id", &M::id}, Field{"extended", &M::extended}, Field{"name", &M::name},
                           Field{"length", &M::length}, Field{"transmitter", &M::transmitter},
                           Field{"extra transmitters", &M::extra_transmitters}, Field{"comment", &M::comment},
                           Field{"signal count", size_of(&M::signals)});
      !d.empty())
    return d;
  for (size_t i = 0; i < a.signals.size(); ++i)
    if (auto d = diff_signal(where + " signal " + a.signals[i].name, a.signals[i], b.signals[i]);
        !d.empty())
      return d;
  return diff_attributes(where, a.attributes, b.attributes);
}

std::string diff_attribute_definition(const AttributeDefinition& a, const AttributeDefinition& b) {
  using A = AttributeDefinition;
  const std::string where = "attribute definition " + a.name;
  if (auto d = diff_fields(where, a, b, Field{"name", &A::name}, Field{"scope", &A::scope}, Field{"type", &A::type},
                           Field{"min", &A::min}, Field{"max", &A::max}, Field{"enum values", &A::enum_values},
                           Field{"has default", [](const A& x) { return x.default_value.has_value(); }});
      !d.empty() || !a.default_value)
    return d;
  return diff_fields(where, a, b,
                     Field{"default", [](const A& x) -> const AttributeValue& { return *x.default_value; }});
}

}  // namespace

std::string first_difference(const Database& a, const Database& b) {
  using D = Database;
  const std::string db = "database";
  if (auto d = diff_fields(db, a, b, Field{"version", &D::version}, Field{"comment", &D::comment},
                           Field{"node count", size_of(&D::nodes)});
      !d.empty())
    return d;
  for (size_t i = 0; i < a.nodes.size(); ++i) {
    const std::string where = "node " + a.nodes[i].name;
    if (auto d = diff_fields(where, a.nodes[i], b.nodes[i], Field{"name", &Node::name},
                             Field{"comment", &Node::comment});
        !d.empty())
      return d;
    if (auto d = diff_attributes(where, a.nodes[i].attributes, b.nodes[i].attributes); !d.empty())
      return d;
  }
  if (auto d = diff_fields(db, a, b, Field{"message count", size_of(&D::messages)}); !d.empty()) return d;
  for (size_t i = 0; i < a.messages.size(); ++i)
    if (auto d = diff_message(a.messages[i], b.messages[i]); !d.empty()) return d;
  if (auto d = diff_fields(db, a, b, Field{"value table count", size_of(&D::value_tables)}); !d.empty()) return d;
  for (const auto& [name, table] : a.value_tables) {
    const auto it = b.value_tables.find(name);
    if (it == b.value_tables.end()) return "value table " + name + " only in the first";
    if (auto d = diff_values("value table " + name, table, it->second); !d.empty()) return d;
  }
  if (auto d = diff_fields(db, a, b, Field{"attribute definition count", size_of(&D::attribute_definitions)});
      !d.empty())
    return d;
  for (size_t i = 0; i < a.attribute_definitions.size(); ++i)
    if (auto d = diff_attribute_definition(a.attribute_definitions[i], b.attribute_definitions[i]); !d.empty())
      return d;
  return diff_attributes("network", a.attributes, b.attributes);
}

}  // namespace vcanoid::dbc
