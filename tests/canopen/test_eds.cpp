// The EDS reader (canopen/eds.hpp): the three data sheets of the tests (the simulated
// drive's as tools write it, a vendor's with CRLF, comments and CompactSubObj, a minimal one
// with a BOM, lower-case keys and decimal types) and every refusal with its line and reason.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "delta/canopen/eds.hpp"

using namespace delta::canopen;

namespace {

std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

const std::string kSim = DELTA_SIM_EDS;
const std::string kAcme = std::string(DELTA_TEST_EDS_DIR) + "/acme-x402.eds";
const std::string kTiny = std::string(DELTA_TEST_EDS_DIR) + "/tiny-ts8.eds";

std::uint64_t at(const DictValue& v, std::uint8_t node) {
  const auto x = v.at_node(node);
  EXPECT_TRUE(x.has_value()) << v.text;
  return x ? x->bits(64) : 0;
}

/// The reason of the EdsError read_eds(text) throws, as "LINE: reason" ("" if none).
std::string error_of(const std::string& text) {
  try {
    (void)read_eds(text, "t.eds");
  } catch (const EdsError& e) {
    EXPECT_EQ(e.file(), "t.eds");
    return std::to_string(e.line()) + ": " + e.reason();
  }
  return "";
}

const char* const kHead =
    "[DeviceInfo]\n"
    "VendorNumber=0x10\n"
    "ProductNumber=0x20\n";

}  // namespace

TEST(Eds, TheSimulatedDrivesDataSheet) {
  const Dictionary d = load_eds(kSim);
  EXPECT_EQ(d.file, kSim);
  EXPECT_EQ(d.device.vendor_number.constant.magnitude, 0x00000DE1u);
  EXPECT_EQ(d.device.product_number.constant.magnitude, 0x00005D01u);
  EXPECT_EQ(d.device.rx_pdos, 4u);
  const SubObject* cob = d.find(0x1800, 1);
  ASSERT_NE(cob, nullptr);
  EXPECT_TRUE(cob->default_value.node_id);
  EXPECT_EQ(at(cob->default_value, 3), 0x40000183u);
  const SubObject* tq = d.find(0x6072, 0);
  ASSERT_NE(tq, nullptr);
  EXPECT_EQ(tq->data_type, data_type::kUnsigned16);
  EXPECT_EQ(tq->access, Access::ReadWrite);
  EXPECT_TRUE(tq->pdo_mapping);
  EXPECT_EQ(at(tq->high, 1), 32767u);
  const SubObject* name = d.find(0x1008, 0);
  ASSERT_NE(name, nullptr);
  EXPECT_EQ(name->default_value.text, "delta-ct simulated CiA 402 servo drive");
  EXPECT_EQ(d.find(0x1018)->type, ObjectType::Record);
  EXPECT_EQ(d.find(0x6040)->type, ObjectType::Var);
  EXPECT_EQ(d.find(0x6041, 1), nullptr);
  EXPECT_EQ(d.find(0x2222), nullptr);
}

