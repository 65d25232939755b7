#include "delta/canopen/eds.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

namespace delta::canopen {

namespace {

std::string lower(std::string_view s) {
  std::string o(s);
  for (char& c : o) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return o;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

bool hex_digits(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return std::isxdigit(static_cast<unsigned char>(c)) != 0; });
}

unsigned hex_value(std::string_view s) {
  unsigned v = 0;
  for (char c : s) {
    const int d = std::isdigit(static_cast<unsigned char>(c)) ? c - '0' : std::tolower(static_cast<unsigned char>(c)) - 'a' + 10;
    v = v * 16 + static_cast<unsigned>(d);
  }
  return v;
}

/// An unsigned integer in decimal, 0x hexadecimal or 0 octal; false on anything else or
/// an overflow of 64 bits.
bool parse_uint(std::string_view s, std::uint64_t& out) {
  if (s.empty()) return false;
  unsigned base = 10;
  if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
    base = 16;
    s.remove_prefix(2);
  } else if (s.size() > 1 && s[0] == '0') {
    base = 8;
    s.remove_prefix(1);
  }
  if (s.empty()) return false;
  std::uint64_t v = 0;
  for (char c : s) {
    unsigned d = 0;
    if (c >= '0' && c <= '9') d = static_cast<unsigned>(c - '0');
    else if (base == 16 && std::isxdigit(static_cast<unsigned char>(c))) d = static_cast<unsigned>(std::tolower(static_cast<unsigned char>(c)) - 'a' + 10);
    else return false;
    if (d >= base) return false;
    if (v > (~std::uint64_t{0} - d) / base) return false;
    v = v * base + d;
  }
  out = v;
  return true;
}

struct Entry {
  std::string key;    ///< lower case
  std::string name;   ///< as written
  std::string value;
  int line = 0;
};

struct Section {
  std::string name;   ///< as written
  int line = 0;
  std::vector<Entry> entries;
  [[nodiscard]] const Entry* find(std::string_view key_lower) const {
    for (const auto& e : entries)
      if (e.key == key_lower) return &e;
    return nullptr;
  }
};

class Reader {
 public:
  Reader(std::string_view text, std::string file) : file_(std::move(file)) { split(text); }
  Dictionary build();

 private:
  [[noreturn]] void fail(int line, const std::string& why) const { throw EdsError(file_, line, why); }
  void split(std::string_view text);
  const Section* section(const std::string& lower_name) const {
    const auto it = by_name_.find(lower_name);
    return it == by_name_.end() ? nullptr : &sections_[it->second];
  }
  std::uint64_t number(const Section& s, const Entry& e, std::uint64_t max) const;
  /// ParameterName, required of every object and sub-index section.
  std::string parameter_name(const Section& s) const {
    const Entry* name = s.find("parametername");
    if (name == nullptr || name->value.empty()) fail(s.line, "[" + s.name + "] has no ParameterName");
    return name->value;
  }
  DictValue value_of(const Section& s, std::string_view key, std::uint16_t type) const;
  SubObject read_var(const Section& s, std::uint8_t sub, bool need_type) const;
  void check_value(const SubObject& so) const;
  void read_device_info(Dictionary& d) const;

  std::string file_;
  std::vector<Section> sections_;
  std::map<std::string, std::size_t> by_name_;
};

