#pragma once
// A device's object dictionary as data (CiA 301 §7.4): objects by index, their sub-indices
// with data type, access, PDO mapping, limits and default value, and the device's identity.
// Filled once by the EDS reader (eds.hpp); every later question (does 0x60B2 exist, may it
// be mapped, what is its type and range) is asked here, not of the EDS text. Each entry
// keeps the file line it came from, for messages. Load time only: allocates.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace delta::canopen {

/// CiA 301 data type codes (object 0x0001..0x001B).
namespace data_type {
inline constexpr std::uint16_t kBoolean = 0x0001, kInteger8 = 0x0002, kInteger16 = 0x0003, kInteger32 = 0x0004,
                               kUnsigned8 = 0x0005, kUnsigned16 = 0x0006, kUnsigned32 = 0x0007, kReal32 = 0x0008,
                               kVisibleString = 0x0009, kOctetString = 0x000A, kUnicodeString = 0x000B,
                               kTimeOfDay = 0x000C, kTimeDifference = 0x000D, kDomain = 0x000F, kInteger24 = 0x0010,
                               kReal64 = 0x0011, kInteger40 = 0x0012, kInteger48 = 0x0013, kInteger56 = 0x0014,
                               kInteger64 = 0x0015, kUnsigned24 = 0x0016, kUnsigned40 = 0x0018, kUnsigned48 = 0x0019,
                               kUnsigned56 = 0x001A, kUnsigned64 = 0x001B;
}  // namespace data_type
/// "UNSIGNED32", ... ("" for a code that is no basic type).
const char* data_type_name(std::uint16_t t);
/// Length in bits of a fixed-size type; 0 for strings, domains and unknown codes.
unsigned data_type_bits(std::uint16_t t);
bool data_type_is_signed(std::uint16_t t);   ///< INTEGERn
bool data_type_is_integer(std::uint16_t t);  ///< BOOLEAN, INTEGERn, UNSIGNEDn
bool data_type_is_real(std::uint16_t t);     ///< REAL32, REAL64

/// CiA 306 AccessType: ro, wo, rw, rwr (read/write, mapped into TPDOs), rww (into RPDOs), const.
enum class Access : std::uint8_t { ReadOnly, WriteOnly, ReadWrite, ReadWriteInput, ReadWriteOutput, Const };
const char* access_name(Access a);
constexpr bool readable(Access a) { return a != Access::WriteOnly; }
constexpr bool writable(Access a) {
  return a == Access::WriteOnly || a == Access::ReadWrite || a == Access::ReadWriteInput ||
         a == Access::ReadWriteOutput;
}

/// CiA 301 object codes.
enum class ObjectType : std::uint8_t { Null = 0x0, Domain = 0x2, DefType = 0x5, DefStruct = 0x6, Var = 0x7,
                                       Array = 0x8, Record = 0x9 };
const char* object_type_name(ObjectType t);

/// A signed or unsigned integer of up to 64 bits.
struct IntValue {
  bool negative = false;
  std::uint64_t magnitude = 0;
  /// The value as the raw two's-complement bits of an n-bit object (n <= 64).
  [[nodiscard]] std::uint64_t bits(unsigned n) const;
};
/// -1, 0, 1 as a is below, equal to or above b.
int compare(const IntValue& a, const IntValue& b);
/// The value of `raw` (an n-bit object's bits) as the number it stands for.
IntValue int_of_raw(std::uint64_t raw, unsigned bits, bool is_signed);
std::string to_string(const IntValue& v);

/// A value as written in the file (DefaultValue, LowLimit, HighLimit): its text, and for
/// numbers the parsed expression "[$NODEID +] number" (CiA 306: decimal, 0x hexadecimal,
/// 0 octal; $NODEID stands for the node id the device is configured with).
struct DictValue {
  bool present = false;
  std::string text;
  int line = 0;
  bool numeric = false;    ///< parsed as an integer expression (or a real for REALs)
  bool node_id = false;    ///< contains $NODEID
  IntValue constant{};     ///< the integer without $NODEID
  double real = 0.0;       ///< REAL types
  /// The integer for a device at `node`; nullopt if not numeric.
  [[nodiscard]] std::optional<IntValue> at_node(std::uint8_t node) const;
};

struct SubObject {
  std::uint8_t sub = 0;
  std::string name;            ///< ParameterName
  std::uint16_t data_type = 0;
  Access access = Access::ReadOnly;
  bool pdo_mapping = false;
  DictValue low, high, default_value;
  int line = 0;                ///< line of its section (or of the compact object's)
};

struct Object {
  std::uint16_t index = 0;
  std::string name;
  ObjectType type = ObjectType::Var;
  int line = 0;                ///< line of its section header
  std::vector<SubObject> subs; ///< VAR: one, sub 0; ARRAY / RECORD: by sub-index
  [[nodiscard]] const SubObject* find(std::uint8_t sub) const;
};

/// [DeviceInfo]: what the device claims to be.
struct DeviceInfo {
  std::string vendor_name, product_name;
  DictValue vendor_number, product_number, revision_number;
  unsigned rx_pdos = 0, tx_pdos = 0;  ///< NrOfRXPDO, NrOfTXPDO
  int line = 0;                       ///< line of [DeviceInfo]
};

class Dictionary {
 public:
  std::string file;        ///< the EDS it came from, for messages
  DeviceInfo device;
  std::vector<Object> objects;  ///< sorted by index

  [[nodiscard]] const Object* find(std::uint16_t index) const;
  [[nodiscard]] const SubObject* find(std::uint16_t index, std::uint8_t sub) const;
  /// "FILE:LINE" of an entry; "FILE" for line 0 (not about a line: an object it lacks).
  [[nodiscard]] std::string where(int line) const { return line > 0 ? file + ":" + std::to_string(line) : file; }
};

}  // namespace delta::canopen
