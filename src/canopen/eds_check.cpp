#include "delta/canopen/eds_check.hpp"

#include <cstdio>

namespace delta::canopen {

namespace {

std::string hex_of(std::uint32_t v, int digits) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%0*X", digits, v);
  return b;
}

std::string object_of(std::uint16_t index, std::uint8_t sub, const std::string& name) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%04X:%02X", index, sub);
  return name.empty() ? std::string(b) : std::string(b) + " " + name;
}

/// The value a write carries, as raw bits (up to 8 bytes).
std::uint64_t raw_of(const SdoRequest& r) {
  if (r.size <= 4) return r.value;
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < r.size && i < 8; ++i) v |= static_cast<std::uint64_t>(r.data[i]) << (8 * i);
  return v;
}

std::string value_text(const SdoRequest& r, std::uint16_t type) {
  if (type == data_type::kVisibleString || (type == 0 && r.size > 4)) {
    std::string s = "\"";
    for (std::size_t i = 0; i < r.size; ++i) {
      const auto c = static_cast<char>(r.size <= 4 ? (r.value >> (8 * i)) & 0xFF : r.data[i]);
      s += (c >= 0x20 && c < 0x7F) ? c : '?';
    }
    return s + "\"";
  }
  if (r.size > 4) {
    std::string s;
    char b[4];
    for (std::size_t i = 0; i < r.size; ++i) {
      std::snprintf(b, sizeof b, "%02X", r.data[i]);
      if (i) s += ' ';
      s += b;
    }
    return s;
  }
  const unsigned bits = type != 0 && data_type_bits(type) != 0 ? data_type_bits(type) : 8u * r.size;
  const IntValue v = int_of_raw(r.value, bits, data_type_is_signed(type));
  return to_string(v) + " (" + hex_of(r.value, 2 * r.size) + ")";
}

bool is_mapping_write(const SdoRequest& r, bool& rx) {
  const bool rmap = r.index >= 0x1600 && r.index <= 0x17FF;
  const bool tmap = r.index >= 0x1A00 && r.index <= 0x1BFF;
  rx = rmap;
  return r.write && (rmap || tmap) && r.sub >= 1 && r.sub <= 0x40 && r.value != 0;
}

}  // namespace

std::string EdsFinding::message(const Dictionary& d) const {
  return d.where(line) + ": " + (object.empty() ? "" : object + ": ") + reason;
}

