// PDO mappings from the configuration: drives[].pdo presets and explicit rpdo / tpdo
// lists, and each bad mapping refused with its FILE:LINE: KEY message.
#include <gtest/gtest.h>

#include <string>

#include "config_test_util.hpp"
#include "delta/node/config.hpp"

using namespace delta;
using namespace delta::node::test;
using node::NodeConfig;

namespace {

/// Four drives, drive 1 (crank1) with `extra` in its flow mapping; `head` before drives.
std::string with_drive1(const std::string& extra, const std::string& head = "") {
  return head +
         "drives:\n"
         "  - {node_id: 1, gear_ratio: 10, " + extra + "}\n"
         "  - {node_id: 2, gear_ratio: 10}\n"
         "  - {node_id: 3, gear_ratio: 10}\n"
         "  - {node_id: 4, gear_ratio: 10}\n";
}

const char* kBus500 = "bus:\n  period_us: 2000\n";

/// Expects `text` to be refused at the line of `at` with `key` and `reason` in the message.
void expect_refused(const std::string& text, const std::string& at, const std::string& key,
                    const std::string& reason) {
  const std::string e = error_of(text);
  const std::string full = robot_part() + text;
  EXPECT_NE(e.find("test.yaml:" + std::to_string(line_of(full, at)) + ": " + key + ": "), std::string::npos) << e;
  EXPECT_NE(e.find(reason), std::string::npos) << e;
}

std::uint32_t entry(const canopen::PdoSlot& s, std::size_t i) { return s.map.entries[i].encoded(); }

}  // namespace

TEST(NodeConfigPdo, DefaultsFollowTheControlMode) {
  const NodeConfig csp = parse(kDrives);
  const canopen::PdoLayout o = canopen::pdo_preset_layout(canopen::PdoPreset::CspOffsets, false, 4'000'000);
  for (std::size_t i = 0; i < 4; ++i)
    for (unsigned k = 0; k < 4; ++k) {
      EXPECT_EQ(csp.master.drives[i].rpdo[k].enabled, o.rpdo[k].enabled);
      EXPECT_EQ(csp.master.drives[i].rpdo[k].map.count, o.rpdo[k].map.count);
    }
  const NodeConfig cst = parse(std::string("control:\n  mode: cst_pd\n") + kDrives);
  EXPECT_EQ(entry(cst.master.drives[0].rpdo[0], 1), 0x60710010u);
  EXPECT_FALSE(cst.master.drives[0].rpdo[1].enabled);
}

TEST(NodeConfigPdo, PresetsByName) {
  const NodeConfig t = parse(with_drive1("pdo: csp_torque8"));
  const auto& d = t.master.drives[0];
  EXPECT_EQ(d.rpdo[0].map.count, 3u);
  EXPECT_EQ(entry(d.rpdo[0], 2), 0x60400010u);
  EXPECT_FALSE(d.rpdo[1].enabled);
  EXPECT_EQ(entry(d.tpdo[0], 2), 0x60770010u);
  EXPECT_TRUE(t.master.drives[1].rpdo[1].enabled);  // the others keep csp_offsets

  const NodeConfig v = parse(with_drive1("pdo: csp_velocity8", "control:\n  mode: csp_velocity\n"));
  EXPECT_EQ(v.master.drives[0].rpdo[1].transmission_type, 255u);
  EXPECT_EQ(v.master.drives[0].rpdo[1].inhibit_100us, 80u);  // two 4 ms cycles
  EXPECT_EQ(entry(v.master.drives[0].rpdo[0], 1), 0x60B10020u);
}

TEST(NodeConfigPdo, FourDrivesAt500HzOnClassicCanWithTheEightBytePresets) {
  const std::string all8 = "bus:\n  period_us: 2000\ndrives:\n"
                           "  - {node_id: 1, gear_ratio: 10, pdo: P}\n  - {node_id: 2, gear_ratio: 10, pdo: P}\n"
                           "  - {node_id: 3, gear_ratio: 10, pdo: P}\n  - {node_id: 4, gear_ratio: 10, pdo: P}\n";
  auto with = [&](const std::string& preset, const std::string& mode) {
    std::string s = all8;
    for (std::size_t p; (p = s.find("pdo: P")) != std::string::npos;) s.replace(p + 5, 1, preset);
    return "control:\n  mode: " + mode + "\n" + s;
  };
  const NodeConfig t = parse(with("csp_torque8", "csp_torque"));
  EXPECT_LE(canopen::bus_load(t.master).load, 0.70);
  const NodeConfig v = parse(with("csp_velocity8", "csp_velocity"));
  EXPECT_LE(canopen::bus_load(v.master).load, 0.70);
  EXPECT_LT(canopen::bus_load_streaming(v.master).load, canopen::bus_load(v.master).load);
  // The default layout does not fit there: refused with the figure.
  const std::string e = error_of(std::string(kBus500) + kDrives);
  EXPECT_NE(e.find("bus load 95."), std::string::npos) << e;
}

