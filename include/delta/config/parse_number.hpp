#pragma once
// An unsigned integer given as text (command-line options, fault schedules): the whole
// string, in decimal, 0x hexadecimal or 0 octal, as std::stoul reads it with base 0.
// Each caller adds its own range check and error message.
#include <cstddef>
#include <exception>
#include <string>

namespace delta::config {

/// True and `v` set if `s` is one unsigned number and nothing else; false otherwise
/// (empty, no digits, trailing characters, out of range of unsigned long).
inline bool parse_unsigned(const std::string& s, unsigned long& v) noexcept {
  try {
    std::size_t used = 0;
    v = std::stoul(s, &used, 0);
    return used == s.size();
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace delta::config