void Reader::split(std::string_view text) {
  if (text.size() >= 3 && static_cast<unsigned char>(text[0]) == 0xEF && static_cast<unsigned char>(text[1]) == 0xBB &&
      static_cast<unsigned char>(text[2]) == 0xBF)
    text.remove_prefix(3);
  int line = 0;
  std::size_t pos = 0;
  Section* cur = nullptr;
  while (pos < text.size()) {
    std::size_t end = pos;
    while (end < text.size() && text[end] != '\n' && text[end] != '\r') ++end;
    std::string_view raw = text.substr(pos, end - pos);
    ++line;
    pos = end;  // past the line end: LF, CRLF or CR
    if (pos < text.size() && text[pos] == '\r') {
      ++pos;
      if (pos < text.size() && text[pos] == '\n') ++pos;
    } else if (pos < text.size() && text[pos] == '\n') {
      ++pos;
    }
    const std::string_view l = trim(raw);
    if (l.empty() || l.front() == ';') continue;
    if (l.front() == '[') {
      if (l.back() != ']') fail(line, "section header without its closing ']'");
      const std::string_view name = trim(l.substr(1, l.size() - 2));
      if (name.empty()) fail(line, "empty section name");
      const std::string key = lower(name);
      if (const auto it = by_name_.find(key); it != by_name_.end())
        fail(line, "section [" + std::string(name) + "] given twice (first at line " +
                       std::to_string(sections_[it->second].line) + ")");
      by_name_[key] = sections_.size();
      sections_.push_back(Section{std::string(name), line, {}});
      cur = &sections_.back();
      continue;
    }
    const std::size_t eq = l.find('=');
    if (eq == std::string_view::npos) fail(line, "expected KEY=VALUE or [SECTION], got '" + std::string(l.substr(0, 60)) + "'");
    if (cur == nullptr) fail(line, "KEY=VALUE before the first [SECTION]");
    const std::string_view k = trim(l.substr(0, eq));
    if (k.empty()) fail(line, "empty key");
    const std::string kl = lower(k);
    if (const Entry* prev = cur->find(kl))
      fail(line, std::string(k) + " given twice in [" + cur->name + "] (first at line " + std::to_string(prev->line) + ")");
    cur->entries.push_back(Entry{kl, std::string(k), std::string(trim(l.substr(eq + 1))), line});
  }
}

std::uint64_t Reader::number(const Section& s, const Entry& e, std::uint64_t max) const {
  std::uint64_t v = 0;
  if (!parse_uint(e.value, v))
    fail(e.line, "[" + s.name + "] " + e.name + "=" + e.value + ": not a number (decimal, 0x hexadecimal or 0 octal)");
  if (v > max) fail(e.line, "[" + s.name + "] " + e.name + "=" + e.value + ": above " + std::to_string(max));
  return v;
}

DictValue Reader::value_of(const Section& s, std::string_view key, std::uint16_t type) const {
  DictValue v;
  const Entry* e = s.find(lower(key));
  if (e == nullptr || e->value.empty()) return v;
  const bool strings = type == data_type::kVisibleString || type == data_type::kOctetString ||
                       type == data_type::kUnicodeString || type == data_type::kDomain;
  if (strings) {
    v.present = true;
    v.text = e->value;
    v.line = e->line;
    return v;
  }
  if (!parse_eds_value(e->value, data_type_is_real(type), v))
    fail(e->line, "[" + s.name + "] " + e->name + "=" + e->value +
                      ": not a number (decimal, 0x hexadecimal, 0 octal, $NODEID+...)");
  v.line = e->line;
  return v;
}

void Reader::check_value(const SubObject& so) const {
  if (!data_type_is_integer(so.data_type)) return;
  const unsigned bits = data_type_bits(so.data_type);
  const bool sig = data_type_is_signed(so.data_type);
  IntValue lo, hi;  // the type's own range
  if (sig) {
    lo = IntValue{true, bits >= 64 ? (std::uint64_t{1} << 63) : (std::uint64_t{1} << (bits - 1))};
    hi = IntValue{false, bits >= 64 ? ((std::uint64_t{1} << 63) - 1) : ((std::uint64_t{1} << (bits - 1)) - 1)};
  } else {
    hi = IntValue{false, bits >= 64 ? ~std::uint64_t{0} : ((std::uint64_t{1} << bits) - 1)};
  }
  auto fits = [&](const DictValue& v, const char* key) {
    if (!v.present || !v.numeric || v.node_id) return;
    if (compare(v.constant, lo) < 0 || compare(v.constant, hi) > 0)
      fail(v.line, std::string(key) + "=" + v.text + " does not fit " + data_type_name(so.data_type) + " (" +
                       to_string(lo) + " .. " + to_string(hi) + ")");
  };
  fits(so.low, "LowLimit");
  fits(so.high, "HighLimit");
  fits(so.default_value, "DefaultValue");
  if (so.low.present && so.high.present && so.low.numeric && so.high.numeric && !so.low.node_id &&
      !so.high.node_id && compare(so.low.constant, so.high.constant) > 0)
    fail(so.high.line, "HighLimit=" + so.high.text + " below LowLimit=" + so.low.text);
  const DictValue& d = so.default_value;
  if (d.present && d.numeric && !d.node_id) {
    if (so.low.present && so.low.numeric && !so.low.node_id && compare(d.constant, so.low.constant) < 0)
      fail(d.line, "DefaultValue=" + d.text + " below LowLimit=" + so.low.text + " (line " + std::to_string(so.low.line) + ")");
    if (so.high.present && so.high.numeric && !so.high.node_id && compare(d.constant, so.high.constant) > 0)
      fail(d.line, "DefaultValue=" + d.text + " above HighLimit=" + so.high.text + " (line " + std::to_string(so.high.line) + ")");
  }
}