TEST(Eds, AVendorsStyleCrlfCommentsCompactSubObjAndNumberPlusNodeId) {
  const Dictionary d = load_eds(kAcme);
  EXPECT_EQ(d.device.vendor_name, "ACME Motion");  // spaces around '=' trimmed
  EXPECT_EQ(d.device.vendor_number.constant.magnitude, 0xACu);
  EXPECT_EQ(d.device.vendor_number.line, 16);
  EXPECT_EQ(d.device.product_number.constant.magnitude, 0x00402001u);
  // CompactSubObj=2 with [1016Name]: sub 0 the count, subs 1..2 of the object's type
  const Object* hb = d.find(0x1016);
  ASSERT_NE(hb, nullptr);
  EXPECT_EQ(hb->type, ObjectType::Array);
  ASSERT_EQ(hb->subs.size(), 3u);
  EXPECT_EQ(hb->subs[0].data_type, data_type::kUnsigned8);
  EXPECT_EQ(hb->subs[0].access, Access::ReadOnly);
  EXPECT_EQ(at(hb->subs[0].default_value, 1), 2u);
  EXPECT_EQ(hb->subs[1].name, "Consumer 1 (master)");
  EXPECT_EQ(hb->subs[2].name, "Consumer 2");
  EXPECT_EQ(hb->subs[2].data_type, data_type::kUnsigned32);
  EXPECT_EQ(hb->subs[2].access, Access::ReadWrite);
  EXPECT_EQ(hb->subs[1].line, 154);  // the compact object's line
  // CompactSubObj=8 without names, one value from [1003Value]
  const Object* err = d.find(0x1003);
  ASSERT_NE(err, nullptr);
  ASSERT_EQ(err->subs.size(), 9u);
  EXPECT_EQ(err->subs[8].name, "Pre-defined error field 8");
  EXPECT_EQ(at(err->subs[1].default_value, 1), 0u);
  // lower-case hexadecimal section names, "0x180+$NODEID", decimal ObjectType, RWW
  EXPECT_EQ(d.find(0x1A00)->type, ObjectType::Record);
  EXPECT_EQ(at(d.find(0x1800, 1)->default_value, 5), 0x185u);
  EXPECT_EQ(at(d.find(0x1801, 1)->default_value, 5), 0x80000285u);
  EXPECT_EQ(d.find(0x607A, 0)->access, Access::ReadWriteOutput);
  EXPECT_EQ(d.find(0x60C2, 2)->data_type, data_type::kInteger8);
  const auto lo = d.find(0x60C2, 2)->low.at_node(1);
  ASSERT_TRUE(lo.has_value());
  EXPECT_EQ(to_string(*lo), "-128");
  EXPECT_EQ(d.find(0x60C2, 2)->line, 1063);
}

TEST(Eds, AMinimalOneWithBomLowerCaseKeysAndDecimalTypes) {
  const Dictionary d = load_eds(kTiny);
  EXPECT_EQ(d.device.vendor_number.constant.magnitude, 0x7E57u);
  EXPECT_EQ(d.device.product_number.constant.magnitude, 8u);
  EXPECT_EQ(d.device.vendor_number.line, 5);  // the BOM does not count as a line
  EXPECT_EQ(at(d.find(0x1400, 1)->default_value, 1), 0x201u);           // "$NODEID+512"
  EXPECT_EQ(at(d.find(0x1401, 1)->default_value, 2), 0x80000302u);      // "2147484416+$NODEID"
  EXPECT_EQ(d.find(0x6060, 0)->access, Access::WriteOnly);
  EXPECT_FALSE(d.find(0x6060, 0)->pdo_mapping);
  EXPECT_EQ(d.find(0x6060, 0)->line, 333);
  EXPECT_EQ(d.find(0x1600)->subs.size(), 4u);
  EXPECT_EQ(d.find(0x1601), nullptr);
}

TEST(Eds, LineEndsDoNotChangeWhatIsRead) {
  const std::string crlf = read_text(kAcme);
  std::string lf, cr;
  for (std::size_t i = 0; i < crlf.size(); ++i) {
    if (crlf[i] == '\r') continue;
    lf += crlf[i];
  }
  for (const char c : lf) cr += c == '\n' ? '\r' : c;
  ASSERT_NE(lf.size(), crlf.size());
  const Dictionary a = read_eds(crlf, "a"), b = read_eds(lf, "b"), c = read_eds(cr, "c");
  ASSERT_EQ(a.objects.size(), b.objects.size());
  ASSERT_EQ(a.objects.size(), c.objects.size());
  for (std::size_t i = 0; i < a.objects.size(); ++i) {
    ASSERT_EQ(a.objects[i].subs.size(), b.objects[i].subs.size());
    ASSERT_EQ(a.objects[i].subs.size(), c.objects[i].subs.size());
    EXPECT_EQ(a.objects[i].line, b.objects[i].line);
    EXPECT_EQ(a.objects[i].line, c.objects[i].line);
    for (std::size_t k = 0; k < a.objects[i].subs.size(); ++k) {
      EXPECT_EQ(a.objects[i].subs[k].name, b.objects[i].subs[k].name);
      EXPECT_EQ(a.objects[i].subs[k].default_value.text, c.objects[i].subs[k].default_value.text);
    }
  }
}

