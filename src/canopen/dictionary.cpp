#include "delta/canopen/dictionary.hpp"

#include <algorithm>

namespace delta::canopen {

const char* data_type_name(std::uint16_t t) {
  using namespace data_type;
  switch (t) {
    case kBoolean: return "BOOLEAN";
    case kInteger8: return "INTEGER8";
    case kInteger16: return "INTEGER16";
    case kInteger32: return "INTEGER32";
    case kUnsigned8: return "UNSIGNED8";
    case kUnsigned16: return "UNSIGNED16";
    case kUnsigned32: return "UNSIGNED32";
    case kReal32: return "REAL32";
    case kVisibleString: return "VISIBLE_STRING";
    case kOctetString: return "OCTET_STRING";
    case kUnicodeString: return "UNICODE_STRING";
    case kTimeOfDay: return "TIME_OF_DAY";
    case kTimeDifference: return "TIME_DIFFERENCE";
    case kDomain: return "DOMAIN";
    case kInteger24: return "INTEGER24";
    case kReal64: return "REAL64";
    case kInteger40: return "INTEGER40";
    case kInteger48: return "INTEGER48";
    case kInteger56: return "INTEGER56";
    case kInteger64: return "INTEGER64";
    case kUnsigned24: return "UNSIGNED24";
    case kUnsigned40: return "UNSIGNED40";
    case kUnsigned48: return "UNSIGNED48";
    case kUnsigned56: return "UNSIGNED56";
    case kUnsigned64: return "UNSIGNED64";
    default: return "";
  }
}

unsigned data_type_bits(std::uint16_t t) {
  using namespace data_type;
  switch (t) {
    case kBoolean: return 1;
    case kInteger8: case kUnsigned8: return 8;
    case kInteger16: case kUnsigned16: return 16;
    case kInteger24: case kUnsigned24: return 24;
    case kInteger32: case kUnsigned32: case kReal32: return 32;
    case kInteger40: case kUnsigned40: return 40;
    case kInteger48: case kUnsigned48: case kTimeOfDay: case kTimeDifference: return 48;
    case kInteger56: case kUnsigned56: return 56;
    case kInteger64: case kUnsigned64: case kReal64: return 64;
    default: return 0;
  }
}

bool data_type_is_signed(std::uint16_t t) {
  using namespace data_type;
  return t == kInteger8 || t == kInteger16 || t == kInteger24 || t == kInteger32 || t == kInteger40 ||
         t == kInteger48 || t == kInteger56 || t == kInteger64;
}

bool data_type_is_integer(std::uint16_t t) {
  using namespace data_type;
  return t == kBoolean || data_type_is_signed(t) || t == kUnsigned8 || t == kUnsigned16 || t == kUnsigned24 ||
         t == kUnsigned32 || t == kUnsigned40 || t == kUnsigned48 || t == kUnsigned56 || t == kUnsigned64;
}

bool data_type_is_real(std::uint16_t t) { return t == data_type::kReal32 || t == data_type::kReal64; }

const char* access_name(Access a) {
  switch (a) {
    case Access::ReadOnly: return "ro";
    case Access::WriteOnly: return "wo";
    case Access::ReadWrite: return "rw";
    case Access::ReadWriteInput: return "rwr";
    case Access::ReadWriteOutput: return "rww";
    case Access::Const: return "const";
  }
  return "?";
}

const char* object_type_name(ObjectType t) {
  switch (t) {
    case ObjectType::Null: return "NULL";
    case ObjectType::Domain: return "DOMAIN";
    case ObjectType::DefType: return "DEFTYPE";
    case ObjectType::DefStruct: return "DEFSTRUCT";
    case ObjectType::Var: return "VAR";
    case ObjectType::Array: return "ARRAY";
    case ObjectType::Record: return "RECORD";
  }
  return "?";
}

std::uint64_t IntValue::bits(unsigned n) const {
  const std::uint64_t v = negative ? ~magnitude + 1 : magnitude;
  return n >= 64 ? v : (v & ((std::uint64_t{1} << n) - 1));
}

int compare(const IntValue& a, const IntValue& b) {
  const bool an = a.negative && a.magnitude != 0, bn = b.negative && b.magnitude != 0;
  if (an != bn) return an ? -1 : 1;
  if (a.magnitude == b.magnitude) return 0;
  const bool less = a.magnitude < b.magnitude;
  return (less != an) ? -1 : 1;
}

IntValue int_of_raw(std::uint64_t raw, unsigned bits, bool is_signed) {
  if (bits < 64) raw &= (std::uint64_t{1} << bits) - 1;
  IntValue v;
  if (is_signed && bits > 0 && bits <= 64 && ((raw >> (bits - 1)) & 1u) != 0) {
    v.negative = true;
    const std::uint64_t ext = bits < 64 ? raw | ~((std::uint64_t{1} << bits) - 1) : raw;
    v.magnitude = ~ext + 1;
  } else {
    v.magnitude = raw;
  }
  return v;
}

std::string to_string(const IntValue& v) {
  // appended, not a literal prepended to a temporary (GCC 12 -O3: a false -Wrestrict)
  std::string s = v.negative && v.magnitude != 0 ? "-" : "";
  s.append(std::to_string(v.magnitude));
  return s;
}

std::optional<IntValue> DictValue::at_node(std::uint8_t node) const {
  if (!present || !numeric) return std::nullopt;
  if (!node_id) return constant;
  // constant + node: the node id is small and positive
  IntValue v = constant;
  if (!v.negative || v.magnitude == 0) {
    v.negative = false;
    v.magnitude += node;
  } else if (v.magnitude > node) {
    v.magnitude -= node;
  } else {
    v.negative = false;
    v.magnitude = node - v.magnitude;
  }
  return v;
}

const SubObject* Object::find(std::uint8_t sub) const {
  for (const auto& s : subs)
    if (s.sub == sub) return &s;
  return nullptr;
}

const Object* Dictionary::find(std::uint16_t index) const {
  const auto it = std::lower_bound(objects.begin(), objects.end(), index,
                                   [](const Object& o, std::uint16_t i) { return o.index < i; });
  return it != objects.end() && it->index == index ? &*it : nullptr;
}

const SubObject* Dictionary::find(std::uint16_t index, std::uint8_t sub) const {
  const Object* o = find(index);
  return o != nullptr ? o->find(sub) : nullptr;
}

}  // namespace delta::canopen