SubObject Reader::read_var(const Section& s, std::uint8_t sub, bool need_type) const {
  SubObject so;
  so.sub = sub;
  so.line = s.line;
  so.name = parameter_name(s);
  const Entry* dt = s.find("datatype");
  const Entry* at = s.find("accesstype");
  if (need_type) {
    if (dt == nullptr) fail(s.line, "[" + s.name + "] has no DataType");
    if (at == nullptr) fail(s.line, "[" + s.name + "] has no AccessType");
  }
  if (dt != nullptr) {
    so.data_type = static_cast<std::uint16_t>(number(s, *dt, 0xFFFF));
    if (data_type_name(so.data_type)[0] == '\0')
      fail(dt->line, "[" + s.name + "] DataType=" + dt->value + ": not a basic data type");
  }
  if (at != nullptr) {
    const std::string a = lower(at->value);
    if (a == "ro") so.access = Access::ReadOnly;
    else if (a == "wo") so.access = Access::WriteOnly;
    else if (a == "rw") so.access = Access::ReadWrite;
    else if (a == "rwr") so.access = Access::ReadWriteInput;
    else if (a == "rww") so.access = Access::ReadWriteOutput;
    else if (a == "const") so.access = Access::Const;
    else fail(at->line, "[" + s.name + "] AccessType=" + at->value + ": expected ro, wo, rw, rwr, rww or const");
  }
  if (const Entry* pm = s.find("pdomapping")) so.pdo_mapping = number(s, *pm, 1) != 0;
  so.low = value_of(s, "LowLimit", so.data_type);
  so.high = value_of(s, "HighLimit", so.data_type);
  so.default_value = value_of(s, "DefaultValue", so.data_type);
  check_value(so);
  return so;
}

void Reader::read_device_info(Dictionary& d) const {
  const Section* s = section("deviceinfo");
  if (s == nullptr) return;
  d.device.line = s->line;
  if (const Entry* e = s->find("vendorname")) d.device.vendor_name = e->value;
  if (const Entry* e = s->find("productname")) d.device.product_name = e->value;
  d.device.vendor_number = value_of(*s, "VendorNumber", data_type::kUnsigned32);
  d.device.product_number = value_of(*s, "ProductNumber", data_type::kUnsigned32);
  d.device.revision_number = value_of(*s, "RevisionNumber", data_type::kUnsigned32);
  for (const DictValue* v : {&d.device.vendor_number, &d.device.product_number, &d.device.revision_number})
    if (v->present && (v->node_id || v->constant.negative || v->constant.magnitude > 0xFFFFFFFFu))
      fail(v->line, "[DeviceInfo] " + v->text + ": expected an UNSIGNED32");
  if (const Entry* e = s->find("nrofrxpdo")) d.device.rx_pdos = static_cast<unsigned>(number(*s, *e, 512));
  if (const Entry* e = s->find("nroftxpdo")) d.device.tx_pdos = static_cast<unsigned>(number(*s, *e, 512));
}

