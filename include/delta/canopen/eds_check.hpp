#pragma once
// What the node will do with a drive at boot, checked against the drive's dictionary (its
// EDS, eds.hpp): every SDO transfer of its boot sequence (boot.hpp) and every object its
// PDO mapping names. Load time only: allocates.
//
//   reads    the object exists and is readable (optional reads: noted when absent)
//   writes   the object exists, is writable (rw, wo, rwr, rww), is written with its data
//            type's length (strings and domains: any length), and the value lies within
//            LowLimit / HighLimit (with $NODEID the drive's node id); 0x6072 is computed
//            with the configured rated torque, else with the EDS's 0x6076 DefaultValue
//   mapping  each entry written to 0x16xx / 0x1Axx: the mapped object exists, has
//            PDOMapping=1, the data type's length is the entry's, and its access fits the
//            direction (RPDO: writable and not rwr; TPDO: readable and not rww)
//   identity [DeviceInfo] VendorNumber / ProductNumber against a configured vendor_id /
//            product_code; 0x1000's DefaultValue a CiA 402 device (402 in its low 16 bits)
#include <cstdint>
#include <string>
#include <vector>

#include "delta/canopen/boot.hpp"
#include "delta/canopen/dictionary.hpp"
#include "delta/canopen/drive_config.hpp"

namespace delta::canopen {

/// One refusal: the EDS line it concerns (0: the file as a whole), the object and why.
struct EdsFinding {
  int line = 0;
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::string object;  ///< "0x60B2:00 Torque offset" ("" when not about one object)
  std::string reason;
  /// "FILE:LINE: 0x60B2:00 Torque offset: reason".
  [[nodiscard]] std::string message(const Dictionary& d) const;
};

/// One transfer of the boot as the check saw it (delta-eds prints them).
struct EdsCheckedOp {
  BootOp op{};
  std::string object;  ///< "0x6060:00 Modes of operation" (the EDS's name when it has the object)
  std::string value;   ///< what is written, in words ("8", "0x00000192", "\"crank one\"")
  std::string type;    ///< the EDS's data type and access ("INTEGER8 rw")
  int line = 0;        ///< the EDS line of the object (0 if absent)
  std::string note;    ///< "" or why it is fine anyway (an optional object absent, ...)
  bool ok = true;
};

struct EdsCheck {
  std::vector<EdsCheckedOp> ops;       ///< the boot in order
  std::vector<EdsFinding> findings;    ///< in the order found
  [[nodiscard]] bool ok() const { return findings.empty(); }
};

/// Checks drive `d` (node id, mapping, expected identity, boot plan `plan`) against `eds`.
EdsCheck check_against_eds(const Dictionary& eds, const DriveConfig& d, const BootPlan& plan);

}  // namespace delta::canopen
