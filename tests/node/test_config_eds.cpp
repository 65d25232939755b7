// drives[].eds in the configuration: the data sheet read (relative to the configuration's
// folder), every boot transfer checked against it at load, the identity taken from it, and
// each refusal as CONFIG:LINE: drives[i].eds: EDS:LINE: object: reason.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "config_test_util.hpp"
#include "delta/node/config.hpp"

using namespace delta;
using namespace delta::node::test;

namespace {

const std::string kDir = DELTA_TEST_EDS_DIR;

std::string drives_with(const std::string& extra1, const std::string& extra2 = "") {
  return "drives:\n"
         "  - {node_id: 1, gear_ratio: 10" + extra1 + "}\n"
         "  - {node_id: 2, gear_ratio: 10" + extra2 + "}\n"
         "  - {node_id: 3, gear_ratio: 10}\n"
         "  - {node_id: 4, gear_ratio: 10}\n";
}

}  // namespace

TEST(NodeConfigEds, TheDataSheetIsCheckedAndGivesTheIdentity) {
  const node::NodeConfig c = parse(drives_with(", eds: " + kDir + "/acme-x402.eds", ", eds: " DELTA_SIM_EDS));
  ASSERT_TRUE(c.eds[0]);
  EXPECT_EQ(c.eds_path[0], kDir + "/acme-x402.eds");
  EXPECT_EQ(c.master.drives[0].expected.vendor, 0x000000ACu);
  EXPECT_EQ(c.master.drives[0].expected.product, 0x00402001u);
  EXPECT_EQ(std::string(c.master.drives[0].expected_source.data()), kDir + "/acme-x402.eds:14 [DeviceInfo]");
  EXPECT_EQ(c.master.drives[1].expected.vendor, 0x00000DE1u);
  EXPECT_FALSE(c.eds[2]);
  EXPECT_EQ(c.master.drives[2].expected.vendor, 0u);  // no EDS: any identity
  EXPECT_EQ(c.master.drives[2].expected_source[0], '\0');
}

TEST(NodeConfigEds, AConfiguredIdentityWins) {
  // the same as the EDS: kept, with no EDS source
  const node::NodeConfig c = parse(drives_with(", vendor_id: 0xAC, eds: " + kDir + "/acme-x402.eds"));
  EXPECT_EQ(c.master.drives[0].expected.vendor, 0xACu);
  EXPECT_EQ(c.master.drives[0].expected.product, 0x00402001u);  // from the EDS
}

TEST(NodeConfigEds, EachRefusalNamesTheConfigLineAndTheEdsLine) {
  const std::string tiny = kDir + "/tiny-ts8.eds";
  {  // csp_offsets (the default) maps what the tiny drive does not have
    const std::string text = drives_with(", eds: " + tiny);
    const std::string full = robot_part() + text;
    EXPECT_EQ(error_of(text), "test.yaml:" + std::to_string(line_of(full, "eds: ")) + ": drives[0].eds: " + tiny +
                                  ": 0x1601:00: not in the EDS, but the node writes it at boot");
  }
  {  // a configured identity against the EDS's
    const std::string text = drives_with(", pdo: csp_torque8, vendor_id: 0x1234, eds: " + tiny);
    EXPECT_NE(error_of(text).find(": drives[0].eds: " + tiny + ":5: [DeviceInfo] VendorNumber=0x7E57, the configuration "
                                  "expects vendor_id 0x00001234"),
              std::string::npos)
        << error_of(text);
  }
  {  // a value beyond the EDS's limits: 0x605A in 0..2
    const std::string text = drives_with(", pdo: csp_torque8, quick_stop_option: 6, eds: " + tiny);
    EXPECT_NE(error_of(text).find("0x605A:00 quick stop option: value 6 above HighLimit=2"), std::string::npos)
        << error_of(text);
  }
  {  // csp_torque8 fits
    EXPECT_EQ(error_of(drives_with(", pdo: csp_torque8, eds: " + tiny)), "");
  }
  {  // a file that is not there, one that does not parse
    const std::string text = drives_with(", eds: /nonexistent/x.eds");
    const std::string e = error_of(text);
    EXPECT_NE(e.find("drives[0].eds: /nonexistent/x.eds:0: cannot read"), std::string::npos) << e;
    const std::string bad = (std::filesystem::temp_directory_path() / "delta-config-eds-bad.eds").string();
    {
      std::ofstream f(bad);
      f << "[DeviceInfo]\nVendorNumber=0x1\n[6040]\nParameterName=cw\nDataType=0x0006\nAccessType=rx\n";
    }
    const std::string e2 = error_of(drives_with(", eds: " + bad));
    EXPECT_NE(e2.find("drives[0].eds: " + bad + ":6: [6040] AccessType=rx: expected ro, wo, rw, rwr, rww or const"),
              std::string::npos)
        << e2;
    std::remove(bad.c_str());
  }
}

TEST(NodeConfigEds, APathIsRelativeToTheConfigurationsFolder) {
  const auto dir = std::filesystem::temp_directory_path() / "delta-config-eds-rel";
  std::filesystem::create_directories(dir / "eds");
  std::filesystem::copy_file(kDir + "/acme-x402.eds", dir / "eds" / "drive.eds",
                             std::filesystem::copy_options::overwrite_existing);
  const std::string yaml = (dir / "robot.yaml").string();
  {
    std::ofstream f(yaml);
    f << robot_part() << drives_with(", eds: eds/drive.eds");
  }
  const node::NodeConfig c = node::load_node_config(yaml);
  EXPECT_EQ(c.eds_path[0], (dir / "eds" / "drive.eds").string());
  EXPECT_EQ(c.master.drives[0].expected.vendor, 0xACu);
  std::filesystem::remove_all(dir);
}