Dictionary Reader::build() {
  Dictionary d;
  d.file = file_;
  read_device_info(d);
  // Object and sub-index sections by index.
  std::map<std::uint16_t, const Section*> objects;
  std::map<std::uint16_t, std::map<std::uint8_t, const Section*>> subs;
  for (const Section& s : sections_) {
    const std::string n = lower(s.name);
    if (n.size() == 4 && hex_digits(n)) {
      objects[static_cast<std::uint16_t>(hex_value(n))] = &s;
    } else if (n.size() >= 8 && n.size() <= 9 && n.compare(4, 3, "sub") == 0 && hex_digits(n.substr(0, 4)) &&
               hex_digits(n.substr(7))) {
      const unsigned sub = hex_value(n.substr(7));
      if (sub > 0xFE) fail(s.line, "[" + s.name + "]: sub-index above 0xFE");
      subs[static_cast<std::uint16_t>(hex_value(n.substr(0, 4)))][static_cast<std::uint8_t>(sub)] = &s;
    }
  }
  // The object lists: what they name must be there.
  for (const char* list : {"mandatoryobjects", "optionalobjects", "manufacturerobjects"}) {
    const Section* s = section(list);
    if (s == nullptr) continue;
    const Entry* n = s->find("supportedobjects");
    if (n == nullptr) fail(s->line, "[" + s->name + "] has no SupportedObjects");
    const std::uint64_t count = number(*s, *n, 0xFFFF);
    for (std::uint64_t k = 1; k <= count; ++k) {
      const Entry* e = s->find(std::to_string(k));
      if (e == nullptr) fail(n->line, "[" + s->name + "] SupportedObjects=" + n->value + " but no entry " + std::to_string(k));
      const auto index = static_cast<std::uint16_t>(number(*s, *e, 0xFFFF));
      if (objects.count(index) == 0) {
        char b[8];
        std::snprintf(b, sizeof b, "%04X", index);
        fail(e->line, "[" + s->name + "] lists 0x" + b + ", which has no section [" + b + "]");
      }
    }
  }
  for (const auto& [index, sp] : subs)
    if (objects.count(index) == 0)
      fail(sp.begin()->second->line, "[" + sp.begin()->second->name + "] without its object section");
  for (const auto& [index, sp] : objects) {
    const Section& s = *sp;
    Object o;
    o.index = index;
    o.line = s.line;
    o.name = parameter_name(s);
    std::uint64_t ot = static_cast<std::uint64_t>(ObjectType::Var);
    if (const Entry* e = s.find("objecttype")) ot = number(s, *e, 0xFF);
    const auto own = subs.find(index);
    switch (ot) {
      case 0x7:
      case 0x2: {
        o.type = ot == 0x2 ? ObjectType::Domain : ObjectType::Var;
        if (own != subs.end()) fail(own->second.begin()->second->line, "[" + own->second.begin()->second->name +
                                                                          "]: a sub-index section for a " +
                                                                          object_type_name(o.type) + " object");
        SubObject so = read_var(s, 0, o.type == ObjectType::Var);
        if (o.type == ObjectType::Domain && so.data_type == 0) so.data_type = data_type::kDomain;
        o.subs.push_back(so);
        break;
      }
      case 0x8:
      case 0x9: {
        o.type = ot == 0x8 ? ObjectType::Array : ObjectType::Record;
        std::uint64_t compact = 0;
        if (const Entry* e = s.find("compactsubobj")) compact = number(s, *e, 0xFE);
        if (compact != 0) {
          if (o.type == ObjectType::Record) fail(s.find("compactsubobj")->line, "[" + s.name + "] CompactSubObj on a RECORD");
          if (own != subs.end())
            fail(own->second.begin()->second->line, "[" + own->second.begin()->second->name +
                                                        "]: sub-index sections for an object with CompactSubObj");
          SubObject zero;
          zero.sub = 0;
          zero.name = "Highest sub-index supported";
          zero.data_type = data_type::kUnsigned8;
          zero.access = Access::ReadOnly;
          zero.line = s.line;
          zero.default_value.present = zero.default_value.numeric = true;
          zero.default_value.constant.magnitude = compact;
          zero.default_value.text = std::to_string(compact);
          o.subs.push_back(zero);
          const SubObject proto = read_var(s, 1, true);
          const Section* names = section(lower(s.name) + "name");
          const Section* values = section(lower(s.name) + "value");
          for (std::uint64_t k = 1; k <= compact; ++k) {
            SubObject so = proto;
            so.sub = static_cast<std::uint8_t>(k);
            so.name = o.name + " " + std::to_string(k);
            if (names != nullptr)
              if (const Entry* e = names->find(std::to_string(k))) so.name = e->value;
            if (values != nullptr && values->find(std::to_string(k)) != nullptr) {
              so.default_value = value_of(*values, std::to_string(k), so.data_type);
              check_value(so);
            }
            o.subs.push_back(so);
          }
          break;
        }
        if (own == subs.end()) fail(s.line, "[" + s.name + "] " + object_type_name(o.type) + " without sub-index sections");
        if (const Entry* e = s.find("subnumber")) {
          const std::uint64_t n = number(s, *e, 0xFF);
          if (n != own->second.size())
            fail(e->line, "[" + s.name + "] SubNumber=" + e->value + " but " + std::to_string(own->second.size()) +
                              " sub-index sections");
        }
        for (const auto& [sub, ss] : own->second) o.subs.push_back(read_var(*ss, sub, true));
        break;
      }
      default:
        if (ot == 0x0 || ot == 0x5 || ot == 0x6) {  // NULL, DEFTYPE, DEFSTRUCT: type definitions, no data
          o.type = static_cast<ObjectType>(ot);
          break;
        }
        fail(s.find("objecttype")->line, "[" + s.name + "] ObjectType=" + s.find("objecttype")->value +
                                             ": expected 0x7 (VAR), 0x8 (ARRAY), 0x9 (RECORD) or 0x2 (DOMAIN)");
    }
    d.objects.push_back(std::move(o));
  }
  return d;  // std::map iterates in index order: objects are sorted
}

}  // namespace

