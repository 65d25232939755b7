#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "delta/rt/log.hpp"
#include "delta/rt/reporter.hpp"
#include "delta/rt/spsc_queue.hpp"

using namespace delta::rt;

TEST(SpscQueue, FifoOrderFullAndEmpty) {
  SpscQueue<int, 4> q;
  int x = 0;
  EXPECT_FALSE(q.pop(x));
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(q.push(i));
  EXPECT_FALSE(q.push(99));
  EXPECT_EQ(q.dropped(), 1U);
  EXPECT_EQ(q.size(), 4U);
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(q.pop(x));
    EXPECT_EQ(x, i);
  }
  EXPECT_FALSE(q.pop(x));
  // Wraps around the ring.
  for (int r = 0; r < 10; ++r) {
    EXPECT_TRUE(q.push(r));
    ASSERT_TRUE(q.pop(x));
    EXPECT_EQ(x, r);
  }
}

TEST(SpscQueue, ConcurrentProducerConsumerLosesNothingUncounted) {
  auto q = std::make_unique<SpscQueue<std::uint64_t, 256>>();
  constexpr std::uint64_t kN = 500000;
  std::uint64_t refused = 0;
  std::thread producer([&] {
    for (std::uint64_t i = 1; i <= kN; ++i)
      if (!q->push(i)) ++refused;
  });
  std::uint64_t last = 0;
  std::uint64_t got = 0;
  bool ordered = true;
  std::uint64_t v = 0;
  for (;;) {
    if (q->pop(v)) {
      ordered = ordered && v > last;
      last = v;
      ++got;
    } else if (got + q->dropped() == kN) {
      break;
    }
  }
  producer.join();
  EXPECT_TRUE(ordered);
  EXPECT_EQ(q->dropped(), refused);
  EXPECT_EQ(got + refused, kN);
}

TEST(Log, FormatsArgumentsOfEachKind) {
  LogQueue q;
  ASSERT_TRUE(rt_log(q, LogLevel::Warn, 17, "a {} b {} c {} d {}", -3, 7U, 2.5, std::int64_t{1} << 40));
  LogRecord r;
  ASSERT_TRUE(q.pop(r));
  EXPECT_EQ(r.level, LogLevel::Warn);
  EXPECT_EQ(r.nargs, 4);
  EXPECT_EQ(format_record(r), "[code 17] a -3 b 7 c 2.5 d 1099511627776");
  EXPECT_GT(r.t_ns, 0);
}

TEST(Log, BadFormatStringDoesNotThrow) {
  LogQueue q;
  ASSERT_TRUE(rt_log(q, LogLevel::Error, 0, "missing {} {}", 1));
  LogRecord r;
  ASSERT_TRUE(q.pop(r));
  const std::string s = format_record(r);
  EXPECT_NE(s.find("missing {} {}"), std::string::npos);
  EXPECT_NE(s.find("bad format"), std::string::npos);
}

TEST(Log, DrainWritesRecordsAndReportsDrops) {
  auto q = std::make_unique<LogQueue>();
  std::ostringstream out;
  auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(out);
  auto logger = std::make_shared<spdlog::logger>("rt-test", sink);
  logger->set_pattern("%l|%v");
  logger->set_level(spdlog::level::trace);
  LogDrain drain(*q, logger);
  rt_log(*q, LogLevel::Info, 0, "cycle {} ok", 1U);
  rt_log(*q, LogLevel::Error, 5, "fault on drive {}", 3);
  EXPECT_EQ(drain.drain_once(), 2U);
  EXPECT_EQ(out.str(), "info|cycle 1 ok\nerror|[code 5] fault on drive 3\n");
  out.str("");
  for (std::size_t i = 0; i < kLogQueueCapacity + 10; ++i) rt_log(*q, LogLevel::Debug, 0, "x");
  EXPECT_EQ(q->dropped(), 10U);
  EXPECT_EQ(drain.drain_once(), kLogQueueCapacity);
  EXPECT_NE(out.str().find("10 record(s) dropped (10 in total)"), std::string::npos);
  // The drop is reported once, not again on the next drain.
  out.str("");
  drain.drain_once();
  EXPECT_EQ(out.str(), "");
}