TEST(NodeConfigPdo, ExplicitListsInTheDocumentedSyntax) {
  const std::string lists =
      "    rpdo:\n"
      "      - {number: 1, transmission: 1, map: [\"0x607A:0/32\", \"0x60B2:0/16\", \"0x6040:0/16\"]}\n"
      "      - {number: 3, transmission: 255, inhibit_us: 4000, map: [\"0x6040:0/16\"]}\n"
      "    tpdo:\n"
      "      - {number: 1, transmission: 1, map: [\"0x6041:0/16\", \"0x6064:0/32\", \"0x6077:0/16\"]}\n"
      "      - {number: 4, transmission: 255, inhibit_us: 10000, event_ms: 100, map: [\"0x603F:0/16\"]}\n";
  const NodeConfig c = parse(std::string(kBus500) +
                             "drives:\n  - node_id: 1\n    gear_ratio: 10\n" + lists +
                             "  - {node_id: 2, gear_ratio: 10, pdo: csp_torque8}\n"
                             "  - {node_id: 3, gear_ratio: 10, pdo: csp_torque8}\n"
                             "  - {node_id: 4, gear_ratio: 10, pdo: csp_torque8}\n");
  const auto& d = c.master.drives[0];
  EXPECT_TRUE(d.rpdo[0].enabled);
  EXPECT_FALSE(d.rpdo[1].enabled);
  EXPECT_TRUE(d.rpdo[2].enabled);
  EXPECT_EQ(d.rpdo[2].transmission_type, 255u);
  EXPECT_EQ(d.rpdo[2].inhibit_100us, 40u);
  EXPECT_EQ(entry(d.rpdo[0], 0), 0x607A0020u);
  EXPECT_EQ(entry(d.rpdo[0], 2), 0x60400010u);
  EXPECT_EQ(entry(d.tpdo[3], 0), 0x603F0010u);
  EXPECT_EQ(d.tpdo[3].inhibit_100us, 100u);
  EXPECT_EQ(d.tpdo[3].event_ms, 100u);
  EXPECT_FALSE(d.tpdo[1].enabled);
}

