#pragma once
// The EDS reader (CiA 306 electronic data sheet): an INI text into a Dictionary.
//
// What it takes:
//  - sections [NAME] and KEY=VALUE lines, names and keys case-insensitive, spaces around
//    them ignored; comment lines starting with ';'; LF, CRLF or CR line ends; a UTF-8 BOM;
//  - [DeviceInfo] (VendorName, VendorNumber, ProductName, ProductNumber, RevisionNumber,
//    NrOfRXPDO, NrOfTXPDO; other keys ignored);
//  - the object lists [MandatoryObjects] / [OptionalObjects] / [ManufacturerObjects]
//    (SupportedObjects=N, 1..N=INDEX): each listed object needs its section;
//  - object sections [XXXX] (index in hexadecimal, without 0x) and sub-index sections
//    [XXXXsubY] (sub-index in hexadecimal): ParameterName, ObjectType (0x7 VAR, 0x8
//    ARRAY, 0x9 RECORD, 0x2 DOMAIN; default VAR), DataType, AccessType (ro, wo, rw, rwr,
//    rww, const), PDOMapping (0 / 1), LowLimit, HighLimit, DefaultValue, SubNumber;
//  - CompactSubObj=N on an ARRAY: sub-indices 1..N of the object's DataType, AccessType,
//    PDOMapping and DefaultValue, sub 0 an UNSIGNED8 ro = N; names from [XXXXName]
//    (NrOfEntries, 1..N=NAME) and default values from [XXXXValue] (1..N=VALUE) when given;
//  - numbers in decimal, hexadecimal with 0x, octal with a leading 0, and $NODEID
//    expressions ("$NODEID+0x180", "0x180 + $NODEID"); REAL values as decimals.
// Other sections (FileInfo, Comments, DummyUsage, vendor tools) are read and ignored.
//
// What it refuses, with the file, the line and the reason: a line that is neither, a key
// outside a section, a section or key given twice, an object without ParameterName, a VAR
// without DataType or AccessType, a data type that is no basic type, an unknown access
// type, a number that does not parse or does not fit its type, LowLimit above HighLimit,
// a DefaultValue outside the limits, a sub-index section without its object or for a VAR,
// SubNumber not matching the sub-index sections, CompactSubObj on a RECORD, a listed
// object without a section. Load time only: allocates and throws EdsError.
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>

#include "delta/canopen/dictionary.hpp"

namespace delta::canopen {

class EdsError : public std::runtime_error {
 public:
  EdsError(std::string file, int line, std::string reason)
      : std::runtime_error(file + ":" + std::to_string(line) + ": " + reason),
        file_(std::move(file)), line_(line), reason_(std::move(reason)) {}
  [[nodiscard]] const std::string& file() const { return file_; }
  [[nodiscard]] int line() const { return line_; }
  [[nodiscard]] const std::string& reason() const { return reason_; }

 private:
  std::string file_;
  int line_;
  std::string reason_;
};

/// Parses EDS text; `file` names it in messages and in Dictionary::file.
Dictionary read_eds(std::string_view text, const std::string& file);
/// Reads and parses a file (EdsError "PATH:0: cannot read: ..." if it cannot).
Dictionary load_eds(const std::string& path);

/// One number or $NODEID expression as CiA 306 writes it; false if it does not parse.
/// `real` parses a decimal real instead (REAL32 / REAL64 values).
bool parse_eds_value(std::string_view text, bool real, DictValue& out);

}  // namespace delta::canopen