EdsCheck check_against_eds(const Dictionary& eds, const DriveConfig& d, const BootPlan& plan) {
  EdsCheck out;
  auto finding = [&](int line, std::uint16_t index, std::uint8_t sub, const std::string& object, const std::string& why) {
    out.findings.push_back(EdsFinding{line, index, sub, object, why});
  };
  // ---- identity and profile
  const DeviceInfo& dev = eds.device;
  if (d.expected.vendor != 0 && dev.vendor_number.present && dev.vendor_number.constant.magnitude != d.expected.vendor)
    finding(dev.vendor_number.line, 0x1018, 1, "", "[DeviceInfo] VendorNumber=" + dev.vendor_number.text +
                                                    ", the configuration expects vendor_id " + hex_of(d.expected.vendor, 8));
  if (d.expected.product != 0 && dev.product_number.present &&
      dev.product_number.constant.magnitude != d.expected.product)
    finding(dev.product_number.line, 0x1018, 2, "", "[DeviceInfo] ProductNumber=" + dev.product_number.text +
                                                     ", the configuration expects product_code " + hex_of(d.expected.product, 8));
  if (const SubObject* dt = eds.find(0x1000, 0); dt != nullptr && dt->default_value.present) {
    if (const auto v = dt->default_value.at_node(d.node_id); v && (v->magnitude & 0xFFFF) != kProfileCia402)
      finding(dt->default_value.line, 0x1000, 0, object_of(0x1000, 0, dt->name),
              "DefaultValue=" + dt->default_value.text + ": device profile " + std::to_string(v->magnitude & 0xFFFF) +
                  ", not CiA 402");
  }
  // ---- the boot, transfer by transfer
  for (std::size_t i = 0; i < plan.count; ++i) {
    const BootOp& op = plan.ops[i];
    const SdoRequest& r = op.req;
    EdsCheckedOp c;
    c.op = op;
    const Object* obj = eds.find(r.index);
    const SubObject* so = obj != nullptr ? obj->find(r.sub) : nullptr;
    c.object = object_of(r.index, r.sub, so != nullptr ? so->name : (obj != nullptr ? obj->name : ""));
    c.line = so != nullptr ? so->line : (obj != nullptr ? obj->line : 0);
    if (so != nullptr) c.type = std::string(data_type_name(so->data_type)) + " " + access_name(so->access);
    auto refuse = [&](const std::string& why) {
      c.ok = false;
      finding(c.line, r.index, r.sub, c.object, why);
    };
    if (!r.write) {
      c.value = "(read)";
      if (so == nullptr) {
        if (op.optional) c.note = "not in the EDS: an optional object";
        else refuse(obj == nullptr ? "not in the EDS, but the node reads it at boot"
                                   : "no such sub-index in the EDS, but the node reads it at boot");
      } else if (!readable(so->access)) {
        refuse(std::string("AccessType=") + access_name(so->access) + ": not readable, but the node reads it at boot");
      }
      out.ops.push_back(c);
      continue;
    }
    SdoRequest req = r;
    if (op.action == BootAction::MaxTorque) {  // the value as the boot will compute it
      DriveScaling sc = d.scaling;
      if (!(sc.rated_torque_mNm > 0.0)) {
        if (const SubObject* rt = eds.find(cia402::kRatedTorque, 0); rt != nullptr)
          if (const auto v = rt->default_value.at_node(d.node_id); v && !v->negative && v->magnitude > 0) {
            sc.rated_torque_mNm = static_cast<double>(v->magnitude);
            c.note = "with the EDS's 0x6076 DefaultValue " + std::to_string(v->magnitude) + " mN m";
          }
      }
      if (sc.rated_torque_mNm > 0.0) req.value = max_torque_permille(d.max_torque_Nm, sc);
      else c.note = "computed at boot from the drive's 0x6076";
    }
    c.value = value_text(req, so != nullptr ? so->data_type : 0);
    if (obj == nullptr) {
      refuse("not in the EDS, but the node writes it at boot");
    } else if (so == nullptr) {
      refuse("no such sub-index in the EDS (object at line " + std::to_string(obj->line) + "), but the node writes it");
    } else if (!writable(so->access)) {
      refuse(std::string("AccessType=") + access_name(so->access) + ": not writable");
    } else {
      const unsigned bits = data_type_bits(so->data_type);
      const bool variable = bits == 0;
      if (!variable && bits >= 8 && 8u * req.size != bits) {
        refuse("written with " + std::to_string(req.size) + " bytes, " + data_type_name(so->data_type) + " has " +
               std::to_string(bits / 8));
      } else if (data_type_is_integer(so->data_type) && !(op.action == BootAction::MaxTorque && !c.note.empty() &&
                                                          c.note.rfind("computed", 0) == 0)) {
        const IntValue v = int_of_raw(raw_of(req), bits, data_type_is_signed(so->data_type));
        if (const auto lo = so->low.at_node(d.node_id); lo && compare(v, *lo) < 0)
          refuse("value " + to_string(v) + " below LowLimit=" + so->low.text + " (line " + std::to_string(so->low.line) + ")");
        else if (const auto hi = so->high.at_node(d.node_id); hi && compare(v, *hi) > 0)
          refuse("value " + to_string(v) + " above HighLimit=" + so->high.text + " (line " + std::to_string(so->high.line) + ")");
      }
    }
    // A PDO mapping entry: the object it maps.
    bool rx = false;
    if (c.ok && is_mapping_write(req, rx)) {
      const auto mi = static_cast<std::uint16_t>(req.value >> 16);
      const auto ms = static_cast<std::uint8_t>(req.value >> 8);
      const unsigned mbits = req.value & 0xFF;
      const unsigned pdo = (req.index & 0x1FF) + 1;
      const std::string which = std::string(rx ? "RPDO" : "TPDO") + std::to_string(pdo);
      const SubObject* m = eds.find(mi, ms);
      const std::string mobj = object_of(mi, ms, m != nullptr ? m->name : "");
      if (mi < 0x0020) {
        c.note = "dummy entry " + mobj;
      } else if (m == nullptr) {
        finding(c.line, mi, ms, mobj, "mapped into " + which + " but not in the EDS");
        c.ok = false;
      } else if (!m->pdo_mapping) {
        finding(m->line, mi, ms, mobj, "PDOMapping=0: cannot be mapped, but " + which + " maps it");
        c.ok = false;
      } else if (data_type_bits(m->data_type) != mbits) {
        finding(m->line, mi, ms, mobj, "mapped into " + which + " with " + std::to_string(mbits) + " bits, " +
                                            data_type_name(m->data_type) + " has " + std::to_string(data_type_bits(m->data_type)));
        c.ok = false;
      } else if (rx ? !writable(m->access) || m->access == Access::ReadWriteInput
                    : !readable(m->access) || m->access == Access::ReadWriteOutput) {
        finding(m->line, mi, ms, mobj, std::string("AccessType=") + access_name(m->access) + ": cannot be " +
                                            (rx ? "received in " : "sent in ") + which);
        c.ok = false;
      } else {
        c.note = "maps " + mobj;
      }
    }
    out.ops.push_back(c);
  }
  return out;
}

}  // namespace delta::canopen
