// The shipped EDS (config/eds/delta-sim-drive.eds) against the simulated drive it describes:
// every integer object of the data sheet exists in the drive with its type's length, and
// what the data sheet calls ro or const the drive refuses to write.
#include <cstdio>

#include "delta/canopen/eds.hpp"
#include "sim_bench.hpp"

using namespace simtest;
namespace cd = delta::canopen;

TEST(SimEds, TheShippedDataSheetDescribesTheSimulatedDrive) {
  const cd::Dictionary eds = cd::load_eds(DELTA_SIM_EDS);
  Bench b({default_drive(3)});
  std::size_t checked = 0;
  for (const cd::Object& o : eds.objects) {
    for (const cd::SubObject& s : o.subs) {
      const unsigned bits = cd::data_type_bits(s.data_type);
      if (!cd::data_type_is_integer(s.data_type) || bits < 8 || bits > 32) continue;
      char what[16];
      std::snprintf(what, sizeof what, "0x%04X:%02X", o.index, s.sub);
      std::uint32_t v = 0;
      std::uint8_t size = 0;
      ASSERT_EQ(b.read(3, o.index, s.sub, v, &size), 0u) << what;
      EXPECT_EQ(8u * size, bits) << what;
      if (!cd::writable(s.access)) {
        EXPECT_EQ(b.write(3, o.index, s.sub, v, static_cast<std::uint8_t>(bits / 8)), co::kAbortReadOnly) << what;
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, 120u);
}