TEST(Eds, NumbersAndNodeIdExpressions) {
  DictValue v;
  ASSERT_TRUE(parse_eds_value("0x180+$NODEID", false, v));
  EXPECT_TRUE(v.node_id);
  EXPECT_EQ(at(v, 4), 0x184u);
  ASSERT_TRUE(parse_eds_value(" $NODEID + 0x600 ", false, v));
  EXPECT_EQ(at(v, 0x7F), 0x67Fu);
  ASSERT_TRUE(parse_eds_value("$nodeid", false, v));
  EXPECT_EQ(at(v, 9), 9u);
  ASSERT_TRUE(parse_eds_value("0X1F", false, v));
  EXPECT_EQ(at(v, 1), 0x1Fu);
  ASSERT_TRUE(parse_eds_value("010", false, v));  // octal
  EXPECT_EQ(at(v, 1), 8u);
  ASSERT_TRUE(parse_eds_value("-5", false, v));
  EXPECT_EQ(to_string(*v.at_node(1)), "-5");
  ASSERT_TRUE(parse_eds_value("0", false, v));
  EXPECT_EQ(at(v, 1), 0u);
  ASSERT_TRUE(parse_eds_value("18446744073709551615", false, v));
  EXPECT_EQ(at(v, 1), ~std::uint64_t{0});
  ASSERT_TRUE(parse_eds_value("2.5e-3", true, v));
  EXPECT_DOUBLE_EQ(v.real, 2.5e-3);
  for (const char* bad : {"", "0x", "12a", "09", "$NODEID+$NODEID", "1+", "+1", "0x1 2", "18446744073709551616",
                          "$NODE", "1-2", "nan?"})
    EXPECT_FALSE(parse_eds_value(bad, false, v)) << bad;
  EXPECT_FALSE(parse_eds_value("1.5x", true, v));
}

