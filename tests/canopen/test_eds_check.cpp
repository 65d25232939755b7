// A drive's boot against its EDS (canopen/eds_check.hpp): what passes, and each kind of
// refusal with the EDS line, the object and the reason.
#include <gtest/gtest.h>

#include <string>

#include "delta/canopen/boot.hpp"
#include "delta/canopen/eds.hpp"
#include "delta/canopen/eds_check.hpp"

using namespace delta::canopen;

namespace {

const std::string kAcme = std::string(DELTA_TEST_EDS_DIR) + "/acme-x402.eds";
const std::string kTiny = std::string(DELTA_TEST_EDS_DIR) + "/tiny-ts8.eds";

DriveConfig drive(std::uint8_t node = 1, std::int8_t mode = cia402::kModeCsp) {
  DriveConfig d = default_drive_config(node, mode);
  d.scaling.gear_ratio = 10.0;
  d.max_torque_Nm = 60.0;
  return d;
}

EdsCheck check(const Dictionary& eds, const DriveConfig& d) {
  BootPlan p;
  EXPECT_TRUE(build_boot_plan(d, 0x7F, 4'000'000, p));
  EdsCheck r = check_against_eds(eds, d, p);
  EXPECT_EQ(r.ops.size(), p.count);
  return r;
}

/// The messages of all findings, one a line.
std::string messages(const Dictionary& eds, const EdsCheck& r) {
  std::string s;
  for (const auto& f : r.findings) s += f.message(eds) + "\n";
  return s;
}

int line_of(const Dictionary& eds, std::uint16_t index, std::uint8_t sub) {
  const SubObject* s = eds.find(index, sub);
  EXPECT_NE(s, nullptr);
  return s != nullptr ? s->line : -1;
}

}  // namespace

TEST(EdsCheck, TheSimulatedDrivePassesEveryPreset) {
  const Dictionary eds = load_eds(DELTA_SIM_EDS);
  for (const PdoPreset p : {PdoPreset::CspOffsets, PdoPreset::Cst, PdoPreset::CspTorque8, PdoPreset::CspVelocity8}) {
    DriveConfig d = drive(2, p == PdoPreset::Cst ? cia402::kModeCst : cia402::kModeCsp);
    d.set_pdo_layout(pdo_preset_layout(p, false, 2'000'000));
    const EdsCheck r = check(eds, d);
    EXPECT_TRUE(r.ok()) << pdo_preset_name(p) << "\n" << messages(eds, r);
  }
}

TEST(EdsCheck, WhatIsWrittenIsShownWithTheEdsTypeAndMappedObject) {
  const Dictionary eds = load_eds(kAcme);
  const EdsCheck r = check(eds, drive());
  ASSERT_TRUE(r.ok()) << messages(eds, r);
  bool seen_map = false, seen_torque = false, seen_name = false;
  for (const auto& c : r.ops) {
    if (c.op.req.index == 0x1600 && c.op.req.sub == 2) {
      seen_map = true;
      EXPECT_EQ(c.note, "maps 0x607A:00 Target position");
      EXPECT_EQ(c.type, "UNSIGNED32 rw");
      EXPECT_EQ(c.line, line_of(eds, 0x1600, 2));
    }
    if (c.op.req.index == 0x6072) {
      seen_torque = true;  // 60 N m / 10 / 3.2 N m (the EDS's 0x6076) = 1875 per mille
      EXPECT_EQ(c.value, "1875 (0x0753)");
      EXPECT_EQ(c.note, "with the EDS's 0x6076 DefaultValue 3200 mN m");
    }
    if (c.op.req.index == 0x1009) {
      seen_name = true;  // not in this EDS: an optional read
      EXPECT_TRUE(c.ok);
      EXPECT_EQ(c.note, "not in the EDS: an optional object");
    }
  }
  EXPECT_TRUE(seen_map && seen_torque && seen_name);
}

TEST(EdsCheck, AMappingTheEdsLacksIsRefused) {
  const Dictionary eds = load_eds(kTiny);
  // csp_offsets needs RPDO2 / TPDO2 mapping objects and 0x60B1 / 0x606C: the tiny drive has none
  const EdsCheck r = check(eds, drive());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.findings.front().message(eds), kTiny + ": 0x1601:00: not in the EDS, but the node writes it at boot");
  // csp_torque8 fits it
  DriveConfig t = drive();
  t.set_pdo_layout(pdo_preset_layout(PdoPreset::CspTorque8, false, 2'000'000));
  const EdsCheck ok = check(eds, t);
  EXPECT_TRUE(ok.ok()) << messages(eds, ok);
}