TEST(NodeConfigPdo, BadPresetsAndListsAreRefusedWithTheirKey) {
  expect_refused(with_drive1("pdo: csp_fast"), "pdo: csp_fast", "drives[0].pdo",
                 "'csp_fast' (expected csp_offsets, cst, csp_torque8 or csp_velocity8, or rpdo/tpdo lists)");
  const std::string tp = "tpdo: [{number: 1, map: [\"0x6041:0/16\", \"0x6064:0/32\"]}]";
  const std::string rp = "rpdo: [{number: 1, map: [\"0x6040:0/16\", \"0x607A:0/32\"]}, {number: 2, map: [\"0x60B2:0/16\"]}]";
  expect_refused(with_drive1("pdo: csp_torque8, " + rp + ", " + tp), "rpdo:", "drives[0].rpdo",
                 "given with pdo: (expected a preset or rpdo/tpdo lists, not both)");
  expect_refused(with_drive1(rp), "node_id: 1", "drives[0].tpdo",
                 "missing (explicit mappings need both rpdo and tpdo lists)");
  auto rpdo1 = [&](const std::string& map) {
    return with_drive1("rpdo: [{number: 1, map: [" + map + "]}, {number: 2, map: [\"0x60B2:0/16\"]}], " + tp);
  };
  expect_refused(rpdo1("\"0x6040:0/16\", \"0x607A:0\""), "rpdo:", "drives[0].rpdo[0].map[1]",
                 "'0x607A:0': not INDEX:SUB/BITS (expected \"0xINDEX:SUB/BITS\", e.g. \"0x607A:0/32\")");
  expect_refused(rpdo1("\"0x6040:0/16\", \"607A:0/32\""), "rpdo:", "drives[0].rpdo[0].map[1]",
                 "the index is not hexadecimal with 0x");
  expect_refused(rpdo1("\"0x6040:0/16\", \"0x607A:0/16\""), "rpdo:", "drives[0].rpdo[0].map[1]",
                 "'0x607A:0/16': the object is 32 bits long");
  expect_refused(rpdo1("\"0x6040:0/16\", \"0x607A:0/33\""), "rpdo:", "drives[0].rpdo[0].map[1]",
                 "length 33 out of range (at most 32)");
  expect_refused(rpdo1("\"0x6040:0/16\", \"0x607A:0/32\", \"0x60B1:0/32\""), "rpdo:", "drives[0].rpdo[0].map",
                 "80 bits (expected at most 64, one classic CAN frame: 8 bytes)");
  expect_refused(with_drive1("rpdo: [{number: 1, map: [\"0x6040:0/16\", \"0x607A:0/32\"]}, {number: 1, map: [\"0x60B2:0/16\"]}], " + tp),
                 "rpdo:", "drives[0].rpdo[1].number", "1 given twice (expected each PDO number once)");
  expect_refused(with_drive1("rpdo: [{number: 5, map: [\"0x6040:0/16\"]}], " + tp), "rpdo:", "drives[0].rpdo[0].number",
                 "5 out of range (expected in [1, 4])");
  expect_refused(with_drive1("rpdo: [{number: 1, transmission: 252, map: [\"0x6040:0/16\", \"0x607A:0/32\"]}], " + tp),
                 "rpdo:", "drives[0].rpdo[0].transmission", "252 (expected 0..240 synchronous, 254 or 255 event-driven)");
  expect_refused(with_drive1("rpdo: [{number: 1, inhibit_us: 500, map: [\"0x6040:0/16\", \"0x607A:0/32\"]}], " + tp),
                 "rpdo:", "drives[0].rpdo[0].inhibit_us", "given for a synchronous PDO (expected transmission 254 or 255)");
  expect_refused(with_drive1(rp + ", tpdo: [{number: 1, transmission: 255, map: [\"0x6041:0/16\", \"0x6064:0/32\"]}]"),
                 "tpdo:", "drives[0].tpdo[0].transmission",
                 "255 without inhibit_us: an event-driven TPDO needs an inhibit time to bound its bus load");
}

TEST(NodeConfigPdo, AControlModeNeedingAnUnmappedObjectIsRefused) {
  expect_refused(with_drive1("pdo: csp_velocity8"), "pdo: csp_velocity8", "drives[0].pdo",
                 "pdo csp_velocity8 lacks 0x60B2 torque offset (the computed-torque feedforward) in an RPDO, "
                 "which control.mode csp_torque needs");
  expect_refused(with_drive1("pdo: csp_torque8", "control:\n  mode: csp_velocity\n"),
                 "pdo: csp_torque8", "drives[0].pdo",
                 "pdo csp_torque8 lacks 0x60B1 velocity offset (the velocity feedforward) in an RPDO, which "
                 "control.mode csp_velocity needs");
  expect_refused(with_drive1("pdo: csp_torque8", "control:\n  mode: cst_pd\n"),
                 "pdo: csp_torque8", "drives[0].pdo", "lacks 0x6071 target torque in an RPDO, which control.mode cst_pd needs");
  expect_refused(with_drive1("pdo: cst"), "pdo: cst", "drives[0].pdo", "pdo cst lacks 0x607A target position");
  // Lists: named at the list that lacks the object.
  const std::string rp = "rpdo: [{number: 1, map: [\"0x6040:0/16\", \"0x607A:0/32\", \"0x60B2:0/16\"]}]";
  expect_refused(with_drive1(rp + ", tpdo: [{number: 1, map: [\"0x6041:0/16\", \"0x6077:0/16\"]}]"), "tpdo:",
                 "drives[0].tpdo","the rpdo/tpdo mapping lacks 0x6064 position actual in a TPDO");
  expect_refused(with_drive1("rpdo: [{number: 1, map: [\"0x607A:0/32\", \"0x60B2:0/16\"]}], tpdo: [{number: 1, map: [\"0x6041:0/16\", \"0x6064:0/32\"]}]"),
                 "rpdo:", "drives[0].rpdo","the rpdo/tpdo mapping lacks 0x6040 controlword in an RPDO");
  // csp_none needs neither offset; the torque-only layout without 0x6077 is accepted too.
  EXPECT_EQ(error_of(with_drive1(rp + ", tpdo: [{number: 1, map: [\"0x6041:0/16\", \"0x6064:0/32\"]}]")), "");
  EXPECT_EQ(error_of(with_drive1("pdo: csp_velocity8", "control:\n  mode: csp_none\n")), "");
}