TEST(Eds, EachRefusalNamesItsLineAndReason) {
  const std::string h = kHead;  // 3 lines
  const std::string var = "[6040]\nParameterName=cw\nDataType=0x0006\nAccessType=rw\n";
  struct Case {
    std::string text;
    std::string expect;  // "LINE: reason" (a prefix of it)
  };
  const Case cases[] = {
      {h + "garbage\n", "4: expected KEY=VALUE or [SECTION], got 'garbage'"},
      {"Key=1\n", "1: KEY=VALUE before the first [SECTION]"},
      {h + "[6040\n", "4: section header without its closing ']'"},
      {h + "[ ]\n", "4: empty section name"},
      {h + var + "[6040]\n", "8: section [6040] given twice (first at line 4)"},
      {h + var + "datatype=0x0007\n", "8: datatype given twice in [6040] (first at line 6)"},
      {h + "[6040]\nDataType=0x0006\nAccessType=rw\n", "4: [6040] has no ParameterName"},
      {h + "[6040]\nParameterName=cw\nAccessType=rw\n", "4: [6040] has no DataType"},
      {h + "[6040]\nParameterName=cw\nDataType=0x0006\n", "4: [6040] has no AccessType"},
      {h + "[6040]\nParameterName=cw\nDataType=0x0099\nAccessType=rw\n", "6: [6040] DataType=0x0099: not a basic data type"},
      {h + "[6040]\nParameterName=cw\nDataType=0x0006\nAccessType=readwrite\n",
       "7: [6040] AccessType=readwrite: expected ro, wo, rw, rwr, rww or const"},
      {h + var + "DefaultValue=zero\n", "8: [6040] DefaultValue=zero: not a number"},
      {h + var + "DefaultValue=0x10000\n", "8: DefaultValue=0x10000 does not fit UNSIGNED16 (0 .. 65535)"},
      {h + var + "LowLimit=-1\n", "8: LowLimit=-1 does not fit UNSIGNED16"},
      {h + var + "LowLimit=10\nHighLimit=5\n", "9: HighLimit=5 below LowLimit=10"},
      {h + var + "HighLimit=5\nDefaultValue=6\n", "9: DefaultValue=6 above HighLimit=5 (line 8)"},
      {h + var + "PDOMapping=2\n", "8: [6040] PDOMapping=2: above 1"},
      {h + var + "ObjectType=0x3\n", "8: [6040] ObjectType=0x3: expected 0x7 (VAR), 0x8 (ARRAY), 0x9 (RECORD) or 0x2 (DOMAIN)"},
      {h + var + "[6040sub1]\nParameterName=x\nDataType=5\nAccessType=ro\n", "8: [6040sub1]: a sub-index section for a VAR object"},
      {h + "[6041sub0]\nParameterName=x\nDataType=5\nAccessType=ro\n", "4: [6041sub0] without its object section"},
      {h + "[1018]\nParameterName=id\nObjectType=0x9\n", "4: [1018] RECORD without sub-index sections"},
      {h + "[1018]\nParameterName=id\nObjectType=0x9\nSubNumber=3\n[1018sub0]\nParameterName=n\nDataType=5\nAccessType=ro\n",
       "7: [1018] SubNumber=3 but 1 sub-index sections"},
      {h + "[1018]\nParameterName=id\nObjectType=0x9\nCompactSubObj=2\nDataType=7\nAccessType=ro\n",
       "7: [1018] CompactSubObj on a RECORD"},
      {h + "[1018]\nParameterName=id\nObjectType=0x9\n[1018subFF]\nParameterName=n\nDataType=5\nAccessType=ro\n",
       "7: [1018subFF]: sub-index above 0xFE"},
      {h + "[OptionalObjects]\nSupportedObjects=2\n1=0x6040\n2=0x6041\n" + var,
       "7: [OptionalObjects] lists 0x6041, which has no section [6041]"},
      {h + "[OptionalObjects]\nSupportedObjects=2\n1=0x6040\n" + var,
       "5: [OptionalObjects] SupportedObjects=2 but no entry 2"},
      {"[DeviceInfo]\nVendorNumber=$NODEID\n", "2: [DeviceInfo] $NODEID: expected an UNSIGNED32"},
      {"[DeviceInfo]\nVendorNumber=0x100000000\n", "2: [DeviceInfo] 0x100000000: expected an UNSIGNED32"},
      {h + "[1003]\nParameterName=e\nObjectType=0x8\nDataType=7\nAccessType=ro\nCompactSubObj=2\n[1003Value]\n1=0x1FFFFFFFF\n",
       "11: DefaultValue=0x1FFFFFFFF does not fit UNSIGNED32"},
  };
  for (const Case& c : cases) {
    const std::string e = error_of(c.text);
    EXPECT_EQ(e.substr(0, c.expect.size()), c.expect) << c.text;
  }
  // comments, blank lines, tabs and unknown sections are no error
  EXPECT_EQ(error_of(h + "; a comment\n\n\t[Comments]\nLines=1\nLine1=x\n[Tools]\nFoo = bar\n" + var), "");
}

TEST(Eds, AFileThatCannotBeReadIsNamed) {
  try {
    (void)load_eds("/nonexistent/x.eds");
    FAIL() << "no error";
  } catch (const EdsError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("/nonexistent/x.eds:0: cannot read", 0), 0u) << e.what();
  }
}