bool parse_eds_value(std::string_view text, bool real, DictValue& out) {
  out = DictValue{};
  out.present = true;
  out.text = std::string(trim(text));
  const std::string_view t = trim(text);
  if (t.empty()) return false;
  if (real) {
    const std::string s(t);
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(s.c_str(), &end);
    if (end == s.c_str() || *end != '\0' || errno == ERANGE) return false;
    out.numeric = true;
    out.real = v;
    return true;
  }
  // Terms joined by '+': at most one $NODEID, the others numbers (the first may be negative).
  std::size_t pos = 0;
  bool first = true;
  IntValue sum;
  while (pos <= t.size()) {
    const std::size_t plus = t.find('+', pos);
    const std::string_view term = trim(t.substr(pos, plus == std::string_view::npos ? std::string_view::npos : plus - pos));
    if (term.empty()) return false;
    if (lower(term) == "$nodeid") {
      if (out.node_id) return false;
      out.node_id = true;
    } else {
      std::string_view digits = term;
      const bool neg = first && digits.front() == '-';
      if (neg) digits.remove_prefix(1);
      std::uint64_t v = 0;
      if (!parse_uint(digits, v)) return false;
      if (neg) {
        if (sum.magnitude != 0) return false;
        sum = IntValue{true, v};
      } else if (sum.negative && sum.magnitude != 0) {
        if (v >= sum.magnitude) sum = IntValue{false, v - sum.magnitude};
        else sum.magnitude -= v;
      } else {
        if (sum.magnitude > ~std::uint64_t{0} - v) return false;
        sum.magnitude += v;
      }
    }
    first = false;
    if (plus == std::string_view::npos) break;
    pos = plus + 1;
  }
  out.numeric = true;
  out.constant = sum;
  return true;
}

Dictionary read_eds(std::string_view text, const std::string& file) { return Reader(text, file).build(); }

Dictionary load_eds(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw EdsError(path, 0, "cannot read: " + std::string(std::strerror(errno)));
  std::stringstream s;
  s << f.rdbuf();
  if (f.bad()) throw EdsError(path, 0, "cannot read");
  return read_eds(s.str(), path);
}

}  // namespace delta::canopen