// ---- what is written at boot: the safety reactions, 0x6072, drives[].sdo

TEST(NodeConfigBoot, SafetyReactionsDefaultToAQuickStopOnCommunicationLoss) {
  const NodeConfig c = parse(kDrives);
  for (std::size_t i = 0; i < 4; ++i) {
    const auto& d = c.master.drives[i];
    ASSERT_TRUE(d.abort_connection_option.has_value());
    EXPECT_EQ(*d.abort_connection_option, 3);  // quick stop
    ASSERT_TRUE(d.quick_stop_option.has_value());
    EXPECT_EQ(*d.quick_stop_option, 2);
    EXPECT_TRUE(d.write_cycle_period);
    EXPECT_DOUBLE_EQ(d.max_torque_Nm, c.control.limits.joint.tau_max[static_cast<Eigen::Index>(i)]);
  }
  const NodeConfig k = parse(with_drive1("abort_connection_option: keep, quick_stop_option: 6, max_torque: 0"));
  EXPECT_FALSE(k.master.drives[0].abort_connection_option.has_value());
  EXPECT_EQ(*k.master.drives[0].quick_stop_option, 6);
  EXPECT_DOUBLE_EQ(k.master.drives[0].max_torque_Nm, 0.0);  // 0: not written
  EXPECT_EQ(*k.master.drives[1].abort_connection_option, 3);
  expect_refused(with_drive1("abort_connection_option: 5"), "abort_connection_option", "drives[0].abort_connection_option",
                 "5 out of range (expected in [-32768, 3])");
  expect_refused(with_drive1("quick_stop_option: never"), "quick_stop_option", "drives[0].quick_stop_option",
                 "never");
  expect_refused(with_drive1("max_torque: -1"), "max_torque", "drives[0].max_torque", "-1 out of range");
}

TEST(NodeConfigBoot, SdoWritesIncludingValuesLongerThanFourBytes) {
  const NodeConfig c = parse(with_drive1(
      "sdo: [{object: \"0x6065:0/32\", value: 100000}, {object: \"0x2010:0\", string: \"crank one, left side\"}, "
      "{object: \"0x60C2:1/8\", value: 0x02}, {object: \"0x2011:0/16\", value: -2}]"));
  const auto& d = c.master.drives[0];
  // 0x60C0 (interpolation, default linear) first, the interpolation period 0x60C2 last
  ASSERT_EQ(d.extra_write_count, 7u);
  EXPECT_EQ(d.extra_writes[0].index, 0x60C0u);
  EXPECT_EQ(d.extra_writes[5].index, 0x60C2u);
  EXPECT_EQ(d.extra_writes[6].index, 0x60C2u);
  EXPECT_EQ(d.extra_writes[1].index, 0x6065u);
  EXPECT_EQ(d.extra_writes[1].size, 4u);
  EXPECT_EQ(d.extra_writes[1].value, 100000u);
  EXPECT_EQ(d.extra_writes[2].index, 0x2010u);
  EXPECT_EQ(d.extra_writes[2].size, 20u);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(d.extra_writes[2].data.data()), 20), "crank one, left side");
  EXPECT_EQ(d.extra_writes[3].sub, 1u);
  EXPECT_EQ(d.extra_writes[3].size, 1u);
  EXPECT_EQ(d.extra_writes[3].value, 2u);
  EXPECT_EQ(d.extra_writes[4].value, 0xFFFEu);
  EXPECT_EQ(d.extra_writes[4].size, 2u);
  expect_refused(with_drive1("sdo: [{object: \"0x6065:0/32\"}]"), "sdo:", "drives[0].sdo[0]",
                 "expected exactly one of value and string");
  expect_refused(with_drive1("sdo: [{object: \"0x6065:0/24\", value: 1}]"), "sdo:", "drives[0].sdo[0].object",
                 "length 24 bits (expected 8, 16 or 32)");
  expect_refused(with_drive1("sdo: [{object: \"0x6065:0/8\", value: 300}]"), "sdo:", "drives[0].sdo[0].value",
                 "300 does not fit 8 bits (expected -128 .. 255)");
  expect_refused(with_drive1("sdo: [{object: \"0x2010:0\", string: \"" + std::string(65, 'x') + "\"}]"), "sdo:",
                 "drives[0].sdo[0].string", "65 bytes (expected 1 to 64)");
  expect_refused(with_drive1("sdo: [{object: \"2010:0\", string: \"x\"}]"), "sdo:", "drives[0].sdo[0].object",
                 "the index is not hexadecimal with 0x");
}
