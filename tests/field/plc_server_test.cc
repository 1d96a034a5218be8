// The PLC server on loopback, read with libmodbus as a controller would:
// starting / current / stale registers, read-only, unit filter, consistent
// snapshots under concurrent publishing, misbehaving clients, port in use.
#include "field/plc_server.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <thread>

#include "field/input_sample.h"
#include "tests/field/field_test_util.h"

namespace wirepose {
namespace field {
namespace {

using field_test::FreePort;
using field_test::PlcClient;

PlcConfig ConfigOn(int port) {
  PlcConfig c;
  c.enabled = true;
  c.host = "127.0.0.1";
  c.port = port;
  c.unit = 1;
  return c;
}

PlcPose PoseAt(double x, uint32_t seq, int64_t taken_ns) {
  PlcPose p;
  p.valid = true;
  p.status = PoseStatus::kOk;
  p.x = x;
  p.y = -x;
  p.heading_deg = 10;
  p.sequence = seq;
  p.taken_ns = taken_ns;
  return p;
}

TEST(PlcServer, StartingThenCurrentThenStale) {
  const int port = FreePort();
  PlcServer server(ConfigOn(port), 150);
  ASSERT_TRUE(server.Start().ok());
  PlcClient client(port);
  PlcReading r;
  ASSERT_TRUE(client.Read(&r));
  EXPECT_EQ(r.status, 5);
  EXPECT_TRUE(std::isnan(r.x));

  server.Publish(PoseAt(12.5, 1, SessionClock::MonotonicNs()));
  ASSERT_TRUE(client.Read(&r));
  EXPECT_EQ(r.status, 0);
  EXPECT_EQ(r.x, 12.5f);
  EXPECT_EQ(r.y, -12.5f);
  EXPECT_EQ(r.heartbeat, 1);
  EXPECT_EQ(r.sequence, 1u);
  EXPECT_LT(r.age_ms, 150);

  // No new pose: stale once 150 ms have passed, at the next read.
  field_test::SleepMs(200);
  ASSERT_TRUE(client.Read(&r));
  EXPECT_EQ(r.status, 4);
  EXPECT_TRUE(std::isnan(r.x));
  EXPECT_GE(r.age_ms, 200);
  EXPECT_EQ(r.heartbeat, 1);
  server.Publish(PoseAt(13.0, 2, SessionClock::MonotonicNs()));
  ASSERT_TRUE(client.Read(&r));
  EXPECT_EQ(r.status, 0);
  EXPECT_EQ(r.heartbeat, 2);
}

TEST(PlcServer, ReadOnlyAndUnitFilterAndAddressRange) {
  const int port = FreePort();
  PlcServer server(ConfigOn(port), 1000);
  ASSERT_TRUE(server.Start().ok());
  PlcClient client(port);
  PlcReading r;
  ASSERT_TRUE(client.Read(&r));
  // A write is refused with "illegal function".
  EXPECT_EQ(modbus_write_register(client.ctx(), 16, 0), -1);
  EXPECT_EQ(errno, EMBXILFUN);
  // Input registers (04) are not served either.
  uint16_t regs[30];
  EXPECT_EQ(modbus_read_input_registers(client.ctx(), 0, 2, regs), -1);
  EXPECT_EQ(errno, EMBXILFUN);
  // Past the map: illegal data address.
  EXPECT_EQ(modbus_read_registers(client.ctx(), 20, 10, regs), -1);
  EXPECT_EQ(errno, EMBXILADD);
  // The extension registers 22-24 are there.
  EXPECT_EQ(modbus_read_registers(client.ctx(), 22, 3, regs), 3);
  // Another unit id: gateway target exception.
  PlcClient other(port, 7);
  EXPECT_FALSE(other.Read(&r));
  // The server still answers unit 1.
  EXPECT_TRUE(client.Read(&r));
}

TEST(PlcServer, ReadsNeverMixTwoPoses) {
  const int port = FreePort();
  PlcServer server(ConfigOn(port), 1000);
  ASSERT_TRUE(server.Start().ok());
  std::atomic<bool> stop{false};
  std::atomic<bool> published{false};
  std::thread publisher([&] {
    uint32_t k = 0;
    while (!stop) {
      ++k;
      server.Publish(PoseAt(static_cast<double>(k), k, SessionClock::MonotonicNs()));
      published = true;
    }
  });
  // Every read after the first Publish is a pose (a loaded machine may start
  // the publisher late: the reads before it would only say "starting").
  ASSERT_TRUE(field_test::WaitFor([&] { return published.load(); }, 5000));
  PlcClient client(port);
  int reads = 0;
  for (int i = 0; i < 300; ++i) {
    PlcReading r;
    ASSERT_TRUE(client.Read(&r));
    ASSERT_NE(r.status, 5);
    ++reads;
    // x = k, y = -k, sequence = k of one and the same Publish (k < 2^24 is
    // exact in float32).
    ASSERT_EQ(r.x, -r.y);
    ASSERT_EQ(static_cast<uint32_t>(r.x), r.sequence);
  }
  stop = true;
  publisher.join();
  EXPECT_EQ(reads, 300);
}

TEST(PlcServer, BadClientsAreDroppedAndOthersServed) {
  const int port = FreePort();
  PlcServer server(ConfigOn(port), 1000);
  ASSERT_TRUE(server.Start().ok());
  server.Publish(PoseAt(1.0, 1, SessionClock::MonotonicNs()));
  // A half request that never completes, and a client that sends garbage.
  const int half = ::socket(AF_INET, SOCK_STREAM, 0);
  const int junk = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<uint16_t>(port));
  ASSERT_EQ(::connect(half, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
  ASSERT_EQ(::connect(junk, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
  const unsigned char part[] = {0x00, 0x01, 0x00, 0x00, 0x00, 0x06, 0x01, 0x03};
  ASSERT_EQ(::send(half, part, sizeof(part), 0), static_cast<ssize_t>(sizeof(part)));
  const char garbage[] = "GET / HTTP/1.1\r\n\r\n";
  ASSERT_GT(::send(junk, garbage, sizeof(garbage) - 1, 0), 0);
  PlcClient client(port);
  PlcReading r;
  const double start = field_test::MonoNow();
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(client.Read(&r));
  EXPECT_LT(field_test::MonoNow() - start, 1.0);
  EXPECT_EQ(r.x, 1.0f);
  // The garbage sender was disconnected: its next read sees the close.
  char buf[16];
  EXPECT_TRUE(
      field_test::WaitFor([&] { return ::recv(junk, buf, sizeof(buf), MSG_DONTWAIT) == 0; }, 2000));
  ::close(half);
  ::close(junk);
}

TEST(PlcServer, PortInUseIsOneClearError) {
  const int port = FreePort();
  PlcServer first(ConfigOn(port), 1000);
  ASSERT_TRUE(first.Start().ok());
  PlcServer second(ConfigOn(port), 1000);
  const Status s = second.Start();
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.message(),
            "plc: cannot listen on 127.0.0.1:" + std::to_string(port) + ": Address already in use");
}

TEST(PlcServer, FullPoseExtensionOnlyWithAnInclinometer) {
  PlcPose pose = PoseAt(12.5, 1, SessionClock::MonotonicNs());
  pose.attitude_source = AttitudeSource::kInclinometer;
  pose.roll_deg = 1.0;
  pose.pitch_deg = -2.5;
  // Planar layout: 25 registers, as before; a read of 26 is refused.
  {
    const int port = FreePort();
    PlcServer server(ConfigOn(port), 1000);
    ASSERT_TRUE(server.Start().ok());
    server.Publish(pose);
    PlcClient client(port);
    PlcReading r;
    uint16_t raw[kPlcFullPoseRegisterCount];
    ASSERT_TRUE(client.ReadCount(kPlcRegisterCount, &r, raw));
    EXPECT_EQ(r.x, 12.5f);
    EXPECT_FALSE(client.ReadCount(kPlcRegisterCount + 1, &r));
    EXPECT_EQ(errno, EMBXILADD) << modbus_strerror(errno);
  }
  // With the extension: 38 registers; 0-24 as the planar map, the attitude
  // after them; a read of 39 is refused.
  const int port = FreePort();
  PlcServer server(ConfigOn(port), 1000, kPlcFullPoseRegisterCount);
  ASSERT_TRUE(server.Start().ok());
  server.Publish(pose);
  PlcClient client(port);
  PlcReading r;
  uint16_t raw[kPlcFullPoseRegisterCount];
  ASSERT_TRUE(client.ReadCount(kPlcFullPoseRegisterCount, &r, raw));
  EXPECT_EQ(r.x, 12.5f);
  EXPECT_EQ(r.status, 0);
  EXPECT_EQ(r.roll_deg, 1.0f);
  EXPECT_EQ(r.pitch_deg, -2.5f);
  EXPECT_EQ(r.attitude_source, 1);
  EXPECT_FALSE(client.ReadCount(kPlcFullPoseRegisterCount + 1, &r));
  EXPECT_EQ(errno, EMBXILADD) << modbus_strerror(errno);
}

}  // namespace
}  // namespace field
}  // namespace wirepose