TEST(Log, DrainThreadEmptiesTheQueue) {
  auto q = std::make_unique<LogQueue>();
  std::ostringstream out;
  auto logger = std::make_shared<spdlog::logger>("rt-test2", std::make_shared<spdlog::sinks::ostream_sink_mt>(out));
  logger->set_pattern("%v");
  {
    LogDrain drain(*q, logger, 1);
    drain.start();
    for (int i = 0; i < 100; ++i) rt_log(*q, LogLevel::Info, 0, "n={}", i);
    drain.stop();  // drains what is left
    EXPECT_EQ(drain.written(), 100U);
  }
  EXPECT_NE(out.str().find("n=99\n"), std::string::npos);
  EXPECT_EQ(q->size(), 0U);
}

TEST(Log, JournalStreamDetection) {
  std::FILE* a = std::tmpfile();
  std::FILE* b = std::tmpfile();
  ASSERT_TRUE(a && b);
  struct stat st {};
  ASSERT_EQ(fstat(fileno(a), &st), 0);
  const std::string v = std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino);
  unsetenv("JOURNAL_STREAM");
  EXPECT_FALSE(is_journal_stream(fileno(a)));
  setenv("JOURNAL_STREAM", v.c_str(), 1);
  EXPECT_TRUE(is_journal_stream(fileno(a)));
  EXPECT_FALSE(is_journal_stream(fileno(b)));
  setenv("JOURNAL_STREAM", "garbage", 1);
  EXPECT_FALSE(is_journal_stream(fileno(a)));
  unsetenv("JOURNAL_STREAM");
  std::fclose(a);
  std::fclose(b);
}

TEST(OverrunReporter, ReportsOnceThenOneSummaryPerInterval) {
  auto q = std::make_unique<LogQueue>();
  OverrunReporter rep(*q, 1'000'000'000);
  CycleTiming t;
  // 2.5 s of 1 kHz cycles, every one an overrun.
  for (std::int64_t k = 0; k < 2500; ++k) {
    t.cycle = static_cast<std::uint64_t>(k);
    t.missed = 1;
    t.overrun_ns = 1000 + k;
    rep.on_cycle(t, k * 1'000'000);
  }
  EXPECT_EQ(rep.total_overruns(), 2500U);
  EXPECT_EQ(rep.records_pushed(), 3U);  // t = 0 s, 1 s, 2 s
  LogRecord r;
  ASSERT_TRUE(q->pop(r));
  EXPECT_EQ(r.code, kCodeOverrun);
  EXPECT_EQ(r.args[0].i, 1000);
  ASSERT_TRUE(q->pop(r));
  EXPECT_EQ(r.code, kCodeOverrunSummary);
  EXPECT_EQ(r.args[0].u, 1000U);  // cycles 1..1000
  EXPECT_EQ(r.args[1].i, 1000);   // ms since the last report
  EXPECT_EQ(r.args[2].u, 1000U);  // cycles skipped
  EXPECT_EQ(r.args[3].i, 2000);   // worst lateness of those
  ASSERT_TRUE(q->pop(r));
  EXPECT_EQ(r.code, kCodeOverrunSummary);
  EXPECT_EQ(r.args[0].u, 1000U);  // cycles 1001..2000; 2001..2499 still pending
  EXPECT_FALSE(q->pop(r));
}

TEST(OverrunReporter, QuietWithoutOverrunsAndImmediateAfterQuiet) {
  auto q = std::make_unique<LogQueue>();
  OverrunReporter rep(*q, 1'000'000'000);
  CycleTiming t;
  for (std::int64_t k = 0; k < 3000; ++k) rep.on_cycle(t, k * 1'000'000);
  EXPECT_EQ(rep.records_pushed(), 0U);
  t.missed = 2;
  rep.on_cycle(t, 3'000'000'000);
  EXPECT_EQ(rep.records_pushed(), 1U);
  t.missed = 0;
  for (std::int64_t k = 1; k < 3000; ++k) rep.on_cycle(t, 3'000'000'000 + k * 1'000'000);
  t.missed = 1;
  rep.on_cycle(t, 6'000'000'000);  // a lone overrun after a quiet interval: said at once
  EXPECT_EQ(rep.records_pushed(), 2U);
  LogRecord r;
  ASSERT_TRUE(q->pop(r));
  ASSERT_TRUE(q->pop(r));
  EXPECT_EQ(r.code, kCodeOverrun);
}