TEST(EdsCheck, MappingRulesAccessLengthAndLimits) {
  const Dictionary eds = load_eds(kTiny);
  DriveConfig base = drive();
  base.set_pdo_layout(pdo_preset_layout(PdoPreset::CspTorque8, false, 2'000'000));
  const std::string f = kTiny + ":";
  auto first = [&](const DriveConfig& d) {
    const EdsCheck r = check(eds, d);
    return r.findings.empty() ? std::string() : r.findings.front().message(eds);
  };
  {  // PDOMapping=0
    DriveConfig d = base;
    d.rpdo[0].map.entries[2] = PdoEntry{0x6060, 0, 8};
    EXPECT_EQ(first(d), f + std::to_string(line_of(eds, 0x6060, 0)) +
                            ": 0x6060:00 mode: PDOMapping=0: cannot be mapped, but RPDO1 maps it");
  }
  {  // the entry's length against the data type
    DriveConfig d = base;
    d.rpdo[0].map.entries[2] = PdoEntry{0x6040, 0, 32};
    EXPECT_EQ(first(d), f + std::to_string(line_of(eds, 0x6040, 0)) +
                            ": 0x6040:00 controlword: mapped into RPDO1 with 32 bits, UNSIGNED16 has 16");
  }
  {  // a read-only object received
    DriveConfig d = base;
    d.rpdo[0].map.entries[2] = PdoEntry{0x6041, 0, 16};
    EXPECT_EQ(first(d), f + std::to_string(line_of(eds, 0x6041, 0)) +
                            ": 0x6041:00 statusword: AccessType=ro: cannot be received in RPDO1");
  }
  {  // a mapped object the EDS lacks
    DriveConfig d = base;
    d.tpdo[0].map.entries[2] = PdoEntry{0x606C, 0, 32};
    EXPECT_EQ(first(d), f + std::to_string(line_of(eds, 0x1A00, 3)) +
                            ": 0x606C:00: mapped into TPDO1 but not in the EDS");
  }
  {  // HighLimit: 0x6007 in -1..3
    DriveConfig d = base;
    d.abort_connection_option = 5;
    EXPECT_EQ(first(d), f + std::to_string(line_of(eds, 0x6007, 0)) +
                            ": 0x6007:00 abort connection option: value 5 above HighLimit=3 (line " +
                            std::to_string(line_of(eds, 0x6007, 0) + 6) + ")");
  }
  {  // LowLimit, negative
    DriveConfig d = base;
    d.abort_connection_option = -2;
    EXPECT_NE(first(d).find(": value -2 below LowLimit=-1 (line "), std::string::npos) << first(d);
  }
  {  // not writable, and a write of the wrong length
    DriveConfig d = base;
    d.add_write(SdoWrite{0x6041, 0, 0x0F, 2});
    EXPECT_EQ(first(d), f + std::to_string(line_of(eds, 0x6041, 0)) + ": 0x6041:00 statusword: AccessType=ro: not writable");
    DriveConfig e = base;
    e.add_write(SdoWrite{0x6072, 0, 100, 4});
    EXPECT_EQ(first(e), f + std::to_string(line_of(eds, 0x6072, 0)) +
                            ": 0x6072:00 max torque: written with 4 bytes, UNSIGNED16 has 2");
  }
  {  // an object the EDS lacks, a sub-index it lacks
    DriveConfig d = base;
    d.add_write(SdoWrite{0x2000, 0, 1, 1});
    EXPECT_EQ(first(d), kTiny + ": 0x2000:00: not in the EDS, but the node writes it at boot");
    DriveConfig e = base;
    e.add_write(SdoWrite{0x1600, 9, 0, 4});
    EXPECT_NE(first(e).find("0x1600:09 rpdo1 mapping: no such sub-index in the EDS (object at line "), std::string::npos)
        << first(e);
  }
  {  // a required read the EDS lacks (0x1009 would be optional; 0x6502 is not)
    const std::string text = "[6040]\nParameterName=cw\nDataType=6\nAccessType=rw\n";
    const Dictionary bare = read_eds(text, "bare.eds");
    const EdsCheck r = check(bare, base);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.findings.front().message(bare), "bare.eds: 0x1018:01: not in the EDS, but the node reads it at boot");
  }
}

TEST(EdsCheck, RwwIsForRpdosOnly) {
  const Dictionary eds = load_eds(kAcme);  // 0x6040 and 0x607A: AccessType = RWW
  DriveConfig d = drive();
  d.tpdo[0].map.entries[1] = PdoEntry{0x607A, 0, 32};
  const EdsCheck r = check(eds, d);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.findings.front().message(eds), kAcme + ":" + std::to_string(line_of(eds, 0x607A, 0)) +
                                                 ": 0x607A:00 Target position: AccessType=rww: cannot be sent in TPDO1");
}

TEST(EdsCheck, IdentityAndProfile) {
  const Dictionary eds = load_eds(kAcme);
  DriveConfig d = drive();
  d.expected.vendor = 0x000000AC;
  d.expected.product = 0x00402001;
  EXPECT_TRUE(check(eds, d).ok());
  d.expected.vendor = 0x00001234;
  const EdsCheck r = check(eds, d);
  ASSERT_EQ(r.findings.size(), 1u);
  EXPECT_EQ(r.findings[0].message(eds), kAcme + ":" + std::to_string(eds.device.vendor_number.line) +
                                            ": [DeviceInfo] VendorNumber=0x000000AC, the configuration expects vendor_id 0x00001234");
  d.expected.vendor = 0;
  d.expected.product = 0x5;
  EXPECT_NE(messages(eds, check(eds, d)).find("ProductNumber=0x00402001, the configuration expects product_code 0x00000005"),
            std::string::npos);
  const Dictionary io = read_eds("[1000]\nParameterName=device type\nDataType=7\nAccessType=ro\nDefaultValue=0x00030191\n", "io.eds");
  const EdsCheck p = check(io, drive());
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.findings.front().message(io), "io.eds:5: 0x1000:00 device type: DefaultValue=0x00030191: device profile 401, not CiA 402");
}
