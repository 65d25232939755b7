// Fuzz target: the EDS reader (canopen/eds.hpp) and the boot check against its result
// (canopen/eds_check.hpp).
//
// Any text either parses or throws an EdsError "fuzz.eds:LINE: reason" (one line, naming
// the file, LINE within the text). A parsed dictionary keeps the reader's promises:
// objects sorted by index without repeats and each found by find(); a VAR or DOMAIN has
// exactly sub-index 0, an ARRAY or RECORD at least one; sub-indices increasing, each named
// and found; every integer limit and default value fits its data type, LowLimit is not
// above HighLimit, a default lies within them. The check of a default CSP drive against any
// parsed dictionary runs to its end and names the file in every finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "delta/canopen/boot.hpp"
#include "delta/canopen/eds.hpp"
#include "delta/canopen/eds_check.hpp"
#include "fuzz_input.hpp"

using namespace delta::canopen;

namespace {

int count_lines(const std::string& t) {
  int n = 1;
  for (std::size_t i = 0; i < t.size(); ++i)
    if (t[i] == '\n' || (t[i] == '\r' && (i + 1 >= t.size() || t[i + 1] != '\n'))) ++n;
  return n;
}

void check_value_fits(const SubObject& s) {
  if (!data_type_is_integer(s.data_type)) return;
  const unsigned bits = data_type_bits(s.data_type);
  const bool sig = data_type_is_signed(s.data_type);
  for (const DictValue* v : {&s.low, &s.high, &s.default_value}) {
    if (!v->present || !v->numeric || v->node_id) continue;
    const IntValue& c = v->constant;
    if (sig) {
      const std::uint64_t lim = bits >= 64 ? (std::uint64_t{1} << 63) : (std::uint64_t{1} << (bits - 1));
      FUZZ_CHECK(c.negative ? c.magnitude <= lim : c.magnitude < lim);
    } else {
      FUZZ_CHECK(!c.negative || c.magnitude == 0);
      if (bits < 64) FUZZ_CHECK(c.magnitude < (std::uint64_t{1} << bits));
    }
  }
  auto constant = [](const DictValue& v) { return v.present && v.numeric && !v.node_id; };
  if (constant(s.low) && constant(s.high)) FUZZ_CHECK(compare(s.low.constant, s.high.constant) <= 0);
  if (constant(s.default_value) && constant(s.low)) FUZZ_CHECK(compare(s.default_value.constant, s.low.constant) >= 0);
  if (constant(s.default_value) && constant(s.high)) FUZZ_CHECK(compare(s.default_value.constant, s.high.constant) <= 0);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > 64 * 1024) return -1;
  const std::string text(reinterpret_cast<const char*>(data), size);
  Dictionary d;
  try {
    d = read_eds(text, "fuzz.eds");
  } catch (const EdsError& e) {
    const std::string msg = e.what();
    FUZZ_CHECK(msg.find('\n') == std::string::npos);
    FUZZ_CHECK(msg.rfind("fuzz.eds:", 0) == 0);
    FUZZ_CHECK(e.file() == "fuzz.eds");
    FUZZ_CHECK(e.line() >= 1 && e.line() <= count_lines(text));
    FUZZ_CHECK(!e.reason().empty());
    return 0;
  }
  for (std::size_t i = 0; i < d.objects.size(); ++i) {
    const Object& o = d.objects[i];
    if (i > 0) FUZZ_CHECK(d.objects[i - 1].index < o.index);
    FUZZ_CHECK(d.find(o.index) == &o);
    FUZZ_CHECK(o.line >= 1 && o.line <= count_lines(text));
    if (o.type == ObjectType::Var || o.type == ObjectType::Domain) {
      FUZZ_CHECK(o.subs.size() == 1 && o.subs[0].sub == 0);
    }
    if (o.type == ObjectType::Array || o.type == ObjectType::Record) FUZZ_CHECK(!o.subs.empty());
    for (std::size_t k = 0; k < o.subs.size(); ++k) {
      if (k > 0) FUZZ_CHECK(o.subs[k - 1].sub < o.subs[k].sub);
      FUZZ_CHECK(d.find(o.index, o.subs[k].sub) == &o.subs[k]);
      FUZZ_CHECK(!o.subs[k].name.empty());
      check_value_fits(o.subs[k]);
    }
  }
  // The boot of a default CSP drive at node 1 against whatever was read.
  DriveConfig drive = default_drive_config(1, 8);
  drive.max_torque_Nm = 50.0;
  drive.scaling.gear_ratio = 10.0;
  BootPlan plan;
  FUZZ_CHECK(build_boot_plan(drive, 0x7F, 4'000'000, plan));
  const EdsCheck r = check_against_eds(d, drive, plan);
  FUZZ_CHECK(r.ops.size() == plan.count);
  for (const EdsFinding& f : r.findings) FUZZ_CHECK(f.message(d).rfind("fuzz.eds", 0) == 0);
  return 0;
}
